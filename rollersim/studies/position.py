"""Figs. 9 and 10: the damper's position x0 and mass ratio, each with ωd/ω0 and μ optimal.

One sweep over (m/m0, x0, ωd/ω0, μ) on the design load; at every (m/m0, x0) the best (ωd/ω0, μ) cell is
the "optimal" tuning of the paper's figures. Fig. 9: η against x0/L per mass ratio and against m/m0 per
position; Fig. 10: max |θ| against μ (ωd/ω0 optimal, from Fig. 7's grid) and against x0/L.
"""

from __future__ import annotations

import numpy as np

from rollersim.studies.common import MASS_RATIOS, X0, Comparison, Context, StudyResult, percent

#: Fig. 9's mass ratios (up to 0.05, Section 4.1).
MASS_RATIOS_9 = (0.01, 0.02, 0.03, 0.04, 0.05)
#: Positions of Fig. 9(b) (m from the hub centre): "between 40 m and 50 m" (Section 4.1).
POSITIONS_9B = (40.0, 45.0, 50.0)
#: Section 4.1: η at x0 = 45 m for m = 0.02 and 0.05 m0 (%), and the range of max |θ| at the optima (rad).
PAPER_ETA_45 = {0.02: 31.84, 0.05: 38.94}
PAPER_THETA_RANGE = (0.3, 0.95)


def positions(ctx: Context, L: float) -> tuple[float, ...]:
    """x0 values (m): `ctx.size.n_x0` from 0.3 L to 0.95 L, and the positions of Fig. 9(b)."""
    grid = np.linspace(0.3 * L, 0.95 * L, ctx.size.n_x0)
    return tuple(sorted({round(float(x), 6) for x in grid} | set(POSITIONS_9B)))


def _grid(ctx: Context, L: float):
    from rollersim.optimize.sweep import Grid  # noqa: PLC0415

    n = ctx.size.position_grid
    return Grid(MASS_RATIOS_9, positions(ctx, L), tuple(np.linspace(0.85, 1.05, n)), tuple(np.linspace(0.0, 0.08, n)))


def best_per_case(ds) -> dict[str, np.ndarray]:
    """η and max |θ| at the best (ωd/ω0, μ) cell of each (mass_ratio, x0): arrays of shape (n_m, n_x0)."""
    eta = ds["eta"].values
    flat = np.where(np.isfinite(eta), eta, -np.inf).reshape(eta.shape[0], eta.shape[1], -1)
    k = np.argmax(flat, axis=2)
    take = lambda a: np.take_along_axis(a.reshape(flat.shape), k[..., None], axis=2)[..., 0]  # noqa: E731
    return {"eta": take(eta), "theta_max": take(ds["theta_max"].values)}


def _plot(results: dict, fig7: dict, path9, path10) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    n = len(results)
    f9, f10 = (
        Figure(figsize=(10.4, 3.8 * n), constrained_layout=True),
        Figure(figsize=(10.4, 3.8 * n), constrained_layout=True),
    )
    FigureCanvasAgg(f9)
    FigureCanvasAgg(f10)
    for row, (preset, r) in enumerate(results.items()):
        x_over_L = np.array(r["x0"]) / r["L"]
        a, b = f9.add_subplot(n, 2, 2 * row + 1), f9.add_subplot(n, 2, 2 * row + 2)
        for k, mr in enumerate(MASS_RATIOS_9):
            a.plot(x_over_L, 100 * r["eta"][k], "o-", ms=3, label=f"m = {mr:g} m0")
        for x in POSITIONS_9B:
            i = r["x0"].index(x)
            b.plot(MASS_RATIOS_9, 100 * r["eta"][:, i], "o-", ms=3, label=f"x0 = {x:g} m")
        a.set_xlabel("x0/L")
        b.set_xlabel("m/m0")
        c, d = f10.add_subplot(n, 2, 2 * row + 1), f10.add_subplot(n, 2, 2 * row + 2)
        ds = fig7[preset]
        for mr in MASS_RATIOS:
            eta = ds["eta"].sel(mass_ratio=mr).isel(x0=0).values
            i, _ = np.unravel_index(np.nanargmax(eta), eta.shape)
            c.plot(ds.mu.values, ds["theta_max"].sel(mass_ratio=mr).isel(x0=0).values[i], label=f"m = {mr:g} m0")
        for k, mr in enumerate(MASS_RATIOS_9):
            d.plot(x_over_L, r["theta_max"][k], "o-", ms=3, label=f"m = {mr:g} m0")
        c.set_xlabel("μ (ωd/ω0 optimal)")
        d.set_xlabel("x0/L (ωd/ω0, μ optimal)")
        for ax, ylab in ((a, "η (%)"), (b, "η (%)"), (c, "max |θ| (rad)"), (d, "max |θ| (rad)")):
            ax.set_ylabel(ylab)
            ax.set_title(f"preset {preset}", fontsize=9)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    f9.suptitle("Fig. 9: η against the position and the mass ratio, ωd and μ optimal", fontsize=11)
    f10.suptitle("Fig. 10: maximum roller angle", fontsize=11)
    f9.savefig(path9, dpi=100)
    f10.savefig(path10, dpi=100)


