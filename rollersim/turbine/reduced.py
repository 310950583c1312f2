"""The reduced (2-DOF) model of a turbine blade on turbine loads: the consistent one and the paper's open loop.

Two reduced models of blade 1's edgewise motion in the coupled turbine (`REDUCED_MODELS`):

* ``"consistent"`` (the default for turbine loads, `DEFAULT_REDUCED_MODEL`): the turbine's own blade with the
  damping and stiffness of the **coupled** edgewise mode at the operating point (`coupled_edge`: the edgewise
  whirls of the aeroelastic linearisation, `rollersim.turbine.aeroelastic.linearize`, seen from the rotating
  blade), driven by the excitation f_exc of `rollersim.turbine.channels.EXCITATION_DEFINITION`: f0 with the
  linearised motion-dependent force put back (it acts in the loop, on the reduced model's own motion) and the
  collective part of the three blades removed. A roller on it is tuned against the coupled rotating-frame
  frequency (`rollersim.blade.params.BladeModal.omega_ref`), the mode the roller sees in the turbine.
* ``"paper"``: the paper's procedure (Zhang et al. 2014, Sections 4.2-4.3): a preset blade (Table 1 by default)
  at its structural ζ0, driven open loop by blade 1's recorded f0 (`rollersim.turbine.channels.F0_DEFINITION`),
  which carries the aerodynamic damping force of the undamped run's own motion. The paper's studies
  (`rollersim.studies`) keep it.

`reduced_inputs` builds either from a loads Dataset (`rollersim.turbine.loads`), `consistent_inputs` the
consistent one from the cached turbine loads of (V0, I, seed, t). `band_std` and `reproduction` measure how
well a reduced model reproduces the turbine's edgewise motion of blade 1, band by band.

The linearisation takes about 8 s (its settling run in the VM, no compile); `coupled_edge` caches its figures in
``rollersim.core.artefacts.cache_dir() / "reduced"`` under the sha256 of everything they depend on.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from rollersim.core.validation import InputError

#: The reduced models of turbine loads (module docstring) and the default of `simulate`, `sweep`, `optimize`.
REDUCED_MODELS = ("consistent", "paper")
DEFAULT_REDUCED_MODEL = "consistent"
#: Where each part of f0 lives in a loads file, per blade (`rollersim.turbine.channels`).
PART_VARIABLES = {"total": "f0_{j}", "aero": "f0aero_{j}"}
#: The edgewise band of the NREL 5 MW's rotating-frame edgewise whirls (Hz), issue 17's measure.
EDGE_BAND_HZ = (0.8, 1.4)
#: The 1P band (multiples of the rotor frequency Ω/2π): the gravity swing and the rotational sampling of shear.
ONE_P_BAND = (0.5, 1.5)
#: The whirls whose rotating-frame figures give the coupled edgewise mode a blade sees: in turbulence a blade's
#: asymmetric edgewise motion is both whirls seen from the rotor, which differ by 0.2 % in frequency there.
EDGE_WHIRLS = ("edge backward whirl", "edge forward whirl")
#: Bump when `CoupledEdge` or its computation changes: old cache entries are then not reused.
_CACHE_VERSION = 2


@dataclass(frozen=True)
class CoupledEdge:
    """The coupled edgewise mode of the turbine's blades at one operating point, seen from a rotating blade.

    Attributes
    ----------
    wind_speed : float
        V0 of the linearisation (m/s).
    rotor_speed : float
        Mean rotor speed of the linearisation (rad/s).
    frequency : float
        Damped frequency in the rotating frame (rad/s): the mean of `EDGE_WHIRLS`' ``rotating_hz``.
    damping_ratio : float
        Damping ratio in the rotating frame (-): the mean of their ``rotating_damping_ratio``.
    n_azimuth : int
        Azimuths of the linearisation.
    m0, c0, k0 : float
        The structural 2-DOF blade of `F0_DEFINITION` at the steady operating point (kg, N s/m, N/m), for
        `consistent_blade`; a turbulent run's own (its attributes) may differ where the rotor speed varies.
    """

    wind_speed: float
    rotor_speed: float
    frequency: float
    damping_ratio: float
    n_azimuth: int
    m0: float
    c0: float
    k0: float

    @property
    def natural_frequency(self) -> float:
        """Undamped frequency ω_n = ω_d/√(1 − ζ²) (rad/s)."""
        return self.frequency / math.sqrt(1 - self.damping_ratio**2)

    @property
    def name(self) -> str:
        """The frequency in words, for outputs that state what a tuning ratio refers to."""
        return (
            f"the coupled edgewise frequency in the rotating frame at V0 = {self.wind_speed:g} m/s "
            f"(aeroelastic linearisation, MBC3)"
        )


def _key(V0: float, n_azimuth: int, t_settle: float) -> str:
    """sha256 of everything `coupled_edge` depends on: its arguments, the model, the source of the turbine."""
    from rollersim.turbine.loads import source_digest  # noqa: PLC0415

    record = {"version": _CACHE_VERSION, "V0": float(V0), "n_azimuth": int(n_azimuth), "t_settle": float(t_settle)}
    return hashlib.sha256((json.dumps(record, sort_keys=True) + source_digest()).encode()).hexdigest()


def _structural_of(c) -> tuple[float, float, float, float]:
    """(m0, c0, k0, Ω0) of `structural_blade` for the coupled run set-up `c` (`rollersim.turbine.run.build`)."""
    attrs = {f"p_{k}": float(v) for k, v in zip(c.model.param_names, c.p[: c.n_model], strict=True)}
    return structural_blade(attrs | {"operating_rotor_speed": c.op.rotor_speed})


def _from_linearization(lin, c) -> CoupledEdge:
    """The coupled mode of `lin`, with the structural 2-DOF blade of the coupled run `c` it linearised."""
    modes = [lin.mode(label) for label in EDGE_WHIRLS]
    m0, c0, k0, _ = _structural_of(c)
    return CoupledEdge(
        wind_speed=float(lin.wind_speed),
        rotor_speed=float(c.op.rotor_speed),
        frequency=float(np.mean([2 * math.pi * m.rotating_hz for m in modes])),
        damping_ratio=float(np.mean([m.rotating_damping_ratio for m in modes])),
        n_azimuth=int(lin.n_azimuth),
        m0=m0,
        c0=c0,
        k0=k0,
    )


def _linearization_args(n_azimuth: int | None, t_settle: float | None) -> tuple[int, float]:
    """`coupled_edge`'s n_azimuth and t_settle with the linearisation's defaults for None."""
    from rollersim.turbine import aeroelastic as ae  # noqa: PLC0415

    return (ae.N_AZIMUTH if n_azimuth is None else int(n_azimuth)), (
        ae.T_SETTLE_LIN if t_settle is None else float(t_settle)
    )


def _edge_path(V0: float, n_azimuth: int, t_settle: float) -> Path:
    """The cache entry of `coupled_edge` (V0, n_azimuth, t_settle)."""
    from rollersim.core.artefacts import cache_dir  # noqa: PLC0415

    return cache_dir() / "reduced" / f"{_key(V0, n_azimuth, t_settle)}.json"


#: cache entry → the Future of the subprocess computing it (`prefetch_coupled_edge`).
_EDGE_JOBS: dict[Path, object] = {}
_EDGE_CHILD = (
    "import sys; sys.path.insert(0, sys.argv[1]); from rollersim.turbine.reduced import coupled_edge; "
    "coupled_edge(float(sys.argv[2]), n_azimuth=int(sys.argv[3]), t_settle=float(sys.argv[4]))"
)
#: The longest a prefetched linearisation may take (s): it takes about 8 s on an idle core.
_EDGE_TIMEOUT_S = 1800.0


def prefetch_coupled_edge(V0: float, *, n_azimuth: int | None = None, t_settle: float | None = None) -> None:
    """Start `coupled_edge` in a subprocess unless it is cached; the call of `coupled_edge` then waits for it.

    In CasADi's VM the linearisation holds the GIL for seconds, which the loads' compile threads (their graphs)
    and their run need beside it: a process of its own runs it truly alongside. It writes the cache entry that
    `coupled_edge` reads; should it fail, `coupled_edge` computes the entry itself and reports the error.
    """
    import subprocess  # noqa: PLC0415
    import sys  # noqa: PLC0415

    from rollersim.core import background, interrupt  # noqa: PLC0415

    n_azimuth, t_settle = _linearization_args(n_azimuth, t_settle)
    path = _edge_path(V0, n_azimuth, t_settle)
    if path.is_file() or path in _EDGE_JOBS:
        return
    package_root = str(Path(__file__).resolve().parents[2])  # this rollersim, whatever the child's sys.path
    argv = [sys.executable, "-c", _EDGE_CHILD, package_root, repr(float(V0)), str(n_azimuth), repr(t_settle)]
    _EDGE_JOBS[path] = background.pool("linearize").submit(
        interrupt.run_process, argv, timeout=_EDGE_TIMEOUT_S, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )


@functools.lru_cache(maxsize=32)
def coupled_edge(V0: float = 15.0, *, n_azimuth: int | None = None, t_settle: float | None = None) -> CoupledEdge:
    """The coupled edgewise mode at steady wind `V0` (m/s), from the aeroelastic linearisation, cached on disk.

    Parameters
    ----------
    V0 : float
        Wind speed (m/s) of the operating point, cut-in to cut-out.
    n_azimuth, t_settle : optional
        Of `rollersim.turbine.aeroelastic.linearize` (defaults its own). 2 azimuths change the whirls'
        rotating-frame damping ratio by 3e-4 relative (`rollersim.turbine.aeroelastic.N_AZIMUTH`).
    """
    from rollersim.core.outputs import output_file  # noqa: PLC0415
    from rollersim.turbine import aeroelastic as ae  # noqa: PLC0415
    from rollersim.turbine import run  # noqa: PLC0415

    run.check_wind_speed("V0", V0)
    n_azimuth, t_settle = _linearization_args(n_azimuth, t_settle)
    path = _edge_path(V0, n_azimuth, t_settle)
    job = _EDGE_JOBS.pop(path, None)
    if job is not None:  # a prefetch under way: its entry, or (it failed) the computation here
        with contextlib.suppress(Exception):
            job.result()
    try:
        return CoupledEdge(**json.loads(path.read_text()))
    # A missing, truncated or foreign entry is computed again (and replaced): the cache is rollersim's own.
    except (OSError, ValueError, TypeError):
        pass
    c = run.build(float(V0))  # the steady operating point's structural blade (and the setup's checks) first
    # The settling run in CasADi's VM: 35 s of turbine13 take 2 s there, against a 12-s compile of a loop that
    # only steady wind uses; the whirls' figures come out the same to 16 digits (measured at 15 m/s).
    lin = ae.linearize(float(V0), n_azimuth=n_azimuth, t_settle=t_settle, backend="vm")
    edge = _from_linearization(lin, c)
    path.parent.mkdir(parents=True, exist_ok=True)
    with output_file(path, replaceable=True) as staged:
        Path(staged).write_text(json.dumps(asdict(edge)))
    return edge


@dataclass(frozen=True)
class ReducedInputs:
    """What a reduced model of blade 1 takes from a turbine run: its blade, its excitation, how they were made.

    Attributes
    ----------
    model : {"consistent", "paper"}
        `REDUCED_MODELS`.
    part : {"total", "aero"}
        The part of f0 the excitation is built from (`rollersim.turbine.loads.PARTS`).
    excitation : rollersim.LoadRecord
        consistent: f_exc of `rollersim.turbine.channels.EXCITATION_DEFINITION`; paper: blade 1's f0 part as
        recorded (N).
    preset : str
        paper: the blade preset (`rollersim.blade.params.PRESETS`); consistent: ``"nrel5mw"``, whose mode shape
        and planform the turbine's blade shares.
    m0, c0, k0 : float
        The turbine's structural 2-DOF blade of `F0_DEFINITION`: mee (kg), ce (N s/m), ke + Ω0² Ge1 (N/m).
    c_a, k_a : float
        The coupled mode's damping (N s/m) and stiffness (N/m) beyond c0, k0 (consistent; 0 for paper).
    Omega : float
        The run's operating rotor speed Ω0 (rad/s).
    edge : CoupledEdge or None
        The coupled edgewise mode (consistent; None for paper).
    initial : tuple of float
        consistent: blade 1's edgewise state (q_e1 in m, q̇_e1 in m/s) at the record's start, where the turbine
        is; paper: (0, 0), the paper's blade from rest. Started
        from rest instead, the reduced model rings down from its 1P gravity swing (0.2 m at 15 m/s) with a time
        constant 1/(ζ ω) of 15-30 s, which adds a third to the edgewise band's σ of a 600-s record.
    """

    model: str
    part: str
    excitation: object
    preset: str
    m0: float
    c0: float
    k0: float
    c_a: float
    k_a: float
    Omega: float
    edge: CoupledEdge | None
    initial: tuple = (0.0, 0.0)

    def initial_state(self, damper: bool) -> np.ndarray:
        """`initial` as the 2-DOF model's state: [q, q̇] without a damper, [q, θ = 0, q̇, θ̇ = 0] with one."""
        q, qd = self.initial
        return np.array([q, 0.0, qd, 0.0] if damper else [q, qd])

    def blade(self, x0: float = 45.0, x0_origin: str = "hub"):
        """The reduced model's blade with the damper at `x0` (m from `x0_origin`), a `BladeModal`.

        consistent: m0, c0 + c_a, k0 + k_a and Ω0 of the turbine, the mode shape at x0 of the NREL 5 MW blade at
        Ω0, and `omega_ref` the coupled rotating-frame frequency; paper: the preset as it is.
        """
        from rollersim.blade import params  # noqa: PLC0415

        if self.model == "paper":
            return params.preset(self.preset, x0=x0, x0_origin=x0_origin)
        base = params.nrel5mw(x0=x0, x0_origin=x0_origin, Omega=self.Omega)
        k = self.k0 + self.k_a
        c = self.c0 + self.c_a
        return replace(
            base,
            m0=self.m0,
            k0=k,
            zeta0=c / (2 * math.sqrt(k * self.m0)),  # c = 2 ζ0 m0 ω0 (below eq. 20), ω0 = √(k/m0)
            name="nrel5mw-coupled",
            omega_ref=self.edge.frequency,
            omega_ref_name=self.edge.name,
        )

    def describe(self) -> str:
        """One line: which reduced model, which f0 part, and for the consistent one its coupled mode."""
        if self.model == "paper":
            return (
                f"reduced model 'paper' (the paper's open loop: preset {self.preset} at its structural damping, "
                f"blade 1's recorded f0), f0 part '{self.part}'"
            )
        e = self.edge
        return (
            f"reduced model 'consistent' (the turbine's blade at its coupled edgewise mode, "
            f"{e.frequency / (2 * math.pi):.4f} Hz, zeta {100 * e.damping_ratio:.3f} % in the rotating frame; "
            f"c_a = {self.c_a:.4g} N s/m, k_a = {self.k_a:.4g} N/m in the loop; asymmetric excitation), "
            f"f0 part '{self.part}'"
        )

    def attrs(self) -> dict:
        """NetCDF attributes of the reduced model (numbers and strings)."""
        out = {"reduced_model": self.model, "f0_part": self.part, "reduced_model_description": self.describe()}
        if self.edge is not None:
            out |= {
                "reduced_c_a": self.c_a,
                "reduced_k_a": self.k_a,
                "coupled_edge_frequency": self.edge.frequency,
                "coupled_edge_damping_ratio": self.edge.damping_ratio,
            }
        return out


