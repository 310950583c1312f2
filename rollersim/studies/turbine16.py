"""Fig. 15 and Table 3: the 2-DOF optimum damper in each blade of the coupled turbine (16-DOF model).

Section 4.3 of the paper puts the optimum roller of Fig. 11 (m = 0.02 m0, x0 = 45 m, ωd and μ optimal) into
each blade of the 13-DOF turbine and runs the 16-DOF model in the turbulence field of Fig. 11 (V0 = 15 m/s,
I = 0.1). Here the run without dampers is the 13-DOF run behind the design load (`Context.turbine_run`);
the run with dampers is `rollersim.turbine` with the damper in the same field, with the same time step,
start-up and record, so the two differ by the dampers only. The damper is the Fig. 7 grid optimum of the
``nrel5mw`` preset, whose blade is the turbine's own (its m0, k0, c0 are the turbine's edgewise modal
values). Blade 1's edgewise tip response is also compared with the 2-DOF model's on the design load (the
Fig. 11 case). Every seed of the size is run, for the realisation scatter.

Section 4.3 reworked (`section43`, issue 17): three designs of the roller (m = 0.02 m0 at x0 = 45 m) side by
side in turbine16, in the field of seed `SEED`:

* (a) **the paper's procedure**: the 2-DOF optimum of the open-loop reduced model (the Fig. 7 optimum of the
  ``nrel5mw`` preset on the aerodynamic f0), tested in turbine16 (the run above, reused);
* (b) **the consistent reduced model's optimum** (`rollersim.turbine.reduced`: the turbine's blade at its coupled
  edgewise mode on the asymmetric excitation, what ``rollersim.optimize.api.optimize(...,
  reduced_model="consistent")`` optimises), its ωd relative to the coupled rotating-frame edgewise frequency,
  tuned with ``RollerDamper.from_tuning(consistent_blade(V0, x0=X0), ...)``;
* (c) **the coupled optimum** found on turbine16 itself (`rollersim.optimize.coupled`: a grid of
  `Size.coupled_grid` points per axis on the record of the size, then `Size.coupled_search` batches of the
  compass search from (b)); the designs (a) and (b) are evaluated designs of that search too.

Each with blade 1's in-plane tip deflection −IPDefl1: the reductions of the std of its edgewise band (0.8-1.4 Hz)
and of its total std, and the change of the DEL of RootMxc1 (m = 10), every objective of
`rollersim.optimize.coupled.design_objectives` on the runs read every `rollersim.optimize.coupled.DT_OUT`; and what
each reduced model predicts for its own design, so that the report says which one predicts turbine16.
"""

from __future__ import annotations

import math
import time

import numpy as np

from rollersim.studies.common import MASS_RATIO, SEED, V0, X0, Comparison, Context, I, StudyResult, over_seeds, percent

#: The preset whose 2-DOF optimum goes into the turbine: its blade is the turbine's blade.
PRESET = "nrel5mw"

#: Section 4.3 (Zhang et al. 2014), Fig. 15: blade 1's edgewise tip displacement without / with the dampers,
#: max and std (m) and their reductions (%).
PAPER = {
    "max0": 0.751,
    "max": 0.628,
    "max_reduction": 16.38,
    "std0": 0.138,
    "std": 0.099,
    "std_reduction": 28.26,
}

#: Table 3 (Zhang et al. 2014): std without / with the dampers. Rows: key, the paper's symbol and what it
#: is, unit, our channel, paper without, paper with. q̇12 is the paper's deviation of the hub speed from its
#: nominal value; our q12_dot is the rotor speed relative to the nacelle, which differs from it by the
#: constant Ω0, so its std is the same. The pitch is collective; BldPitch1 is in deg.
TABLE3 = (
    ("q1", "q1 (blade-1 flap tip)", "m", "qf1", 0.9732, 0.9738),
    ("q7", "q7 (tower-top fore-aft)", "m", "q7", 0.0759, 0.0760),
    ("q8", "q8 (tower-top side-side)", "m", "q8", 0.0145, 0.0143),
    ("q12_dot", "q̇12 (rotor speed deviation)", "rad/s", "q12_dot", 0.0149, 0.0147),
    ("pitch", "pitch angle", "rad", "BldPitch1", 0.04519, 0.04522),
)

#: Lower edge of the resonant band, in multiples of Ω: above the 1P and 2P peaks (as in the Fig. 11 study).
RESONANT_BAND = 2.5

#: Model keys of the comparisons: the turbine, the turbine without gravity (seed 1 only), the 2-DOF model.
TURBINE, NO_GRAVITY, TWO_DOF = "turbine16", "turbine16, g = 0", "2dof"

