"""``rollersim simulate``: the blade with and without the roller damper over a load record.

With no options it runs the paper's Fig. 11 case (Zhang et al. 2014, Section 4.2: m/m0 = 0.02, ωd/ω0 = 0.952,
μ = 0.031, x0 = 45 m) on turbine loads: blade 1's edgewise modal load of the 13-DOF turbine in turbulence at
V0 = 15 m/s, I = 0.1, seed 1 (`rollersim.turbine.loads`, generated once and cached). ``--load synthetic`` gives
the seeded synthetic stand-in, ``--load FILE`` a load file.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rollersim.cli import options

#: Defaults of the generated loads' options (turbine loads, synthetic), which a load file makes meaningless.
_SYNTHETIC_DEFAULTS = {"tmax": options.TMAX, "dt": options.DT, "seed": options.SEED}
#: The turbine loads' defaults (the paper's Fig. 11 case, `rollersim.turbine.loads`); --V0, --ti and --f0-part are
#: theirs alone.
_TURBINE_DEFAULTS = {**_SYNTHETIC_DEFAULTS, "V0": options.V0, "ti": options.TI}
#: The name of the generated turbine loads, the default of --load.
TURBINE_LOAD = "turbine"


def check_load_options(args: argparse.Namespace) -> None:
    """Refuse load options that do not apply to `args.load` and fill in the defaults of the generated ones.

    --V0, --ti, --f0-part apply to turbine loads (the default), --seed, --tmax, --dt to both generated loads (turbine
    and synthetic); a load file sets its own time step and length.
    """
    from rollersim.core.validation import InputError  # noqa: PLC0415

    def given(keys) -> list[str]:
        return [f"--{k.replace('_', '-')}" for k in keys if getattr(args, k, None) is not None]

    def verb(names: list[str]) -> str:
        return f"{', '.join(names)} appl{'y' if len(names) > 1 else 'ies'}"

    if args.load is None:
        args.load = TURBINE_LOAD
    if args.wind is not None:
        if args.load != TURBINE_LOAD:
            raise InputError(
                f"--wind applies only to turbine loads (--load turbine, the default), not --load {args.load}"
            )
        check_wind_file(args.wind, given(("V0", "ti", "seed", "turbulence", "shear")))
    if args.turbulence == "paper" and args.shear is not None:
        raise InputError("--shear does not apply to --turbulence paper (the paper's field has no shear)")
    if args.load not in (TURBINE_LOAD, "synthetic"):
        names = given((*_TURBINE_DEFAULTS, "turbulence", "shear"))
        if names:
            raise InputError(
                f"{verb(names)} only to generated loads (--load turbine, the default, or --load synthetic); "
                f"the load file {args.load} sets its own time step and length"
            )
        return
    defaults = _TURBINE_DEFAULTS if args.load == TURBINE_LOAD else _SYNTHETIC_DEFAULTS
    if args.load == "synthetic":
        names = given(("V0", "ti", "turbulence", "shear"))
        if names:
            raise InputError(f"{verb(names)} only to turbine loads (--load turbine, the default), not --load synthetic")
    for k, v in defaults.items():
        if getattr(args, k, None) is None:
            setattr(args, k, v)


def check_reduced_options(args: argparse.Namespace, turbine: bool) -> None:
    """--reduced-model, --f0-part and --preset of turbine loads (`turbine`: generated, or a turbine run's file).

    Turbine loads default to the consistent reduced model (`rollersim.turbine.reduced`) on the whole f0
    (`rollersim.turbine.loads.DEFAULT_PART`); its blade is the turbine's own, so --preset applies only to
    ``--reduced-model paper`` and to other loads, which default to the paper's preset (Table 1). Other loads
    are taken as they are: --reduced-model and --f0-part are refused there.
    """
    from rollersim.blade.params import PRESETS  # noqa: PLC0415
    from rollersim.core.validation import InputError  # noqa: PLC0415

    if args.preset is not None and args.preset not in PRESETS:
        raise InputError(f"preset = {args.preset!r}; allowed: {', '.join(PRESETS)}")
    if turbine:
        from rollersim.turbine.loads import DEFAULT_PART  # noqa: PLC0415
        from rollersim.turbine.reduced import DEFAULT_REDUCED_MODEL  # noqa: PLC0415

        if args.reduced_model is None:
            args.reduced_model = DEFAULT_REDUCED_MODEL
        if args.f0_part is None:
            args.f0_part = DEFAULT_PART
        if args.reduced_model == "consistent" and args.preset is not None:
            raise InputError(
                "--preset applies to --reduced-model paper (and to non-turbine loads): the consistent reduced "
                "model's blade is the turbine's own, at its coupled edgewise mode"
            )
    else:
        names = [f"--{k.replace('_', '-')}" for k in ("reduced_model", "f0_part") if getattr(args, k) is not None]
        if names:
            raise InputError(
                f"{', '.join(names)} appl{'y' if len(names) > 1 else 'ies'} only to turbine loads (--load turbine, "
                f"or a turbine run's NetCDF file), not --load {args.load}"
            )
    if args.preset is None:
        args.preset = "paper"


def check_wind_file(path, given: list[str]) -> None:
    """A .bts given as --wind: nothing that only a generated field takes, a .bts name, a valid header."""
    from rollersim.core.validation import InputError  # noqa: PLC0415
    from rollersim.wind.turbsim import read_bts  # noqa: PLC0415

    if given:
        raise InputError(f"{', '.join(given)} do not apply to --wind FILE.bts (the file sets the wind)")
    if not str(path).lower().endswith(".bts"):
        raise InputError(f"--wind = {path!r}; allowed: steady, turbulent, or a TurbSim .bts file")
    read_bts(path)


def check_generated_load(
    load: str,
    dt: float,
    tmax: float,
    seed: int,
    V0: float | None = None,
    ti: float | None = None,
) -> None:
    """The numbers of a generated load (`load` ``turbine`` or ``synthetic``), named as typed, before any work.

    --dt > 0 and --tmax at least one step; --seed in [0, 2**31 − 1]; turbine loads: --V0 within the turbine's
    [cut-in, cut-out], --ti in [0, 1]. The bounds that need the blade (the synthetic load's band-pass filter,
    `rollersim.loads.synthetic.check_dt`) or the model (RK4, `rollersim.blade.simulate.check_time_step`) come
    after.
    """
    from rollersim.core.validation import check_range, check_seed  # noqa: PLC0415

    check_range("--dt", dt, 0, lo_open=True, hi_open=True, unit="s")
    check_range("--tmax", tmax, dt, hi_open=True, unit="s")
    check_seed("--seed", seed)
    if load == TURBINE_LOAD:
        from rollersim.turbine.run import check_wind_speed  # noqa: PLC0415

        check_wind_speed("--V0", V0)
        check_range("--ti", ti, 0, 1)


def check_x0(x0: float, origin: str = "hub", name: str = "--x0") -> float:
    """The damper position `x0` (m, from `origin`) within the blade's span, named as typed.

    Both presets (`rollersim.blade.params.paper`, `nrel5mw`) put the damper on the NREL 5 MW blade's span.
    """
    from rollersim.blade.structure import nrel5mw_blade  # noqa: PLC0415
    from rollersim.core.validation import check_range  # noqa: PLC0415

    s = nrel5mw_blade()
    shift = s.hub_radius if origin == "root" else 0.0
    where = "blade root" if origin == "root" else "hub centre"
    return check_range(f"{name} (from the {where})", x0, s.hub_radius - shift, s.tip_radius - shift, unit="m")


def check_design(args: argparse.Namespace) -> None:
    """The roller's design options of simulate and turbine, named as typed, before any work."""
    from rollersim.core.validation import check_range  # noqa: PLC0415

    check_range("--mass-ratio", args.mass_ratio, 0, 1, lo_open=True)
    # No plausible upper end here: a mistuned roller is refused by the time-step check, which names it.
    check_range("--freq-ratio", args.freq_ratio, 0, lo_open=True, hi_open=True)
    check_range("--mu", args.mu, 0, 1)
    check_x0(args.x0, getattr(args, "x0_origin", "hub"))


def turbine_load_spec(args: argparse.Namespace):
    """The `rollersim.turbine.loads.LoadSpec` of the turbine-load options (after `check_load_options`)."""
    from rollersim.turbine.loads import LoadSpec  # noqa: PLC0415

    if args.wind is not None:
        return LoadSpec(t=args.tmax, dt=args.dt, wind_file=args.wind)
    turbulence = {} if args.turbulence is None else {"turbulence": args.turbulence}
    return LoadSpec(V0=args.V0, I=args.ti, seed=args.seed, t=args.tmax, dt=args.dt, shear=args.shear, **turbulence)


def add_load_options(p: argparse.ArgumentParser) -> None:
    """The load source options shared by simulate and optimize (`check_load_options` applies them)."""
    options.add(p, "load", "V0", "ti", "seed", "turbulence", "shear", "wind_file", "tmax", "dt", "f0_part")


def _check_options(args: argparse.Namespace) -> None:
    """Refuse options that do not apply to this run, rather than ignore them, and numbers outside their range."""
    from rollersim.core.validation import InputError, check_range  # noqa: PLC0415

    if args.eps is not None and args.friction != "smooth":
        raise InputError("--eps applies only to --friction smooth (sign friction has no smoothing rate)")
    check_load_options(args)
    from rollersim.turbine.reduced import is_turbine_loads  # noqa: PLC0415

    check_reduced_options(args, args.load == TURBINE_LOAD or (args.load != "synthetic" and is_turbine_loads(args.load)))
    check_design(args)
    if args.r is not None:
        check_range("--r", args.r, 0, lo_open=True, hi_open=True, unit="m")
    flywheel = [f"--{k}" for k in ("alpha", "R0") if getattr(args, k) is not None]
    if args.layout == "flywheel":
        if args.r is None or len(flywheel) < 2:
            raise InputError(
                "--layout flywheel needs --r (m), --alpha (each rail wheel's share of m, [0, 0.5]) and --R0 (m)"
            )
        check_range("--alpha", args.alpha, 0, 0.5)
        check_range("--R0", args.R0, 0, lo_open=True, hi_open=True, unit="m")
    elif flywheel:
        raise InputError(f"{', '.join(flywheel)} appl{'y' if len(flywheel) > 1 else 'ies'} only to --layout flywheel")
    if args.eps is not None:
        check_range("--eps", args.eps, 0, lo_open=True, hi_open=True, unit="rad/s")
    if args.load in (TURBINE_LOAD, "synthetic"):
        check_generated_load(args.load, args.dt, args.tmax, args.seed, args.V0, args.ti)


def _check_time_steps(blade, damper, args: argparse.Namespace) -> None:
    """`rollersim.blade.simulate.check_time_step` of both runs at --dt, as `simulate` will apply it."""
    import numpy as np  # noqa: PLC0415

    from rollersim.blade.params import parameter_values  # noqa: PLC0415
    from rollersim.blade.simulate import check_time_step  # noqa: PLC0415
    from rollersim.core.artefacts import load_model  # noqa: PLC0415

    for d in (None, damper):
        model = load_model("blade" if d is None else "blade_roller")
        eps = args.eps if args.eps is not None else model.manifest["derivation"]["options"].get("eps_default")
        values = parameter_values(blade, d, eps)
        variant = "smooth" if d is not None and args.friction == "smooth" else ""
        check_time_step(model, np.array([values[n] for n in model.param_names]), args.dt, variant)


def run(args: argparse.Namespace) -> int:
    """Simulate the blade with and without the damper, write the results and print their statistics."""
    from rollersim.blade import analysis, params, plausibility, plots  # noqa: PLC0415  (keeps `rollersim --help` instant)
    from rollersim.blade.simulate import check_load, simulate  # noqa: PLC0415
    from rollersim.core.outputs import OutputSet  # noqa: PLC0415
    from rollersim.core.progress import Progress  # noqa: PLC0415
    from rollersim.core.validation import InputError, check_memory  # noqa: PLC0415
    from rollersim.loads.format import read_load  # noqa: PLC0415
    from rollersim.loads.synthetic import check_dt, synthetic_load  # noqa: PLC0415

    _check_options(args)
    spec = turbine_load_spec(args) if args.load == TURBINE_LOAD else None  # checked before any work
    reduced = None
    if args.reduced_model is not None and spec is None:  # a turbine run's file: its reduced model now
        from rollersim.turbine.reduced import reduced_inputs  # noqa: PLC0415

        reduced = reduced_inputs(args.load, model=args.reduced_model, part=args.f0_part, preset=args.preset)
    if args.reduced_model == "consistent" and spec is not None:
        from rollersim.turbine.reduced import check_design, consistent_blade  # noqa: PLC0415

        # The turbine's blade at its coupled mode needs the operating point only, not the load: checked first,
        # and a roller no coupled mode could build is refused before the linearisation is computed.
        check_design(
            spec.V0, args.mass_ratio, args.freq_ratio, args.mu, x0=args.x0, x0_origin=args.x0_origin,
            layout=args.layout, r=args.r, alpha=args.alpha, R0=args.R0,
        )  # fmt: skip
        from rollersim.turbine.loads import prefetch  # noqa: PLC0415

        prefetch(spec)  # the loads' C compiles, beside the linearisation that the blade needs
        blade = consistent_blade(spec.V0, x0=args.x0, x0_origin=args.x0_origin)
    elif reduced is not None:
        blade = reduced.blade(args.x0, args.x0_origin)
    else:
        blade = params.preset(args.preset, x0=args.x0, x0_origin=args.x0_origin)
    damper = params.RollerDamper.from_tuning(
        blade, args.mass_ratio, args.freq_ratio, args.mu, layout=args.layout, r=args.r, alpha=args.alpha, R0=args.R0
    )
    plausibility.check_design(blade, damper)  # before the load is generated; simulate is told so
    if args.load == "synthetic":
        check_dt("--dt", args.dt, blade.omega0)
    if args.load in ("synthetic", TURBINE_LOAD):
        # RK4's bounds on --dt now, not after a turbine load is generated (simulate checks them again).
        _check_time_steps(blade, damper, args)
    # Checked before the computation: a target that cannot take the results fails now, not after it.
    with OutputSet(args.out, command="simulate") as out:
        if args.load == "synthetic":
            n = args.tmax / args.dt + 1
            # The synthetic load's generator holds about six float64 arrays of the record's length.
            check_memory(
                f"--tmax {args.tmax:g} at --dt {args.dt:g} ({n:.4g} samples)",
                8 * 6 * n,
                "shorten --tmax or raise --dt",
            )
            load = synthetic_load(args.tmax, args.dt, omega0=blade.omega0, Omega=blade.Omega, seed=args.seed)
        elif spec is not None:
            from rollersim.turbine.reduced import turbine_reduced  # noqa: PLC0415

            with Progress("turbine loads") as report:
                reduced = turbine_reduced(
                    spec, model=args.reduced_model, part=args.f0_part, preset=args.preset, progress=report
                )
            load = reduced.excitation
            # The run's own blade (its rotor speed and modes), which f0 is defined against (F0_DEFINITION).
            blade = reduced.blade(args.x0, args.x0_origin)
            damper = params.RollerDamper.from_tuning(
                blade, args.mass_ratio, args.freq_ratio, args.mu, layout=args.layout, r=args.r
            )
        elif reduced is not None:
            load = reduced.excitation
        else:
            load = read_load(args.load)
            try:  # simulate checks it too, but its message cannot name the file
                check_load(blade, load)
            except InputError as exc:
                raise InputError(f"{args.load}: {exc}") from None
        dt = args.dt if args.load in ("synthetic", TURBINE_LOAD) else None
        # NetCDF: t, f0 and the states of both runs (10 float64 a sample); CSV text holds ~2.5x as many bytes.
        out.require(8 * 10 * load.f0.size * (3.5 if args.csv else 1))
        # A turbine run's reduced model starts where the turbine's blade 1 is (`ReducedInputs.initial`).
        initial = (None, None) if reduced is None else (reduced.initial_state(False), reduced.initial_state(True))
        with Progress("uncontrolled") as uncontrolled, Progress("controlled") as controlled:
            runs = [
                simulate(blade, None, load, dt=dt, initial=initial[0], progress=uncontrolled, backend=args.backend),
                simulate(
                    blade,
                    damper,
                    load,
                    initial=initial[1],
                    dt=dt,
                    friction=args.friction,
                    eps=args.eps,
                    progress=controlled,
                    backend=args.backend,
                    design_checked=True,
                ),
            ]
        eta = analysis.reduction_ratio(runs[1], runs[0])
        # Each file carries what the pair concludes: the design with its units, both σ_q and η (eq. 25), which
        # frequency freq_ratio refers to and which reduced model made the load.
        conclusions = analysis.comparison_attrs(blade, damper, runs[1], runs[0])
        conclusions |= {"freq_ratio_reference": blade.tuning_reference}
        conclusions |= reduced.attrs() if reduced is not None else {"reduced_model": "none (the load as it is)"}
        for run in runs:
            ds = run.to_xarray()
            ds.attrs |= conclusions
            ds.to_netcdf(out.path(f"{run.label}.nc"), engine="scipy")
            if args.csv:
                write_csv_with_units(ds, out.path(f"{run.label}.csv"))
        if args.write_params:
            from rollersim.blade.params import parameter_values  # noqa: PLC0415
            from rollersim.export.c_package import params_csv  # noqa: PLC0415

            variant = "smooth" if args.friction == "smooth" else "sign"
            source = (
                f"the design of rollersim simulate (--friction {variant}: export-c "
                f"{'--variant smooth' if variant == 'smooth' else 'without --variant'}), {blade.name} preset, "
                f"m/m0 = {args.mass_ratio:g}, omega_d/omega0 = {args.freq_ratio:g}, mu = {args.mu:g}, "
                f"x0 = {blade.x0_hub:g} m from the hub centre; eta = {100 * eta:.2f} % on {load.label}"
            )
            out.path("PARAMS.csv").write_text(
                params_csv("blade_roller", parameter_values(blade, damper, args.eps), runs[1].dt, source),
                encoding="utf-8",
                newline="\n",
            )
        plots.plot_response(runs, out.path("response.png"), omega0=blade.omega0, Omega=blade.Omega, eta=eta)
    target = Path(args.out)
    print(f"blade {blade.name}: omega0 = {blade.omega0:.4f} rad/s, x0 = {blade.x0_hub:g} m from the hub centre")
    print(
        f"damper: m = {damper.m:.4g} kg, me = {damper.me:.4g} kg, Re = {damper.Re:.4f} m, mu = {damper.mu:g}, "
        f"omega_d = {damper.omega_d(blade):.4f} rad/s"
    )
    print(f"tuning: omega_d = {args.freq_ratio:g} x {blade.tuning_reference} (freq_ratio refers to it)")
    print(f"load: {load.label}")
    if reduced is not None:
        print(reduced.describe())
    else:
        print("reduced model: none, the load as it is (not a turbine run's loads: no f0 part to choose)")
    for run in runs:
        s = run.stats()
        line = f"{run.label:>12}: q mean {s['mean']:.4f} m, std {s['std']:.4f} m, max {s['max']:.4f} m"
        if run.theta is not None:
            line += f"; theta max |{run.stats('theta')['max_abs']:.4f}| rad"
        print(line + f"  [{run.backend}]")
    print(f"roller rotations: {runs[1].rotations} (passages of theta over the top of the track, as sweeps count)")
    print(f"reduction ratio eta (eq. 25) = {100 * eta:.2f} %")
    if reduced is not None:
        from rollersim.turbine.reduced import EDGE_BAND_HZ, band_std  # noqa: PLC0415

        edge = [band_std(r.q, load.dt, EDGE_BAND_HZ) for r in runs]
        print(
            f"edgewise band ({EDGE_BAND_HZ[0]:g}-{EDGE_BAND_HZ[1]:g} Hz): std {edge[0]:.4f} m -> {edge[1]:.4f} m, "
            f"reduction {100 * (1 - edge[1] / edge[0]):.2f} %"
        )
    written = [f"{r.label}.{ext}" for r in runs for ext in (("nc", "csv") if args.csv else ("nc",))]
    written += ["PARAMS.csv"] if args.write_params else []
    print(f"wrote {', '.join(str(target / f) for f in [*written, 'response.png'])}")
    return 0


def write_csv_with_units(ds, path) -> None:
    """`ds`'s variables as CSV: the names, then their units (``-`` for none), then the rows."""
    frame = ds.to_dataframe()
    names = [frame.index.name, *frame.columns]
    units = [ds[n].attrs.get("units") or "-" for n in names]
    with open(path, "w", encoding="utf-8", newline="") as f:
        f.write(",".join(names) + "\n" + ",".join(units) + "\n")
        frame.to_csv(f, header=False)


def register(subparsers) -> None:
    """Add the command to `subparsers`."""
    s = subparsers.add_parser("simulate", help="blade with and without the roller damper over a load record")
    options.add(s, "preset", "reduced_model", "mass_ratio", "freq_ratio", "mu", "x0", "x0_origin", "layout", "r")
    options.add(s, "alpha", "R0")
    add_load_options(s)
    options.add(s, "friction", "eps", "backend", "csv", "write_params", "out", out="rollersim-out")
    s.set_defaults(run=run)
