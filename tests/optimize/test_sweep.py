"""Sweeps: grid parsing, η against `simulate`, reproducibility, the store (kill and resume), Dask."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from rollersim.blade import params
from rollersim.blade.analysis import reduction_ratio
from rollersim.blade.simulate import simulate
from rollersim.core.validation import InputError
from rollersim.loads.synthetic import synthetic_load
from rollersim.optimize import sweep as sw
from rollersim.optimize.problem import Problem
from rollersim.optimize.store import StoreError

DT = 0.01
T_END = 60.0  # 6 000 steps: long enough for the roller's response, short for CI


@pytest.fixture(scope="module")
def load():
    blade = params.paper()
    return synthetic_load(T_END, DT, omega0=blade.omega0, Omega=blade.Omega, seed=0)


@pytest.fixture(scope="module")
def problem(load):
    return Problem("paper", load)


def small_grid(n_fr=5, n_mu=4, mass_ratio=(0.01, 0.03)):
    return sw.Grid(mass_ratio, (45.0,), tuple(np.linspace(0.9, 1.0, n_fr)), tuple(np.linspace(0.0, 0.06, n_mu)))


# --- grid input -------------------------------------------------------------------------------------


def test_parse_values():
    assert sw.parse_values("mu", "0:0.08:41") == tuple(np.linspace(0, 0.08, 41))
    assert sw.parse_values("mass_ratio", "0.01,0.02") == (0.01, 0.02)
    assert sw.parse_values("x0", "45") == (45.0,)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("1.05:0.85:41", "backwards"),
        ("0.85:0.85:41", "backwards"),
        ("0.85:1.05:1", "at least 2"),
        ("0.85:1.05:0", "at least 2"),
        ("0.85:1.05", "START:STOP:N"),
        ("0.85:1.05:4.5", "START:STOP:N"),
        ("0.85:1.05:x", "START:STOP:N"),
        ("a,b", "not START:STOP:N"),
        ("0.9,0.9", "repeats"),
        ("nan:1:3", "finite"),
    ],
)
def test_bad_ranges(text, words):
    with pytest.raises(InputError, match=words) as exc:
        sw.parse_values("freq_ratio", text)
    assert "freq_ratio" in str(exc.value)


@pytest.mark.parametrize("mr", [0.0, -0.01, 1.5])
def test_mass_ratio_out_of_range(mr):
    with pytest.raises(InputError, match=r"mass_ratio = .* is outside the allowed range \(0, 1\]"):
        sw.Grid((0.02, mr), (45.0,), (0.9, 1.0), (0.0, 0.01))


# --- results ------------------------------------------------------------------------------------------


def test_eta_matches_simulate(problem, load, tmp_path):
    grid = small_grid(3, 3, (0.02,))
    ds = sw.sweep(problem, grid, tmp_path / "s", progress=False).dataset
    blade = params.paper()
    base = simulate(blade, None, load)
    for fr in grid.freq_ratio:
        for mu in grid.mu:
            run = simulate(blade, params.RollerDamper.from_tuning(blade, 0.02, fr, mu), load)
            cell = ds.sel(mass_ratio=0.02, x0=45.0, freq_ratio=fr, mu=mu)
            # Same model, same load; the kernel's one-pass statistics vs numpy's two-pass std.
            assert float(cell.eta) == pytest.approx(reduction_ratio(run, base), abs=1e-12)
            assert float(cell.theta_max) == pytest.approx(run.stats("theta")["max_abs"], rel=1e-12)
    assert ds.attrs["load_sha256"]
    assert ds.attrs["load_label"] == load.label
    assert set(ds.data_vars) == {"eta", "sigma_q", "theta_max", "rotations", "diverged"}


def test_a_reduced_models_sweep_starts_where_simulate_starts(load, tmp_path):
    """A turbine load's reduced model starts from blade 1's state (`ReducedInputs.initial`): in a sweep, as in
    `rollersim simulate`, so that a cell and the run of the same design agree."""
    from dataclasses import replace  # noqa: PLC0415

    from rollersim.turbine import reduced as rd  # noqa: PLC0415

    edge = rd.CoupledEdge(
        wind_speed=15.0, rotor_speed=1.26711, frequency=6.9018, damping_ratio=0.0100, n_azimuth=12,
        m0=1419.67, c0=95.10, k0=69866.0,
    )  # fmt: skip  (the 15-m/s linearisation's figures: no linearisation in this test)
    inputs = rd._consistent(edge.m0, edge.c0, edge.k0, edge.rotor_speed, edge, load, "total")
    inputs = replace(inputs, initial=(0.3, -0.5))  # a blade swinging at the record's start (m, m/s)
    problem = Problem("nrel5mw", load, reduced=inputs)
    grid = sw.Grid((0.02,), (45.0,), (0.95, 1.0), (0.0, 0.03))
    ds = sw.sweep(problem, grid, tmp_path / "s", progress=False).dataset
    blade = inputs.blade(45.0)
    base = simulate(blade, None, load, initial=inputs.initial_state(False))
    for fr in grid.freq_ratio:
        for mu in grid.mu:
            damper = params.RollerDamper.from_tuning(blade, 0.02, fr, mu)
            run = simulate(blade, damper, load, initial=inputs.initial_state(True))
            cell = ds.sel(mass_ratio=0.02, x0=45.0, freq_ratio=fr, mu=mu)
            assert float(cell.eta) == pytest.approx(reduction_ratio(run, base), abs=1e-12)  # as test_eta_matches
    # From rest the same design differs by far more than that: the start is not ignored.
    rest = simulate(blade, params.RollerDamper.from_tuning(blade, 0.02, 1.0, 0.03), load)
    assert abs(float(ds.sel(mass_ratio=0.02, x0=45.0, freq_ratio=1.0, mu=0.03).eta)
               - reduction_ratio(rest, simulate(blade, None, load))) > 1e-4  # fmt: skip


def test_result_independent_of_task_split_and_workers(problem, tmp_path, monkeypatch):
    grid = small_grid()
    a = sw.sweep(problem, grid, tmp_path / "a", workers=1, progress=False).dataset
    monkeypatch.setattr(sw, "TASK_CASES", 3)  # other tasks, other lanes for every case
    b = sw.sweep(problem, grid, tmp_path / "b", workers=2, progress=False).dataset
    for name in a.data_vars:
        assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name


def test_progress_of_a_resumed_sweep_counts_cases_from_what_the_store_holds(problem, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sw, "TASK_CASES", 1)
    grid = small_grid(2, 2, (0.02,))
    sw.sweep(problem, grid, tmp_path / "s", workers=1, progress=False, stop_after=1)
    assert capsys.readouterr().err == ""
    sw.sweep(problem, grid, tmp_path / "s", workers=1)  # stderr is not a terminal here: a line per quarter
    err = capsys.readouterr().err
    assert [line.split(" [")[0] for line in err.splitlines()] == ["sweep: 50% 2/4", "sweep: 75% 3/4", "sweep: 100% 4/4"]
    assert "case/s]" in err


# --- store --------------------------------------------------------------------------------------------


def test_store_refuses_another_sweep(problem, load, tmp_path):
    grid = small_grid(3, 2, (0.02,))
    store = tmp_path / "store"
    sw.sweep(problem, grid, store, progress=False)
    with pytest.raises(StoreError, match=r"grid\.mu"):
        sw.sweep(problem, small_grid(3, 3, (0.02,)), store, progress=False)
    other = synthetic_load(T_END, DT, omega0=params.paper().omega0, Omega=params.paper().Omega, seed=1)
    with pytest.raises(StoreError, match=r"load\.label.*load\.sha256|load\.sha256"):
        sw.sweep(Problem("paper", other), grid, store, progress=False)
    meta = json.loads((store / "store.json").read_text())
    meta["identity"]["model"]["derivation_sha256"] = "0" * 64  # as written by another model version
    (store / "store.json").write_text(json.dumps(meta))
    with pytest.raises(StoreError, match=r"model\.derivation_sha256: \"0000") as exc:
        sw.sweep(problem, grid, store, progress=False)
    assert "refusing to mix" in str(exc.value)


def test_store_refuses_a_foreign_folder(problem, tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(StoreError, match="not a rollersim sweep store"):
        sw.sweep(problem, small_grid(2, 2, (0.02,)), tmp_path, progress=False)


_CHILD = """
import sys
from rollersim.blade import params
from rollersim.loads.synthetic import synthetic_load
from rollersim.optimize import sweep as sw
from rollersim.optimize.problem import Problem
import numpy as np
blade = params.paper()
load = synthetic_load({t_end}, {dt}, omega0=blade.omega0, Omega=blade.Omega, seed=0)
grid = sw.Grid((0.01, 0.03), (45.0,), tuple(np.linspace(0.9, 1.0, 5)), tuple(np.linspace(0.0, 0.06, 4)))
sw.TASK_CASES = 2
def report(i):
    print(i, flush=True)
