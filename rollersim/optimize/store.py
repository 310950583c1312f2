"""A resumable result store for sweeps: one file per finished task, refusing to mix different sweeps.

Layout of a store folder::

    store.json          what the results are of (model version, kernel, load, grid, ...): `identity`
    tasks/00042.npz     the results of task 42 (cases 42·T … 42·T + T − 1 in grid order), its key and checksum
    .lock               held (filelock's lock_descriptor) by the one sweep writing the store

A task file is staged under a temporary name and renamed into place (`rollersim.core.outputs.output_file`), so a
sweep killed at any instant (SIGKILL included) leaves only whole task files: running it again computes
exactly the missing tasks. Since every case gives the same bits whichever task, block or worker
computes it (`rollersim.kernel.batched`), a resumed sweep equals an uninterrupted one bit for bit.

A store is opened only by a sweep of the same identity; otherwise it is refused with what differs
(another model derivation, kernel, load, grid, …). Each task file is verified before it is used, as the
artefacts are: it carries the key of what it was computed for (`rollersim.optimize.sweep.task_keys`: the
sweep's identity, the task's design points and parameters) and the sha256 of its contents. A file that
fails (truncated, edited, another task's or another sweep's, e.g. moved here or left in a store whose
store.json was deleted) is not used: `Store.scan` reports it and the sweep computes the task again.
"""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from filelock import lock_descriptor

from rollersim.core.outputs import atomic_write_text, output_file, remove_leftovers_in
from rollersim.core.validation import UserError

SCHEMA = 1
KIND = "rollersim-sweep-store"
#: The per-case result arrays of a task file.
FIELDS = ("sigma_q", "mean_q", "max_abs_theta", "rotations", "diverged")
#: What `np.load` raises on a truncated or foreign file (a damaged zip is not an OSError).
_UNREADABLE = (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile)


class StoreError(UserError, ValueError):
    """A store folder cannot be used for this sweep; the message says why."""


def _short(value) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= 60 else text[:57] + "..."


def differences(old: dict, new: dict, prefix: str = "") -> list[str]:
    """The fields in which two identities differ, as ``field: old -> new`` lines (nested keys dotted)."""
    out = []
    for key in sorted(set(old) | set(new)):
        name = f"{prefix}{key}"
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += differences(a, b, name + ".")
        elif a != b:
            out.append(f"{name}: {_short(a)} -> {_short(b)}")
    return out


