"""``rollersim sweep`` and ``rollersim optimize``: `register` adds them to the ``rollersim`` parser."""

from __future__ import annotations

import argparse
import json
import math
import sys
from contextlib import nullcontext
from pathlib import Path


def _add_common(p: argparse.ArgumentParser) -> None:
    from rollersim.cli.simulate import add_reduced_option  # noqa: PLC0415

    p.add_argument(
        "--preset",
        default=None,
        help="blade parameters: paper (Table 1, default) or nrel5mw; not with the consistent reduced model",
    )
    add_reduced_option(p)
    p.add_argument(
        "--f0-part",
        choices=("total", "aero"),
        default=None,
        help="part of the turbine's f0 (turbine loads): 'total' (default) or 'aero' (the aerodynamic part alone)",
    )
    p.add_argument("--x0-origin", choices=("hub", "root"), default="hub", help="origin of x0")
    p.add_argument("--load", default="synthetic", help="'synthetic' or a CSV (t,f0) / NetCDF load file")
    p.add_argument("--t-end", type=float, default=600.0, help="duration of the synthetic load (s)")
    p.add_argument("--dt", type=float, default=0.01, help="time step of the synthetic load (s)")
    p.add_argument("--seed", type=int, default=None, help="seed of a generated load (default 0 synthetic, 1 turbine)")


def _check_load_numbers(args: argparse.Namespace, turbine: bool) -> None:
    """The generated load's numbers, named as typed (`rollersim.cli.simulate.check_generated_load`)."""
    from rollersim.cli.simulate import check_generated_load  # noqa: PLC0415
    from rollersim.turbine.loads import DEFAULT_I, DEFAULT_SEED, DEFAULT_V0  # noqa: PLC0415

    if not turbine and args.load != "synthetic":
        return  # a load file sets its own time step and length
    seed = args.seed if args.seed is not None else (DEFAULT_SEED if turbine else 0)
    V0, I = getattr(args, "V0", None), getattr(args, "I", None)  # noqa: E741  (sweep has neither)
    V0, I = (DEFAULT_V0 if V0 is None else V0), (DEFAULT_I if I is None else I)  # noqa: E741
    check_generated_load("turbine" if turbine else "synthetic", args.dt, args.t_end, seed, V0, I)


def _check_reduced(args: argparse.Namespace, turbine: bool) -> None:
    """`rollersim.cli.simulate.check_reduced_options` for a generated turbine load or a turbine run's file."""
    from rollersim.cli.simulate import check_reduced_options  # noqa: PLC0415
    from rollersim.turbine.reduced import is_turbine_loads  # noqa: PLC0415

    check_reduced_options(args, turbine or (args.load != "synthetic" and is_turbine_loads(args.load)))


def _print_model(load: dict) -> None:
    """The reduced model, the f0 part and what freq_ratio refers to (`Problem.describe_model`)."""
    print(load.get("reduced_model_description", "reduced model: none, the load as it is"))
    print(f"freq_ratio refers to {load['freq_ratio_reference']}")


def _check_synthetic_dt(args: argparse.Namespace) -> None:
    """--dt against the synthetic load's band-pass filter on the preset's blade, before the load is made."""
    if args.load != "synthetic":
        return
    from rollersim.blade.params import preset  # noqa: PLC0415
    from rollersim.loads.synthetic import check_dt  # noqa: PLC0415

    check_dt("--dt", args.dt, preset(args.preset, x0_origin=args.x0_origin).omega0)


def _axes(args: argparse.Namespace, names: tuple[str, ...]) -> dict[str, tuple[float, ...]]:
    """The grid axes of `names` (dests) from their options, each value in its range, named as typed."""
    from rollersim.cli.simulate import check_x0  # noqa: PLC0415
    from rollersim.core.validation import check_range  # noqa: PLC0415
    from rollersim.optimize.api import parse_axis  # noqa: PLC0415

    ranges = {"mass_ratio": (0, 1, True), "freq_ratio": (0, math.inf, True), "mu": (0, 1, False)}
    axes = {}
    for dest in names:
        option = f"--{dest.replace('_', '-')}"
        axes[dest] = parse_axis(option, getattr(args, dest))
        for v in axes[dest]:
            if dest == "x0":
                check_x0(v, args.x0_origin)
            else:
                lo, hi, lo_open = ranges[dest]
                check_range(option, v, lo, hi, lo_open=lo_open, hi_open=math.isinf(hi))
    return axes


