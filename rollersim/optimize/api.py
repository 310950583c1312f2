"""`optimize`: the damper's best tuning on a load, by IPOPT or by the grid of the paper's Fig. 7."""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from contextlib import nullcontext

from rollersim.blade.params import preset as make_preset
from rollersim.blade.simulate import check_load
from rollersim.core.progress import Progress
from rollersim.core.validation import InputError, check_range
from rollersim.loads.format import read_load
from rollersim.loads.record import LoadRecord
from rollersim.loads.synthetic import synthetic_load
from rollersim.optimize import ipopt
from rollersim.optimize.problem import DESIGN, Problem, check_mass_ratio
from rollersim.optimize.sweep import Grid, grid_optimum, parse_values, sweep

METHODS = ("ipopt", "grid")
#: The grid method's default grid: the sweep's (Fig. 7), 41 × 41.
DEFAULT_FREQ_RATIO = "0.85:1.05:41"
DEFAULT_MU = "0:0.08:41"
#: Most values of one axis of a design grid (`parse_axis`): 10 000 steps of 1e-4 of the span. Finer ones resolve
#: nothing the model does: RK4's relative frequency error at its accuracy bound is 2.7e-4
#: (`rollersim.blade.simulate.RK4_ACCURACY`), so ωd/ω0 points 1e-4 apart are within it of each other.
MAX_AXIS_POINTS = 10_001


def parse_axis(name: str, text: str) -> tuple[float, ...]:
    """One axis of a design grid: `rollersim.optimize.sweep.parse_values` with its size bounded first.

    ``START:STOP:N`` needs N in [1, `MAX_AXIS_POINTS`] (N = 1 only with STOP = START: that one value), a list at
    most `MAX_AXIS_POINTS` values; `name` is the field in messages (``--freq-ratio`` on the command line).
    """
    text = str(text).strip()
    parts = text.split(":")
    if len(parts) == 3:
        try:
            lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            return parse_values(name, text)  # its message says what a range is
        if not 1 <= n <= MAX_AXIS_POINTS:
            raise InputError(
                f"{name} = {text!r}: N = {n} is outside the allowed range [1, {MAX_AXIS_POINTS}] "
                f"(points closer than 1e-4 of the span resolve nothing more)"
            )
        if n == 1:
            if not (math.isfinite(lo) and lo == hi):
                raise InputError(f"{name} = {text!r}: one point (N = 1) needs STOP = START, a finite number")
            return (lo,)
    elif text.count(",") >= MAX_AXIS_POINTS:
        raise InputError(f"{name}: {text.count(',') + 1} values; an axis holds at most {MAX_AXIS_POINTS}")
    return parse_values(name, text)


def resolve_load(
    load: LoadRecord | str | os.PathLike,
    preset: str,
    x0: float,
    *,
    t_end: float = 600.0,
    dt: float = 0.01,
    seed: int = 1,  # every command's seed (`rollersim.cli.options.SEED`), the cached turbine loads' too
    x0_origin: str = "hub",
    V0: float | None = None,
    I: float | None = None,  # noqa: E741  (the paper's and the CLI's name of the intensity)
    progress: Callable[[int, int], None] | None = None,
    reduced_model: str | None = None,
    f0_part: str | None = None,
) -> LoadRecord:
    """A LoadRecord from ``"synthetic"`` (seeded, for the preset's blade), ``"turbine"``, a file, or a record.

    The record of `resolve_reduced` (whose reduced model, for turbine loads, also sets the blade).
    """
    return resolve_reduced(
        load,
        preset,
        x0,
        t_end=t_end,
        dt=dt,
        seed=seed,
        x0_origin=x0_origin,
        V0=V0,
        I=I,
        progress=progress,
        reduced_model=reduced_model,
        f0_part=f0_part,
    )[0]


