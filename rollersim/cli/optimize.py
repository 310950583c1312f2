"""``rollersim sweep`` and ``rollersim optimize``: `register` adds them to the ``rollersim`` parser."""

from __future__ import annotations

import argparse
import json
import math
import sys
from contextlib import nullcontext
from pathlib import Path

from rollersim.cli import options


def _add_common(p: argparse.ArgumentParser) -> None:
    from rollersim.cli.simulate import add_load_options  # noqa: PLC0415

    options.add(p, "preset", "reduced_model", "x0_origin")
    add_load_options(p)


def _check_load(args: argparse.Namespace) -> None:
    """The load options (`rollersim.cli.simulate.check_load_options`), numbers as typed, and the reduced model."""
    from rollersim.cli.simulate import TURBINE_LOAD, check_generated_load, check_load_options  # noqa: PLC0415

    check_load_options(args)
    if args.load in (TURBINE_LOAD, "synthetic"):
        check_generated_load(args.load, args.dt, args.tmax, args.seed, args.V0, args.ti)
    _check_reduced(args, args.load == TURBINE_LOAD)


def _load(args: argparse.Namespace, x0: float, progress=None):
    """The run's load record and its reduced model (None for the synthetic load and files taken as they are).

    Turbine loads are made as `rollersim simulate` makes them; a turbine run's file has a reduced model too.
    """
    from rollersim.cli.simulate import TURBINE_LOAD, turbine_load_spec  # noqa: PLC0415
    from rollersim.optimize.api import resolve_reduced  # noqa: PLC0415

    if args.load == TURBINE_LOAD:
        from rollersim.turbine.reduced import turbine_reduced  # noqa: PLC0415

        inputs = turbine_reduced(
            turbine_load_spec(args), model=args.reduced_model, part=args.f0_part, preset=args.preset,
            progress=progress,
        )  # fmt: skip
        return inputs.excitation, inputs
    return resolve_reduced(args.load, args.preset, x0, t_end=args.tmax, dt=args.dt, seed=args.seed,
                           x0_origin=args.x0_origin, reduced_model=args.reduced_model,
                           f0_part=args.f0_part)  # fmt: skip


def _check_designs_early(args: argparse.Namespace, designs) -> None:
    """Refuse a design before a turbine load's run, its loads and its linearisation, are computed.

    `designs`: (label, m/m0, x0, ωd/ω, μ). The consistent model's blade waits for the linearisation:
    `rollersim.turbine.reduced.check_design` refuses what no coupled mode could build; the preset of the paper
    model and of the synthetic load is checked in full. A load file's blade is checked where it is made.
    """
    from rollersim.cli.simulate import TURBINE_LOAD, turbine_load_spec  # noqa: PLC0415

    if args.load not in (TURBINE_LOAD, "synthetic"):
        return
    from rollersim.blade import params, plausibility  # noqa: PLC0415
    from rollersim.core.validation import InputError  # noqa: PLC0415
    from rollersim.turbine.reduced import check_design  # noqa: PLC0415

    V0 = turbine_load_spec(args).V0 if args.load == TURBINE_LOAD else None
    for label, mr, x0, fr, mu in designs:
        try:
            if args.load == TURBINE_LOAD and args.reduced_model == "consistent":
                check_design(V0, mr, fr, mu, x0=x0, x0_origin=args.x0_origin)
            else:
                blade = params.preset(args.preset, x0=x0, x0_origin=args.x0_origin)
                plausibility.check_untuned(blade, params.RollerDamper.from_tuning(blade, mr, fr, mu))
        except InputError as exc:
            raise InputError(f"case {label}: {exc}") from None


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
    options.add(s, "mass_ratio_axis", "x0_axis", "freq_ratio_axis", "mu_axis", "friction", "eps")
    options.add(s, "store", "scheduler", "workers", "no_progress", "out", out="rollersim-sweep")
    s.set_defaults(run=run_sweep)

    o = subparsers.add_parser(
        "optimize",
        help="the damper's optimum tuning by IPOPT (exact gradients) or by grid",
        description="Maximise eta (eq. 25) over omega_d/omega0 and mu (optionally x0 and m/m0).",
    )
    _add_common(o)
    options.add(o, "opt_model", "mass_ratio", "x0", "method", "free", "theta_max", "starts")
    options.add(o, "freq_ratio_opt_axis", "mu_opt_axis", "objective", "start", "store", "scheduler", "workers", "json")
    o.set_defaults(run=run_optimize)


