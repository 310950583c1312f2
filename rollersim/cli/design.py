"""``rollersim design``: a damper for a turbine over its wind climate (`rollersim.studies.climate_design`).

A roller (``--family ball|cylinder|flywheel``) or a linear TMD (``--family tmd``); the other kind is designed
beside it at the same mass and position and the two are compared at every wind bin.
"""

from __future__ import annotations

import argparse
import math

from rollersim.cli import options


def _values(name: str, text: str) -> tuple[float, ...]:
    from rollersim.optimize.api import parse_axis  # noqa: PLC0415

    return tuple(float(v) for v in parse_axis(name, text))


def _climate(args: argparse.Namespace):
    """The climate of --iec-class / --weibull / --bin-table (one of them), with --class (its turbulence class)."""
    from rollersim.core.validation import InputError  # noqa: PLC0415
    from rollersim.wind import climate  # noqa: PLC0415

    options = (("--iec-class", args.iec_class), ("--weibull", args.weibull), ("--bin-table", args.bin_table))
    given = [o for o, v in options if v is not None]
    if len(given) > 1:
        raise InputError(f"give one climate: --iec-class, --weibull or --bin-table; got {' and '.join(given)}")
    if args.weibull is not None:
        parts = args.weibull.split(",")
        try:
            k, A = (float(p) for p in parts)
        except ValueError:
            raise InputError(f"--weibull = {args.weibull!r}; expected K,A (shape, scale in m/s), e.g. 2,9") from None
        return climate.weibull(k, A, args.turb_class)
    if args.bin_table is not None:
        return climate.bin_table(args.bin_table, args.turb_class)
    return climate.iec(args.iec_class or "I", args.turb_class)


def spec_from_args(args: argparse.Namespace):
    """The `DesignSpec` of the command line (every value checked by `rollersim.studies.climate_design.check`)."""
    from rollersim.studies.climate_design import DesignSpec  # noqa: PLC0415

    sizes = {}
    for dest, name in (("bin_width",) * 2, ("seeds",) * 2, ("tmax", "t"), ("refine",) * 2, ("verify_seeds",) * 2,
                       ("linearize",) * 2):  # fmt: skip
        if getattr(args, dest) is not None:
            sizes[name] = getattr(args, dest)
    for dest in ("freq_ratio", "mu", "damping_ratio"):
        if getattr(args, dest) is not None:
            sizes[dest] = _values(f"--{dest.replace('_', '-')}", getattr(args, dest))
    common = {
        "deck": None if args.deck is None else str(args.deck),
        "climate": _climate(args),
        "family": args.family,
        "x0": _values("--x0", args.x0),
        "mass_ratio": _values("--mass-ratio", args.mass_ratio),
        "mass_budget": args.mass_budget,
        "objective": args.objective,
        "arc": args.arc,
        "dt": options.DT if args.dt is None else args.dt,
    }
    if args.quick:
        return DesignSpec.quick(**common, **sizes)
    return DesignSpec(**common, **sizes)


