"""rollersim.optimize.coupled: objectives, the turbine16 grid and local search, flags, store and Dask."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rollersim.core.validation import InputError
from rollersim.optimize import coupled as cp
from rollersim.turbine import fatigue
from rollersim.turbine import run as turbine_run
from rollersim.turbine.result import TurbineResult

# A short record in the paper's field: the compiled turbine16 loop of tests/studies/test_turbine16.py (same
# field grid), 10 s after 5 s of start-up; a 3 × 3 grid around the Fig. 11 tuning, the search from its centre.
PROBLEM = cp.CoupledProblem(t=10.0, t_settle=5.0, turbulence="paper")
FREQ_RATIO, MU, START = (0.9, 0.95, 1.0), (0.01, 0.03, 0.05), (0.95, 0.03)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    store = tmp_path_factory.mktemp("coupled") / "store"
    opt = cp.optimize_coupled(PROBLEM, freq_ratio=FREQ_RATIO, mu=MU, start=START, store=store, workers=2)
    return opt, store


def _result(t, channels) -> TurbineResult:
    return TurbineResult(t=t, channels=channels, units={}, descriptions={}, attrs={})


def test_objectives_of_known_signals():
    # On FFT bins (100 s at 0.05 s): a 1P swing A at 0.2 Hz and an edgewise vibration B at 1.1 Hz. The edge band
    # holds B only (std B/√2, Parseval).
    dt, n = 0.05, 2000
    t = dt * np.arange(n)
    A, B, Omega = 0.4, 0.03, 2 * np.pi * 0.2
    y = 0.3 + A * np.sin(Omega * t) + B * np.sin(2 * np.pi * 1.1 * t)
    M = 5000 * np.sin(Omega * t) + 800 * np.sin(2 * np.pi * 1.1 * t)
    v = cp.design_objectives(_result(t, {"IPDefl1": -y, "RootMxc1": M}), Omega)
    assert v["edge_std"] == pytest.approx(B / math.sqrt(2), rel=1e-9)
    assert v["total_std"] == pytest.approx(math.hypot(A, B) / math.sqrt(2), rel=1e-3)  # the bins' own sampling
    assert v["max"] == pytest.approx(np.max(np.abs(y)))
    assert v["del"] == pytest.approx(fatigue.damage_equivalent_load(M, 10, t[-1] - t[0]))
    # The 1P band filter gives the swing alone (on a bin: to rounding), and so its DEL; that is about its range 2A
    # at 0.2 cycles per second (rainflow counts 19 whole cycles and the two half ranges at the ends).
    swing = 5000 * np.sin(Omega * t)
    assert v["del_1p"] == pytest.approx(fatigue.damage_equivalent_load(swing, 10, t[-1] - t[0]), rel=1e-9)
    assert v["del_1p"] == pytest.approx(2 * 5000 * 0.2**0.1, rel=0.01)
    assert 0 < cp.one_p_share(v) < 1
    assert (math.isnan(v["theta_max"]), v["rotations"]) == (True, 0.0)  # turbine13: no roller


def test_flags_say_why_and_flagged_designs_are_never_ranked():
    ev = cp.Evaluations(cp.CoupledProblem(t=10.0, turbulence="paper", theta_max=0.5))
    base = {"edge_std": 1.0, "total_std": 1.0, "max": 1.0, "del": 1.0, "del_1p": 0.5, "diverged": 0.0}
    ev.values[ev.key(0.9, 0.01)] = base | {"edge_std": 0.1, "theta_max": 0.3, "rotations": 2.0}
    ev.values[ev.key(0.9, 0.03)] = base | {"edge_std": 0.2, "theta_max": 0.6, "rotations": 0.0}
    ev.values[ev.key(0.9, 0.05)] = base | {"edge_std": 0.3, "theta_max": 0.3, "rotations": 0.0}
    ev.values[ev.key(1.0, 0.05)] = base | {"edge_std": 0.0, "theta_max": math.nan, "rotations": math.nan,
                                           "diverged": 1.0}  # fmt: skip
    assert "turns over" in ev.flagged(0.9, 0.01)
    assert "leaves its track" in ev.flagged(0.9, 0.03)
    assert ev.flagged(1.0, 0.05) == "diverged"
    assert ev.flagged(0.9, 0.05) is None
    assert cp.best_design(ev, "edge_std") == (0.9, 0.05)  # the worst value, the only one not flagged
    ev.values.pop(ev.key(0.9, 0.05))
    with pytest.raises(InputError, match="every evaluated design is flagged"):
        cp.best_design(ev, "edge_std")


def test_coupled_optimum_is_a_local_optimum_with_no_better_neighbour(study):
    opt, _ = study
    obj = opt.objective
    best = opt.coupled
    assert best["flag"] is None
    ranked = [d for d in opt.evaluated if d["flag"] is None]
    assert len(ranked) >= len(FREQ_RATIO) * len(MU)  # the grid, and the search's points
    assert all(d[obj] >= best[obj] for d in ranked)
    # Its compass neighbours at the search's last step were run, and none is better (nor on the grid).
    last = opt.search[-1]
    assert not last["moved"]
    h_fr, h_mu = last["step"]
    by_design = {(round(d["freq_ratio"], 9), round(d["mu"], 9)): d for d in opt.evaluated}
    x = (last["freq_ratio"], last["mu"])
    for dx in ((h_fr, 0), (-h_fr, 0), (0, h_mu), (0, -h_mu)):
        lo = (cp.BOUNDS["freq_ratio"][0], cp.BOUNDS["mu"][0])
        nb = tuple(round(max(v + d, b), 9) for v, d, b in zip(x, dx, lo, strict=True))
        if nb != tuple(round(v, 9) for v in x):
            assert by_design[nb]["flag"] is not None or by_design[nb][obj] >= last[obj]
    grid = opt.grid[obj].where(opt.grid["flagged"] == 0)
    assert best[obj] <= float(grid.min())


def test_optimum_reports_every_objective_with_and_without_the_damper(study):
    opt, _ = study
    text = "\n".join(opt.lines())
    for key in cp.OBJECTIVES:
        assert key in text
        for d in (opt.reduced, opt.coupled):
            assert d[f"change_{key}"] == pytest.approx(d[key] / opt.baseline[key] - 1)
    assert "reduced optimum" in text
    assert "coupled optimum" in text
    assert "1P share of the RootMxc1 DEL" in text
    # The damper acts on the edgewise band; the 1P share (gravity swing, which it cannot act on) stays large.
    assert opt.coupled["edge_std"] < opt.baseline["edge_std"]
    assert 0.3 < opt.one_p_share["baseline"] < 1.0


def test_a_second_run_takes_everything_from_the_store_and_gives_the_same_optimum(study, monkeypatch):
    opt, store = study

    def no_run(*args, **kwargs):
        raise AssertionError("a stored task was computed again")

    monkeypatch.setattr(turbine_run, "run_lanes", no_run)
    again = cp.optimize_coupled(PROBLEM, freq_ratio=FREQ_RATIO, mu=MU, start=START, store=store, workers=2)
    assert again.coupled == opt.coupled
    assert again.evaluated == opt.evaluated


def test_a_narrower_track_flags_designs_from_the_same_store(study, monkeypatch):
    opt, store = study
    monkeypatch.setattr(turbine_run, "run_lanes", lambda *a, **k: pytest.fail("the arc needs no new run"))
    thetas = opt.grid["theta_max"].values
    arc = 0.5 * (thetas.min() + thetas.max())  # between the grid's swings: some designs leave a track this short
    narrow = dataclasses.replace(PROBLEM, theta_max=arc)
    ev = cp.Evaluations(narrow)
    ds = cp.coupled_grid(narrow, FREQ_RATIO, MU, store, progress=False, evaluations=ev)
    flagged = ds["flagged"].values.astype(bool)
    assert np.array_equal(flagged, ds["theta_max"].values > arc)
    assert flagged.any()
    assert not flagged.all()
    fr, mu = cp.best_design(ev, "edge_std")
    assert ev.flagged(fr, mu) is None
    assert ev.values[ev.key(fr, mu)]["edge_std"] == float(ds["edge_std"].where(~ds["flagged"].astype(bool)).min())


def test_a_baseline_at_hand_is_not_run_again_and_a_search_of_no_batches_is_its_start(study, monkeypatch):
    # rollersim paper's Section 4.3 passes the turbine13 run behind its load as the baseline, and searches no step
    # at --quick: neither runs anything here (the grid is in the store, the start is a grid point).
    opt, store = study
    monkeypatch.setattr(turbine_run, "run_lanes", lambda *a, **k: pytest.fail("nothing to run"))
    given = {k: (2.0 * v if k == "edge_std" else v) for k, v in opt.baseline.items()} | {
        "theta_max": math.nan, "rotations": 0.0, "diverged": 0.0,
    }  # fmt: skip
    ev = cp.Evaluations(PROBLEM)
    ds = cp.coupled_grid(PROBLEM, FREQ_RATIO, MU, store, progress=False, evaluations=ev, baseline=given)
    assert ev.baseline["edge_std"] == ds.attrs["baseline_edge_std"] == 2.0 * opt.baseline["edge_std"]
    n = len(ev.values)
    step = (float(np.min(np.diff(FREQ_RATIO))), float(np.min(np.diff(MU))))  # the study's search's (its store)
    assert cp.local_search(PROBLEM, "edge_std", START, step, ev, store, batches=0) == []
    assert len(ev.values) == n
    with pytest.raises(InputError, match="batches = 17"):
        cp.local_search(PROBLEM, "edge_std", START, step, ev, store, batches=17)


def test_dask_cluster_gives_the_local_bits(study, tmp_path):
    from distributed import LocalCluster  # noqa: PLC0415

    opt, _ = study
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        ds = cp.coupled_grid(PROBLEM, (0.95,), (0.03,), tmp_path / "dask", scheduler=cluster.scheduler_address,
                             progress=False)  # fmt: skip
    local = opt.grid.sel(freq_ratio=0.95, mu=0.03)
    for k in cp.FIELDS:
        assert float(ds[k].values[0, 0]) == float(local[k]), k  # a lane of 1 against a lane of a row of 3
    assert ds.attrs["baseline_edge_std"] == opt.baseline["edge_std"]


def test_bad_inputs_are_refused_before_any_run():
    with pytest.raises(InputError, match="objective = 'rms'; allowed: edge_std, total_std, max, del"):
        cp.optimize_coupled(PROBLEM, objective="rms")
    with pytest.raises(InputError, match="start freq_ratio = 3"):
        cp.optimize_coupled(PROBLEM, start=(3.0, 0.03))
    with pytest.raises(InputError, match=r"mu = 0\.5"):
        cp.coupled_grid(PROBLEM, (0.95,), (0.5,), progress=False)
    with pytest.raises(InputError, match="divides the output interval"):
        cp.CoupledProblem(t=10.0, dt=0.03)