def _check(model: str, part: str) -> None:
    from rollersim.turbine.loads import PARTS  # noqa: PLC0415

    if model not in REDUCED_MODELS:
        raise InputError(f"--reduced-model = {model!r}; allowed: {', '.join(REDUCED_MODELS)}")
    if part not in PARTS:
        raise InputError(f"--f0-part = {part!r}; allowed: {', '.join(PARTS)}")


#: The variables of a loads file that both reduced models need (the three blades' f0 parts and motion).
TURBINE_VARIABLES = (
    *(f"{stem}{j}" for stem in ("f0_", "f0aero_", "qe") for j in (1, 2, 3)),
    *(f"qe{j}_dot" for j in (1, 2, 3)),
)


def is_turbine_loads(ds) -> bool:
    """True when `ds` (a Dataset, or a path to a NetCDF file) holds a turbine run's loads (`TURBINE_VARIABLES`)."""
    import xarray as xr  # noqa: PLC0415

    if not isinstance(ds, xr.Dataset):
        try:
            with xr.open_dataset(ds, engine="scipy", decode_times=False) as opened:
                return is_turbine_loads(opened)
        # Whatever a CSV or foreign file makes the NetCDF reader raise: it is not a turbine run's file.
        except Exception:
            return False
    return all(v in ds.variables for v in TURBINE_VARIABLES) and "operating_rotor_speed" in ds.attrs


