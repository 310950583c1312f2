"""Results as one transaction: every file rollersim writes is written through this module.

A command's results are a **set** of files in one target folder (``rollersim simulate --out DIR``,
``rollersim export-c --out DIR``, sweeps, reports; `OutputSet`) or a single file (``--out run.nc``, and every
file an API function writes: load records, structural data, figures, a sweep store's tasks, cached loads;
`output_file`, `atomic_write_text`). The guarantees:

* **Checked before the computation.** `OutputSet` and `output_file` are entered before the work starts:
  they refuse a target that is a file where a folder goes (or the reverse), a folder holding files that
  rollersim did not write, a parent folder that cannot be written, and an estimated size larger than the
  free space, each with one line naming the target.
* **One step.** The set is staged in a hidden folder beside the target and swapped into place by one
  ``renameat2(RENAME_EXCHANGE)`` (Linux; elsewhere two renames, so that a reader sees the old set, no set
  for an instant, or the new set, never a mix). A single file is staged beside its target, flushed to disk
  and renamed onto it: a reader sees the old file or the new one, never half of one.
* **One writer.** A lock (`filelock.lock_descriptor`: ``flock`` on POSIX, ``LockFileEx`` on Windows, on a
  hidden lock file beside the target, released by the operating system when the process dies) refuses a
  second run on the same target at once, with a message.
* **Leftovers of killed runs** (staging folders and staged files) are removed by the next run on the same
  target, under the lock; those of single files inside a set (or a sweep store) by the next run on the
  set (or the store), `remove_leftovers_in`. Only what a run provably made goes: every staging name
  carries the run's own random token, and the run records it in its lock file (whose first line marks it
  as rollersim's) before creating it; cleanup removes exactly the names the lock file of a dead run
  lists. A user's file that merely looks like a staging name, or a file in the place of a lock file, is
  never touched (the latter is refused with a message).
* **Never a file it did not write.** Every set carries a record (``.rollersim-output.json``) of the files
  the tool wrote, with their sha256. Replacing a set removes only those, and only as they were written: a
  result the user has since replaced (by a folder, a link, or other content) is refused before the work.
  Anything else found in the folder (a user's notes, a ``build/`` folder) is carried into the new set by
  hard links, so it survives whatever happens. A command's single file replaces only a file rollersim
  wrote; an API function, whose caller named the path, replaces it as ``open(path, "w")`` would, but still
  in one step.
* **The target is what the user named.** A target given as a symbolic link (``--out link`` to a folder
  or a file) is followed: the results land where the link points, swapped in there, and the link stays.
"""

from __future__ import annotations

import ctypes
import errno
import hashlib
import json
import os
import re
import secrets
import shutil
import stat
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from filelock import lock_descriptor

from rollersim.core import interrupt
from rollersim.core.validation import UserError

RECORD = ".rollersim-output.json"
#: 2: the record gives each file's sha256 (schema 1, names only, is still read: its files are then checked
#: for their kind alone).
RECORD_SCHEMA = 2
_RECORD_SCHEMAS = (1, 2)
#: Names this module gives its temporary and lock entries beside a target ``name``: a staged set is
#: ``{_STAGING}{12 hex}``, a staged single file ``{_STAGING}{12 hex}{suffix}`` (the target's suffix, for
#: writers that infer the format from the name), the old set during a two-rename swap ``{_STAGING}{12 hex}.old``.
_STAGING = ".{name}.rollersim-tmp-"
_LOCK = ".{name}.rollersim.lock"
_TOKEN_BYTES = 6
#: A staging name of target ``name`` (the group), as a run records it in its lock file.
_STAGED_NAME = re.compile(rf"^\.(?P<name>[^/]+)\.rollersim-tmp-[0-9a-f]{{{2 * _TOKEN_BYTES}}}(\.[^./]*)?$")
#: A lock file of target ``name`` (the group), as a killed run leaves it in a folder.
_LOCK_FILE = re.compile(r"^\.(?P<name>[^/]+)\.rollersim\.lock$")
#: First line of every lock file: it marks the file as rollersim's. The lines after it name the staging
#: entries the run holding the lock created (its journal), so that the next run removes exactly those.
#: An empty lock file also counts as rollersim's: one being created (before its marker is written), or left
#: by an older rollersim; an empty file holds no one's data.
_LOCK_MARKER = b"rollersim lock file; the staging entries of the run holding it follow, one a line\n"
#: Headroom over a command's own size estimate before refusing for lack of disk space.
_SPACE_MARGIN = 1.2