def register(subparsers) -> None:
    """Add the ``sweep`` and ``optimize`` subcommands (``set_defaults(run=...)``) to `subparsers`."""
    s = subparsers.add_parser(
        "sweep",
        help="grid sweep of eta over the damper's tuning (Fig. 7), resumable, local or on Dask",
        description="Sweep eta (eq. 25), sigma_q, max|theta| and roller rotations over a design grid. "
        "Results go to a store that a killed sweep resumes: run the same command again.",
    )
    _add_common(s)
    s.add_argument("--mass-ratio", default="0.01,0.02,0.03,0.04", help="m/m0 values (list or START:STOP:N)")
    s.add_argument("--x0", default="45", help="damper position(s) (m)")
    s.add_argument("--freq-ratio", default="0.85:1.05:41", help="omega_d/omega0: START:STOP:N or a list")
    s.add_argument("--mu", default="0:0.08:41", help="friction coefficient: START:STOP:N or a list")
    s.add_argument("--friction", choices=("sign", "smooth"), default="sign", help="sign(theta_dot) or tanh")
    s.add_argument("--eps", type=float, default=None, help="tanh smoothing rate (rad/s)")
    s.add_argument("--out", default="rollersim-sweep", help="output folder (sweep.nc, fig7.png)")
    s.add_argument("--store", default=None, help="result store (default: OUT.store beside OUT)")
    s.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="run on a Dask cluster")
    s.add_argument("--workers", type=int, default=None, help="local threads (default: CPU count)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(run=run_sweep)

    o = subparsers.add_parser(
        "optimize",
        help="the damper's optimum tuning by IPOPT (exact gradients) or by grid",
        description="Maximise eta (eq. 25) over omega_d/omega0 and mu (optionally x0 and m/m0).",
    )
    _add_common(o)
    o.add_argument(
        "--model",
        choices=("2dof", "turbine16"),
        default="2dof",
        help="2dof: the 2-DOF blade on a load (default); turbine16: directly on the coupled turbine (grid + search)",
    )
    o.add_argument("--V0", type=float, default=None, help="turbine loads' mean wind speed (m/s; selects them)")
    o.add_argument("--I", type=float, default=None, help="turbine loads' turbulence intensity (-; selects them)")
    o.add_argument("--mass-ratio", type=float, default=0.02, help="m/m0 (-)")
    o.add_argument("--x0", type=float, default=45.0, help="damper position (m)")
    o.add_argument("--method", choices=("ipopt", "grid"), default=None, help="2dof: ipopt (default) or grid")
    o.add_argument("--free", default=None, help="IPOPT's free variables among freq_ratio,mu,x0,mass_ratio")
    o.add_argument(
        "--theta-max",
        type=float,
        default=None,
        help="2dof: constraint max|theta| <= THETA_MAX (rad); turbine16: the track's half arc, beyond it a design "
        "is flagged (default: the arc that fits in the chord)",
    )
    o.add_argument("--starts", type=int, default=None, help="IPOPT starts (local maxima of a coarse scan; default 3)")
    o.add_argument(
        "--freq-ratio", default=None, help="grid axis of omega_d/omega0 (default 0.85:1.05:41; turbine16 9 points)"
    )
    o.add_argument("--mu", default=None, help="grid axis of mu (default 0:0.08:41, turbine16 0:0.08:9)")
    o.add_argument("--objective", default=None, help="turbine16: edge_std (default), total_std, max, del")
    o.add_argument("--turbulence", default=None, help="turbine16: the field, iec (default) or paper")
    o.add_argument("--start", default=None, metavar="FR,MU", help="turbine16: search start (default: 2-DOF optimum)")
    o.add_argument("--store", default=None, help="turbine16: folder of the resumable result stores")
    o.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="turbine16: run on a Dask cluster")
    o.add_argument("--workers", type=int, default=None, help="turbine16: local threads (default: CPU count)")
    o.add_argument("--json", action="store_true", help="print one JSON object")
    o.set_defaults(run=run_optimize)