def turbine_reduced(
    spec, *, model: str = DEFAULT_REDUCED_MODEL, part: str | None = None, preset: str = "paper", progress=None
) -> ReducedInputs:
    """`reduced_inputs` on the cached turbine loads of the `rollersim.turbine.loads.LoadSpec` `spec`."""
    from rollersim.turbine.loads import DEFAULT_PART, cached_loads, prefetch  # noqa: PLC0415

    _check(model, DEFAULT_PART if part is None else part)  # before the load is generated
    if model == "consistent" and spec.wind_file is None:
        # The linearisation (a process of its own) beside the loads' C compiles and run, not after them.
        prefetch_coupled_edge(float(spec.V0))
        prefetch(spec)
    return reduced_inputs(cached_loads(spec, progress=progress), model=model, part=part, preset=preset)


#: How far above the blade's structural rotating-frame edgewise frequency `check_design` lets the coupled one lie:
#: the NREL 5 MW's aerodynamic stiffness and drive-train coupling move it by about 1 % (1.0985 Hz coupled at
#: 15 m/s against 1.104 Hz structural at 12.1 rpm), so 25 % leaves room for any turbine deck.
TUNING_CHECK_MARGIN = 1.25


@functools.lru_cache(maxsize=8)
def _structural_at(V0: float) -> tuple[float, float, float]:
    """(m0, k0, Ω0) of the steady operating point's structural blade at `V0` (m/s), for `check_design`."""
    from rollersim.turbine import run  # noqa: PLC0415

    run.check_wind_speed("V0", V0)
    m0, _, k0, Omega = _structural_of(run.build(V0))
    return m0, k0, Omega


