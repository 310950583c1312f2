"""The coupled turbine run: `turbine` (``rollersim.turbine(...)``), the compiled time loop `run`.

`turbine` assembles a run (`rollersim.turbine.coupled.build`) and `run` simulates it: the initial state at the
trimmed operating point (`rollersim.turbine.initial`), the time-step check, then the loop of `CHUNK` steps
(`rollersim.turbine.step.chunk_function`), compiled into the cache (hash-keyed,
`rollersim.core.artefacts.compile_library`; CasADi's VM as fallback) and called from Python once per chunk
through ctypes on numpy buffers, as `rollersim.kernel.run` does for the 2-DOF model. The output channels come
from a second compiled Function mapped over the stored samples (`rollersim.turbine.step.observe_function`),
into a `rollersim.turbine.result.TurbineResult`.

Gravity is instantaneous at t = 0 (blade 1 up), so a small 1P transient remains: `t_settle` seconds (default
`T_SETTLE`) are simulated first and not written. The output time axis is the simulation's own clock
(t_settle … t_settle + t), which a wind callable or record sees too.

The run's modules, each importing only those listed before it: `wind_input` (the wind adapters), `coupled`
(operating point, model, `build`), `step` (the CasADi Functions), `initial` (initial state, time-step check),
`result` (`TurbineResult`) and this one. The names this module held before they moved (issue 14) are still
found here for this release, with a `DeprecationWarning` naming their new module (`__getattr__`).
"""

from __future__ import annotations

import concurrent.futures
import functools
import importlib
import math
import threading
import warnings
from collections.abc import Callable, Sequence
from contextlib import nullcontext
from pathlib import Path

import casadi as ca
import numpy as np

from rollersim.core import background
from rollersim.core.artefacts import (
    CFLAGS,
    CFLAGS_ONCE_PER_SAMPLE,
    CFunction,
    cache_dir,
    compile_library,
    load_library,
)
from rollersim.core.validation import InputError, as_written, check_finite, check_memory, check_range
from rollersim.kernel.rk4 import DivergedError
from rollersim.turbine import channels as ch
from rollersim.turbine.airfoils import AeroBlade, nrel5mw_aero
from rollersim.turbine.control import Baseline
from rollersim.turbine.coupled import Coupled, build
from rollersim.turbine.initial import check_time_step, initial_state, structure_key
from rollersim.turbine.result import TurbineResult
from rollersim.turbine.section_loads import load_parameters
from rollersim.turbine.step import CHUNK, chunk_function, observe_function, output_channels
from rollersim.turbine.structure import TurbineStructure, nrel5mw_turbine
from rollersim.turbine.unsteady import AeroOptions
from rollersim.turbine.wind_input import FieldWind, as_wind

#: Start-up time simulated before the record and discarded (s):
#: from the trimmed start the slowest transient left, the tower's side-side mode (ζ ≈ 1 %, no aerodynamic
#: damping), decays by e^(−ζ ω t) ≈ 0.55 in 30 s (ζ = 1 %, ω = 2.0 rad/s); the record starts after that.
T_SETTLE = 30.0
#: The longest start-up the commands take (s): by then that slowest transient has decayed by e^(−ζ ω t) ≈ 6e-6
#: (ζ = 1 %, ω = 2.0 rad/s); a longer one only costs time, without bound for a mistyped value.
T_SETTLE_MAX = 600.0
#: Default time step (s): RK4's accuracy bound |λ| dt ≤ 0.43 (`rollersim.blade.simulate.RK4_ACCURACY`) on the
#: fastest oscillatory mode of the linearised NREL 5 MW turbine (checked at every run by `check_time_step`).
DT_DEFAULT = 0.01
#: Bytes per stored sample and channel: the state buffer, the channel buffer and the Dataset written.
BYTES_PER_SAMPLE_VALUE = 8 * 3
#: The wind speeds the turbine runs at (m/s): cut-in 3 m/s and cut-out 25 m/s of the NREL 5 MW (Jonkman et al.
#: 2009, Table 1-1), the range its baseline controller (`rollersim.turbine.control.Baseline`, DISCON's torque law
#: and pitch schedule) is designed for. Below cut-in the rotor is idling; above cut-out the turbine is shut down.
CUT_IN_WIND_SPEED = 3.0
CUT_OUT_WIND_SPEED = 25.0