def run_sweep(args: argparse.Namespace) -> int:
    """``rollersim sweep``: run or resume the sweep, write sweep.nc and fig7.png into --out."""
    from rollersim.core.outputs import OutputSet  # noqa: PLC0415
    from rollersim.core.progress import Progress  # noqa: PLC0415
    from rollersim.core.validation import InputError, check_int, check_range  # noqa: PLC0415
    from rollersim.optimize import sweep as sw  # noqa: PLC0415  (keeps `rollersim --help` instant)
    from rollersim.optimize.api import resolve_reduced  # noqa: PLC0415
    from rollersim.optimize.problem import Problem  # noqa: PLC0415

    # Every number first, named as typed; then the load, the problem and the time-step checks of `sw.sweep`.
    if args.workers is not None:
        if args.scheduler:
            raise InputError("--workers applies only to the local thread pool, not to --scheduler (Dask)")
        # No upper end: the pool starts at most one thread per task of the sweep.
        check_int("--workers", args.workers, 1)
    if args.eps is not None:
        check_range("--eps", args.eps, 0, lo_open=True, hi_open=True, unit="rad/s")
    if args.scheduler is not None:  # refused before anything computes
        # A command cannot reach an in-process (inproc://) cluster: it lives in another process.
        sw.check_scheduler(args.scheduler, "--scheduler", in_process=False)
    _check_load_numbers(args, turbine=args.load == "turbine")
    _check_reduced(args, args.load == "turbine")
    grid = sw.Grid(**_axes(args, sw.DIMS))
    _check_synthetic_dt(args)
    with nullcontext() if args.no_progress else Progress("turbine loads") as report:
        load, reduced = resolve_reduced(args.load, args.preset, grid.x0[0], t_end=args.t_end, dt=args.dt,
                                        seed=0 if args.seed is None else args.seed, x0_origin=args.x0_origin,
                                        progress=report, reduced_model=args.reduced_model,
                                        f0_part=args.f0_part)  # fmt: skip
    eps = {} if args.eps is None else {"eps": args.eps}
    preset = args.preset if reduced is None else reduced.preset
    problem = Problem(preset, load, friction=args.friction, x0_origin=args.x0_origin, reduced=reduced, **eps)
    out = Path(args.out)
    store = Path(args.store) if args.store else out.with_name(out.name + ".store")
    # ~40 bytes per cell in sweep.nc, plus the figure.
    with OutputSet(out, command="sweep", expected_bytes=64 * grid.n_cases + 2_000_000) as outputs:
        result = sw.sweep(problem, grid, store, scheduler=args.scheduler, workers=args.workers,
                          progress=not args.no_progress)  # fmt: skip
        ds = result.dataset
        ds.to_netcdf(outputs.path("sweep.nc"), engine="scipy")
        sw.plot_fig7(ds, outputs.path("fig7.png"))
    print(f"load: {load.label}; uncontrolled sigma_q = {ds.attrs['sigma_q0']:.4f} m")
    _print_model(problem.describe_model())
    for mr in grid.mass_ratio:
        for x0 in grid.x0:
            best = sw.grid_optimum(ds, mr, x0)
            print(
                f"m/m0 = {mr:g}, x0 = {x0:g} m: eta max {100 * best['eta']:.2f} % at omega_d/omega0 = "
                f"{best['freq_ratio']:.4g}, mu = {best['mu']:.4g} (max|theta| {best['theta_max']:.3f} rad)"
            )
    n_div = int(ds["diverged"].sum())
    if n_div:
        print(f"warning: {n_div} case(s) diverged (NaN in sweep.nc)", file=sys.stderr)
    print(
        f"{grid.n_cases} cases in {result.n_tasks} tasks ({result.reused} from the store {store}, "
        f"{result.computed} computed) in {result.wall_s:.1f} s; wrote {out / 'sweep.nc'}, {out / 'fig7.png'}"
    )
    return 0