def check_design(
    V0: float, mass_ratio: float, freq_ratio: float, mu: float, *, x0: float = 45.0, x0_origin: str = "hub", **body
) -> None:
    """Refuse a roller no coupled edgewise frequency could make buildable, before the linearisation is computed.

    The steady operating point (about 2 s, no compile) gives the structural blade and Ω. eq. (24) gives
    Re = x0 Ω² / ωd², so Re < x0 needs ωd = (ωd/ω) ω > Ω whatever x0: with the coupled ω taken
    `TUNING_CHECK_MARGIN` above the structural one, only a tuning the exact check (`RollerDamper.from_tuning`)
    would refuse is refused here. The errors that do not depend on the tuning (gravity, mass, the roller's body
    against the section: `rollersim.blade.plausibility.check_untuned`) are exact. `body`: `layout`, `r`, `alpha`,
    `R0` of `RollerDamper.from_tuning`.
    """
    from rollersim.blade import params, plausibility  # noqa: PLC0415

    m0, k0, Omega = _structural_at(float(V0))
    omega_hi = TUNING_CHECK_MARGIN * math.sqrt(k0 / m0 - Omega**2)  # rotating frame, eq. (21)
    structural = replace(params.nrel5mw(x0=x0, x0_origin=x0_origin, Omega=Omega), m0=m0, omega_ref=omega_hi)
    if freq_ratio * omega_hi <= Omega:
        raise InputError(
            f"damper.Re >= {structural.x0_hub * Omega**2 / (freq_ratio * omega_hi) ** 2:g} m from eq. (24) must "
            f"be < x0 = {structural.x0_hub:g} m: freq_ratio = {freq_ratio:g} puts ωd below the rotor speed "
            f"Ω = {Omega:.4g} rad/s at V0 = {V0:g} m/s; raise freq_ratio well above "
            f"{Omega / omega_hi * TUNING_CHECK_MARGIN:.3g}"
        )
    damper = params.RollerDamper.from_tuning(structural, mass_ratio, freq_ratio, mu, **body)
    plausibility.check_untuned(structural, damper)


