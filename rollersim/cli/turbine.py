"""``rollersim turbine``: a coupled run to NetCDF (``rollersim validate turbine`` is a section of `rollersim.cli.app`).

`register(subparsers)` adds the subcommand with ``set_defaults(run=callable(args) -> int)``, the convention of
`rollersim.cli.app`. ``--out DIR`` is a folder, as every command's, written as one set: ``DIR/turbine.nc``
(`NETCDF`) and, with ``--openfast-out``, ``DIR/turbine.out`` (`OPENFAST`). The 0.1 form ``--out FILE.nc`` (or
``FILE.out``: OpenFAST's text output) still writes that one file, with a deprecation line.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rollersim.cli import options

#: The files the ``--out`` folder holds: the run as NetCDF, and as OpenFAST's text output with ``--openfast-out``.
NETCDF, OPENFAST = "turbine.nc", "turbine.out"
#: Global NetCDF attribute that marks a file as written by `rollersim turbine` (and so replaceable by it).
COMMAND_ATTR = "rollersim_command"
#: Channels whose damage-equivalent load the summary prints and the file's attributes hold, with the Wöhler
#: exponent m of their material (`rollersim.turbine.fatigue`): composite blades 10, steel tower 4.
DEL_CHANNELS = {"RootMxc1": 10.0, "RootMyc1": 10.0, "TwrBsMyt": 4.0}


def _written_by_turbine(path: Path) -> bool:
    """True when `path` is a file that `rollersim turbine` wrote (the deprecated single-file ``--out``).

    A NetCDF file whose global attribute says so, or an OpenFAST ``.out`` file whose description line does
    (`rollersim.turbine.result.OPENFAST_SIGNATURE`).
    """
    import xarray as xr  # noqa: PLC0415

    if path.suffix.lower() == ".out":
        from rollersim.turbine.result import OPENFAST_SIGNATURE  # noqa: PLC0415

        try:
            with open(path, encoding="ascii") as f:
                return [f.readline() for _ in range(5)][4].startswith(OPENFAST_SIGNATURE)
        except (OSError, UnicodeDecodeError):
            return False

    try:
        with xr.open_dataset(path, engine="scipy", decode_times=False) as ds:
            return ds.attrs.get(COMMAND_ATTR) == "turbine"
    except (OSError, ValueError, TypeError):
        return False


#: Wind options that only a generated turbulent field takes.
_TURBULENT_ONLY = ("ti", "seed", "turbulence", "turb_class")


def _given(args: argparse.Namespace, names) -> list[str]:
    """The options of `names` (dest names) the user gave, as typed (``--turb-class`` as ``--class``)."""
    flag = {"turb_class": "--class"}
    return [flag.get(n, f"--{n.replace('_', '-')}") for n in names if getattr(args, n, None) is not None]


def _check_numbers(args: argparse.Namespace) -> None:
    """Every number of the command in its range, named as typed, before any work."""
    from rollersim.cli.simulate import check_design, check_wind_file  # noqa: PLC0415
    from rollersim.core.validation import InputError, check_range, check_seed  # noqa: PLC0415
    from rollersim.turbine.run import T_SETTLE_MAX, check_wind_speed  # noqa: PLC0415
    from rollersim.wind.iec import turbulence_class  # noqa: PLC0415

    if args.V0 is not None:
        check_wind_speed("--V0", args.V0)
    names = _given(args, _TURBULENT_ONLY)
    if args.wind == "steady" and names:
        verb = "apply" if len(names) > 1 else "applies"
        raise InputError(f"{' and '.join(names)} {verb} only to --wind turbulent")
    if args.wind not in (None, "steady", "turbulent"):
        check_wind_file(args.wind, _given(args, (*_TURBULENT_ONLY, "V0", "shear")))
    if args.turb_class is not None:
        if args.turbulence == "paper":
            raise InputError("--class applies only to --turbulence iec (the paper's field takes --ti)")
        if args.ti is not None:
            raise InputError("--class and --ti are two ways to set the intensity: give one")
        turbulence_class(args.turb_class, "--class")
    if args.shear is not None:
        if args.turbulence == "paper":
            raise InputError("--shear does not apply to --turbulence paper (the paper's field has no shear)")
        check_range("--shear", args.shear, 0, 1, hi_open=True)
    if args.ti is not None:
        check_range("--ti", args.ti, 0, 1)
    if args.seed is not None:
        check_seed("--seed", args.seed)
    if args.tmax is not None:
        check_range("--tmax", args.tmax, 0, lo_open=True, hi_open=True, unit="s")
    if args.dt is not None:
        check_range("--dt", args.dt, 0, lo_open=True, hi_open=True, unit="s")
    check_range("--t-settle", args.t_settle, 0, T_SETTLE_MAX, unit="s")
    if args.dt_out is not None:
        dt = args.dt if args.dt is not None else DT_DEFAULT
        check_range("--dt-out", args.dt_out, dt, hi_open=True, unit="s")
        if abs(round(args.dt_out / dt) * dt - args.dt_out) > 1e-9 * args.dt_out:
            raise InputError(f"--dt-out = {args.dt_out:g} s must be a whole multiple of --dt = {dt:g} s")
    if args.family == "tmd" or args.damping_ratio is not None:
        _check_tmd(args)
    elif args.damper:
        check_design(args)
    if args.tau1 is not None:
        if args.dbemt != "constant":
            raise InputError("--tau1 applies only to --dbemt constant")
        check_range("--tau1", args.tau1, 0.01, 100.0, unit="s")


def _aero_options(args: argparse.Namespace):
    """The run's `AeroOptions` from --induction, --dbemt, --tau1, --[no-]dynamic-stall, --[no-]tower-influence."""
    from rollersim.turbine.unsteady import AeroOptions  # noqa: PLC0415

    return AeroOptions(
        induction=args.induction,
        dbemt=args.dbemt,
        tau1_const=4.0 if args.tau1 is None else args.tau1,
        dynamic_stall=args.dynamic_stall,
        tower_influence=args.tower_influence,
    )


