"""Figs. 7 and 8: the damper's tuning (ωd/ω0, μ) for four mass ratios at x0 = 45 m, V0 = 15 m/s, I = 0.1.

Fig. 7 is the grid of the paper (ωd/ω0 0.85–1.05 × μ 0–0.08, 41 × 41 at full size) on the design load; its
optimum is marked, beside IPOPT's (`rollersim.optimize`, the gradient optimum of the smooth law re-evaluated
with sign friction), and any secondary local maximum is located (the paper sees one for m = 0.01 m0). Fig. 8
is the two cuts through each optimum. The realisation scatter repeats the grid on every seed of the size.
"""

from __future__ import annotations

import numpy as np

from rollersim.studies.common import (
    MASS_RATIOS,
    NREL5MW_NOTE,
    X0,
    Comparison,
    Context,
    StudyResult,
    over_seeds,
    percent,
)

#: Fig. 7 caption (Zhang et al. 2014): per mass ratio, ωd/ω0, μ, η (%), Re (m) at the optimum.
PAPER_OPTIMA = {
    0.01: (0.975, 0.0312, 26.79, 1.703),
    0.02: (0.952, 0.0310, 31.84, 1.785),
    0.03: (0.952, 0.0308, 34.79, 1.785),
    0.04: (0.938, 0.0295, 37.26, 1.842),
}
#: η of a secondary maximum at least this far (in cells) from the optimum counts as a local maximum.
_LOCAL_MIN_CELLS = 2


def local_maxima(eta: np.ndarray, exclude: tuple[int, int], min_cells: int = _LOCAL_MIN_CELLS) -> list[tuple]:
    """Strict local maxima of a 2-D grid (all 8 neighbours lower), except within `min_cells` of `exclude`.

    Parameters
    ----------
    eta : (n, m) array
        Values on the grid; NaN cells (diverged runs) are never maxima.
    exclude : (i, j)
        The global optimum's cell.
    min_cells : int
        Chebyshev distance (cells) from `exclude` below which a maximum is the optimum's own plateau.

    Returns
    -------
    list of (i, j, value)
        Highest first.
    """
    padded = np.pad(np.where(np.isfinite(eta), eta, -np.inf), 1, constant_values=-np.inf)
    centre = padded[1:-1, 1:-1]
    n, m = eta.shape
    is_max = np.isfinite(centre)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                is_max &= centre > padded[1 + di : 1 + di + n, 1 + dj : 1 + dj + m]
    out = [
        (int(i), int(j), float(eta[i, j]))
        for i, j in zip(*np.nonzero(is_max), strict=True)
        if max(abs(i - exclude[0]), abs(j - exclude[1])) >= min_cells
    ]
    return sorted(out, key=lambda r: -r[2])


def _ipopt(ctx: Context, preset: str, mass_ratio: float):
    from rollersim.optimize.api import optimize  # noqa: PLC0415

    return optimize(preset, mass_ratio, X0, ctx.load(), method="ipopt")