def consistent_blade(V0: float = 15.0, *, x0: float = 45.0, x0_origin: str = "hub"):
    """The consistent reduced model's blade at steady wind `V0` (m/s) without a load (`ReducedInputs.blade`).

    The coupled edgewise mode and the structural blade of the steady operating point (`coupled_edge`): what a
    design is checked against before a load is made. The run's own blade (`reduced_inputs`) differs from it only
    where a turbulent run's initial rotor speed differs from the steady one's (region 2).
    """
    e = coupled_edge(float(V0))
    return _consistent(e.m0, e.c0, e.k0, e.rotor_speed, e, None, "total").blade(x0, x0_origin)


def _consistent(m0, c0, k0, Omega, edge: CoupledEdge, record, part: str) -> ReducedInputs:
    """The consistent model of the structural 2-DOF blade (m0, c0, k0, Ω0) at the coupled mode `edge`."""
    wn, zeta = edge.natural_frequency, edge.damping_ratio
    # The 2-DOF blade in the rotating frame: m0 q̈ + c q̇ + (k − m0 Ω0²) q (eq. 21), matched to the coupled mode.
    c_a = 2 * zeta * m0 * wn - c0
    k_a = m0 * (wn**2 + Omega**2) - k0
    return ReducedInputs("consistent", part, record, "nrel5mw", m0, c0, k0, c_a, k_a, Omega, edge)


