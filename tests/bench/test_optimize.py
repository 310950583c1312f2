"""`rollersim bench optimize` runs end to end (reduced sizes; its figures are not asserted: no timed tests)."""

from rollersim.bench import optimize as bench


def test_bench_optimize_quick_runs_and_reports_every_figure():
    lines = []
    res = bench.optimize(out=lines.append, quick=True)
    for key in ("batched_per_run_s", "single_run_s", "batched_over_single", "sweep_s", "dask_sweep_s", "ipopt_0.02_s"):
        assert res[key] > 0, key
    for key in ("turbine16_batched_per_run_s", "turbine16_single_run_s", "coupled_grid_s", "reduced_optimum_s"):
        assert res[key] > 0, key
    assert res["dask_identical"] == 1.0  # the Dask sweep gives the local pool's bits
    text = "\n".join(lines)
    for needle in ("per run", "sweep", "Dask LocalCluster", "IPOPT m/m0 = 0.02", "target", "turbine16 per run",
                   "coupled grid", "reduced model's optimum"):  # fmt: skip
        assert needle in text, needle