def _fmt(v: float | None, spec: str = ".4g") -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def run_optimize(args: argparse.Namespace) -> int:
    """``rollersim optimize``: print the optimum (JSON with --json)."""
    from rollersim.cli.simulate import check_x0  # noqa: PLC0415
    from rollersim.core.validation import InputError, check_int, check_range  # noqa: PLC0415
    from rollersim.optimize.api import optimize  # noqa: PLC0415
    from rollersim.optimize.ipopt import SCAN_POINTS  # noqa: PLC0415
    from rollersim.optimize.problem import DESIGN  # noqa: PLC0415

    if args.model == "turbine16":
        return run_optimize_coupled(args)
    given = [o for o, v in _COUPLED_ONLY.items() if getattr(args, v) is not None]
    if given:
        raise InputError(f"{given[0]} applies only to --model turbine16")
    args.method = args.method or "ipopt"
    args.free = "freq_ratio,mu" if args.free is None else args.free
    args.starts = 3 if args.starts is None else args.starts
    args.freq_ratio = args.freq_ratio or "0.85:1.05:41"
    args.mu = args.mu or "0:0.08:41"
    free = tuple(v.strip() for v in args.free.split(",") if v.strip())
    # --V0 or --I select the turbine loads (`rollersim.turbine.loads`); otherwise --load, default synthetic.
    turbine = args.load == "turbine" or (args.load == "synthetic" and (args.V0 is not None or args.I is not None))
    if (args.V0 is not None or args.I is not None) and not turbine:
        raise InputError(f"--V0 and --I apply only to turbine loads (--load turbine), not --load {args.load}")
    seed = args.seed if args.seed is not None else (1 if turbine else 0)
    # Every number first, named as typed: a turbine load may take minutes to generate.
    check_range("--mass-ratio", args.mass_ratio, 0, 1, lo_open=True)
    check_x0(args.x0, args.x0_origin)
    if args.theta_max is not None:
        check_range("--theta-max", args.theta_max, 0, lo_open=True, hi_open=True, unit="rad")
    if args.method == "ipopt":
        if not free or any(v not in DESIGN for v in free) or len(set(free)) != len(free):
            raise InputError(f"--free = {args.free!r}; allowed: distinct names among {','.join(DESIGN)}")
        # A start is a local maximum of the optimiser's coarse SCAN_POINTS × SCAN_POINTS scan.
        check_int("--starts", args.starts, 1, SCAN_POINTS**2)
    else:
        _axes(args, ("freq_ratio", "mu"))
    _check_load_numbers(args, turbine)
    _check_reduced(args, turbine)
    if not turbine:
        _check_synthetic_dt(args)
    opt = optimize(
        args.preset,
        args.mass_ratio,
        args.x0,
        "turbine" if turbine else args.load,
        method=args.method,
        free=free,
        theta_max=args.theta_max,
        n_starts=args.starts,
        freq_ratio=args.freq_ratio,
        mu=args.mu,
        t_end=args.t_end,
        dt=args.dt,
        seed=seed,
        x0_origin=args.x0_origin,
        V0=args.V0,
        I=args.I,
        reduced_model=args.reduced_model,
        f0_part=args.f0_part,
    )
    if args.json:
        print(json.dumps(opt.as_json(), allow_nan=False))
        return 0
    load = opt.load
    print(f"optimum by {opt.method} on {load['label']} (sha256 {load['sha256'][:12]})")
    _print_model(load)
    print(
        f"  omega_d/omega0 = {opt.freq_ratio:.5g}, mu = {opt.mu:.5g}   (m/m0 = {opt.mass_ratio:g}, x0 = {opt.x0:g} m)"
    )
    smooth = f"; {100 * opt.eta_smooth:.2f} % with tanh friction, eps = {opt.eps:g} rad/s" if opt.eta_smooth else ""
    print(f"  eta = {100 * opt.eta:.2f} % (eq. 25, sign friction{smooth})")
    print(
        f"  Re = {opt.Re:.4f} m, omega_d = {opt.omega_d:.4f} rad/s, max|theta| = {opt.theta_max:.4f} rad, "
        f"rotations = {_fmt(opt.rotations, '.0f')}"
    )
    if opt.sensitivities:
        s = opt.sensitivities
        print(
            f"  d eta/d(omega_d/omega0) = {s['freq_ratio']:.4g}, d eta/d mu = {s['mu']:.4g}, "
            f"d eta/d x0 = {s['x0']:.4g} 1/m, d eta/d(m/m0) = {s['mass_ratio']:.4g} "
            f"(d eta/d m = {opt.d_eta_d_m:.4g} 1/kg; tanh friction, eps = {opt.eps:g} rad/s)"
        )
    for st in opt.starts:
        where = ", ".join(f"{k} {v:.4g}" for k, v in st.start.items())
        eta = "n/a" if st.eta is None else f"{100 * st.eta:.2f} %"
        print(f"  start ({where}), {st.path}: {st.status}, {st.iterations} iterations, eta {eta}")
    print(f"  {opt.evaluations} simulations in {opt.wall_s:.1f} s")
    return 0