def structural_blade(attrs) -> tuple[float, float, float, float]:
    """(m0, c0, k0, Ω0) of the turbine's 2-DOF blade of `F0_DEFINITION` from a loads file's attributes."""
    try:
        Omega = float(attrs["operating_rotor_speed"])
        m0, c0 = float(attrs["p_mee"]), float(attrs["p_ce"])
        k0 = float(attrs["p_ke"]) + Omega**2 * float(attrs["p_Ge1"])  # eq. (15): elastic + centrifugal
    except KeyError as exc:
        raise InputError(f"the load has no turbine attribute {exc}: it was not written by rollersim loads") from None
    return m0, c0, k0, Omega


def reduced_inputs(
    ds,
    *,
    model: str = DEFAULT_REDUCED_MODEL,
    part: str | None = None,
    preset: str = "paper",
    n_azimuth: int | None = None,
    t_settle: float | None = None,
) -> ReducedInputs:
    """The reduced model `model` of blade 1 on the turbine loads `ds` (module docstring).

    Parameters
    ----------
    ds : xarray.Dataset or path
        A loads file of `rollersim.turbine.loads` (`rollersim loads`, the cache) or ``TurbineResult.to_xarray()``.
    model : {"consistent", "paper"}
        `REDUCED_MODELS`.
    part : {"total", "aero"}, optional
        The part of f0 (default `rollersim.turbine.loads.DEFAULT_PART`).
    preset : str
        The paper model's blade preset (the consistent model's blade is the turbine's).
    n_azimuth, t_settle : optional
        Of the linearisation (`coupled_edge`).
    """
    import xarray as xr  # noqa: PLC0415

    from rollersim.loads.record import LoadRecord  # noqa: PLC0415
    from rollersim.turbine.loads import DEFAULT_PART  # noqa: PLC0415

    part = DEFAULT_PART if part is None else part
    _check(model, part)
    if not isinstance(ds, xr.Dataset):
        with xr.open_dataset(ds, engine="scipy", decode_times=False) as opened:
            ds = opened.load()
    if not is_turbine_loads(ds):
        raise InputError(
            f"the load is not a turbine run's (it needs {', '.join(TURBINE_VARIABLES)} and the turbine's "
            "attributes, as rollersim loads and rollersim turbine write them)"
        )
    if model == "consistent" and "theta1" in ds.variables:
        raise InputError(
            "the load is a run with rollers (turbine16): the consistent reduced model takes a run without them "
            "(its f0 and motion are the undamped blade's), or use --reduced-model paper"
        )
    m0, c0, k0, Omega = structural_blade(ds.attrs)
    t = np.asarray(ds["t"].values, dtype=float)
    label = str(ds.attrs.get("label", "turbine f0 of blade 1"))
    meta = {k: v for k, v in ds.attrs.items() if isinstance(v, str | int | float)} | {"part": part}
    meta |= {"reduced_model": model}
    loads = [np.asarray(ds[PART_VARIABLES[part].format(j=j)].values, dtype=float) for j in (1, 2, 3)]
    initial = (float(ds["qe1"].values[0]), float(ds["qe1_dot"].values[0]))
    if model == "paper":
        record = LoadRecord(t=t, f0=loads[0], label=f"{label}, {part} part", synthetic=False, meta=meta)
        # The paper's procedure starts its blade from rest (its blade need not be the turbine's).
        return ReducedInputs(model, part, record, preset, m0, c0, k0, 0.0, 0.0, Omega, None)
    if "V0" not in ds.attrs:
        raise InputError("the load has no attribute V0: the consistent reduced model needs its operating point")
    V0 = float(ds.attrs["V0"])
    inputs = _consistent(m0, c0, k0, Omega, coupled_edge(V0, n_azimuth=n_azimuth, t_settle=t_settle), None, part)
    c_a, k_a = inputs.c_a, inputs.k_a
    exc = [
        f + c_a * np.asarray(ds[f"qe{j}_dot"].values) + k_a * np.asarray(ds[f"qe{j}"].values)
        for j, f in zip((1, 2, 3), loads, strict=True)
    ]
    f_exc = exc[0] - (exc[0] + exc[1] + exc[2]) / 3  # EXCITATION_DEFINITION: the asymmetric part
    record = LoadRecord(
        t=t, f0=f_exc, label=f"{label}, consistent excitation ({part} part)", synthetic=False, meta=meta
    )
    return replace(inputs, excitation=record, initial=initial)


