"""`rollersim.core.outputs` off Linux: the portable lock and the two-rename swap when renameat2 is unavailable."""

from __future__ import annotations

import ast
import errno
import json
from pathlib import Path

import pytest

import rollersim
from rollersim.core import outputs
from rollersim.core.outputs import RECORD, OutputError, OutputSet


def _write_set(target: Path, files: dict[str, str]) -> None:
    with OutputSet(target, command="test") as out:
        for name, text in files.items():
            out.path(name).write_text(text)


def _replace_twice_and_check(tmp_path: Path) -> None:
    """A new set, then a set replacing it: the new files, the record, a user's file kept, nothing beside it."""
    d = tmp_path / "d"
    _write_set(d, {"a.nc": "old", "b.nc": "old"})
    (d / "notes.txt").write_text("mine")
    _write_set(d, {"a.nc": "new"})
    assert sorted(p.name for p in d.iterdir()) == sorted([RECORD, "a.nc", "notes.txt"])
    assert (d / "a.nc").read_text() == "new"
    assert (d / "notes.txt").read_text() == "mine"
    assert json.loads((d / RECORD).read_text())["files"] == ["a.nc"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]  # no staging folder, no .old, no lock file


def test_the_swap_falls_back_to_two_renames_off_linux(tmp_path, monkeypatch):
    # Not Linux (macOS, Windows): renameat2 is never looked up; a CDLL call would fail the test.
    monkeypatch.setattr(outputs.sys, "platform", "darwin")
    monkeypatch.setattr(outputs.ctypes, "CDLL", lambda *a, **k: pytest.fail("ctypes.CDLL called off Linux"))
    _replace_twice_and_check(tmp_path)


def test_the_swap_falls_back_when_the_c_library_has_no_renameat2(tmp_path, monkeypatch):
    class NoRenameat2:  # a libc before glibc 2.28 (or musl before 1.2.?): no such symbol
        def __init__(self, *args, **kwargs):
            pass

    monkeypatch.setattr(outputs.sys, "platform", "linux")
    monkeypatch.setattr(outputs.ctypes, "CDLL", NoRenameat2)
    _replace_twice_and_check(tmp_path)


@pytest.mark.parametrize("err", [errno.EINVAL, errno.ENOSYS, errno.ENOTSUP])
def test_the_swap_falls_back_when_the_kernel_or_filesystem_refuses_the_exchange(tmp_path, monkeypatch, err):
    class Refusing:  # renameat2 exists but the kernel (ENOSYS) or the filesystem (EINVAL, ENOTSUP) cannot swap
        def __init__(self, *args, **kwargs):
            pass

        def renameat2(self, *args):
            calls.append(args)
            return -1

    calls = []
    monkeypatch.setattr(outputs.sys, "platform", "linux")
    monkeypatch.setattr(outputs.ctypes, "CDLL", Refusing)
    monkeypatch.setattr(outputs.ctypes, "get_errno", lambda: err)
    _replace_twice_and_check(tmp_path)
    assert calls, "the exchange was tried first"


def test_another_error_of_the_exchange_is_not_hidden_by_the_fallback(tmp_path, monkeypatch):
    class Failing:
        def __init__(self, *args, **kwargs):
            pass

        def renameat2(self, *args):
            return -1

    d = tmp_path / "d"
    _write_set(d, {"a.nc": "old"})
    monkeypatch.setattr(outputs.sys, "platform", "linux")
    monkeypatch.setattr(outputs.ctypes, "CDLL", Failing)
    monkeypatch.setattr(outputs.ctypes, "get_errno", lambda: errno.EACCES)
    with pytest.raises(OSError, match="Permission denied"):
        _write_set(d, {"a.nc": "new"})
    assert (d / "a.nc").read_text() == "old"


def test_a_second_writer_is_refused_through_the_portable_lock(tmp_path):
    d = tmp_path / "d"
    with OutputSet(d, command="test") as out:
        out.path("a").write_text("1")
        with pytest.raises(OutputError, match="another rollersim run is writing it"), OutputSet(d, command="test"):
            pass


def test_no_module_imports_fcntl():
    """fcntl exists on POSIX only: every lock goes through filelock (`filelock.lock_descriptor`)."""
    root = Path(rollersim.__file__).parent
    users = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            names += [node.module] if isinstance(node, ast.ImportFrom) and node.module else []
            if "fcntl" in names:
                users.append(str(path.relative_to(root)))
    assert users == []
