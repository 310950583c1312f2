"""Fig. 11: the optimum damper (m = 0.02 m0, x0 = 45 m) on the design load, with and without it.

Time series and Fourier amplitudes of q and θ, the paper's statistics, their scatter over the seeds of the
size, and the same case on the total modal load (gravity and inertial coupling included) for contrast
(`rollersim.studies.common.LOAD_PART_WHY`).
"""

from __future__ import annotations

import numpy as np

from rollersim.studies.common import (
    MASS_RATIO,
    NREL5MW_NOTE,
    PANEL_LETTERS,
    X0,
    Comparison,
    Context,
    StudyResult,
    over_seeds,
    percent,
)

#: Section 4.2 (Zhang et al. 2014), Fig. 11: maximum and std of q without/with the damper (m), max |θ| (rad),
#: the edgewise peak (rad/s).
PAPER = {
    "max0": 0.770,
    "max": 0.637,
    "max_reduction": 17.27,
    "std0": 0.1684,
    "std": 0.1148,
    "eta": 31.84,
    "theta_max": 0.6287,
    "peak": 6.67,
    "Re": 1.785,
}


def case(ctx: Context, preset: str, load) -> dict:
    """The Fig. 11 pair on `load`: the two runs and their statistics (m, rad, %)."""
    from rollersim.blade.analysis import fourier_amplitude, reduction_ratio  # noqa: PLC0415

    blade, damper = ctx.blade(preset, X0), ctx.damper(preset, MASS_RATIO, X0)
    un, co = ctx.pair(preset, load)
    q0, q, theta = un.q, co.q, co.theta
    omega, amp0 = fourier_amplitude(q0, load.dt)
    band = omega > 2.5 * blade.Omega  # above the 1P and 2P peaks: the resonant one
    return {
        "uncontrolled": un,
        "controlled": co,
        "max0": float(np.max(q0)),
        "max": float(np.max(q)),
        "max_reduction": percent(1 - np.max(q) / np.max(q0)),
        "std0": float(np.std(q0)),
        "std": float(np.std(q)),
        "eta": percent(reduction_ratio(co, un)),
        "mean0": float(np.mean(q0)),
        "mean": float(np.mean(q)),
        "theta_max": float(np.max(np.abs(theta))),
        "theta_mean": float(np.mean(theta)),
        "peak": float(omega[band][np.argmax(amp0[band])]),
        "Re": damper.Re,
    }


def _plot(cases: dict, dt: float, path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    from rollersim.blade.analysis import fourier_amplitude  # noqa: PLC0415

    fig = Figure(figsize=(11, 3.0 * 2 * len(cases)), constrained_layout=True)
    FigureCanvasAgg(fig)
    for row, (preset, c) in enumerate(cases.items()):
        un, co = c["uncontrolled"], c["controlled"]
        axes = [fig.add_subplot(2 * len(cases), 2, 4 * row + k + 1) for k in range(4)]
        # Time from the record's start, as in every figure; the controlled trace half transparent over the other.
        axes[0].plot(un.t - un.t[0], un.q, lw=0.5, label="without damper")
        axes[0].plot(co.t - co.t[0], co.q, lw=0.5, alpha=0.75, label="with damper")
        axes[0].set_ylabel("q (m)")
        for series, label in ((un.q, "without damper"), (co.q, "with damper")):
            omega, amp = fourier_amplitude(series, dt)
            axes[1].plot(omega, amp, lw=0.7, alpha=0.85, label=label)
        axes[1].set_xlim(0, 12)
        axes[1].set_ylabel("|Q(ω)| (m)")
        axes[2].plot(co.t - co.t[0], co.theta, lw=0.5, color="C2")
        axes[2].set_ylabel("θ (rad)")
        omega, amp = fourier_amplitude(co.theta, dt)
        axes[3].plot(omega, amp, lw=0.7, color="C2")
        axes[3].set_xlim(0, 12)
        axes[3].set_ylabel("|Θ(ω)| (rad)")
        for k, ax in enumerate(axes):
            ax.set_xlabel("t from the record's start (s)" if k % 2 == 0 else "ω (rad/s)")
            ax.set_title(f"({PANEL_LETTERS[4 * row + k]}) preset {preset}", fontsize=9)  # one letter per panel
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7)
    fig.suptitle("Fig. 11: V0 = 15 m/s, I = 0.1, m = 0.02 m0, x0 = 45 m, optimal ωd and μ", fontsize=11)
    fig.savefig(path, dpi=100)