#: Design keys of Section 4.3 reworked (`section43`): the paper's procedure, the consistent reduced model's
#: optimum, the coupled optimum.
PAPER_DESIGN, CONSISTENT_DESIGN, COUPLED_DESIGN = "(a) paper's procedure", "(b) consistent model", "(c) coupled"
DESIGNS = (PAPER_DESIGN, CONSISTENT_DESIGN, COUPLED_DESIGN)
#: The objective the coupled optimum is ranked by (`rollersim.optimize.coupled.OBJECTIVES`): the edgewise band,
#: where a roller acts, as the paper's σ (its f0 has no 1P gravity swing).
OBJECTIVE = "edge_std"


def edgewise_stats(q: np.ndarray, dt: float, Omega: float) -> dict[str, float]:
    """Statistics of an edgewise tip displacement record, as Section 4.3 reports them, and its two parts.

    Parameters
    ----------
    q : array
        Edgewise tip displacement (m), uniformly sampled.
    dt : float
        Sample interval (s).
    Omega : float
        Rotor speed (rad/s), for the 1P peak and the resonant band.

    Returns
    -------
    dict
        ``max`` and ``std`` (m); ``std_res`` (m), the std of the part above `RESONANT_BAND` Ω (the blade's
        eigenvibration, where the damper acts), from the Fourier amplitudes by Parseval (each bin of
        amplitude A carries A²/2 of the variance); ``peak_1p`` (m), the largest Fourier amplitude within
        Ω/2 of Ω (the gravity and rotational-sampling response the damper cannot act on).
    """
    from rollersim.blade.analysis import fourier_amplitude  # noqa: PLC0415

    omega, amp = fourier_amplitude(q, dt)
    band = omega > RESONANT_BAND * Omega
    return {
        "max": float(np.max(q)),
        "std": float(np.std(q)),
        "std_res": float(np.sqrt(0.5 * np.sum(amp[band] ** 2))),
        "peak_1p": float(np.max(amp[np.abs(omega - Omega) < 0.5 * Omega])),
    }


def _pair_stats(without: dict, with_: dict) -> dict[str, float]:
    """One model's statistics without and with the damper, and the changes (%)."""
    out = {f"{k}0": v for k, v in without.items()} | dict(with_)
    out["max_reduction"] = percent(1 - with_["max"] / without["max"])
    out["std_reduction"] = percent(1 - with_["std"] / without["std"])
    out["std_res_reduction"] = percent(1 - with_["std_res"] / without["std_res"])
    out["peak_1p_change"] = percent(with_["peak_1p"] / without["peak_1p"] - 1)
    return out


def table3_stds(ds) -> dict[str, float]:
    """The std of each Table 3 quantity in a turbine run (SI units; the pitch in rad)."""
    out = {}
    for key, _, _, channel, _, _ in TABLE3:
        x = ds[channel].values
        out[key] = float(np.std(np.deg2rad(x) if channel.startswith("BldPitch") else x))
    return out


def damped_run(ctx: Context, seed: int, damper, structure=None):
    """The 16-DOF run with `damper` in every blade at x0, in the field of the undamped run of `seed`.

    It is called as `rollersim.turbine.loads.turbine_loads` calls the 13-DOF run (same field, record, step and
    start-up), with the damper added (None: the 13-DOF run itself) and `structure` (default the shipped
    NREL 5 MW); returns the channels as an `xarray.Dataset`.
    """
    from rollersim.turbine.run import turbine  # noqa: PLC0415

    spec = ctx.load_spec(V0, I, seed)
    run = turbine(spec.field(), spec.t, dt=spec.dt, t_settle=spec.t_settle, damper=damper, x0=X0, turbine=structure)
    return run.to_xarray()


def gravity_free_stats(ctx: Context, blade, damper) -> dict[str, float]:
    """Blade 1's edgewise statistics (`_pair_stats`) of the turbine without gravity (g = 0), seed `SEED`.

    The paper's σ of 0.138 m leaves no room for the blade's 1P gravity response of our turbine (0.44 m
    amplitude), as its f0 does not (`rollersim.studies.common.LOAD_PART_WHY`): this pair is the turbine read
    the same way, without the blade's (and the rollers') weight.
    """
    import dataclasses  # noqa: PLC0415

    from rollersim.turbine.structure import nrel5mw_turbine  # noqa: PLC0415

    structure = dataclasses.replace(nrel5mw_turbine(), gravity=0.0)
    t0 = time.perf_counter()
    without = damped_run(ctx, SEED, None, structure)
    with_ = damped_run(ctx, SEED, damper, structure)
    ctx.say(f"  13- and 16-DOF runs without gravity, seed {SEED}: {time.perf_counter() - t0:.1f} s")
    dt = float(without.attrs["dt_out"])
    return _pair_stats(
        edgewise_stats(without["qe1"].values, dt, blade.Omega), edgewise_stats(with_["qe1"].values, dt, blade.Omega)
    )


