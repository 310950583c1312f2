"""`design`: a roller damper for a turbine over its wind climate, optimised for the lifetime and verified in turbine16.

The phases (each timed, `DesignResult.phases`):

1. **loads**: the power-production fatigue set (IEC 61400-1 Ed. 3, Table 2, DLC 1.2): turbine13 in the normal
   turbulence model (clause 6.3.1.3) of the climate's turbulence class at the centre of every wind bin from
   cut-in to cut-out (`rollersim.wind.climate.design_bins`), `seeds` seeds per bin, `t` s each, cached by the
   hash of what each depends on (`rollersim.turbine.loads.cached_loads`: a killed design resumes where it
   stopped), on local threads or on a Dask cluster.
2. **reduced model**: every design of the grid (position x0, mass, ωd/ω0 at rated rotor speed, μ) on every
   record, on the 2-DOF blade-roller model at the bin's trimmed rotor speed, driven by the record's aerodynamic
   edgewise load f0aero_1 (`REDUCED_MODEL`). A built roller keeps its track (Re) at every wind speed, so its
   frequency ωd = √(x0 Ω²/Re) (eq. 24) follows the rotor speed: the tuning is set at rated speed and detunes
   below it. The in-plane root moment with the damper is the turbine13 record's RootMxc1 with its edgewise-band
   part passed through the reduced model's transfer function from the undamped to the damped edgewise motion
   (`damper_transfer`: both driven by the same load, q_with = H q_without), plus the roller's weight moment
   (`weight_direction`). The objective is the lifetime Miner sum of that
   moment (m = 10, 20 years, `rollersim.turbine.lifetime`) relative to the blade without the damper, or the
   expected edge-band reduction of q (probability-weighted over the bins); the best admissible cell of the
   grid is refined by Nelder–Mead.
3. **verification**: the chosen roller in turbine16 at every bin (the first `verify_seeds` seeds), against
   turbine13 on the same wind: RootMxc1's DEL and the edge-band std of IPDefl1.
4. **linearisation**: the edgewise modes' aeroelastic damping with and without the damper at three bin centres
   (`LINEARIZED_SPEEDS`; `rollersim.turbine.aeroelastic.linearize`, the shipped NREL 5 MW only), cached.

Admissible designs: buildable (`rollersim.blade.buildability.realise` in the section at x0, and the plausibility
checks of `rollersim.blade.plausibility.design_findings`), within the mass budget, no full rotation of the roller
in any bin and a swing within the track arc the user gives. Inadmissible cells are kept in the landscape and
flagged, never ranked.
"""

from __future__ import annotations

import concurrent.futures
import functools
import hashlib
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from rollersim.blade import params
from rollersim.blade.buildability import FAMILIES, Build, arc_needed, realise
from rollersim.blade.plausibility import design_findings
from rollersim.core.validation import InputError, check_int, check_range
from rollersim.turbine.fatigue import WOEHLER_BLADE
from rollersim.turbine.lifetime import LIFE_YEARS, cycle_sum, lifetime_del, lifetime_sum
from rollersim.turbine.run import CUT_IN_WIND_SPEED, CUT_OUT_WIND_SPEED
from rollersim.wind.climate import Climate, design_bins, iec, ntm_intensity

OBJECTIVES = ("damage", "edge-band")
OBJECTIVE_TEXT = {
    "damage": "lifetime Miner sum of RootMxc1, m = 10, 20 years",
    "edge-band": "expected edge-band reduction",
}
#: The reduced model the design is optimised on, named in every output. The consistent reduced model of issue 17
#: (aerodynamic damping in the loop, asymmetric part of f0) replaces it in `_reduced_runs` when it lands.
REDUCED_MODEL = "2-DOF blade-roller (eqs. 21-22) on f0aero_1, open loop, at the bin's trimmed rotor speed"
#: The edgewise band, in multiples of the blade's first edgewise frequency at rated speed: 0.82-1.37 Hz for the
#: NREL 5 MW's 1.10 Hz, clear of the 3P (0.6 Hz) and of the collective drivetrain mode (1.7 Hz).
EDGE_BAND = (0.75, 1.25)
#: Defaults of the full design and of `quick` (2 bins x 1 seed x 60 s: a CI-sized run of every phase).
FULL = {"bin_width": 2.0, "seeds": 6, "t": 600.0, "freq_ratio": (0.85, 1.15, 7), "mu": (0.0, 0.09, 7), "refine": 12,
        "verify_seeds": 1, "linearize": True}  # fmt: skip
#: `quick` runs turbine13 and the reduced model only: turbine16 and the linearisation each compile their own loop.
QUICK = {"bin_width": 11.0, "seeds": 1, "t": 60.0, "freq_ratio": (0.9, 1.1, 3), "mu": (0.0, 0.06, 3), "refine": 6,
         "verify_seeds": 0, "linearize": False}  # fmt: skip
#: Cases per batched-kernel call: bounds the trajectories held (n + 1 samples x 4 states x 8 bytes each).
_BATCH = 16


def _axis(spec: tuple[float, float, int]) -> tuple[float, ...]:
    lo, hi, n = spec
    return tuple(float(v) for v in np.linspace(lo, hi, n))


@dataclass(frozen=True)
class DesignSpec:
    """What the user asks for (module docstring); `check` validates it before any computation.

    Attributes
    ----------
    deck : str or None
        An OpenFAST .fst deck; None: the shipped NREL 5 MW.
    climate : Climate
        The wind climate (`rollersim.wind.climate`).
    family : {"ball", "cylinder", "flywheel"}
        The roller family.
    x0 : tuple of float
        Positions to consider (m from the hub centre).
    mass_ratio : tuple of float
        Roller masses to consider, m/m0 (-).
    mass_budget : float or None
        Largest roller mass (kg); None: no budget beyond `mass_ratio`.
    objective : {"damage", "edge-band"}
        Lifetime root-moment damage (Miner, m = 10), or the expected edge-band reduction.
    arc : float or None
        Half-angle of the track arc (rad) the roller must stay within; None: the arc it needs is reported.
    bin_width, seeds, t, dt : float, int, float, float
        Wind bins (m/s), seeds per bin, record length and time step (s).
    freq_ratio, mu : tuple of float
        The grid's ωd/ω0 (at rated rotor speed) and μ.
    refine : int
        Nelder-Mead evaluations after the grid (0: the grid's best cell).
    verify_seeds : int
        Seeds per bin of the turbine16 verification.
    linearize : bool
        The aeroelastic damping with and without the damper per bin (shipped NREL 5 MW only).
    """

    deck: str | None = None
    climate: Climate = field(default_factory=lambda: iec("I", "B"))
    family: str = "ball"
    x0: tuple[float, ...] = (45.0,)
    mass_ratio: tuple[float, ...] = (0.02,)
    mass_budget: float | None = None
    objective: str = "damage"
    arc: float | None = None
    bin_width: float = FULL["bin_width"]
    seeds: int = FULL["seeds"]
    t: float = FULL["t"]
    dt: float = 0.01
    freq_ratio: tuple[float, ...] = _axis(FULL["freq_ratio"])
    mu: tuple[float, ...] = _axis(FULL["mu"])
    refine: int = FULL["refine"]
    verify_seeds: int = 1
    linearize: bool = True

    @classmethod
    def quick(cls, **kw) -> DesignSpec:
        """The `QUICK` sizes (2 bins x 1 seed x 60 s, a 3 x 3 grid), the rest as given."""
        sizes = {k: QUICK[k] for k in ("bin_width", "seeds", "t", "refine", "verify_seeds", "linearize")}
        sizes |= {"freq_ratio": _axis(QUICK["freq_ratio"]), "mu": _axis(QUICK["mu"])}
        return cls(**(sizes | kw))


