"""Figs. 7–8 study: local maxima of the η grid, and the study's optimum against IPOPT's and the grid's."""

from __future__ import annotations

import numpy as np
import pytest

from rollersim.studies import design
from rollersim.studies.common import MASS_RATIOS, Context, Size


def test_local_maxima_finds_a_secondary_peak_and_skips_the_optimum_plateau():
    i, j = np.meshgrid(np.arange(21), np.arange(21), indexing="ij")
    eta = np.exp(-((i - 6) ** 2 + (j - 6) ** 2) / 8) + 0.5 * np.exp(-((i - 15) ** 2 + (j - 12) ** 2) / 4)
    eta[0, 0] = np.nan  # a diverged run is never a maximum
    found = design.local_maxima(eta, exclude=(6, 6))
    assert [(a, b) for a, b, _ in found] == [(15, 12)]
    assert found[0][2] == pytest.approx(eta[15, 12])
    assert design.local_maxima(eta, exclude=(6, 6), min_cells=20) == []


def test_local_maxima_needs_all_eight_neighbours_lower():
    eta = np.zeros((5, 5))
    eta[2, 2] = eta[2, 3] = 1.0  # a ridge of two equal cells: neither is strictly higher than the other
    assert design.local_maxima(eta, exclude=(0, 0)) == []


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("design")
    (root / "out").mkdir()
    # 60-s records keep the turbine load generation to a few seconds; a 9 × 9 grid still has an interior optimum.
    size = Size("test", t=60.0, grid=9, position_grid=5, n_x0=3, seeds=(1, 2))
    ctx = Context(root / "out", size, presets=("paper",), store_root=root / "store")
    return ctx, design.fig7_fig8(ctx)


def test_fig7_rows_hold_the_papers_caption_and_our_optimum(study):
    ctx, res = study
    rows = {c.quantity: c for c in res.comparisons}
    assert rows["η at the grid optimum, m = 0.02 m0"].paper == 31.84
    assert rows["Re of IPOPT's optimum, m = 0.04 m0"].paper == 1.842
    for mr in MASS_RATIOS:
        grid = rows[f"η at the grid optimum, m = {mr:g} m0"].ours["paper"]
        assert grid == pytest.approx(100 * ctx.optimum("paper", mr)["eta"])
        # IPOPT searches the continuum the grid samples: its optimum, re-evaluated with sign friction, is not
        # worse than the grid's best cell by more than the grid's own resolution error (1 percentage point on a
        # 9 × 9 grid, where η changes by ~2 points between neighbouring cells near the optimum).
        assert rows[f"η of IPOPT's optimum, m = {mr:g} m0"].ours["paper"] >= grid - 1.0
        spread = rows[f"η at the grid optimum, m = {mr:g} m0"].spread["paper"]
        assert spread > 0  # two turbulence seeds give two different optima


def test_fig7_figures_are_written(study):
    ctx, res = study
    assert res.figures == ["fig7_paper.png", "fig8.png"]
    for name in res.figures:
        assert ctx.figure(name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| paper | 0.01 |" in res.text
