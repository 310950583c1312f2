"""Grid sweeps of the damper design (the paper's Fig. 7): η, σ_q, max|θ| and roller rotations per cell.

A sweep is split into tasks of `TASK_CASES` cases in grid order; each task runs on the batched kernel
(`rollersim.kernel.batched`) and its results go to a `rollersim.optimize.store.Store` as soon as it
finishes, so that a killed sweep resumes where it stopped; a stored task is used only when its file
verifies against the key of that task of this sweep (`task_keys`), and computed again otherwise. The
memory and the disk a sweep needs are checked before anything is computed (`check_size`). Tasks run in
a local thread pool (the kernel releases the GIL) or on a Dask distributed cluster
(``scheduler="tcp://HOST:PORT"``). Each case gives the same bits whichever task, lane or worker computes
it, so the result does not depend on how the sweep was split, interrupted or distributed.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import hashlib
import itertools
import json
import logging
import math
import os
import re
import shutil
import socket
import tempfile
import time
import warnings
from collections.abc import Callable, Sequence
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import rollersim.kernel.batched as kmod
from rollersim.blade import params, plausibility
from rollersim.blade.analysis import roller_rotations
from rollersim.core import interrupt
from rollersim.core.artefacts import load_model
from rollersim.core.outputs import human_size, output_file
from rollersim.core.progress import Progress
from rollersim.core.validation import InputError, UserError, check_memory
from rollersim.optimize.problem import Problem, check_mass_ratio
from rollersim.optimize.store import FIELDS, Store

#: Cases per task: 8 blocks of the kernel's 8 lanes (~0.1 s of work at 600 s, dt = 0.01), small enough
#: for a progress bar and for losing little to a kill, large enough that scheduling costs stay < 1 %.
TASK_CASES = 64
#: The scheduler must answer within this time (the issue allows 10 s for the error).
CONNECT_TIMEOUT_S = 5.0
#: A connected scheduler must have a worker within this time (s): workers of a cluster that is starting join
#: in seconds; a scheduler without any would hold the sweep for good.
WORKER_TIMEOUT_S = 30.0
#: A finished task's results (~2 kB) must arrive within this time (s), and closing the client may take this long.
RESULT_TIMEOUT_S = 30.0
CLOSE_TIMEOUT_S = 2.0
#: How often the futures of a Dask sweep are looked at (s); a signal ends the wait at the next look.
POLL_S = 0.05
#: ``tcp://HOST:PORT``: a host name, an IPv4 address or a bracketed IPv6 address, and a port.
_SCHEDULER = re.compile(
    r"tcp://(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]*[A-Za-z0-9])?):(?P<port>[0-9]+)"
)
#: The address of an in-process `distributed.LocalCluster` (``processes=False``), which Python callers may pass.
_INPROC = "inproc://"
DIMS = ("mass_ratio", "x0", "freq_ratio", "mu")
UNITS = {"mass_ratio": "", "x0": "m", "freq_ratio": "", "mu": ""}
DESCRIPTIONS = {
    "mass_ratio": "roller mass over the blade's modal mass, m/m0",
    "x0": "damper position from the hub centre",
    "freq_ratio": "roller frequency over the blade's, omega_d/omega0 (eq. 24)",
    "mu": "rolling-friction coefficient",
}
#: Peak memory of a sweep per case (bytes): the design rows, the parameter matrix and its per-task copies,
#: the results the pool keeps until it closes, the gathered arrays, the dataset, its NetCDF and its figure.
#: Measured: the peak RSS of ``rollersim sweep`` at 1e5, 3e5 and 6e5 cases was 244, 277 and 374 MB, i.e.
#: 170 to 320 B a case over the ~220 MB of the interpreter and its libraries; 512 leaves headroom.
MEMORY_PER_CASE = 512
#: Memory per value of one axis: the tuple of Python floats (pointer + object), its array, and the
#: identity's list and JSON text in `Store` (store.json holds the grid).
MEMORY_PER_AXIS_VALUE = 160
#: Disk of a task file: 33 B per case (4 float64 and a bool) and 2.3 kB of npz headers, key and checksum
#: (measured: 4 374 B for a task of 64 cases, 3 318 B for one of 32), in whole 4-KiB blocks.
STORE_BYTES_PER_CASE = 33
STORE_BYTES_PER_TASK = 2_300
_BLOCK = 4096
#: Headroom over the disk estimate, as `rollersim.core.outputs` allows.
_DISK_MARGIN = 1.2


class SchedulerError(UserError, ConnectionError):
    """The Dask scheduler cannot be reached or lost the sweep; finished tasks are in the store."""


def parse_scheduler(address: str, name: str = "scheduler") -> tuple[str, int]:
    """(host, port) of a Dask scheduler address ``tcp://HOST:PORT``; `InputError` naming `name` otherwise.

    Checked before anything connects: Dask takes a malformed address for a host to look up, and hung or
    printed a traceback on closing.
    """
    form = "the expected form is tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786"
    m = _SCHEDULER.fullmatch(str(address))
    if m is None:
        web = str(address).startswith(("http://", "https://"))
        what = "a web address (a dashboard?), not a Dask scheduler's" if web else "not a Dask scheduler address"
        raise InputError(f"{name} = {address!r} is {what}: {form}")
    port = int(m["port"])
    if not 1 <= port <= 65535:
        raise InputError(f"{name} = {address!r}: the port {port} is outside 1 to 65535 ({form})")
    return m["host"].strip("[]"), port


def parse_values(name: str, text: str) -> tuple[float, ...]:
    """``"a:b:n"`` (n evenly spaced values from a to b), ``"a,b,c"`` or ``"a"``, validated.

    A range needs b > a and n ≥ 2, and few enough points that a sweep over them fits in memory (checked
    before they are made); a list must not repeat values. `name` is the field in messages.
    """
    text = str(text).strip()
    bad = InputError(f"{name} = {text!r} is not START:STOP:N or a comma-separated list of numbers")
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise InputError(f"{name} = {text!r}: a range is START:STOP:N, e.g. 0.85:1.05:41")
        try:
            lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise bad from None
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise InputError(f"{name} = {text!r}: the bounds must be finite")
        if n < 2:
            raise InputError(f"{name} = {text!r} has {n} point(s); a range needs at least 2")
        if not hi > lo:
            raise InputError(f"{name} = {text!r} runs backwards or is empty: STOP must exceed START")
        # A sweep over n points has at least n cases; the values themselves would exhaust the memory first.
        check_memory(
            f"{name} = {text!r} ({n} values, so at least {n} cases)",
            n * (MEMORY_PER_CASE + MEMORY_PER_AXIS_VALUE),
            f"use fewer points for {name}",
        )
        return tuple(float(v) for v in np.linspace(lo, hi, n))
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise bad from None
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"{name} = {text!r}: values must be finite")
    if len(set(values)) != len(values):
        raise InputError(f"{name} = {text!r} repeats a value")
    return values


@dataclass(frozen=True)
class Grid:
    """The sweep's design grid; cases run in C order over (mass_ratio, x0, freq_ratio, mu)."""

    mass_ratio: tuple[float, ...]
    x0: tuple[float, ...]
    freq_ratio: tuple[float, ...]
    mu: tuple[float, ...]

    def __post_init__(self) -> None:
        for name in DIMS:
            values = tuple(float(v) for v in getattr(self, name))
            if not values:
                raise InputError(f"{name} needs at least one value")
            object.__setattr__(self, name, values)
        for v in self.mass_ratio:
            check_mass_ratio(v)
        # Before any per-case array exists (`cases`, the parameter matrix): the product of the axes.
        check_memory(self.describe(), self.memory_bytes(), "use fewer values")

    def describe(self) -> str:
        """The grid's size in one phrase, by option: ``4 --mass-ratio x 1 --x0 x ... (164 cases)``."""
        axes = " x ".join(f"{len(getattr(self, d))} --{d.replace('_', '-')}" for d in DIMS)
        return f"the sweep grid of {axes} values ({self.n_cases} cases)"

    def memory_bytes(self) -> int:
        """Estimated peak memory of a sweep over this grid, record aside (`MEMORY_PER_CASE`)."""
        return self.n_cases * MEMORY_PER_CASE + sum(self.shape) * MEMORY_PER_AXIS_VALUE

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape in `DIMS` order."""
        return tuple(len(getattr(self, d)) for d in DIMS)

    @property
    def n_cases(self) -> int:
        """Number of cases."""
        return math.prod(self.shape)

    def cases(self) -> np.ndarray:
        """(n_cases, 4) design values in `DIMS` order."""
        mesh = np.meshgrid(*(np.array(getattr(self, d)) for d in DIMS), indexing="ij")
        return np.stack([m.ravel() for m in mesh], axis=1)

    def as_dict(self) -> dict[str, list[float]]:
        """The coordinates, for the store's identity."""
        return {d: list(getattr(self, d)) for d in DIMS}