#: The command's defaults of --tmax, --dt and --V0 when neither the user nor a deck sets them.
T_DEFAULT, DT_DEFAULT, V0_DEFAULT = options.TMAX, options.DT, options.V0


def _wind(args: argparse.Namespace, deck, structure, aero):
    """The run's wind: --wind (steady, turbulent or a .bts), or the deck's InflowWind, or steady at --V0."""
    from rollersim.turbine.airfoils import nrel5mw_aero  # noqa: PLC0415
    from rollersim.turbine.run import apex_height  # noqa: PLC0415
    from rollersim.turbine.structure import nrel5mw_turbine  # noqa: PLC0415
    from rollersim.turbine.wind_input import ShearWind  # noqa: PLC0415
    from rollersim.wind.iec import SHEAR_IEC  # noqa: PLC0415
    from rollersim.wind.turbsim import read_bts  # noqa: PLC0415

    inflow = deck.inflow if deck is not None else None
    hub = apex_height(structure or nrel5mw_turbine())
    if args.wind is None and inflow is not None:
        if inflow["WindType"] == 3:
            return read_bts(inflow["FileName_BTS"])
        return ShearWind(inflow["HWindSpeed"], inflow["PLExp"], inflow["RefHt"], z_hub=hub)
    V0 = V0_DEFAULT if args.V0 is None else args.V0
    # The shear: --shear, else the deck's PLExp, else the IEC normal wind profile's 0.2 (clause 6.3.1.2).
    shear = args.shear if args.shear is not None else (inflow or {}).get("PLExp", SHEAR_IEC)
    if args.wind in (None, "steady"):
        return ShearWind(V0, shear, hub) if shear > 0 else V0
    if args.wind != "turbulent":
        return read_bts(args.wind)
    duration = args.t_settle + args.tmax + 1.0
    seed = options.SEED if args.seed is None else args.seed
    if args.turbulence == "paper":
        from rollersim.wind import Turbulence  # noqa: PLC0415

        ti = options.TI if args.ti is None else args.ti
        return Turbulence(V0=V0, I=ti, duration=duration, seed=seed)
    from rollersim.wind.iec import IECTurbulence  # noqa: PLC0415
    from rollersim.wind.turbulence import Grid  # noqa: PLC0415

    radius = aero.tip_radius if aero is not None else nrel5mw_aero().tip_radius
    return IECTurbulence(
        V_hub=V0,
        # --class: the class's normal turbulence model; else --ti, default the paper's I (the loads' default too).
        **({"turb_class": args.turb_class} if args.turb_class else {"TI": options.TI if args.ti is None else args.ti}),
        shear=shear,
        grid=Grid.rotor(radius=radius, hub_height=hub),
        duration=duration,
        seed=seed,
    )