class Store:
    """An open store (use as a context manager: it holds the store's lock).

    Parameters
    ----------
    path : path
        The store folder; created when missing.
    identity : dict
        JSON-serialisable description of the sweep; must equal that of an existing store.
    n_tasks : int
        Number of tasks of the sweep.
    fields : tuple of str
        The per-case result arrays of a task file (default `FIELDS`, the 2-DOF sweep's; the coupled turbine's
        are `rollersim.optimize.coupled.FIELDS`).
    """

    def __init__(self, path: str | os.PathLike, identity: dict, n_tasks: int, fields: tuple[str, ...] = FIELDS):
        self.fields = tuple(fields)
        self.path = Path(path)
        self.identity = json.loads(json.dumps(identity, sort_keys=True))  # canonical: as it reads back
        self.n_tasks = int(n_tasks)
        self._fd: int | None = None

    def __enter__(self) -> Store:
        p = self.path
        if p.exists() and not p.is_dir():
            raise StoreError(f"store {p} exists and is not a folder; choose another --store")
        meta = p / "store.json"
        # A store killed before its store.json holds only what __enter__ creates first.
        if p.is_dir() and not meta.is_file() and {e.name for e in p.iterdir()} - {"tasks", ".lock"}:
            raise StoreError(f"{p} is not a rollersim sweep store (no store.json); choose another --store")
        try:
            (p / "tasks").mkdir(parents=True, exist_ok=True)
            self._fd = os.open(p / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise StoreError(f"store {p} cannot be created ({exc.strerror or exc})") from None
        if not lock_descriptor(self._fd, blocking=False):  # flock on POSIX, LockFileEx on Windows
            os.close(self._fd)
            self._fd = None
            raise StoreError(f"store {p} is in use by another sweep; wait for it or choose another --store") from None
        if meta.is_file():
            try:
                old = json.loads(meta.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                self._release()
                raise StoreError(f"store {p}: store.json is unreadable ({exc})") from None
            if old.get("kind") != KIND or old.get("schema") != SCHEMA:
                self._release()
                raise StoreError(
                    f"store {p} has schema {old.get('schema')!r} of {old.get('kind')!r}; expected {SCHEMA}"
                )
            diff = differences(old.get("identity", {}), self.identity)
            if old.get("n_tasks") != self.n_tasks:
                diff.append(f"n_tasks: {old.get('n_tasks')} -> {self.n_tasks}")
            if diff:
                self._release()
                raise StoreError(
                    f"store {p} holds another sweep's results, refusing to mix them; it differs in "
                    + "; ".join(diff)
                    + ". Use another --store, or delete this one to start afresh"
                )
        else:
            record = {"kind": KIND, "schema": SCHEMA, "n_tasks": self.n_tasks, "identity": self.identity}
            atomic_write_text(meta, json.dumps(record, indent=1, sort_keys=True) + "\n")
        # A task file a killed sweep was writing is a hidden staged file with its lock file (`output_file`).
        remove_leftovers_in(p / "tasks")
        return self

    def __exit__(self, *exc) -> None:
        self._release()

    def _release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def task_path(self, i: int) -> Path:
        """File of task `i`."""
        return self.path / "tasks" / f"{i:05d}.npz"

    def scan(self, keys: Sequence[str]) -> tuple[set[int], list[tuple[Path, str]]]:
        """Which tasks the store holds, verified (`read`).

        Parameters
        ----------
        keys : sequence of str
            The key of each task of the sweep (`rollersim.optimize.sweep.task_keys`), ``len(keys) == n_tasks``.

        Returns
        -------
        done : set of int
            The tasks whose file is whole and was computed for this task of this sweep.
        rejected : list of (pathlib.Path, str)
            The task files that exist but fail, with why (they are to be computed again, never used).
        """
        done, rejected = set(), []
        for i, key in enumerate(keys):
            if not os.path.lexists(self.task_path(i)):
                continue
            _, why = self.read(i, key)
            if why is None:
                done.add(i)
            else:
                rejected.append((self.task_path(i), why))
        return done, rejected

    def write(self, i: int, results: dict[str, np.ndarray], key: str) -> None:
        """Store task `i`'s results atomically, with `key` (what they were computed for) and their checksum."""
        arrays = {k: np.asarray(results[k]) for k in self.fields}
        with output_file(self.task_path(i), replaceable=True) as staged, open(staged, "wb") as f:
            np.savez(f, **arrays, key=np.str_(key), sha256=np.str_(_checksum(key, arrays)))

    def read(self, i: int, key: str) -> tuple[dict[str, np.ndarray] | None, str | None]:
        """Task `i`'s results if its file is whole and holds task `key`; else None and why not.

        Returns
        -------
        results : dict of numpy.ndarray or None
            The arrays of `fields`.
        why : str or None
            Why the file cannot be used: missing, unreadable, damaged, or computed for something else.
        """
        path = self.task_path(i)
        if not path.is_file():
            return None, "is missing" if not os.path.lexists(path) else "is not a file"
        try:
            with np.load(path) as data:
                names = set(data.files)
                if "key" not in names or "sha256" not in names:
                    return None, "has no key nor checksum (an older rollersim wrote it)"
                stored_key, digest = str(data["key"]), str(data["sha256"])
                arrays = {k: data[k] for k in self.fields}
        except _UNREADABLE:
            return None, "is unreadable (truncated, or not a task file)"
        if _checksum(stored_key, arrays) != digest:
            return None, "is damaged (its contents do not match their checksum)"
        if stored_key != key:
            return None, "was computed for other cases or another sweep"
        return arrays, None


def _checksum(key: str, arrays: dict[str, np.ndarray]) -> str:
    """sha256 of a task file's contents: its key and each field's name, type, shape and bytes."""
    h = hashlib.sha256(key.encode())
    for k, value in arrays.items():
        a = np.ascontiguousarray(value)
        h.update(f"\0{k}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()
