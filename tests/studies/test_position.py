"""Figs. 9–10 study: the best tuning per (mass ratio, x0), and η's growth with position and mass."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from rollersim.studies import position
from rollersim.studies.common import Context, Size

DIMS = ("mass_ratio", "x0", "freq_ratio", "mu")


def test_best_per_case_takes_the_best_cell_of_each_point_and_its_angle():
    rng = np.random.default_rng(3)
    eta = rng.uniform(0, 0.3, (2, 3, 4, 5))
    eta[1, 2, 0, 0] = np.nan  # a diverged run must not win
    theta = rng.uniform(0, 1, eta.shape)
    ds = xr.Dataset({"eta": (DIMS, eta), "theta_max": (DIMS, theta)})
    best = position.best_per_case(ds)
    for a in range(2):
        for b in range(3):
            cell = np.unravel_index(np.nanargmax(eta[a, b]), eta[a, b].shape)
            assert best["eta"][a, b] == eta[a, b][cell]
            assert best["theta_max"][a, b] == theta[a, b][cell]


def test_positions_span_the_blade_and_hold_fig_9b():
    ctx = Context(".", Size("test", t=60.0, grid=5, position_grid=5, n_x0=4, seeds=(1,)))
    xs = position.positions(ctx, 63.0)
    assert xs[0] == pytest.approx(0.3 * 63)
    assert xs[-1] == pytest.approx(0.95 * 63)
    assert set(position.POSITIONS_9B) <= set(xs)
    assert list(xs) == sorted(set(xs))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("position")
    (root / "out").mkdir()
    size = Size("test", t=60.0, grid=7, position_grid=7, n_x0=3, seeds=(1,))
    ctx = Context(root / "out", size, presets=("paper",), store_root=root / "store")
    return ctx, position.fig9_fig10(ctx)


def test_eta_grows_towards_the_tip_and_with_mass(study):
    _, res = study
    rows = {c.quantity: c for c in res.comparisons}
    # The centrifugal field x0 Ω² drives the roller (Section 4.1): near the root (x0/L < 0.5) it does little.
    low = rows["best η at x0/L < 0.5, m = 0.02 m0"].ours["paper"]
    high = rows["best η at x0/L ≥ 0.7, m = 0.02 m0"].ours["paper"]
    assert high > low + 5.0
    assert (
        rows["η at x0 = 45 m, m = 0.05 m0 (optimal tuning)"].ours["paper"]
        > rows["η at x0 = 45 m, m = 0.02 m0 (optimal tuning)"].ours["paper"]
    )
    assert rows["increase of η from m = 0.02 to 0.05 m0, x0 = 45 m"].paper == 22.30


def test_figures_9_and_10_are_written(study):
    ctx, res = study
    assert res.figures == ["fig9.png", "fig10.png"]
    assert all(ctx.figure(n).stat().st_size > 10_000 for n in res.figures)