def _check_tmd(args: argparse.Namespace) -> None:
    """The TMD's options (--family tmd), named as typed: the roller's friction has no meaning for it."""
    from rollersim.cli.simulate import check_x0  # noqa: PLC0415
    from rollersim.core.validation import InputError, check_range  # noqa: PLC0415

    if not args.damper:
        raise InputError(f"{'--family tmd' if args.family == 'tmd' else '--damping-ratio'} applies only with --damper")
    if args.family != "tmd":
        raise InputError("--damping-ratio is a linear TMD's: it applies only to --family tmd")
    if args.friction != "sign":
        raise InputError("--friction is the roller's friction law: a linear TMD (--family tmd) has a dashpot instead")
    check_range("--mass-ratio", args.mass_ratio, 0, 1, lo_open=True)
    if args.damping_ratio is not None:
        check_range("--freq-ratio", args.freq_ratio, 0, lo_open=True, hi_open=True)
        check_range("--damping-ratio", args.damping_ratio, 0, 1)
    check_x0(args.x0, args.x0_origin)


def _tmd(args: argparse.Namespace, blade):
    """The linear TMD of --family tmd on `blade`: Den Hartog's, or --freq-ratio and --damping-ratio's."""
    from rollersim.blade import params  # noqa: PLC0415

    if args.damping_ratio is None:
        return params.LinearTMD.from_den_hartog(blade, args.mass_ratio)
    return params.LinearTMD.from_tuning(blade, args.mass_ratio, args.freq_ratio, args.damping_ratio)


def _damper(args: argparse.Namespace):
    """The dampers of --damper (rollers, or TMDs with --family tmd) and the blade they are tuned to.

    (None, None without --damper.)

    --freq-ratio is taken against the coupled edgewise frequency in the rotating frame at the run's mean wind
    speed (`rollersim.turbine.reduced.consistent_blade`: the mode the roller sees); with --deck, whose
    structure the linearisation does not take, against ω0 of the NREL 5 MW blade (the nrel5mw preset).
    """
    if not args.damper:
        return None, None
    from rollersim.blade import params, plausibility  # noqa: PLC0415

    if args.deck is None:
        from rollersim.turbine.reduced import check_design, consistent_blade  # noqa: PLC0415

        tmd = args.family == "tmd"
        if args.wind in (None, "steady", "turbulent"):
            V0 = V0_DEFAULT if args.V0 is None else args.V0
        else:
            from rollersim.wind.turbsim import read_bts  # noqa: PLC0415

            V0 = read_bts(args.wind).u_hub
        # Refused before the linearisation when no coupled mode could make it buildable (a TMD has no track).
        if not tmd:
            check_design(V0, args.mass_ratio, args.freq_ratio, args.mu, x0=args.x0, x0_origin=args.x0_origin)
        blade = consistent_blade(V0, x0=args.x0, x0_origin=args.x0_origin)
    else:
        blade = params.preset("nrel5mw", x0=args.x0, x0_origin=args.x0_origin)
    if args.family == "tmd":
        return _tmd(args, blade), blade
    damper = params.RollerDamper.from_tuning(blade, args.mass_ratio, args.freq_ratio, args.mu)
    plausibility.check_design(blade, damper)  # as `simulate` does: refused, or one warning line per field
    return damper, blade


