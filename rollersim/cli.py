"""``rollersim``: simulate, derive, export C, benchmark.

``rollersim simulate`` with no options runs the paper's Fig. 11 case (Zhang et al. 2014, Section 4.2:
m/m0 = 0.02, ωd/ω0 = 0.952, μ = 0.031, x0 = 45 m) on turbine loads: blade 1's edgewise modal load of the
13-DOF turbine in turbulence at V0 = 15 m/s, I = 0.1, seed 1 (`rollersim.wind.loads`, generated once and
cached). ``--load synthetic`` gives the seeded synthetic stand-in, ``--load FILE`` a load file.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import traceback
import warnings
from pathlib import Path


def _progress(what: str):
    """A progress callback printing to stderr: in place on a terminal, every 25 % in a log."""
    tty = sys.stderr.isatty()
    shown = set()

    def report(done: int, total: int) -> None:
        if total <= 1:  # a one-chunk run is over in milliseconds
            return
        pct = 100 * done // total
        if tty:
            print(f"\r{what}: {pct:3d} %", end="\n" if done == total else "", file=sys.stderr, flush=True)
        elif pct // 25 not in shown and (pct % 25 == 0 or pct // 25 > max(shown, default=-1)):
            shown.add(pct // 25)
            print(f"{what}: {pct} %", file=sys.stderr, flush=True)

    return report


#: Defaults of the generated loads' options (turbine loads, synthetic), which a load file makes meaningless.
_SYNTHETIC_DEFAULTS = {"t_end": 600.0, "dt": 0.01, "seed": 0}
#: The turbine loads' defaults (the paper's Fig. 11 case, `rollersim.wind.loads`); --V0, --I and --f0-part are
#: theirs alone.
_TURBINE_DEFAULTS = {"t_end": 600.0, "dt": 0.01, "seed": 1, "V0": 15.0, "I": 0.1, "f0_part": "aero"}
#: The name of the generated turbine loads, the default of --load.
TURBINE_LOAD = "turbine"


#: Sections of `rollersim validate`: name → "module:function", the function taking (out_dir, quick) and
#: returning its Markdown, having written its plots into out_dir.
_VALIDATION_SECTIONS = {
    "turbine": "rollersim.turbine.validate:section",
    "wind": "rollersim.wind.validation:section",
    "loads": "rollersim.wind.loads_validation:section",
}


def _check_options(args: argparse.Namespace) -> None:
    """Refuse options that do not apply to this run, rather than ignore them."""
    from rollersim.validation import InputError  # noqa: PLC0415

    if args.eps is not None and args.friction != "smooth":
        raise InputError("--eps applies only to --friction smooth (sign friction has no smoothing rate)")
    check_load_options(args)


def check_load_options(args: argparse.Namespace) -> None:
    """Refuse load options that do not apply to `args.load` and fill in the defaults of the generated ones.

    --V0, --I, --f0-part apply to turbine loads (the default), --seed, --t-end, --dt to both generated loads (turbine
    and synthetic); a load file sets its own time step and length.
    """
    from rollersim.validation import InputError  # noqa: PLC0415

    def given(keys) -> list[str]:
        return [f"--{k.replace('_', '-')}" for k in keys if getattr(args, k, None) is not None]

    def verb(names: list[str]) -> str:
        return f"{', '.join(names)} appl{'y' if len(names) > 1 else 'ies'}"

    if args.load is None:
        args.load = TURBINE_LOAD
    if args.load not in (TURBINE_LOAD, "synthetic"):
        names = given(_TURBINE_DEFAULTS)
        if names:
            raise InputError(
                f"{verb(names)} only to generated loads (--load turbine, the default, or --load synthetic); "
                f"the load file {args.load} sets its own time step and length"
            )
        return
    defaults = _TURBINE_DEFAULTS if args.load == TURBINE_LOAD else _SYNTHETIC_DEFAULTS
    if args.load == "synthetic":
        names = given(("V0", "I", "f0_part"))
        if names:
            raise InputError(f"{verb(names)} only to turbine loads (--load turbine, the default), not --load synthetic")
    for k, v in defaults.items():
        if getattr(args, k, None) is None:
            setattr(args, k, v)


def turbine_load_spec(args: argparse.Namespace):
    """The `rollersim.wind.loads.LoadSpec` of the turbine-load options (after `check_load_options`)."""
    from rollersim.wind.loads import LoadSpec  # noqa: PLC0415

    return LoadSpec(V0=args.V0, I=args.I, seed=args.seed, t=args.t_end, dt=args.dt)


def add_load_options(p: argparse.ArgumentParser) -> None:
    """The load source options shared by simulate and optimize (`check_load_options` applies them)."""
    p.add_argument(
        "--load",
        default=None,
        help="'turbine' (default: the 13-DOF turbine in turbulence, generated and cached), 'synthetic', "
        "or a CSV (t,f0) / NetCDF load file",
    )
    p.add_argument("--V0", type=float, help="mean wind speed of the turbine loads (m/s; default 15)")
    p.add_argument("--I", type=float, help="turbulence intensity of the turbine loads (-; default 0.1)")
    p.add_argument("--t-end", type=float, help="duration of a generated load (s; default 600)")
    p.add_argument("--dt", type=float, help="time step of a generated load (s; default 0.01)")
    p.add_argument("--seed", type=int, help="seed of a generated load (default 1 turbine, 0 synthetic)")
    p.add_argument(
        "--f0-part",
        choices=("aero", "total"),
        help="part of the turbine's f0: 'aero' (default: the aerodynamic modal load, the paper's reading) or "
        "'total' (with the blade's gravity and the inertial coupling)",
    )


def _simulate(args: argparse.Namespace) -> int:
    from rollersim import analysis, params, plots  # noqa: PLC0415  (keeps `rollersim --help` instant)
    from rollersim.loads import read_load, synthetic_load  # noqa: PLC0415
    from rollersim.outputs import OutputSet  # noqa: PLC0415
    from rollersim.simulate import simulate  # noqa: PLC0415
    from rollersim.validation import check_memory, check_range  # noqa: PLC0415

    _check_options(args)
    spec = turbine_load_spec(args) if args.load == TURBINE_LOAD else None  # checked before any work
    blade = params.preset(args.preset, x0=args.x0, x0_origin=args.x0_origin)
    damper = params.RollerDamper.from_tuning(
        blade, args.mass_ratio, args.freq_ratio, args.mu, layout=args.layout, r=args.r
    )
    # Checked before the computation: a target that cannot take the results fails now, not after it.
    with OutputSet(args.out, command="simulate") as out:
        if args.load == "synthetic":
            check_range("--dt", args.dt, 0, lo_open=True, unit="s")
            check_range("--t-end", args.t_end, args.dt, unit="s")
            n = args.t_end / args.dt + 1
            # The synthetic load's generator holds about six float64 arrays of the record's length.
            check_memory(
                f"--t-end {args.t_end:g} at --dt {args.dt:g} ({n:.4g} samples)",
                8 * 6 * n,
                "shorten --t-end or raise --dt",
            )
            load = synthetic_load(args.t_end, args.dt, omega0=blade.omega0, Omega=blade.Omega, seed=args.seed)
        elif spec is not None:
            from rollersim.wind.loads import turbine_load  # noqa: PLC0415

            load = turbine_load(spec, part=args.f0_part, progress=_progress("turbine loads"))
        else:
            load = read_load(args.load)
        dt = args.dt if args.load in ("synthetic", TURBINE_LOAD) else None
        # NetCDF: t, f0 and the states of both runs (10 float64 a sample); CSV text holds ~2.5x as many bytes.
        out.require(8 * 10 * load.f0.size * (3.5 if args.csv else 1))
        runs = [
            simulate(blade, None, load, dt=dt, progress=_progress("uncontrolled"), backend=args.backend),
            simulate(
                blade,
                damper,
                load,
                dt=dt,
                friction=args.friction,
                eps=args.eps,
                progress=_progress("controlled"),
                backend=args.backend,
            ),
        ]
        eta = analysis.reduction_ratio(runs[1], runs[0])
        for run in runs:
            ds = run.to_xarray()
            ds.to_netcdf(out.path(f"{run.label}.nc"), engine="scipy")
            if args.csv:
                ds.to_dataframe().to_csv(out.path(f"{run.label}.csv"))
        plots.plot_response(runs, out.path("response.png"), omega0=blade.omega0, Omega=blade.Omega)
    target = Path(args.out)
    print(f"blade {blade.name}: omega0 = {blade.omega0:.4f} rad/s, x0 = {blade.x0_hub:g} m from the hub centre")
    print(
        f"damper: m = {damper.m:.4g} kg, me = {damper.me:.4g} kg, Re = {damper.Re:.4f} m, mu = {damper.mu:g}, "
        f"omega_d = {damper.omega_d(blade):.4f} rad/s"
    )
    print(f"load: {load.label}")
    for run in runs:
        s = run.stats()
        line = f"{run.label:>12}: q mean {s['mean']:.4f} m, std {s['std']:.4f} m, max {s['max']:.4f} m"
        if run.theta is not None:
            line += f"; theta max |{run.stats('theta')['max_abs']:.4f}| rad"
        print(line + f"  [{run.backend}]")
    print(f"reduction ratio eta (eq. 25) = {100 * eta:.2f} %")
    written = [f"{r.label}.{ext}" for r in runs for ext in (("nc", "csv") if args.csv else ("nc",))]
    print(f"wrote {', '.join(str(target / f) for f in [*written, 'response.png'])}")
    return 0


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="rollersim", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = ap.add_subparsers(dest="command", required=True)

    s = sub.add_parser("simulate", help="blade with and without the roller damper over a load record")
    s.add_argument("--preset", default="paper", help="blade parameters: paper (Table 1) or nrel5mw")
    s.add_argument("--mass-ratio", type=float, default=0.02, help="m/m0 (-)")
    s.add_argument("--freq-ratio", type=float, default=0.952, help="omega_d/omega0 (-)")
    s.add_argument("--mu", type=float, default=0.031, help="rolling-friction coefficient (-)")
    s.add_argument("--x0", type=float, default=45.0, help="damper position (m)")
    s.add_argument("--x0-origin", choices=("hub", "root"), default="hub", help="origin of x0")
    s.add_argument("--layout", choices=("ball", "cylinder"), default="ball", help="roller layout")
    s.add_argument("--r", type=float, default=None, help="roller radius (m); ball default: steel ball of mass m")
    add_load_options(s)
    s.add_argument("--friction", choices=("sign", "smooth"), default="sign", help="sign(theta_dot) or tanh")
    s.add_argument("--eps", type=float, default=None, help="tanh smoothing rate (rad/s; with --friction smooth)")
    s.add_argument("--backend", choices=("compiled", "vm"), default="compiled")
    s.add_argument("--out", default="rollersim-out", help="output folder")
    s.add_argument("--csv", action="store_true", help="also write CSV")
    s.set_defaults(run=_simulate)

    d = sub.add_parser("derive", help="regenerate generated/ (or --check it)", add_help=False)
    d.set_defaults(run=None)
    e = sub.add_parser("export-c", help="standalone C99 package of a model", add_help=False)
    e.set_defaults(run=None)
    b = sub.add_parser("bench", help="benchmarks, figures and ratios measured side by side in one run")
    b.add_argument("which", choices=("sim2dof", "export-c", "read-load", "loads", "optimize", "turbine", "paper"))
    b.add_argument("--t-end", type=float, default=600.0, help="simulated time of sim2dof (s)")
    b.add_argument("--repeat", type=int, default=5, help="repetitions; the best is reported")
    b.add_argument("--n-rows", type=int, default=10_000_000, help="rows of the read-load benchmark's file")
    b.add_argument("--quick", action="store_true", help="reduced sizes (as in CI)")
    b.add_argument("--keep", default=None, help="paper: keep the report of the (largest) cold run in this folder")
    b.set_defaults(run=_bench)

    from rollersim.optimize import cli as optimize_cli  # noqa: PLC0415  (standard library only at import)

    optimize_cli.register(sub)
    ld = sub.add_parser("loads", help="the 13-DOF turbine in turbulence: edgewise modal loads f0_1..3 to NetCDF")
    ld.add_argument("--V0", type=float, default=15.0, help="mean hub-height wind speed (m/s)")
    ld.add_argument("--I", type=float, default=0.1, help="turbulence intensity sigma_u/V0 (-)")
    ld.add_argument("--seed", type=int, default=1, help="turbulence seed")
    ld.add_argument("--t", type=float, default=600.0, help="length of the record (s), after the start-up")
    ld.add_argument("--dt", type=float, default=0.01, help="RK4 time step and sample interval (s)")
    ld.add_argument("--t-settle", type=float, default=None, help="start-up simulated and discarded (s; default 30)")
    ld.add_argument("--L", type=float, default=None, help="turbulence integral length scale (m; default 147)")
    ld.add_argument("--covariance", choices=("exponential", "von_karman"), default="exponential")
    ld.add_argument("--backend", choices=("compiled", "vm"), default="compiled")
    ld.add_argument("--out", default="loads.nc", help="NetCDF file to write")
    ld.set_defaults(run=_loads)
    from rollersim.turbine.cli import register as register_turbine  # noqa: PLC0415  (argparse only at import)

    register_turbine(sub)
    from rollersim.studies.cli import register as register_paper  # noqa: PLC0415  (argparse only at import)

    register_paper(sub)

    v = sub.add_parser("validate", help="validation report (Markdown and plots) against models and references")
    v.add_argument("sections", nargs="*", help=f"of {', '.join(_VALIDATION_SECTIONS)} (default: all)")
    v.add_argument("--out", default="rollersim-validate", help="output folder (default rollersim-validate)")
    v.add_argument("--quick", action="store_true", help="reduced record lengths (as in CI)")
    v.set_defaults(run=_validate)
    return ap


def _loads(args: argparse.Namespace) -> int:
    from rollersim.wind.loads import LoadSpec, write_loads  # noqa: PLC0415

    spec = LoadSpec(
        V0=args.V0,
        I=args.I,
        seed=args.seed,
        t=args.t,
        dt=args.dt,
        t_settle=args.t_settle,
        L=args.L,
        covariance=args.covariance,
    )
    write_loads(spec, args.out, progress=_progress("turbine"), backend=args.backend)
    import xarray as xr  # noqa: PLC0415

    with xr.open_dataset(args.out, engine="scipy", decode_times=False) as ds:
        print(f"{ds.attrs['label']}: {ds.attrs['wind']}, region {ds.attrs['region']}  [{ds.attrs['backend']}]")
        for name in ("RotSpeed", "BldPitch1", "qe1", "f0_1", "f0_2", "f0_3"):
            v = ds[name].values
            print(f"  {name:>9} [{ds[name].attrs['units']}]: mean {v.mean():.5g}, std {v.std():.4g}, max {v.max():.5g}")
        print(f"wrote {args.out} ({ds.sizes['t']} samples, t = {float(ds.t[0]):g} … {float(ds.t[-1]):g} s)")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from rollersim import bench  # noqa: PLC0415
    from rollersim.validation import InputError  # noqa: PLC0415

    if args.keep is not None and args.which != "paper":
        raise InputError(f"--keep applies only to `bench paper`, not `bench {args.which}`")

    if args.which == "sim2dof":
        bench.sim2dof(t_end=args.t_end, repeat=args.repeat)
    elif args.which == "export-c":
        bench.export_c(repeat=args.repeat)
    elif args.which == "read-load":
        bench.read_load(n_rows=args.n_rows)
    elif args.which == "turbine":
        from rollersim.turbine.bench import turbine  # noqa: PLC0415

        turbine(quick=args.quick)
    elif args.which == "optimize":
        from rollersim.optimize import bench as optimize_bench  # noqa: PLC0415

        optimize_bench.optimize(quick=args.quick)
    elif args.which == "paper":
        from rollersim.studies.bench import paper  # noqa: PLC0415

        paper(quick=args.quick, keep=args.keep)
    else:
        from rollersim.wind import bench as wind_bench  # noqa: PLC0415

        wind_bench.loads(quick=args.quick)
    return 0


def _validate(args: argparse.Namespace) -> int:
    import importlib  # noqa: PLC0415

    from rollersim.outputs import OutputSet  # noqa: PLC0415
    from rollersim.validation import InputError  # noqa: PLC0415

    names = args.sections or list(_VALIDATION_SECTIONS)
    unknown = [n for n in names if n not in _VALIDATION_SECTIONS]
    if unknown:
        raise InputError(
            f"validate: unknown section(s) {', '.join(unknown)}; allowed: {', '.join(_VALIDATION_SECTIONS)}"
        )
    with OutputSet(args.out, command="validate") as out:
        parts = ["# rollersim validation report", ""]
        for name in names:
            module, func = _VALIDATION_SECTIONS[name].split(":")
            print(f"validating {name} ...", file=sys.stderr, flush=True)
            parts.append(getattr(importlib.import_module(module), func)(out.folder, quick=args.quick))
        out.path("report.md").write_text("\n".join(parts) + "\n", encoding="utf-8")
    print(f"wrote {Path(args.out) / 'report.md'} and its plots")
    return 0


#: Where an exception raised by a signal handler travels safely: rollersim's and derive's own code.
_OWN_CODE = (str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1] / "derive"))
#: The interrupting signal received, if any (SIGINT or SIGTERM).
_SIGNAL = {"received": None}
#: Delay before a signal that landed in library code is delivered again (s).
_REDELIVER_S = 0.02


def _on_signal(signum, frame) -> None:
    """SIGINT and SIGTERM: raise KeyboardInterrupt in the main thread, so that every `with` block cleans up.

    Python runs the handler between two bytecodes of whatever runs; inside a library's wrapper code an
    exception is not always safe (CasADi's SWIG wrappers turn it into a SystemError or lose it, so a run went
    on to the end). There the signal is delivered again shortly, until it lands in rollersim's own code.
    """
    _SIGNAL["received"] = signum
    if frame is not None and frame.f_code.co_filename.startswith(_OWN_CODE):
        raise KeyboardInterrupt
    threading.Timer(_REDELIVER_S, os.kill, (os.getpid(), signum)).start()


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"rollersim: warning: {message}", file=sys.stderr)


def _dispatch(argv: list[str]) -> int:
    # derive and export-c own their options; hand them the rest of the line.
    if argv and argv[0] == "derive":
        from derive.__main__ import main as derive_main  # noqa: PLC0415  (SymPy only when deriving)

        return derive_main(argv[1:])
    if argv and argv[0] == "export-c":
        from rollersim import export_c  # noqa: PLC0415

        return export_c.main(argv[1:])
    args = _parser().parse_args(argv)
    return args.run(args)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``rollersim`` command.

    Expected errors (`rollersim.validation.UserError`: bad input, stale artefacts, unwritable targets,
    divergence) print one line and exit 2; anything else prints one line with a hint and exits 1, the
    traceback only under ``--debug``. SIGINT and SIGTERM exit 130 and 143 with nothing half-written.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    from rollersim.validation import UserError  # noqa: PLC0415

    # A signal the caller ignores (SIGINT in a shell's background job) stays ignored.
    watched = [sig for sig in (signal.SIGINT, signal.SIGTERM) if signal.getsignal(sig) is not signal.SIG_IGN]
    previous = {sig: signal.signal(sig, _on_signal) for sig in watched}
    shown = warnings.showwarning
    if not debug:
        warnings.showwarning = _show_warning
    try:
        return _dispatch(argv)
    except KeyboardInterrupt:
        if _SIGNAL["received"] == signal.SIGTERM:
            print("rollersim: interrupted (SIGTERM)", file=sys.stderr)
            return 143
        print("rollersim: interrupted", file=sys.stderr)
        return 130
    except UserError as exc:
        print(f"rollersim: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file the user named: missing, unreadable, a full disk
        where = f": {exc.filename}" if exc.filename else ""
        print(f"rollersim: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except Exception as exc:
        if debug:
            traceback.print_exc()
        print(
            f"rollersim: internal error ({type(exc).__name__}: {exc}); "
            "rerun with --debug for the traceback, and please report it",
            file=sys.stderr,
        )
        return 1
    finally:
        warnings.showwarning = shown
        for sig, handler in previous.items():
            signal.signal(sig, handler)


if __name__ == "__main__":
    sys.exit(main())