def paper_grid(mass_ratio: Sequence[float] = (0.01, 0.02, 0.03, 0.04), x0: float = 45.0) -> Grid:
    """Fig. 7's grid: ωd/ω0 0.85–1.05 × μ 0–0.08, 41 × 41, for each mass ratio."""
    return Grid(tuple(mass_ratio), (x0,), parse_values("freq_ratio", "0.85:1.05:41"), parse_values("mu", "0:0.08:41"))


def parameter_matrix(problem: Problem, cases: np.ndarray) -> np.ndarray:
    """Model parameters (n_params, n) of design rows (mass_ratio, x0, freq_ratio, mu).

    μ enters no other parameter (`RollerDamper.from_tuning`), so each (m/m0, x0, ωd/ω0) is built and
    validated once and μ set per case (each value validated): 164 builds instead of 6 724 for Fig. 7.
    """
    i_mu = problem.model.param_names.index("mu")
    out = np.empty((len(problem.model.param_names), cases.shape[0]))
    base: dict[tuple[float, float, float], np.ndarray] = {}
    for mu in np.unique(cases[:, 3]):
        problem.vector(cases[0, 2], float(mu), cases[0, 1], cases[0, 0])  # validates μ with the rest
    for j, (mr, x0, fr, mu) in enumerate(cases):
        key = (mr, x0, fr)
        if key not in base:
            base[key] = problem.vector(fr, float(mu), x0, mr)
        out[:, j] = base[key]
        out[i_mu, j] = mu
    return out