@dataclass
class _Context:
    """What `check` prepared: the turbine, the bins, the blades."""

    spec: DesignSpec
    structure: object
    aero: object
    planform: params.Planform
    edges: np.ndarray
    centres: np.ndarray
    probability: np.ndarray
    masses: dict  # mass_ratio -> kg
    m0: float
    omega0: float  # rated, at x0[0]; the edge band's reference (rad/s)
    blade_structure: object = None
    _blades: dict = field(default_factory=dict)

    @property
    def edge_band(self) -> tuple[float, float]:
        """The edgewise band (Hz): `EDGE_BAND` times the rated edgewise frequency."""
        return (EDGE_BAND[0] * self.omega0 / (2 * math.pi), EDGE_BAND[1] * self.omega0 / (2 * math.pi))

    def blade(self, x0: float, Omega: float) -> params.BladeModal:
        """The 2-DOF blade with the damper at `x0` (m from the hub centre) at rotor speed `Omega` (rad/s)."""
        key = (float(x0), round(float(Omega), 12))
        if key not in self._blades:
            self._blades[key] = params.modal_blade(
                self.blade_structure, self.planform, x0=x0, Omega=Omega, name="design"
            )
        return self._blades[key]


def _deck_planform(aero) -> params.Planform:
    """Chord and thickness at the AeroDyn nodes of a deck: the chord times each airfoil's relative thickness."""
    rel = []
    for k in aero.airfoil_id:
        name = aero.polars[int(k) - 1].name
        if name not in params.RELATIVE_THICKNESS:
            raise InputError(
                f"airfoil {name!r} of the deck: its relative thickness is unknown (known: "
                f"{', '.join(params.RELATIVE_THICKNESS)}), so the roller's fit in the section cannot be checked"
            )
        rel.append(params.RELATIVE_THICKNESS[name])
    chord = np.asarray(aero.chord, float)
    return params.Planform(tuple(aero.r), tuple(chord), tuple(chord * np.array(rel)), source=aero.source)


def check(spec: DesignSpec) -> _Context:
    """Validate `spec` before any computation; one `InputError` naming the field and its allowed range."""
    from rollersim.turbine.airfoils import nrel5mw_aero  # noqa: PLC0415
    from rollersim.turbine.structure import nrel5mw_turbine  # noqa: PLC0415

    if spec.family not in FAMILIES:
        raise InputError(f"--family = {spec.family!r}; allowed: {', '.join(FAMILIES)}")
    if spec.objective not in OBJECTIVES:
        raise InputError(f"--objective = {spec.objective!r}; allowed: {', '.join(OBJECTIVES)}")
    check_int("--seeds", spec.seeds, 1, 1000)
    check_int("--verify-seeds", spec.verify_seeds, 0, spec.seeds, why=" (at most --seeds)")
    check_int("--refine", spec.refine, 0, 1000)
    check_range("--t", spec.t, 10, 3600, unit="s")
    check_range("--dt", spec.dt, 0, 0.05, lo_open=True, unit="s")
    if spec.arc is not None:
        check_range("--arc", spec.arc, 0, math.pi, lo_open=True, unit="rad")
    for v in spec.freq_ratio:
        check_range("--freq-ratio", v, 0.3, 3.0)
    for v in spec.mu:
        check_range("--mu", v, 0, 1)
    for v in spec.mass_ratio:
        check_range("--mass-ratio", v, 0, 0.2, lo_open=True)
    if spec.deck is not None:
        from rollersim.turbine.loads import deck_of  # noqa: PLC0415

        deck = deck_of(spec.deck)
        structure, aero = deck.structure, deck.aero
        planform = _deck_planform(aero)
    else:
        structure, aero = nrel5mw_turbine(), nrel5mw_aero()
        planform = params.nrel5mw_planform()
    blade_s = structure.blade
    for x0 in spec.x0:
        if not blade_s.hub_radius < x0 < blade_s.tip_radius:
            raise InputError(
                f"--x0 = {x0:g} m is outside the blade: allowed ({blade_s.hub_radius:g}, {blade_s.tip_radius:g}) m "
                "from the hub centre"
            )
    edges, centres = design_bins(CUT_IN_WIND_SPEED, CUT_OUT_WIND_SPEED, spec.bin_width)
    probability = spec.climate.bin_probabilities(edges)
    if not probability.sum() > 0:
        raise InputError(f"{spec.climate.label}: no probability between cut-in and cut-out; nothing to design for")
    ctx = _Context(spec, structure, aero, planform, edges, centres, probability, {}, 0.0, 0.0, blade_s)
    rated = ctx.blade(spec.x0[0], params.OMEGA_RATED)
    ctx.m0, ctx.omega0 = rated.m0, rated.omega0
    ctx.masses = {mr: mr * rated.m0 for mr in spec.mass_ratio}
    if spec.mass_budget is not None:
        check_range("--mass-budget", spec.mass_budget, 0, lo_open=True, hi_open=True, unit="kg")
        lightest = min(ctx.masses.values())
        if spec.mass_budget < lightest:
            raise InputError(
                f"--mass-budget = {spec.mass_budget:g} kg is below the lightest design's {lightest:.4g} kg "
                f"(--mass-ratio {min(spec.mass_ratio):g} of m0 = {rated.m0:.4g} kg); allowed [{lightest:.4g}, inf) kg"
            )
        ctx.masses = {k: v for k, v in ctx.masses.items() if v <= spec.mass_budget}
    # The field must hold the rotor and the run (the shipped grid is sized for the NREL 5 MW).
    from rollersim.turbine.run import apex_height  # noqa: PLC0415
    from rollersim.turbine.wind_input import as_wind  # noqa: PLC0415

    first = _load_specs(ctx)[0]
    as_wind(first.field()).check_covers(aero.tip_radius, apex_height(structure), first.t_settle + first.t + first.dt)
    return ctx


# ---------------------------------------------------------------------------------------------------- loads
def _load_specs(ctx: _Context) -> list:
    """The LoadSpec of every (bin, seed), bin-major: NTM intensity of the climate's class at the bin centre."""
    from rollersim.turbine.loads import LoadSpec  # noqa: PLC0415

    s = ctx.spec
    return [
        LoadSpec(V0=float(V), I=ntm_intensity(float(V), s.climate.turb_class), seed=seed, t=s.t, dt=s.dt, deck=s.deck)
        for V in ctx.centres
        for seed in range(1, s.seeds + 1)
    ]


#: The channels of a turbine13 record a design uses.
LOAD_CHANNELS = ("f0aero_1", "RootMxc1", "IPDefl1", "Azimuth")