#: Options of ``optimize --model turbine16`` only, by their dest.
_COUPLED_ONLY = {
    "--objective": "objective",
    "--turbulence": "turbulence",
    "--start": "start",
    "--store": "store",
    "--scheduler": "scheduler",
    "--workers": "workers",
}
#: Options of the 2-DOF optimiser that ``--model turbine16`` refuses (their dest), and their defaults.
_TWO_DOF_ONLY = {"--method": "method", "--free": "free", "--starts": "starts"}


def _parse_start(text: str) -> tuple[float, float]:
    from rollersim.core.validation import InputError  # noqa: PLC0415

    parts = text.split(",")
    try:
        fr, mu = (float(v) for v in parts)
    except ValueError:
        raise InputError(f"--start = {text!r}; expected FREQ_RATIO,MU, e.g. 0.95,0.03") from None
    return fr, mu


def run_optimize_coupled(args: argparse.Namespace) -> int:
    """``rollersim optimize --model turbine16``: grid and local search on the coupled turbine; print both optima."""
    from rollersim.core.validation import InputError, check_int, check_range  # noqa: PLC0415
    from rollersim.optimize import coupled as cp  # noqa: PLC0415
    from rollersim.optimize import sweep as sw  # noqa: PLC0415
    from rollersim.optimize.api import parse_axis  # noqa: PLC0415

    # Every option first, named as typed: the grid runs for minutes.
    given = [o for o, v in _TWO_DOF_ONLY.items() if getattr(args, v) is not None]
    if args.load != "synthetic":
        given.append("--load")
    if args.preset != "paper" or args.x0_origin != "hub":
        given.append("--preset" if args.preset != "paper" else "--x0-origin")
    if given:
        raise InputError(
            f"{given[0]} does not apply to --model turbine16 (the turbine's own blade, the nrel5mw preset, x0 from "
            "the hub centre, a grid and a compass search)"
        )
    objective = args.objective or cp.DEFAULT_OBJECTIVE
    if objective not in cp.OBJECTIVES:
        raise InputError(f"--objective = {objective!r}; allowed: {', '.join(cp.OBJECTIVES)}")
    if args.workers is not None:
        if args.scheduler:
            raise InputError("--workers applies only to the local thread pool, not to --scheduler (Dask)")
        check_int("--workers", args.workers, 1)
    if args.scheduler is not None:
        sw.check_scheduler(args.scheduler, "--scheduler", in_process=False)
    fr = parse_axis("--freq-ratio", args.freq_ratio or "0.85:1.05:9")
    mu = parse_axis("--mu", args.mu or "0:0.08:9")
    for v in fr:
        check_range("--freq-ratio", v, *cp.BOUNDS["freq_ratio"])
    for v in mu:
        check_range("--mu", v, *cp.BOUNDS["mu"])
    start = None
    if args.start is not None:
        start = _parse_start(args.start)
        check_range("--start freq_ratio", start[0], *cp.BOUNDS["freq_ratio"])
        check_range("--start mu", start[1], *cp.BOUNDS["mu"])
    if args.theta_max is not None:
        check_range("--theta-max", args.theta_max, 0, 3.141592653589793, lo_open=True, unit="rad")
    check_range("--mass-ratio", args.mass_ratio, 0, 1, lo_open=True)
    _check_load_numbers(args, turbine=True)
    turbulence = args.turbulence or "iec"
    if turbulence not in ("iec", "paper"):
        raise InputError(f"--turbulence = {turbulence!r}; allowed: iec, paper")
    problem = cp.CoupledProblem(
        V0=15.0 if args.V0 is None else args.V0,
        I=0.1 if args.I is None else args.I,
        seed=1 if args.seed is None else args.seed,
        t=args.t_end,
        dt=args.dt,
        turbulence=turbulence,
        mass_ratio=args.mass_ratio,
        x0=args.x0,
        theta_max=args.theta_max,
    )
    opt = cp.optimize_coupled(
        problem,
        objective=objective,
        freq_ratio=fr,
        mu=mu,
        start=start,
        store=args.store,
        scheduler=args.scheduler,
        workers=args.workers,
        progress=not args.json,
    )
    if args.json:
        print(json.dumps(opt.as_json(), allow_nan=False))
        return 0
    for line in opt.lines():
        print(line)
    return 0