def kernel_identity(problem: Problem) -> dict:
    """What determines the bits of a sweep's results besides its inputs: the kernel's source and build."""
    model = problem.model
    kern = kmod.compiled(model, problem.variant)
    if kern is None:
        return {"backend": "vm"}
    text = kern.source.text
    return {
        "backend": "compiled",
        "source_sha256": hashlib.sha256(text.encode()).hexdigest(),
        "isa": list(kmod.isa_flags()),
    }


def run_task(
    model_name: str, variant: str, F: np.ndarray, t0: float, dt: float, P: np.ndarray, x_init: np.ndarray | None = None
) -> dict:
    """Run one task's cases (a Dask or thread-pool job); returns the `FIELDS` arrays and the kernel identity.

    `x_init`: the state every case starts from (`Problem.initial`); default at rest.
    """
    model = load_model(model_name)
    kern = kmod.compiled(model, variant)
    X0 = None if x_init is None else np.repeat(np.asarray(x_init, dtype=float)[:, None], P.shape[1], axis=1)
    if kern is not None:
        r = kern.run(F, t0, dt, P, x0=X0)
        ident = {
            "backend": "compiled",
            "source_sha256": hashlib.sha256(kern.source.text.encode()).hexdigest(),
            "isa": list(kmod.isa_flags()),
        }
    else:
        r = vm_run(model, variant, F, t0, dt, P, x_init)
        ident = {"backend": "vm"}
    out = {k: np.asarray(getattr(r, k)) for k in FIELDS}
    out["kernel"] = ident
    return out


def trajectory_stats(q: np.ndarray, theta: np.ndarray) -> dict[str, float]:
    """The kernel's statistics from a trajectory, in numpy: σ_q, mean q, max|θ|, rotations over the top.

    A rotation is a passage of θ through an odd multiple of π (the top of the track, θ = 0 being the
    bottom): one full turn of the roller relative to the blade (`rollersim.blade.analysis.roller_rotations`).
    """
    return {
        "sigma_q": float(q.std()),
        "mean_q": float(q.mean()),
        "max_abs_theta": float(np.max(np.abs(theta))),
        "rotations": float(roller_rotations(theta)),
    }


def vm_run(
    model, variant: str, F: np.ndarray, t0: float, dt: float, P: np.ndarray, x_init: np.ndarray | None = None
) -> kmod.KernelRun:
    """The kernel's results by CasADi's VM, one case at a time: the fallback when no C compiler works."""
    from rollersim.kernel.run import run_rk4  # noqa: PLC0415

    stats = {k: [] for k in ("sigma_q", "mean_q", "max_abs_theta", "rotations")}
    diverged = []
    start = np.zeros(len(model.state_names)) if x_init is None else np.asarray(x_init, dtype=float)
    for j in range(P.shape[1]):
        try:
            X, _ = run_rk4(model, variant, start, F, t0, dt, P[:, j], backend="vm")
        except FloatingPointError:
            diverged.append(True)
            for v in stats.values():
                v.append(math.nan)
            continue
        diverged.append(False)
        for k, v in trajectory_stats(X[0], X[1]).items():
            stats[k].append(v)
    return kmod.KernelRun(**{k: np.array(v) for k, v in stats.items()}, diverged=np.array(diverged))


def _tasks(n_cases: int) -> list[slice]:
    return [slice(i, min(i + TASK_CASES, n_cases)) for i in range(0, n_cases, TASK_CASES)]


