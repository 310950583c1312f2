"""``rollersim``: simulate, derive, export C, benchmark.

``rollersim simulate`` with no options runs the paper's Fig. 11 case (Zhang et al. 2014, Section 4.2:
m/m0 = 0.02, ωd/ω0 = 0.952, μ = 0.031, x0 = 45 m) on the built-in synthetic load.
"""

from __future__ import annotations

import argparse
import sys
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


def _simulate(args: argparse.Namespace) -> int:
    from rollersim import analysis, params, plots  # noqa: PLC0415  (keeps `rollersim --help` instant)
    from rollersim.io import atomic_output  # noqa: PLC0415
    from rollersim.loads import read_load, synthetic_load  # noqa: PLC0415
    from rollersim.simulate import simulate  # noqa: PLC0415

    blade = params.preset(args.preset, x0=args.x0, x0_origin=args.x0_origin)
    damper = params.RollerDamper.from_tuning(
        blade, args.mass_ratio, args.freq_ratio, args.mu, layout=args.layout, r=args.r
    )
    if args.load == "synthetic":
        load = synthetic_load(args.t_end, args.dt, omega0=blade.omega0, Omega=blade.Omega, seed=args.seed)
    else:
        load = read_load(args.load)
    dt = args.dt if args.load == "synthetic" else None
    # Everything is computed before anything is written: a bad input leaves no output file.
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
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for run in runs:
        ds = run.to_xarray()
        with atomic_output(out / f"{run.label}.nc") as tmp:
            ds.to_netcdf(tmp, engine="scipy")
        if args.csv:
            with atomic_output(out / f"{run.label}.csv") as tmp:
                ds.to_dataframe().to_csv(tmp)
    png = plots.plot_response(runs, out / "response.png", omega0=blade.omega0, Omega=blade.Omega)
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
    print(f"wrote {', '.join(str(out / f'{r.label}.nc') for r in runs)}, {png}")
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
    s.add_argument("--load", default="synthetic", help="'synthetic' or a CSV (t,f0) / NetCDF load file")
    s.add_argument("--t-end", type=float, default=600.0, help="duration of the synthetic load (s)")
    s.add_argument("--dt", type=float, default=0.01, help="time step of the synthetic load (s)")
    s.add_argument("--seed", type=int, default=0, help="seed of the synthetic load")
    s.add_argument("--friction", choices=("sign", "smooth"), default="sign", help="sign(theta_dot) or tanh")
    s.add_argument("--eps", type=float, default=None, help="tanh smoothing rate (rad/s)")
    s.add_argument("--backend", choices=("compiled", "vm"), default="compiled")
    s.add_argument("--out", default="rollersim-out", help="output folder")
    s.add_argument("--csv", action="store_true", help="also write CSV")
    s.set_defaults(run=_simulate)

    d = sub.add_parser("derive", help="regenerate generated/ (or --check it)", add_help=False)
    d.set_defaults(run=None)
    e = sub.add_parser("export-c", help="standalone C99 package of a model", add_help=False)
    e.set_defaults(run=None)
    b = sub.add_parser("bench", help="benchmarks: sim2dof, export-c")
    b.add_argument("which", choices=("sim2dof", "export-c"))
    b.add_argument("--t-end", type=float, default=600.0, help="simulated time of sim2dof (s)")
    b.add_argument("--repeat", type=int, default=5, help="repetitions; the best is reported")
    b.set_defaults(run=_bench)
    return ap


def _bench(args: argparse.Namespace) -> int:
    from rollersim import bench  # noqa: PLC0415

    if args.which == "sim2dof":
        bench.sim2dof(t_end=args.t_end, repeat=args.repeat)
    else:
        bench.export_c(repeat=args.repeat)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``rollersim`` command."""
    argv = sys.argv[1:] if argv is None else list(argv)
    # derive and export-c own their options; hand them the rest of the line.
    if argv and argv[0] == "derive":
        from derive.__main__ import main as derive_main  # noqa: PLC0415  (SymPy only when deriving)

        return derive_main(argv[1:])
    if argv and argv[0] == "export-c":
        from rollersim import export_c  # noqa: PLC0415

        return export_c.main(argv[1:])
    args = _parser().parse_args(argv)
    from rollersim.artefacts import StaleArtefactError  # noqa: PLC0415
    from rollersim.validation import InputError  # noqa: PLC0415

    try:
        return args.run(args)
    except (InputError, StaleArtefactError) as exc:
        print(f"rollersim: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