def fig11(ctx: Context) -> StudyResult:
    """Fig. 11 and Section 4.2's statistics, with the realisation scatter and the total-load contrast."""
    res = StudyResult("fig11", "Fig. 11: performance of the optimum damper (m = 0.02 m0, x0 = 45 m)")
    cases, seeds, total = {}, {}, {}
    for preset in ctx.presets:
        cases[preset] = case(ctx, preset, ctx.load())
        seeds[preset] = [case(ctx, preset, ctx.load(seed=s)) for s in ctx.size.seeds]
        total[preset] = case(ctx, preset, ctx.load(part="total"))
    _plot(cases, ctx.load().dt, ctx.figure("fig11.png"))
    res.figures.append("fig11.png")
    rows = (
        ("max of q without damper", "m", "max0", ""),
        ("max of q with damper", "m", "max", ""),
        ("reduction of the max", "%", "max_reduction", ""),
        ("σq,0 (std without damper)", "m", "std0", "the aerodynamic f0 (see Loads above)"),
        ("σq (std with damper)", "m", "std", ""),
        ("η (eq. 25)", "%", "eta", NREL5MW_NOTE if "nrel5mw" in ctx.presets else ""),
        ("max |θ|", "rad", "theta_max", ""),
        ("edgewise peak of |Q(ω)| without damper", "rad/s", "peak", "ω0 of the preset (paper 6.679 rad/s)"),
    )
    for quantity, unit, key, note in rows:
        mean, sd = over_seeds({p: [c[key] for c in seeds[p]] for p in ctx.presets})
        res.comparisons.append(
            Comparison(
                quantity, unit, PAPER[key], {p: cases[p][key] for p in ctx.presets}, sd, "Section 4.2", note, mean
            )
        )
    res.comparisons.append(
        Comparison(
            "Re of the optimum", "m", PAPER["Re"], {p: cases[p]["Re"] for p in ctx.presets}, source="Fig. 11 caption",
            note="the preset's grid optimum (Figs. 7–8)",
        )
    )  # fmt: skip
    res.comparisons.append(
        Comparison("mean of θ", "rad", 0.0, {p: cases[p]["theta_mean"] for p in ctx.presets}, source="Section 4.2")
    )
    res.comparisons.append(
        Comparison(
            "mean of q, without − with damper", "m", 0.0,
            {p: cases[p]["mean0"] - cases[p]["mean"] for p in ctx.presets}, source="Section 4.2",
            note="the paper: 'the mean value of q(t) with or without control remains identical'",
        )
    )  # fmt: skip
    lines = [
        "The same case on the **total** modal load f0_1 (the blade's gravity and the inertial coupling "
        "included, seed 1), against the paper's numbers:",
        "",
        "| preset | σq,0 (m) | σq (m) | η (%) | max without (m) | mean (m) |",
        "|---|---|---|---|---|---|",
        f"| the paper's Fig. 11 | {PAPER['std0']} | {PAPER['std']} | {PAPER['eta']} | {PAPER['max0']} | 0.225 |",
    ]
    for p, c in total.items():
        lines.append(
            f"| {p} | {c['std0']:.4f} | {c['std']:.4f} | {c['eta']:.2f} | {c['max0']:.3f} | {c['mean0']:.3f} |"
        )
    lines += ["", "Per seed (aerodynamic load):", "", "| preset | seed | σq,0 (m) | σq (m) | η (%) | max |θ| (rad) |"]
    lines.append("|---|---|---|---|---|---|")
    for p, rows_p in seeds.items():
        for s, c in zip(ctx.size.seeds, rows_p, strict=True):
            lines.append(f"| {p} | {s} | {c['std0']:.4f} | {c['std']:.4f} | {c['eta']:.2f} | {c['theta_max']:.3f} |")
    res.text = "\n".join(lines)
    return res