def _plot_fig7(ds, preset: str, ipopt: dict, local: dict, path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    from rollersim.optimize.sweep import common_levels  # noqa: PLC0415

    fig = Figure(figsize=(10.4, 8.4), constrained_layout=True)
    FigureCanvasAgg(fig)
    fr, mu = ds.freq_ratio.values, ds.mu.values
    # One colour scale for all panels (one colour bar), so that the mass ratios compare at a glance.
    levels = common_levels(100 * ds["eta"].isel(x0=0).values)
    axes = []
    for k, mr in enumerate(ds.mass_ratio.values):
        ax = fig.add_subplot(2, 2, k + 1)
        axes.append(ax)
        eta = 100 * ds["eta"].sel(mass_ratio=mr).isel(x0=0).values
        cs = ax.contourf(fr, mu, eta.T, levels=levels, cmap="jet", extend="both")
        lines = ax.contour(fr, mu, eta.T, levels=levels[::4], colors="k", linewidths=0.4)
        ax.clabel(lines, fontsize=6, fmt="%.0f %%")
        i, j = np.unravel_index(np.nanargmax(eta), eta.shape)
        ax.plot(fr[i], mu[j], "k+", ms=14, mew=2, label=f"grid {eta[i, j]:.2f} %")
        opt = ipopt[float(mr)]
        ax.plot(opt.freq_ratio, opt.mu, "wx", ms=10, mew=2, label=f"IPOPT {percent(opt.eta):.2f} %")
        for i2, j2, v in local.get(float(mr), [])[:1]:
            ax.plot(fr[i2], mu[j2], "mo", mfc="none", ms=10, mew=1.5, label=f"local max {100 * v:.2f} %")
        p = PAPER_OPTIMA.get(round(float(mr), 4))
        if p is not None:
            ax.plot(p[0], p[1], "s", mfc="none", mec="w", ms=9, label=f"paper {p[2]:.2f} %")
        ax.set_title(f"({'abcd'[k]}) m = {mr:g} m0", fontsize=10)
        ax.set_xlabel("ωd/ω0")
        ax.set_ylabel("μ")
        # A grey legend: the white markers (IPOPT, paper) would vanish on a white one.
        ax.legend(fontsize=7, loc="upper left", facecolor="0.6", framealpha=0.9)
    fig.colorbar(cs, ax=axes, label="η (%)")
    fig.suptitle(f"Fig. 7: reduction ratio η, V0 = 15 m/s, I = 0.1, x0 = 45 m, preset {preset}", fontsize=11)
    fig.savefig(path, dpi=100)


def _plot_fig8(datasets: dict, path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    fig = Figure(figsize=(10.4, 4.0 * len(datasets)), constrained_layout=True)
    FigureCanvasAgg(fig)
    for row, (preset, ds) in enumerate(datasets.items()):
        ax_f = fig.add_subplot(len(datasets), 2, 2 * row + 1)
        ax_m = fig.add_subplot(len(datasets), 2, 2 * row + 2)
        for mr in ds.mass_ratio.values:
            eta = 100 * ds["eta"].sel(mass_ratio=mr).isel(x0=0).values
            i, j = np.unravel_index(np.nanargmax(eta), eta.shape)
            ax_f.plot(ds.freq_ratio.values, eta[:, j], label=f"m = {mr:g} m0")
            ax_m.plot(ds.mu.values, eta[i, :], label=f"m = {mr:g} m0")
        ax_f.set_xlabel("ωd/ω0 (μ optimal)")
        ax_m.set_xlabel("μ (ωd/ω0 optimal)")
        for ax in (ax_f, ax_m):
            ax.set_ylabel("η (%)")
            ax.set_title(f"preset {preset}", fontsize=9)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.suptitle("Fig. 8: effect of detuning, V0 = 15 m/s, I = 0.1, x0 = 45 m", fontsize=11)
    fig.savefig(path, dpi=100)


def _scatter(ctx: Context, preset: str) -> dict[float, dict[str, np.ndarray]]:
    """The grid optimum per mass ratio on every seed: arrays of freq_ratio, mu, eta over the seeds."""
    from rollersim.optimize.sweep import grid_optimum  # noqa: PLC0415

    rows: dict[float, dict[str, list]] = {mr: {"freq_ratio": [], "mu": [], "eta": []} for mr in MASS_RATIOS}
    for seed in ctx.size.seeds:
        ds = ctx.sweep(ctx.problem(preset, ctx.load(seed=seed)), ctx.fig7_grid())
        for mr in MASS_RATIOS:
            opt = grid_optimum(ds, mr)
            for k in rows[mr]:
                rows[mr][k].append(opt[k])
    return {mr: {k: np.array(v) for k, v in d.items()} for mr, d in rows.items()}


def fig7_fig8(ctx: Context) -> StudyResult:
    """Figs. 7–8: the (ωd/ω0, μ) grid per mass ratio, its optimum beside IPOPT's and the paper's."""
    res = StudyResult("fig7_fig8", "Figs. 7–8: optimum tuning per mass ratio (x0 = 45 m, V0 = 15 m/s, I = 0.1)")
    datasets, ipopts, locals_, scatter = {}, {}, {}, {}
    for preset in ctx.presets:
        ctx.say(f"  Fig. 7 grid, preset {preset}")
        datasets[preset] = ctx.sweep(ctx.problem(preset), ctx.fig7_grid())
        ctx.say(f"  Fig. 7 IPOPT optima, preset {preset}")
        ipopts[preset] = {mr: _ipopt(ctx, preset, mr) for mr in MASS_RATIOS}
        locals_[preset] = {}
        for mr in MASS_RATIOS:
            opt = ctx.optimum(preset, mr)
            eta = datasets[preset]["eta"].sel(mass_ratio=mr).isel(x0=0).values
            locals_[preset][mr] = local_maxima(eta, (opt["i"], opt["j"]))
        ctx.say(f"  Fig. 7 realisation scatter over seeds {ctx.size.seeds}, preset {preset}")
        scatter[preset] = _scatter(ctx, preset)
        _plot_fig7(datasets[preset], preset, ipopts[preset], locals_[preset], ctx.figure(f"fig7_{preset}.png"))
        res.figures.append(f"fig7_{preset}.png")
    _plot_fig8(datasets, ctx.figure("fig8.png"))
    res.figures.append("fig8.png")

    def row(quantity, unit, paper, pick, seeds=None, note="", source="Fig. 7 caption"):
        ours = {p: pick(p) for p in ctx.presets}
        mean, sd = over_seeds({p: seeds(p) for p in ctx.presets}) if seeds else ({}, {})
        res.comparisons.append(Comparison(quantity, unit, paper, ours, sd, source, note, mean))

    for mr, (fr_p, mu_p, eta_p, re_p) in PAPER_OPTIMA.items():
        row(
            f"η at the grid optimum, m = {mr:g} m0", "%", eta_p, lambda p, mr=mr: percent(ctx.optimum(p, mr)["eta"]),
            lambda p, mr=mr: 100 * scatter[p][mr]["eta"], NREL5MW_NOTE if "nrel5mw" in ctx.presets else "",
        )  # fmt: skip
        row(
            f"ωd/ω0 at the optimum, m = {mr:g} m0", "-", fr_p, lambda p, mr=mr: ctx.optimum(p, mr)["freq_ratio"],
            lambda p, mr=mr: scatter[p][mr]["freq_ratio"], f"grid spacing {0.2 / (ctx.size.grid - 1):.3g}",
        )  # fmt: skip
        row(
            f"μ at the optimum, m = {mr:g} m0", "-", mu_p, lambda p, mr=mr: ctx.optimum(p, mr)["mu"],
            lambda p, mr=mr: scatter[p][mr]["mu"],
            f"grid spacing {0.08 / (ctx.size.grid - 1):.3g}; η is flat in μ near the optimum (Fig. 8b)",
        )  # fmt: skip
        row(f"η of IPOPT's optimum, m = {mr:g} m0", "%", eta_p, lambda p, mr=mr: percent(ipopts[p][mr].eta))
        row(f"Re of IPOPT's optimum, m = {mr:g} m0", "m", re_p, lambda p, mr=mr: ipopts[p][mr].Re)
    lines = [
        "Secondary local maxima of η on the grid (strict maxima of the 8 neighbours, at least "
        f"{_LOCAL_MIN_CELLS} cells from the optimum; the paper sees one right of the optimum for m = 0.01 m0):",
        "",
        "| preset | m/m0 | local maxima (ωd/ω0, μ, η %) |",
        "|---|---|---|",
    ]
    for preset, ds in datasets.items():
        fr, mu = ds.freq_ratio.values, ds.mu.values
        for mr in MASS_RATIOS:
            found = locals_[preset][mr][:3]
            text = "; ".join(f"({fr[i]:.3f}, {mu[j]:.4f}, {100 * v:.2f})" for i, j, v in found) or "none"
            lines.append(f"| {preset} | {mr:g} | {text} |")
    res.text = "\n".join(lines)
    return res