def record_channels(spec) -> dict:
    """The cached turbine13 record of `spec` (generated first when missing): `LOAD_CHANNELS`, t, rotor speed.

    Runs where the task runs (a Dask worker: its own cache), so that only these arrays travel.
    """
    import xarray as xr  # noqa: PLC0415

    from rollersim.turbine.loads import cached_loads  # noqa: PLC0415

    path = cached_loads(spec)
    with xr.open_dataset(path, engine="scipy", decode_times=False) as ds:
        out = {k: np.array(ds[k].values, float) for k in (*LOAD_CHANNELS, "t")}  # copies: the file closes
        out["Omega"] = float(ds.attrs["trim_rotor_speed_rpm"]) * math.pi / 30
        out["pitch_deg"] = float(ds.attrs["trim_pitch_deg"])
        out["key"] = str(ds.attrs["cache_key"])
    return out


def _run_all(fn: Callable, items: list, *, scheduler: str | None, workers: int | None, progress=None) -> list:
    """`fn` on every item, on local threads or on the Dask cluster at `scheduler`; results in order."""
    from rollersim.core import interrupt  # noqa: PLC0415

    out: list = [None] * len(items)
    done = 0
    if progress is not None:
        progress(0, len(items))
    if scheduler is None:
        with concurrent.futures.ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
            futs = {pool.submit(fn, it): i for i, it in enumerate(items)}
            pending = set(futs)
            try:
                while pending:
                    finished, pending = concurrent.futures.wait(
                        pending, timeout=interrupt.SLICE_S, return_when=concurrent.futures.FIRST_COMPLETED
                    )
                    interrupt.check()
                    for fut in finished:
                        out[futs[fut]] = fut.result()
                        done += 1
                        if progress is not None:
                            progress(done, len(items))
            finally:
                for fut in futs:
                    fut.cancel()
        return out
    from rollersim.optimize import sweep as sw  # noqa: PLC0415

    try:
        import distributed  # noqa: PLC0415, F401
    except ImportError:
        raise InputError("--scheduler needs Dask distributed: pip install 'rollersim[dask]'") from None
    with sw._quiet_dask():
        client = sw._connect(scheduler)
        futs = {}
        try:
            interrupt.call(
                lambda: client.wait_for_workers(1, timeout=sw.WORKER_TIMEOUT_S), timeout=sw.WORKER_TIMEOUT_S + 1.0
            )
            futs = {client.submit(fn, it, pure=False): i for i, it in enumerate(items)}
            pending = dict(futs)
            while pending:
                finished = [f for f in pending if f.done()]
                if not finished:
                    if client.status in ("closing", "closed"):
                        raise ConnectionError("the client lost the scheduler")
                    interrupt.sleep(sw.POLL_S)
                    continue
                for f in finished:
                    out[pending.pop(f)] = f.result(timeout=sw.RESULT_TIMEOUT_S)
                    done += 1
                    if progress is not None:
                        progress(done, len(items))
        except (OSError, TimeoutError, concurrent.futures.CancelledError) as exc:
            why = " ".join(str(exc).split()) or type(exc).__name__
            raise sw.SchedulerError(
                f"the Dask cluster at {scheduler} failed ({why}); the finished loads are cached: run the same "
                "command again to resume"
            ) from None
        finally:
            sw._close(client, list(futs))
    return out


# ---------------------------------------------------------------------------------------------- reduced model
def band_std(x: np.ndarray, dt: float, band: tuple[float, float]) -> float:
    """Standard deviation of `x` (mean removed) within the frequency band (Hz): Parseval over its FFT bins."""
    x = np.asarray(x, float) - np.mean(x)
    X = np.fft.rfft(x)
    f = np.fft.rfftfreq(x.size, dt)
    sel = (f >= band[0]) & (f <= band[1])
    # One-sided spectrum: every bin but DC and Nyquist stands for two (x.size ≥ 3 here).
    return float(np.sqrt(2 * np.sum(np.abs(X[sel]) ** 2)) / x.size)


def weight_direction(root_moment: np.ndarray, azimuth_deg: np.ndarray) -> np.ndarray:
    """The unit 1P function u(t) along which a weight on blade 1 moves RootMxc1: the phase of its 1P part.

    The least-squares fit RootMxc1 ≈ c + a sin ψ + b cos ψ (ψ blade 1's azimuth) is the blade's own weight
    moment, dominant at 1P in the plane of rotation; a point mass m at x0 adds m g (x0 − r_root) u(t) with
    u = (a sin ψ + b cos ψ) / √(a² + b²), the same direction at its own arm.
    """
    psi = np.radians(azimuth_deg)
    A = np.column_stack([np.ones_like(psi), np.sin(psi), np.cos(psi)])
    _, a, b = np.linalg.lstsq(A, np.asarray(root_moment, float), rcond=None)[0]
    return (a * np.sin(psi) + b * np.cos(psi)) / math.hypot(a, b)


#: Welch segment of the transfer-function estimate (s): 0.05 Hz resolution, 30 segments in 600 s (halved for
#: records shorter than 4 segments).
TRANSFER_SEGMENT_S = 20.0