def seed_case(ctx: Context, seed: int, blade, damper) -> dict:
    """The with/without pair of one seed: both turbine runs, the 2-DOF pair on that seed's load, statistics.

    Parameters
    ----------
    ctx : Context
        The studies' context (loads, record length).
    seed : int
        Turbulence seed.
    blade : rollersim.BladeModal
        The 2-DOF blade (preset `PRESET`, damper at x0).
    damper : rollersim.RollerDamper
        The damper of every blade.

    Returns
    -------
    dict
        ``without``, ``with`` (the 13- and 16-DOF Datasets), ``two_dof`` (uncontrolled, controlled
        `SimulationResult`), ``stats`` per model key (`_pair_stats`), ``table3`` (key → (without, with)),
        ``theta_max`` per model key (rad).
    """
    from rollersim.blade.simulate import simulate  # noqa: PLC0415

    load = ctx.load(V0, I, seed)  # first: it says so when it generates the undamped run
    without = ctx.turbine_run(V0, I, seed)
    t0 = time.perf_counter()
    with_ = damped_run(ctx, seed, damper)
    ctx.say(f"  16-DOF run with dampers, seed {seed}, {ctx.size.t:g} s: {time.perf_counter() - t0:.1f} s")
    un, co = simulate(blade, None, load), simulate(blade, damper, load)
    dt = float(without.attrs["dt_out"])
    Omega = blade.Omega
    t13, t16 = table3_stds(without), table3_stds(with_)
    return {
        "without": without,
        "with": with_,
        "two_dof": (un, co),
        "stats": {
            TURBINE: _pair_stats(
                edgewise_stats(without["qe1"].values, dt, Omega), edgewise_stats(with_["qe1"].values, dt, Omega)
            ),
            TWO_DOF: _pair_stats(edgewise_stats(un.q, load.dt, Omega), edgewise_stats(co.q, load.dt, Omega)),
        },
        "table3": {k: (t13[k], t16[k]) for k in t13},
        "theta_max": {TURBINE: float(np.max(np.abs(with_["theta1"].values))), TWO_DOF: float(np.max(np.abs(co.theta)))},
    }