def task_keys(ident: dict, cases: np.ndarray, P: np.ndarray, F: np.ndarray, tasks: list[slice]) -> list[str]:
    """The key of each task: sha256 of everything its results depend on, checked when a store reuses them.

    The sweep's identity but its grid (the model and its manifest hashes, the kernel build, the load's
    hash, t0, dt and length, the blade preset, the friction law and ε), the load's samples as the kernel
    takes them, and the task's own cases: their design values and their model parameters (so that a
    changed preset table is seen too, though its name is the same).
    """
    common = {k: v for k, v in ident.items() if k != "grid"}
    common["f0_sha256"] = hashlib.sha256(np.ascontiguousarray(F, dtype=float).tobytes()).hexdigest()
    base = json.dumps(common, sort_keys=True, default=str)
    keys = []
    for sl in tasks:
        params = np.ascontiguousarray(P[:, sl], dtype=float)
        record = {
            "sweep": base,
            "cases": cases[sl].tolist(),
            "params_sha256": hashlib.sha256(params.tobytes()).hexdigest(),
        }
        keys.append(hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest())
    return keys


def _disk_folder(path: Path) -> Path:
    """The nearest existing folder of `path` (itself or a parent): where its disk is measured."""
    path = Path(os.path.abspath(path))
    while not path.is_dir() and path != path.parent:
        path = path.parent
    return path