class OutputError(UserError, OSError):
    """An output target cannot be written; the message names it and says what to do."""


def _writable_parent(target: Path) -> Path:
    """The folder that will hold `target`, created if missing; `OutputError` if it cannot be written."""
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{target}: cannot create the folder {parent} ({exc.strerror})") from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{target}: the folder {parent} is not writable")
    return parent


def _resolve(target: str | os.PathLike) -> Path:
    """The absolute path `target` names, symbolic links followed (the results go where a link points)."""
    path = Path(os.path.realpath(target))
    if path.is_symlink():  # realpath stops at a loop and returns the link itself
        raise OutputError(f"{target} is a symbolic link that cannot be followed (a loop); choose another --out")
    return path


def _check_space(parent: Path, expected_bytes: int, target: Path) -> None:
    if expected_bytes <= 0:
        return
    free = shutil.disk_usage(parent).free
    if expected_bytes * _SPACE_MARGIN > free:
        raise OutputError(
            f"{target}: the results need about {human_size(expected_bytes)}, "
            f"the disk holding it has {human_size(free)} free"
        )


def human_size(n: float) -> str:
    """`n` bytes in decimal units, to three digits (``"4.2 MB"``), as the disk-space messages print them."""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.3g} {unit}"
        n /= 1000
    raise AssertionError  # the loop returns at "TB"


def _read_fd(fd: int) -> bytes:
    os.lseek(fd, 0, os.SEEK_SET)
    chunks = []
    while chunk := os.read(fd, 65536):
        chunks.append(chunk)
    return b"".join(chunks)


def _journal_of(data: bytes) -> list[str] | None:
    """The staging names a lock file's content lists; None if it is not a rollersim lock file."""
    if not data:
        return []
    if not data.startswith(_LOCK_MARKER):
        return None
    return data[len(_LOCK_MARKER) :].decode("utf-8", "replace").splitlines()


class _Journal:
    """The lock file of one target, held: the staging entries of the run, recorded before they are made."""

    def __init__(self, fd: int, target: Path, previous: list[str]):
        self.fd = fd
        self.target = target
        #: What the lock file listed when this run took it: the entries of runs that died holding it.
        self.previous = previous

    def staging_name(self, suffix: str = "") -> str:
        """A new staging name (the run's own random token), recorded in the lock file first."""
        name = f"{_STAGING.format(name=self.target.name)}{secrets.token_hex(_TOKEN_BYTES)}{suffix}"
        self.add(name)
        return name

    def add(self, name: str) -> None:
        """Record `name` (an entry beside the target) as this run's, before it is created.

        Not flushed to disk: a killed process's writes survive it in the page cache; only a crash of the
        machine could lose the line, and with it the entry's cleanup, never a user's file.
        """
        os.lseek(self.fd, 0, os.SEEK_END)
        os.write(self.fd, name.encode() + b"\n")

    def clear(self) -> None:
        """Forget the entries of dead runs (once they are removed)."""
        os.ftruncate(self.fd, len(_LOCK_MARKER))


@contextmanager
def _lock(target: Path) -> Iterator[_Journal]:
    """Hold the exclusive lock of `target`, or raise `OutputError` at once if another run holds it."""
    path = target.parent / _LOCK.format(name=target.name)
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise OutputError(f"{target}: the folder {target.parent} is not writable ({_os_reason(exc)})") from None
        if not lock_descriptor(fd, blocking=False):
            os.close(fd)
            raise OutputError(
                f"{target}: another rollersim run is writing it now; wait for it to finish or choose another --out"
            )
        # The holder before us may have unlinked the file after we opened it: then our lock guards nothing.
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    interrupt.opened()  # what a signal may interrupt: `rollersim.core.interrupt`
    try:
        data = _read_fd(fd)
    except OSError as exc:
        os.close(fd)
        raise OutputError(f"{target}: cannot read its lock file {path} ({_os_reason(exc)})") from None
    previous = _journal_of(data)
    if previous is None:
        os.close(fd)
        raise OutputError(
            f"{path} is in the way: rollersim keeps the lock of {target.name} under this name, and this file "
            "is not one of its lock files; move it away"
        )
    if not data:
        os.write(fd, _LOCK_MARKER)
    try:
        yield _Journal(fd, target, previous)
    finally:
        path.unlink(missing_ok=True)  # under the lock: a waiter re-checks the inode (above)
        os.close(fd)
        interrupt.closed()


