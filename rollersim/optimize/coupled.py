"""Damper optimisation directly on the coupled turbine (turbine16): a designer's objectives, grid and local search.

The roller in each blade is tuned on the coupled NREL 5 MW (`rollersim.turbine`), not on the 2-DOF model:

* **objectives** (`design_objectives`, each with and without the damper), of blade 1 in the field of one seed:
  ``edge_std``, the std of the edgewise band `EDGE_BAND_HZ` (0.8–1.4 Hz, around the coupled edgewise
  frequency, 1.1 Hz in the rotating frame at 15 m/s) of the in-plane tip deflection −IPDefl1 (the paper's
  edgewise response, Section 4.3), from its Fourier amplitudes by Parseval; ``total_std`` and ``max``
  (max |−IPDefl1|) of the same record, dominated by the 1P gravity swing; ``del``, the 1-Hz DEL of the
  in-plane root moment RootMxc1 (m = 10, `rollersim.turbine.fatigue`, rainflow). The **1P share** of the
  DEL (`one_p_share`) is the DEL of RootMxc1 filtered to the 1P band [Ω/2, 3Ω/2] (the blade's gravity moment,
  which turns once a revolution in the rotor plane, and the rotational sampling of the shear) over the DEL of
  the whole signal: the part an edgewise damper cannot remove, for no damper acts on a moment the blade's
  weight imposes quasi-statically;
* **designs** (ωd/ω0, μ) with m/m0 and x0 fixed, ω0 the edgewise frequency of the ``nrel5mw`` preset (the
  turbine's own blade, `rollersim.blade.params`; the paper's Table 1 tuning), each in the three blades;
* a coarse **grid** (`coupled_grid`, e.g. 9 × 9 on 600 s) on the batched turbine16 loop
  (`rollersim.turbine.run.run_lanes`: parameter lanes, the same code as a single run, bit for bit), in tasks
  of `TASK_LANES` lanes stored in a resumable `rollersim.optimize.store.Store` and run on local threads or a
  Dask cluster as `rollersim.optimize.sweep` runs its sweeps;
* a derivative-free **local search** (`local_search`: compass search on (ωd/ω0, μ), the grid's spacing as the
  first step, halved `SEARCH_HALVINGS` times) from the reduced model's optimum (`reduced_optimum`: the 2-DOF
  optimiser of `rollersim.optimize.ipopt` on the turbine load of the same seed, or a given start), its batches
  stored too;
* **flags**: a design whose roller leaves its track (max |θ| beyond the arc, by default the arc of the track
  that fits in the chord at x0, `rollersim.blade.plausibility.track_arc`) or turns over the top (rotations) is
  flagged in every output and never ranked.

`optimize_coupled` runs them all and returns a `CoupledOptimum`: the reduced model's optimum and the coupled one
side by side, each objective with and without the damper.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import tempfile
import time
from contextlib import nullcontext
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from rollersim.blade import params
from rollersim.blade.analysis import fourier_amplitude, roller_rotations
from rollersim.blade.plausibility import track_arc
from rollersim.core.progress import Progress
from rollersim.core.validation import InputError, check_int, check_range
from rollersim.optimize.store import Store

#: The objectives a design is ranked by (all are computed and reported), each minimised.
OBJECTIVES = {
    "edge_std": "std of the edgewise band (0.8-1.4 Hz) of blade 1's in-plane tip deflection -IPDefl1 (m)",
    "total_std": "std of blade 1's in-plane tip deflection -IPDefl1 (m)",
    "max": "max |-IPDefl1| of blade 1 (m)",
    "del": "1-Hz DEL of blade 1's in-plane root moment RootMxc1, m = 10, rainflow (kN m)",
}
UNITS = {"edge_std": "m", "total_std": "m", "max": "m", "del": "kN m", "del_1p": "kN m"}
DEFAULT_OBJECTIVE = "edge_std"
#: The edgewise band (Hz): around the coupled edgewise frequency in the rotating frame (1.098 Hz at 15 m/s,
#: `rollersim.turbine.linearize`), above the 3P and below the drivetrain-coupled collective mode (1.7 Hz).
EDGE_BAND_HZ = (0.8, 1.4)
#: The 1P band in multiples of the rotor frequency Ω/2π: the gravity swing and the rotational sampling.
ONE_P_BAND = (0.5, 1.5)
DEL_CHANNEL = "RootMxc1"
DEL_M = 10.0
#: Output interval of the design runs (s). Every objective is of signals below 3 Hz: 0.05 s resolves them
#: (Nyquist 10 Hz), and a crest between two samples of the 1.1-Hz edgewise vibration is missed by at most
#: 1 − cos(π · 1.1 Hz · 0.05 s) = 1.5 % of its amplitude (of the 0.2-Hz 1P swing, 0.05 %), while the channels are
#: computed for a fifth of the samples.
DT_OUT = 0.05
#: Designs per task: one row of a 9-point μ axis; each task is one batch of lanes (`run_lanes`).
TASK_LANES = 9
#: Per-case arrays of a task file (`rollersim.optimize.store.Store`).
FIELDS = ("edge_std", "total_std", "max", "del", "del_1p", "theta_max", "rotations", "diverged")
#: The default grid: 9 × 9 over Fig. 7's ranges (ωd/ω0 0.85–1.05, μ 0–0.08).
DEFAULT_FREQ_RATIO = tuple(float(v) for v in np.linspace(0.85, 1.05, 9))
DEFAULT_MU = tuple(float(v) for v in np.linspace(0.0, 0.08, 9))
#: Halvings of the local search's step below the grid spacing, and its most batches.
SEARCH_HALVINGS = 2
SEARCH_MAX_BATCHES = 16
#: The design bounds of the search (the sweep's axes' ranges): ωd/ω0 and μ.
BOUNDS = {"freq_ratio": (0.5, 1.5), "mu": (0.0, 0.3)}
#: The reduced model whose optimum starts the search: the 2-DOF model of the turbine's own blade.
REDUCED_PRESET = "nrel5mw"


# ------------------------------------------------------------------------------------------------- objectives
def band_std(x: np.ndarray, dt: float, lo_hz: float, hi_hz: float) -> float:
    """The std of the part of `x` in [lo_hz, hi_hz] (Hz): Parseval on its Fourier amplitudes (each A carries A²/2)."""
    omega, amp = fourier_amplitude(x, dt)
    band = (omega >= 2 * math.pi * lo_hz) & (omega <= 2 * math.pi * hi_hz)
    return float(np.sqrt(0.5 * np.sum(amp[band] ** 2)))


def band_filtered(x: np.ndarray, dt: float, lo_hz: float, hi_hz: float) -> np.ndarray:
    """`x` with every Fourier component outside [lo_hz, hi_hz] (Hz) removed (an ideal band-pass, no window)."""
    X = np.fft.rfft(np.asarray(x, float) - np.mean(x))
    f = np.fft.rfftfreq(len(x), dt)
    X[(f < lo_hz) | (f > hi_hz)] = 0.0
    return np.fft.irfft(X, len(x))


def design_objectives(result, Omega: float) -> dict[str, float]:
    """Every objective of one run (`OBJECTIVES`), the DEL of the 1P band (``del_1p``), max|θ| and rotations.

    Parameters
    ----------
    result : rollersim.turbine.result.TurbineResult
        A turbine13 run (θ statistics NaN and 0) or a turbine16 run.
    Omega : float
        The operating rotor speed (rad/s), for the 1P band.
    """
    from rollersim.turbine import fatigue  # noqa: PLC0415

    t = result.t
    dt = float(t[1] - t[0])
    y = -np.asarray(result["IPDefl1"])  # the in-plane edgewise response (rollersim.turbine.channels)
    duration = float(t[-1] - t[0])
    M = np.asarray(result[DEL_CHANNEL])
    f1p = Omega / (2 * math.pi)
    out = {
        "edge_std": band_std(y, dt, *EDGE_BAND_HZ),
        "total_std": float(np.std(y)),
        "max": float(np.max(np.abs(y))),
        "del": fatigue.damage_equivalent_load(M, DEL_M, duration),
        "del_1p": fatigue.damage_equivalent_load(
            band_filtered(M, dt, ONE_P_BAND[0] * f1p, ONE_P_BAND[1] * f1p), DEL_M, duration
        ),
    }
    if "theta1" in result.channels:
        thetas = [np.asarray(result[f"theta{j}"]) for j in (1, 2, 3)]
        out["theta_max"] = float(max(np.max(np.abs(th)) for th in thetas))
        out["rotations"] = float(sum(roller_rotations(th) for th in thetas))
    else:
        out["theta_max"], out["rotations"] = math.nan, 0.0
    return out


def one_p_share(values: dict[str, float]) -> float:
    """DEL of the 1P-band-filtered RootMxc1 over the DEL of RootMxc1 (-): the part no edgewise damper removes."""
    return values["del_1p"] / values["del"] if values["del"] > 0 else math.nan


# ---------------------------------------------------------------------------------------------------- problem
@dataclass(frozen=True)
class CoupledProblem:
    """What a coupled design study fixes: the wind (one seed), the record, the roller's mass and place.

    Attributes
    ----------
    V0, I, seed, turbulence : float, float, int, str
        The turbulent field (`rollersim.turbine.loads.LoadSpec`: IEC 61400-1 by default, or the paper's).
    t, dt, t_settle : float
        Record (s), RK4 step (s) and discarded start-up (s) of every run; the channels at `DT_OUT`.
    mass_ratio, x0 : float
        m/m0 (-) of the ``nrel5mw`` preset's m0, and the damper's radius (m, from the hub centre).
    theta_max : float or None
        The track's half arc (rad): a design whose max|θ| exceeds it is flagged; None: the arc that fits in the
        chord at x0 (`rollersim.blade.plausibility.track_arc`), π when the whole circle fits.
    """

    V0: float = 15.0
    I: float = 0.1  # noqa: E741  (the paper's and the CLI's name of the intensity)
    seed: int = 1
    t: float = 600.0
    dt: float = 0.01
    t_settle: float | None = None
    turbulence: str = "iec"
    mass_ratio: float = 0.02
    x0: float = 45.0
    theta_max: float | None = None

    def __post_init__(self) -> None:
        from rollersim.optimize.problem import check_mass_ratio  # noqa: PLC0415
        from rollersim.turbine.run import T_SETTLE  # noqa: PLC0415

        if self.t_settle is None:
            object.__setattr__(self, "t_settle", T_SETTLE)
        self.spec  # noqa: B018  (LoadSpec checks V0, I, seed, t, dt, t_settle and the turbulence, by name)
        check_mass_ratio(self.mass_ratio)
        params.preset(REDUCED_PRESET, x0=self.x0)  # x0 within the blade
        if self.t < 2 * DT_OUT or self.dt > DT_OUT or abs(round(DT_OUT / self.dt) * self.dt - DT_OUT) > 1e-9 * DT_OUT:
            raise InputError(
                f"t = {self.t:g} s, dt = {self.dt:g} s: a design run needs t >= {2 * DT_OUT:g} s and a dt that "
                f"divides the output interval {DT_OUT:g} s"
            )
        if self.theta_max is not None:
            check_range("theta_max", self.theta_max, 0, math.pi, lo_open=True, unit="rad")

    @property
    def spec(self):
        """The `rollersim.turbine.loads.LoadSpec` of the field and the record (the turbine load's too)."""
        from rollersim.turbine.loads import LoadSpec  # noqa: PLC0415  (CasADi turbine only when asked)

        return LoadSpec(
            V0=self.V0, I=self.I, seed=self.seed, t=self.t, dt=self.dt, t_settle=self.t_settle,
            turbulence=self.turbulence,
        )  # fmt: skip

    def blade(self):
        """The ``nrel5mw`` preset at x0: its ω0 is what ωd/ω0 refers to, its m0 what m/m0 does."""
        return _preset_blade(self.x0)

    def damper(self, freq_ratio: float, mu: float):
        """The roller of design (ωd/ω0, μ): `RollerDamper.from_tuning` on `blade`."""
        return params.RollerDamper.from_tuning(self.blade(), self.mass_ratio, float(freq_ratio), float(mu))

    def arc(self, freq_ratio: float, mu: float) -> float:
        """The half arc (rad) beyond which design (ωd/ω0, μ) is flagged (`theta_max`, else the arc that fits)."""
        if self.theta_max is not None:
            return self.theta_max
        return _fitting_arc(self.x0, self.mass_ratio, float(freq_ratio), float(mu))

    def describe(self) -> dict:
        """The problem as JSON values."""
        return asdict(self) | {"freq_ratio_reference": f"omega0 of the {REDUCED_PRESET} preset"}


def _built(problem: CoupledProblem):
    """The field and the turbine13 and turbine16 runs of `problem`, built once per process (operating point, modes).

    The track's arc only flags designs: problems that differ in it share the runs.
    """
    return _built_once(replace(problem, theta_max=None))


@functools.cache
def _preset_blade(x0: float):
    # The preset's modal analysis takes a while; the ranking asks for the blade of every design many times.
    return params.preset(REDUCED_PRESET, x0=x0)


@functools.cache
def _fitting_arc(x0: float, mass_ratio: float, freq_ratio: float, mu: float) -> float:
    blade = _preset_blade(x0)
    arc = track_arc(blade, params.RollerDamper.from_tuning(blade, mass_ratio, freq_ratio, mu))
    return math.pi if arc is None else arc


@functools.cache
def _built_once(problem: CoupledProblem):
    from rollersim.turbine.coupled import build  # noqa: PLC0415

    source = problem.spec.field()
    return source, build(source), build(source, damper=problem.damper(1.0, 0.03), x0=problem.x0)


def reference_runs(problem: CoupledProblem):
    """The turbine13 and turbine16 runs of `problem` on a wind stream of their own, for one batch.

    The field's stream (`rollersim.turbine.wind_input.FieldWind`) reads the field forward and cannot serve two
    threads: each batch gets its own over the shared field (whose planes are a function of the seed), and the
    runs differ from `_built`'s in that stream only, so they share its compiled loop and static Functions.
    """
    from rollersim.turbine.wind_input import FieldWind  # noqa: PLC0415

    source, c13, c16 = _built(problem)
    wind = FieldWind(source)
    return replace(c13, wind=wind), replace(c16, wind=wind)


def kernel_identity(problem: CoupledProblem) -> dict:
    """What the bits of a design's results depend on besides the problem: the models and the compiled loops."""
    from rollersim.turbine.run import _compiled  # noqa: PLC0415

    out = {}
    for c in _built(problem)[1:]:
        chunk = _compiled(c, "chunk", "compiled")
        out[c.model.name] = {
            "manifest_sha256": c.model.manifest["manifest_sha256"],
            "backend": chunk.backend,
            "library": chunk.library.name if chunk.library is not None else None,
        }
    return out


def run_designs(problem: CoupledProblem, args: tuple, designs: np.ndarray) -> dict:
    """Run one task: designs (n × 2: ωd/ω0, μ) as lanes of one batch; a row of NaN is the run without damper.

    The job of `rollersim.optimize.sweep`'s local and Dask runners (``task(F, args, P)``); args = (threads per
    batch,). Returns the `FIELDS` arrays and the kernel identity (`kernel_identity`).
    """
    from rollersim.turbine.coupled import with_damper  # noqa: PLC0415
    from rollersim.turbine.run import run_lanes  # noqa: PLC0415

    (threads,) = args
    designs = np.atleast_2d(np.asarray(designs, float))
    c13, c16 = reference_runs(problem)
    out = {k: np.full(designs.shape[0], math.nan) for k in FIELDS}
    out["diverged"] = np.zeros(designs.shape[0])
    base = np.all(np.isnan(designs), axis=1)
    rows = np.flatnonzero(~base)
    lanes = [with_damper(c16, problem.damper(*designs[i])) for i in rows]
    batches = [(rows, lanes)] if lanes else []
    if base.any():
        batches.append((np.flatnonzero(base)[:1], [c13]))  # the run without damper (one suffices)
    for idx, batch in batches:
        runs = run_lanes(batch, problem.t, dt=problem.dt, t_settle=problem.t_settle, dt_out=DT_OUT, workers=threads)
        for i, r in zip(idx, runs, strict=True):
            if isinstance(r, Exception):
                out["diverged"][i] = 1.0
                continue
            for k, v in design_objectives(r, c16.op.rotor_speed).items():
                out[k][i] = v
    out["kernel"] = kernel_identity(problem)
    return out


# ------------------------------------------------------------------------------------------------ evaluation
@dataclass
class Evaluations:
    """Every design evaluated so far (ωd/ω0, μ) → its `FIELDS` values, and the run without damper."""

    problem: CoupledProblem
    baseline: dict = field(default_factory=dict)
    values: dict = field(default_factory=dict)

    @staticmethod
    def key(freq_ratio: float, mu: float) -> tuple[float, float]:
        """The dictionary key of a design: rounded to 1e-12, so that a grid point met again is not rerun."""
        return (round(float(freq_ratio), 12), round(float(mu), 12))

    def flagged(self, freq_ratio: float, mu: float) -> str | None:
        """Why design (ωd/ω0, μ) is not ranked (diverged, leaves its track, turns over), or None."""
        v = self.values[self.key(freq_ratio, mu)]
        if v["diverged"]:
            return "diverged"
        if v["rotations"] > 0:
            return f"the roller turns over the top of its track ({v['rotations']:.0f} rotations)"
        arc = self.problem.arc(freq_ratio, mu)
        if v["theta_max"] > arc:
            return f"the roller leaves its track (max|theta| {v['theta_max']:.3f} rad > arc {arc:.3f} rad)"
        return None

    def score(self, objective: str, freq_ratio: float, mu: float) -> float:
        """The objective of a design, +inf when flagged (never ranked)."""
        if self.flagged(freq_ratio, mu) is not None:
            return math.inf
        return float(self.values[self.key(freq_ratio, mu)][objective])


def _task_key(ident: dict, designs: np.ndarray) -> str:
    record = {"identity": ident, "designs": np.asarray(designs, float).tolist()}
    return hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()


def _identity(problem: CoupledProblem, what: dict) -> dict:
    # The track's arc only flags designs, the runs do not depend on it: a store serves every arc.
    described = {k: v for k, v in problem.describe().items() if k != "theta_max"}
    return {"problem": described, "kernel": kernel_identity(problem), "dt_out": DT_OUT, **what}


def _run_jobs(problem, jobs, *, scheduler, workers, threads):
    """(task index, results) of jobs [(i, designs)], on local threads or a Dask cluster (`rollersim.optimize.sweep`)."""
    from rollersim.optimize import sweep as sw  # noqa: PLC0415

    runner = sw._dask_results if scheduler is not None else sw._local_results
    yield from runner(jobs, problem, (threads,), scheduler=scheduler, workers=workers, task=run_designs)


def _check_kernel(res: dict, ident: dict, i: int) -> None:
    from rollersim.optimize.sweep import SchedulerError  # noqa: PLC0415

    if res.pop("kernel") != ident["kernel"]:
        raise SchedulerError(
            f"a worker computed task {i} with another turbine build than this study's; run every worker on the "
            "same rollersim and CPU type"
        )


def coupled_grid(
    problem: CoupledProblem,
    freq_ratio,
    mu,
    store: str | os.PathLike | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    evaluations: Evaluations | None = None,
    baseline: dict | None = None,
):
    """The grid (ωd/ω0 × μ) on turbine16, and the run without damper: every objective, resumable from `store`.

    `evaluations`, when given, receives every design's values and the run without damper (for a search after it).
    `baseline`, when given, is the run without damper's `FIELDS` values, already at hand (`design_objectives` of
    the turbine13 run in the same field, read every `DT_OUT`): that run is then not made again.

    Tasks: the run without damper, then rows of at most `TASK_LANES` designs, each one batch of lanes
    (`rollersim.turbine.run.run_lanes`); each finished task is stored at once (`rollersim.optimize.store.Store`,
    verified by its key when reused), so that a killed grid resumes where it stopped. `scheduler` and `workers`
    as for `rollersim.optimize.sweep.sweep`.

    Returns
    -------
    xarray.Dataset
        dims (freq_ratio, mu): the `FIELDS` and ``flagged`` (1: not ranked); attrs: the run without damper
        (``baseline_*``) and the problem.
    """
    import xarray as xr  # noqa: PLC0415

    from rollersim.optimize.sweep import check_scheduler  # noqa: PLC0415

    fr = np.array(sorted(float(v) for v in freq_ratio))
    mus = np.array(sorted(float(v) for v in mu))
    if fr.size < 1 or mus.size < 1:
        raise InputError("freq_ratio and mu need at least one value each")
    for v in fr:
        check_range("freq_ratio", v, *BOUNDS["freq_ratio"])
    for v in mus:
        check_range("mu", v, *BOUNDS["mu"])
    for v in fr:
        problem.damper(v, mus[0])  # the design's own checks (RollerDamper.from_tuning), before any run
    if scheduler is not None:
        check_scheduler(scheduler)  # the address, then a greeting (or the in-process cluster's inproc://)
    if store is None:
        with tempfile.TemporaryDirectory(prefix="rollersim-coupled-") as tmp:
            return coupled_grid(problem, fr, mus, Path(tmp) / "store", scheduler=scheduler, workers=workers,
                                progress=progress, evaluations=evaluations, baseline=baseline)  # fmt: skip
    ev = evaluations if evaluations is not None else Evaluations(problem)
    designs = np.array([(a, b) for a in fr for b in mus])
    tasks = [np.full((1, 2), math.nan)]
    tasks += [designs[k : k + TASK_LANES] for k in range(0, len(designs), TASK_LANES)]
    ident = _identity(problem, {"grid": {"freq_ratio": fr.tolist(), "mu": mus.tolist()}, "task_lanes": TASK_LANES})
    keys = [_task_key(ident, d) for d in tasks]
    results: dict[int, dict] = {}
    n_workers = workers or os.cpu_count() or 1
    if baseline is not None:
        results[0] = {k: np.array([float(baseline[k])]) for k in FIELDS}
    with (
        Store(Path(store) / "grid", ident, len(tasks), FIELDS) as st,
        Progress("coupled grid", unit="task") if progress else nullcontext() as report,
    ):
        done, _ = st.scan(keys)
        for i in done:
            results.setdefault(i, st.read(i, keys[i])[0])
        if report is not None:
            report(len(results), len(tasks))
        jobs = [(i, tasks[i]) for i in range(len(tasks)) if i not in results]
        for i, res in _run_jobs(problem, jobs, scheduler=scheduler, workers=n_workers, threads=1):
            _check_kernel(res, ident, i)
            st.write(i, res, keys[i])
            results[i] = res
            if report is not None:
                report(len(results), len(tasks))
    ev.baseline = {k: float(results[0][k][0]) for k in FIELDS}
    for i in range(1, len(tasks)):
        for j, (a, b) in enumerate(tasks[i]):
            ev.values[ev.key(a, b)] = {k: float(results[i][k][j]) for k in FIELDS}
    shape = (fr.size, mus.size)
    data = {}
    for k in FIELDS:
        grid = np.array([[ev.values[ev.key(a, b)][k] for b in mus] for a in fr])
        data[k] = (("freq_ratio", "mu"), grid, {"units": UNITS.get(k, "rad" if k == "theta_max" else "")})
    flags = np.array([[ev.flagged(a, b) is not None for b in mus] for a in fr], dtype=np.int8).reshape(shape)
    data["flagged"] = (("freq_ratio", "mu"), flags, {"long_name": "1: diverged, leaves its track or turns over"})
    attrs = {f"baseline_{k}": v for k, v in ev.baseline.items() if k in UNITS}
    attrs |= {f"problem_{k}": v for k, v in problem.describe().items() if v is not None}
    return xr.Dataset(data, coords={"freq_ratio": fr, "mu": mus}, attrs=attrs)


def local_search(
    problem: CoupledProblem,
    objective: str,
    start: tuple[float, float],
    step: tuple[float, float],
    evaluations: Evaluations,
    store: str | os.PathLike,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    batches: int = SEARCH_MAX_BATCHES,
) -> list[dict]:
    """Compass search on (ωd/ω0, μ) from `start` with first steps `step`, minimising `objective`.

    Each iteration evaluates the four neighbours at the current step that are not evaluated yet, as one batch
    of lanes split over the workers; it moves to the best one if that improves the objective, and halves the
    step otherwise, `SEARCH_HALVINGS` times (at most `batches` batches after the start's, at most
    `SEARCH_MAX_BATCHES`; 0 evaluates the start alone). Flagged designs never
    improve. Each batch is stored (``store/search``) under the key of its designs, so that a killed search
    resumes: the search is deterministic, so the batches come again in the same order. Returns the path, one
    dict per iteration.
    """
    check_int("batches", batches, 0, SEARCH_MAX_BATCHES)
    lo = np.array([BOUNDS["freq_ratio"][0], BOUNDS["mu"][0]])
    hi = np.array([BOUNDS["freq_ratio"][1], BOUNDS["mu"][1]])
    x = np.clip(np.array(start, float), lo, hi)
    h = np.array(step, float)
    ident = _identity(problem, {"search": {"objective": objective, "start": x.tolist(), "step": h.tolist()}})
    n_workers = workers or os.cpu_count() or 1
    path = []
    with Store(Path(store) / "search", ident, SEARCH_MAX_BATCHES + 1, FIELDS) as st:

        def evaluate(points: list[np.ndarray], i: int) -> None:
            todo = [p for p in points if evaluations.key(*p) not in evaluations.values]
            if not todo:
                return
            designs = np.array(todo)
            key = _task_key(ident, designs)
            res, _ = st.read(i, key)
            if res is None:
                parts = [d for d in np.array_split(designs, min(n_workers, len(designs))) if len(d)]
                got = dict(
                    _run_jobs(problem, list(enumerate(parts)), scheduler=scheduler, workers=n_workers, threads=1)
                )
                for r in got.values():
                    _check_kernel(r, ident, i)
                res = {f: np.concatenate([got[k][f] for k in range(len(parts))]) for f in FIELDS}
                st.write(i, res, key)
            for j, p in enumerate(designs):
                evaluations.values[evaluations.key(*p)] = {f: float(res[f][j]) for f in FIELDS}

        evaluate([x], 0)
        halvings = 0
        for i in range(1, batches + 1):
            nbrs = [np.clip(x + s * d, lo, hi) for d in (np.array([h[0], 0]), np.array([0, h[1]])) for s in (1, -1)]
            nbrs = [p for p in nbrs if not np.allclose(p, x)]
            evaluate(nbrs, i)
            here = evaluations.score(objective, *x)
            best = min(nbrs, key=lambda p: evaluations.score(objective, *p), default=x)
            better = evaluations.score(objective, *best) < here
            path.append({"freq_ratio": float(x[0]), "mu": float(x[1]), objective: here, "step": h.tolist(),
                         "moved": bool(better)})  # fmt: skip
            if better:
                x = best
            elif halvings < SEARCH_HALVINGS:
                h = h / 2
                halvings += 1
            else:
                break
    return path


# ------------------------------------------------------------------------------------------ reduced optimum
def reduced_optimum(problem: CoupledProblem, progress: bool = False) -> dict:
    """The 2-DOF optimum on the turbine load of the same field and record: the search's start.

    The paper's procedure: the ``nrel5mw`` preset (the turbine's blade) under the aerodynamic part of blade 1's
    edgewise modal load of the turbine13 run in the same field (`rollersim.turbine.loads.turbine_load`, cached),
    optimised by IPOPT (`rollersim.optimize.ipopt.optimize_problem`) at the problem's m/m0 and x0. A consistent
    reduced model (issue 17, point 1) gives another start; pass it to `optimize_coupled` as ``start``.
    """
    from rollersim.optimize import ipopt  # noqa: PLC0415
    from rollersim.optimize.problem import Problem  # noqa: PLC0415
    from rollersim.turbine.loads import turbine_load  # noqa: PLC0415

    t0 = time.perf_counter()
    with Progress("turbine loads") if progress else nullcontext() as report:
        record = turbine_load(problem.spec, part="aero", progress=report)  # the paper's procedure: its f0
    load_s = time.perf_counter() - t0
    opt = ipopt.optimize_problem(Problem(REDUCED_PRESET, record), problem.mass_ratio, problem.x0)
    return {
        "freq_ratio": opt.freq_ratio,
        "mu": opt.mu,
        "eta": opt.eta,
        "model": f"2-DOF, {REDUCED_PRESET} preset, on the turbine load (IPOPT)",
        "wall_s": time.perf_counter() - t0,
        "load_s": load_s,
    }


# -------------------------------------------------------------------------------------------------- optimum
@dataclass
class CoupledOptimum:
    """The result of `optimize_coupled`: the reduced and the coupled optimum side by side, every objective.

    Attributes
    ----------
    objective : str
        The objective ranked (`OBJECTIVES`).
    problem : dict
        The problem (`CoupledProblem.describe`).
    baseline : dict
        Every objective of the turbine without damper (turbine13, same field).
    reduced, coupled : dict
        The designs: ``freq_ratio``, ``mu``, every objective in turbine16, its change against the baseline
        (``change_<objective>``, -), ``flag`` (None or why it is not ranked); reduced also ``eta`` (the 2-DOF
        model's own reduction) and ``model``; coupled ``source`` (grid or search).
    one_p_share : dict
        The 1P share of the root-moment DEL (`one_p_share`) without damper and with the coupled optimum.
    flagged : list of dict
        Every evaluated design that is not ranked, with why.
    evaluated : list of dict
        Every design evaluated (the grid's and the search's), described as `reduced` and `coupled` are.
    grid : xarray.Dataset
        The grid (`coupled_grid`).
    search : list of dict
        The local search's path.
    evaluations : int
        Turbine runs (the grid, the baseline, the search).
    wall_s : float
        Wall time (s); ``reduced_wall_s`` the reduced model's optimisation.
    """

    objective: str
    problem: dict
    baseline: dict
    reduced: dict
    coupled: dict
    one_p_share: dict
    flagged: list
    evaluated: list
    grid: object
    search: list
    evaluations: int
    wall_s: float
    reduced_wall_s: float

    def as_json(self) -> dict:
        """Everything but the grid's arrays, as JSON values (NaN as None)."""

        def clean(v):
            if isinstance(v, float) and not math.isfinite(v):
                return None
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, list):
                return [clean(x) for x in v]
            return v

        return clean({k: getattr(self, k) for k in _JSON_FIELDS})

    def lines(self) -> list[str]:
        """The summary a designer reads: the two optima side by side, every objective with and without damper."""
        out = [
            f"objective: {self.objective} ({OBJECTIVES[self.objective]}); omega_d/omega0 relative to omega0 of the "
            f"{REDUCED_PRESET} preset; m/m0 = {self.problem['mass_ratio']:g}, x0 = {self.problem['x0']:g} m",
            f"{'':34s}{'no damper':>12s}{'reduced optimum':>22s}{'coupled optimum':>22s}",
            f"{'omega_d/omega0, mu':34s}{'':>12s}{_design(self.reduced):>22s}{_design(self.coupled):>22s}",
        ]
        for k in OBJECTIVES:
            row = f"{k + ' (' + UNITS[k] + ')':34s}{self.baseline[k]:12.4g}"
            for d in (self.reduced, self.coupled):
                row += f"{d[k]:12.4g} ({100 * d['change_' + k]:+6.1f} %)"
            out.append(row)
        out.append(
            f"{'max|theta| (rad), rotations':34s}{'':12s}"
            + "".join(f"{d['theta_max']:13.3f}, {d['rotations']:6.0f}  " for d in (self.reduced, self.coupled))
        )
        eta = self.reduced.get("eta")
        if eta is not None:
            out.append(f"the reduced model ({self.reduced['model']}) predicts eta = {100 * eta:.2f} % for its optimum")
        s0, s1 = self.one_p_share["baseline"], self.one_p_share["coupled"]
        out.append(
            f"1P share of the {DEL_CHANNEL} DEL (DEL of the 1P band over the total): {100 * s0:.1f} % without damper, "
            f"{100 * s1:.1f} % with the coupled optimum: the gravity swing no edgewise damper removes"
        )
        pair = (self.reduced, self.coupled)
        out += [f"warning: design {_design(d)} is flagged: {d['flag']}" for d in pair if d["flag"]]
        if self.flagged:
            out.append(f"{len(self.flagged)} evaluated design(s) flagged and not ranked:")
            out += [f"  {_design(f)}: {f['flag']}" for f in self.flagged]
        out.append(
            f"coupled optimum from the {self.coupled['source']}; {self.evaluations} turbine runs in "
            f"{self.wall_s:.1f} s (reduced model's optimisation {self.reduced_wall_s:.1f} s)"
        )
        return out


#: The attributes of a `CoupledOptimum` in its JSON form (the grid's arrays are in its dataset).
_JSON_FIELDS = (
    "objective", "problem", "baseline", "reduced", "coupled", "one_p_share", "flagged", "evaluated", "search",
    "evaluations", "wall_s", "reduced_wall_s",
)  # fmt: skip


def _design(d: dict) -> str:
    return f"{d['freq_ratio']:.4f}, {d['mu']:.4f}"


def _describe_design(ev: Evaluations, freq_ratio: float, mu: float, **extra) -> dict:
    v = ev.values[ev.key(freq_ratio, mu)]
    d = {"freq_ratio": float(freq_ratio), "mu": float(mu), **{k: v[k] for k in FIELDS if k != "diverged"}}
    for k in OBJECTIVES:
        d[f"change_{k}"] = v[k] / ev.baseline[k] - 1
    d["flag"] = ev.flagged(freq_ratio, mu)
    return d | extra


def best_design(ev: Evaluations, objective: str) -> tuple[float, float]:
    """The evaluated design (ωd/ω0, μ) of least `objective` among those not flagged (ties: the smaller values).

    Raises
    ------
    InputError
        Every evaluated design is flagged: none may be ranked.
    """
    best = min(ev.values, key=lambda k: (ev.score(objective, *k), k))
    if not math.isfinite(ev.score(objective, *best)):
        raise InputError(
            "every evaluated design is flagged (diverged, leaves its track or turns over): none to rank; widen "
            "the track's arc (theta_max) or the grid"
        )
    return best


def check_objective(objective: str) -> str:
    """`objective` if it is one of `OBJECTIVES`, else `InputError` naming them."""
    if objective not in OBJECTIVES:
        raise InputError(f"objective = {objective!r}; allowed: {', '.join(OBJECTIVES)}")
    return objective


def optimize_coupled(
    problem: CoupledProblem | None = None,
    *,
    objective: str = DEFAULT_OBJECTIVE,
    freq_ratio=DEFAULT_FREQ_RATIO,
    mu=DEFAULT_MU,
    start: tuple[float, float] | None = None,
    store: str | os.PathLike | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = False,
) -> CoupledOptimum:
    """Optimise the roller directly on turbine16: the grid, then the local search from the reduced optimum.

    Parameters
    ----------
    problem : CoupledProblem, optional
        Field, record, m/m0, x0, track arc (default `CoupledProblem()`: 15 m/s, I = 0.1, seed 1, 600 s).
    objective : str
        The objective ranked (`OBJECTIVES`); all are reported.
    freq_ratio, mu : sequence of float
        The grid's axes (default 9 × 9 over Fig. 7's ranges, ωd/ω0 0.85–1.05, μ 0–0.08).
    start : (float, float), optional
        The search's start (ωd/ω0, μ); default the reduced model's optimum (`reduced_optimum`, the 2-DOF
        optimiser on the turbine load of the same field).
    store : path, optional
        Folder of the resumable stores (``grid``, ``search``); default a temporary one.
    scheduler, workers, progress
        As for `rollersim.optimize.sweep.sweep`.

    Returns
    -------
    CoupledOptimum
    """
    t_start = time.perf_counter()
    problem = problem or CoupledProblem()
    check_objective(objective)
    if workers is not None:
        check_int("workers", workers, 1)
    if start is not None:
        if len(start) != 2:
            raise InputError(f"start = {start!r}; expected (freq_ratio, mu)")
        check_range("start freq_ratio", start[0], *BOUNDS["freq_ratio"])
        check_range("start mu", start[1], *BOUNDS["mu"])
    if store is None:
        with tempfile.TemporaryDirectory(prefix="rollersim-coupled-") as tmp:
            return optimize_coupled(problem, objective=objective, freq_ratio=freq_ratio, mu=mu, start=start,
                                    store=tmp, scheduler=scheduler, workers=workers, progress=progress)  # fmt: skip
    ev = Evaluations(problem)
    ds = coupled_grid(problem, freq_ratio, mu, store, scheduler=scheduler, workers=workers, progress=progress,
                      evaluations=ev)  # fmt: skip
    if start is None:
        reduced = reduced_optimum(problem, progress=progress)
    else:
        reduced = {"freq_ratio": float(start[0]), "mu": float(start[1]), "eta": None, "model": "given start",
                   "wall_s": 0.0}  # fmt: skip
    fr, mus = ds.freq_ratio.values, ds.mu.values
    step = (
        float(np.min(np.diff(fr))) if fr.size > 1 else 0.02,
        float(np.min(np.diff(mus))) if mus.size > 1 else 0.01,
    )
    path = local_search(problem, objective, (reduced["freq_ratio"], reduced["mu"]), step, ev, store,
                        scheduler=scheduler, workers=workers)  # fmt: skip
    x_red = np.clip([reduced["freq_ratio"], reduced["mu"]], [b[0] for b in BOUNDS.values()],
                    [b[1] for b in BOUNDS.values()])  # fmt: skip
    best = best_design(ev, objective)
    grid_keys = {ev.key(a, b) for a in fr for b in mus}
    flagged = [{"freq_ratio": k[0], "mu": k[1], "flag": ev.flagged(*k)} for k in sorted(ev.values) if ev.flagged(*k)]
    reduced_d = _describe_design(ev, *x_red, eta=reduced["eta"], model=reduced["model"])
    coupled_d = _describe_design(ev, *best, source="grid" if best in grid_keys else "search")
    return CoupledOptimum(
        objective=objective,
        problem=problem.describe(),
        baseline={k: ev.baseline[k] for k in (*OBJECTIVES, "del_1p")},
        reduced=reduced_d,
        coupled=coupled_d,
        one_p_share={"baseline": one_p_share(ev.baseline), "coupled": one_p_share(coupled_d)},
        flagged=flagged,
        evaluated=[_describe_design(ev, *k) for k in sorted(ev.values)],
        grid=ds,
        search=path,
        evaluations=len(ev.values) + 1,
        wall_s=time.perf_counter() - t_start,
        reduced_wall_s=reduced["wall_s"],
    )
