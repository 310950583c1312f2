"""Fig. 11 study: the paper's statistics from the two runs, and the aerodynamic against the total load."""

from __future__ import annotations

import numpy as np
import pytest

from rollersim.studies import performance
from rollersim.studies.common import Context, Size


@pytest.fixture(scope="module")
def ctx(tmp_path_factory):
    root = tmp_path_factory.mktemp("performance")
    (root / "out").mkdir()
    size = Size("test", t=120.0, grid=7, position_grid=5, n_x0=3, seeds=(1, 2))
    return Context(root / "out", size, presets=("paper",), store_root=root / "store")


def test_case_statistics_follow_from_the_runs(ctx):
    c = performance.case(ctx, "paper", ctx.load())
    q0, q = c["uncontrolled"].q, c["controlled"].q
    assert c["eta"] == pytest.approx(100 * (1 - np.std(q) / np.std(q0)), rel=1e-12)
    assert c["max_reduction"] == pytest.approx(100 * (1 - q.max() / q0.max()), rel=1e-12)
    # The roller cannot shift the mean deflection (Section 4.2): its reaction averages out over a record of
    # many cycles; 1 % of the mean bounds what a 120-s record's start-up transient leaves.
    assert abs(c["mean0"] - c["mean"]) < 0.01 * abs(c["mean0"])
    # The resonant peak of the uncontrolled response sits at the preset's ω0 within the 2π/T bin width.
    blade = ctx.blade("paper")
    assert abs(c["peak"] - blade.omega0) < 0.15 * blade.omega0


def test_the_aerodynamic_load_has_far_less_1p_than_the_total(ctx):
    # The reason the studies use f0aero_1 (common.LOAD_PART_WHY): the blade's gravity is a 1P term.
    aero, total = ctx.load(part="aero"), ctx.load(part="total")
    np.testing.assert_array_equal(aero.t, total.t)
    Omega = ctx.blade("paper").Omega
    w = np.fft.rfftfreq(aero.t.size, aero.dt) * 2 * np.pi
    k = np.argmin(abs(w - Omega))
    amp = {n: np.abs(np.fft.rfft(r.f0 - r.f0.mean()))[k - 2 : k + 3].max() for n, r in (("a", aero), ("t", total))}
    assert amp["t"] > 5 * amp["a"]


def test_fig11_rows_and_figure(ctx):
    res = performance.fig11(ctx)
    rows = {c.quantity: c for c in res.comparisons}
    assert rows["σq,0 (std without damper)"].paper == 0.1684
    assert rows["η (eq. 25)"].paper == 31.84
    assert set(rows["η (eq. 25)"].spread) == {"paper"}
    assert rows["η (eq. 25)"].ours["paper"] > 0  # the optimum damper reduces the response
    assert ctx.figure("fig11.png").read_bytes()[:4] == b"\x89PNG"
    assert "**total** modal load" in res.text