def _remove_journaled(folder: Path, name: str, journal: list[str]) -> list[Path]:
    """Delete the staging entries of target `name` in `folder` that a dead run's `journal` lists.

    A two-rename swap (`_exchange`) killed halfway leaves the old set under its ``.old`` name and no
    target: it is put back rather than deleted.
    """
    gone = []
    target = folder / name
    for line in dict.fromkeys(journal):  # each once, in order
        m = _STAGED_NAME.match(line)
        if m is None or m.group("name") != name:
            continue
        entry = folder / line
        if not os.path.lexists(entry):
            continue
        if line.endswith(".old") and entry.is_dir() and not entry.is_symlink() and not os.path.lexists(target):
            os.rename(entry, target)
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)
        gone.append(entry)
    return gone


def _remove_leftovers(target: Path, journal: _Journal) -> list[Path]:
    """Delete what killed runs on `target` left beside it (call under the lock, `journal` being it)."""
    gone = _remove_journaled(target.parent, target.name, journal.previous)
    if journal.previous:
        journal.clear()
    if target.is_dir() and not target.is_symlink():
        gone += remove_leftovers_in(target)
    return gone


def remove_leftovers_in(folder: str | os.PathLike) -> list[Path]:
    """Delete what killed `output_file` writes left in `folder`: their staged files and lock files.

    Only the staged files that the lock file of a dead run lists go (module notes), and the lock file
    itself once no run holds it. Only for a folder no other run is writing into at the moment (a result
    set under its lock, a sweep store under its own).

    Returns
    -------
    list of pathlib.Path
        The entries deleted.
    """
    folder = Path(folder)
    gone = []
    for entry in sorted(folder.iterdir()):
        m = _LOCK_FILE.match(entry.name)
        if m is not None and entry.is_file() and not entry.is_symlink():
            gone += _clean_unheld_lock(entry, m.group("name"))
    return gone


def _clean_unheld_lock(path: Path, name: str) -> list[Path]:
    """Delete what the lock file `path` of target `name` lists, then the lock file, if it is unheld and ours.

    As `_lock` does on release; returns the entries deleted.
    """
    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:
        return []
    try:
        if not lock_descriptor(fd, blocking=False):
            return []  # held by a live run
        # Its holder may have released and unlinked it since we opened it, and another run locked a new one.
        if os.stat(path).st_ino != os.fstat(fd).st_ino:
            return []
        journal = _journal_of(_read_fd(fd))
        if journal is None:  # a user's file under a lock file's name: not ours to delete
            return []
        gone = _remove_journaled(path.parent, name, journal)
        path.unlink()  # under the lock: a run that opened it meanwhile re-checks the inode (`_lock`)
    except OSError:  # gone meanwhile
        return []
    finally:
        os.close(fd)
    return [*gone, path]


def _exchange(a: Path, b: Path) -> None:
    """Swap two paths atomically (renameat2 RENAME_EXCHANGE), or by two renames where unsupported.

    The two renames move `b` aside to ``a.name + ".old"`` (a staging name when `a` is one: the caller
    records it in its journal beforehand, so that a run killed in between leaves something the next one
    recognises and puts back).
    """
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        if hasattr(libc, "renameat2"):
            at_fdcwd, rename_exchange = -100, 2
            if libc.renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
                return
            err = ctypes.get_errno()
            if err not in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
                raise OSError(err, os.strerror(err), str(b))
    aside = a.with_name(a.name + ".old")
    os.rename(b, aside)
    try:
        os.rename(a, b)
    except BaseException:
        os.rename(aside, b)
        raise
    os.rename(aside, a)