def check_wind_speed(name: str, V0: float) -> float:
    """Refuse a mean wind speed `V0` (m/s) outside [cut-in, cut-out]; the message names `name` and the end."""
    check_finite(name, V0)
    V0 = float(V0)
    allowed = f"the allowed range [{CUT_IN_WIND_SPEED:g}, {CUT_OUT_WIND_SPEED:g}] m/s"
    if V0 < CUT_IN_WIND_SPEED:
        raise InputError(
            f"{name} = {as_written(V0)} m/s is outside {allowed}: it is below the NREL 5 MW's cut-in wind speed "
            f"{CUT_IN_WIND_SPEED:g} m/s, where the rotor does not produce power (the baseline controller idles it)"
        )
    if V0 > CUT_OUT_WIND_SPEED:
        raise InputError(
            f"{name} = {as_written(V0)} m/s is outside {allowed}: it is above the NREL 5 MW's cut-out wind speed "
            f"{CUT_OUT_WIND_SPEED:g} m/s, where the turbine is shut down (a run would show rated power it never gives)"
        )
    return V0


#: The names that moved out of this module (issue 14) → their module; `__getattr__` forwards them.
_MOVED = {
    **dict.fromkeys(("WindRecord", "UniformWind", "FieldWind", "as_wind"), "rollersim.turbine.wind_input"),
    **dict.fromkeys(
        ("OperatingPoint", "operating_point", "generator_rate_coefficient", "N_BASIS"), "rollersim.turbine.coupled"
    ),
    **dict.fromkeys(("BLOCK", "_kinematics_function", "_basis_moments"), "rollersim.turbine.step"),
    "linearised_eigenvalues": "rollersim.turbine.initial",
}


