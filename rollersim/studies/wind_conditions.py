"""Figs. 12–14: the 15 m/s optimum damper in other winds (Zhang et al. 2014, Section 4.2).

* `fig12_13`: V0 = 25 m/s (cut-out) and 11.4 m/s (rated), I = 0.1: reduction of the maximum and of the
  standard deviation of q, and the mean of q with and without the damper at 11.4, 15 and 25 m/s.
* `fig14`: I = 0.35 at 15 m/s: the roller's full rotations (`full_rotations`) and the time the damping
  effect takes to come back after them (`recovery_time`), the same over the seeds of the realisation
  scatter, and σq,0 at I = 0.3.

The damper is the 15 m/s, I = 0.1 optimum (`Context.damper`) throughout, as in the paper: it is not
re-tuned to the wind. The 2-DOF model runs at the rated rotor speed; at 11.4 m/s the turbine's own rotor
speed falls below rated in the lulls of the turbulence, which the load carries but the 2-DOF model does not.

Sign convention of θ (the model's, `derive/blade_roller.py`): θ is measured clockwise from the deformed blade
axis, θ = 0 pointing radially outward, where the centrifugal field holds the roller. A clockwise full
rotation is θ growing by 2π, a counter-clockwise one θ falling by 2π.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rollersim.core.validation import InputError, check_range
from rollersim.kernel.rk4 import DivergedError
from rollersim.studies.common import (
    LOAD_PART_WHY,
    PANEL_LETTERS,
    SEED,
    V0,
    Comparison,
    Context,
    I,
    StudyResult,
    percent,
)

#: Section 4.2 (Figs. 12–13): reduction of the maximum and of the standard deviation of q (%) by V0 (m/s).
PAPER_REDUCTION = {25.0: {"max": 30.72, "std": 26.38}, 11.4: {"max": 21.98, "std": 26.52}}
#: Section 4.2: mean of q (m), the same with and without the damper, by V0 (m/s).
PAPER_MEAN = {11.4: 0.240, 15.0: 0.225, 25.0: 0.118}
#: Figure of each wind of `fig12_13`, by V0 (m/s).
FIGURES = {25.0: "fig12.png", 11.4: "fig13.png"}
#: Fig. 14's turbulence intensity, and the intensity of Section 4.2's σq,0 comparison.
I_FIG14, I_HIGH = 0.35, 0.3
#: Section 4.2 (Fig. 14): 3 clockwise full rotations at t ≈ 190 s and 2 at t ≈ 210 s, no counter-clockwise ones.
PAPER_ROTATIONS = {"clockwise": 5, "counter-clockwise": 0, "first": 190.0, "last": 210.0}
#: Section 4.2: "the reestablishment of the damping effect ... requires almost one minute" (s).
PAPER_RECOVERY = 60.0
#: Section 4.2: σq,0 at I = 0.1 and I = 0.3 (m).
PAPER_SIGMA0 = {0.1: 0.1684, 0.3: 0.3915}
#: Window of the running standard deviation (s). It must resolve the paper's one-minute recovery, so it is
#: well under 60 s, and hold enough cycles for a steady σ: 20 s are 21 edgewise periods (2π/6.68 rad/s) and
#: 4 rotor periods (2π/1.267 rad/s), whose 1P part the damper leaves alone in both signals alike.
WINDOW = 20.0


@dataclass(frozen=True)
class Rotation:
    """One full rotation of the roller.

    Attributes
    ----------
    t : float
        When θ reaches the new multiple of 2π (s), interpolated linearly between samples.
    direction : int
        +1 clockwise (θ grew by 2π), −1 counter-clockwise (θ fell by 2π).
    turns : int
        The multiple k of the new equilibrium θ = 2πk.
    """

    t: float
    direction: int
    turns: int

    @property
    def clockwise(self) -> bool:
        """True for a clockwise rotation (θ increasing, the model's sign convention)."""
        return self.direction > 0


def full_rotations(t, theta) -> list[Rotation]:
    """The full rotations of the roller in a record of θ(t).

    The roller rests about an equilibrium θ = 2πk, k the multiple of 2π nearest θ(t[0]). A full rotation is
    θ reaching a neighbouring multiple 2π(k ± 1); that becomes the new k. A passage over the top of the
    track (θ = 2πk ± π) that turns back, and any back-and-forth crossing of 2πk itself, are not rotations:
    the roller only counts once it has gone the whole way round to the next equilibrium. (The sweep's
    ``rotations`` counts passages over the top instead.)

    Parameters
    ----------
    t : array_like
        Times (s), increasing, same length as `theta`.
    theta : array_like
        Roller angle (rad), clockwise positive.

    Returns
    -------
    list of Rotation
        In time order.
    """
    t = np.asarray(t, dtype=float)
    theta = np.asarray(theta, dtype=float)
    if t.ndim != 1 or t.shape != theta.shape or t.size < 2:
        raise InputError(f"t and theta must be 1-D of equal length >= 2; got shapes {t.shape}, {theta.shape}")
    two_pi = 2.0 * math.pi
    turns = theta / two_pi
    k = int(np.rint(turns[0]))
    rotations = []
    # θ can reach a multiple of 2π only in a step where floor(θ/2π) (from below) or ceil(θ/2π) (from above)
    # changes; "reaching" includes landing on it exactly, from either side.
    steps = np.flatnonzero((np.diff(np.floor(turns)) != 0) | (np.diff(np.ceil(turns)) != 0))
    for i in steps:
        while turns[i + 1] >= k + 1 or turns[i + 1] <= k - 1:
            j = k + 1 if turns[i + 1] >= k + 1 else k - 1
            s = (j - turns[i]) / (turns[i + 1] - turns[i])
            rotations.append(Rotation(float(t[i] + s * (t[i + 1] - t[i])), j - k, j))
            k = j
    return rotations


def running_std(x, n: int) -> np.ndarray:
    """Standard deviation of `x` over a centred window of `n` samples (odd), NaN where it does not fit.

    Parameters
    ----------
    x : array_like
        Signal, 1-D (any unit; the result has the same unit).
    n : int
        Window length in samples, odd, 3 <= n <= len(x).
    """
    x = np.asarray(x, dtype=float)
    if n % 2 == 0 or not 3 <= n <= x.size:
        raise InputError(f"window n = {n} must be odd and in [3, {x.size}] samples")
    # Cumulative sums of the centred signal keep the difference of two sums accurate (no large mean²).
    c = x - x.mean()
    s1 = np.concatenate(([0.0], np.cumsum(c)))
    s2 = np.concatenate(([0.0], np.cumsum(c * c)))
    mean = (s1[n:] - s1[:-n]) / n
    var = np.maximum((s2[n:] - s2[:-n]) / n - mean**2, 0.0)
    out = np.full(x.size, np.nan)
    out[n // 2 : n // 2 + var.size] = np.sqrt(var)
    return out


def _window_samples(t: np.ndarray, window: float) -> int:
    dt = float(t[1] - t[0])
    check_range("window", window, 2 * dt, float(t[-1] - t[0]), unit="s")
    return 2 * round(window / (2 * dt)) + 1


def worse_intervals(t, q_damped, q_free, window: float = WINDOW) -> list[tuple[float, float]]:
    """The intervals in which the damper makes things worse: running σ of q with it above that without.

    Parameters
    ----------
    t : array_like
        Times (s), uniform.
    q_damped, q_free : array_like
        q (m) with and without the damper on the same load.
    window : float
        Length of the centred window of the running standard deviation (s).

    Returns
    -------
    list of (float, float)
        (start, end) of each interval (s), in time order.
    """
    t = np.asarray(t, dtype=float)
    n = _window_samples(t, window)
    worse = running_std(q_damped, n) > running_std(q_free, n)  # NaN at the ends compares False
    edges = np.flatnonzero(np.diff(np.concatenate(([False], worse, [False])).astype(np.int8)))
    return [(float(t[a]), float(t[b - 1])) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def recovery_time(t, q_damped, q_free, after: float, window: float = WINDOW, level: float = 1.0) -> float:
    """How long after `after` the damping effect takes to come back (s).

    The effect is back at the first time t >= `after` at which the running standard deviation of q with
    the damper, over a centred window of `window` seconds, is at most `level` times the one without; 0 if
    it already is at `after`, NaN if it never is within the record (where the window fits).

    Parameters
    ----------
    t : array_like
        Times (s), uniform.
    q_damped, q_free : array_like
        q (m) with and without the damper on the same load.
    after : float
        Start of the count (s), e.g. the time of the last full rotation.
    window : float
        Window length (s).
    level : float
        Ratio of the running σ with the damper to the one without that counts as recovered (-): 1, the
        damper no worse than none; 1 − η, its effect over the whole record.
    """
    t = np.asarray(t, dtype=float)
    n = _window_samples(t, window)
    back = (t >= after) & (running_std(q_damped, n) <= level * running_std(q_free, n))
    return float(t[np.argmax(back)] - after) if back.any() else math.nan


def _runs(ctx: Context, preset: str, load):
    """The preset's blade with its 15 m/s optimum damper and without, on `load`: (controlled, uncontrolled).

    The order this module's tables use; the runs are `Context.pair`'s, shared with the other studies.
    """
    uncontrolled, controlled = ctx.pair(preset, load)
    return controlled, uncontrolled


def static_mean_shift(blade, damper) -> float:
    """Relative change of the static q under a constant load that the roller brings (-).

    At rest the roller sits at bq + θ = a q/x0 (eq. 22 without gravity and friction), which leaves eq. (21)
    the static stiffness k0 − Ω²m0 − Ω²me a²(1 + Re/x0): the mean of q grows by
    Ω²me a²(1 + Re/x0) / (k0 − Ω²m0 − Ω²me a²(1 + Re/x0)).
    """
    softening = blade.Omega**2 * damper.me * blade.a**2 * (1.0 + damper.Re / blade.x0_hub)
    return softening / (blade.k0 - blade.m0 * blade.Omega**2 - softening)


def _reduction(a: float, a0: float) -> float:
    """(a0 − a)/a0 in percent."""
    return percent((a0 - a) / a0)


def fig12_13(ctx: Context) -> StudyResult:
    """Figs. 12–13: the 15 m/s optimum damper at V0 = 25 and 11.4 m/s, I = 0.1; means at 11.4, 15, 25 m/s."""
    from rollersim.blade.analysis import reduction_ratio  # noqa: PLC0415

    ctx.say("fig12_13: the 15 m/s optimum damper at V0 = 25 and 11.4 m/s (Figs. 12-13)")
    runs = {}
    for v0 in (25.0, 11.4, V0):
        load = ctx.load(V0=v0)
        runs[v0] = {p: _runs(ctx, p, load) for p in ctx.presets}
        etas = ", ".join(f"{p} {percent(reduction_ratio(*runs[v0][p])):.2f} %" for p in ctx.presets)
        ctx.say(f"  V0 = {v0:g} m/s: η {etas}")
    shift = {p: static_mean_shift(ctx.blade(p), ctx.damper(p)) for p in ctx.presets}

    stats = {v0: {p: (c.stats("q"), u.stats("q")) for p, (c, u) in by.items()} for v0, by in runs.items()}
    why = "another load (turbine f0aero of the reconstruction, seed 1) and optimum; " + "V0 = {v0:g} m/s"
    comparisons = []
    for v0, paper in PAPER_REDUCTION.items():
        source = f"Section 4.2, Fig. {12 if v0 == 25.0 else 13}"
        comparisons += [
            Comparison(
                f"reduction of max q, V0 = {v0:g} m/s",
                "%",
                paper["max"],
                {p: _reduction(s["max"], s0["max"]) for p, (s, s0) in stats[v0].items()},
                source=source,
                note="one peak of one realisation: scatters more than σ; " + why.format(v0=v0),
            ),
            Comparison(
                f"reduction of σq (η), V0 = {v0:g} m/s",
                "%",
                paper["std"],
                {p: _reduction(s["std"], s0["std"]) for p, (s, s0) in stats[v0].items()},
                source=source,
                note=why.format(v0=v0),
            ),
            Comparison(
                f"σq,0 without damper, V0 = {v0:g} m/s",
                "m",
                None,
                {p: s0["std"] for p, (_, s0) in stats[v0].items()},
                source=source,
            ),
        ]
    for v0 in sorted(PAPER_MEAN):
        source = "Section 4.2"
        comparisons += [
            Comparison(
                f"mean of q without damper, V0 = {v0:g} m/s",
                "m",
                PAPER_MEAN[v0],
                {p: s0["mean"] for p, (_, s0) in stats[v0].items()},
                source=source,
                note="the mean aerodynamic in-plane load of the reconstructed rotor (BEM, pitch) and k0 of the preset",
            ),
            Comparison(
                f"mean of q with damper, V0 = {v0:g} m/s",
                "m",
                PAPER_MEAN[v0],
                {p: s["mean"] for p, (s, _) in stats[v0].items()},
                source=source,
            ),
            Comparison(
                f"mean of q with damper minus without, relative, V0 = {v0:g} m/s",
                "%",
                0.0,
                {p: percent((s["mean"] - s0["mean"]) / s0["mean"]) for p, (s, s0) in stats[v0].items()},
                source=source + " ('remains identical')",
                note="the roller's static centrifugal softening alone gives "
                + ", ".join(f"{percent(x):+.3f} % ({p})" for p, x in shift.items()),
            ),
        ]

    figures = []
    for v0, name in FIGURES.items():
        plot_wind(runs[v0], v0, ctx.figure(name))
        figures.append(name)
    return StudyResult(
        key="fig12_13",
        title="Figs. 12-13: other mean wind speeds",
        comparisons=comparisons,
        figures=figures,
        text=_wind_text(stats),
    )


def _wind_text(stats) -> str:
    """A table of σ, max and mean per wind and preset, and the load's definition (Markdown)."""
    lines = [
        "| V0 (m/s) | preset | σq,0 (m) | σq (m) | η (%) | max q0 (m) | max q (m) | mean q0 (m) | mean q (m) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for v0, by in stats.items():
        for p, (s, s0) in by.items():
            lines.append(
                f"| {v0:g} | {p} | {s0['std']:.4f} | {s['std']:.4f} | {_reduction(s['std'], s0['std']):.2f} | "
                f"{s0['max']:.4f} | {s['max']:.4f} | {s0['mean']:.4f} | {s['mean']:.4f} |"
            )
    return "\n".join(
        [
            *lines,
            "",
            "The damper is the 15 m/s, I = 0.1 optimum at every wind, not re-tuned; seed 1; the 2-DOF model runs "
            "at the rated rotor speed, also at 11.4 m/s where the turbine's speed dips below rated in the lulls. "
            + LOAD_PART_WHY,
        ]
    )


def plot_wind(runs, v0: float, path) -> None:
    """Figs. 12–13 per preset: (a) q(t) with and without the damper, (b) their Fourier amplitudes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    from rollersim.blade.analysis import fourier_amplitude  # noqa: PLC0415

    fig = Figure(figsize=(11.0, 3.4 * len(runs)), constrained_layout=True)
    FigureCanvasAgg(fig)
    for k, (preset, (controlled, uncontrolled)) in enumerate(runs.items()):
        ax_t, ax_f = fig.add_subplot(len(runs), 2, 2 * k + 1), fig.add_subplot(len(runs), 2, 2 * k + 2)
        for res, colour, label, alpha in (
            (uncontrolled, "0.55", "without damper", 1.0),
            (controlled, "C0", "with damper", 0.75),  # half transparent: the uncontrolled trace shows through
        ):
            ax_t.plot(res.t - res.t[0], res.q, color=colour, lw=0.5, label=label, alpha=alpha)
            omega, amp = fourier_amplitude(res.q, res.dt)
            keep = omega <= 12.0
            ax_f.plot(omega[keep], amp[keep], color=colour, lw=0.7, label=label, alpha=alpha)
        ax_t.set_xlabel("t from the record's start (s)")
        ax_t.set_ylabel("q (m)")
        ax_t.set_title(f"({PANEL_LETTERS[2 * k]}) preset {preset}: edgewise tip displacement", fontsize=9)
        ax_f.set_xlabel("ω (rad/s)")
        ax_f.set_ylabel("Fourier amplitude of q (m)")
        ax_f.set_title(f"({PANEL_LETTERS[2 * k + 1]}) preset {preset}: Fourier amplitude", fontsize=9)
        for ax in (ax_t, ax_f):
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    n = 12 if v0 == 25.0 else 13
    fig.suptitle(f"Fig. {n}: V0 = {v0:g} m/s, I = 0.1, m = 0.02 m0, x0 = 45 m, 15 m/s optimum damper", fontsize=10)
    fig.savefig(path, dpi=110)


def rotation_summary(t, theta, q_damped, q_free, window: float = WINDOW) -> dict:
    """Full rotations of one run, the recovery after the last and the intervals where the damper hurts.

    Parameters
    ----------
    t : array_like
        Times (s), uniform.
    theta : array_like
        Roller angle (rad) of the run with the damper.
    q_damped, q_free : array_like
        q (m) with and without the damper on the same load.
    window : float
        Window of the running standard deviations (s).

    Returns
    -------
    dict
        ``rotations`` (list of Rotation); ``clockwise``, ``counter_clockwise`` (counts); ``first``, ``last``
        (s, NaN without rotations); ``eta`` (eq. 25, whole record, -); ``recovery`` and ``recovery_full``
        (s after the last rotation until the damped running σ is at most the undamped one, resp. at most
        1 − η times it; NaN without rotations or without recovery); ``peak_ratio`` (the largest ratio of the
        damped running σ to the undamped one from the first rotation until ``recovery_full``, or the record's
        end; NaN without rotations); ``worse`` (the intervals (start, end), in s, in which the damped running
        σ is above the undamped one).
    """
    t = np.asarray(t, dtype=float)
    rotations = full_rotations(t, theta)
    eta = 1.0 - float(np.std(q_damped)) / float(np.std(q_free))
    first = rotations[0].t if rotations else math.nan
    last = rotations[-1].t if rotations else math.nan

    def recovery(level: float) -> float:
        return recovery_time(t, q_damped, q_free, last, window, level) if rotations else math.nan

    recovery_full = recovery(1.0 - eta)
    peak_ratio = math.nan
    if rotations:
        n = _window_samples(t, window)
        ratio = running_std(q_damped, n) / running_std(q_free, n)
        end = t[-1] if math.isnan(recovery_full) else last + recovery_full
        episode = ratio[(t >= first) & (t <= end)]
        peak_ratio = float(np.nanmax(episode)) if np.any(np.isfinite(episode)) else math.nan
    return {
        "rotations": rotations,
        "clockwise": sum(r.clockwise for r in rotations),
        "counter_clockwise": sum(not r.clockwise for r in rotations),
        "first": first,
        "last": last,
        "eta": eta,
        "recovery": recovery(1.0),
        "recovery_full": recovery_full,
        "peak_ratio": peak_ratio,
        "worse": worse_intervals(t, q_damped, q_free, window),
    }


def fig14(ctx: Context) -> StudyResult:
    """Fig. 14: I = 0.35 at 15 m/s: the roller's full rotations, the recovery after them, over the seeds too."""
    ctx.say(f"fig14: I = {I_FIG14:g} at {V0:g} m/s: full rotations of the roller (Fig. 14)")
    seeds = tuple(dict.fromkeys((SEED, *ctx.size.seeds)))
    summary: dict[str, dict[int, dict]] = {p: {} for p in ctx.presets}
    headline = {}
    diverged = {}
    for seed in seeds:
        try:
            load = ctx.load(I=I_FIG14, seed=seed)
        except DivergedError as exc:
            if seed == SEED:
                raise
            # The scatter is then taken over the other seeds; the report names the lost one and why.
            diverged[seed] = exc.t
            ctx.say(f"  seed {seed}: the turbine run behind the load diverged at t = {exc.t:.1f} s; seed left out")
            continue
        for p in ctx.presets:
            controlled, uncontrolled = _runs(ctx, p, load)
            # Times from the record's start, as the paper's time axes (the turbine's start-up is discarded).
            t = controlled.t - controlled.t[0]
            summary[p][seed] = rotation_summary(t, controlled.theta, controlled.q, uncontrolled.q)
            if seed == SEED:
                headline[p] = (t, controlled, uncontrolled)
        counts = ", ".join(
            f"{p} {summary[p][seed]['clockwise']}/{summary[p][seed]['counter_clockwise']}" for p in ctx.presets
        )
        ctx.say(f"  seed {seed}: full rotations (cw/ccw) {counts}")

    sigma0 = {}
    for level in (I, I_HIGH):
        load = ctx.load(I=level)
        sigma0[level] = {p: _runs(ctx, p, load) for p in ctx.presets}
    sigma0 = {
        level: {p: (u.stats("q")["std"], 1.0 - c.stats("q")["std"] / u.stats("q")["std"]) for p, (c, u) in by.items()}
        for level, by in sigma0.items()
    }

    ran = tuple(summary[ctx.presets[0]])
    first = {p: summary[p][SEED] for p in ctx.presets}
    counts = {p: np.array([s["clockwise"] + s["counter_clockwise"] for s in summary[p].values()]) for p in ctx.presets}
    none = [p for p in ctx.presets if not first[p]["rotations"]]
    realisation = "our turbulence realisation (seed 1) is not the paper's" + (
        f"; no full rotation in it ({', '.join(none)})" if none else ""
    )
    source = "Section 4.2, Fig. 14"

    def row(quantity, unit, paper, key, note=realisation, src=source):
        values = {p: float(key(first[p])) for p in ctx.presets}
        return Comparison(quantity, unit, paper, values, source=src, note=note)

    comparisons = [
        row("clockwise full rotations, I = 0.35, seed 1", "-", PAPER_ROTATIONS["clockwise"], lambda s: s["clockwise"]),
        row(
            "counter-clockwise full rotations, I = 0.35, seed 1",
            "-",
            PAPER_ROTATIONS["counter-clockwise"],
            lambda s: s["counter_clockwise"],
            note="the direction is random (Section 4.2); " + realisation,
        ),
        row("time of the first full rotation", "s", PAPER_ROTATIONS["first"], lambda s: s["first"]),
        row("time of the last full rotation", "s", PAPER_ROTATIONS["last"], lambda s: s["last"]),
        row(
            f"damping back after the last full rotation: damped running σ ({WINDOW:g} s) ≤ undamped",
            "s",
            PAPER_RECOVERY,
            lambda s: s["recovery"],
            src=source + " ('almost one minute')",
            note=realisation + "; 0: the damped σ never rose above the undamped one",
        ),
        row(
            f"damping back after the last full rotation: damped running σ ({WINDOW:g} s) ≤ (1 − η) undamped",
            "s",
            PAPER_RECOVERY,
            lambda s: s["recovery_full"],
            src=source + " ('almost one minute')",
            note=realisation + "; η of the whole record",
        ),
        row(
            "peak running σ with over without damper, from the first full rotation until the damping is back",
            "-",
            None,
            lambda s: s["peak_ratio"],
            src=source + " (above 1 between 200 s and 300 s: 'even increased')",
            note=realisation + "; above 1: the damper made the response worse",
        ),
        Comparison(
            f"full rotations per {ctx.size.t:g}-s record, mean over seeds {', '.join(map(str, ran))}",
            "-",
            float(PAPER_ROTATIONS["clockwise"] + PAPER_ROTATIONS["counter-clockwise"]),
            {p: float(counts[p].mean()) for p in ctx.presets},
            spread={p: float(counts[p].std()) for p in ctx.presets},
            source=source + " (the paper's one realisation)",
            note="realisation scatter: the paper ran one turbulence field"
            + "".join(f"; seed {k}: turbine run diverged at {v:.1f} s, left out" for k, v in diverged.items()),
        ),
        row("η at I = 0.35, seed 1", "%", None, lambda s: percent(s["eta"]), note=""),
        Comparison(
            "σq,0 at I = 0.1",
            "m",
            PAPER_SIGMA0[0.1],
            {p: sigma0[I][p][0] for p in ctx.presets},
            source="Section 4.2",
            note="our aerodynamic load and preset (see Fig. 11)",
        ),
        Comparison(
            "σq,0 at I = 0.3",
            "m",
            PAPER_SIGMA0[0.3],
            {p: sigma0[I_HIGH][p][0] for p in ctx.presets},
            source="Section 4.2",
            note="our aerodynamic load and preset, one realisation",
        ),
        Comparison(
            "σq,0 at I = 0.3 over σq,0 at I = 0.1",
            "-",
            PAPER_SIGMA0[0.3] / PAPER_SIGMA0[0.1],
            {p: sigma0[I_HIGH][p][0] / sigma0[I][p][0] for p in ctx.presets},
            source="Section 4.2 (ratio of its two values)",
            note="I grows ×3; the paper's σq,0 less, ours more: the reconstructed rotor's load is not linear in I",
        ),
        Comparison(
            "η at I = 0.3",
            "%",
            None,
            {p: percent(sigma0[I_HIGH][p][1]) for p in ctx.presets},
            source="Section 4.2 ('works similarly well as in Fig. 11')",
        ),
    ]
    figure = "fig14.png"
    plot_fig14(headline, first, ctx.figure(figure))
    return StudyResult(
        key="fig14",
        title="Fig. 14: high turbulence, full rotations of the roller",
        comparisons=comparisons,
        figures=[figure],
        text=_fig14_text(summary, ran, diverged),
    )


def _fig14_text(summary, seeds, diverged) -> str:
    """Per seed and preset: the rotations, η, the recovery and the worse intervals; the definitions (Markdown)."""
    lines = [
        "| seed | preset | full rotations (t in s, cw/ccw) | η (%) | back (s) | back to 1 − η (s) | peak ratio | "
        "damper worse (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def fmt(x: float, digits: int = 1) -> str:
        return "–" if math.isnan(x) else f"{x:.{digits}f}"

    for seed in seeds:
        for p, by_seed in summary.items():
            s = by_seed[seed]
            rot = ", ".join(f"{r.t:.1f} {'cw' if r.clockwise else 'ccw'}" for r in s["rotations"]) or "none"
            worse = ", ".join(f"{a:.0f}–{b:.0f}" for a, b in s["worse"] if b - a >= 1.0) or "none"
            lines.append(
                f"| {seed} | {p} | {rot} | {percent(s['eta']):.2f} | {fmt(s['recovery'])} | "
                f"{fmt(s['recovery_full'])} | {fmt(s['peak_ratio'], 2)} | "
                f"{worse} |"
            )
    return "\n".join(
        [
            *lines,
            "",
            "Times from the record's start (the turbine's 30-s start-up discarded), seed 1 the headline case. A full "
            "rotation is θ reaching the multiple of 2π next to the one the roller rests about (a passage over the "
            "top that turns back does not count); θ is clockwise positive (the model's convention), so a clockwise "
            "rotation is θ growing by 2π. 'Back' is the first time after the last full rotation at which the running "
            f"standard deviation of q over a centred {WINDOW:g}-s window is, with the damper, at most the one without "
            "(at most 1 − η times it: the damper's effect over the whole record); the peak ratio is the largest ratio "
            "of the two running σ from the first rotation until the effect is back; 'damper worse' lists the intervals "
            "of 1 s or more where it is above. The runs start at rest, so the first seconds carry a start-up "
            "transient. Our turbulence realisations are not the paper's: rotations come at other times, in other "
            "numbers, or not at all.",
            *(
                f"Seed {k}: the 13-DOF turbine run behind the load diverged at t = {v:.1f} s "
                "(rollersim.turbine.loads), "
                "so the seed is left out of the scatter."
                for k, v in diverged.items()
            ),
        ]
    )


def plot_fig14(runs, summary, path) -> None:
    """Fig. 14 per preset: (a) q(t) with and without the damper, (b) θ(t) with the full rotations marked."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    fig = Figure(figsize=(11.0, 3.4 * len(runs)), constrained_layout=True)
    FigureCanvasAgg(fig)
    for k, (preset, (t, controlled, uncontrolled)) in enumerate(runs.items()):
        s = summary[preset]
        ax_q, ax_th = fig.add_subplot(len(runs), 2, 2 * k + 1), fig.add_subplot(len(runs), 2, 2 * k + 2)
        ax_q.plot(t, uncontrolled.q, color="0.55", lw=0.5, label="without damper")
        ax_q.plot(t, controlled.q, color="C0", lw=0.5, alpha=0.75, label="with damper")
        for j, (start, end) in enumerate(s["worse"]):
            label = f"damper worse than none ({WINDOW:g}-s σ)" if j == 0 else None
            ax_q.axvspan(start, end, color="C3", alpha=0.15, lw=0, label=label)
        if not math.isnan(s["recovery_full"]):
            ax_q.axvline(s["last"] + s["recovery_full"], color="C2", lw=1.0, label="damping back to 1 − η")
        ax_th.plot(t, controlled.theta, color="C0", lw=0.6, label="θ")
        for clockwise, marker, label in ((True, "^", "clockwise full rotation"), (False, "v", "counter-clockwise")):
            pick = [r for r in s["rotations"] if r.clockwise == clockwise]
            if pick:
                ax_th.plot([r.t for r in pick], [2 * math.pi * r.turns for r in pick], marker, color="C3", label=label)
        ax_q.set_ylabel("q (m)")
        ax_th.set_ylabel("θ (rad), clockwise")
        ax_q.set_title(f"({PANEL_LETTERS[2 * k]}) preset {preset}: edgewise tip displacement", fontsize=9)
        ax_th.set_title(
            f"({PANEL_LETTERS[2 * k + 1]}) preset {preset}: roller angle, {len(s['rotations'])} full rotations",
            fontsize=9,
        )
        for ax in (ax_q, ax_th):
            ax.set_xlabel("t from the record's start (s)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    fig.suptitle("Fig. 14: V0 = 15 m/s, I = 0.35, seed 1, m = 0.02 m0, x0 = 45 m, 15 m/s optimum damper", fontsize=10)
    fig.savefig(path, dpi=110)