def fig9_fig10(ctx: Context) -> StudyResult:
    """Figs. 9–10: η and max |θ| against x0/L and m/m0, (ωd/ω0, μ) optimal at each point."""
    res = StudyResult("fig9_fig10", "Figs. 9–10: position and mass ratio of the damper")
    results, fig7 = {}, {}
    for preset in ctx.presets:
        L = ctx.blade(preset).L
        grid = _grid(ctx, L)
        ctx.say(f"  Fig. 9 sweep ({grid.n_cases} cases), preset {preset}")
        best = best_per_case(ctx.sweep(ctx.problem(preset), grid))
        results[preset] = {**best, "x0": list(grid.x0), "L": L}
        fig7[preset] = ctx.sweep(ctx.problem(preset), ctx.fig7_grid())
    _plot(results, fig7, ctx.figure("fig9.png"), ctx.figure("fig10.png"))
    res.figures += ["fig9.png", "fig10.png"]
    i45 = {p: r["x0"].index(X0) for p, r in results.items()}
    for mr, eta_p in PAPER_ETA_45.items():
        k = MASS_RATIOS_9.index(mr)
        res.comparisons.append(
            Comparison(
                f"η at x0 = 45 m, m = {mr:g} m0 (optimal tuning)", "%", eta_p,
                {p: percent(r["eta"][k, i45[p]]) for p, r in results.items()}, source="Section 4.1",
                note=f"the best cell of a {ctx.size.position_grid}² grid; Fig. 7 uses {ctx.size.grid}²",
            )
        )  # fmt: skip
    gain = {p: 100 * (r["eta"][4, i45[p]] / r["eta"][1, i45[p]] - 1) for p, r in results.items()}
    res.comparisons.append(
        Comparison("increase of η from m = 0.02 to 0.05 m0, x0 = 45 m", "%", 22.30, gain, source="Section 4.1")
    )
    for label, lo, hi in (("x0/L < 0.5", 0.0, 0.5), ("x0/L ≥ 0.7", 0.7, 1.0)):
        res.comparisons.append(
            Comparison(
                f"best η at {label}, m = 0.02 m0", "%", None,
                {p: percent(np.max(_band(r, 1, lo, hi), initial=-np.inf)) for p, r in results.items()},
                source="Section 4.1",
                note="the paper: 'not acceptable' below 0.5, 'not improved much' beyond 0.7",
            )
        )  # fmt: skip
    theta = {p: [ctx.optimum(p, mr)["theta_max"] for mr in MASS_RATIOS] for p in ctx.presets}
    res.comparisons.append(
        Comparison(
            "smallest max |θ| at the Fig. 7 optima",
            "rad",
            PAPER_THETA_RANGE[0],
            {p: min(v) for p, v in theta.items()},
            source="Section 4.1",
        )
    )
    res.comparisons.append(
        Comparison(
            "largest max |θ| at the Fig. 7 optima",
            "rad",
            PAPER_THETA_RANGE[1],
            {p: max(v) for p, v in theta.items()},
            source="Section 4.1",
        )
    )
    lines = ["η (%) with (ωd/ω0, μ) optimal at each point:", ""]
    for p, r in results.items():
        lines += [f"preset {p}:", "", "| x0 (m) | x0/L | " + " | ".join(f"m = {m:g}" for m in MASS_RATIOS_9) + " |"]
        lines.append("|---|---|" + "---|" * len(MASS_RATIOS_9))
        for i, x in enumerate(r["x0"]):
            cells = " | ".join(f"{100 * r['eta'][k, i]:.2f}" for k in range(len(MASS_RATIOS_9)))
            lines.append(f"| {x:.2f} | {x / r['L']:.3f} | {cells} |")
        lines.append("")
    res.text = "\n".join(lines)
    return res


def _band(r: dict, k: int, lo: float, hi: float) -> np.ndarray:
    """η of mass ratio index `k` at positions lo ≤ x0/L < hi."""
    x = np.array(r["x0"]) / r["L"]
    return r["eta"][k][(x >= lo) & (x < hi)]