def __getattr__(name: str):
    """A name that moved to another module of `rollersim.turbine` (`_MOVED`), with a `DeprecationWarning`."""
    if name in _MOVED:
        warnings.warn(f"{__name__}.{name} moved to {_MOVED[name]}", DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module(_MOVED[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --------------------------------------------------------------------------------------------- compiled calls
class _Compiled:
    """A CasADi Function compiled into the cache and called through ctypes, or run in the VM.

    `build(xdot)` gives the Function with `xdot` standing for the model's ẋ (`chunk_function`): compiled, the
    structure's own library (`_structure_library`) as a `casadi.external`, linked; in the VM (or when that
    library cannot be built) the SX Function itself, `fn`, built only when it is needed: each graph of
    turbine13's loop takes some 2 s to build.
    """

    def __init__(
        self,
        c: Coupled,
        build: Callable[[ca.Function | None], ca.Function],
        backend: str,
        what: str | None = None,
        flags: tuple[str, ...] = CFLAGS,
    ):
        self._build = build
        self.cfn: CFunction | None = None
        self.library = None  # the compiled library's path (its name carries the hash of its source)
        if backend == "compiled":
            structure = _structure_library(c)
            if structure is None:
                self.library, name = compile_library(self.fn, what, flags=flags), self.fn.name()
                self.n_out = self.fn.size1_out(0)
            else:
                sx = c.model.function("xdot_coeffs", c.variant)
                linked = build(ca.external(sx.name(), str(structure)))
                self.library, name = compile_library(linked, what, links=(structure,), flags=flags), linked.name()
                self.n_out = linked.size1_out(0)
            self.cfn = load_library(self.library, name) if self.library is not None else None
        else:
            self.n_out = self.fn.size1_out(0)
        self.backend = "compiled" if self.cfn is not None else "vm"

    @functools.cached_property
    def fn(self) -> ca.Function:
        """The Function in CasADi's VM (the backend "vm", or the fallback when no library could be built)."""
        return self._build(None)


#: structure_key → the Future of its `_Compiled`: a build under way (`prefetch`) is waited for, not repeated.
_COMPILED: dict[tuple, concurrent.futures.Future] = {}
_COMPILED_LOCK = threading.Lock()
_STRUCTURES: dict = {}
_STRUCTURES_LOCK = threading.Lock()


def _structure_library(c: Coupled) -> Path | None:
    """The compiled library of the model's ``{model}_xdot_coeffs`` (its variant), built once per cache folder.

    turbine16's ẋ is 17k lines of straight-line C: compiled inside every loop and output Function it was most
    of their compile time, for each set of aerodynamic switches again. The lock makes the loop and the output
    Function, compiled side by side (`run`), wait for one build instead of making two.
    """
    key = (c.model, c.variant, str(cache_dir()))
    with _STRUCTURES_LOCK:
        if key not in _STRUCTURES:
            xdot = c.model.function("xdot_coeffs", c.variant)
            _STRUCTURES[key] = compile_library(xdot, f"{c.model.name} structure")
        return _STRUCTURES[key]


def _compiled(c: Coupled, what: str, backend: str) -> _Compiled:
    """The compiled loop (``"chunk"``) or output Function (``"observe"``) of `c`, built once per structure.

    Everything that varies between operating points (parameters, mode shapes at the stations) is an input, so
    runs that share the model, the aerodynamic blade, the controller and the kind of wind share one Function
    and one compiled library.
    """
    key = (*structure_key(c), what, backend)
    with _COMPILED_LOCK:
        pending = _COMPILED.get(key)
        if pending is None:
            pending = _COMPILED[key] = concurrent.futures.Future()
            mine = True
        else:
            mine = False
    if not mine:
        return pending.result()
    try:
        if what == "chunk":
            build, flags = functools.partial(chunk_function, c, CHUNK), CFLAGS
        else:

            def build(xdot):
                return observe_function(c, xdot).map(CHUNK, [False, False, False, True, True, True], [False])

            flags = CFLAGS_ONCE_PER_SAMPLE  # evaluated once per stored sample, not per stage
        label = f"{c.model.name} model" + ("" if what == "chunk" else "'s outputs")
        pending.set_result(_Compiled(c, build, backend, label, flags))
    except BaseException as exc:
        with _COMPILED_LOCK:
            del _COMPILED[key]  # a later call tries again
        pending.set_exception(exc)
        raise
    return pending.result()


def prefetch(c: Coupled, backend: str = "compiled") -> None:
    """Start building the compiled loop and outputs of `c` in the background; its run then waits for them.

    For a caller with other work before the run (a linearisation, the wind field): the compiler is a
    subprocess, so its two builds run beside that work instead of after it. Errors surface in the run.
    """
    if backend != "compiled":
        return
    for what in ("chunk", "observe"):  # two threads: the loop and the outputs side by side
        background.pool("compile", 2).submit(_compiled, c, what, backend)


def run(
    c: Coupled,
    t: float,
    *,
    dt: float = DT_DEFAULT,
    t_settle: float = T_SETTLE,
    dt_out: float | None = None,
    backend: str = "compiled",
    progress: Callable[[int, int], None] | None = None,
    allow_coarse_dt: bool = False,
) -> TurbineResult:
    """Simulate the coupled turbine `c` for `t` seconds after `t_settle` seconds of start-up (see `turbine`).

    A batch of one lane of `run_lanes`: the same code, so a run and the same lane in a batch agree bit for bit.
    """
    (out,) = run_lanes(
        [c], t, dt=dt, t_settle=t_settle, dt_out=dt_out, backend=backend, progress=progress,
        allow_coarse_dt=allow_coarse_dt,
    )  # fmt: skip
    if isinstance(out, DivergedError):
        raise out
    return out


def _check_lanes(lanes: Sequence[Coupled]) -> None:
    """Refuse lanes that cannot share one loop: they may differ in p (and the damper it holds) only."""
    if not lanes:
        raise InputError("lanes: a batch needs at least one lane")
    first = lanes[0]
    for j, c in enumerate(lanes[1:], 1):
        same = (c.model, c.variant, c.bem, c.controller, c.op, c.aero_options) == (
            first.model, first.variant, first.bem, first.controller, first.op, first.aero_options,
        )  # fmt: skip
        if not (same and c.wind is first.wind and c.turbine is first.turbine and c.p.shape == first.p.shape):
            raise InputError(
                f"lanes[{j}] differs from lanes[0] in more than its parameters (model, wind, structure, operating "
                "point, controller or aerodynamics): build the lanes with rollersim.turbine.coupled.with_damper"
            )


def run_lanes(
    lanes: Sequence[Coupled],
    t: float,
    *,
    dt: float = DT_DEFAULT,
    t_settle: float = T_SETTLE,
    dt_out: float | None = None,
    backend: str = "compiled",
    progress: Callable[[int, int], None] | None = None,
    allow_coarse_dt: bool = False,
    workers: int = 1,
) -> list[TurbineResult | DivergedError]:
    """Simulate a batch of runs that differ in their parameter vector p only (parameter lanes).

    The lanes share the operating point, the structure, the wind and the compiled loop: the wind is sampled
    once per chunk for all of them, the Functions of the static start are built once, and each chunk of each
    lane is one call of the same compiled chunk (`rollersim.turbine.step.chunk_function`) on its own state
    buffer, the calls of one chunk spread over `workers` threads (ctypes releases the GIL; each thread has its
    own work vectors, `rollersim.core.artefacts.CFunction`). A lane's arithmetic does not depend on the
    batch, its place in it or the threads: it equals `run` of that lane bit for bit.

    Parameters
    ----------
    lanes : sequence of Coupled
        The runs, e.g. ``[with_damper(c, d) for d in dampers]`` (`rollersim.turbine.coupled.with_damper`).
    t, dt, t_settle, dt_out, backend, progress, allow_coarse_dt
        As for `turbine`; dt is checked on every lane.
    workers : int
        Threads per chunk (≥ 1).

    Returns
    -------
    list
        Per lane its `TurbineResult`, or the `DivergedError` of a lane whose state became non-finite (the
        other lanes run on).
    """
    lanes = list(lanes)
    _check_lanes(lanes)
    c = lanes[0]
    check_range("t", t, 0, lo_open=True, unit="s")
    check_range("dt", dt, 0, lo_open=True, unit="s")
    check_range("t_settle", t_settle, 0, unit="s")
    if backend not in ("compiled", "vm"):
        raise InputError(f"backend = {backend!r}; allowed: 'compiled', 'vm'")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"workers = {workers!r}; allowed: an integer >= 1")
    every = 1 if dt_out is None else round(check_range("dt_out", dt_out, dt, unit="s") / dt)
    if dt_out is not None and abs(every * dt - dt_out) > 1e-9 * dt_out:
        raise InputError(f"dt_out = {dt_out:g} s must be a whole multiple of dt = {dt:g} s")
    n_settle = round(t_settle / dt)
    n_rec = round(t / dt)
    if n_rec < 1:
        raise InputError(f"t = {t:g} s is shorter than one time step dt = {dt:g} s")
    n = n_settle + n_rec
    chans = output_channels(c.model)
    n_out = n_rec // every + 1
    n_lanes = len(lanes)
    check_memory(
        f"{n_lanes} x {t:g} s at dt = {dt:g} s ({n_out} samples)",
        n_lanes * (n_out + CHUNK) * (len(chans) + c.nz) * BYTES_PER_SAMPLE_VALUE + (CHUNK + 1) * c.wind.n_data * 16,
        "shorten t or raise dt_out",
    )
    Z0 = [initial_state(cj, dt) for cj in lanes]  # one set of static Functions for all (`fast_static_functions`)
    dt_max = [check_time_step(cj, z0, dt, allow_coarse_dt=allow_coarse_dt) for cj, z0 in zip(lanes, Z0, strict=True)]
    prefetch(c, backend)  # the two C compiles of a cold cache side by side (unless a caller started them)
    chunk, observe = _compiled(c, "chunk", backend), _compiled(c, "observe", backend)
    n_chunks = -(-n // CHUNK)
    keep = np.arange(n_settle, n + 1, every)  # step indices written
    Zk = [np.empty((keep.size, c.nz)) for _ in lanes]
    Zbuf = [np.empty((CHUNK + 1, c.nz)) for _ in lanes]
    P = [np.ascontiguousarray(cj.p) for cj in lanes]
    errors: list[DivergedError | None] = [None] * n_lanes
    for j in range(n_lanes):
        Zbuf[j][0] = Z0[j]
        if keep[0] == 0:
            Zk[j][0] = Z0[j]
    w = 1 if keep[0] == 0 else 0
    dt_arr = np.array([dt])
    # The outputs of the stored samples, block by block while the loop runs on (a second thread: ctypes releases
    # the GIL), on the wind data the loop sampled at their instants (the same values `c.wind.data` gives there).
    L = load_parameters(c.turbine, c.op.rotor_speed)
    Y = [np.empty((keep.size, observe.n_out)) for _ in lanes]
    blk_T, blk_D = np.empty(CHUNK), np.empty((CHUNK, c.wind.n_data))
    blk_start = blk_fill = 0  # the block's first stored sample, and how many it holds
    observing: list[concurrent.futures.Future] = []

    def store_wind(T_rows: np.ndarray, D_rows: np.ndarray) -> None:
        """Add the stored samples' instants and wind data; a full block goes to the outputs' thread."""
        nonlocal blk_fill
        i = 0
        while i < T_rows.size:
            take = min(CHUNK - blk_fill, T_rows.size - i)
            to, fro = slice(blk_fill, blk_fill + take), slice(i, i + take)
            blk_T[to], blk_D[to] = T_rows[fro], D_rows[fro]
            blk_fill, i = blk_fill + take, i + take
            if blk_fill == CHUNK:
                flush()

    def flush() -> None:
        nonlocal blk_start, blk_fill
        m, k = blk_fill, blk_start
        if m == 0:
            return
        T, D = blk_T.copy(), blk_D.copy()
        T[m:], D[m:] = T[m - 1], D[m - 1]  # the mapped observe takes whole blocks: the last sample repeated
        observing.extend(
            obs_pool.submit(_observe_block, observe, Zk[j], Y[j], k, m, T, D, dt_arr, P[j], L)
            for j in range(n_lanes)
            if errors[j] is None
        )
        blk_start, blk_fill = k + m, 0

    def advance(j: int, D: np.ndarray, T: np.ndarray, k0: int) -> None:
        Zb = Zbuf[j]
        if chunk.cfn is not None:
            chunk.cfn([Zb[0], D, T, dt_arr, P[j]], [Zb.ctypes.data + Zb.strides[0]])
        else:
            Zb[1:] = np.asarray(chunk.fn(Zb[0], D.T, T[None, :], dt, P[j])).T
        last = min(CHUNK, n - k0)
        if not np.all(np.isfinite(Zb[last])):
            bad = int(np.argmax(~np.all(np.isfinite(Zb[1 : last + 1]), axis=1))) + 1
            errors[j] = DivergedError((k0 + bad) * dt, _divergence_cause(lanes[j], dt, dt_max[j]))

    if progress is not None:
        progress(0, n_chunks)  # the start: a progress bar times the first chunk too
    with (
        concurrent.futures.ThreadPoolExecutor(min(workers, n_lanes)) if workers > 1 else nullcontext() as lane_pool,
        concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="rollersim-observe") as obs_pool,
    ):
        for k_chunk in range(n_chunks):
            k0 = k_chunk * CHUNK
            tk = (k0 + np.arange(CHUNK + 1)) * dt
            D = np.ascontiguousarray(c.wind.data(np.minimum(tk, n * dt)).T)  # shared by the lanes
            T, D_steps = np.ascontiguousarray(tk[:-1]), D[:-1]  # the steps take the wind at their starts
            active = [j for j in range(n_lanes) if errors[j] is None]
            if lane_pool is None:
                for j in active:
                    advance(j, D_steps, T, k0)
            else:
                list(lane_pool.map(lambda j: advance(j, D_steps, T, k0), active))  # noqa: B023  (used before the next chunk)
            last = min(CHUNK, n - k0)
            sel = keep[(keep > k0) & (keep <= k0 + last)]
            for j in active:
                if errors[j] is None:
                    Zk[j][w : w + sel.size] = Zbuf[j][sel - k0]
                    Zbuf[j][0] = Zbuf[j][last]
            w += sel.size
            # The instants of the samples just stored (with the initial state's, stored before the loop).
            at = np.concatenate([[0], sel]) if k0 == 0 and keep[0] == 0 else sel
            store_wind(tk[at - k0], D[at - k0])
            if progress is not None:
                progress(k_chunk + 1, n_chunks)
        flush()
        for f in observing:
            f.result()
    times = keep * dt
    out: list[TurbineResult | DivergedError] = []
    for j, cj in enumerate(lanes):
        if errors[j] is not None:
            out.append(errors[j])
            continue
        Yj = np.ascontiguousarray(Y[j].T)
        attrs = {
            "model": cj.model.name,
            "variant": cj.variant or "base",
            "backend": chunk.backend,
            "wind": cj.wind.label,
            "V0": cj.op.wind_speed,
            "region": cj.op.region,
            "trim_rotor_speed_rpm": cj.op.rotor_speed * ch.RPM,
            "trim_pitch_deg": math.degrees(cj.op.pitch),
            "trim_generator_torque": cj.op.generator_torque,
            "dt": dt,
            "dt_out": every * dt,
            "t_settle": n_settle * dt,
            "dt_max_accurate": dt_max[j],
            "f0_definition": ch.F0_DEFINITION,
            **cj.aero_options.attrs(),
            **{f"p_{k}": float(v) for k, v in zip(cj.model.param_names, cj.p[: cj.n_model], strict=True)},
            "operating_rotor_speed": cj.op.rotor_speed,
        }
        out.append(
            TurbineResult(
                t=times,
                channels={ch_.name: Yj[i] for i, ch_ in enumerate(chans)},
                units={x.name: x.unit for x in chans},
                descriptions={x.name: x.description for x in chans},
                attrs=attrs,
            )
        )
    return out


def _observe_block(
    observe: _Compiled, Zk, Y, k: int, m: int, T: np.ndarray, D: np.ndarray, dt_arr, p: np.ndarray, L
) -> None:
    """The channels of the stored samples k … k + m − 1 into `Y`, one call of the mapped observe (`CHUNK` wide)."""
    Z = np.empty((CHUNK, Zk.shape[1]))
    Z[:m] = Zk[k : k + m]
    Z[m:] = Zk[k + m - 1]
    if observe.cfn is not None:
        out = np.empty((CHUNK, Y.shape[1]))
        observe.cfn([Z, T, D, dt_arr, p, L], [out])
    else:
        out = np.asarray(observe.fn(Z.T, T[None, :], D.T, float(dt_arr[0]), p, L)).T
    Y[k : k + m] = out[:m]


def apex_height(structure: TurbineStructure) -> float:
    """Height of the rotor apex above the ground (m): tower top + Twr2Shft + overhang sin(tilt) (model signs)."""
    tilt = math.radians(structure.tilt_deg)
    return structure.tower.tower_height + structure.twr2shft + structure.overhang * math.sin(tilt)


def _divergence_cause(c: Coupled, dt: float, dt_max: float) -> str:
    if dt > 0.5 * dt_max:
        return f"dt = {dt:g} s is near the accuracy limit {dt_max:.4g} s of RK4 for this turbine: reduce dt"
    return "the state grew without bound although dt is moderate: check the structure, the damper and the wind"


def turbine(
    wind=15.0,
    t: float = 200.0,
    *,
    dt: float = DT_DEFAULT,
    t_settle: float = T_SETTLE,
    dt_out: float | None = None,
    turbine: TurbineStructure | None = None,
    aero: AeroBlade | None = None,
    controller: Baseline | None = None,
    damper=None,
    x0: float = 45.0,
    friction: str = "sign",
    eps: float | None = None,
    backend: str = "compiled",
    progress: Callable[[int, int], None] | None = None,
    allow_coarse_dt: bool = False,
    aero_options: AeroOptions | None = None,
) -> TurbineResult:
    """Simulate the coupled NREL 5 MW (or a user's) turbine: structure, BEM, baseline control, compiled.

    Parameters
    ----------
    wind : float, callable, WindRecord or turbulence field
        A steady speed V0 (m/s), ``wind(t) -> V`` (uniform, t an array in s), a `WindRecord`, or a
        rotor-plane field (`rollersim.wind.Turbulence`, a TurbSim record) sampled at the moving stations.
    t : float
        Length of the record (s), after `t_settle`.
    dt : float
        RK4 time step (s); refused beyond RK4's accuracy bound on the linearised turbine.
    t_settle : float
        Start-up time simulated first and discarded (s); the record spans [t_settle, t_settle + t].
    dt_out : float, optional
        Output interval (s), a multiple of dt (default dt).
    turbine, aero, controller : optional
        Structure, aerodynamic blade and controller (default: the shipped NREL 5 MW and its baseline).
    damper : rollersim.RollerDamper or rollersim.LinearTMD, optional
        A roller in each blade at `x0` (m from the rotor apex): ``turbine16`` with ``theta1..3``; a linear TMD
        in each blade: ``turbine16_tmd`` with ``z1..3`` and the ``BStC1_B<j>_YQ``/``YQD`` channels.
    friction, eps
        Roller friction sign(θ̇) or tanh(θ̇/ε) (a LinearTMD refuses them).
    backend : {"compiled", "vm"}
        Compiled C from the cache (default; falls back to the VM with a warning) or CasADi's VM.
    progress : callable, optional
        ``progress(done_chunks, n_chunks)``: with 0 done at the start, then after each chunk
        (`rollersim.core.progress.Progress`).
    aero_options : rollersim.turbine.unsteady.AeroOptions, optional
        Induction re-solved with the motion (quasi-steady) or frozen, dynamic inflow, dynamic stall, tower
        influence; default `AeroOptions()`, the reference deck's. Recorded in the attributes (``aero_*``).

    Returns
    -------
    TurbineResult
        Channels named, scaled and defined as OpenFAST's where it has them (`rollersim.turbine.channels`),
        the generalised coordinates and the edgewise modal loads f0_1..3.

    Raises
    ------
    InputError
        V0 outside [`CUT_IN_WIND_SPEED`, `CUT_OUT_WIND_SPEED`], t ≤ 0, dt beyond RK4's bounds, a bad wind or structure.
    DivergedError
        The state became non-finite.
    """
    check_range("t", t, 0, lo_open=True, unit="s")
    check_range("dt", dt, 0, lo_open=True, unit="s")
    check_range("t_settle", t_settle, 0, unit="s")
    wind = as_wind(wind)
    check_wind_speed("V0", wind.mean)  # the speed the operating point is trimmed at
    if isinstance(wind, FieldWind):  # before any computation: the field must hold the rotor and the run
        structure, blade = turbine or nrel5mw_turbine(), aero or nrel5mw_aero()
        wind.check_covers(blade.tip_radius, apex_height(structure), t_settle + t + dt)
    c = build(
        wind,
        turbine=turbine,
        aero=aero,
        controller=controller,
        damper=damper,
        x0=x0,
        friction=friction,
        eps=eps,
        aero_options=aero_options,
    )
    return run(
        c,
        t,
        dt=dt,
        t_settle=t_settle,
        dt_out=dt_out,
        backend=backend,
        progress=progress,
        allow_coarse_dt=allow_coarse_dt,
    )