def consistent_inputs(
    V0: float = 15.0,
    seed: int = 1,
    I: float = 0.1,  # noqa: E741  (the paper's and the CLI's name of the intensity)
    t: float = 600.0,
    *,
    part: str | None = None,
    dt: float = 0.01,
    turbulence: str = "iec",
    progress=None,
) -> ReducedInputs:
    """The consistent reduced model on the cached turbine loads of (V0, I, seed, t, dt) (`reduced_inputs`)."""
    from rollersim.turbine.loads import LoadSpec  # noqa: PLC0415

    spec = LoadSpec(V0=V0, I=I, seed=seed, t=t, dt=dt, turbulence=turbulence)
    return turbine_reduced(spec, model="consistent", part=part, progress=progress)


def band_std(x: np.ndarray, dt: float, band: tuple[float, float]) -> float:
    """Standard deviation (x's unit) of `x` in the frequency band `band` (Hz), by its one-sided spectrum.

    Parseval over the DFT bins with band[0] ≤ f < band[1], the mean removed: σ² = Σ 2|X_k|²/N² over the band.
    """
    x = np.asarray(x, dtype=float)
    X = np.fft.rfft(x - x.mean())
    f = np.fft.rfftfreq(x.size, dt)
    sel = (f >= band[0]) & (f < band[1]) & (f > 0)
    return float(math.sqrt(2 * np.sum(np.abs(X[sel]) ** 2)) / x.size)


def reproduction(ds, inputs: ReducedInputs, *, x0: float = 45.0, backend: str = "compiled") -> dict:
    """How the reduced model reproduces the turbine's edgewise motion of blade 1: band std ratios (-).

    The reduced model's blade without a damper runs on `inputs.excitation` from `inputs.initial`; its q against
    ``qe1`` of `ds` (the
    turbine run the excitation came from), each band's σ reduced over turbine's: ``edge`` (`EDGE_BAND_HZ`),
    ``1P`` (`ONE_P_BAND` of the operating rotor frequency) and ``total``.
    """
    from rollersim.blade.simulate import simulate  # noqa: PLC0415

    run = simulate(inputs.blade(x0), None, inputs.excitation, initial=inputs.initial_state(False), backend=backend)
    q_turbine = np.asarray(ds["qe1"].values, dtype=float)
    dt = float(inputs.excitation.dt)
    f1p = inputs.Omega / (2 * math.pi)
    bands = {"edge": EDGE_BAND_HZ, "1P": (ONE_P_BAND[0] * f1p, ONE_P_BAND[1] * f1p), "total": (0.0, math.inf)}
    return {name: band_std(run.q, dt, b) / band_std(q_turbine, dt, b) for name, b in bands.items()}
