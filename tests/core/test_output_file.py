"""The single-file writer of `rollersim.core.outputs`: staged beside the target, renamed in one step."""

import os
import signal
import subprocess
import sys
import textwrap
import warnings

import pytest
from filelock import lock_descriptor

from rollersim.core.outputs import OutputError, atomic_write_text, output_file, remove_leftovers_in


def test_atomic_write_text_creates_parents_and_leaves_nothing_else(tmp_path):
    path = tmp_path / "a" / "b" / "out.txt"
    assert atomic_write_text(path, "x\ny\n") == path
    assert path.read_bytes() == b"x\ny\n"
    assert [p.name for p in path.parent.iterdir()] == ["out.txt"]  # no staged file, no lock file


def test_output_file_stages_beside_the_target(tmp_path):
    path = tmp_path / "fig.png"
    with output_file(path, replaceable=True) as staged:
        assert staged.parent == path.parent
        assert staged != path
        assert staged.suffix == ".png"  # for writers that infer the format from the name
        assert staged.exists()
        assert not path.exists()  # nothing under the final name until the block succeeds
        staged.write_bytes(b"data")
    assert path.read_bytes() == b"data"
    assert not staged.exists()


def write_half_then_fail(path, error):
    with output_file(path, replaceable=True) as staged:
        staged.write_text("half")
        raise error


def test_failure_leaves_no_file(tmp_path):
    path = tmp_path / "out.txt"
    with pytest.raises(RuntimeError, match="disk on fire"):
        write_half_then_fail(path, RuntimeError("disk on fire"))
    assert list(tmp_path.iterdir()) == []


def test_failure_keeps_old_version(tmp_path):
    path = tmp_path / "out.txt"
    atomic_write_text(path, "old")
    with pytest.raises(KeyboardInterrupt):
        write_half_then_fail(path, KeyboardInterrupt())
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_replaces_and_follows_umask(tmp_path):
    path = tmp_path / "out.txt"
    atomic_write_text(path, "old")
    atomic_write_text(path, "new")
    assert path.read_text() == "new"
    umask = os.umask(0)
    os.umask(umask)
    # Like a plain open(): not the 0600 a mkstemp file would keep.
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask


def test_a_second_writer_of_the_same_file_is_refused(tmp_path):
    path = tmp_path / "out.txt"
    with output_file(path, replaceable=True) as staged:
        staged.write_text("first")
        with pytest.raises(OutputError, match="another rollersim run is writing it"), output_file(path):
            pass
    assert path.read_text() == "first"


KILLED = textwrap.dedent(
    """
    import os, signal, sys
    from rollersim.core.outputs import output_file
    with output_file(sys.argv[1], replaceable=True) as staged:
        staged.write_text("half")
        os.kill(os.getpid(), signal.SIGKILL)
    """
)


def _killed_write(path):
    proc = subprocess.run([sys.executable, "-c", KILLED, str(path)], capture_output=True, check=False)
    assert proc.returncode == -signal.SIGKILL, proc.stderr


def test_what_a_killed_write_leaves_is_removed_by_the_next_write_and_in_a_folder(tmp_path):
    path = tmp_path / "out.nc"
    _killed_write(path)
    left = sorted(p.name for p in tmp_path.iterdir())
    assert len(left) == 2, left  # the staged file and the lock file, under rollersim's names
    assert not path.exists()
    atomic_write_text(path, "whole")
    assert [p.name for p in tmp_path.iterdir()] == ["out.nc"]

    _killed_write(path)
    (tmp_path / ".notes.rollersim.txt").write_text("not a leftover")
    assert len(remove_leftovers_in(tmp_path)) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == [".notes.rollersim.txt", "out.nc"]
    assert path.read_text() == "whole"


def test_a_held_lock_file_is_not_removed(tmp_path):
    lock = tmp_path / ".out.txt.rollersim.lock"
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        lock_descriptor(fd)  # as a live writer holds it
        assert remove_leftovers_in(tmp_path) == []
        assert lock.exists()
    finally:
        os.close(fd)
    assert remove_leftovers_in(tmp_path) == [lock]
    assert list(tmp_path.iterdir()) == []


def test_deprecated_rollersim_io_still_writes(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import rollersim.io  # noqa: PLC0415  (the 0.1 path, forwarded to rollersim.core.outputs)

    path = tmp_path / "old.txt"
    path.write_text("a user's")
    rollersim.io.atomic_write_text(path, "text")
    assert path.read_text() == "text"
    with rollersim.io.atomic_output(path) as staged:  # replaces whatever is there, as in 0.1
        staged.write_text("again")
    assert path.read_text() == "again"
    assert [p.name for p in tmp_path.iterdir()] == ["old.txt"]
