"""Stores and caches are verified like the artefacts; sizes are checked first; the output target is the user's.

Issue 15, points 5 and 6: a sweep store's task files and the cached turbine loads carry their key and
checksum and are recomputed (one warning) when they fail; a sweep too large for the memory or the disk is
refused before any work; ``--out`` given as a symbolic link is followed; nothing a user made in or beside
a result set is deleted, even under a name that looks like rollersim's.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from scipy.io import netcdf_file

from rollersim.blade import params
from rollersim.cli.app import main
from rollersim.core import validation
from rollersim.core.outputs import RECORD, OutputError, OutputSet, output_file
from rollersim.core.validation import InputError
from rollersim.loads.synthetic import synthetic_load
from rollersim.optimize import sweep as sw
from rollersim.optimize.problem import Problem
from rollersim.turbine import loads as wl

REPO = Path(__file__).resolve().parents[2]
T_END, DT = 30.0, 0.01  # 3 000 steps: the store's logic, not the physics


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def _load(seed: int = 0):
    blade = params.paper()
    return synthetic_load(T_END, DT, omega0=blade.omega0, Omega=blade.Omega, seed=seed)


@pytest.fixture(scope="module")
def problem():
    return Problem("paper", _load(0))


#: 2 x 3 x 4 = 24 cases in tasks of 5: five task files, the last one short.
GRID = sw.Grid((0.01, 0.03), (45.0,), (0.9, 0.95, 1.0), (0.0, 0.02, 0.04, 0.06))


@pytest.fixture
def small_tasks(monkeypatch):
    monkeypatch.setattr(sw, "TASK_CASES", 5)


def _same(a, b) -> bool:
    return all(np.array_equal(a[v].values, b[v].values, equal_nan=True) for v in a.data_vars)


def _sweep_warnings(*args, **kw):
    """Run a sweep; its result and the warnings it gave."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = sw.sweep(*args, progress=False, **kw)
    return result, [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]


@pytest.fixture
def reference(problem, tmp_path, small_tasks):
    """A finished store and its dataset."""
    store = tmp_path / "ref"
    return store, sw.sweep(problem, GRID, store, progress=False).dataset


