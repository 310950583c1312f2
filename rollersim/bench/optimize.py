"""``rollersim bench optimize``: the batched kernel, the Fig. 7 sweep, IPOPT and Dask, side by side in one run.

Figures, not timed tests: each is a best-of-n wall time on whatever the machine is doing, printed with
its target from the issue and the ratio between paths measured in the same run.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import rollersim.kernel.batched as kmod
from rollersim.bench.timing import best_of
from rollersim.blade import params
from rollersim.kernel.run import run_rk4
from rollersim.loads.synthetic import synthetic_load
from rollersim.optimize import ipopt
from rollersim.optimize import sweep as sw
from rollersim.optimize.problem import Problem

#: Targets of the issue: per-run time of the batched kernel against the single-run path, the Fig. 7
#: sweep (4 × 41 × 41 runs of 600 s at dt = 0.01 s) on a 2-core machine, one IPOPT optimisation.
TARGET_RATIO = 0.3
TARGET_SWEEP_S = 10.0
TARGET_IPOPT_S = 10.0
#: Issue 17's targets on the coupled turbine: a batched turbine16 run against the single-run path, the 9 × 9 grid
#: on 600 s (2 cores).
TARGET_TURBINE_RATIO = 0.4
TARGET_COUPLED_GRID_S = 120.0


def _casadi_chunk_run(model, f0: np.ndarray, dt: float, p: np.ndarray, repeat: int) -> float:
    """Best time of one run by CasADi's own C of `rollersim.kernel.rk4.rk4_chunk` (the path before the kernel)."""
    from rollersim.core.artefacts import compile_library, load_library  # noqa: PLC0415
    from rollersim.kernel.rk4 import CHUNK, rk4_chunk  # noqa: PLC0415

    fn = rk4_chunk(*(model.function(w) for w in ("xdot_harmonic", "coeffs", "harmonics")))
    lib = compile_library(fn)
    cfn = load_library(lib, fn.name()) if lib is not None else None
    if cfn is None:
        return float("nan")
    n = f0.size - 1
    n_chunks = -(-n // CHUNK)
    F = np.zeros(n_chunks * CHUNK + 1)
    F[: n + 1] = f0
    X = np.zeros((n_chunks * CHUNK + 1, len(model.state_names)))
    dt_arr = np.array([dt])

    def run() -> None:
        for c in range(n_chunks):
            k = c * CHUNK
            tc = np.array([k * dt])
            cfn([X.ctypes.data + k * X.strides[0], F.ctypes.data + k * F.strides[0], tc, dt_arr, p],
                [X.ctypes.data + (k + 1) * X.strides[0]])  # fmt: skip

    return best_of(run, repeat)


def optimize(out=print, quick: bool = False) -> dict:
    """Measure and print; return the figures (s, and ratios).

    With ``quick`` every size is cut (60 s records, a 1 × 9 × 9 sweep, one IPOPT): for tests of the
    benchmark itself, not for figures.
    """
    t_end = 60.0 if quick else 600.0
    dt = 0.01
    blade = params.paper()
    load = synthetic_load(t_end, dt, omega0=blade.omega0, Omega=blade.Omega, seed=0)
    problem = Problem("paper", load)
    model = problem.model
    res: dict[str, float] = {}

    # 1. Per-run cost: the batched kernel on 64 Fig. 7 cases against one run of the single-run path.
    grid = sw.paper_grid()
    cases = grid.cases()[:: max(1, grid.n_cases // 64)][:64]
    P = sw.parameter_matrix(problem, cases)
    kern = kmod.compiled(model, "")
    repeat = 2 if quick else 5
    kern.run(load.f0, 0.0, dt, P[:, : kern.lanes])  # warm-up: compile or load from the cache
    res["batched_per_run_s"] = best_of(lambda: kern.run(load.f0, 0.0, dt, P), repeat) / P.shape[1]
    p0 = P[:, 0]
    x0 = np.zeros(len(model.state_names))
    run_rk4(model, "", x0, load.f0, 0.0, dt, p0)
    res["single_run_s"] = best_of(lambda: run_rk4(model, "", x0, load.f0, 0.0, dt, p0), 3 * repeat)
    res["batched_over_single"] = res["batched_per_run_s"] / res["single_run_s"]
    res["casadi_chunk_run_s"] = _casadi_chunk_run(model, load.f0, dt, p0, 3 * repeat)
    out(
        f"per run ({t_end:g} s at dt = {dt:g}): batched kernel ({kern.lanes} lanes) "
        f"{1e3 * res['batched_per_run_s']:.2f} ms, single-run path (the kernel, 1 lane) "
        f"{1e3 * res['single_run_s']:.2f} ms: ratio {res['batched_over_single']:.2f} (target <= {TARGET_RATIO}); "
        f"the former single-run path (CasADi-generated mapaccum chunk) {1e3 * res['casadi_chunk_run_s']:.2f} ms"
    )

    # 2. The Fig. 7 sweep on the local pool, and 4. the same on a Dask LocalCluster.
    sweep_grid = sw.Grid((0.02,), (45.0,), grid.freq_ratio[::5], grid.mu[::5]) if quick else grid
    with tempfile.TemporaryDirectory(prefix="rollersim-bench-") as tmp:
        sw.sweep(problem, sw.Grid((0.02,), (45.0,), (0.95,), (0.03,)), progress=False)  # warm-up: σ_q0, caches
        t0 = time.perf_counter()
        local = sw.sweep(problem, sweep_grid, Path(tmp) / "local", progress=False)
        res["sweep_s"] = time.perf_counter() - t0
        out(
            f"sweep {' x '.join(map(str, sweep_grid.shape))} = {sweep_grid.n_cases} runs, local threads: "
            f"{res['sweep_s']:.2f} s (target <= {TARGET_SWEEP_S:g} s for Fig. 7's 4 x 41 x 41 at 600 s)"
        )
        from distributed import LocalCluster  # noqa: PLC0415

        # Two worker processes, as on a cluster (quick: one in-process worker, to stay light in tests).
        cluster_kw = {"n_workers": 1, "threads_per_worker": 2, "processes": False}
        if not quick:
            cluster_kw = {"n_workers": 2, "threads_per_worker": 1, "processes": True}
        t0 = time.perf_counter()
        with LocalCluster(**cluster_kw, dashboard_address=None) as cluster:
            res["dask_start_s"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            remote = sw.sweep(problem, sweep_grid, Path(tmp) / "dask", scheduler=cluster.scheduler_address,
                              progress=False)  # fmt: skip
            res["dask_sweep_s"] = time.perf_counter() - t0
        res["dask_identical"] = float(
            all(
                np.array_equal(local.dataset[v].values, remote.dataset[v].values, equal_nan=True)
                for v in local.dataset.data_vars
            )
        )
        same = bool(res["dask_identical"])
        res["dask_over_local"] = res["dask_sweep_s"] / res["sweep_s"]
        out(
            f"same sweep on a Dask LocalCluster ({'1 in-process worker' if quick else '2 worker processes'}): "
            f"{res['dask_sweep_s']:.2f} s "
            f"({res['dask_over_local']:.2f} x the local pool; cluster start {res['dask_start_s']:.1f} s); "
            f"results {'bit-identical' if same else 'DIFFER'}"
        )

    res |= coupled(out, quick)

    # 3. One IPOPT optimisation per mass ratio.
    for mr in (0.02,) if quick else grid.mass_ratio:
        t0 = time.perf_counter()
        opt = ipopt.optimize_problem(problem, mr, 45.0, n_starts=1 if quick else 3)
        wall = time.perf_counter() - t0
        res[f"ipopt_{mr:g}_s"] = wall
        best = sw.grid_optimum(local.dataset, mr) if mr in sweep_grid.mass_ratio else None
        vs = f"; grid best {100 * best['eta']:.2f} %" if best else ""
        out(
            f"IPOPT m/m0 = {mr:g}: eta {100 * opt.eta:.2f} % at omega_d/omega0 = {opt.freq_ratio:.4f}, "
            f"mu = {opt.mu:.4f}{vs}; {opt.evaluations} simulations, {wall:.2f} s (target <= {TARGET_IPOPT_S:g} s)"
        )
    return res


def coupled(out=print, quick: bool = False, t: float | None = None, grid: int | None = None) -> dict:
    """Issue 17's figures on the coupled turbine; return them (s, and the ratio).

    Batched turbine16 per run against the single-run path, the coupled grid, the reduced model's optimisation.

    The single-run path is `rollersim.turbine` with the damper (its defaults: every sample observed), once per
    design as a user would call it; the batch is `rollersim.turbine.run.run_lanes` over `coupled.TASK_LANES` designs
    on two threads, at the design runs' output interval (`rollersim.optimize.coupled.DT_OUT`), as the grid runs it.
    With ``quick``: the paper's field (the compiled loop the tests share), 5-s records, 2 lanes and a 1 × 1 grid.
    `t` (s) and `grid` (points per axis) override the record and the grid (a shorter measurement on a busy machine).
    """
    import os  # noqa: PLC0415

    from rollersim.optimize import coupled as cp  # noqa: PLC0415
    from rollersim.turbine.coupled import with_damper  # noqa: PLC0415
    from rollersim.turbine.run import run_lanes, turbine  # noqa: PLC0415

    problem = cp.CoupledProblem(t=5.0, t_settle=2.0, turbulence="paper") if quick else cp.CoupledProblem()
    if t is not None:
        problem = replace(problem, t=float(t))
    n_lanes = 2 if quick else cp.TASK_LANES
    res: dict[str, float] = {}
    _, c16 = cp.reference_runs(problem)  # field, operating point and modes once, as the grid's tasks do
    designs = [(fr, 0.03) for fr in np.linspace(0.9, 1.0, n_lanes)]
    spec = problem.spec
    field = spec.field()
    kw = {"dt": problem.dt, "t_settle": problem.t_settle}
    turbine(field, problem.t, damper=problem.damper(*designs[0]), x0=problem.x0, **kw)  # warm-up: compile
    t0 = time.perf_counter()
    turbine(field, problem.t, damper=problem.damper(*designs[0]), x0=problem.x0, **kw)
    res["turbine16_single_run_s"] = time.perf_counter() - t0
    lanes = [with_damper(c16, problem.damper(*d)) for d in designs]
    workers = min(2, os.cpu_count() or 1)
    t0 = time.perf_counter()
    run_lanes(lanes, problem.t, dt_out=cp.DT_OUT, workers=workers, **kw)
    res["turbine16_batched_per_run_s"] = (time.perf_counter() - t0) / n_lanes
    res["turbine16_batched_over_single"] = res["turbine16_batched_per_run_s"] / res["turbine16_single_run_s"]
    out(
        f"turbine16 per run ({problem.t:g} s after {problem.t_settle:g} s, dt = {problem.dt:g} s): batched "
        f"({n_lanes} lanes, {workers} threads, output every {cp.DT_OUT:g} s) "
        f"{res['turbine16_batched_per_run_s']:.2f} s, single-run path (rollersim.turbine) "
        f"{res['turbine16_single_run_s']:.2f} s: ratio {res['turbine16_batched_over_single']:.2f} "
        f"(target <= {TARGET_TURBINE_RATIO})"
    )
    fr = (0.95,) if quick else cp.DEFAULT_FREQ_RATIO
    mu = (0.03,) if quick else cp.DEFAULT_MU
    if grid is not None:
        fr, mu = tuple(np.linspace(0.85, 1.05, grid)), tuple(np.linspace(0.0, 0.08, grid))
    with tempfile.TemporaryDirectory(prefix="rollersim-bench-") as tmp:
        t0 = time.perf_counter()
        cp.coupled_grid(problem, fr, mu, Path(tmp) / "store", workers=workers, progress=False)
        res["coupled_grid_s"] = time.perf_counter() - t0
    out(
        f"coupled grid {len(fr)} x {len(mu)} + the run without damper on {problem.t:g} s, {workers} local threads: "
        f"{res['coupled_grid_s']:.1f} s (target <= {TARGET_COUPLED_GRID_S:g} s for 9 x 9 on 600 s, 2 cores)"
    )
    red = cp.reduced_optimum(problem)
    res["reduced_optimum_s"] = red["wall_s"]
    res["reduced_load_s"] = red["load_s"]
    out(
        f"reduced model's optimum ({red['model']}): omega_d/omega0 = {red['freq_ratio']:.4f}, mu = {red['mu']:.4f}, "
        f"eta {100 * red['eta']:.2f} %, {red['wall_s']:.1f} s (of which the turbine load {red['load_s']:.1f} s, "
        "from the cache when it holds it)"
    )
    return res