def damper_transfer(q0: np.ndarray, q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """H(f) = S_{q0 q} / S_{q0 q0}: the reduced model's transfer from the undamped to the damped edgewise motion.

    Both respond to the same load f (q0 = G0 f, q = G1 f), so H = G1 / G0 for a linear damper, estimated by
    Welch's cross- and auto-spectra (Hann segments of `TRANSFER_SEGMENT_S`, half overlap).
    """
    from scipy.signal import csd, welch  # noqa: PLC0415

    n = min(round(TRANSFER_SEGMENT_S / dt), q0.size // 4)
    f, Pxx = welch(q0, fs=1 / dt, nperseg=n)
    _, Pxy = csd(q0, q, fs=1 / dt, nperseg=n)
    return f, Pxy / np.where(Pxx > 0, Pxx, np.inf)


def apply_transfer(x: np.ndarray, dt: float, f_H: np.ndarray, H: np.ndarray, band: tuple[float, float]) -> np.ndarray:
    """`x` with its Fourier components within `band` (Hz) multiplied by H (interpolated), the rest unchanged."""
    X = np.fft.rfft(x)
    f = np.fft.rfftfreq(x.size, dt)
    sel = (f >= band[0]) & (f <= band[1])
    X[sel] *= np.interp(f[sel], f_H, H.real) + 1j * np.interp(f[sel], f_H, H.imag)
    return np.fft.irfft(X, x.size)


@dataclass(frozen=True)
class Cell:
    """One design: position, mass, tuning at rated speed, friction, and what realises it."""

    x0: float
    mass_ratio: float
    freq_ratio: float
    mu: float
    build: Build
    findings: tuple[str, ...]

    @property
    def Re(self) -> float:  # noqa: N802  (the paper's symbol)
        """Equivalent pendulum length (m)."""
        return self.build.Re


def _cell(ctx: _Context, x0: float, mass_ratio: float, freq_ratio: float, mu: float) -> Cell:
    """The roller of a grid point: Re = x0 Ω_rated² / ωd² with ωd = (ωd/ω0) ω0 at rated speed (eq. 24)."""
    rated = ctx.blade(x0, params.OMEGA_RATED)
    Re = x0 * params.OMEGA_RATED**2 / (freq_ratio * rated.omega0) ** 2
    m = mass_ratio * rated.m0
    build = realise(ctx.spec.family, m, Re, ctx.planform.chord_at(x0), ctx.planform.thickness_at(x0))
    findings = list(build.problems)
    if Re >= x0:
        findings.append(f"Re = {Re:.3g} m is not inside the blade radius x0 = {x0:g} m")
    elif build.buildable:
        findings += [f.message for f in design_findings(rated, build.damper(mu)) if f.error]
    return Cell(x0, mass_ratio, freq_ratio, mu, build, tuple(findings))


def _reduced_runs(ctx: _Context, records: list[dict], cells: list[Cell]) -> list[list[dict]]:
    """Every cell on every record on the reduced model (`REDUCED_MODEL`): per record, per cell, q and θ statistics.

    The hook where the consistent reduced model of issue 17 enters: it returns, per record and cell, the damped
    edgewise coordinate's change against the undamped blade, the roller's largest swing and its rotations.
    """
    from rollersim.blade.analysis import roller_rotations  # noqa: PLC0415
    from rollersim.core.artefacts import load_model  # noqa: PLC0415
    from rollersim.kernel import batched  # noqa: PLC0415
    from rollersim.kernel.run import run_rk4  # noqa: PLC0415

    model, bare = load_model("blade_roller"), load_model("blade")
    kern = batched.compiled(model, "")
    band = ctx.edge_band
    positions = sorted({c.x0 for c in cells})
    for rec in records:  # the modal analyses first, once per rotor speed (the threads below share them)
        for x0 in positions:
            ctx.blade(x0, rec["Omega"])

    def one(rec: dict) -> list[dict]:
        t, F = rec["t"], rec["f0aero_1"]
        t0, dt = float(t[0]), float(t[1] - t[0])
        rows = []
        for x0 in positions:
            blade = ctx.blade(x0, rec["Omega"])
            vals = params.parameter_values(blade, None, None)
            p0 = np.array([vals[n] for n in bare.param_names])
            q0 = run_rk4(bare, "", np.zeros(len(bare.state_names)), F, t0, dt, p0)[0][0]
            band0 = band_std(q0, dt, band)
            mine = [c for c in cells if c.x0 == x0]
            P = np.array(
                [
                    [params.parameter_values(blade, c.build.damper(c.mu), 1e-3)[n] for n in model.param_names]
                    for c in mine
                ]
            ).T
            for k in range(0, len(mine), _BATCH):
                sl = slice(k, k + _BATCH)
                if kern is not None:
                    traj = kern.run(F, t0, dt, P[:, sl], traj=True).traj
                    qs, ths = traj[:, 0, :].T, traj[:, 1, :].T
                else:
                    runs = [
                        run_rk4(model, "", np.zeros(4), F, t0, dt, P[:, j])[0] for j in range(*sl.indices(P.shape[1]))
                    ]
                    qs, ths = np.array([r[0] for r in runs]), np.array([r[1] for r in runs])
                for q, th in zip(qs, ths, strict=True):
                    finite = bool(np.all(np.isfinite(q)))
                    rows.append(
                        {
                            "H": damper_transfer(q0, q, dt) if finite else None,
                            "band": band_std(q, dt, band) if finite else math.nan,
                            "band0": band0,
                            "theta_max": float(np.max(np.abs(th))) if finite else math.inf,
                            "rotations": float(roller_rotations(th)) if finite else math.inf,
                            # The roller's velocity amplitude √2 σ(θ̇): the describing function of its friction.
                            "theta_dot_amp": math.sqrt(2) * float(np.std(np.diff(th))) / dt if finite else math.nan,
                        }
                    )
        return rows

    # Threads: the kernel and numpy's FFTs release the GIL.
    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        return list(pool.map(one, records))


def _order(cells: list[Cell]) -> list[Cell]:
    """The cells in `_reduced_runs`' order (by x0, then as given)."""
    return [c for x0 in sorted({c.x0 for c in cells}) for c in cells if c.x0 == x0]


@dataclass
class Evaluation:
    """The objectives of one design per wind bin, with and without the damper (reduced model or turbine16)."""

    del_with: np.ndarray  # per bin, kN m (1-Hz DEL over the bin's records)
    del_without: np.ndarray
    band_with: np.ndarray  # per bin, edge-band std (m)
    band_without: np.ndarray
    theta_max: np.ndarray  # per bin (rad)
    theta_dot_amp: np.ndarray  # per bin, √2 σ(θ̇) over its records (rad/s)
    rotations: np.ndarray  # per bin, summed over the records
    damage_with: float  # lifetime Miner sum / K ((kN m)^m)
    damage_without: float

    @property
    def damage_ratio(self) -> float:
        """Lifetime damage with over without the damper."""
        return self.damage_with / self.damage_without

    def edge_band_reduction(self, p: np.ndarray) -> float:
        """Expected edge-band reduction Σ p_b (1 − σ_with/σ_without) / Σ p_b."""
        return float(np.sum(p * (1 - self.band_with / self.band_without)) / np.sum(p))

    def as_dict(self, centres, p) -> dict:
        """Per bin and lifetime, JSON-ready."""
        return {
            "per_bin": [
                {
                    "V": float(V),
                    "probability": float(pb),
                    "DEL_RootMxc1_with_kNm": _num(dw),
                    "DEL_RootMxc1_without_kNm": _num(d0),
                    "edge_band_std_with_m": _num(bw),
                    "edge_band_std_without_m": _num(b0),
                    "theta_max_rad": _num(th),
                    "rotations": _num(ro),
                }
                for V, pb, dw, d0, bw, b0, th, ro in zip(
                    centres,
                    p,
                    self.del_with,
                    self.del_without,
                    self.band_with,
                    self.band_without,
                    self.theta_max,
                    self.rotations,
                    strict=True,
                )
            ],
            "lifetime_damage_with": _num(self.damage_with),
            "lifetime_damage_without": _num(self.damage_without),
            "lifetime_damage_ratio": _num(self.damage_ratio),
            "lifetime_DEL_with_kNm": _num(lifetime_del(self.damage_with, WOEHLER_BLADE)),
            "lifetime_DEL_without_kNm": _num(lifetime_del(self.damage_without, WOEHLER_BLADE)),
            "expected_edge_band_reduction": _num(self.edge_band_reduction(np.asarray(p))),
        }


def _num(v) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def _bin_of(ctx: _Context) -> np.ndarray:
    return np.repeat(np.arange(ctx.centres.size), ctx.spec.seeds)


def evaluate(ctx: _Context, records: list[dict], runs: list[list[dict]], j: int, cell: Cell) -> Evaluation:
    """The objectives of `cell`, the `j`-th of `runs` (`_reduced_runs`), on the records, per bin and over the life.

    RootMxc1 with the damper: the record's, its edgewise band through the damper's transfer (`damper_transfer`),
    plus the roller's weight m g (x0 − r_root) along the blade weight's 1P direction (`weight_direction`), kN m.
    """
    weight = cell.build.m * 9.81 * (cell.x0 - ctx.blade_structure.hub_radius) / 1e3
    band = ctx.edge_band
    nb = ctx.centres.size
    S, S0, T = np.zeros(nb), np.zeros(nb), np.zeros(nb)
    bw, b0, th, ro, amp = (np.zeros(nb) for _ in range(5))
    for rec, rows, b in zip(records, runs, _bin_of(ctx), strict=True):
        row = rows[j]
        dur = float(rec["t"][-1] - rec["t"][0])
        dt = float(rec["t"][1] - rec["t"][0])
        M0 = rec["RootMxc1"]
        S0[b] += cycle_sum(M0, WOEHLER_BLADE)
        T[b] += dur
        if row["H"] is None:
            S[b] = math.inf
        else:
            # The damper's change of the edgewise motion, as root moment (N m → kN m by K in kN m/m).
            M = apply_transfer(M0, dt, *row["H"], band) + weight * rec["weight_unit"]
            S[b] += cycle_sum(M, WOEHLER_BLADE)
        bw[b] += row["band"] ** 2 / ctx.spec.seeds
        b0[b] += row["band0"] ** 2 / ctx.spec.seeds
        th[b] = max(th[b], row["theta_max"])
        ro[b] += row["rotations"]
        amp[b] += row["theta_dot_amp"] ** 2 / ctx.spec.seeds
    return _evaluation(ctx, S, S0, T, np.sqrt(bw), np.sqrt(b0), th, ro, np.sqrt(amp))


def _evaluation(ctx, S, S0, T, bw, b0, th, ro, amp) -> Evaluation:
    p = ctx.probability
    f_eq_T = T  # the 1-Hz DEL of the bin's records: (S / T)^(1/m)
    return Evaluation(
        del_with=(S / f_eq_T) ** (1 / WOEHLER_BLADE),
        del_without=(S0 / f_eq_T) ** (1 / WOEHLER_BLADE),
        band_with=bw,
        band_without=b0,
        theta_max=th,
        rotations=ro,
        theta_dot_amp=amp,
        damage_with=lifetime_sum(S, T, p) if np.all(np.isfinite(S)) else math.inf,
        damage_without=lifetime_sum(S0, T, p),
    )


def _admissible(ctx: _Context, cell: Cell, ev: Evaluation) -> list[str]:
    """Why a design is not admissible (empty: it is): unbuildable, rotations, a swing beyond the given arc."""
    why = list(cell.findings)
    turning = [f"{V:g} m/s" for V, r in zip(ctx.centres, ev.rotations, strict=True) if r > 0]
    if turning:
        why.append(f"the roller performs full rotations at {', '.join(turning)}")
    swing = float(np.max(ev.theta_max))
    if ctx.spec.arc is not None and swing > ctx.spec.arc:
        why.append(f"its swing ±{swing:.3g} rad exceeds the track arc --arc = ±{ctx.spec.arc:g} rad")
    if cell.build.buildable and swing < math.pi and swing > cell.build.arc_fits:
        why.append(
            f"its swing ±{swing:.3g} rad needs more track than fits in the chord (±{cell.build.arc_fits:.3g} rad)"
        )
    return why


def _score(ctx: _Context, ev: Evaluation) -> float:
    """The objective to minimise: lifetime damage ratio, or 1 − expected edge-band reduction."""
    if ctx.spec.objective == "damage":
        return ev.damage_ratio
    return 1.0 - ev.edge_band_reduction(ctx.probability)


# ---------------------------------------------------------------------------------------------- verification
def _verify_one(item) -> dict:
    """turbine16 with the roller on one record's wind: RootMxc1 cycle sum, edge-band std of IPDefl1, θ1 (cached)."""
    from rollersim.blade.analysis import roller_rotations  # noqa: PLC0415
    from rollersim.core.artefacts import cache_dir  # noqa: PLC0415
    from rollersim.core.outputs import atomic_write_text  # noqa: PLC0415
    from rollersim.turbine.loads import deck_of  # noqa: PLC0415
    from rollersim.turbine.run import turbine  # noqa: PLC0415

    spec, damper, x0, band, key = item
    path = cache_dir() / "design" / f"verify-{key}.json"
    if path.is_file():
        try:
            got = json.loads(path.read_text())
            if got.get("key") == key:
                return got
        except (OSError, ValueError):
            pass  # recomputed below and rewritten
    deck = {} if spec.deck is None else {"turbine": deck_of(spec.deck).structure, "aero": deck_of(spec.deck).aero}
    r = turbine(spec.field(), spec.t, dt=spec.dt, t_settle=spec.t_settle, damper=damper, x0=x0, **deck)
    th = np.asarray(r["theta1"], float)
    got = {
        "key": key,
        "S": cycle_sum(np.asarray(r["RootMxc1"], float), WOEHLER_BLADE),
        "T": float(r.t[-1] - r.t[0]),
        "band": band_std(np.asarray(r["IPDefl1"], float), spec.dt, band),
        "theta_max": float(np.max(np.abs(th))),
        "rotations": float(roller_rotations(th)),
    }
    atomic_write_text(path, json.dumps(got))
    return got


def _verify(ctx: _Context, specs: list, records: list[dict], cell: Cell, *, scheduler, workers, progress) -> Evaluation:
    """The chosen roller in turbine16 at every bin, on the first `verify_seeds` seeds, against turbine13."""
    s = ctx.spec
    damper = cell.build.damper(cell.mu)
    band = ctx.edge_band
    chosen = [i for i, sp in enumerate(specs) if sp.seed <= s.verify_seeds]
    items = []
    for i in chosen:
        ident = {"load": records[i]["key"], "damper": asdict(damper), "x0": cell.x0, "band": band, "v": 1}
        key = hashlib.sha256(json.dumps(ident, sort_keys=True, default=str).encode()).hexdigest()
        items.append((specs[i], damper, cell.x0, band, key))
    got = _run_all(_verify_one, items, scheduler=scheduler, workers=workers, progress=progress)
    nb = ctx.centres.size
    S, S0, T = np.zeros(nb), np.zeros(nb), np.zeros(nb)
    bw, b0, th, ro = (np.zeros(nb) for _ in range(4))
    for i, g in zip(chosen, got, strict=True):
        b = int(_bin_of(ctx)[i])
        rec = records[i]
        S[b] += g["S"]
        S0[b] += cycle_sum(rec["RootMxc1"], WOEHLER_BLADE)
        T[b] += g["T"]
        bw[b] += g["band"] ** 2 / s.verify_seeds
        b0[b] += band_std(rec["IPDefl1"], s.dt, band) ** 2 / s.verify_seeds
        th[b] = max(th[b], g["theta_max"])
        ro[b] += g["rotations"]
    return _evaluation(ctx, S, S0, T, np.sqrt(bw), np.sqrt(b0), th, ro, np.full(nb, math.nan))


#: Wind speeds (m/s) whose nearest bin centres are linearised: below rated, above it, and high in region 3. One
#: linearisation of the coupled turbine takes 1-2 min on a shared 2-core machine, so not every bin is.
LINEARIZED_SPEEDS = (8.0, 14.0, 20.0)


def _linearization_key(V: float, damper, x0: float, friction_rate: float | None) -> str:
    """sha256 of a linearisation's inputs: V, the damper, x0, the turbine models' seals and the turbine room's code."""
    from pathlib import Path  # noqa: PLC0415

    from rollersim.core.artefacts import load_model  # noqa: PLC0415

    h = hashlib.sha256()
    ident = {"V": V, "damper": None if damper is None else asdict(damper), "x0": x0, "rate": friction_rate, "v": 2}
    ident |= {m: load_model(m).manifest["manifest_sha256"] for m in ("turbine13", "turbine16")}
    h.update(json.dumps(ident, sort_keys=True, default=str).encode())
    pkg = Path(__file__).resolve().parents[1]
    for f in sorted((pkg / "turbine").glob("*.py")) + sorted((pkg / "data").glob("*.csv")):
        h.update(f.read_bytes())
    return h.hexdigest()


def _edge_modes(V: float, damper, x0: float, friction_rate: float | None = None) -> dict:
    """The edgewise modes of the linearised turbine at V (Hz, rotating-frame damping ratio), cached by their key."""
    from rollersim.core.artefacts import cache_dir  # noqa: PLC0415
    from rollersim.core.outputs import atomic_write_text  # noqa: PLC0415
    from rollersim.turbine.aeroelastic import linearize  # noqa: PLC0415

    key = _linearization_key(V, damper, x0, friction_rate)
    path = cache_dir() / "design" / f"lin-{key}.json"
    try:
        got = json.loads(path.read_text())
        if got.get("key") == key:
            return got["modes"]
    except (OSError, ValueError):
        pass  # computed below
    modes = {}
    for m in linearize(V, damper=damper, x0=x0, friction_rate=friction_rate).modes:
        if m.label.startswith("edge") and m.label not in modes:
            modes[m.label] = {"hz": m.damped_hz, "rotating_damping_ratio": m.rotating_damping_ratio}
    atomic_write_text(path, json.dumps({"key": key, "modes": modes}))
    return modes


def _linearized(ctx: _Context, cell: Cell, ev: Evaluation) -> list[dict]:
    """The edgewise modes' damping with and without the damper at the bins nearest `LINEARIZED_SPEEDS`.

    The roller's Coulomb friction enters as its describing function at the roller's velocity amplitude in that
    bin on the reduced model (`ev.theta_dot_amp`); without it the linearised roller would slide freely.
    """
    damper = cell.build.damper(cell.mu)
    speeds = sorted({float(ctx.centres[np.argmin(np.abs(ctx.centres - v))]) for v in LINEARIZED_SPEEDS})
    rows = []
    for V in speeds:
        row = {"V": V}
        for tag, d in (("without", None), ("with", damper)):
            rate = None if d is None else float(ev.theta_dot_amp[int(np.argmin(np.abs(ctx.centres - V)))])
            rate = rate if rate is not None and math.isfinite(rate) and rate > 0 else None
            row |= {f"{label}_{tag}": v for label, v in _edge_modes(V, d, cell.x0, rate).items()}
            if d is not None:
                row["friction_rate_rad_s"] = rate
        rows.append(row)
    return rows


# -------------------------------------------------------------------------------------------------- design
@dataclass
class DesignResult:
    """What `design` found (module docstring); `write` puts it into an output set."""

    spec: DesignSpec
    ctx: _Context
    cells: list
    landscape: np.ndarray  # objective per cell
    admissible: list  # per cell: list of reasons (empty: admissible)
    best: Cell
    reduced: Evaluation
    reduced_without_refine: float
    verified: Evaluation | None
    linearized: list
    records: list
    phases: dict
    notes: list

    def summary(self) -> dict:
        """design.json's content."""
        c, s, ctx = self.best, self.spec, self.ctx
        reasons = _admissible(ctx, c, self.reduced)
        swing = float(np.max(self.reduced.theta_max))
        if self.verified is not None:
            swing = max(swing, float(np.max(self.verified.theta_max)))
        return {
            "turbine": s.deck or "NREL 5 MW (shipped)",
            "climate": s.climate.attrs(),
            "bins": {
                "edges_m_s": ctx.edges.tolist(),
                "centres_m_s": ctx.centres.tolist(),
                "probability": ctx.probability.tolist(),
                "seeds": s.seeds,
                "record_s": s.t,
                "dt_s": s.dt,
                "load_case": "IEC 61400-1 Ed. 3 DLC 1.2 style: NTM at each bin centre",
            },
            "objective": s.objective,
            "reduced_model": REDUCED_MODEL,
            "tuning_reference": "freq_ratio is omega_d/omega0 at rated rotor speed 12.1 rpm; the track (Re) is "
            "fixed, so omega_d follows the rotor speed at the other bins",
            "design": {
                "family": s.family,
                "x0_m": c.x0,
                "mass_ratio": c.mass_ratio,
                "m_kg": c.build.m,
                "freq_ratio_rated": c.freq_ratio,
                "mu_required": c.mu,
                "r_m": c.build.r,
                "R_m": c.build.R,
                "Re_m": c.Re,
                "me_kg": c.build.me,
                "R0_m": c.build.R0,
                "alpha": c.build.alpha,
                "length_m": c.build.length,
                "chord_at_x0_m": c.build.chord,
                "thickness_at_x0_m": c.build.thickness,
                "arc_fits_rad": c.build.arc_fits,
                "arc_needed_rad": arc_needed(swing),
                "arc_given_rad": s.arc,
                "admissible": not reasons,
                "not_admissible_because": reasons,
            },
            "reduced_model_objectives": self.reduced.as_dict(ctx.centres, ctx.probability),
            "turbine16_objectives": None
            if self.verified is None
            else self.verified.as_dict(ctx.centres, ctx.probability),
            "verify_seeds": s.verify_seeds,
            "aeroelastic_edge_damping": self.linearized,
            "fatigue": {"channel": "RootMxc1", "m": WOEHLER_BLADE, "life_years": LIFE_YEARS, "rainflow": "ASTM E1049"},
            "phases_s": self.phases,
            "notes": self.notes,
        }


def design(
    spec: DesignSpec,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = False,
    ctx: _Context | None = None,
) -> DesignResult:
    """Design a roller for `spec` (module docstring): loads, reduced-model optimum, turbine16 check, linearisation."""
    from scipy.optimize import minimize  # noqa: PLC0415

    from rollersim.core.progress import Progress  # noqa: PLC0415

    ctx = ctx or check(spec)
    phases: dict[str, float] = {}
    notes: list[str] = []
    t0 = time.perf_counter()
    specs = _load_specs(ctx)
    bar = Progress("design loads (turbine13)", unit="run") if progress else None
    try:
        records = _run_all(record_channels, specs, scheduler=scheduler, workers=workers, progress=bar)
    finally:
        if bar is not None:
            bar.close()
    phases["loads"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    for r in records:
        r["weight_unit"] = weight_direction(r["RootMxc1"], r["Azimuth"])
    cells = [
        _cell(ctx, x0, mr, fr, mu)
        for x0 in sorted(spec.x0)
        for mr in sorted(ctx.masses)
        for fr in spec.freq_ratio
        for mu in spec.mu
    ]
    cells = _order(cells)
    runs = _reduced_runs(ctx, records, cells)
    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        evals = list(pool.map(lambda jc: evaluate(ctx, records, runs, *jc), enumerate(cells)))
    landscape = np.array([_score(ctx, ev) for ev in evals])
    admissible = [_admissible(ctx, c, ev) for c, ev in zip(cells, evals, strict=True)]
    ok = [j for j in range(len(cells)) if not admissible[j] and math.isfinite(landscape[j])]
    if not ok:
        notes.append("no design of the grid is admissible: the best cell is reported with its reasons")
        ok = [j for j in range(len(cells)) if math.isfinite(landscape[j])] or [0]
    j_best = min(ok, key=lambda j: landscape[j])
    best, best_ev, grid_score = cells[j_best], evals[j_best], float(landscape[j_best])

    if spec.refine > 0 and not admissible[j_best]:
        fr_span = (min(spec.freq_ratio), max(spec.freq_ratio))
        mu_span = (min(spec.mu), max(spec.mu))

        @functools.cache
        def trial(fr: float, mu: float):
            c = _cell(ctx, best.x0, best.mass_ratio, fr, mu)
            ev = evaluate(ctx, records, _reduced_runs(ctx, records, [c]), 0, c)
            return c, ev

        def objective(v):
            fr, mu = float(np.clip(v[0], *fr_span)), float(np.clip(v[1], *mu_span))
            c, ev = trial(round(fr, 6), round(mu, 6))
            return _score(ctx, ev) if not _admissible(ctx, c, ev) else math.inf

        step = [
            (fr_span[1] - fr_span[0]) / max(len(spec.freq_ratio) - 1, 1) / 2,
            max((mu_span[1] - mu_span[0]) / max(len(spec.mu) - 1, 1) / 2, 0.005),
        ]
        x_start = np.array([best.freq_ratio, best.mu])
        simplex = x_start + np.array([[0.0, 0.0], [step[0], 0.0], [0.0, step[1]]])
        res = minimize(
            objective,
            x_start,
            method="Nelder-Mead",
            options={"maxfev": spec.refine, "initial_simplex": simplex, "xatol": 1e-3, "fatol": 1e-4},
        )
        if math.isfinite(res.fun) and res.fun < grid_score:
            fr, mu = float(np.clip(res.x[0], *fr_span)), float(np.clip(res.x[1], *mu_span))
            best, best_ev = trial(round(fr, 6), round(mu, 6))
    phases["reduced model"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    verified = None
    if spec.verify_seeds > 0:
        bar = Progress("design verification (turbine16)", unit="run") if progress else None
        try:
            verified = _verify(ctx, specs, records, best, scheduler=scheduler, workers=workers, progress=bar)
        finally:
            if bar is not None:
                bar.close()
    phases["verification"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    linearized = []
    if spec.linearize and spec.deck is None:
        linearized = _linearized(ctx, best, best_ev)
    elif spec.linearize:
        notes.append("the aeroelastic linearisation takes the shipped NREL 5 MW only: not run for a user's deck")
    phases["linearisation"] = time.perf_counter() - t0
    return DesignResult(
        spec,
        ctx,
        cells,
        landscape,
        admissible,
        best,
        best_ev,
        grid_score,
        verified,
        linearized,
        records,
        phases,
        notes,
    )


# --------------------------------------------------------------------------------------------------- output
def write(result: DesignResult, outputs) -> list[str]:
    """design.json, report.md, the figures, loads.nc and landscape.nc into the open `OutputSet` `outputs`."""
    t0 = time.perf_counter()
    summary = result.summary()
    figures = _figures(result, outputs)
    _stores(result, outputs)
    text = report_markdown(result, summary, figures)
    result.phases["report"] = time.perf_counter() - t0
    summary["phases_s"] = result.phases
    outputs.path("design.json").write_text(json.dumps(summary, indent=1, allow_nan=False) + "\n")
    outputs.path("report.md").write_text(text)
    return ["design.json", "report.md", *figures, "loads.nc", "landscape.nc"]


def _stores(result: DesignResult, outputs) -> None:
    """loads.nc (the records' channels the design used, per bin and seed) and landscape.nc (the grid)."""
    import xarray as xr  # noqa: PLC0415

    ctx, s = result.ctx, result.spec
    n = min(r["t"].size for r in result.records)
    V = np.repeat(ctx.centres, s.seeds)
    seeds = np.tile(np.arange(1, s.seeds + 1), ctx.centres.size)
    data = {k: (("record", "t"), np.array([r[k][:n] for r in result.records])) for k in LOAD_CHANNELS}
    ds = xr.Dataset(
        data
        | {
            "V": ("record", V),
            "seed": ("record", seeds),
            "Omega": ("record", [r["Omega"] for r in result.records]),
        },
        coords={"t": result.records[0]["t"][:n]},
        attrs={"cache_keys": " ".join(r["key"] for r in result.records)},
    )
    ds.to_netcdf(outputs.path("loads.nc"), engine="scipy")
    cells = result.cells
    lds = xr.Dataset(
        {
            "objective": ("cell", result.landscape),
            "x0": ("cell", [c.x0 for c in cells]),
            "mass_ratio": ("cell", [c.mass_ratio for c in cells]),
            "freq_ratio": ("cell", [c.freq_ratio for c in cells]),
            "mu": ("cell", [c.mu for c in cells]),
            "Re": ("cell", [c.Re for c in cells]),
            "admissible": ("cell", np.array([not a for a in result.admissible], dtype="i1")),
        },
        attrs={"objective": s.objective, "reduced_model": REDUCED_MODEL},
    )
    lds.to_netcdf(outputs.path("landscape.nc"), engine="scipy")


def _figures(result: DesignResult, outputs) -> list[str]:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    ctx, red, ver = result.ctx, result.reduced, result.verified
    V = ctx.centres
    names = []

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    for ev, tag, style in ((red, "reduced model", "o-"), (ver, "turbine16", "s--")):
        if ev is None:
            continue
        ax[0].plot(V, 100 * (ev.del_with / ev.del_without - 1), style, label=tag)
        ax[1].plot(V, 100 * (1 - ev.band_with / ev.band_without), style, label=tag)
    ax[0].set(xlabel="wind speed (m/s)", ylabel="RootMxc1 DEL change (%)", title="DEL (m = 10) per wind bin")
    ax[1].set(xlabel="wind speed (m/s)", ylabel="edge-band reduction (%)", title="edge-band std reduction")
    for a in ax:
        a.grid(True)
        a.legend()
    fig.tight_layout()
    fig.savefig(outputs.path("per_bin.png"), dpi=110)
    plt.close(fig)
    names.append("per_bin.png")

    fig, ax = plt.subplots(figsize=(5, 3.6))
    bars = [("reduced, without", red.damage_without), ("reduced, with", red.damage_with)]
    if ver is not None:
        bars += [("turbine16, without", ver.damage_without), ("turbine16, with", ver.damage_with)]
    ref = red.damage_without
    ax.bar([b[0] for b in bars], [b[1] / ref for b in bars])
    ax.set(ylabel="lifetime Miner sum / reduced without", title="lifetime RootMxc1 damage (20 years)")
    ax.tick_params(axis="x", rotation=20)
    fig.tight_layout()
    fig.savefig(outputs.path("lifetime_damage.png"), dpi=110)
    plt.close(fig)
    names.append("lifetime_damage.png")

    best = result.best
    sel = [j for j, c in enumerate(result.cells) if c.x0 == best.x0 and c.mass_ratio == best.mass_ratio]
    fr = sorted({result.cells[j].freq_ratio for j in sel})
    mu = sorted({result.cells[j].mu for j in sel})
    Z = np.full((len(mu), len(fr)), np.nan)
    for j in sel:
        Z[mu.index(result.cells[j].mu), fr.index(result.cells[j].freq_ratio)] = result.landscape[j]
    fig, ax = plt.subplots(figsize=(5, 3.8))
    im = ax.pcolormesh(fr, mu, Z, shading="nearest")
    fig.colorbar(im, ax=ax, label="objective (lower is better)")
    bad = [j for j in sel if result.admissible[j]]
    ax.plot([result.cells[j].freq_ratio for j in bad], [result.cells[j].mu for j in bad], "kx", label="not admissible")
    ax.plot(best.freq_ratio, best.mu, "r*", ms=12, label="design")
    ax.set(xlabel="omega_d/omega0 at rated speed", ylabel="mu", title=f"landscape, x0 = {best.x0:g} m")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(outputs.path("landscape.png"), dpi=110)
    plt.close(fig)
    names.append("landscape.png")

    if result.linearized:
        fig, ax = plt.subplots(figsize=(6, 3.8))
        labels = sorted(
            {k.rsplit("_", 1)[0] for row in result.linearized for k in row if k.endswith(("_with", "_without"))}
        )
        for lab in labels:
            for tag, style in (("without", "--"), ("with", "-")):
                y = [row.get(f"{lab}_{tag}", {}).get("rotating_damping_ratio", np.nan) for row in result.linearized]
                ax.plot([row["V"] for row in result.linearized], 100 * np.array(y), style + "o", label=f"{lab}, {tag}")
        ax.set(xlabel="wind speed (m/s)", ylabel="damping ratio (%)", title="aeroelastic edgewise damping")
        ax.grid(True)
        ax.legend(fontsize=6)
        fig.tight_layout()
        fig.savefig(outputs.path("aeroelastic_damping.png"), dpi=110)
        plt.close(fig)
        names.append("aeroelastic_damping.png")
    return names


def report_markdown(result: DesignResult, summary: dict, figures: list[str]) -> str:
    """report.md: the design, the objectives per bin (reduced model and turbine16), the figures."""
    d, s, ctx = summary["design"], result.spec, result.ctx
    red = summary["reduced_model_objectives"]
    ver = summary["turbine16_objectives"]
    lines = [
        "# Roller damper design over the wind climate",
        "",
        f"Turbine: {summary['turbine']}. Climate: {s.climate.label}, NTM turbulence class {s.climate.turb_class}. "
        f"Load set: {ctx.centres.size} wind bins from {ctx.edges[0]:g} to {ctx.edges[-1]:g} m/s, {s.seeds} seed(s) "
        f"x {s.t:g} s per bin (IEC 61400-1 Ed. 3 DLC 1.2 style). Objective: {s.objective} "
        f"({OBJECTIVE_TEXT[s.objective]}).",
        "",
        f"Optimised on: {REDUCED_MODEL}; verified in turbine16 on {s.verify_seeds} seed(s) per bin.",
        "",
        "## The design",
        "",
        "| family | m (kg) | m/m0 | x0 (m) | r (m) | R (m) | Re (m) | me (kg) | μ required | ωd/ω0 at rated "
        "| arc needed (rad) | arc fits (rad) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
        f"| {d['family']} | {d['m_kg']:.4g} | {d['mass_ratio']:g} | {d['x0_m']:g} | {d['r_m']:.4g} | {d['R_m']:.4g} | "
        f"{d['Re_m']:.4g} | {d['me_kg']:.4g} | {d['mu_required']:.4g} | {d['freq_ratio_rated']:.4g} | "
        f"{d['arc_needed_rad']:.3g} | {d['arc_fits_rad']:.3g} |",
        "",
        f"Section at x0: chord {d['chord_at_x0_m']:.3g} m, thickness {d['thickness_at_x0_m']:.3g} m. "
        + ("Admissible." if d["admissible"] else "**Not admissible**: " + "; ".join(d["not_admissible_because"])),
        "",
        "## Lifetime",
        "",
        "| | reduced model | turbine16 |",
        "|---|---|---|",
    ]
    for key, label in (
        ("lifetime_damage_ratio", "lifetime damage with / without"),
        ("lifetime_DEL_without_kNm", "lifetime DEL without (kN m)"),
        ("lifetime_DEL_with_kNm", "lifetime DEL with (kN m)"),
        ("expected_edge_band_reduction", "expected edge-band reduction"),
    ):
        v2 = "n/a" if ver is None or ver[key] is None else f"{ver[key]:.4g}"
        v1 = "n/a" if red[key] is None else f"{red[key]:.4g}"
        lines.append(f"| {label} | {v1} | {v2} |")
    lines += [
        "",
        "## Per wind bin",
        "",
        "| V (m/s) | p | DEL without (kN m) | DEL with, reduced | DEL with, turbine16 | edge-band cut, reduced | "
        "edge-band cut, turbine16 | max abs θ (rad) | rotations |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for i, row in enumerate(red["per_bin"]):
        vrow = ver["per_bin"][i] if ver is not None else None

        def cut(r):
            if r is None or r["edge_band_std_with_m"] is None or not r["edge_band_std_without_m"]:
                return "n/a"
            return f"{100 * (1 - r['edge_band_std_with_m'] / r['edge_band_std_without_m']):.1f} %"

        def fmt(v):
            return "n/a" if v is None else f"{v:.4g}"

        lines.append(
            f"| {row['V']:g} | {row['probability']:.3f} | {fmt(row['DEL_RootMxc1_without_kNm'])} | "
            f"{fmt(row['DEL_RootMxc1_with_kNm'])} | {fmt(vrow['DEL_RootMxc1_with_kNm']) if vrow else 'n/a'} | "
            f"{cut(row)} | {cut(vrow)} | {fmt(row['theta_max_rad'])} | {fmt(row['rotations'])} |"
        )
    if result.linearized:
        lines += ["", "## Aeroelastic edgewise damping (rotating frame)", ""]
        labels = sorted(
            {k.rsplit("_", 1)[0] for row in result.linearized for k in row if k.endswith(("_with", "_without"))}
        )
        lines.append("| V (m/s) | " + " | ".join(f"{lab} without / with" for lab in labels) + " |")
        lines.append("|---|" + "---|" * len(labels))
        for row in result.linearized:
            cells = []
            for lab in labels:
                a, b = row.get(f"{lab}_without"), row.get(f"{lab}_with")
                cells.append(
                    f"{100 * a['rotating_damping_ratio']:.2f} % / {100 * b['rotating_damping_ratio']:.2f} %"
                    if a and b
                    else "n/a"
                )
            lines.append(f"| {row['V']:g} | " + " | ".join(cells) + " |")
    n_bad = sum(1 for a in result.admissible if a)
    lines += [
        "",
        "## Landscape",
        "",
        f"{len(result.cells)} designs on the grid, {n_bad} not admissible (flagged in landscape.nc, not ranked); "
        f"the best grid cell scored {result.reduced_without_refine:.4g}, the design "
        f"{_score(ctx, result.reduced):.4g} after {s.refine} Nelder-Mead evaluations at most.",
        "",
    ]
    lines += [f"![{f}]({f})" for f in figures]
    if result.notes:
        lines += ["", "## Notes", "", *[f"* {n}" for n in result.notes]]
    lines += ["", "Phases (s): " + ", ".join(f"{k} {v:.1f}" for k, v in result.phases.items()), ""]
    return "\n".join(lines)


__all__ = ["DesignResult", "DesignSpec", "check", "design", "write"]