def _copy_store(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


# --- the sweep store: each task file verified before it is used -------------------------------------------


def test_two_swapped_task_files_are_computed_again_not_used(problem, reference, tmp_path):
    ref_store, ref = reference
    st = _copy_store(ref_store, tmp_path / "s")
    a, b = st / "tasks" / "00000.npz", st / "tasks" / "00001.npz"
    a.rename(tmp_path / "x")
    b.rename(a)
    (tmp_path / "x").rename(b)
    res, warned = _sweep_warnings(problem, GRID, st)
    assert (res.reused, res.computed) == (3, 2)
    assert len(warned) == 1, warned  # one line for the sweep, naming both files
    assert "tasks/00000.npz was computed for other cases or another sweep" in warned[0]
    assert "tasks/00001.npz" in warned[0]
    assert _same(res.dataset, ref)
    again, warned = _sweep_warnings(problem, GRID, st)
    assert (again.reused, again.computed, warned) == (5, 0, [])  # the recomputed files verify


def test_an_edited_task_file_is_computed_again(problem, reference, tmp_path):
    ref_store, ref = reference
    st = _copy_store(ref_store, tmp_path / "s")
    path = st / "tasks" / "00001.npz"
    data = dict(np.load(path))
    data["sigma_q"] = data["sigma_q"] / 2  # the key and the checksum are kept: only the data change
    np.savez(path, **data)
    res, warned = _sweep_warnings(problem, GRID, st)
    assert (res.reused, res.computed) == (4, 1)
    assert warned == [
        f"store {st}: tasks/00001.npz is damaged (its contents do not match their checksum); "
        "computing that task again, not using the file"
    ]
    assert _same(res.dataset, ref)


def test_a_truncated_task_file_is_computed_again_from_the_command_line(tmp_path, capsys):
    out = tmp_path / "o"
    argv = ["sweep", "--mass-ratio", "0.02", "--freq-ratio", "0.9:1.0:4", "--mu", "0:0.06:20", "--tmax", "20",
            "--load", "synthetic", "--out", str(out), "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    first = xr.load_dataset(out / "sweep.nc", engine="scipy")
    task = Path(f"{out}.store") / "tasks" / "00001.npz"
    with open(task, "r+b") as f:
        f.truncate(300)
    capsys.readouterr()
    assert main(argv) == 0  # was: internal error (BadZipFile), naming no file
    cap = capsys.readouterr()
    assert cap.err.count("rollersim: warning:") == 1, cap.err
    assert f"{task.parent.parent}: tasks/00001.npz is unreadable (truncated, or not a task file)" in cap.err
    assert "(1 from the store" in cap.out
    assert "1 computed)" in cap.out
    assert _same(xr.load_dataset(out / "sweep.nc", engine="scipy"), first)


def test_a_store_without_store_json_is_reused_only_for_its_own_tasks(problem, reference, tmp_path, small_tasks):
    ref_store, ref = reference
    # Another sweep's tasks (seed 1) under a store whose store.json was deleted: none is used.
    other = tmp_path / "other"
    sw.sweep(Problem("paper", _load(1)), GRID, other, progress=False)
    (other / "store.json").unlink()
    res, warned = _sweep_warnings(problem, GRID, other)
    assert (res.reused, res.computed) == (0, 5)
    assert len(warned) == 1
    assert "5 task files cannot be used and their tasks are computed again" in warned[0]
    assert _same(res.dataset, ref)
    # This sweep's own tasks, store.json deleted: they prove what they are, and are used without a word.
    own = _copy_store(ref_store, tmp_path / "own")
    (own / "store.json").unlink()
    res, warned = _sweep_warnings(problem, GRID, own)
    assert (res.reused, res.computed, warned) == (5, 0, [])
    assert _same(res.dataset, ref)


def test_a_task_file_without_key_or_checksum_is_computed_again(problem, reference, tmp_path):
    ref_store, ref = reference
    st = _copy_store(ref_store, tmp_path / "s")
    path = st / "tasks" / "00002.npz"
    data = dict(np.load(path))
    np.savez(path, **{k: v for k, v in data.items() if k not in ("key", "sha256")})  # as rollersim 0.1 wrote it
    res, warned = _sweep_warnings(problem, GRID, st)
    assert (res.reused, res.computed) == (4, 1)
    assert len(warned) == 1
    assert "tasks/00002.npz has no key nor checksum" in warned[0]
    assert _same(res.dataset, ref)


def test_the_task_key_covers_the_parameters_behind_the_design_values(problem, small_tasks):
    ident = sw.identity(problem, GRID)
    cases = GRID.cases()
    P = sw.parameter_matrix(problem, cases)
    F = problem.load.f0
    tasks = sw._tasks(GRID.n_cases)
    keys = sw.task_keys(ident, cases, P, F, tasks)
    assert len(set(keys)) == len(tasks)  # each task its own key
    assert sw.task_keys(ident, cases, P, F, tasks) == keys  # deterministic
    P2 = P.copy()
    P2[0, 7] *= 1 + 1e-15  # case 7 is in task 1: a preset table changed under the same preset name
    changed = sw.task_keys(ident, cases, P2, F, tasks)
    assert [a == b for a, b in zip(keys, changed, strict=True)] == [True, False, True, True, True]
    F2 = F.copy()
    F2[100] += 1e-9
    assert not set(sw.task_keys(ident, cases, P, F2, tasks)) & set(keys)  # the load's samples: every task
    eps = {**ident, "friction": {"law": "smooth", "eps": 0.02}}
    assert not set(sw.task_keys(eps, cases, P, F, tasks)) & set(keys)


# --- cached turbine loads: verified, regenerated when damaged, never in the way --------------------------

SHORT = {"t": 2.0, "t_settle": 1.0}


def _cached_warnings(spec):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        path = wl.cached_loads(spec)
    return path, [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]


def test_a_cached_load_reads_back_to_its_checksum(counted_loads):
    spec = wl.LoadSpec(**SHORT)
    path, warned = _cached_warnings(spec)
    assert warned == []
    assert wl.unusable(path, spec.key()) is None
    with xr.open_dataset(path, engine="scipy", decode_times=False) as ds:
        assert ds.attrs[wl.CHECKSUM_ATTR] == wl.data_sha256(ds)
        assert ds.attrs["cache_key"] == spec.key()
    _, warned = _cached_warnings(spec)
    assert (len(counted_loads), warned) == (1, [])  # reused: verified, not regenerated


def test_corrupted_samples_in_a_cached_load_are_regenerated_not_used(counted_loads):
    spec = wl.LoadSpec(**SHORT)
    path = wl.cached_loads(spec)
    good = wl.turbine_load(spec).f0
    with netcdf_file(path, "a", mmap=False) as f:  # 20 samples of f0aero_1 scaled in place, nothing else
        v = f.variables["f0aero_1"]
        v[50:70] = v[50:70] * 3.0
    assert not np.array_equal(xr.load_dataset(path, engine="scipy")["f0aero_1"].values, good)
    path2, warned = _cached_warnings(spec)
    assert path2 == path
    assert warned == [
        f"cached turbine load {path} is damaged (its data do not match their checksum); generating it again"
    ]
    assert len(counted_loads) == 2
    np.testing.assert_array_equal(wl.turbine_load(spec).f0, good)  # the run is deterministic


def test_a_truncated_cached_load_is_regenerated_and_blocks_no_later_run(counted_loads):
    spec = wl.LoadSpec(**SHORT)
    path = wl.cached_loads(spec)
    with open(path, "r+b") as f:
        f.truncate(path.stat().st_size // 2)
    _, warned = _cached_warnings(spec)  # was: "exists and was not written by rollersim", at every later run
    assert warned == [
        f"cached turbine load {path} is unreadable (truncated, or not a NetCDF file); generating it again"
    ]
    _, warned = _cached_warnings(spec)
    assert (len(counted_loads), warned) == (2, [])
    assert wl.unusable(path, spec.key()) is None


def test_another_loads_file_under_this_key_is_regenerated(counted_loads):
    spec, other = wl.LoadSpec(**SHORT), wl.LoadSpec(**SHORT, seed=2)
    path, path_other = wl.cached_loads(spec), wl.cached_loads(other)
    shutil.copyfile(path_other, path)  # whole and checksummed, but the load of another seed
    _, warned = _cached_warnings(spec)
    assert warned == [f"cached turbine load {path} holds another load (its key is not this one's); generating it again"]
    assert len(counted_loads) == 3
    with xr.open_dataset(path, engine="scipy", decode_times=False) as ds:
        assert int(ds.attrs["seed"]) == spec.seed


def test_simulate_on_a_damaged_cached_load_warns_once_and_gives_the_undamaged_result(counted_loads, tmp_path, capsys):
    argv = ["simulate", "--tmax", "2", "--out", str(tmp_path / "o")]
    assert main(argv) == 0

    def eta_line(out: str) -> str:
        return next(line for line in out.splitlines() if line.startswith("reduction ratio eta"))

    eta = eta_line(capsys.readouterr().out)
    [path] = (tmp_path / "loads").glob("*.nc")
    with netcdf_file(path, "a", mmap=False) as f:
        v = f.variables["f0_1"]  # the part simulate takes by default (`rollersim.turbine.loads.DEFAULT_PART`)
        v[10:30] = v[10:30] * 3.0
    assert main(argv) == 0
    cap = capsys.readouterr()
    assert [line for line in cap.err.splitlines() if line.startswith("rollersim:")] == [
        f"rollersim: warning: cached turbine load {path} is damaged (its data do not match their checksum); "
        "generating it again"
    ]
    assert eta_line(cap.out) == eta


# --- sizes before a sweep starts --------------------------------------------------------------------------


@pytest.fixture
def machine_with_8_gib(monkeypatch):
    """`available_memory` as on a machine with 8 GiB free: the refusals below do not depend on this one."""
    monkeypatch.setattr(validation, "available_memory", lambda: 8 * 2**30)


def test_a_range_too_large_for_the_memory_is_refused_before_its_values_exist(machine_with_8_gib):
    with pytest.raises(InputError) as exc:
        sw.parse_values("mu", "0:0.08:1000000000")
    msg = str(exc.value)
    assert msg.startswith("mu = '0:0.08:1000000000' (1000000000 values, so at least 1000000000 cases) needs about ")
    assert msg.endswith("of memory, this machine has 8 GiB available: use fewer points for mu")
    assert len(sw.parse_values("mu", "0:0.08:1000")) == 1000  # a large but possible axis passes


def test_a_grid_too_large_for_the_memory_names_every_option_and_its_count(machine_with_8_gib):
    axes = [sw.parse_values(n, t) for n, t in (("freq_ratio", "0.85:1.05:100000"), ("mu", "0:0.08:100000"))]
    with pytest.raises(InputError) as exc:
        sw.Grid((0.01, 0.02, 0.03, 0.04), (45.0,), *axes)
    assert str(exc.value).startswith(
        "the sweep grid of 4 --mass-ratio x 1 --x0 x 100000 --freq-ratio x 100000 --mu values (40000000000 cases) "
        "needs about 18.6 TiB of memory, this machine has 8 GiB available: use fewer values"
    )


def test_a_huge_sweep_on_the_command_line_exits_2_in_one_line_without_allocating(tmp_path):
    # The case, in a child limited to 2 GiB of address space (so that a missing check fails with a
    # MemoryError instead of exhausting this machine) and told it has 8 GiB free.
    code = textwrap.dedent(
        """
        import resource, sys
        resource.setrlimit(resource.RLIMIT_AS, (2 * 2**30, 2 * 2**30))
        from rollersim.core import validation
        validation.available_memory = lambda: 8 * 2**30
        from rollersim.cli.app import main
        sys.exit(main(sys.argv[1:]))
        """
    )
    argv = ["sweep", "--load", "synthetic", "--mu", "0:0.08:1000000000", "--tmax", "20", "--no-progress",
            "--out", str(tmp_path / "o")]  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, check=False,
                          cwd=tmp_path, timeout=300)  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    # The command line bounds an axis's point count before its values exist (the memory check of
    # `parse_values`, which the API's callers meet, is tested below).
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(
        "rollersim: error: --mu = '0:0.08:1000000000': N = 1000000000 is outside the allowed range [1, 10001]"
    )
    assert _names(tmp_path) == []  # nothing written, no store


def test_the_record_length_enters_the_memory(problem, machine_with_8_gib):
    # 8 GiB cannot hold the 600-million-sample load the VM fallback would trace per thread; the grid is tiny.
    class Long:
        t = np.broadcast_to(0.0, (600_000_000,))

    long = type("P", (), {"load": Long()})()
    with pytest.raises(InputError, match=r"on a record of 600000000 samples needs about .* of memory"):
        sw.check_size(long, GRID, None)
    sw.check_size(problem, GRID, None)  # 3 001 samples: fine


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


def test_a_store_too_large_for_its_disk_is_refused_before_any_task(problem, tmp_path, small_tasks):
    # 24 cases in 5 tasks of one 4-KiB block each; a 16-KiB file system holds 4 of them at best.
    with _tmpfs(tmp_path / "mnt", "size=16k") as mnt:
        computed = []
        with pytest.raises(InputError) as exc:
            sw.sweep(problem, GRID, mnt / "s", progress=False, on_task=computed.append)
        msg = str(exc.value)
        assert msg.startswith("the sweep grid of 2 --mass-ratio x 1 --x0 x 3 --freq-ratio x 4 --mu values (24 cases)")
        assert f"its store {mnt / 's'} needs about 20.5 kB of disk, {mnt / 's'} has" in msg
        assert msg.endswith("free: use fewer values, or another --store")
        assert computed == []
        assert not list((mnt / "s" / "tasks").iterdir())


# --- the output target is what the user named ---------------------------------------------------------------


def _write_set(target: Path, files: dict[str, str], command: str = "test") -> OutputSet:
    with OutputSet(target, command=command) as out:
        for name, text in files.items():
            out.path(name).write_text(text)
    return out


def test_a_symlinked_out_is_followed_and_the_set_swapped_in_where_it_points(tmp_path):
    real = tmp_path / "data" / "results"
    _write_set(real, {"a.nc": "old", "old.csv": "old"})
    (real / "NOTES.txt").write_text("mine")
    inode = real.stat().st_ino
    link = tmp_path / "out"
    link.symlink_to(real)
    _write_set(link, {"a.nc": "new"})  # was: "writing failed; unchanged", the link replaced and hidden
    assert link.is_symlink()
    assert link.resolve() == real
    assert _names(real) == [RECORD, "NOTES.txt", "a.nc"]
    assert (real / "a.nc").read_text() == "new"
    assert real.stat().st_ino != inode  # a new folder swapped in, not the old one edited
    assert _names(tmp_path) == ["data", "out"]
    assert _names(tmp_path / "data") == ["results"]  # no staging folder, no lock left


def test_a_link_to_a_missing_folder_gets_the_set_and_a_link_loop_is_refused_first(tmp_path):
    link = tmp_path / "out"
    link.symlink_to(tmp_path / "elsewhere" / "new")
    _write_set(link, {"a.nc": "1"})
    assert link.is_symlink()
    assert (tmp_path / "elsewhere" / "new" / "a.nc").read_text() == "1"
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    worked = []
    with pytest.raises(OutputError, match="symbolic link that cannot be followed"), OutputSet(loop, command="t"):
        worked.append(True)
    assert not worked


def test_a_symlinked_file_target_is_replaced_where_it_points(tmp_path):
    real = tmp_path / "real.nc"
    real.write_text("old")
    link = tmp_path / "run.nc"
    link.symlink_to(real)
    with output_file(link, replaceable=True) as staged:
        staged.write_text("new")
    assert link.is_symlink()
    assert real.read_text() == "new"
    assert _names(tmp_path) == ["real.nc", "run.nc"]


def test_simulate_into_a_symlinked_out(tmp_path):
    real, link = tmp_path / "real", tmp_path / "link"
    cmd = [sys.executable, "-m", "rollersim", "simulate", "--load", "synthetic", "--tmax", "5"]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    assert subprocess.run([*cmd, "--out", str(real)], capture_output=True, env=env, check=False).returncode == 0
    link.symlink_to(real)
    proc = subprocess.run([*cmd, "--mu", "0.02", "--out", str(link)], capture_output=True, text=True, env=env,
                          check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert link.is_symlink()
    with xr.open_dataset(real / "controlled.nc", engine="scipy") as ds:
        assert float(ds.attrs["p_mu"]) == 0.02  # the new run's, in the folder the link points to
    assert _names(tmp_path) == ["link", "real"]


@pytest.mark.parametrize(
    ("replace", "how"),
    [
        (lambda p: (p.unlink(), p.mkdir(), (p / "thesis.tex").write_text("mine")), "it is now a folder"),
        (lambda p: (p.unlink(), p.symlink_to(p.parent.parent / "elsewhere.nc")), "it is now a symbolic link"),
        (lambda p: (p.unlink(), p.write_text("the user's own a.nc")), "its content changed since"),
    ],
    ids=["folder", "symlink", "other-content"],
)
def test_a_result_the_user_replaced_is_refused_before_the_work(tmp_path, replace, how):
    d = tmp_path / "d"
    _write_set(d, {"a.nc": "old", "b.nc": "old"})
    (tmp_path / "elsewhere.nc").write_text("linked")
    replace(d / "a.nc")
    before = {p: (p.is_dir(), p.is_symlink()) for p in d.rglob("*")}
    worked = []
    with pytest.raises(OutputError) as exc, OutputSet(d, command="test"):
        worked.append(True)
    assert not worked
    assert str(exc.value) == (
        f"{d / 'a.nc'} is not the file rollersim wrote there ({how}); refusing to replace the results: "
        "move it away or choose another --out"
    )
    assert {p: (p.is_dir(), p.is_symlink()) for p in d.rglob("*")} == before
    if how == "it is now a folder":
        assert (d / "a.nc" / "thesis.tex").read_text() == "mine"


def test_simulate_keeps_a_users_folder_named_like_a_result(tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "rollersim", "simulate", "--load", "synthetic", "--tmax", "5", "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    assert subprocess.run(cmd, capture_output=True, env=env, check=False).returncode == 0
    (out / "controlled.nc").unlink()
    (out / "controlled.nc").mkdir()
    (out / "controlled.nc" / "thesis.tex").write_text("mine")
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [
        f"rollersim: error: {out / 'controlled.nc'} is not the file rollersim wrote there (it is now a folder); "
        "refusing to replace the results: move it away or choose another --out"
    ]  # was: exit 0, the folder and thesis.tex deleted
    assert (out / "controlled.nc" / "thesis.tex").read_text() == "mine"


def test_a_set_of_the_previous_record_schema_is_still_replaced(tmp_path):
    d = tmp_path / "d"
    _write_set(d, {"a.nc": "old", "b.nc": "old"})
    (d / RECORD).write_text(json.dumps({"schema": 1, "command": "test", "files": ["a.nc", "b.nc"]}))
    out = _write_set(d, {"a.nc": "new"})
    assert _names(d) == [RECORD, "a.nc"]
    assert out.removed == ["b.nc"]


def test_user_files_named_like_staging_entries_or_lock_files_are_kept(tmp_path):
    d = tmp_path / "d"
    _write_set(d, {"a.nc": "old"})
    token = "0123456789ab"
    beside = [f".d.rollersim-tmp-{token}", ".d.rollersim-tmp-notes", f".d.rollersim-tmp-{token}.old"]
    for name in beside:
        (tmp_path / name).write_text("mine")
    (tmp_path / f".d.rollersim-tmp-{token}x").mkdir()
    (tmp_path / f".d.rollersim-tmp-{token}x" / "thesis.tex").write_text("mine")
    inside = [f".x.nc.rollersim-tmp-{token}.nc", ".x.nc.rollersim.lock", f".a.nc.rollersim-tmp-{token}.nc"]
    for name in inside:
        (d / name).write_text("mine")
    _write_set(d, {"a.nc": "new"})  # was: all of them deleted
    for name in beside:
        assert (tmp_path / name).read_text() == "mine", name
    assert (tmp_path / f".d.rollersim-tmp-{token}x" / "thesis.tex").read_text() == "mine"
    for name in inside:
        assert (d / name).read_text() == "mine", name
    assert (d / "a.nc").read_text() == "new"


def test_a_user_file_where_the_lock_goes_is_refused_and_kept(tmp_path):
    lock = tmp_path / ".d.rollersim.lock"
    lock.write_text("mine")
    with pytest.raises(OutputError, match=r"\.d\.rollersim\.lock is in the way.*not one of its lock files"):
        _write_set(tmp_path / "d", {"a.nc": "1"})
    assert lock.read_text() == "mine"
    assert _names(tmp_path) == [".d.rollersim.lock"]


KILLER = textwrap.dedent(
    """
    import os, signal, sys
    from pathlib import Path
    from rollersim.core import outputs
    target, mode = Path(sys.argv[1]), sys.argv[2]
    real_rename = os.rename
    renames = []
    if mode == "two-renames":  # no renameat2: the fallback swap, killed between its two renames
        outputs.sys.platform = "other"
        def rename(a, b):
            renames.append((a, b))
            if len(renames) == 2:
                os.kill(os.getpid(), signal.SIGKILL)
            real_rename(a, b)
        outputs.os.rename = rename
    with outputs.OutputSet(target, command="test") as out:
        out.path("a.nc").write_text("new")
        if mode == "staged":
            os.kill(os.getpid(), signal.SIGKILL)
    """
)


def _kill(target: Path, mode: str) -> None:
    proc = subprocess.run([sys.executable, "-c", KILLER, str(target), mode], capture_output=True, check=False)
    assert proc.returncode == -signal.SIGKILL, proc.stderr


def test_what_a_killed_run_made_is_still_removed_by_the_next_run(tmp_path):
    d = tmp_path / "d"
    _write_set(d, {"a.nc": "old"})
    _kill(d, "staged")
    left = [n for n in _names(tmp_path) if n != "d"]
    assert len(left) == 2  # its staging folder and its lock file, which names it
    lock = tmp_path / ".d.rollersim.lock"
    assert lock.read_text().splitlines()[1:] == [n for n in left if n != lock.name]
    _write_set(d, {"a.nc": "next"})
    assert _names(tmp_path) == ["d"]


def test_a_two_rename_swap_killed_halfway_gets_the_old_set_back(tmp_path):
    d = tmp_path / "d"
    _write_set(d, {"a.nc": "old"})
    _kill(d, "two-renames")
    assert not d.exists()  # the instant between the renames: the old set aside, the new one staged
    assert any(n.endswith(".old") for n in _names(tmp_path))
    with contextlib.suppress(ZeroDivisionError), OutputSet(d, command="test"):
        raise ZeroDivisionError  # the next run's cleanup alone
    assert (d / "a.nc").read_text() == "old"
    assert _names(tmp_path) == ["d"]


def test_the_two_rename_swap_replaces_the_set(tmp_path, monkeypatch):
    from rollersim.core import outputs  # noqa: PLC0415  (the module's platform switch, patched here)

    d = tmp_path / "d"
    _write_set(d, {"a.nc": "old"})
    monkeypatch.setattr(outputs.sys, "platform", "other")
    _write_set(d, {"a.nc": "new"})
    assert (d / "a.nc").read_text() == "new"
    assert _names(tmp_path) == ["d"]