def _plot(case: dict, Omega: float, path) -> None:
    """Fig. 15 in the paper's layout: (a) blade 1's edgewise tip displacement, (b) its Fourier amplitude."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    from rollersim.blade.analysis import fourier_amplitude  # noqa: PLC0415

    without, with_ = case["without"], case["with"]
    co2 = case["two_dof"][1]
    t = without["t"].values
    dt = float(without.attrs["dt_out"])
    series = (
        (t, without["qe1"].values, "16-DOF without dampers", "without", {"color": "C0"}),
        (t, with_["qe1"].values, "16-DOF with dampers", "with", {"color": "C3"}),
        (co2.t, co2.q, "2-DOF with damper, aerodynamic load (Fig. 11 case)", "2-DOF", {"color": "0.5", "alpha": 0.8}),
    )
    fig = Figure(figsize=(11, 7.2), constrained_layout=True)
    FigureCanvasAgg(fig)
    ax_t, ax_f = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2)
    for tt, q, label, _, style in series[:2]:
        ax_t.plot(tt, q, lw=0.5, label=label, **style)
    ax_t.set_xlabel("t (s)")
    ax_t.set_ylabel("edgewise tip displacement (m)")
    ax_t.set_title("(a) time series, blade 1", fontsize=10)
    # Linear, as the paper's, but cut above the resonant band's peaks: our 1P peak (blade gravity) is ~30× them
    # and would flatten them; its height is written instead.
    top, peaks = 0.0, []
    for _, q, label, short, style in series:
        omega, amp = fourier_amplitude(q, dt)
        ax_f.plot(omega, amp, lw=0.7, label=label, **style)
        top = max(top, float(np.max(amp[omega > RESONANT_BAND * Omega])))
        peaks.append(f"{edgewise_stats(q, dt, Omega)['peak_1p']:.3f} m {short}")
    ax_f.set_ylim(0, 1.5 * top)
    ax_f.annotate(
        f"1P peaks off scale: {', '.join(peaks)}",
        (Omega, 1.5 * top), xytext=(6, -12), textcoords="offset points", fontsize=8,
    )  # fmt: skip
    ax_f.set_xlim(0, 12)
    ax_f.set_xlabel("ω (rad/s)")
    ax_f.set_ylabel("Fourier amplitude (m)")
    ax_f.set_title("(b) Fourier amplitude", fontsize=10)
    for ax in (ax_t, ax_f):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(
        f"Fig. 15: 16-DOF turbine, V0 = {V0:g} m/s, I = {I:g}, seed {SEED}, m = {MASS_RATIO:g} m0, x0 = {X0:g} m, "
        f"{PRESET} optimum",
        fontsize=11,
    )
    fig.savefig(path, dpi=100)


def fig15_table3(ctx: Context) -> StudyResult:
    """Fig. 15 and Table 3: the optimum dampers in the coupled turbine, with the realisation scatter."""
    res = StudyResult("fig15_table3", "Fig. 15 and Table 3: the optimum dampers in the 16-DOF turbine model")
    ctx.say(f"  2-DOF optimum damper, preset {PRESET}")
    opt = ctx.optimum(PRESET, MASS_RATIO)
    blade, damper = ctx.blade(PRESET, X0), ctx.damper(PRESET, MASS_RATIO, X0)
    seeds = tuple(ctx.size.seeds) if SEED in ctx.size.seeds else (SEED, *ctx.size.seeds)
    cases = {}
    for seed in seeds:
        cases[seed] = seed_case(ctx, seed, blade, damper)
        if seed != SEED:  # only the headline seed's records are plotted
            for k in ("without", "with", "two_dof"):
                del cases[seed][k]
    head = cases[SEED]
    head["stats"][NO_GRAVITY] = gravity_free_stats(ctx, blade, damper)
    _plot(head, blade.Omega, ctx.figure("fig15.png"))
    res.figures.append("fig15.png")
    scatter = [cases[s] for s in ctx.size.seeds]
    multi = len(scatter) > 1

    def scatter_of(values: dict[str, list[float]]) -> tuple[dict[str, float], dict[str, float]]:
        """Mean and s.d. over the seeds per model (none from a single seed)."""
        return over_seeds(values) if multi else ({}, {})

    s16 = head["stats"][TURBINE]
    attrs = head["without"].attrs
    # The edge mode's in-plane first moment at the trim pitch.
    pitch = math.radians(float(attrs["trim_pitch_deg"]))
    se = math.cos(pitch) * float(attrs["p_Se_c"]) - math.sin(pitch) * float(attrs["p_Se_s"])
    gravity_share = percent(damper.m * blade.a / se)
    why_1p = (
        f"the blade's 1P gravity response dominates ours (Fourier peak {s16['peak_1p0']:.3f} m; README, Turbine "
        "loads); the 2-DOF case runs on the aerodynamic load, without it"
    )
    why_reduction = (
        f"the damper acts on the resonant part (std above {RESONANT_BAND:g}Ω −{s16['std_res_reduction']:.1f} %) "
        f"while the rollers' weight (m·a = {gravity_share:.2f} % of the blade's Se) moves the 1P peak by "
        f"{s16['peak_1p_change']:+.2f} %"
    )
    rows = (
        ("max of blade 1's edgewise tip displacement without dampers", "m", "max0", why_1p),
        ("max of blade 1's edgewise tip displacement with dampers", "m", "max", why_1p),
        ("reduction of the max", "%", "max_reduction", why_reduction),
        ("std of blade 1's edgewise tip displacement without dampers", "m", "std0", why_1p),
        ("std of blade 1's edgewise tip displacement with dampers", "m", "std", why_1p),
        ("reduction of the std", "%", "std_reduction", why_reduction),
        (f"std above {RESONANT_BAND:g}Ω (resonant part) without dampers", "m", "std_res0", ""),
        (f"std above {RESONANT_BAND:g}Ω (resonant part) with dampers", "m", "std_res", ""),
        (f"reduction of the std above {RESONANT_BAND:g}Ω", "%", "std_res_reduction", ""),
        ("change of the 1P Fourier peak with dampers", "%", "peak_1p_change", "paper: 'the component related to Ω "
         "is unaffected'"),
    )  # fmt: skip
    for quantity, unit, key, note in rows:
        mean, sd = scatter_of({m: [c["stats"][m][key] for c in scatter] for m in (TURBINE, TWO_DOF)})
        res.comparisons.append(
            Comparison(
                quantity, unit, PAPER.get(key), {m: head["stats"][m][key] for m in (TURBINE, NO_GRAVITY, TWO_DOF)},
                sd, "Section 4.3", note, mean,
            )
        )  # fmt: skip
    mean, sd = scatter_of({m: [c["theta_max"][m] for c in scatter] for m in (TURBINE, TWO_DOF)})
    res.comparisons.append(
        Comparison("max |θ| of roller 1", "rad", None, dict(head["theta_max"]), sd, "Section 4.3", mean=mean)
    )
    t3 = head["table3"]
    ratio = {r[0]: t3[r[0]][0] / r[4] for r in TABLE3}
    loops = "the speed loops differ (the NREL baseline's gain-scheduled PI here, the paper's own one-state controller)"
    causes = {
        "q12_dot": f"at {ratio['pitch']:.2f}× the paper's pitch std: {loops}",
        "pitch": loops,
    }
    for key, name, unit, _, paper0, paper1 in TABLE3:
        for k, label, paper in ((0, "without", paper0), (1, "with", paper1)):
            mean, sd = scatter_of({TURBINE: [c["table3"][key][k] for c in scatter]})
            cause = causes.get(key, "the reconstructed turbine and turbulence model")
            res.comparisons.append(
                Comparison(
                    f"std of {name} {label} dampers", unit, paper, {TURBINE: t3[key][k]}, sd, "Table 3",
                    _note(t3[key][k], paper, sd.get(TURBINE), cause), mean,
                )
            )  # fmt: skip
        mean, sd = scatter_of({TURBINE: [percent(c["table3"][key][1] / c["table3"][key][0] - 1) for c in scatter]})
        res.comparisons.append(
            Comparison(
                f"change of the std of {name} with dampers", "%", None,
                {TURBINE: percent(t3[key][1] / t3[key][0] - 1)}, sd, "Table 3",
                f"Table 3's two columns give {percent(paper1 / paper0 - 1):+.2f} %", mean,
            )
        )  # fmt: skip
    rows43, text43 = section43(ctx, head, opt)
    res.comparisons += rows43
    res.text = _text(ctx, cases, opt, damper) + "\n\n" + text43
    return res


def _decimated(ds, dt_out: float):
    """The run `ds` (an `xarray.Dataset` of a turbine run) as a `TurbineResult` read every `dt_out` s.

    A run's channels are its state's, sample by sample (`rollersim.turbine.run.run_lanes` writes the step indices
    t_settle/dt, t_settle/dt + every, …): every n-th sample of a run written every step is, bit for bit, the run
    written every n steps (tested), so the objectives of the design runs apply without running it again.
    """
    from rollersim.turbine.result import TurbineResult  # noqa: PLC0415

    every = round(dt_out / float(ds.attrs["dt_out"]))
    names = [n for n in ds.data_vars if ds[n].dims == ("t",)]
    return TurbineResult(
        t=ds["t"].values[::every],
        channels={n: ds[n].values[::every] for n in names},
        units={n: str(ds[n].attrs.get("units", "")) for n in names},
        descriptions={n: str(ds[n].attrs.get("long_name", "")) for n in names},
        attrs=dict(ds.attrs),
    )


def _edge_cut(un: np.ndarray, co: np.ndarray, dt: float) -> float:
    """Reduction (%) of the std of the edgewise band (`rollersim.turbine.reduced.EDGE_BAND_HZ`) from `un` to `co`."""
    from rollersim.turbine.reduced import EDGE_BAND_HZ, band_std  # noqa: PLC0415

    return percent(1 - band_std(co, dt, EDGE_BAND_HZ) / band_std(un, dt, EDGE_BAND_HZ))


def consistent_optimum(ctx: Context) -> dict:
    """(b): the consistent reduced model's optimum on the design field of seed `SEED`, and its own prediction.

    The consistent model of the turbine13 run behind the design load (`rollersim.turbine.reduced.turbine_reduced`,
    the whole f0), optimised by IPOPT as ``rollersim.optimize.api.optimize(..., reduced_model="consistent")`` does;
    the damper tuned on `rollersim.turbine.reduced.consistent_blade` (ωd relative to the coupled rotating-frame
    edgewise frequency). Returns freq_ratio, mu, eta, the damper, and ``edge_cut`` (%) the model's own edge-band
    reduction (from the turbine's state at the record's start, as `rollersim.turbine.reduced.reproduction`).
    """
    from rollersim.blade.params import RollerDamper  # noqa: PLC0415
    from rollersim.blade.simulate import simulate  # noqa: PLC0415
    from rollersim.optimize import ipopt  # noqa: PLC0415
    from rollersim.optimize.problem import Problem  # noqa: PLC0415
    from rollersim.turbine.reduced import consistent_blade, turbine_reduced  # noqa: PLC0415

    t0 = time.perf_counter()
    inputs = turbine_reduced(ctx.load_spec(V0, I, SEED), model="consistent")
    opt = ipopt.optimize_problem(Problem(inputs.preset, inputs.excitation, reduced=inputs), MASS_RATIO, X0)
    damper = RollerDamper.from_tuning(consistent_blade(V0, x0=X0), MASS_RATIO, opt.freq_ratio, opt.mu)
    blade, load = inputs.blade(X0), inputs.excitation
    un = simulate(blade, None, load, initial=inputs.initial_state(False))
    co = simulate(blade, damper, load, initial=inputs.initial_state(True))
    ctx.say(f"  consistent reduced model's optimum: {time.perf_counter() - t0:.1f} s")
    return {
        "freq_ratio": opt.freq_ratio,
        "mu": opt.mu,
        "eta": percent(opt.eta),
        "damper": damper,
        "edge_cut": _edge_cut(un.q, co.q, load.dt),
        "omega_ref": blade.tuning_frequency,
        "describe": inputs.describe(),
    }


def section43(ctx: Context, head: dict, opt_a: dict) -> tuple[list[Comparison], str]:
    """Section 4.3 reworked: designs (a), (b), (c) side by side in turbine16 (module docstring).

    Parameters
    ----------
    ctx : Context
        The studies' context (its size sets the coupled grid and search).
    head : dict
        `seed_case` of seed `SEED` (its turbine13 and turbine16 runs, the 2-DOF pair of design (a)).
    opt_a : dict
        The Fig. 7 optimum of `PRESET` (design (a)).

    Returns
    -------
    (list of Comparison, str)
        The rows (ours keyed by `DESIGNS`) and the Markdown paragraph that says which model predicts turbine16.
    """
    import hashlib  # noqa: PLC0415
    import json  # noqa: PLC0415

    from rollersim.optimize import coupled as cp  # noqa: PLC0415
    from rollersim.turbine.channels import RPM  # noqa: PLC0415

    problem = cp.CoupledProblem(V0=V0, I=I, seed=SEED, t=ctx.size.t, turbulence="paper", mass_ratio=MASS_RATIO, x0=X0)
    if problem.spec != ctx.load_spec(V0, I, SEED):  # the reused runs must be the problem's own
        raise RuntimeError(f"the coupled problem's field {problem.spec} is not the study's {ctx.load_spec()}")
    Omega = float(head["with"].attrs["trim_rotor_speed_rpm"]) / RPM
    ev = cp.Evaluations(problem)
    baseline = cp.design_objectives(_decimated(head["without"], cp.DT_OUT), Omega) | {"diverged": 0.0}
    ev.values[ev.key(opt_a["freq_ratio"], opt_a["mu"])] = cp.design_objectives(
        _decimated(head["with"], cp.DT_OUT), Omega
    ) | {"diverged": 0.0}
    b = consistent_optimum(ctx)
    omega0 = problem.blade().omega0  # what the coupled problem's ωd/ω0 refers to
    # (b) in the problem's terms: ωd = ωd/ω_coupled · ω_coupled (its m0 and Ω are the preset's to 1e-6).
    start = (b["freq_ratio"] * b["omega_ref"] / omega0, b["mu"])
    n = ctx.size.coupled_grid
    fr_axis, mu_axis = np.linspace(0.85, 1.05, n), np.linspace(0.0, 0.08, n)
    # The kernel's identity is in the store's key: the study's store is a cache, and after an upgrade of the
    # models or loops a new one starts (the store itself refuses to mix results of two kernels).
    ident = {"problem": problem.describe(), "grid": n, "start": start, "search": ctx.size.coupled_search}
    ident["kernel"] = cp.kernel_identity(problem)
    store = ctx.store_root / "coupled" / hashlib.sha256(json.dumps(ident, default=str).encode()).hexdigest()[:24]
    t0 = time.perf_counter()
    evaluated_a = dict(ev.values)
    cp.coupled_grid(problem, fr_axis, mu_axis, store, progress=ctx.progress, evaluations=ev, baseline=baseline)
    ev.values |= evaluated_a  # coupled_grid keeps what was evaluated before it; (a) is the reused run's
    step = (float(fr_axis[1] - fr_axis[0]), float(mu_axis[1] - mu_axis[0])) if n > 1 else (0.02, 0.01)
    path = cp.local_search(problem, OBJECTIVE, start, step, ev, store, batches=ctx.size.coupled_search)
    best = cp.best_design(ev, OBJECTIVE)
    ctx.say(f"  coupled optimum: {len(ev.values)} designs, {time.perf_counter() - t0:.1f} s")
    keys = {
        PAPER_DESIGN: ev.key(opt_a["freq_ratio"], opt_a["mu"]),
        CONSISTENT_DESIGN: ev.key(*np.clip(start, [cp.BOUNDS["freq_ratio"][0], cp.BOUNDS["mu"][0]],
                                           [cp.BOUNDS["freq_ratio"][1], cp.BOUNDS["mu"][1]])),
        COUPLED_DESIGN: best,
    }  # fmt: skip
    omega_c = b["omega_ref"]  # the coupled rotating-frame edgewise frequency
    values = {d: ev.values[k] for d, k in keys.items()}

    def change(d: str, objective: str) -> float:
        return percent(values[d][objective] / ev.baseline[objective] - 1)

    un2, co2 = head["two_dof"]
    predicted = {PAPER_DESIGN: _edge_cut(un2.q, co2.q, float(un2.t[1] - un2.t[0])),
                 CONSISTENT_DESIGN: b["edge_cut"]}  # fmt: skip
    got = {d: -change(d, "edge_std") for d in DESIGNS}
    src = "Section 4.3 reworked"
    rows = [
        Comparison("design: ωd/ω0 of the nrel5mw preset", "-", None, {d: k[0] for d, k in keys.items()}, source=src),
        Comparison(
            "design: ωd over the coupled rotating-frame edgewise frequency", "-", None,
            {d: k[0] * omega0 / omega_c for d, k in keys.items()}, source=src,
            note=f"the coupled frequency {omega_c / (2 * math.pi):.4f} Hz (aeroelastic linearisation, MBC3)",
        ),
        Comparison("design: μ", "-", None, {d: k[1] for d, k in keys.items()}, source=src),
        Comparison(
            "turbine16: reduction of the edge-band std (0.8–1.4 Hz) of −IPDefl1", "%", PAPER["std_reduction"], got,
            source=src, note="the paper's −28 % is of its σ, whose f0 has no 1P gravity swing: the edgewise band's",
        ),
        Comparison(
            "turbine16: reduction of the std of −IPDefl1", "%", PAPER["std_reduction"],
            {d: -change(d, "total_std") for d in DESIGNS}, source=src, note="dominated by the 1P gravity swing",
        ),
        Comparison(
            f"turbine16: change of the DEL of {cp.DEL_CHANNEL} (m = {cp.DEL_M:g})", "%", None,
            {d: change(d, "del") for d in DESIGNS}, source=src,
            note=f"1P share of the DEL without dampers {percent(cp.one_p_share(ev.baseline)):.1f} %",
        ),
        Comparison("turbine16: max |θ| of the rollers", "rad", None, {d: values[d]["theta_max"] for d in DESIGNS},
                   source=src),
        Comparison(
            "reduced model's own prediction of the edge-band reduction", "%", None, predicted, source=src,
            note="(a) the 2-DOF nrel5mw preset on the aerodynamic f0, open loop; (b) the consistent reduced model",
        ),
    ]  # fmt: skip
    miss = {d: predicted[d] - got[d] for d in predicted}
    better = min(miss, key=lambda d: abs(miss[d]))
    worse = PAPER_DESIGN if better == CONSISTENT_DESIGN else CONSISTENT_DESIGN
    # The coupled optimum is never flagged (`best_design`); a reduced model's design may be, and is said so.
    flags = [f"{d} is flagged: {ev.flagged(*keys[d])}" for d in predicted if ev.flagged(*keys[d])]
    where = "a grid point" if best in {ev.key(x, y) for x in fr_axis for y in mu_axis} else "a point of the search"
    itself = {keys[PAPER_DESIGN]: "(a) itself", keys[CONSISTENT_DESIGN]: "(b) itself, the search's start"}
    where = itself.get(best, where)
    lines = [
        f"**Section 4.3 reworked** (seed {SEED}, {ctx.size.t:g} s, m = {MASS_RATIO:g} m0 at x0 = {X0:g} m; "
        f"turbine16 figures of −IPDefl1 read every {cp.DT_OUT:g} s). (a) the paper's procedure: the 2-DOF optimum "
        f"of the open-loop reduced model ({PRESET} preset, aerodynamic f0; 2-DOF η = {opt_a['eta'] * 100:.2f} %); "
        f"(b) the consistent reduced model's optimum ({b['describe']}; its η = {b['eta']:.2f} %); (c) the coupled "
        f"optimum of {OBJECTIVE} on turbine16: a {n} × {n} grid over ωd/ω0 0.85–1.05 × μ 0–0.08 and "
        f"{len(path)} step(s) of the compass search from (b), {len(ev.values)} designs evaluated (the runs of (a) "
        f"reused); the best is {where}"
        f"{''.join(f'; {f}' for f in flags)}.",
        "",
        f"Which model predicts the coupled result: **{better}** — it predicts a {predicted[better]:.1f} % cut of the "
        f"edgewise band for its design and turbine16 gives {got[better]:.1f} % ({miss[better]:+.1f} pp); "
        f"{worse} predicts {predicted[worse]:.1f} % against turbine16's {got[worse]:.1f} % ({miss[worse]:+.1f} pp). "
        f"The paper's procedure misses the coupled optimum's edge-band cut ({got[COUPLED_DESIGN]:.1f} %) by "
        f"{got[COUPLED_DESIGN] - got[PAPER_DESIGN]:.1f} pp with its design, and its prediction for that design "
        f"is off by {miss[PAPER_DESIGN]:+.1f} pp; the paper reports −{PAPER['std_reduction']:.2f} % of its σ. "
        "Reduction of the total std: "
        + ", ".join(f"{d} {-change(d, 'total_std'):.2f} %" for d in DESIGNS)
        + f"; change of the DEL of {cp.DEL_CHANNEL}: "
        + ", ".join(f"{d} {change(d, 'del'):+.2f} %" for d in DESIGNS)
        + ": the 1P gravity swing, which no edgewise damper removes, dominates both.",
    ]
    return rows, "\n".join(lines)


def _note(ours: float, paper: float, sd: float | None, cause: str) -> str:
    """The note of a difference: within the seed scatter (2 s.d.), or `cause` with the relative difference."""
    if sd is not None and abs(ours - paper) <= 2 * sd:
        return "within 2 s.d. of the seed scatter"
    return f"{percent(ours / paper - 1):+.0f} %: {cause}"


def _text(ctx: Context, cases: dict, opt: dict, damper) -> str:
    """The study's Markdown: the damper used, and the per-seed tables."""
    lines = [
        f"Damper: the Fig. 7 grid optimum of preset **{PRESET}** (the turbine's own blade) at m = {MASS_RATIO:g} m0, "
        f"x0 = {X0:g} m: ωd/ω0 = {opt['freq_ratio']:.3f}, μ = {opt['mu']:.4f}, m = {damper.m:.2f} kg, "
        f"Re = {damper.Re:.3f} m (Fig. 15 caption: Re = 1.785 m, μ = 0.031), in each of the three blades. Without "
        "dampers: the 13-DOF run behind the design load; with dampers: the 16-DOF run in the same field, step and "
        "start-up. The column 'turbine16, g = 0' is the same pair of seed 1 with gravity switched off "
        "(structure gravity = 0): the paper's σ of 0.138 m has no room for our blades' 1P gravity response, as "
        "its f0 has none (see Loads above). "
        f"Comparisons give seed {SEED}, ± the s.d. over seeds {', '.join(map(str, ctx.size.seeds))}. q̇12 is the rotor "
        "speed (its std equals that of the paper's deviation from nominal); the pitch is converted to rad.",
        "",
        "Blade 1's edgewise tip displacement per seed (m; the 2-DOF pair is the Fig. 11 case on that seed's load):",
        "",
        "| seed | model | max without | max with | std without | std with | std >2.5Ω without | std >2.5Ω with |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for seed in ctx.size.seeds:
        for model, s in cases[seed]["stats"].items():
            if model == NO_GRAVITY:
                continue
            lines.append(
                f"| {seed} | {model} | {s['max0']:.3f} | {s['max']:.3f} | {s['std0']:.4f} | {s['std']:.4f} "
                f"| {s['std_res0']:.4f} | {s['std_res']:.4f} |"
            )
    names = [name for _, name, unit, *_ in TABLE3]
    units = [unit for _, _, unit, *_ in TABLE3]
    lines += [
        "",
        "Table 3 per seed, std without / with dampers:",
        "",
        "| seed | " + " | ".join(f"{n} ({u})" for n, u in zip(names, units, strict=True)) + " |",
        "|---|" + "---|" * len(names),
        "| paper | " + " | ".join(f"{r[4]:g} / {r[5]:g}" for r in TABLE3) + " |",
    ]
    for seed in ctx.size.seeds:
        t3 = cases[seed]["table3"]
        lines.append(f"| {seed} | " + " | ".join(f"{t3[r[0]][0]:.5f} / {t3[r[0]][1]:.5f}" for r in TABLE3) + " |")
    return "\n".join(lines)