def run_sweep(args: argparse.Namespace) -> int:
    """``rollersim sweep``: run or resume the sweep, write sweep.nc and fig7.png into --out."""
    import itertools  # noqa: PLC0415

    from rollersim.core.outputs import OutputSet  # noqa: PLC0415
    from rollersim.core.progress import Progress  # noqa: PLC0415
    from rollersim.core.validation import InputError, check_int, check_range  # noqa: PLC0415
    from rollersim.optimize import sweep as sw  # noqa: PLC0415  (keeps `rollersim --help` instant)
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
    _check_load(args)
    grid = sw.Grid(**_axes(args, sw.DIMS))
    _check_synthetic_dt(args)
    _check_designs_early(
        args,
        (
            (f"m/m0 = {mr:g}, x0 = {x0:g} m, omega_d/omega0 = {fr:g}", mr, x0, fr, min(grid.mu))
            for mr, x0, fr in itertools.product(grid.mass_ratio, grid.x0, grid.freq_ratio)
        ),
    )
    with nullcontext() if args.no_progress else Progress("turbine loads") as report:
        load, reduced = _load(args, grid.x0[0], progress=report)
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
    from rollersim.core.progress import Progress  # noqa: PLC0415
    from rollersim.core.validation import InputError, check_int, check_range  # noqa: PLC0415
    from rollersim.optimize.api import optimize, parse_axis  # noqa: PLC0415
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
    _check_load(args)
    _check_synthetic_dt(args)
    # The lowest ωd/ω of the search (the largest Re) and the least friction: what the optimiser may reach.
    fr, mu = (min(parse_axis(f"--{k}", getattr(args, k.replace("-", "_")))) for k in ("freq-ratio", "mu"))
    label = f"m/m0 = {args.mass_ratio:g}, omega_d/omega0 = {fr:g}"
    _check_designs_early(args, [(label, args.mass_ratio, args.x0, fr, mu)])
    with Progress("turbine loads") as report:
        load, reduced = _load(args, args.x0, progress=report)
    opt = optimize(
        args.preset,
        args.mass_ratio,
        args.x0,
        load if reduced is None else reduced,
        method=args.method,
        free=free,
        theta_max=args.theta_max,
        n_starts=args.starts,
        freq_ratio=args.freq_ratio,
        mu=args.mu,
        x0_origin=args.x0_origin,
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
    "--start": "start",
    "--store": "store",
    "--scheduler": "scheduler",
    "--workers": "workers",
}
#: Options of the 2-DOF optimiser that ``--model turbine16`` refuses (their dest), and their defaults.
_TWO_DOF_ONLY = {"--method": "method", "--free": "free", "--starts": "starts"}
#: Options of the 2-DOF optimiser's load that ``--model turbine16`` refuses (their dest): it runs the turbine itself.
_LOAD_ONLY = {
    "--load": "load",
    "--wind": "wind",
    "--shear": "shear",
    "--f0-part": "f0_part",
    "--reduced-model": "reduced_model",
    "--preset": "preset",
}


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
    from rollersim.cli.simulate import check_generated_load, check_load_options  # noqa: PLC0415
    from rollersim.core.validation import InputError, check_int, check_range  # noqa: PLC0415
    from rollersim.optimize import coupled as cp  # noqa: PLC0415
    from rollersim.optimize import sweep as sw  # noqa: PLC0415
    from rollersim.optimize.api import parse_axis  # noqa: PLC0415

    # Every option first, named as typed: the grid runs for minutes.
    given = [o for o, v in _TWO_DOF_ONLY.items() if getattr(args, v) is not None]
    given += [o for o, v in _LOAD_ONLY.items() if getattr(args, v) is not None]
    if args.x0_origin != "hub":
        given.append("--x0-origin")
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
    check_load_options(args)  # the turbine field's defaults: --tmax, --dt, --seed, --V0, --ti
    check_generated_load("turbine", args.dt, args.tmax, args.seed, args.V0, args.ti)
    problem = cp.CoupledProblem(
        V0=args.V0,
        I=args.ti,
        seed=args.seed,
        t=args.tmax,
        dt=args.dt,
        turbulence=args.turbulence or "iec",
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
