"""Results as one transaction: refusals before the work, kills at every stage, concurrency, full disks."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import xarray as xr

from rollersim.core.outputs import RECORD, OutputError, OutputSet, output_file

REPO = Path(__file__).resolve().parents[2]


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def _write_set(target: Path, files: dict[str, str]) -> OutputSet:
    with OutputSet(target, command="test") as out:
        for name, text in files.items():
            out.path(name).write_text(text)
    return out


def test_new_set_appears_whole_with_its_record(tmp_path):
    _write_set(tmp_path / "d", {"a.nc": "1", "b.png": "2"})
    assert _names(tmp_path / "d") == [RECORD, "a.nc", "b.png"]
    assert json.loads((tmp_path / "d" / RECORD).read_text())["files"] == ["a.nc", "b.png"]
    assert _names(tmp_path) == ["d"]  # no lock file, no staging folder left beside it


def test_replacing_a_set_removes_only_its_own_files(tmp_path):
    d = tmp_path / "d"
    _write_set(d, {"a.nc": "old", "old.csv": "old"})
    (d / "NOTES.txt").write_text("mine")
    (d / "build").mkdir()
    (d / "build" / "x.o").write_text("object")
    out = _write_set(d, {"a.nc": "new"})
    assert _names(d) == [RECORD, "NOTES.txt", "a.nc", "build"]
    assert (d / "a.nc").read_text() == "new"
    assert (d / "NOTES.txt").read_text() == "mine"
    assert (d / "build" / "x.o").read_text() == "object"
    assert out.removed == ["old.csv"]
    assert sorted(out.kept) == ["NOTES.txt", "build"]


@pytest.mark.parametrize(
    "setup",
    [
        lambda d: (d.mkdir(), (d / "thesis.tex").write_text("x")),
        lambda d: (d.mkdir(), (d / "thesis.tex").write_text("x"), (d / "export.json").write_text("{}")),
        lambda d: (d.mkdir(), (d / "controlled.nc").mkdir()),
        lambda d: (d.mkdir(), (d / RECORD).write_text("not json"), (d / "thesis.tex").write_text("x")),
    ],
    ids=["foreign-file", "fake-export-json", "dir-where-a-result-goes", "corrupt-record"],
)
def test_folder_with_foreign_files_is_refused_before_the_work(tmp_path, setup):
    d = tmp_path / "d"
    setup(d)
    before = {p: p.stat().st_mtime_ns for p in d.rglob("*")}
    worked = []
    with pytest.raises(OutputError, match="rollersim did not write"), OutputSet(d, command="test"):
        worked.append(True)
    assert not worked  # refused on entry, before any computation
    assert {p: p.stat().st_mtime_ns for p in d.rglob("*")} == before
    assert _names(tmp_path) == ["d"]


def test_a_file_where_the_folder_goes_is_refused(tmp_path):
    (tmp_path / "out").write_text("x")
    with pytest.raises(OutputError, match="is not a folder"), OutputSet(tmp_path / "out", command="test"):
        pass
    assert (tmp_path / "out").read_text() == "x"


def test_a_new_result_named_like_a_foreign_file_is_refused(tmp_path):
    d = tmp_path / "d"
    _write_set(d, {"a.nc": "old"})
    (d / "b.nc").write_text("user's")
    with pytest.raises(OutputError, match=r"b\.nc was not written by rollersim"):
        _write_set(d, {"b.nc": "new"})
    assert (d / "b.nc").read_text() == "user's"
    assert (d / "a.nc").read_text() == "old"
    assert _names(tmp_path) == ["d"]


def test_an_error_during_the_work_leaves_the_old_set(tmp_path):
    d = tmp_path / "d"
    _write_set(d, {"a.nc": "old"})

    def work_that_fails(out: OutputSet) -> None:
        out.path("a.nc").write_text("new")
        raise ZeroDivisionError

    with pytest.raises(ZeroDivisionError), OutputSet(d, command="test") as out:
        work_that_fails(out)
    assert (d / "a.nc").read_text() == "old"
    assert _names(tmp_path) == ["d"]


def test_a_second_writer_is_refused_while_the_first_holds_the_lock(tmp_path):
    d = tmp_path / "d"
    with OutputSet(d, command="test") as out:
        out.path("a").write_text("1")
        with pytest.raises(OutputError, match="another rollersim run is writing it"), OutputSet(d, command="test"):
            pass
    assert _names(d) == [RECORD, "a"]


# --- kills at every stage ------------------------------------------------------------------------------

KILLER = textwrap.dedent(
    """
    import os, signal, sys
    from pathlib import Path
    from rollersim.core import outputs
    target, stage = Path(sys.argv[1]), sys.argv[2]
    die = lambda: os.kill(os.getpid(), signal.SIGKILL)
    if stage == "before-exchange":
        outputs._exchange = lambda a, b: die()
    if stage == "after-exchange":
        real = outputs._exchange
        outputs._exchange = lambda a, b: (real(a, b), die())
    with outputs.OutputSet(target, command="test") as out:
        out.path("a.nc").write_text("new")
        if stage == "mid-write":
            with open(out.path("b.nc"), "w") as f:
                f.write("half")
                f.flush()
                die()
        out.path("b.nc").write_text("new")
        if stage == "before-commit":
            die()
    """
)


@pytest.mark.parametrize("stage", ["mid-write", "before-commit", "before-exchange", "after-exchange"])
def test_kill_at_every_stage_leaves_old_or_new_set_and_the_next_run_cleans_up(tmp_path, stage):
    d = tmp_path / "d"
    _write_set(d, {"a.nc": "old", "b.nc": "old"})
    proc = subprocess.run([sys.executable, "-c", KILLER, str(d), stage], capture_output=True, check=False)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    contents = {(d / n).read_text() for n in ("a.nc", "b.nc")}
    assert contents in ({"old"}, {"new"})  # never a mix
    assert contents == ({"new"} if stage == "after-exchange" else {"old"})
    assert len(_names(tmp_path)) > 1  # the killed run's staging folder and lock file are still there
    _write_set(d, {"a.nc": "next"})
    assert _names(tmp_path) == ["d"]
    assert _names(d) == [RECORD, "a.nc"]


def test_what_a_killed_single_file_write_leaves_inside_a_set_is_removed(tmp_path):
    d = tmp_path / "d"
    _write_set(d, {"a.nc": "old"})
    killer = "import os, sys\nfrom rollersim.core.outputs import output_file\n" + textwrap.dedent(
        """
        with output_file(sys.argv[1], replaceable=True) as staged:
            staged.write_bytes(b"x" * 100)
            os.kill(os.getpid(), 9)
        """
    )
    proc = subprocess.run([sys.executable, "-c", killer, str(d / "notes.csv")], capture_output=True, check=False)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert len(_names(d)) == 4  # its staged file and its lock file, under the single writer's names
    _write_set(d, {"a.nc": "new"})
    assert _names(d) == [RECORD, "a.nc"]


# --- single files ----------------------------------------------------------------------------------


def test_output_file_refuses_a_foreign_file_and_replaces_its_own(tmp_path):
    p = tmp_path / "run.nc"
    p.write_text("user's")
    with pytest.raises(OutputError, match="not written by rollersim"), output_file(p):
        pass
    assert p.read_text() == "user's"
    with output_file(p, replaceable=lambda path: True) as tmp:
        tmp.write_text("new")
    assert p.read_text() == "new"
    assert _names(tmp_path) == ["run.nc"]
    (tmp_path / "dir.nc").mkdir()
    with pytest.raises(OutputError, match="is a folder"), output_file(tmp_path / "dir.nc"):
        pass


# --- file-system faults: a full disk and a read-only folder (small tmpfs mounts) -----------------------


@contextlib.contextmanager
def _tmpfs(mnt: Path, options: str):
    """A tmpfs mounted on `mnt` (needs mount privileges: root, as in the project's CI)."""
    mnt.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(mnt)], capture_output=True, check=False)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({proc.stderr.decode().strip()}): file-system faults need one")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], check=True)