def check_size(problem: Problem, grid: Grid, store: str | os.PathLike | None, n_new_tasks: int | None = None) -> None:
    """Refuse (`InputError`, one line) a sweep that would not fit in memory or on the store's disk.

    Parameters
    ----------
    problem : Problem
        Its load's record length enters the memory (each worker thread of CasADi's VM holds a trajectory).
    grid : Grid
        The grid's cases enter both (`Grid.memory_bytes`, `STORE_BYTES_PER_CASE`).
    store : path or None
        The store folder; None: the disk is not checked.
    n_new_tasks : int, optional
        Tasks still to be stored (a resumed sweep needs only those); default: all.
    """
    n_samples = int(problem.load.t.size)
    threads = os.cpu_count() or 1
    # The load, its contiguous copy for the kernel and, on the VM fallback, a trajectory (4 states and
    # the time) per thread: bounded by 8 float64 per sample and thread.
    record_bytes = 8 * n_samples * (2 + 8 * threads)
    what = f"{grid.describe()} on a record of {n_samples} samples"
    check_memory(what, grid.memory_bytes() + record_bytes, "use fewer values")
    if store is None:
        return
    n_new = len(_tasks(grid.n_cases)) if n_new_tasks is None else int(n_new_tasks)
    per_task = STORE_BYTES_PER_TASK + STORE_BYTES_PER_CASE * min(TASK_CASES, grid.n_cases)
    need = n_new * (-(-per_task // _BLOCK) * _BLOCK)
    folder = _disk_folder(Path(store))
    free = shutil.disk_usage(folder).free
    if need * _DISK_MARGIN > free:
        raise InputError(
            f"{what}: its store {store} needs about {human_size(need)} of disk, {folder} has {human_size(free)} free: "
            "use fewer values, or another --store"
        )


def identity(problem: Problem, grid: Grid) -> dict:
    """Everything a sweep's results depend on, for `rollersim.optimize.store.Store`."""
    m = problem.model.manifest
    load = problem.load
    return {
        "model": {
            "name": problem.model.name,
            "derivation_sha256": m["derivation"]["sha256"],
            "artefacts": m["artefacts"],
        },
        "kernel": kernel_identity(problem),
        "load": problem.describe_load() | {"t0": float(load.t[0]), "dt": problem.dt, "n_samples": int(load.t.size)},
        "grid": grid.as_dict(),
        "blade": {"preset": problem.preset, "x0_origin": problem.x0_origin} | problem.describe_model(),
        "friction": {"law": problem.friction, "eps": problem.eps},
        "initial_state": problem.initial(True).tolist(),
        "task_cases": TASK_CASES,
    }


@dataclass
class SweepResult:
    """A sweep's results and how it went.

    Attributes
    ----------
    dataset : xarray.Dataset or None
        The results (None when the sweep was stopped before its last task).
    n_tasks, reused, computed : int
        Tasks of the sweep, found finished in the store, computed by this call.
    wall_s : float
        Wall time of this call (s).
    """

    dataset: object
    n_tasks: int
    reused: int
    computed: int
    wall_s: float


def _check_stability(problem: Problem, grid: Grid) -> None:
    """`rollersim.blade.simulate.check_time_step` (RK4 stability and accuracy) at the grid's corners.

    The eigenvalues of the model at rest grow monotonically with ωd/ω0, m/m0 and (smooth friction) μ,
    so the corners bound every cell; 16 checks instead of one per case.
    """
    from rollersim.blade.simulate import check_time_step  # noqa: PLC0415

    for mr, x0, fr, mu in itertools.product(
        *({min(v), max(v)} for v in (grid.mass_ratio, grid.x0, grid.freq_ratio, grid.mu))
    ):
        try:
            check_time_step(problem.model, problem.vector(fr, mu, x0, mr), problem.dt, problem.variant)
        except InputError as exc:
            raise InputError(
                f"case m/m0 = {mr:g}, x0 = {x0:g} m, omega_d/omega0 = {fr:g}, mu = {mu:g}: {exc}"
            ) from None


def _check_designs(problem: Problem, grid: Grid) -> None:
    """`rollersim.blade.plausibility.check_designs` on every (m/m0, x0, ωd/ω0) of the grid: one warning per field.

    μ enters none of the checks; each design is built as the sweep builds it (`Problem.values`).
    """
    mu = min(grid.mu)
    plausibility.check_designs(
        (
            f"m/m0 = {mr:g}, x0 = {x0:g} m, omega_d/omega0 = {fr:g}",
            problem.blade(x0),
            params.RollerDamper.from_tuning(problem.blade(x0), mr, fr, mu),
        )
        for mr, x0, fr in itertools.product(grid.mass_ratio, grid.x0, grid.freq_ratio)
    )


def sweep(
    problem: Problem,
    grid: Grid,
    store: str | os.PathLike | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    stop_after: int | None = None,
    on_task: Callable[[int], None] | None = None,
) -> SweepResult:
    """Run (or resume) a sweep into `store` and return its results as an `xarray.Dataset`.

    Parameters
    ----------
    problem : Problem
        Blade preset, load and friction law.
    grid : Grid
        The design grid.
    store : path, optional
        The result store (created, or resumed when it holds this same sweep; refused otherwise).
        Default: a temporary one, deleted afterwards (nothing to resume).
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a Dask distributed scheduler (or the ``inproc://`` address of an in-process
        `distributed.LocalCluster`); default: a local thread pool. A malformed address is refused
        (`InputError`) before the computation, a scheduler that does not answer as one with `SchedulerError`
        (`check_scheduler`) within seconds, before any case runs.
    workers : int, optional
        Threads of the local pool (default: the CPU count).
    progress : bool
        Report the progress on stderr (`rollersim.core.progress.Progress`: a bar with ETA on a terminal).
    stop_after : int, optional
        Compute at most this many tasks, then return None (for tests and staged runs).
    on_task : callable, optional
        Called with each task index once its results are stored.

    Returns
    -------
    SweepResult
        Its dataset has dims (mass_ratio, x0, freq_ratio, mu): ``eta`` (eq. 25), ``sigma_q`` (m),
        ``theta_max`` (rad), ``rotations``, ``diverged``; attributes say what it was computed on.
    """
    if store is None:
        with tempfile.TemporaryDirectory(prefix="rollersim-sweep-") as tmp:
            return sweep(
                problem, grid, Path(tmp) / "store", scheduler=scheduler, workers=workers, progress=progress,
                stop_after=stop_after, on_task=on_task,
            )  # fmt: skip
    t_start = time.perf_counter()
    check_size(problem, grid, None)  # the memory, before the first per-case array
    if scheduler is not None and not scheduler.startswith(_INPROC):
        parse_scheduler(scheduler)  # a malformed address before the computation; the scheduler is asked later
    cases = grid.cases()
    _check_designs(problem, grid)
    _check_stability(problem, grid)
    P = parameter_matrix(problem, cases)
    tasks = _tasks(grid.n_cases)
    ident = identity(problem, grid)
    F = np.ascontiguousarray(problem.load.f0)
    keys = task_keys(ident, cases, P, F, tasks)
    computed = 0
    with (
        Store(store, ident, len(tasks)) as st,
        Progress("sweep", unit="case") if progress else nullcontext() as report,
    ):
        done, rejected = st.scan(keys)
        if rejected:
            warnings.warn(_rejected_message(st, rejected), RuntimeWarning, stacklevel=2)
        todo = [i for i in range(len(tasks)) if i not in done]
        check_size(problem, grid, store, len(todo))  # the disk, for the tasks still to be stored
        if stop_after is not None:
            todo = todo[:stop_after]
        n_done = sum(tasks[i].stop - tasks[i].start for i in done)  # cases
        if report is not None:
            report(n_done, grid.n_cases)
        jobs = [(i, np.ascontiguousarray(P[:, tasks[i]])) for i in todo]
        args = (problem.model.name, problem.variant, problem.t0, problem.dt, problem.initial(True))
        runner = _dask_results if scheduler is not None else _local_results
        for i, res in runner(jobs, F, args, scheduler=scheduler, workers=workers):
            if res.pop("kernel") != ident["kernel"]:
                raise SchedulerError(
                    f"a worker computed task {i} with another kernel build than this sweep's "
                    f"({ident['kernel']}); run every worker on the same rollersim and CPU type"
                )
            st.write(i, res, keys[i])
            computed += 1
            n_done += tasks[i].stop - tasks[i].start
            if report is not None:
                report(n_done, grid.n_cases)
            if on_task is not None:
                on_task(i)
        finished = len(done) + computed == len(tasks)
        results = _gather(st, tasks, keys, grid.n_cases) if finished else None
    ds = _dataset(problem, grid, results, ident) if finished else None
    return SweepResult(ds, len(tasks), len(done), computed, time.perf_counter() - t_start)


def _sweep_task(F: np.ndarray, args: tuple, P: np.ndarray) -> dict:
    """`run_task` with the sweep's (model, variant, t0, dt, initial state) in `args`: the runners' default job."""
    name, variant, t0, dt, x_init = args
    return run_task(name, variant, F, t0, dt, P, x_init)


def _local_results(jobs, F, args, *, scheduler=None, workers=None, task=_sweep_task):
    """Run jobs on a thread pool; yield (task, results) as they finish; each job is ``task(F, args, P)``."""
    n = workers or os.cpu_count() or 1
    with concurrent.futures.ThreadPoolExecutor(max_workers=n) as pool:
        futs = {pool.submit(task, F, args, P): i for i, P in jobs}
        pending = set(futs)
        try:
            while pending:
                # In slices, in rollersim's code: a signal ends the wait at once (`rollersim.core.interrupt`).
                done, pending = concurrent.futures.wait(
                    pending, timeout=interrupt.SLICE_S, return_when=concurrent.futures.FIRST_COMPLETED
                )
                interrupt.check()
                for fut in sorted(done, key=futs.get):
                    yield futs[fut], fut.result()
        finally:
            for fut in futs:
                fut.cancel()


def _unreachable(why: str) -> SchedulerError:
    return SchedulerError(
        f"{why}; nothing was computed and the store is unchanged: start the scheduler (see README), check "
        f"--scheduler, or drop it"
    )


def check_scheduler(scheduler: str, name: str = "scheduler", *, in_process: bool = True) -> None:
    """`InputError` (naming `name`) unless `scheduler` is an address; `SchedulerError` unless a scheduler greets.

    A Dask scheduler speaks first: it sends its handshake as soon as it accepts a connection
    (``distributed.comm.core.Listener.on_connection``). Something else on the port (a web server, the
    dashboard) waits for a request instead, and Dask's client then waited for good; this asks for the
    greeting on a plain socket, bounded by `CONNECT_TIMEOUT_S`. With `in_process`, the ``inproc://`` address of
    an in-process cluster is accepted as it is (there is no socket to ask).
    """
    if in_process and scheduler.startswith(_INPROC):
        return
    host, port = parse_scheduler(scheduler, name)

    def greeting() -> bytes:
        end = time.monotonic() + CONNECT_TIMEOUT_S
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S) as sock:
            sock.settimeout(max(end - time.monotonic(), 0.01))
            return sock.recv(1)

    limit = f"{CONNECT_TIMEOUT_S:g} s"
    try:
        first = interrupt.call(greeting, timeout=CONNECT_TIMEOUT_S + 1.0)  # the margin: the socket's own timeout
    except TimeoutError:  # before OSError: socket.timeout is a TimeoutError, itself an OSError
        raise _unreachable(
            f"nothing at {scheduler} greeted as a Dask scheduler does within {limit} (is it one?)"
        ) from None
    except OSError as exc:
        raise _unreachable(f"cannot reach the Dask scheduler at {scheduler} ({exc.strerror or exc})") from None
    if not first:
        raise _unreachable(f"{scheduler} closed the connection without a Dask scheduler's greeting")


def _connect(scheduler: str):
    """A Dask client on `scheduler`, or `SchedulerError` (`check_scheduler`, then the connection) within seconds."""
    from distributed import Client  # noqa: PLC0415  (optional extra, checked by `_dask_results`)

    check_scheduler(scheduler)
    try:
        # In a helper thread: Dask's client waited for good on a peer that answered wrongly.
        return interrupt.call(
            lambda: Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False),
            timeout=CONNECT_TIMEOUT_S + CLOSE_TIMEOUT_S,
        )
    except (OSError, TimeoutError, ValueError) as exc:
        raise _unreachable(
            f"cannot connect to the Dask scheduler at {scheduler} within {CONNECT_TIMEOUT_S:g} s ({exc})"
        ) from None