def _turbine(args: argparse.Namespace) -> int:
    from rollersim.core.progress import Progress  # noqa: PLC0415
    from rollersim.turbine import fatigue, run  # noqa: PLC0415

    if args.wind is None and (args.deck is None or args.V0 is not None):
        args.wind = "steady"  # without a deck's InflowWind, or when --V0 asks for a steady wind
    old_file = _old_out_file(args)
    _check_numbers(args)
    deck = structure = aero = None
    if args.deck is not None:
        deck, structure, aero = _deck(args)
    args.tmax = T_DEFAULT if args.tmax is None else args.tmax
    args.dt = DT_DEFAULT if args.dt is None else args.dt
    damper, tuned_to = _damper(args)  # a design the blade cannot hold is refused before the wind is made
    wind = _wind(args, deck, structure, aero)
    n_samples = args.tmax / (args.dt_out or args.dt) + 1
    with _target(args, old_file, int(8 * 120 * n_samples)) as staged, Progress("turbine") as report:
        result = run.turbine(
            wind,
            args.tmax,
            dt=args.dt,
            t_settle=args.t_settle,
            dt_out=args.dt_out,
            turbine=structure,
            aero=aero,
            damper=damper,
            x0=blade_x0_hub(args),
            friction=args.friction,
            backend=args.backend,
            progress=report,
            aero_options=_aero_options(args),
        )
        ds = result.to_xarray()
        ds.attrs[COMMAND_ATTR] = "turbine"
        if damper is not None and args.family == "tmd":
            ds.attrs |= {f"tmd_{k}": v for k, v in damper.notes.items() if isinstance(v, (int, float, str))}
            ds.attrs["freq_ratio_reference"] = tuned_to.tuning_reference
        elif damper is not None:
            ds.attrs |= {"freq_ratio": args.freq_ratio, "freq_ratio_reference": tuned_to.tuning_reference}
        duration = float(result.t[-1] - result.t[0])
        # A record of one sample (--dt-out beyond --t) has no cycles to count.
        dels = {name: result.del_(name, m) for name, m in DEL_CHANNELS.items()} if duration > 0 else {}
        for name, value in dels.items():
            ds.attrs[f"DEL_{name}"] = value
            definition = fatigue.describe(DEL_CHANNELS[name], duration)
            ds.attrs[f"DEL_{name}_definition"] = f"{result.units[name]}; {definition}"
        written = _write(staged, args, result, ds)
    a = result.attrs
    print(
        f"{a['model']}: {a['wind']}, region {a['region']}, trim {a['trim_rotor_speed_rpm']:.3f} rpm, "
        f"pitch {a['trim_pitch_deg']:.3f} deg  [{a['backend']}]"
    )
    if damper is not None and args.family == "tmd":
        print(
            f"  TMDs ({damper.notes['tuning']}): m = {damper.m:.4g} kg, k = {damper.k:.6g} N/m, c = {damper.c:.5g} "
            f"N s/m, omega_t = {damper.notes['freq_ratio']:.4g} x {tuned_to.tuning_reference}"
        )
    elif damper is not None:
        print(
            f"  rollers: m = {damper.m:.4g} kg, Re = {damper.Re:.4f} m, omega_d = {args.freq_ratio:g} x "
            f"{tuned_to.tuning_reference} (freq_ratio refers to it)"
        )
    for name in ("RotSpeed", "BldPitch1", "GenPwr", "RotThrust", "OoPDefl1", "TTDspFA", "f0_1", *DEL_CHANNELS):
        v = result[name]
        print(
            f"  {name:>10} [{result.units[name]}]: mean {v.mean():.5g}, std {v.std():.4g}, "
            f"min {v.min():.5g}, max {v.max():.5g}"
        )
    if dels:
        print(f"  damage-equivalent loads: {fatigue.FORMULA}, {fatigue.equivalent_cycles(duration)}")
    for name, value in dels.items():
        print(f"  {name:>10} [{result.units[name]}]: DEL {value:.5g} (m = {DEL_CHANNELS[name]:g})")
    print(f"wrote {', '.join(map(str, written))} ({len(result.t)} samples, t = {result.t[0]:g} … {result.t[-1]:g} s)")
    return 0


def _old_out_file(args: argparse.Namespace) -> bool:
    """True (one deprecation line) when ``--out`` is the 0.1 single file; refused with ``--openfast-out``."""
    from rollersim.core.validation import InputError  # noqa: PLC0415

    if args.openfast_out and options.names_a_file(args.out):
        raise InputError(f"--openfast-out writes {OPENFAST} into a folder: give --out a folder, not {args.out}")
    return options.old_out_file(args.out, NETCDF)


def _target(args: argparse.Namespace, old_file: bool, expected_bytes: int):
    """The run's output transaction, entered before the run: the folder ``--out``, or the deprecated single file."""
    from rollersim.core.outputs import OutputSet, output_file  # noqa: PLC0415

    if old_file:
        return output_file(args.out, expected_bytes=expected_bytes, replaceable=_written_by_turbine)
    return OutputSet(args.out, command="turbine", expected_bytes=expected_bytes)