@pytest.fixture
def small_tmpfs(tmp_path):
    """A 64 KiB file system: a full disk."""
    with _tmpfs(tmp_path / "mnt", "size=64k") as mnt:
        yield mnt


def test_full_disk_refused_up_front_by_the_size_estimate(small_tmpfs):
    worked = []
    with pytest.raises(OutputError, match="free"), OutputSet(small_tmpfs / "d", command="t", expected_bytes=10**6):
        worked.append(True)
    assert not worked
    assert _names(small_tmpfs) == []


def test_full_disk_while_writing_leaves_nothing_and_keeps_the_old_set(small_tmpfs):
    d = small_tmpfs / "d"
    _write_set(d, {"a.nc": "old"})
    with pytest.raises(OSError, match="No space left"), OutputSet(d, command="t") as out:
        out.path("a.nc").write_bytes(b"x" * 200_000)
    assert (d / "a.nc").read_text() == "old"
    assert _names(small_tmpfs) == ["d"]


def test_cli_on_a_full_disk_exits_2_in_one_line(small_tmpfs):
    proc = subprocess.run(
        _simulate_cmd("--tmax", "60", "--out", str(small_tmpfs / "o")),
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines()[-1].startswith("rollersim: error:")
    assert _names(small_tmpfs) == []


def test_read_only_folder_refused_before_the_work(tmp_path):
    with _tmpfs(tmp_path / "ro", "ro,size=64k") as ro:
        worked = []
        with pytest.raises(OutputError, match="not writable"), OutputSet(ro / "d", command="t"):
            worked.append(True)
        assert not worked


# --- whole commands: concurrent runs, signals ------------------------------------------------------


def _simulate_cmd(*args: str) -> list[str]:
    # The synthetic load: these tests are about the transaction, not the load (seconds, not a turbine run).
    return [sys.executable, "-m", "rollersim.cli.app", "simulate", "--load", "synthetic", *args]


def test_concurrent_runs_on_one_target_never_mix_their_files(tmp_path):
    out = tmp_path / "o"
    procs = [
        subprocess.Popen(
            _simulate_cmd("--seed", str(seed), "--tmax", "300", "--out", str(out)),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for seed in range(4)
    ]
    results = [(p.wait(), p.stderr.read()) for p in procs]
    for p in procs:
        p.stdout.close()
        p.stderr.close()
    ok = [rc for rc, _ in results if rc == 0]
    refused = [err for rc, err in results if rc == 2]
    assert len(ok) + len(refused) == 4, results
    assert ok, results
    assert all("another rollersim run is writing it" in err for err in refused), refused
    labels = set()
    for name in ("controlled.nc", "uncontrolled.nc"):
        with xr.open_dataset(out / name, engine="scipy") as ds:
            labels.add(ds.attrs["load_label"])
    assert len(labels) == 1, labels  # both files come from the same run (the same seed)
    assert _names(tmp_path) == ["o"]


def _wait_for(proc: subprocess.Popen, text: str, timeout: float = 60) -> None:
    end = time.monotonic() + timeout
    seen = ""
    while time.monotonic() < end:
        line = proc.stderr.readline()
        seen += line
        if text in line:
            return
        if not line and proc.poll() is not None:
            break
    raise AssertionError(f"{text!r} never appeared: {seen}")


@pytest.fixture
def sigint_not_ignored():
    """A shell's background job runs with SIGINT ignored, and its children inherit that: undo it here."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@pytest.mark.usefixtures("sigint_not_ignored")
@pytest.mark.parametrize(("sig", "rc"), [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGKILL, -9)])
def test_signal_mid_run_leaves_the_old_set(tmp_path, sig, rc):
    out = tmp_path / "o"
    subprocess.run(_simulate_cmd("--tmax", "60", "--out", str(out)), check=True, capture_output=True)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    # The VM backend makes a long record last seconds, so that the signal lands mid-computation.
    proc = subprocess.Popen(
        _simulate_cmd("--tmax", "20000", "--backend", "vm", "--seed", "3", "--out", str(out)),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait_for(proc, "uncontrolled: 25% ")
        proc.send_signal(sig)
        err = proc.communicate(timeout=60)[1]
    finally:
        proc.kill()
        proc.stdout.close()
        proc.stderr.close()
    assert proc.returncode == rc, err
    if sig != signal.SIGKILL:
        assert err.strip().splitlines()[-1].startswith("rollersim: interrupted")
        assert "Traceback" not in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    subprocess.run(_simulate_cmd("--tmax", "60", "--seed", "1", "--out", str(out)), check=True, capture_output=True)
    assert _names(tmp_path) == ["o"]  # whatever the killed run left beside the target is gone
    assert sorted(os.listdir(out)) == sorted(before)