def _dask_results(jobs, F, args, *, scheduler=None, workers=None, task=_sweep_task):
    """Run jobs on a Dask cluster; yield (task, results) as they finish; each job is ``task(F, args, P)``.

    Every wait is bounded and done in slices in rollersim's code (`rollersim.core.interrupt`): the connection,
    a first worker (`WORKER_TIMEOUT_S`), the load's upload, each result, the close.
    """
    try:
        import distributed  # noqa: PLC0415, F401  (optional extra: rollersim[dask]; its loggers exist from here)
    except ImportError:
        raise UserError("--scheduler needs Dask distributed: pip install 'rollersim[dask]'") from None
    with _quiet_dask():
        yield from _dask_tasks(jobs, F, args, scheduler, task)


@contextlib.contextmanager
def _quiet_dask():
    """Dask's log lines off while rollersim talks to the cluster: it reports a failure itself, in one line.

    A lost scheduler made Dask's client log an error with a traceback before the sweep's one-line message.
    """
    loggers = [logging.getLogger(n) for n in list(logging.root.manager.loggerDict) if n.split(".")[0] == "distributed"]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def _dask_tasks(jobs, F, args, scheduler, task):
    client = _connect(scheduler)
    futs = {}
    try:
        if not jobs:
            return
        try:
            interrupt.call(lambda: client.wait_for_workers(1, timeout=WORKER_TIMEOUT_S), timeout=WORKER_TIMEOUT_S + 1.0)
        except TimeoutError:
            raise _unreachable(
                f"the Dask scheduler at {scheduler} has no worker (waited {WORKER_TIMEOUT_S:g} s)"
            ) from None
        try:
            F_remote = interrupt.call(
                lambda: client.scatter(F, broadcast=True, timeout=RESULT_TIMEOUT_S), timeout=RESULT_TIMEOUT_S + 1.0
            )
            futs = {client.submit(task, F_remote, args, P, pure=False): i for i, P in jobs}
            pending = dict(futs)
            while pending:
                done = [fut for fut in pending if fut.done()]
                if not done:
                    if client.status in ("closing", "closed"):
                        raise ConnectionError("the client lost the scheduler")
                    interrupt.sleep(POLL_S)
                    continue
                for fut in done:
                    yield pending.pop(fut), fut.result(timeout=RESULT_TIMEOUT_S)
        except (OSError, TimeoutError, concurrent.futures.CancelledError) as exc:
            why = " ".join(str(exc).split()) or type(exc).__name__  # Dask's messages span lines
            raise SchedulerError(
                f"the Dask cluster at {scheduler} failed mid-sweep ({why}); the finished tasks are in the store: "
                "run the same command again to resume"
            ) from None
    finally:
        _close(client, list(futs))