def resolve_reduced(
    load: LoadRecord | str | os.PathLike,
    preset: str,
    x0: float,
    *,
    t_end: float = 600.0,
    dt: float = 0.01,
    seed: int = 0,
    x0_origin: str = "hub",
    V0: float | None = None,
    I: float | None = None,  # noqa: E741
    progress: Callable[[int, int], None] | None = None,
    reduced_model: str | None = None,
    f0_part: str | None = None,
):
    """The load and, for turbine loads, their reduced model (`rollersim.turbine.reduced.ReducedInputs`).

    ``"turbine"``: blade 1 of the 13-DOF turbine in turbulence at `V0` (m/s, default 15) and intensity `I` (-,
    default 0.1), `seed`, `t_end` s at `dt` s, from the cache (generated on the first call, which `progress`
    reports). A loads NetCDF file of a turbine run (`rollersim loads`, `rollersim turbine`) likewise. Their
    reduced model is `reduced_model` (default ``"consistent"``, `rollersim.turbine.reduced`), on `f0_part` of
    f0 (default `rollersim.turbine.loads.DEFAULT_PART`, the whole f0). ``"synthetic"``, a CSV or another NetCDF
    file, or a record: the record as it is, and None (the preset's blade). A `ReducedInputs`: its excitation and
    itself.
    """
    from rollersim.turbine import reduced as rd  # noqa: PLC0415  (CasADi turbine only when asked)

    if isinstance(load, rd.ReducedInputs):  # resolved already (the command line's own load options)
        if reduced_model is not None or f0_part is not None:
            raise InputError("reduced_model and f0_part are those of the ReducedInputs given as the load")
        return load.excitation, load
    if isinstance(load, LoadRecord):
        if reduced_model is not None or f0_part is not None:
            raise InputError("reduced_model and f0_part apply only to turbine loads, not to a LoadRecord")
        return load, None
    model = rd.DEFAULT_REDUCED_MODEL if reduced_model is None else reduced_model
    if str(load) == "turbine":
        from rollersim.turbine import loads as turbine_loads  # noqa: PLC0415

        spec = turbine_loads.LoadSpec(
            V0=turbine_loads.DEFAULT_V0 if V0 is None else V0,
            I=turbine_loads.DEFAULT_I if I is None else I,
            seed=seed,
            t=t_end,
            dt=dt,
        )
        inputs = rd.turbine_reduced(spec, model=model, part=f0_part, preset=preset, progress=progress)
        return inputs.excitation, inputs
    if V0 is not None or I is not None:
        raise InputError(f"V0 and I apply only to load = 'turbine'; got load = {str(load)!r}")
    if str(load) != "synthetic" and rd.is_turbine_loads(load):
        inputs = rd.reduced_inputs(load, model=model, part=f0_part, preset=preset)
        return inputs.excitation, inputs
    if reduced_model is not None or f0_part is not None:
        raise InputError(
            f"--reduced-model and --f0-part apply only to turbine loads (generated, or a turbine run's NetCDF "
            f"file), not to --load {load}"
        )
    blade = make_preset(preset, x0=x0, x0_origin=x0_origin)
    if str(load) == "synthetic":
        return synthetic_load(t_end, dt, omega0=blade.omega0, Omega=blade.Omega, seed=seed), None
    record = read_load(load)
    try:  # `Problem` checks it too, but its message cannot name the file
        check_load(blade, record)
    except InputError as exc:
        raise InputError(f"{load}: {exc}") from None
    return record, None