def _record_data(folder: Path) -> dict | None:
    """The record of `folder` if it is valid (either schema), else None."""
    try:
        data = json.loads((Path(folder) / RECORD).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("schema") not in _RECORD_SCHEMAS:
        return None
    if not isinstance(data.get("files"), list):
        return None
    if not all(isinstance(f, str) and "/" not in f and f not in ("", ".", "..") for f in data["files"]):
        return None
    if not isinstance(data.get("sha256", {}), dict):
        return None
    return data


def read_record(folder: Path) -> set[str] | None:
    """Names of the files rollersim wrote in `folder` by its record; None if there is no valid record."""
    data = _record_data(folder)
    return None if data is None else {*data["files"], RECORD}


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


def _changed_since_written(folder: Path, owned: set[str]) -> tuple[str, str] | None:
    """The first file of `owned` in `folder` that is no longer as rollersim wrote it, and how; else None.

    A set holds regular files only; its record (schema 2) gives their sha256. Another kind of entry under
    a result's name, or other content, is the user's: replacing the set would delete it.
    """
    data = _record_data(folder) or {}
    digests = data.get("sha256", {})
    for name in sorted(owned):
        path = folder / name
        try:
            st = os.lstat(path)
        except FileNotFoundError:
            continue
        if stat.S_ISLNK(st.st_mode):
            return name, "it is now a symbolic link"
        if stat.S_ISDIR(st.st_mode):
            return name, "it is now a folder"
        if not stat.S_ISREG(st.st_mode):
            return name, "it is no longer a regular file"
        if name in digests and _file_sha256(path) != digests[name]:
            return name, "its content changed since"
    return None


class OutputSet:
    """A command's set of result files in one folder, written as one transaction (see the module notes).

    Parameters
    ----------
    target : path
        The folder that will hold the set; a symbolic link is followed (the set goes where it points).
    command : str
        What writes it (recorded, e.g. ``"simulate"``).
    expected_bytes : int
        Estimated size of the set, checked against the free disk space before the computation.
    owned : callable, optional
        ``owned(folder) -> set of names or None``: the files rollersim wrote in an existing `folder`
        (None: not a folder rollersim may replace). Default: `read_record`. An empty folder is always
        replaceable.

    Examples
    --------
    >>> with OutputSet("results", command="simulate") as out:   # doctest: +SKIP
    ...     compute()                                   # refused targets fail here, before the work
    ...     ds.to_netcdf(out.path("controlled.nc"))
    """

    def __init__(
        self,
        target: str | os.PathLike,
        *,
        command: str,
        expected_bytes: int = 0,
        owned: Callable[[Path], set[str] | None] = read_record,
    ):
        self._named = target
        self.target = Path(os.path.realpath(target))
        self.command = command
        self.expected_bytes = int(expected_bytes)
        self._owned = owned
        self._files: list[str] = []
        self._stage: Path | None = None
        self._lock_cm = None
        self._journal: _Journal | None = None
        self.removed: list[str] = []
        self.kept: list[str] = []

    def __enter__(self) -> OutputSet:
        t = self.target = _resolve(self._named)
        if t.exists() and not t.is_dir():
            raise OutputError(f"{t} exists and is not a folder; choose another --out")
        parent = _writable_parent(t)
        self._lock_cm = _lock(t)
        self._journal = self._lock_cm.__enter__()
        try:
            _remove_leftovers(t, self._journal)
            self._previous = self._previous_files()
            _check_space(parent, self.expected_bytes, t)
            self._stage = parent / self._journal.staging_name()
            self._stage.mkdir(mode=0o755)
            probe = self._stage / ".probe"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as exc:
            self._abort()
            if isinstance(exc, OutputError):
                raise
            raise OutputError(f"{t}: cannot prepare the results beside it ({_os_reason(exc)})") from None
        except BaseException:
            self._abort()
            raise
        return self

    def _previous_files(self) -> set[str] | None:
        """The files of an existing set that the commit may remove; None when there is no target yet."""
        t = self.target
        if not t.exists():
            return None
        entries = {e.name for e in t.iterdir()}
        if not entries:
            return set()
        owned = self._owned(t)
        if owned is None:
            shown = ", ".join(sorted(entries)[:5]) + (", …" if len(entries) > 5 else "")
            raise OutputError(
                f"{t} exists and holds files rollersim did not write ({shown}); "
                "refusing to replace it: choose a new or empty folder for --out"
            )
        self._check_unchanged(owned)
        return owned

    def _check_unchanged(self, owned: set[str]) -> None:
        """Refuse to replace a set one of whose results the user has replaced (`_changed_since_written`)."""
        changed = _changed_since_written(self.target, owned)
        if changed is not None:
            name, how = changed
            raise OutputError(
                f"{self.target / name} is not the file rollersim wrote there ({how}); refusing to replace the "
                "results: move it away or choose another --out"
            )

    def require(self, n_bytes: float) -> None:
        """Refuse now (`OutputError`) if the results, estimated at `n_bytes`, do not fit the free space."""
        _check_space(self.target.parent, int(n_bytes), self.target)

    @property
    def folder(self) -> Path:
        """The staging folder: whatever is written into it (top-level entries) belongs to the set."""
        if self._stage is None:
            raise RuntimeError("OutputSet.folder outside the `with` block")
        return self._stage

    def path(self, name: str) -> Path:
        """The staged path of the result file `name` (a plain file name, no folders)."""
        if self._stage is None:
            raise RuntimeError("OutputSet.path() outside the `with` block")
        if "/" in name or os.sep in name or name in ("", ".", "..", RECORD):
            raise ValueError(f"output name {name!r} must be a plain file name")
        if name not in self._files:
            self._files.append(name)
        return self._stage / name

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None:
                with interrupt.committing():  # not interrupted halfway
                    self._commit()
        except OutputError:
            self._abort()
            raise
        except OSError as err:
            self._abort()
            raise OutputError(
                f"{self.target}: writing the results failed ({_os_reason(err)}); the previous results are unchanged"
            ) from err
        except BaseException:
            self._abort()
            raise
        if exc_type is not None:
            self._abort()

    def _commit(self) -> None:
        stage, t = self._stage, self.target
        for name in self._files:
            if not (stage / name).exists():
                raise RuntimeError(f"{name} was announced but not written")
        self._files = sorted(e.name for e in stage.iterdir() if e.name != RECORD)
        for name in self._files:
            if (stage / name).is_symlink() or not (stage / name).is_file():
                raise RuntimeError(f"{name} is not a regular file: a result set holds files only")
            with open(stage / name, "rb") as f:
                os.fsync(f.fileno())
        record = {
            "schema": RECORD_SCHEMA,
            "command": self.command,
            "files": self._files,
            "sha256": {name: _file_sha256(stage / name) for name in self._files},
        }
        (stage / RECORD).write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
        with open(stage / RECORD, "rb") as f:
            os.fsync(f.fileno())
        if self._previous is None:
            if t.exists():
                raise OutputError(f"{t} appeared while the results were computed; nothing was written")
            os.rename(stage, t)
            self._stage = None
        else:
            self._check_unchanged(self._previous)  # the user may have replaced a result during the run
            self._carry_foreign(stage, t)
            self._journal.add(stage.name + ".old")  # the old set's name if `_exchange` needs two renames
            _exchange(stage, t)
            shutil.rmtree(stage)  # the old set: its foreign entries live on, hard-linked into the new one
            self._stage = None
        self._release()

    def _carry_foreign(self, stage: Path, t: Path) -> None:
        """Hard-link every entry of the old folder that rollersim did not write into the new set."""
        new = {*self._files, RECORD}
        for entry in sorted(t.iterdir()):
            if entry.name in self._previous:
                if entry.name not in new:
                    self.removed.append(entry.name)
                continue
            if entry.name in new:
                raise OutputError(
                    f"{t / entry.name} was not written by rollersim and a new result has its name; "
                    "move it away or choose another --out"
                )
            try:
                if entry.is_dir() and not entry.is_symlink():
                    shutil.copytree(entry, stage / entry.name, symlinks=True, copy_function=os.link)
                elif entry.is_symlink():
                    os.symlink(os.readlink(entry), stage / entry.name)
                else:
                    os.link(entry, stage / entry.name)
            except OSError as exc:
                raise OutputError(
                    f"{t}: cannot keep {entry.name} across the update ({_os_reason(exc)}); nothing was written"
                ) from exc
            self.kept.append(entry.name)

    def _abort(self) -> None:
        if self._stage is not None:
            shutil.rmtree(self._stage, ignore_errors=True)
            self._stage = None
        self._release()

    def _release(self) -> None:
        if self._lock_cm is not None:
            cm, self._lock_cm = self._lock_cm, None
            cm.__exit__(None, None, None)


def _os_reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


@contextmanager
def output_file(
    path: str | os.PathLike,
    *,
    expected_bytes: int = 0,
    replaceable: bool | Callable[[Path], bool] = False,
) -> Iterator[Path]:
    """One file written as a transaction: yields the staged path, renamed onto `path` on success.

    The staged file is created empty beside `path` (so that the final ``os.replace`` is a rename within
    one file system, which is atomic), with the suffix of `path`, and with the permissions a plain
    ``open()`` would give (0o666 less the umask). Missing parent folders are created. On normal exit it is
    flushed to disk and renamed onto `path`; on any exception (``KeyboardInterrupt`` included) it is
    deleted and `path` is untouched. A lock refuses a second writer of `path` at once (module notes).

    Parameters
    ----------
    path : path
        The file to write; a symbolic link is followed (the file it points to is replaced, the link stays).
    expected_bytes : int
        Estimated size, checked against the free space before the computation.
    replaceable : bool or callable
        Whether an existing file at `path` may be replaced: False (refuse it), True (replace it whoever
        wrote it: for API writers, whose caller named the path as for ``open(path, "w")``), or
        ``replaceable(path) -> bool``, telling whether rollersim wrote it (for a command's ``--out``).

    Yields
    ------
    pathlib.Path
        The staged file; the writer may overwrite it but must not move it.

    Raises
    ------
    OutputError
        Before the block, if `path` is a folder, is being written by another run, exists and may not be
        replaced, or its folder cannot be written or lacks the space; after it, if writing failed.
    """
    target = _resolve(path)
    if target.is_dir():
        raise OutputError(f"{target} is a folder; give a file name for --out")
    parent = _writable_parent(target)
    with _lock(target) as journal:
        _remove_leftovers(target, journal)
        if target.exists() and not (replaceable if isinstance(replaceable, bool) else replaceable(target)):
            raise OutputError(f"{target} exists and was not written by rollersim; refusing to replace it")
        _check_space(parent, expected_bytes, target)
        stage = parent / journal.staging_name(target.suffix)
        try:
            # O_EXCL makes a (48-bit random) name clash an error rather than a clobbered file.
            os.close(os.open(stage, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except OSError as exc:
            raise OutputError(f"{target}: the folder {parent} is not writable ({_os_reason(exc)})") from None
        try:
            yield stage
            # Without fsync a crash after the rename can leave an empty file under the final name; the commit is
            # not interrupted halfway.
            with interrupt.committing():
                with open(stage, "rb") as f:
                    os.fsync(f.fileno())
                os.replace(stage, target)
        except OSError as exc:
            stage.unlink(missing_ok=True)
            if isinstance(exc, OutputError):
                raise
            raise OutputError(f"{target}: writing failed ({_os_reason(exc)}); nothing was written") from exc
        except BaseException:
            stage.unlink(missing_ok=True)
            raise


def atomic_write_text(path: str | os.PathLike, text: str, *, encoding: str = "utf-8") -> Path:
    """Write `text` to `path` (`output_file`, replacing any file there), with LF line endings on every OS.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; parent folders are created.
    text : str
        The whole content.
    encoding : str
        Text encoding.

    Returns
    -------
    pathlib.Path
        `path`.
    """
    with output_file(path, replaceable=True) as staged:
        staged.write_text(text, encoding=encoding, newline="\n")
    return Path(path)


def write_csv_rows(path: str | os.PathLike, rows: list[dict]) -> Path:
    """Write `rows` (dicts) as a CSV table to `path` (`output_file`, replacing any file there).

    The columns are every key of the rows, in the order they first appear; a row without a key leaves its
    cell empty.
    """
    import csv  # noqa: PLC0415  (only the writers of tables need it)

    keys = list(dict.fromkeys(k for r in rows for k in r))
    with output_file(path, replaceable=True) as staged, open(staged, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    return Path(path)


def atomic_output(path: str | os.PathLike):
    """Deprecated name (rollersim 0.1's ``rollersim.io``) of ``output_file(path, replaceable=True)``."""
    return output_file(path, replaceable=True)