def _close(client, futures: list) -> None:
    """Cancel what is left and close the client, bounded; a scheduler that is gone cannot be told."""
    try:
        if futures:
            interrupt.call(lambda: client.cancel(futures), timeout=CLOSE_TIMEOUT_S)
        client.close(timeout=CLOSE_TIMEOUT_S)
    except (OSError, TimeoutError):
        pass  # the sweep's outcome is decided and its finished tasks are stored; this only tidies up


def _rejected_message(st: Store, rejected: list[tuple[Path, str]]) -> str:
    """One line for the task files a store holds but that cannot be used (`Store.scan`)."""
    shown = [f"{p.relative_to(st.path)} {why}" for p, why in rejected[:3]]
    if len(rejected) == 1:
        return f"store {st.path}: {shown[0]}; computing that task again, not using the file"
    more = "; ..." if len(rejected) > 3 else ""
    return (
        f"store {st.path}: {len(rejected)} task files cannot be used and their tasks are computed again: "
        + "; ".join(shown)
        + more
    )


def _gather(st: Store, tasks: list[slice], keys: list[str], n_cases: int) -> dict[str, np.ndarray]:
    out = {k: np.empty(n_cases) for k in FIELDS}
    for i, sl in enumerate(tasks):
        res, why = st.read(i, keys[i])
        if res is None:  # verified when the sweep began or written by it: changed since, under its lock
            raise UserError(f"store {st.path}: {st.task_path(i).name} {why} (changed during the sweep); run again")
        for k in FIELDS:
            out[k][sl] = res[k]
    return out