sw.sweep(Problem("paper", load), grid, sys.argv[1], workers=1, progress=False, on_task=report)
"""


def test_killed_sweep_resumes_identically(problem, tmp_path, monkeypatch):
    store = tmp_path / "store"
    child = subprocess.Popen(
        [sys.executable, "-c", _CHILD.format(t_end=T_END, dt=DT), str(store)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        for _ in range(3):  # three tasks stored, the fourth under way
            assert child.stdout.readline().strip(), "the sweep ended before it could be killed"
        os.kill(child.pid, signal.SIGKILL)
        child.wait(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == -signal.SIGKILL
    before = {p.name: p.stat().st_mtime_ns for p in (store / "tasks").glob("[0-9]*.npz")}
    monkeypatch.setattr(sw, "TASK_CASES", 2)
    grid = small_grid()
    n_tasks = -(-grid.n_cases // 2)
    assert 3 <= len(before) < n_tasks
    resumed = sw.sweep(problem, grid, store, progress=False)
    assert (resumed.reused, resumed.computed) == (len(before), n_tasks - len(before))  # none lost, none repeated
    assert {p.name: p.stat().st_mtime_ns for p in (store / "tasks").glob("[0-9]*.npz") if p.name in before} == before
    assert not list((store / "tasks").glob(".*"))  # the killed writer's temporary file is gone
    whole = sw.sweep(problem, grid, tmp_path / "whole", progress=False)
    for name in whole.dataset.data_vars:
        assert np.array_equal(resumed.dataset[name].values, whole.dataset[name].values, equal_nan=True), name
    again = sw.sweep(problem, grid, store, progress=False)
    assert (again.reused, again.computed) == (n_tasks, 0)


# --- Dask ---------------------------------------------------------------------------------------------


def test_dask_cluster_gives_the_local_result(problem, tmp_path):
    from distributed import LocalCluster  # noqa: PLC0415

    grid = small_grid()
    local = sw.sweep(problem, grid, tmp_path / "local", progress=False).dataset
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        remote = sw.sweep(problem, grid, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    assert remote.computed == remote.n_tasks
    for name in local.data_vars:
        assert np.array_equal(local[name].values, remote.dataset[name].values, equal_nan=True), name


def test_unreachable_scheduler_fails_fast(problem, tmp_path):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.perf_counter()
    with pytest.raises(sw.SchedulerError, match=f"127.0.0.1:{port}.*nothing was computed"):
        sw.sweep(problem, small_grid(), tmp_path / "s", scheduler=f"tcp://127.0.0.1:{port}", progress=False)
    assert time.perf_counter() - t0 < 10.0
    assert not list((tmp_path / "s" / "tasks").iterdir())


# --- command line -------------------------------------------------------------------------------------


def _cli(*argv):
    import argparse  # noqa: PLC0415

    from rollersim.cli import optimize as cli  # noqa: PLC0415

    ap = argparse.ArgumentParser(prog="rollersim")
    cli.register(ap.add_subparsers(dest="command", required=True))
    args = ap.parse_args(list(argv))
    return args.run(args)


def test_cli_sweep_writes_and_resumes(tmp_path, capsys):
    out = tmp_path / "fig7"
    argv = ["sweep", "--mass-ratio", "0.02", "--freq-ratio", "0.9:1.0:3", "--mu", "0:0.04:3", "--tmax", "30",
            "--load", "synthetic", "--out", str(out), "--no-progress"]  # fmt: skip
    assert _cli(*argv) == 0
    first = capsys.readouterr().out
    assert (out / "sweep.nc").is_file()
    assert (out / "fig7.png").stat().st_size > 10_000
    assert "0 from the store" in first
    assert "eta max" in first
    assert _cli(*argv) == 0
    assert f"from the store {Path(str(out) + '.store')}" in capsys.readouterr().out
    import xarray as xr  # noqa: PLC0415

    ds = xr.open_dataset(out / "sweep.nc", engine="scipy")
    assert ds["eta"].shape == (1, 1, 3, 3)
    assert ds.attrs["load_synthetic"] == 1


def test_fig7_panels_share_one_colour_scale_with_labelled_contours():
    fr, mu = np.linspace(0.85, 1.05, 9), np.linspace(0.0, 0.08, 7)
    # Two mass ratios whose η ranges differ (10-20 % and 30-40 %): one scale must span 10-40 %.
    bump = np.exp(-(((fr[:, None] - 0.95) / 0.05) ** 2) - ((mu[None, :] - 0.03) / 0.02) ** 2)
    eta = np.stack([0.10 + 0.10 * bump, 0.30 + 0.10 * bump])[:, None]  # (mass_ratio, x0, freq_ratio, mu)
    dims = ("mass_ratio", "x0", "freq_ratio", "mu")
    ds = xr.Dataset(
        {"eta": (dims, eta), "theta_max": (dims, np.zeros_like(eta))},
        coords={"mass_ratio": [0.01, 0.03], "x0": [45.0], "freq_ratio": fr, "mu": mu},
        attrs={"load_label": "a test field"},
    )
    fig = sw.fig7_figure(ds)
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(fig.axes) - len(panels) == 1  # one colour bar for both panels
    filled = [next(c for c in ax.collections if hasattr(c, "levels") and c.filled) for ax in panels]
    np.testing.assert_array_equal(filled[0].levels, filled[1].levels)
    levels = filled[0].levels  # round levels that span both panels' η, 10-40 %, within one level spacing
    step = levels[1] - levels[0]
    assert 100 * eta.min() - step < levels[0] <= 100 * eta.min()
    assert 100 * eta.max() <= levels[-1] < 100 * eta.max() + step
    assert all(ax.texts for ax in panels)  # contour labels