def run(args: argparse.Namespace) -> int:
    """Validate everything, design, write the output set, print the summary."""
    from rollersim.core.outputs import OutputSet  # noqa: PLC0415
    from rollersim.core.validation import InputError, check_int  # noqa: PLC0415
    from rollersim.studies import climate_design as cd  # noqa: PLC0415

    if args.workers is not None:
        if args.scheduler:
            raise InputError("--workers applies only to the local thread pool, not to --scheduler (Dask)")
        check_int("--workers", args.workers, 1)
    if args.scheduler is not None:
        from rollersim.optimize.sweep import check_scheduler  # noqa: PLC0415

        check_scheduler(args.scheduler, "--scheduler", in_process=False)
    spec = spec_from_args(args)
    ctx = cd.check(spec)  # every input before any computation
    with OutputSet(args.out, command="design", expected_bytes=_expected_bytes(spec, ctx)) as outputs:
        result = cd.design(spec, scheduler=args.scheduler, workers=args.workers, progress=not args.no_progress, ctx=ctx)
        written = cd.write(result, outputs)
    summary = result.summary()
    d = summary["design"]
    red, ver = summary["reduced_model_objectives"], summary["turbine16_objectives"]
    verdict = "admissible" if d["admissible"] else "NOT admissible: " + "; ".join(d["not_admissible_because"])
    if d["family"] == cd.TMD:
        print(f"design of a linear TMD for {summary['turbine']}, {spec.climate.label}")
        print(
            f"  m = {d['m_kg']:.4g} kg (m/m0 {d['mass_ratio']:g}) at x0 = {d['x0_m']:g} m: k = {d['k_N_per_m']:.5g} "
            f"N/m, c = {d['c_N_s_per_m']:.4g} N s/m, omega_t/omega_ref = {d['freq_ratio_rated']:.4g} and damping "
            f"ratio {d['damping_ratio_rated']:.4g} at rated speed; stroke +-{_fmt(d['stroke_max_m'], '.3g')} m; "
            + verdict
        )
    else:
        print(f"design of a {d['family']} roller for {summary['turbine']}, {spec.climate.label}")
        print(
            f"  m = {d['m_kg']:.4g} kg (m/m0 {d['mass_ratio']:g}) at x0 = {d['x0_m']:g} m: r = {d['r_m']:.4g} m, "
            f"R = {d['R_m']:.4g} m, Re = {d['Re_m']:.4g} m, mu required {d['mu_required']:.4g}, "
            f"omega_d/omega_ref = {d['freq_ratio_rated']:.4g} at rated speed"
        )
        print(f"  arc needed +-{d['arc_needed_rad']:.3g} rad, fits +-{d['arc_fits_rad']:.3g} rad; " + verdict)
    for tag, ev in (("reduced model", red), (summary["coupled_model"], ver)):
        if ev is None:
            continue
        print(
            f"  {tag}: lifetime RootMxc1 damage with/without {_fmt(ev['lifetime_damage_ratio'])}, lifetime DEL "
            f"{_fmt(ev['lifetime_DEL_without_kNm'])} -> {_fmt(ev['lifetime_DEL_with_kNm'])} kN m, expected edge-band "
            f"reduction {_fmt(100 * (ev['expected_edge_band_reduction'] or math.nan), '.1f')} %"
        )
    comp = summary["roller_vs_tmd"]
    print(
        f"  roller vs TMD (same m and x0, each at its optimum): lifetime damage with/without "
        f"{_fmt(comp['roller']['lifetime_damage_ratio'])} vs {_fmt(comp['tmd']['lifetime_damage_ratio'])}, expected "
        f"edge-band reduction {_pct(comp['roller']['expected_edge_band_reduction'])} vs "
        f"{_pct(comp['tmd']['expected_edge_band_reduction'])}"
    )
    print(f"  reduced model: {summary['reduced_model']}")
    total = sum(result.phases.values())
    print(
        "  phases: "
        + ", ".join(f"{k} {v:.1f} s ({100 * v / total:.0f} %)" for k, v in result.phases.items())
        + f"; wrote {', '.join(written)} into {args.out}"
    )
    return 0


def _fmt(v, spec: str = ".4g") -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def _pct(v) -> str:
    return "n/a" if v is None else f"{100 * v:.1f} %"


def _expected_bytes(spec, ctx) -> int:
    """loads.nc (4 channels per record), landscape.nc, the figures."""
    n = ctx.centres.size * spec.seeds * (spec.t / spec.dt + 1)
    return int(4 * 8 * n + 2_000_000)


def register(subparsers) -> None:
    """Add the command to `subparsers`."""
    d = subparsers.add_parser(
        "design",
        help="a roller or TMD for your turbine over its wind climate: lifetime fatigue, buildable, side by side",
        description="Generate a power-production fatigue set (IEC 61400-1 DLC 1.2 style), optimise the damper for "
        "the lifetime root-moment damage or the expected edge-band reduction on the consistent reduced model, "
        "check that it fits in the blade, design the other kind (roller or linear TMD) of the same mass and "
        "position beside it, verify the damper in the coupled turbine (turbine16, turbine16_tmd) at every wind bin.",
    )
    options.add(d, "deck", "iec_class", "design_class", "weibull", "bin_table", "family", "x0_design")
    options.add(d, "mass_ratio_design", "mass_budget", "design_objective", "arc", "bin_width", "seeds", "tmax_design")
    options.add(d, "dt", "freq_ratio_design", "mu_design", "damping_ratio_design", "refine", "verify_seeds")
    options.add(d, "linearize", "quick")
    options.add(d, "scheduler", "workers", "no_progress", "out", out="rollersim-design")
    d.set_defaults(run=run)