def _write(staged, args: argparse.Namespace, result, ds) -> list[Path]:
    """Write the run into `staged` (the `OutputSet`, or the staged single file); the paths it will have."""
    from rollersim.core.outputs import OutputSet  # noqa: PLC0415

    if isinstance(staged, OutputSet):
        files = [(staged.path(NETCDF), False)] + ([(staged.path(OPENFAST), True)] if args.openfast_out else [])
        written = [Path(args.out) / p.name for p, _ in files]
    else:
        files, written = [(Path(staged), str(args.out).lower().endswith(".out"))], [Path(args.out)]
    for path, is_openfast in files:
        if is_openfast:  # OpenFAST's text output, for NREL's readers and post-processors
            path.write_text(result.openfast_text(), encoding="ascii", errors="replace", newline="\n")
        else:
            ds.to_netcdf(path, engine="scipy")
    return written


def _deck(args: argparse.Namespace):
    """The deck of --deck, validated, its TMax/DT/InflowWind honoured where the options leave them open.

    TMax is the record length and DT the time step unless --tmax or --dt is given; the InflowWind file's wind
    (WindType 1 steady, 3 TurbSim) is the run's unless --wind is given. What is honoured is said on stderr
    (one ``note:`` line), each part of the deck the run does not use is one warning line (`ignored_parts`),
    after the deck has passed every check (a failing deck gives its one error line only).
    """
    import sys  # noqa: PLC0415
    import warnings  # noqa: PLC0415

    from rollersim.core.validation import check_range  # noqa: PLC0415
    from rollersim.turbine.deck import ignored_parts, load_deck  # noqa: PLC0415

    deck = load_deck(args.deck)
    files, honoured = deck.files, []
    for name, dest, flag in (("TMax", "tmax", "--tmax"), ("DT", "dt", "--dt")):
        if getattr(args, dest) is None and files[name] is not None:
            value = check_range(f"{args.deck}: {name}", float(files[name]), 0, lo_open=True, hi_open=True, unit="s")
            setattr(args, dest, value)
            honoured.append(f"{name} = {value:g} s as {flag}")
    wind_given = args.wind is not None
    if deck.inflow is not None and not wind_given:
        if deck.inflow["WindType"] == 3:
            honoured.append(f"InflowWind's TurbSim file {deck.inflow['FileName_BTS'].name} as the wind")
        else:
            honoured.append("InflowWind's steady wind (HWindSpeed, RefHt, PLExp) as the wind")
    given = f"--wind {args.wind}" + (", --V0" if args.V0 is not None else "") if wind_given else None
    notes = ignored_parts(
        deck,
        duration=None if "TMax" in " ".join(honoured) else "--tmax",
        step=None if "DT" in " ".join(honoured) else "--dt",
        wind=given,
        default_wind="the default wind (steady at --V0 with the IEC shear 0.2)",
    )
    if honoured:
        print(f"rollersim: note: from {args.deck}: {', '.join(honoured)}", file=sys.stderr)
    for note in notes:
        warnings.warn(note, UserWarning, stacklevel=2)
    return deck, deck.structure, deck.aero


def blade_x0_hub(args: argparse.Namespace) -> float:
    """--x0 from the hub centre (the rotor apex in the blade's radial coordinate), whatever --x0-origin."""
    from rollersim.blade.structure import nrel5mw_blade  # noqa: PLC0415

    return args.x0 + (nrel5mw_blade().hub_radius if args.x0_origin == "root" else 0.0)


def register(subparsers) -> None:
    """Add ``turbine`` to the `rollersim` command's subparsers."""
    s = subparsers.add_parser("turbine", help="coupled turbine run (structure, BEM, control) to a NetCDF time series")
    options.add(s, "wind", "V0", "turbulence", "turb_class", "ti", "seed", "shear", "tmax", "t_settle", "dt", "dt_out")
    options.add(s, "deck", "damper", "damper_family", "mass_ratio", "freq_ratio", "mu", "x0", "x0_origin", "friction")
    options.add(s, "damping_ratio", "backend")
    aero = s.add_argument_group("aerodynamics (defaults: the NREL 5 MW AeroDyn 15 deck)")
    options.add(aero, "induction", "dbemt", "tau1", "dynamic_stall", "tower_influence")
    options.add(s, "openfast_out", "out", out="rollersim-turbine", out_holds=f"{NETCDF} (and {OPENFAST})")
    s.set_defaults(run=_turbine)