def _dataset(problem: Problem, grid: Grid, res: dict[str, np.ndarray], ident: dict):
    import xarray as xr  # noqa: PLC0415

    shape = grid.shape
    sigma0 = problem.sigma0
    eta = (sigma0 - res["sigma_q"]) / sigma0  # eq. (25)
    data = {
        "eta": (DIMS, eta.reshape(shape), {"units": "", "long_name": "reduction ratio of sigma_q, eq. (25)"}),
        "sigma_q": (DIMS, res["sigma_q"].reshape(shape), {"units": "m", "long_name": "std of q with the damper"}),
        "theta_max": (DIMS, res["max_abs_theta"].reshape(shape), {"units": "rad", "long_name": "max |theta|"}),
        "rotations": (
            DIMS,
            res["rotations"].reshape(shape),
            {"units": "", "long_name": "full roller rotations (passages over the top of the track)"},
        ),
        "diverged": (DIMS, res["diverged"].reshape(shape).astype(np.int8), {"long_name": "1: non-finite state"}),
    }
    coords = {d: (d, np.array(getattr(grid, d)), {"units": UNITS[d], "long_name": DESCRIPTIONS[d]}) for d in DIMS}
    load = ident["load"]
    attrs = {
        "model": ident["model"]["name"],
        "derivation_sha256": ident["model"]["derivation_sha256"],
        "preset": problem.preset,
        "x0_origin": problem.x0_origin,
        "friction": problem.friction,
        "eps": problem.eps,
        "load_label": load["label"],
        "load_sha256": load["sha256"],
        "load_synthetic": int(load["synthetic"]),
        "dt": problem.dt,
        "t_end": float(problem.load.t[-1] - problem.load.t[0]),
        "sigma_q0": sigma0,
        "backend": ident["kernel"]["backend"],
        **problem.describe_model(),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def grid_optimum(ds, mass_ratio: float, x0: float | None = None) -> dict[str, float]:
    """The grid cell of largest η for one mass ratio (and x0): freq_ratio, mu, eta, theta_max."""
    sub = ds.sel(mass_ratio=mass_ratio)
    sub = sub.isel(x0=0) if x0 is None else sub.sel(x0=x0)
    eta = sub["eta"].values
    i, j = np.unravel_index(np.nanargmax(eta), eta.shape)
    return {
        "freq_ratio": float(sub.freq_ratio[i]),
        "mu": float(sub.mu[j]),
        "eta": float(eta[i, j]),
        "theta_max": float(sub["theta_max"].values[i, j]),
        "i": int(i),
        "j": int(j),
    }


def common_levels(eta_percent, n: int = 21) -> np.ndarray:
    """About `n` round contour levels (%) spanning every finite η of a sweep: one scale for all its panels.

    A sweep whose η is constant (or has no finite value) gets levels around that value, so that contouring works.
    """
    finite = np.asarray(eta_percent, dtype=float)
    finite = finite[np.isfinite(finite)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if hi - lo < 1e-9:
        lo, hi = lo - 0.5, hi + 0.5
    from matplotlib.ticker import MaxNLocator  # noqa: PLC0415  (round levels: the colour bar reads 10, 12, 14 %)

    return MaxNLocator(n - 1).tick_values(lo, hi)


def plot_fig7(ds, path) -> None:
    """Contours of η (%) over (ωd/ω0, μ), one panel per mass ratio and x0, optimum marked (Fig. 7).

    The panels share one colour scale (`common_levels`) and one colour bar; contour lines are labelled.
    """
    fig = fig7_figure(ds)
    with output_file(path, replaceable=True) as staged:
        fig.savefig(staged, dpi=110)


def fig7_figure(ds):
    """The `matplotlib.figure.Figure` of `plot_fig7`."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    panels = [(mr, x0) for mr in ds.mass_ratio.values for x0 in ds.x0.values]
    ncol = min(2, len(panels))
    nrow = -(-len(panels) // ncol)
    fig = Figure(figsize=(5.2 * ncol, 4.2 * nrow), constrained_layout=True)
    FigureCanvasAgg(fig)
    # One colour scale across the panels (one colour bar): the panels compare directly.
    levels = common_levels(100 * ds["eta"].values)
    axes, cs = [], None
    for k, (mr, x0) in enumerate(panels):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        axes.append(ax)
        sub = ds.sel(mass_ratio=mr, x0=x0)
        eta = 100 * sub["eta"].values.T  # rows: mu, columns: freq_ratio
        fr, mu = sub.freq_ratio.values, sub.mu.values
        if len(fr) > 1 and len(mu) > 1:
            cs = ax.contourf(fr, mu, eta, levels=levels, cmap="viridis", extend="both")
            lines = ax.contour(fr, mu, eta, levels=levels[::4], colors="k", linewidths=0.4)
            ax.clabel(lines, fontsize=7, fmt="%.0f %%")
        opt = grid_optimum(ds, float(mr), float(x0))
        ax.plot(opt["freq_ratio"], opt["mu"], "r+", ms=12, mew=2)
        ax.set_title(f"m/m0 = {mr:g}, x0 = {x0:g} m: η max {100 * opt['eta']:.2f} %", fontsize=9)
        ax.set_xlabel("ωd/ω0")
        ax.set_ylabel("μ")
    if cs is not None:
        fig.colorbar(cs, ax=axes, label="η (%)")
    fig.suptitle(f"Reduction ratio η (eq. 25), load: {ds.attrs['load_label']}", fontsize=10)
    return fig