def optimize(
    preset: str = "paper",
    mass_ratio: float = 0.02,
    x0: float = 45.0,
    load: LoadRecord | str | os.PathLike = "synthetic",
    *,
    method: str = "ipopt",
    free: tuple[str, ...] = ("freq_ratio", "mu"),
    bounds: dict[str, tuple[float, float]] | None = None,
    theta_max: float | None = None,
    n_starts: int = 3,
    freq_ratio: str = DEFAULT_FREQ_RATIO,
    mu: str = DEFAULT_MU,
    t_end: float = 600.0,
    dt: float = 0.01,
    seed: int = 1,  # every command's seed (`rollersim.cli.options.SEED`), the cached turbine loads' too
    x0_origin: str = "hub",
    V0: float | None = None,
    I: float | None = None,  # noqa: E741
    workers: int | None = None,
    progress: bool = False,
    reduced_model: str | None = None,
    f0_part: str | None = None,
) -> ipopt.Optimum:
    """Maximise the reduction ratio η (eq. 25) over the damper's tuning.

    Parameters
    ----------
    preset : {"paper", "nrel5mw"}
        The blade.
    mass_ratio : float
        m/m0 (-), in (0, 1); a start value when free.
    x0 : float
        Damper position (m, from `x0_origin`); a start value when free.
    load : LoadRecord, ReducedInputs, "synthetic" or path
        f0(t) (N); ``"synthetic"`` is the seeded stand-in of `rollersim.synthetic_load` (`t_end`, `dt`,
        `seed`); ``"turbine"`` the 13-DOF turbine's load in turbulence at `V0` (m/s) and `I` (-) with
        `seed`, `t_end`, `dt` (`resolve_load`, cached).
    method : {"ipopt", "grid"}
        Gradient-based (`rollersim.optimize.ipopt`: smooth friction by continuation in ε, re-evaluated
        with sign(θ̇), multi-start) or the best cell of a grid (sign friction).
    free : tuple of str
        IPOPT's free variables among ``freq_ratio``, ``mu``, ``x0``, ``mass_ratio``.
    bounds : dict, optional
        (lo, hi) per free variable (defaults: `rollersim.optimize.ipopt.DEFAULT_BOUNDS`).
    theta_max : float, optional
        Constraint max|θ| ≤ θmax (rad): a roller kept within an arc allows an arc-shaped track.
    n_starts : int
        IPOPT starts (local maxima of a coarse scan).
    freq_ratio, mu : str
        The grid method's axes (``START:STOP:N`` or a list), default Fig. 7's 41 × 41.
    workers : int, optional
        Threads of the grid method's sweep (default: the CPU count).
    progress : bool
        Report the long parts on stderr (`rollersim.core.progress.Progress`): the generation of a turbine
        load that is not cached yet, and the grid method's sweep.
    reduced_model : {"consistent", "paper"}, optional
        Turbine loads only: the reduced model (`rollersim.turbine.reduced`; default ``"consistent"``, whose
        blade is the turbine's and whose ωd/ω refers to the coupled rotating-frame edgewise frequency).
    f0_part : {"total", "aero"}, optional
        Turbine loads only: the part of f0 (default `rollersim.turbine.loads.DEFAULT_PART`).

    Returns
    -------
    Optimum
        ωd/ω0, μ, η (sign friction), Re (m), ωd (rad/s), max|θ| (rad), the load's description and hash,
        the number of simulations, the wall time (s) and ∂η/∂(ωd/ω0, μ, x0, m/m0) at the optimum.
    """
    t_start = time.perf_counter()
    # Everything that does not need the load first: a turbine load may take minutes to generate.
    if method not in METHODS:
        raise InputError(f"method = {method!r}; allowed: {', '.join(METHODS)}")
    check_mass_ratio(mass_ratio)
    make_preset(preset, x0=x0, x0_origin=x0_origin)  # the preset's name and x0 within its span
    if method == "ipopt":
        ipopt.check_options(tuple(free), n_starts, bounds, theta_max)
    else:
        if theta_max is not None:
            check_range("theta_max", theta_max, 0, lo_open=True, unit="rad")
        grid = Grid((mass_ratio,), (x0,), parse_axis("freq_ratio", freq_ratio), parse_axis("mu", mu))
    with Progress("turbine loads") if progress else nullcontext() as report:
        record, reduced = resolve_reduced(
            load,
            preset,
            x0,
            t_end=t_end,
            dt=dt,
            seed=seed,
            x0_origin=x0_origin,
            V0=V0,
            I=I,
            progress=report,
            reduced_model=reduced_model,
            f0_part=f0_part,
        )
    problem = Problem(preset if reduced is None else reduced.preset, record, x0_origin=x0_origin, reduced=reduced)
    if method == "ipopt":
        return ipopt.optimize_problem(
            problem, mass_ratio, x0, free=tuple(free), bounds=bounds, theta_max=theta_max, n_starts=n_starts
        )
    result = sweep(problem, grid, workers=workers, progress=progress)
    ds = result.dataset
    if theta_max is not None:
        ds = ds.where(ds["theta_max"] <= theta_max)
        if not bool(ds["eta"].notnull().any()):
            raise InputError(f"theta_max = {theta_max:g} rad: no grid cell keeps max|θ| within it")
    best = grid_optimum(ds, mass_ratio, x0)
    sub = ds.sel(mass_ratio=mass_ratio, x0=x0).isel(freq_ratio=best["i"], mu=best["j"])
    sens = ipopt.Evaluator(problem, DESIGN, {}, ipopt.EPS_SCHEDULE[-1])
    grad = sens([best["freq_ratio"], best["mu"], x0, mass_ratio]).grad_eta
    sensitivities = dict(zip(DESIGN, (float(v) for v in grad), strict=True))
    return ipopt.Optimum(
        method="grid",
        freq_ratio=best["freq_ratio"],
        mu=best["mu"],
        x0=x0,
        mass_ratio=mass_ratio,
        eta=best["eta"],
        theta_max=best["theta_max"],
        Re=problem.Re(best["freq_ratio"], x0),
        omega_d=problem.omega_d(best["freq_ratio"], x0),
        load=problem.describe_load(),
        evaluations=grid.n_cases + 2,  # the grid, the uncontrolled blade, the sensitivity run
        wall_s=time.perf_counter() - t_start,
        eps=ipopt.EPS_SCHEDULE[-1],
        sensitivities=sensitivities,
        d_eta_d_m=sensitivities["mass_ratio"] / problem.blade(x0).m0,
        rotations=float(sub["rotations"]),
    )
