"""`design`: a damper for a turbine over its wind climate, optimised for the lifetime, beside the other kind.

The damper is a roller (ball, cylinder or flywheel: `rollersim.blade.buildability`) or a linear tuned mass damper
(``tmd``: `rollersim.blade.params.LinearTMD`, the model ``blade_tmd``). Whatever the family chosen, the design also
optimises the other kind (a TMD beside a roller; the default roller family, a ball, beside a TMD) at the chosen
design's mass and position, each at its own optimum, and puts the two side by side at every wind bin.

The phases (each timed, `DesignResult.phases`):

1. **coupled modes and loads** (one pool of local threads, `_modes_and_loads`): the consistent reduced model's
   blade at every bin centre, the coupled edgewise mode of the aeroelastic linearisation
   (`rollersim.turbine.reduced.coupled_edge`, cached on disk, at the `LINEARIZATION` points; the shipped
   NREL 5 MW only: a user's deck takes the open-loop model `REDUCED_MODEL_DECK` instead); and the
   power-production fatigue set (IEC 61400-1 Ed. 3, Table 2, DLC 1.2): turbine13 in the normal turbulence
   model (clause 6.3.1.3) of the climate's turbulence class at the centre of every wind bin from cut-in to
   cut-out (`rollersim.wind.climate.design_bins`), `seeds` seeds per bin, `t` s each, cached by the hash of
   what each depends on (`rollersim.turbine.loads.cached_loads`: a killed design resumes where it stopped),
   on local threads or on a Dask cluster. BLAS runs on one thread meanwhile (`single_threaded_blas`).
2. **reduced model**: every design of the grid (position x0, mass, tuning ω/ω_ref at rated rotor speed, and μ of
   a roller or the damping ratio ζt of a TMD) on every record, on the consistent reduced model of the record
   (`REDUCED_MODEL`, `rollersim.turbine.reduced.reduced_inputs`): the turbine's blade at the bin's coupled
   edgewise mode (c_a, k_a in the loop), driven by the record's excitation f_exc
   (`rollersim.turbine.channels.EXCITATION_DEFINITION`), from the record's initial edgewise state. The tuning
   refers to ω_ref, the coupled rotating-frame edgewise frequency (`rollersim.blade.params.BladeModal.omega_ref`)
   of the bin nearest rated rotor speed (`DesignResult.tuning_reference`). A built roller keeps its track (Re)
   at every wind speed, so its frequency ωd = √(x0 Ω²/Re) (eq. 24) follows the rotor speed; a TMD keeps its
   spring, so its frequency √(k/m − Ω²) changes only by the centrifugal softening: both are tuned at rated
   speed and detune below it (`detuning`). The in-plane root moment with the damper is the turbine13 record's
   RootMxc1 with its edgewise-band part passed through the reduced model's transfer function from the undamped
   to the damped edgewise motion (`damper_transfer`: both driven by the same load, q_with = H q_without), plus
   the damper's weight moment (`weight_direction`). The objective is the lifetime Miner sum of that moment
   (m = 10, 20 years, `rollersim.turbine.lifetime`) relative to the blade without the damper, or the expected
   edge-band reduction of q (probability-weighted over the bins); the best admissible cell of the grid (a TMD's
   grid holds Den Hartog's tuning too, `LinearTMD.from_den_hartog`) is refined by Nelder–Mead. Both designs are
   then evaluated on the blade with its edgewise frequency moved by ±10 % (`ROBUSTNESS`).
3. **verification**: the chosen damper in the coupled turbine at every bin (the first `verify_seeds` seeds):
   a roller in turbine16, a TMD in turbine16_tmd (`_coupled_model`), against turbine13 on the same wind:
   RootMxc1's DEL and the edge-band std of IPDefl1. The other kind beside it is evaluated on the reduced model.
4. **linearisation**: the edgewise modes' aeroelastic damping with and without a chosen roller at three bin
   centres (`LINEARIZED_SPEEDS`; `rollersim.turbine.aeroelastic.linearize`, the shipped NREL 5 MW only), cached.

Admissible designs: a roller buildable (`rollersim.blade.buildability.realise` in the section at x0, and the
plausibility checks of `rollersim.blade.plausibility.design_findings`), with no full rotation in any bin and a
swing within the track arc the user gives; a TMD within the mode-shape and mass checks of `design_findings`
(it has no track and no body of given size); either within the mass budget. Inadmissible cells are kept in
the landscape and flagged, never ranked.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import functools
import hashlib
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from rollersim.blade import params
from rollersim.blade.buildability import FAMILIES, Build, arc_needed, realise, tmd_travel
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
#: The damper families: the rollers of `rollersim.blade.buildability` and the linear TMD.
TMD = "tmd"
DESIGN_FAMILIES = (*FAMILIES, TMD)
#: The roller set beside a TMD when the TMD is the family chosen.
DEFAULT_ROLLER = "ball"
#: The reduced model the design is optimised on, named in every output (`rollersim.turbine.reduced`).
REDUCED_MODEL = (
    "consistent reduced model (rollersim.turbine.reduced): per wind bin the turbine's 2-DOF blade (eqs. 21-22) at "
    "the bin's coupled edgewise mode from the aeroelastic linearisation (aerodynamic damping c_a and stiffness k_a "
    "in the loop), driven by each record's f_exc = f0 + c_a qe_dot + k_a qe minus the three blades' mean "
    "(EXCITATION_DEFINITION), from the record's initial edgewise state"
)
#: A user's deck: the linearisation takes the shipped NREL 5 MW only, so its blade runs open loop.
REDUCED_MODEL_DECK = (
    "2-DOF blade (eqs. 21-22) of the deck's structure on f0aero_1, open loop, at the record's trimmed rotor speed "
    "(the consistent model's linearisation takes the shipped NREL 5 MW only)"
)
#: The blade's edgewise frequency scales of the robustness check: the reduced model's k0 set so that its
#: rotating-frame frequency √(k0/m0 − Ω²) (eq. 21) changes by ∓10 %, its damping ratio kept.
ROBUSTNESS = (0.9, 1.1)
#: The edgewise band, in multiples of the blade's first edgewise frequency at rated speed: 0.82-1.37 Hz for the
#: NREL 5 MW's 1.10 Hz, clear of the 3P (0.6 Hz) and of the collective drivetrain mode (1.7 Hz).
EDGE_BAND = (0.75, 1.25)
#: Defaults of the full design and of `quick` (2 bins x 1 seed x 60 s: a CI-sized run of every phase).
FULL = {"bin_width": 2.0, "seeds": 6, "t": 600.0, "freq_ratio": (0.85, 1.15, 7), "mu": (0.0, 0.09, 7),
        "damping_ratio": (0.02, 0.2, 7), "refine": 12, "verify_seeds": 1, "linearize": True}  # fmt: skip
#: `quick` runs turbine13 and the reduced model only: turbine16 and the linearisation each compile their own loop.
QUICK = {"bin_width": 11.0, "seeds": 1, "t": 60.0, "freq_ratio": (0.9, 1.1, 3), "mu": (0.0, 0.06, 3),
         "damping_ratio": (0.03, 0.12, 3), "refine": 6, "verify_seeds": 0, "linearize": False}  # fmt: skip
#: The coupled modes' linearisation points (`rollersim.turbine.reduced.coupled_edge`): 2 azimuths change the
#: whirls' rotating-frame damping ratio by 3e-4 relative against 12 (`rollersim.turbine.aeroelastic.N_AZIMUTH`);
#: `quick` also settles 5 s instead of 30 (as the consistent model's CI tests do).
LINEARIZATION = {"full": {"n_azimuth": 2}, "quick": {"n_azimuth": 2, "t_settle": 5.0}}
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
    family : {"ball", "cylinder", "flywheel", "tmd"}
        The damper family (`DESIGN_FAMILIES`); the other kind is designed beside it at the same mass and x0.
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
    freq_ratio, mu, damping_ratio : tuple of float
        The grid's ω/ω_ref at rated rotor speed (ωd of a roller, ωt of a TMD; ω_ref the coupled rotating-frame
        edgewise frequency), a roller's μ and a TMD's damping ratio ζt = c/(2 m ωt).
    refine : int
        Nelder-Mead evaluations after the grid (0: the grid's best cell).
    verify_seeds : int
        Seeds per bin of the verification in the coupled turbine (turbine16, or turbine16_tmd for a TMD).
    linearize : bool
        The aeroelastic damping with and without the damper per bin (shipped NREL 5 MW only).
    linearization : dict
        `coupled_edge`'s n_azimuth and t_settle (`LINEARIZATION`).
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
    damping_ratio: tuple[float, ...] = _axis(FULL["damping_ratio"])
    refine: int = FULL["refine"]
    verify_seeds: int = 1
    linearize: bool = True
    linearization: dict = field(default_factory=lambda: dict(LINEARIZATION["full"]))

    @classmethod
    def quick(cls, **kw) -> DesignSpec:
        """The `QUICK` sizes (2 bins x 1 seed x 60 s, 3 x 3 grids), the rest as given."""
        sizes = {k: QUICK[k] for k in ("bin_width", "seeds", "t", "refine", "verify_seeds", "linearize")}
        sizes |= {k: _axis(QUICK[k]) for k in ("freq_ratio", "mu", "damping_ratio")}
        sizes |= {"linearization": dict(LINEARIZATION["quick"])}
        return cls(**(sizes | kw))

    @property
    def roller_family(self) -> str:
        """The roller family of the design: the one chosen, or `DEFAULT_ROLLER` beside a chosen TMD."""
        return DEFAULT_ROLLER if self.family == TMD else self.family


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
    #: Per bin: the coupled edgewise mode (consistent model; None for a user's deck).
    modes: list = field(default_factory=list)
    #: The bin whose rotor speed is nearest rated: its blade's tuning frequency is the tuning's reference.
    ref_bin: int = 0
    #: The records of the loads (`record_channels`, `_reduce`), bin-major.
    records: list = field(default_factory=list)

    @property
    def consistent(self) -> bool:
        """True when the reduced model is the consistent one (the shipped NREL 5 MW)."""
        return self.spec.deck is None

    @property
    def reduced_model(self) -> str:
        """`REDUCED_MODEL`, or `REDUCED_MODEL_DECK` for a user's deck."""
        return REDUCED_MODEL if self.consistent else REDUCED_MODEL_DECK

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

    if spec.family not in DESIGN_FAMILIES:
        raise InputError(f"--family = {spec.family!r}; allowed: {', '.join(DESIGN_FAMILIES)}")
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
    for v in spec.damping_ratio:
        check_range("--damping-ratio", v, 0, 1)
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

    Also, under ``"turbine"``, what the consistent reduced model builds its excitation from: the variables of
    `rollersim.turbine.reduced.TURBINE_VARIABLES` and the file's numeric and text attributes (`_reduce` makes
    the excitation from them and drops them). Runs where the task runs (a Dask worker: its own cache), so that
    only these arrays travel.
    """
    import xarray as xr  # noqa: PLC0415

    from rollersim.turbine.loads import cached_loads  # noqa: PLC0415
    from rollersim.turbine.reduced import TURBINE_VARIABLES  # noqa: PLC0415

    path = cached_loads(spec)
    with xr.open_dataset(path, engine="scipy", decode_times=False) as ds:
        out = {k: np.array(ds[k].values, float) for k in (*LOAD_CHANNELS, "t")}  # copies: the file closes
        out["Omega"] = float(ds.attrs["trim_rotor_speed_rpm"]) * math.pi / 30
        out["pitch_deg"] = float(ds.attrs["trim_pitch_deg"])
        out["key"] = str(ds.attrs["cache_key"])
        out["turbine"] = {
            "variables": {k: np.array(ds[k].values, float) for k in TURBINE_VARIABLES},
            "attrs": {k: v for k, v in ds.attrs.items() if isinstance(v, str | int | float | np.number)},
        }
    return out


def fast_length(n: int) -> int:
    """The largest 5-smooth length ≤ `n` (only factors 2, 3, 5): an FFT of it is fast."""
    for m in range(n, 0, -1):
        k = m
        for p in (2, 3, 5):
            while k % p == 0:
                k //= p
        if k == 1:
            return m
    return n


def _reduce(ctx: _Context, rec: dict) -> None:
    """Give the record `rec` its reduced model: ``"F"`` (the excitation, N), ``"initial"`` (q, q̇) and ``"reduced"``.

    The consistent model: `rollersim.turbine.reduced.reduced_inputs` on the record's turbine variables (the
    excitation of `EXCITATION_DEFINITION`, the coupled mode of the bin's `coupled_edge`, cached); a user's deck:
    f0aero_1 open loop from rest, ``"reduced"`` None. The turbine variables are dropped afterwards.
    """
    import xarray as xr  # noqa: PLC0415

    from rollersim.turbine.reduced import reduced_inputs  # noqa: PLC0415

    turbine = rec.pop("turbine", None)
    # The record cut to the longest 5-smooth length: the FFTs of every cell's transfer then take milliseconds
    # (60001 = 29 x 2069 samples of a 600-s record: 64 ms an rfft-irfft pair; 60000: 3 ms, measured).
    n = fast_length(rec["t"].size)
    t_full = rec["t"]
    for k in (*LOAD_CHANNELS, "t"):
        rec[k] = rec[k][:n]
    rec["S0"] = cycle_sum(rec["RootMxc1"], WOEHLER_BLADE)
    rec["M0_fft"] = np.fft.rfft(rec["RootMxc1"])
    if not ctx.consistent:
        rec |= {"F": rec["f0aero_1"], "initial": (0.0, 0.0), "reduced": None}
        return
    ds = xr.Dataset({k: ("t", v) for k, v in turbine["variables"].items()}, coords={"t": t_full})
    ds.attrs.update(turbine["attrs"])
    inputs = reduced_inputs(ds, model="consistent", **ctx.spec.linearization)
    rec |= {"F": np.asarray(inputs.excitation.f0, float)[:n], "initial": inputs.initial}
    rec["reduced"] = replace(inputs, excitation=None)  # the record's arrays are kept once, in rec["F"]


@contextlib.contextmanager
def single_threaded_blas():
    """BLAS on one thread within the block (numpy's and scipy's, through `threadpoolctl`), restored after it.

    The design's own threads (or processes) do the parallel work; a multi-threaded BLAS inside each of them
    oversubscribes the cores: the modal analyses (LAPACK eigh) of every turbine run's set-up took 0.07 s on two
    BLAS threads and 0.015 s on one, each, on an idle 2-core machine, and up to 1.5 s with two design threads on a
    loaded one (measured).
    """
    from threadpoolctl import threadpool_limits  # noqa: PLC0415

    with threadpool_limits(limits=1, user_api="blas"):
        yield


def _modes_and_loads(ctx: _Context, *, scheduler: str | None, workers: int | None, progress=None) -> list[dict]:
    """The coupled edgewise mode of every bin centre (into `ctx.modes`) and the records of every load (returned).

    `coupled_edge` (cached on disk) at each bin centre, `record_channels` for each `_load_specs` item. On local
    threads both run in one pool, the first linearisation and the first load together before the rest: they
    compile different loops (a cold cache), and two threads never build the same library at once (each would
    build it in full). With `scheduler` the loads go to the Dask cluster after the linearisations here.
    """
    from rollersim.turbine.reduced import coupled_edge  # noqa: PLC0415

    specs = _load_specs(ctx)
    lin = ctx.spec.linearization
    centres = [float(V) for V in ctx.centres] if ctx.consistent else []

    def one(item):
        kind, what = item
        return coupled_edge(what, **lin) if kind == "mode" else record_channels(what)

    items = [("mode", V) for V in centres] + [("load", sp) for sp in specs]
    lead = [0, len(centres)] if centres else [0]
    rest = [k for k in range(len(items)) if k not in lead]
    total = len(items)

    def part(done: int):
        return None if progress is None else lambda k, _n: progress(done + k, total)

    if scheduler is None:
        got = _run_all(one, [items[k] for k in lead], scheduler=None, workers=workers, progress=part(0))
        got += _run_all(one, [items[k] for k in rest], scheduler=None, workers=workers, progress=part(len(lead)))
        out = dict(zip(lead + rest, got, strict=True))
        results = [out[k] for k in range(total)]
    else:
        modes = _run_all(one, items[: len(centres)], scheduler=None, workers=workers, progress=part(0))
        loads = _run_all(record_channels, specs, scheduler=scheduler, workers=None, progress=part(len(centres)))
        results = modes + loads
    ctx.modes = results[: len(centres)] if centres else [None] * ctx.centres.size
    return results[len(centres) :]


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


def damper_transfer(
    q0: np.ndarray, q: np.ndarray, dt: float, *, segments0: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """H(f) = S_{q0 q} / S_{q0 q0}: the reduced model's transfer from the undamped to the damped edgewise motion.

    Both respond to the same load f (q0 = G0 f, q = G1 f), so H = G1 / G0 for a linear damper, estimated by
    Welch's cross- and auto-spectra (Hann segments of `TRANSFER_SEGMENT_S`, half overlap, each segment's mean
    removed: `scipy.signal.csd` / `scipy.signal.welch`, whose common scaling cancels in the ratio).
    `segments0`: `welch_segments` of q0, when the caller shares them between cells.
    """
    n = min(round(TRANSFER_SEGMENT_S / dt), q0.size // 4)
    F0 = welch_segments(q0, n) if segments0 is None else segments0
    F = welch_segments(q, n)
    Pxx = np.sum(np.abs(F0) ** 2, axis=0)
    Pxy = np.sum(np.conj(F0) * F, axis=0)  # csd's conj(X) Y
    return np.fft.rfftfreq(n, dt), Pxy / np.where(Pxx > 0, Pxx, np.inf)


def welch_segments(x: np.ndarray, n: int) -> np.ndarray:
    """The rfft of every Hann-windowed, mean-removed segment of `n` samples of `x`, half overlapping (Welch)."""
    from scipy.signal import get_window  # noqa: PLC0415

    step = n - n // 2  # scipy's default overlap, n // 2
    k = (x.size - n) // step + 1
    seg = np.lib.stride_tricks.as_strided(x, (k, n), (x.strides[0] * step, x.strides[0]), writeable=False)
    seg = seg - seg.mean(axis=1, keepdims=True)
    return np.fft.rfft(seg * get_window("hann", n), axis=1)


def apply_transfer(
    x: np.ndarray, dt: float, f_H: np.ndarray, H: np.ndarray, band: tuple[float, float], *, X: np.ndarray | None = None
) -> np.ndarray:
    """`x` with its Fourier components within `band` (Hz) multiplied by H (interpolated), the rest unchanged.

    `X`: ``np.fft.rfft(x)`` when the caller has it (a record's, shared by every cell).
    """
    X = np.fft.rfft(x) if X is None else X.copy()
    f = np.fft.rfftfreq(x.size, dt)
    sel = (f >= band[0]) & (f <= band[1])
    X[sel] *= np.interp(f[sel], f_H, H.real) + 1j * np.interp(f[sel], f_H, H.imag)
    return np.fft.irfft(X, x.size)


@dataclass(frozen=True)
class Cell:
    """One design: family, position, mass, tuning at rated speed, μ or ζt, and what realises it.

    Attributes
    ----------
    family : str
        `DESIGN_FAMILIES`.
    x0, mass_ratio, freq_ratio : float
        Position (m from the hub centre), m/m0 and ω/ω_ref at rated speed (`DesignResult.tuning_reference`).
    second : float
        The second design variable: a roller's friction coefficient μ, a TMD's damping ratio ζt at rated speed.
    build : Build or None
        The roller's specification (None for a TMD).
    tmd : LinearTMD or None
        The TMD (None for a roller).
    findings : tuple of str
        Why it cannot be built or cannot work (empty: it can).
    """

    family: str
    x0: float
    mass_ratio: float
    freq_ratio: float
    second: float
    build: Build | None
    tmd: params.LinearTMD | None
    findings: tuple[str, ...]

    @property
    def is_tmd(self) -> bool:
        """True for a linear TMD."""
        return self.family == TMD

    @property
    def mu(self) -> float | None:
        """A roller's μ (None for a TMD)."""
        return None if self.is_tmd else self.second

    @property
    def damping_ratio(self) -> float | None:
        """A TMD's ζt at rated speed (None for a roller)."""
        return self.second if self.is_tmd else None

    @property
    def m(self) -> float:
        """Mass (kg)."""
        return self.tmd.m if self.is_tmd else self.build.m

    @property
    def Re(self) -> float:  # noqa: N802  (the paper's symbol)
        """A roller's equivalent pendulum length (m); NaN for a TMD."""
        return math.nan if self.is_tmd else self.build.Re

    @property
    def damper(self):
        """The `RollerDamper` or `LinearTMD`."""
        return self.tmd if self.is_tmd else self.build.damper(self.second)

    def frequency(self, Omega: float) -> float:
        """The damper's own frequency (rad/s) at rotor speed Ω: ωd = √(x0 Ω²/Re) (eq. 24), ωt = √(k/m − Ω²)."""
        if self.is_tmd:
            return self.tmd.omega_t(Omega)
        return math.sqrt(self.x0 / self.Re) * Omega


def _reference(ctx: _Context, x0: float) -> params.BladeModal:
    """The blade a tuning refers to: the consistent model's blade of the first record of `ctx.ref_bin` at `x0`.

    Its `tuning_frequency` is ω_ref (the coupled rotating-frame edgewise frequency there) and its Ω the rated
    rotor speed's neighbour; a user's deck: the modal blade at rated speed, ω_ref = ω0 = √(k0/m0) (eq. 16).
    """
    if not ctx.consistent:
        return ctx.blade(x0, params.OMEGA_RATED)
    return _record_blade(ctx, ctx.records[ctx.ref_bin * ctx.spec.seeds], x0)


def _record_blade(ctx: _Context, rec: dict, x0: float, freq_scale: float = 1.0) -> params.BladeModal:
    """The reduced model's blade of the record `rec` at `x0`, its rotating-frame edgewise frequency × `freq_scale`.

    The consistent model's is `ReducedInputs.blade` (a modal analysis at the record's rotor speed: computed once
    per record and position, then scaled).
    """
    key = ("record", rec["key"], float(x0), float(freq_scale))
    if key in ctx._blades:
        return ctx._blades[key]
    if freq_scale != 1.0:
        blade = _record_blade(ctx, rec, x0)
        # k0 for (s ω)² = k0/m0 − Ω² (eq. 21), ω the rotating-frame frequency; ζ0 kept.
        w2 = blade.k0 / blade.m0 - blade.Omega**2
        ref = None if blade.omega_ref is None else freq_scale * blade.omega_ref
        blade = replace(blade, k0=blade.m0 * (freq_scale**2 * w2 + blade.Omega**2), omega_ref=ref)
    else:
        blade = ctx.blade(x0, rec["Omega"]) if rec["reduced"] is None else rec["reduced"].blade(x0)
    ctx._blades[key] = blade
    return blade


def _cell(ctx: _Context, x0: float, mass_ratio: float, freq_ratio: float, mu: float, family: str | None = None) -> Cell:
    """The roller of a grid point: Re = x0 Ω² / ωd² with ωd = (ωd/ω_ref) ω_ref at rated speed (eq. 24)."""
    family = family or ctx.spec.roller_family
    ref = _reference(ctx, x0)
    rated = ctx.blade(x0, params.OMEGA_RATED)
    Re = x0 * ref.Omega**2 / (freq_ratio * ref.tuning_frequency) ** 2
    m = mass_ratio * rated.m0
    build = realise(family, m, Re, ctx.planform.chord_at(x0), ctx.planform.thickness_at(x0))
    findings = list(build.problems)
    if Re >= x0:
        findings.append(f"Re = {Re:.3g} m is not inside the blade radius x0 = {x0:g} m")
    elif build.buildable:
        findings += [f.message for f in design_findings(rated, build.damper(mu)) if f.error]
    return Cell(family, x0, mass_ratio, freq_ratio, mu, build, None, tuple(findings))


def _tmd_cell(ctx: _Context, x0: float, mass_ratio: float, freq_ratio: float, damping_ratio: float) -> Cell:
    """The TMD of a grid point: ωt = (ωt/ω_ref) ω_ref in operation at rated speed, k = m (ωt² + Ω²), c = 2 ζt m ωt.

    The same mass as the roller's (m = (m/m0) m0 of the modal blade); `LinearTMD.from_tuning`'s relations, its
    frequency referred to ω_ref rather than ω0. Buildability: the mode shape at x0 and the mass
    (`design_findings` of a `LinearTMD`).
    """
    ref = _reference(ctx, x0)
    rated = ctx.blade(x0, params.OMEGA_RATED)
    m = mass_ratio * rated.m0
    omega_t = freq_ratio * ref.tuning_frequency
    notes = {"mass_ratio": mass_ratio, "freq_ratio": freq_ratio, "damping_ratio": damping_ratio,
             "Omega": ref.Omega, "omega_t": omega_t, "tuning": "design"}  # fmt: skip
    # The softening of ½ m Ω² z² (LinearTMD docstring): k = m (ωt² + Ω²).
    tmd = params.LinearTMD(m=m, k=m * (omega_t**2 + ref.Omega**2), c=2 * damping_ratio * m * omega_t, notes=notes)
    findings = tuple(f.message for f in design_findings(rated, tmd) if f.error)
    return Cell(TMD, x0, mass_ratio, freq_ratio, damping_ratio, None, tmd, findings)


def den_hartog(ctx: _Context, x0: float, mass_ratio: float) -> tuple[float, float]:
    """Den Hartog's tuning (ωt/ω_ref, ζt) at rated speed of a TMD at `x0` (`LinearTMD.from_den_hartog`).

    On the reference blade (`_reference`), whose primary is the coupled edgewise mode reduced to x0.
    """
    ref = _reference(ctx, x0)
    dh = params.LinearTMD.from_den_hartog(ref, mass_ratio)
    return dh.omega_t(ref.Omega) / ref.tuning_frequency, dh.damping_ratio(ref.Omega)


def _reduced_runs(ctx: _Context, records: list[dict], cells: list[Cell], freq_scale: float = 1.0) -> list[list[dict]]:
    """Every cell on every record on the reduced model (`REDUCED_MODEL`): per record, per cell, q and θ statistics.

    Each record runs its own blade (`_record_blade`, its edgewise frequency times `freq_scale`) on its
    excitation ``"F"`` from its initial edgewise state, without a damper and with each cell's (the models
    ``blade``, ``blade_roller``, ``blade_tmd``). Per record and cell: the transfer of the damped edgewise
    coordinate against the undamped blade's, the edge-band std with and without, the damper's largest
    excursion (a roller's swing in rad, a TMD's stroke in m) and a roller's rotations.
    """
    from rollersim.blade.analysis import roller_rotations  # noqa: PLC0415
    from rollersim.core.artefacts import load_model  # noqa: PLC0415
    from rollersim.kernel import batched  # noqa: PLC0415
    from rollersim.kernel.run import run_rk4  # noqa: PLC0415

    bare = load_model("blade")
    models = {False: load_model("blade_roller"), True: load_model("blade_tmd")}
    wanted = {c.is_tmd for c in cells}
    kernels = {tmd: batched.compiled(models[tmd], "") for tmd in wanted}
    band = ctx.edge_band
    positions = sorted({c.x0 for c in cells})
    for rec in records:  # the blades first (modal analyses), once per record (the threads share them)
        for x0 in positions:
            _record_blade(ctx, rec, x0, freq_scale)

    def one(rec: dict) -> list[dict]:
        t, F = rec["t"], rec["F"]
        t0, dt = float(t[0]), float(t[1] - t[0])
        q_init, qd_init = rec["initial"]
        rows: list = [None] * len(cells)
        for x0 in positions:
            blade = _record_blade(ctx, rec, x0, freq_scale)
            vals = params.parameter_values(blade, None, None)
            p0 = np.array([vals[n] for n in bare.param_names])
            q0 = run_rk4(bare, "", np.array([q_init, qd_init]), F, t0, dt, p0)[0][0]
            band0 = band_std(q0, dt, band)
            segments0 = welch_segments(q0, min(round(TRANSFER_SEGMENT_S / dt), q0.size // 4))
            for tmd in sorted(wanted):
                model, kern = models[tmd], kernels[tmd]
                mine = [j for j, c in enumerate(cells) if c.x0 == x0 and c.is_tmd == tmd]
                if not mine:
                    continue
                P = np.array(
                    [
                        [
                            params.parameter_values(blade, cells[j].damper, None if tmd else 1e-3)[n]
                            for n in model.param_names
                        ]
                        for j in mine
                    ]
                ).T
                start = np.array([q_init, 0.0, qd_init, 0.0])  # [q, θ or z, q̇, θ̇ or ż]
                for k in range(0, len(mine), _BATCH):
                    idx = mine[k : k + _BATCH]
                    Pk = P[:, k : k + _BATCH]
                    if kern is not None:
                        X0 = np.repeat(start[:, None], len(idx), axis=1)
                        traj = kern.run(F, t0, dt, Pk, X0, traj=True).traj
                        qs, ds_ = traj[:, 0, :].T, traj[:, 1, :].T
                    else:
                        runs = [run_rk4(model, "", start, F, t0, dt, Pk[:, j])[0] for j in range(len(idx))]
                        qs, ds_ = np.array([r[0] for r in runs]), np.array([r[1] for r in runs])
                    for j, q, d in zip(idx, qs, ds_, strict=True):
                        finite = bool(np.all(np.isfinite(q)))
                        rows[j] = {
                            "H": damper_transfer(q0, q, dt, segments0=segments0) if finite else None,
                            "band": band_std(q, dt, band) if finite else math.nan,
                            "band0": band0,
                            "theta_max": float(np.max(np.abs(d))) if finite else math.inf,
                            "rotations": 0.0 if tmd else (float(roller_rotations(d)) if finite else math.inf),
                            # A roller's velocity amplitude √2 σ(θ̇): the describing function of its friction.
                            "theta_dot_amp": math.sqrt(2) * float(np.std(np.diff(d))) / dt
                            if finite and not tmd
                            else math.nan,
                        }
        return rows

    # Threads: the kernel and numpy's FFTs release the GIL.
    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        return list(pool.map(one, records))


@dataclass
class Evaluation:
    """The objectives of one design per wind bin, with and without the damper (reduced model or turbine16)."""

    del_with: np.ndarray  # per bin, kN m (1-Hz DEL over the bin's records)
    del_without: np.ndarray
    band_with: np.ndarray  # per bin, edge-band std (m)
    band_without: np.ndarray
    theta_max: np.ndarray  # per bin: a roller's largest swing (rad), a TMD's largest stroke (m)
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

    def as_dict(self, centres, p, tmd: bool = False) -> dict:
        """Per bin and lifetime, JSON-ready (`tmd`: the excursion is a stroke, ``stroke_max_m``)."""
        return {
            "per_bin": [
                {
                    "V": float(V),
                    "probability": float(pb),
                    "DEL_RootMxc1_with_kNm": _num(dw),
                    "DEL_RootMxc1_without_kNm": _num(d0),
                    "edge_band_std_with_m": _num(bw),
                    "edge_band_std_without_m": _num(b0),
                    "edge_band_reduction": _num(1 - bw / b0) if b0 > 0 else None,
                    ("stroke_max_m" if tmd else "theta_max_rad"): _num(th),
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


def _nan(v) -> float:
    return math.nan if v is None else v


def _bin_of(ctx: _Context) -> np.ndarray:
    return np.repeat(np.arange(ctx.centres.size), ctx.spec.seeds)


def evaluate(ctx: _Context, records: list[dict], runs: list[list[dict]], j: int, cell: Cell) -> Evaluation:
    """The objectives of `cell`, the `j`-th of `runs` (`_reduced_runs`), on the records, per bin and over the life.

    RootMxc1 with the damper: the record's, its edgewise band through the damper's transfer (`damper_transfer`),
    plus the damper's weight m g (x0 − r_root) along the blade weight's 1P direction (`weight_direction`), kN m.
    """
    weight = cell.m * 9.81 * (cell.x0 - ctx.blade_structure.hub_radius) / 1e3
    band = ctx.edge_band
    nb = ctx.centres.size
    S, S0, T = np.zeros(nb), np.zeros(nb), np.zeros(nb)
    bw, b0, th, ro, amp = (np.zeros(nb) for _ in range(5))
    for rec, rows, b in zip(records, runs, _bin_of(ctx), strict=True):
        row = rows[j]
        dur = float(rec["t"][-1] - rec["t"][0])
        dt = float(rec["t"][1] - rec["t"][0])
        S0[b] += rec["S0"]
        T[b] += dur
        if row["H"] is None:
            S[b] = math.inf
        else:
            # The damper's change of the edgewise motion, as root moment (N m → kN m by K in kN m/m).
            M = apply_transfer(rec["RootMxc1"], dt, *row["H"], band, X=rec["M0_fft"]) + weight * rec["weight_unit"]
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
    if cell.is_tmd:
        if not np.all(np.isfinite(ev.theta_max)):
            why.append("its reduced-model run diverged")
            return why
        stroke, chord = float(np.max(ev.theta_max)), ctx.planform.chord_at(cell.x0)
        need = tmd_travel(cell.tmd.m, stroke)
        if need > chord:
            why.append(
                f"its stroke ±{stroke:.3g} m and its {need - 2 * stroke:.3g}-m steel mass need {need:.3g} m of "
                f"chord, more than the {chord:.3g} m at x0"
            )
        return why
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
def _coupled_model(cell: Cell) -> str:
    """The coupled turbine model of a design's verification: turbine16 (rollers) or turbine16_tmd (TMDs)."""
    return "turbine16_tmd" if cell.is_tmd else "turbine16"


def _verify_one(item) -> dict:
    """The coupled turbine with the damper on one record's wind (cached): RootMxc1, IPDefl1's band, θ1 or z1.

    turbine16 with a roller, turbine16_tmd with a TMD: RootMxc1's cycle sum, the edge-band std of IPDefl1 and
    blade 1's largest θ1 (rad) or z1 (m).
    """
    from rollersim.blade.analysis import roller_rotations  # noqa: PLC0415
    from rollersim.core.artefacts import cache_dir  # noqa: PLC0415
    from rollersim.core.outputs import atomic_write_text  # noqa: PLC0415
    from rollersim.turbine.loads import deck_inputs  # noqa: PLC0415
    from rollersim.turbine.run import turbine  # noqa: PLC0415

    spec, damper, x0, band, key, n = item
    path = cache_dir() / "design" / f"verify-{key}.json"
    if path.is_file():
        try:
            got = json.loads(path.read_text())
            if got.get("key") == key:
                return got
        except (OSError, ValueError):
            pass  # recomputed below and rewritten
    r = turbine(spec.field(), spec.t, dt=spec.dt, t_settle=spec.t_settle, damper=damper, x0=x0, **deck_inputs(spec))
    tmd = isinstance(damper, params.LinearTMD)
    th = np.asarray(r["z1" if tmd else "theta1"], float)[:n]
    got = {
        "key": key,
        "S": cycle_sum(np.asarray(r["RootMxc1"], float)[:n], WOEHLER_BLADE),
        "T": float(r.t[n - 1] - r.t[0]),
        "band": band_std(np.asarray(r["IPDefl1"], float)[:n], spec.dt, band),
        "theta_max": float(np.max(np.abs(th))),
        "rotations": 0.0 if tmd else float(roller_rotations(th)),
    }
    atomic_write_text(path, json.dumps(got))
    return got


def _verify(ctx: _Context, specs: list, records: list[dict], cell: Cell, *, scheduler, workers, progress) -> Evaluation:
    """The chosen damper in the coupled turbine (`_verify_one`) per bin (`verify_seeds` seeds) against turbine13."""
    s = ctx.spec
    damper = cell.damper
    band = ctx.edge_band
    chosen = [i for i, sp in enumerate(specs) if sp.seed <= s.verify_seeds]
    items = []
    for i in chosen:
        n = records[i]["t"].size  # the record's length in the design (`fast_length`)
        ident = {"load": records[i]["key"], "damper": asdict(damper), "x0": cell.x0, "band": band, "n": n, "v": 2}
        key = hashlib.sha256(json.dumps(ident, sort_keys=True, default=str).encode()).hexdigest()
        items.append((specs[i], damper, cell.x0, band, key, n))
    # The first run alone (a cold cache compiles turbine16's loop in it), then the rest together.
    got = _run_all(_verify_one, items[:1], scheduler=scheduler, workers=workers, progress=progress)
    got += _run_all(
        _verify_one, items[1:], scheduler=scheduler, workers=workers,
        progress=None if progress is None else lambda k, n: progress(k + 1, n + 1),
    )  # fmt: skip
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
#: linearisation of the coupled turbine at 12 azimuths takes 1-2 min on a shared 2-core machine, so not every
#: bin is (at the design's `LINEARIZATION` points, 10-20 s).
LINEARIZED_SPEEDS = (8.0, 14.0, 20.0)


def _linearization_key(V: float, damper, x0: float, friction_rate: float | None, points: dict | None = None) -> str:
    """sha256 of a linearisation's inputs: V, the damper, x0, the turbine models' seals and the turbine room's code."""
    from pathlib import Path  # noqa: PLC0415

    from rollersim.core.artefacts import load_model  # noqa: PLC0415

    h = hashlib.sha256()
    ident = {"V": V, "damper": None if damper is None else asdict(damper), "x0": x0, "rate": friction_rate, "v": 3}
    ident["points"] = dict(sorted((points or {}).items()))
    ident |= {m: load_model(m).manifest["manifest_sha256"] for m in ("turbine13", "turbine16", "turbine16_tmd")}
    h.update(json.dumps(ident, sort_keys=True, default=str).encode())
    pkg = Path(__file__).resolve().parents[1]
    for f in sorted((pkg / "turbine").glob("*.py")) + sorted((pkg / "data").glob("*.csv")):
        h.update(f.read_bytes())
    return h.hexdigest()


def _edge_modes(V: float, damper, x0: float, friction_rate: float | None = None, points: dict | None = None) -> dict:
    """The edgewise modes of the linearised turbine at V (Hz, rotating-frame damping ratio), cached by their key.

    `points`: `linearize`'s n_azimuth and t_settle (`LINEARIZATION`; default its own).
    """
    from rollersim.core.artefacts import cache_dir  # noqa: PLC0415
    from rollersim.core.outputs import atomic_write_text  # noqa: PLC0415
    from rollersim.turbine.aeroelastic import linearize  # noqa: PLC0415

    points = points or {}
    key = _linearization_key(V, damper, x0, friction_rate, points)
    path = cache_dir() / "design" / f"lin-{key}.json"
    try:
        got = json.loads(path.read_text())
        if got.get("key") == key:
            return got["modes"]
    except (OSError, ValueError):
        pass  # computed below
    modes = {}
    for m in linearize(V, damper=damper, x0=x0, friction_rate=friction_rate, **points).modes:
        if m.label.startswith("edge") and m.label not in modes:
            modes[m.label] = {"hz": m.damped_hz, "rotating_damping_ratio": m.rotating_damping_ratio}
    atomic_write_text(path, json.dumps({"key": key, "modes": modes}))
    return modes


def _linearized(ctx: _Context, cell: Cell, ev: Evaluation) -> list[dict]:
    """The edgewise modes' damping with and without the damper at the bins nearest `LINEARIZED_SPEEDS`.

    The roller's Coulomb friction enters as its describing function at the roller's velocity amplitude in that
    bin on the reduced model (`ev.theta_dot_amp`); without it the linearised roller would slide freely.
    """
    damper = cell.damper
    speeds = sorted({float(ctx.centres[np.argmin(np.abs(ctx.centres - v))]) for v in LINEARIZED_SPEEDS})
    items = []
    for V in speeds:
        for tag, d in (("without", None), ("with", damper)):
            rate = None if d is None else float(ev.theta_dot_amp[int(np.argmin(np.abs(ctx.centres - V)))])
            rate = rate if rate is not None and math.isfinite(rate) and rate > 0 else None
            items.append((V, tag, d, rate))

    # On two threads (the compiled settling run and LAPACK release the GIL): the first pair (without, with: two
    # loops to compile on a cold cache) before the rest, so that no library is built twice at once.
    def modes(it):
        return _edge_modes(it[0], it[2], cell.x0, it[3], ctx.spec.linearization)

    got = _run_all(modes, items[:2], scheduler=None, workers=None)
    got += _run_all(modes, items[2:], scheduler=None, workers=None)
    rows = {V: {"V": V} for V in speeds}
    for (V, tag, d, rate), modes in zip(items, got, strict=True):
        rows[V] |= {f"{label}_{tag}": v for label, v in modes.items()}
        if d is not None:
            rows[V]["friction_rate_rad_s"] = rate
    return list(rows.values())


# -------------------------------------------------------------------------------------------------- design
@dataclass
class Optimum:
    """One family's optimisation on the reduced model: its grid, the landscape, the design it found.

    Attributes
    ----------
    family : str
        `DESIGN_FAMILIES`.
    cells, landscape, admissible : list, ndarray, list
        The grid's designs, their objective and why each is not admissible (empty: it is).
    best : Cell
        The design (the grid's best admissible cell, refined).
    reduced : Evaluation
        Its objectives on the reduced model.
    grid_score : float
        The best grid cell's objective, before the refinement.
    start : tuple of float or None
        A TMD's Den Hartog tuning (ωt/ω_ref, ζt) at the design's x0 and mass, a cell of its grid.
    robustness : dict
        Per `ROBUSTNESS` frequency scale, the design's `Evaluation` on the blade with its frequency scaled.
    """

    family: str
    cells: list
    landscape: np.ndarray
    admissible: list
    best: Cell
    reduced: Evaluation
    grid_score: float
    start: tuple | None = None
    robustness: dict = field(default_factory=dict)


def _optimise(ctx: _Context, cells: list[Cell], make: Callable, refine: int, notes: list, start=None) -> Optimum:
    """The grid `cells` on the reduced model, its best admissible cell refined by Nelder–Mead over (ω/ω_ref, second).

    `make(x0, mass_ratio, freq_ratio, second)` builds a cell; the refinement stays within the grid's spans.
    """
    from scipy.optimize import minimize  # noqa: PLC0415

    records = ctx.records
    runs = _reduced_runs(ctx, records, cells)
    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        evals = list(pool.map(lambda jc: evaluate(ctx, records, runs, *jc), enumerate(cells)))
    landscape = np.array([_score(ctx, ev) for ev in evals])
    admissible = [_admissible(ctx, c, ev) for c, ev in zip(cells, evals, strict=True)]
    ok = [j for j in range(len(cells)) if not admissible[j] and math.isfinite(landscape[j])]
    family = cells[0].family
    if not ok:
        notes.append(f"no {family} design of the grid is admissible: the best cell is reported with its reasons")
        ok = [j for j in range(len(cells)) if math.isfinite(landscape[j])] or [0]
    j_best = min(ok, key=lambda j: landscape[j])
    best, best_ev, grid_score = cells[j_best], evals[j_best], float(landscape[j_best])

    if refine > 0 and not admissible[j_best]:
        frs = sorted({c.freq_ratio for c in cells})
        secs = sorted({c.second for c in cells})
        fr_span, sec_span = (frs[0], frs[-1]), (secs[0], secs[-1])

        @functools.cache
        def trial(fr: float, sec: float):
            c = make(best.x0, best.mass_ratio, fr, sec)
            return c, evaluate(ctx, records, _reduced_runs(ctx, records, [c]), 0, c)

        def objective(v):
            fr, sec = float(np.clip(v[0], *fr_span)), float(np.clip(v[1], *sec_span))
            c, ev = trial(round(fr, 6), round(sec, 6))
            return _score(ctx, ev) if not _admissible(ctx, c, ev) else math.inf

        step = [
            (fr_span[1] - fr_span[0]) / max(len(frs) - 1, 1) / 2,
            max((sec_span[1] - sec_span[0]) / max(len(secs) - 1, 1) / 2, 0.005),
        ]
        x_start = np.array([best.freq_ratio, best.second])
        simplex = x_start + np.array([[0.0, 0.0], [step[0], 0.0], [0.0, step[1]]])
        res = minimize(
            objective,
            x_start,
            method="Nelder-Mead",
            options={"maxfev": refine, "initial_simplex": simplex, "xatol": 1e-3, "fatol": 1e-4},
        )
        if math.isfinite(res.fun) and res.fun < grid_score:
            fr, sec = float(np.clip(res.x[0], *fr_span)), float(np.clip(res.x[1], *sec_span))
            best, best_ev = trial(round(fr, 6), round(sec, 6))
    return Optimum(family, cells, landscape, admissible, best, best_ev, grid_score, start)


def _ref_bin(ctx: _Context) -> int:
    """The first bin whose records run at rated rotor speed (within 0.1 %), else the one nearest it."""
    Om = np.array([np.mean([r["Omega"] for r in ctx.records[b * ctx.spec.seeds : (b + 1) * ctx.spec.seeds]])
                   for b in range(ctx.centres.size)])  # fmt: skip
    at = np.flatnonzero(np.abs(Om - params.OMEGA_RATED) <= 1e-3 * params.OMEGA_RATED)
    return int(at[0]) if at.size else int(np.argmin(np.abs(Om - params.OMEGA_RATED)))


def detuning(ctx: _Context, cell: Cell) -> list[dict]:
    """Per bin: the damper's own frequency over the blade's tuning frequency there (Table 2's question).

    A roller's ωd = √(x0 Ω²/Re) follows the rotor speed Ω (eq. 24); a TMD's ωt = √(k/m − Ω²) changes only by
    the centrifugal softening. The blade: the reduced model's of the bin's first record (its Ω and ω_ref).
    """
    rows = []
    for b, V in enumerate(ctx.centres):
        blade = _record_blade(ctx, ctx.records[b * ctx.spec.seeds], cell.x0)
        w = cell.frequency(blade.Omega)
        rows.append({
            "V": float(V),
            "rotor_speed_rpm": blade.Omega * 30 / math.pi,
            "omega_ref_hz": blade.tuning_frequency / (2 * math.pi),
            "damper_hz": w / (2 * math.pi),
            "freq_ratio": w / blade.tuning_frequency,
        })  # fmt: skip
    return rows


@dataclass
class DesignResult:
    """What `design` found (module docstring); `write` puts it into an output set.

    `optimum` is the family chosen, `beside` the other kind at its mass and position (a TMD beside a roller, the
    default roller family beside a TMD).
    """

    spec: DesignSpec
    ctx: _Context
    optimum: Optimum
    beside: Optimum
    verified: Evaluation | None
    linearized: list
    records: list
    phases: dict
    notes: list

    # The chosen family's optimisation, by the names of its fields.
    cells = property(lambda self: self.optimum.cells)
    landscape = property(lambda self: self.optimum.landscape)
    admissible = property(lambda self: self.optimum.admissible)
    best = property(lambda self: self.optimum.best)
    reduced = property(lambda self: self.optimum.reduced)
    reduced_without_refine = property(lambda self: self.optimum.grid_score)

    @property
    def roller(self) -> Optimum:
        """The roller's optimisation (chosen or beside)."""
        return self.beside if self.optimum.best.is_tmd else self.optimum

    @property
    def tmd(self) -> Optimum:
        """The TMD's optimisation (chosen or beside)."""
        return self.optimum if self.optimum.best.is_tmd else self.beside

    @property
    def tuning_reference(self) -> str:
        """What freq_ratio refers to, in words."""
        ctx = self.ctx
        ref = _reference(ctx, self.best.x0)
        where = (
            f"at the bin V = {ctx.centres[ctx.ref_bin]:g} m/s, rotor speed {ref.Omega * 30 / math.pi:.4g} rpm"
            if ctx.consistent
            else f"at rated rotor speed {ref.Omega * 30 / math.pi:.4g} rpm"
        )
        return (
            f"freq_ratio is omega/omega_ref of the damper at rated speed, omega_ref = {ref.tuning_reference} {where}; "
            "a roller's track (Re) and a TMD's spring are fixed, so a roller's omega_d = sqrt(x0/Re) Omega (eq. 24) "
            "follows the rotor speed and a TMD's omega_t = sqrt(k/m - Omega^2) only softens with it (roller_vs_tmd)"
        )

    def _block(self, opt: Optimum, verified: Evaluation | None = None) -> dict:
        """The buildable specification of `opt`'s design."""
        c, s, ctx = opt.best, self.spec, self.ctx
        reasons = _admissible(ctx, c, opt.reduced)
        common = {"family": c.family, "x0_m": c.x0, "mass_ratio": c.mass_ratio, "m_kg": c.m,
                  "freq_ratio_rated": c.freq_ratio}  # fmt: skip
        end = {"admissible": not reasons, "not_admissible_because": reasons}
        if c.is_tmd:
            ref = _reference(ctx, c.x0)
            return (
                common
                | {
                    "damping_ratio_rated": c.damping_ratio,
                    "k_N_per_m": c.tmd.k,
                    "c_N_s_per_m": c.tmd.c,
                    "omega_t_rated_rad_s": c.tmd.omega_t(ref.Omega),
                    "stroke_max_m": _num(np.max(opt.reduced.theta_max)),
                    "den_hartog": None
                    if opt.start is None
                    else {"freq_ratio": opt.start[0], "damping_ratio": opt.start[1]},
                    "chord_at_x0_m": ctx.planform.chord_at(c.x0),
                    "thickness_at_x0_m": ctx.planform.thickness_at(c.x0),
                }
                | end
            )
        swing = float(np.max(opt.reduced.theta_max))
        if verified is not None:
            swing = max(swing, float(np.max(verified.theta_max)))
        b = c.build
        return (
            common
            | {
                "mu_required": c.mu,
                "r_m": b.r,
                "R_m": b.R,
                "Re_m": c.Re,
                "me_kg": b.me,
                "R0_m": b.R0,
                "alpha": b.alpha,
                "length_m": b.length,
                "chord_at_x0_m": b.chord,
                "thickness_at_x0_m": b.thickness,
                "arc_fits_rad": b.arc_fits,
                "arc_needed_rad": arc_needed(swing),
                "arc_given_rad": s.arc,
            }
            | end
        )

    def comparison(self) -> dict:
        """Roller beside TMD of the same mass and position, per bin: DEL, edge band, detuning, ±10 % robustness."""
        ctx, p = self.ctx, self.ctx.probability
        sides = {}
        for name, opt in (("roller", self.roller), ("tmd", self.tmd)):
            ev = opt.reduced
            sides[name] = {
                "design": self._block(opt, self.verified if opt is self.optimum else None),
                "lifetime_damage_ratio": _num(ev.damage_ratio),
                "expected_edge_band_reduction": _num(ev.edge_band_reduction(p)),
                "robustness": {
                    f"{s:g}": {
                        "lifetime_damage_ratio": _num(r.damage_ratio),
                        "expected_edge_band_reduction": _num(r.edge_band_reduction(p)),
                    }
                    for s, r in opt.robustness.items()
                },
                "detuning": detuning(ctx, opt.best),
            }
        rows = []
        for b, V in enumerate(ctx.centres):
            row = {"V": float(V), "probability": float(p[b]),
                   "DEL_RootMxc1_without_kNm": _num(self.roller.reduced.del_without[b])}  # fmt: skip
            for name, opt in (("roller", self.roller), ("tmd", self.tmd)):
                ev, det = opt.reduced, sides[name]["detuning"][b]
                side = {
                    "DEL_RootMxc1_with_kNm": _num(ev.del_with[b]),
                    "DEL_change": _num(ev.del_with[b] / ev.del_without[b] - 1),
                    "edge_band_reduction": _num(1 - ev.band_with[b] / ev.band_without[b]),
                    "freq_ratio": det["freq_ratio"],
                    "damper_hz": det["damper_hz"],
                }
                for s, r in opt.robustness.items():
                    tag = f"{100 * (s - 1):+.0f}%"
                    side[f"edge_band_reduction_{tag}"] = _num(1 - r.band_with[b] / r.band_without[b])
                    side[f"DEL_change_{tag}"] = _num(r.del_with[b] / r.del_without[b] - 1)
                row[name] = side
            row["rotor_speed_rpm"] = sides["roller"]["detuning"][b]["rotor_speed_rpm"]
            row["omega_ref_hz"] = sides["roller"]["detuning"][b]["omega_ref_hz"]
            rows.append(row)
        return {
            "same": {"m_kg": self.best.m, "x0_m": self.best.x0, "mass_ratio": self.best.mass_ratio},
            "robustness": "the blade's rotating-frame edgewise frequency scaled by "
            + ", ".join(f"{s:g}" for s in ROBUSTNESS)
            + " (k0 of the reduced model; damping ratio kept), the designs unchanged",
            "verification": f"the {self.optimum.family} "
            + (
                f"in {_coupled_model(self.best)} ({self.spec.verify_seeds} seed(s) per bin)"
                if self.verified is not None
                else "on the reduced model only"
            )
            + f"; the {self.beside.family} beside it on the reduced model only",
            "roller": {k: v for k, v in sides["roller"].items() if k != "detuning"},
            "tmd": {k: v for k, v in sides["tmd"].items() if k != "detuning"},
            "per_bin": rows,
        }

    def summary(self) -> dict:
        """design.json's content."""
        s, ctx = self.spec, self.ctx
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
            "reduced_model": ctx.reduced_model,
            "coupled_modes": [
                None
                if e is None
                else {
                    "V": e.wind_speed,
                    "frequency_hz": e.frequency / (2 * math.pi),
                    "damping_ratio": e.damping_ratio,
                    "n_azimuth": e.n_azimuth,
                }
                for e in ctx.modes
            ],
            "tuning_reference": self.tuning_reference,
            "design": self._block(self.optimum, self.verified),
            "reduced_model_objectives": self.reduced.as_dict(ctx.centres, ctx.probability, self.best.is_tmd),
            "coupled_model": _coupled_model(self.best),
            "turbine16_objectives": None
            if self.verified is None
            else self.verified.as_dict(ctx.centres, ctx.probability),
            "verify_seeds": s.verify_seeds if self.verified is not None else 0,
            "roller_vs_tmd": self.comparison(),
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
    """Design a damper for `spec` (module docstring): coupled modes, loads, reduced-model optima, checks.

    BLAS runs single-threaded meanwhile (`single_threaded_blas`): the design's threads are the parallelism.
    """
    with single_threaded_blas():
        return _design(spec, scheduler=scheduler, workers=workers, progress=progress, ctx=ctx)


def _design(spec: DesignSpec, *, scheduler, workers, progress, ctx) -> DesignResult:
    from rollersim.core.progress import Progress  # noqa: PLC0415

    ctx = ctx or check(spec)
    phases: dict[str, float] = {}
    notes: list[str] = []

    def bar(what: str, unit: str = "run"):
        return Progress(what, unit=unit) if progress else None

    t0 = time.perf_counter()
    specs = _load_specs(ctx)
    b = bar("design coupled modes and loads (linearisation, turbine13)", "task")
    try:
        records = _modes_and_loads(ctx, scheduler=scheduler, workers=workers, progress=b)
    finally:
        if b is not None:
            b.close()
    for r in records:
        _reduce(ctx, r)
        r["weight_unit"] = weight_direction(r["RootMxc1"], r["Azimuth"])
    ctx.records = records
    ctx.ref_bin = _ref_bin(ctx)
    phases["coupled modes and loads"] = time.perf_counter() - t0

    t0 = time.perf_counter()

    def roller(x0, mr, fr, mu):
        return _cell(ctx, x0, mr, fr, mu)

    def tmd(x0, mr, fr, zeta):
        return _tmd_cell(ctx, x0, mr, fr, zeta)

    def grid(make, seconds, positions):
        return [make(x0, mr, fr, v) for x0, mr in positions for fr in spec.freq_ratio for v in seconds]

    def tmd_optimum(positions):
        starts = {pos: den_hartog(ctx, *pos) for pos in positions}
        cells = grid(tmd, spec.damping_ratio, positions) + [tmd(*pos, *starts[pos]) for pos in positions]
        opt = _optimise(ctx, cells, tmd, spec.refine, notes)
        opt.start = starts[(opt.best.x0, opt.best.mass_ratio)]
        return opt

    everywhere = [(x0, mr) for x0 in sorted(spec.x0) for mr in sorted(ctx.masses)]
    if spec.family == TMD:
        optimum = tmd_optimum(everywhere)
        at = [(optimum.best.x0, optimum.best.mass_ratio)]
        beside = _optimise(ctx, grid(roller, spec.mu, at), roller, spec.refine, notes)
    else:
        optimum = _optimise(ctx, grid(roller, spec.mu, everywhere), roller, spec.refine, notes)
        beside = tmd_optimum([(optimum.best.x0, optimum.best.mass_ratio)])
    for scale in ROBUSTNESS:
        runs = _reduced_runs(ctx, records, [optimum.best, beside.best], scale)
        optimum.robustness[scale] = evaluate(ctx, records, runs, 0, optimum.best)
        beside.robustness[scale] = evaluate(ctx, records, runs, 1, beside.best)
    phases["reduced model"] = time.perf_counter() - t0
    best, best_ev = optimum.best, optimum.reduced
    notes.append(
        f"the {beside.family} beside the {optimum.family} (same mass and x0) is optimised and evaluated on the "
        "reduced model only"
    )

    t0 = time.perf_counter()
    verified = None
    if spec.verify_seeds > 0:
        b = bar(f"design verification ({_coupled_model(best)})")
        try:
            verified = _verify(ctx, specs, records, best, scheduler=scheduler, workers=workers, progress=b)
        finally:
            if b is not None:
                b.close()
    phases["verification"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    linearized = []
    if spec.linearize and spec.deck is None:
        linearized = _linearized(ctx, best, best_ev)
    elif spec.linearize:
        notes.append("the aeroelastic linearisation takes the shipped NREL 5 MW only: not run for a user's deck")
    phases["linearisation"] = time.perf_counter() - t0
    return DesignResult(spec, ctx, optimum, beside, verified, linearized, records, phases, notes)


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
    opts = (result.optimum, result.beside)
    cells = [c for o in opts for c in o.cells]

    def nan(v):
        return math.nan if v is None else v

    lds = xr.Dataset(
        {
            "objective": ("cell", np.concatenate([o.landscape for o in opts])),
            "optimisation": ("cell", np.array([k for k, o in enumerate(opts) for _ in o.cells], dtype="i1")),
            "is_tmd": ("cell", np.array([c.is_tmd for c in cells], dtype="i1")),
            "x0": ("cell", [c.x0 for c in cells]),
            "mass_ratio": ("cell", [c.mass_ratio for c in cells]),
            "freq_ratio": ("cell", [c.freq_ratio for c in cells]),
            "mu": ("cell", [nan(c.mu) for c in cells]),
            "damping_ratio": ("cell", [nan(c.damping_ratio) for c in cells]),
            "Re": ("cell", [c.Re for c in cells]),
            "admissible": ("cell", np.array([not a for o in opts for a in o.admissible], dtype="i1")),
        },
        attrs={
            "objective": s.objective,
            "reduced_model": result.ctx.reduced_model,
            "optimisation": f"0: the {result.optimum.family} chosen; 1: the {result.beside.family} beside it at "
            "its mass and x0",
            "tuning_reference": result.tuning_reference,
        },
    )
    lds.to_netcdf(outputs.path("landscape.nc"), engine="scipy")


def _save(plt, fig, outputs, name: str) -> str:
    """Write `fig` as the report's figure `name` into `outputs` and close it; the name."""
    fig.tight_layout()
    fig.savefig(outputs.path(name), dpi=110)
    plt.close(fig)
    return name


def _figures(result: DesignResult, outputs) -> list[str]:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    ctx, red, ver = result.ctx, result.reduced, result.verified
    V = ctx.centres
    names = []

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    model = _coupled_model(result.best)
    for ev, tag, style in ((red, "reduced model", "o-"), (ver, model, "s--")):
        if ev is None:
            continue
        ax[0].plot(V, 100 * (ev.del_with / ev.del_without - 1), style, label=tag)
        ax[1].plot(V, 100 * (1 - ev.band_with / ev.band_without), style, label=tag)
    ax[0].set(xlabel="wind speed (m/s)", ylabel="RootMxc1 DEL change (%)", title="DEL (m = 10) per wind bin")
    ax[1].set(xlabel="wind speed (m/s)", ylabel="edge-band reduction (%)", title="edge-band std reduction")
    for a in ax:
        a.grid(True)
        a.legend()
    names.append(_save(plt, fig, outputs, "per_bin.png"))

    fig, ax = plt.subplots(figsize=(5, 3.6))
    bars = [("reduced, without", red.damage_without), ("reduced, with", red.damage_with)]
    if ver is not None:
        bars += [(f"{model}, without", ver.damage_without), (f"{model}, with", ver.damage_with)]
    ref = red.damage_without
    ax.bar([b[0] for b in bars], [b[1] / ref for b in bars])
    ax.set(ylabel="lifetime Miner sum / reduced without", title="lifetime RootMxc1 damage (20 years)")
    ax.tick_params(axis="x", rotation=20)
    names.append(_save(plt, fig, outputs, "lifetime_damage.png"))

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, opt in zip(axes, (result.optimum, result.beside), strict=True):
        best = opt.best
        axis2 = result.spec.damping_ratio if best.is_tmd else result.spec.mu
        sel = [j for j, c in enumerate(opt.cells) if c.x0 == best.x0 and c.mass_ratio == best.mass_ratio]
        grid = [j for j in sel if opt.cells[j].freq_ratio in result.spec.freq_ratio and opt.cells[j].second in axis2]
        fr, sec = sorted(result.spec.freq_ratio), sorted(axis2)
        Z = np.full((len(sec), len(fr)), np.nan)
        for j in grid:
            Z[sec.index(opt.cells[j].second), fr.index(opt.cells[j].freq_ratio)] = opt.landscape[j]
        im = ax.pcolormesh(fr, sec, Z, shading="nearest")
        fig.colorbar(im, ax=ax, label="objective (lower is better)")
        bad = [j for j in sel if opt.admissible[j]]
        ax.plot(
            [opt.cells[j].freq_ratio for j in bad], [opt.cells[j].second for j in bad], "kx", label="not admissible"
        )
        if opt.start is not None:
            ax.plot(*opt.start, "wo", mec="k", label="Den Hartog")
        ax.plot(best.freq_ratio, best.second, "r*", ms=12, label="design")
        ax.set(xlabel="omega/omega_ref at rated speed", ylabel="damping ratio" if best.is_tmd else "mu",
               title=f"{opt.family}, x0 = {best.x0:g} m, m = {best.m:.4g} kg")  # fmt: skip
        ax.legend(fontsize=7)
    names.append(_save(plt, fig, outputs, "landscape.png"))

    comp = result.comparison()["per_bin"]
    fig, ax = plt.subplots(2, 2, figsize=(10, 7))
    for name, style in (("roller", "o-"), ("tmd", "s--")):
        label = f"{result.roller.family} roller" if name == "roller" else "linear TMD"
        ax[0, 0].plot(V, [100 * _nan(r[name]["DEL_change"]) for r in comp], style, label=label)
        ax[0, 1].plot(V, [100 * _nan(r[name]["edge_band_reduction"]) for r in comp], style, label=label)
        ax[1, 0].plot(V, [r[name]["freq_ratio"] for r in comp], style, label=label)
        for tag, alpha in (("-10%", 0.5), ("+10%", 0.5)):
            key = f"edge_band_reduction_{tag}"
            ax[1, 1].plot(V, [100 * _nan(r[name][key]) for r in comp], style, alpha=alpha, label=f"{label}, {tag}")
        ax[1, 1].plot(V, [100 * _nan(r[name]["edge_band_reduction"]) for r in comp], style, label=f"{label}, nominal")
    ax[0, 0].set(xlabel="wind speed (m/s)", ylabel="RootMxc1 DEL change (%)", title="DEL (m = 10), same m and x0")
    ax[0, 1].set(xlabel="wind speed (m/s)", ylabel="edge-band reduction (%)", title="edge-band std reduction")
    ax[1, 0].set(xlabel="wind speed (m/s)", ylabel="omega/omega_ref (-)", title="detuning with rotor speed")
    ax[1, 1].set(xlabel="wind speed (m/s)", ylabel="edge-band reduction (%)",
                 title="blade edgewise frequency -10 % / +10 %")  # fmt: skip
    for a in ax.flat:
        a.grid(True)
        a.legend(fontsize=6)
    names.append(_save(plt, fig, outputs, "roller_vs_tmd.png"))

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
        names.append(_save(plt, fig, outputs, "aeroelastic_damping.png"))
    return names


def report_markdown(result: DesignResult, summary: dict, figures: list[str]) -> str:
    """report.md: the design, the objectives per bin (reduced model and turbine16), the figures."""
    d, s, ctx = summary["design"], result.spec, result.ctx
    red = summary["reduced_model_objectives"]
    ver = summary["turbine16_objectives"]
    tmd = d["family"] == TMD
    lines = [
        f"# {'Linear TMD' if tmd else 'Roller damper'} design over the wind climate",
        "",
        f"Turbine: {summary['turbine']}. Climate: {s.climate.label}, NTM turbulence class {s.climate.turb_class}. "
        f"Load set: {ctx.centres.size} wind bins from {ctx.edges[0]:g} to {ctx.edges[-1]:g} m/s, {s.seeds} seed(s) "
        f"x {s.t:g} s per bin (IEC 61400-1 Ed. 3 DLC 1.2 style). Objective: {s.objective} "
        f"({OBJECTIVE_TEXT[s.objective]}).",
        "",
        f"Optimised on: {summary['reduced_model']}; "
        + (
            f"verified in {summary['coupled_model']} on {summary['verify_seeds']} seed(s) per bin."
            if ver is not None
            else "verified on the reduced model only" + f" (no {summary['coupled_model']} seeds asked for)."
        ),
        "",
        f"Tuning: {summary['tuning_reference']}.",
        "",
        "## The design",
        "",
        *_design_table(d),
        "",
        f"Section at x0: chord {d['chord_at_x0_m']:.3g} m, thickness {d['thickness_at_x0_m']:.3g} m. "
        + ("Admissible." if d["admissible"] else "**Not admissible**: " + "; ".join(d["not_admissible_because"])),
        "",
        "## Lifetime",
        "",
        f"| | reduced model | {summary['coupled_model']} |",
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
        f"| V (m/s) | p | DEL without (kN m) | DEL with, reduced | DEL with, {summary['coupled_model']} | "
        f"edge-band cut, reduced | edge-band cut, {summary['coupled_model']} | "
        f"{'max abs z (m)' if tmd else 'max abs θ (rad)'} | rotations |",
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
            f"{cut(row)} | {cut(vrow)} | {fmt(row['stroke_max_m' if tmd else 'theta_max_rad'])} | "
            f"{fmt(row['rotations'])} |"
        )
    lines += _comparison_lines(summary["roller_vs_tmd"], result.roller.family)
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
        f"the best grid cell of the {result.optimum.family} scored {result.reduced_without_refine:.4g}, the design "
        f"{_score(ctx, result.reduced):.4g} after {s.refine} Nelder-Mead evaluations at most.",
        "",
    ]
    lines += [f"![{f}]({f})" for f in figures]
    if result.notes:
        lines += ["", "## Notes", "", *[f"* {n}" for n in result.notes]]
    lines += ["", "Phases (s): " + ", ".join(f"{k} {v:.1f}" for k, v in result.phases.items()), ""]
    return "\n".join(lines)


def _design_table(d: dict) -> list[str]:
    """The design's specification as a markdown table (a roller's build, or a TMD's spring and dashpot)."""
    if d["family"] == TMD:
        dh = d["den_hartog"]
        return [
            "| family | m (kg) | m/m0 | x0 (m) | k (N/m) | c (N s/m) | ωt/ω_ref at rated | ζt at rated | "
            "Den Hartog ωt/ω_ref, ζt | stroke max (m) |",
            "|---|---|---|---|---|---|---|---|---|---|",
            f"| tmd | {d['m_kg']:.4g} | {d['mass_ratio']:g} | {d['x0_m']:g} | {d['k_N_per_m']:.5g} | "
            f"{d['c_N_s_per_m']:.4g} | {d['freq_ratio_rated']:.4g} | {d['damping_ratio_rated']:.4g} | "
            + ("n/a" if dh is None else f"{dh['freq_ratio']:.4g}, {dh['damping_ratio']:.4g}")
            + f" | {_fmt(d['stroke_max_m'], '.3g')} |",
        ]
    return [
        "| family | m (kg) | m/m0 | x0 (m) | r (m) | R (m) | Re (m) | me (kg) | μ required | ωd/ω_ref at rated "
        "| arc needed (rad) | arc fits (rad) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
        f"| {d['family']} | {d['m_kg']:.4g} | {d['mass_ratio']:g} | {d['x0_m']:g} | {d['r_m']:.4g} | {d['R_m']:.4g} | "
        f"{d['Re_m']:.4g} | {d['me_kg']:.4g} | {d['mu_required']:.4g} | {d['freq_ratio_rated']:.4g} | "
        f"{d['arc_needed_rad']:.3g} | {d['arc_fits_rad']:.3g} |",
    ]


def _fmt(v, spec: str = ".4g") -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def _pct(v) -> str:
    return "n/a" if v is None else f"{100 * v:.1f} %"


def _comparison_lines(comp: dict, roller_family: str) -> list[str]:
    """report.md's section: the roller beside a TMD of the same mass and x0, per bin."""
    same, r, t = comp["same"], comp["roller"], comp["tmd"]
    tags = [
        k.removeprefix("edge_band_reduction_")
        for k in comp["per_bin"][0]["roller"]
        if k.startswith("edge_band_reduction_")
    ]
    lines = [
        "",
        f"## The {roller_family} roller beside a linear TMD of the same mass and position",
        "",
        f"Both at m = {same['m_kg']:.4g} kg (m/m0 {same['mass_ratio']:g}) and x0 = {same['x0_m']:g} m, each at its "
        f"own optimum on the reduced model. Verification: {comp['verification']}. Robustness: {comp['robustness']}.",
        "",
        *_design_table(r["design"]),
        "",
        *_design_table(t["design"]),
        "",
        "| | roller | TMD |",
        "|---|---|---|",
        f"| lifetime damage with / without | {_fmt(r['lifetime_damage_ratio'])} | {_fmt(t['lifetime_damage_ratio'])} |",
        f"| expected edge-band reduction | {_pct(r['expected_edge_band_reduction'])} | "
        f"{_pct(t['expected_edge_band_reduction'])} |",
    ]
    lines += [
        f"| expected edge-band reduction, blade frequency x {tag} | "
        f"{_pct(r['robustness'][tag]['expected_edge_band_reduction'])} | "
        f"{_pct(t['robustness'][tag]['expected_edge_band_reduction'])} |"
        for tag in r["robustness"]
    ]
    lines += [
        "",
        "Per wind bin (DEL: RootMxc1, m = 10; ω/ω_ref: the damper's own frequency at the bin's rotor speed over "
        "the blade's coupled edgewise frequency there — Table 2's detuning with rotor speed):",
        "",
        "| V (m/s) | Ω (rpm) | DEL change roller | DEL change TMD | edge-band cut roller | edge-band cut TMD | "
        "ωd/ω_ref roller | ωt/ω_ref TMD | " + " | ".join(f"edge-band cut {tag} roller / TMD" for tag in tags) + " |",
        "|---|---|---|---|---|---|---|---|" + "---|" * len(tags),
    ]
    for row in comp["per_bin"]:
        a, b = row["roller"], row["tmd"]
        lines.append(
            f"| {row['V']:g} | {row['rotor_speed_rpm']:.3g} | {_pct(a['DEL_change'])} | {_pct(b['DEL_change'])} | "
            f"{_pct(a['edge_band_reduction'])} | {_pct(b['edge_band_reduction'])} | {a['freq_ratio']:.4g} | "
            f"{b['freq_ratio']:.4g} | "
            + " | ".join(
                f"{_pct(a['edge_band_reduction_' + tag])} / {_pct(b['edge_band_reduction_' + tag])}" for tag in tags
            )
            + " |"
        )
    return lines


__all__ = ["DesignResult", "DesignSpec", "check", "design", "write"]
