"""`simulate`: the blade with or without its roller damper over a load record, and its result."""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from rollersim.blade.analysis import ROTATIONS_DESCRIPTION, fourier_amplitude, response_stats, roller_rotations
from rollersim.blade.params import BladeModal, LinearTMD, RollerDamper, parameter_values
from rollersim.blade.plausibility import check_design, track_arc
from rollersim.core.artefacts import Model, load_model
from rollersim.core.validation import InputError, check_finite, check_memory, check_range
from rollersim.kernel.rk4 import CHUNK, DivergedError
from rollersim.kernel.run import run_rk4
from rollersim.loads.record import LoadRecord

#: RK4 is stable on the imaginary axis for |λ dt| < 2√2.
RK4_STABILITY = 2 * math.sqrt(2)
#: RK4's accuracy bound on |λ| dt for the oscillatory modes of the model linearised at rest. For
#: z = iωdt one step multiplies a mode by R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 instead of exp(z): at
#: ωdt = 0.43 the numerical damping ratio −ln|R|/(ωdt) is 1.0e-4, 2 % of the blade's structural ζ0 = 0.005
#: (Table 1), and the relative frequency error arg(R)/(ωdt) − 1 is −2.7e-4, a twentieth of the 0.5 %
#: spacing of the paper's ωd/ω0 grid (Fig. 7), on which η depends sharply. Coarser steps keep RK4 stable
#: but bias η: on a sine load at 0.9 ω0, dt = 0.2 s (ω0 dt = 1.3) gave η = 0.8 % instead of 20.7 %.
RK4_ACCURACY = 0.43
#: Bytes a run holds per time sample and per state or input: the padded state buffer, the load, the
#: result's views and the copies made by `SimulationResult.to_xarray` and NetCDF output.
BYTES_PER_SAMPLE_VALUE = 8 * 4
#: Plausible upper ends of the design values that can make the model stiff; a time-step refusal caused by a
#: value beyond them names that value, not dt. ωd/ω0 (eq. 24): a roller tuned far from the blade's mode
#: hardly damps it (Den Hartog's optimum 1/(1 + m/m0) lies in [0.5, 1) for m ≤ m0; Fig. 7 spans 0.85–1.05).
#: g (m/s²): Earth's surface gravity is 9.78–9.83 m/s². me/m0: m ≤ m0, and rolling adds J/r² ≤ 0.5 m for a
#: ball or a cylinder (eq. 8); the factor 10 leaves room for a flywheel.
PLAUSIBLE_FREQ_RATIO = 2.0
PLAUSIBLE_G = 10.0
PLAUSIBLE_ME_RATIO = 10.0


@dataclass(frozen=True)
class SimulationResult:
    """States over time and what produced them.

    Attributes
    ----------
    t : ndarray
        Time (s), t[0] the record's start.
    states : dict of str to ndarray
        Every state of the model by manifest name (q in m, theta in rad, rates per s).
    load : LoadRecord
        The load that drove the run.
    model, backend : str
        Generated model and the path that ran (``compiled`` or ``vm``).
    params : dict of str to float
        The parameter vector by name.
    label : str
        ``"controlled"`` or ``"uncontrolled"`` unless given.
    """

    t: np.ndarray
    states: dict[str, np.ndarray]
    load: LoadRecord
    model: str
    backend: str
    params: dict[str, float]
    label: str
    units: dict[str, str] = field(default_factory=dict)

    @property
    def q(self) -> np.ndarray:
        """Edgewise tip displacement (m)."""
        return self.states["q"]

    @property
    def q_dot(self) -> np.ndarray:
        """Rate of q (m/s)."""
        return self.states["q_dot"]

    @property
    def theta(self) -> np.ndarray | None:
        """Roller angle (rad); None for the uncontrolled blade."""
        return self.states.get("theta")

    @property
    def theta_dot(self) -> np.ndarray | None:
        """Roller rate (rad/s); None for the uncontrolled blade."""
        return self.states.get("theta_dot")

    @property
    def load_label(self) -> str:
        """The load's label (says "synthetic" for the stand-in load)."""
        return self.load.label

    @property
    def dt(self) -> float:
        """Time step (s)."""
        return float(self.t[1] - self.t[0])

    def stats(self, name: str = "q") -> dict[str, float]:
        """Mean, std, max, max_abs and rms of a state."""
        return response_stats(self.states[name])

    def spectrum(self, name: str = "q") -> tuple[np.ndarray, np.ndarray]:
        """One-sided Fourier amplitude of a state against ω (rad/s), as in Fig. 11(b, d)."""
        return fourier_amplitude(self.states[name], self.dt)

    @property
    def rotations(self) -> int | None:
        """Full roller rotations over the run (`rollersim.blade.analysis.roller_rotations`); None without a roller."""
        return None if self.theta is None else roller_rotations(self.theta)

    def to_xarray(self):
        """An `xarray.Dataset` with every state and the load on coordinate ``t``, units in attributes.

        A run with a roller also has the attributes ``theta_max_abs`` (max |θ|, rad) and ``roller_rotations``
        (`rotations`), each with a ``…_units`` or ``…_description`` attribute beside it: NetCDF attributes
        have no attributes of their own.
        """
        import xarray as xr  # noqa: PLC0415  (only outputs need it)

        data = {n: ("t", v, {"units": self.units.get(n, "")}) for n, v in self.states.items()}
        data["f0"] = ("t", self.load.f0, {"units": "N", "long_name": self.load.label})
        attrs = {
            "model": self.model,
            "backend": self.backend,
            "label": self.label,
            "load_label": self.load.label,
            "load_synthetic": int(self.load.synthetic),
            **{f"p_{k}": v for k, v in self.params.items()},
        }
        if self.theta is not None:
            attrs |= {
                "theta_max_abs": float(np.max(np.abs(self.theta))),
                "theta_max_abs_units": "rad",
                "roller_rotations": self.rotations,
                "roller_rotations_description": ROTATIONS_DESCRIPTION,
            }
        return xr.Dataset(data, coords={"t": ("t", self.t, {"units": "s"})}, attrs=attrs)


@functools.cache
def _linearisation(model: Model, variant: str) -> ca.Function:
    """∂ẋ/∂x, for the time-step check (sign(θ̇) has zero derivative; tanh(θ̇/ε) a stiff one, 1/ε)."""
    f = model.function("xdot", variant)
    x, u = ca.SX.sym("x", f.size1_in(0)), ca.SX.sym("u", f.size1_in(1))
    t, p = ca.SX.sym("t"), ca.SX.sym("p", f.size1_in(3))
    return ca.Function("lin", [x, u, t, p], [ca.jacobian(f(x, u, t, p), x)])


def eigenvalues(model: Model, p: np.ndarray, variant: str = "") -> np.ndarray:
    """Eigenvalues (1/s) of the model linearised at rest (x = 0, zero load, t = 0)."""
    A = np.asarray(_linearisation(model, variant)(np.zeros(len(model.state_names)), 0.0, 0.0, p))
    return np.linalg.eigvals(A)


def check_time_step(
    model: Model, p: np.ndarray, dt: float, variant: str = "", *, allow_coarse_dt: bool = False
) -> None:
    """Refuse a dt beyond RK4's stability bound, and beyond its accuracy bound unless `allow_coarse_dt`.

    The bounds of `check_rk4_step`, on the eigenvalues of the model linearised at rest.
    """
    why = " (dominated by tanh(θ̇/ε): a larger eps relaxes it)" if variant == "smooth" else ""
    lam = eigenvalues(model, p, variant)
    try:
        check_rk4_step(lam, dt, "the model linearised at rest", why=why, allow_coarse_dt=allow_coarse_dt)
    except InputError as exc:
        design = _implausible_design(dict(zip(model.param_names, (float(v) for v in p), strict=True)))
        if design is None:
            raise
        raise InputError(
            f"{design}; it gives the model a mode of |λ| = {float(np.max(np.abs(lam))):.4g} rad/s, which RK4 "
            f"resolves only with dt < {RK4_ACCURACY / float(np.max(np.abs(lam))):.3g} s: fix that value, not dt"
        ) from exc


def _implausible_design(values: dict[str, float]) -> str | None:
    """The first design value beyond its plausible range (`PLAUSIBLE_FREQ_RATIO` …), as a message, or None.

    The tuning first: a mistuned default ball also has an implausible me, which follows from its Re.
    """
    omega0 = math.sqrt(values["k0"] / values["m0"])
    if "Re" in values:
        ratio = values["Omega"] * math.sqrt(values["x0"] / values["Re"]) / omega0  # ωd/ω0, eq. (24)
        if ratio > PLAUSIBLE_FREQ_RATIO:
            return (
                f"damper.freq_ratio = ωd/ω0 = {ratio:.4g} (damper.Re = {values['Re']:.4g} m by eq. 24) is far "
                f"outside the plausible range (0, {PLAUSIBLE_FREQ_RATIO:g}] of a tuned roller"
            )
        if values["me"] > PLAUSIBLE_ME_RATIO * values["m0"]:
            return (
                f"damper.me = {values['me']:.4g} kg is {values['me'] / values['m0']:.3g} m0, outside the plausible "
                f"range (0, {PLAUSIBLE_ME_RATIO:g} m0] of a roller's equivalent mass (eq. 8; check damper.r)"
            )
    if values.get("g", 0.0) > PLAUSIBLE_G:
        return (
            f"blade.g = {values['g']:g} m/s^2 is outside the plausible range [0, {PLAUSIBLE_G:g}] m/s^2 "
            "(Earth's surface gravity is 9.78–9.83 m/s^2)"
        )
    return None


def check_rk4_step(lam: np.ndarray, dt: float, what: str, *, why: str = "", allow_coarse_dt: bool = False) -> float:
    """Check dt against RK4's bounds on the eigenvalues `lam` (1/s) of a linearised model; return the largest dt.

    Stability |λ|max dt < 2√2 for every mode, accuracy |λ| dt ≤ `RK4_ACCURACY` for the oscillatory ones (a
    real λ, such as the stiff decay that tanh(θ̇/ε) friction adds, is a transient that RK4 need only keep
    stable). `what` names the linearised model in the messages, `why` explains its fastest mode.

    Returns
    -------
    float
        The largest accurate dt (s); inf when no mode oscillates.
    """
    omega_max = float(np.max(np.abs(lam)))
    if not dt < RK4_STABILITY / omega_max:
        raise InputError(
            f"dt = {dt:g} s is outside the allowed range (0, {RK4_STABILITY / omega_max:.4g}) s: "
            f"RK4 is unstable for dt·|λ| ≥ 2√2 and {what} has |λ|max = {omega_max:.4g} rad/s{why}"
        )
    oscillatory = np.abs(lam.imag) > 1e-9 * omega_max
    if not np.any(oscillatory):
        return math.inf
    omega_osc = float(np.max(np.abs(lam[oscillatory])))
    dt_max = RK4_ACCURACY / omega_osc
    if dt > dt_max:
        msg = (
            f"dt = {dt:g} s is too coarse for an accurate result: the largest allowed is {dt_max:.4g} s "
            f"(RK4 keeps its numerical damping below 1e-4 and its frequency error below 3e-4 only for "
            f"|λ|·dt ≤ {RK4_ACCURACY}, and the fastest mode of {what} has |λ| = {omega_osc:.4g} rad/s)"
        )
        if not allow_coarse_dt:
            raise InputError(msg)
        warnings.warn(msg + "; accepted because allow_coarse_dt=True", RuntimeWarning, stacklevel=4)
    return dt_max


def check_load(blade: BladeModal, record: LoadRecord) -> None:
    """Refuse a load that would bend the blade's tip statically by more than the blade is long (its units?)."""
    peak = float(np.max(np.abs(record.f0))) if record.f0.size else 0.0
    static = peak / (blade.k0 - blade.m0 * blade.Omega**2)  # eq. (21) at rest: (k0 − m0Ω²) q = f0
    if static > blade.L:
        raise InputError(
            f"load f0: max |f0| = {peak:.4g} N would bend the tip by {static:.4g} m statically "
            f"(max |f0| / (k0 − m0 Ω²)), more than the blade is long (L = {blade.L:g} m); check the load's units"
        )


def _check_plausible(
    blade: BladeModal, damper: RollerDamper | LinearTMD | None, record: LoadRecord, *, design_checked: bool
) -> None:
    """Finite but physically absurd inputs: an error or a warning naming the field.

    The load against the blade (`check_load`); the design by `rollersim.blade.plausibility.check_design` unless
    `design_checked`.
    """
    check_load(blade, record)
    if damper is not None and not design_checked:
        check_design(blade, damper, stacklevel=4)  # the warning points at simulate's caller


def _check_swing(blade: BladeModal, damper: RollerDamper, result: SimulationResult) -> None:
    """Warn when the roller swung further than the track's arc that fits in the blade (`track_arc`).

    The model's track is a whole circle; a real one in a section narrower than 2R is an arc (Section 4.1),
    whose ends would have stopped the roller: the run then says more than the damper could do.
    """
    arc = track_arc(blade, damper)
    swing = float(np.max(np.abs(result.theta)))
    if arc is None or arc == math.pi or swing <= arc:
        return  # no planform; the whole circle fits (the roller may turn over); or the arc held the swing
    turned = f" and turned over the top {result.rotations} times" if result.rotations else ""
    field_, value = ("damper.R", damper.R) if damper.R is not None else ("damper.Re", damper.Re)
    warnings.warn(
        f"{field_} = {value:.4g} m: the roller swung to max |θ| = {swing:.3g} rad{turned}, but the chord at x0 "
        f"({blade.chord:.3g} m) holds an arc of this track of only ±{arc:.2f} rad: a real roller would hit the "
        "track's ends, which the model does not have",
        RuntimeWarning,
        stacklevel=3,
    )


def _divergence_cause(
    blade: BladeModal,
    damper: RollerDamper | LinearTMD | None,
    record: LoadRecord,
    dt: float,
    model: Model,
    p,
    variant: str,
) -> str:
    """The likely cause of a divergence, for the message (the inputs passed the up-front checks)."""
    peak = float(np.max(np.abs(record.f0)))
    static = peak / (blade.k0 - blade.m0 * blade.Omega**2)
    if static > 0.1 * blade.L:
        return (
            f"the load is very large (max |f0| = {peak:.4g} N bends the tip by {static:.3g} m statically, "
            f"{static / blade.L:.0%} of the blade length): check the load's units"
        )
    stable = RK4_STABILITY / float(np.max(np.abs(eigenvalues(model, p, variant))))
    if dt > 0.5 * stable:
        return f"dt = {dt:g} s is near RK4's stability limit {stable:.4g} s for this model: reduce dt"
    what = (
        "the blade parameters"
        if damper is None
        else "the damper parameters (damper.m, damper.k, damper.c)"
        if isinstance(damper, LinearTMD)
        else "the damper parameters (damper.me, damper.Re, damper.mu)"
    )
    return f"the state grew without bound although dt and the load are moderate: check {what}"


def _as_record(load, dt: float | None) -> LoadRecord:
    if isinstance(load, LoadRecord):
        return load
    f0 = np.asarray(load, dtype=float)
    if f0.ndim != 1:
        raise InputError(f"load must be a LoadRecord or a 1-D array of f0 samples (N); got shape {f0.shape}")
    if dt is None:
        raise InputError("dt is required when the load is a plain array")
    check_range("dt", dt, 0, lo_open=True, unit="s")
    return LoadRecord(t=dt * np.arange(f0.size), f0=f0, label="user array", synthetic=False, meta={})


def simulate(
    blade: BladeModal,
    damper: RollerDamper | LinearTMD | None,
    load: LoadRecord | np.ndarray,
    *,
    dt: float | None = None,
    t_end: float | None = None,
    friction: str = "sign",
    eps: float | None = None,
    initial: np.ndarray | None = None,
    backend: str = "compiled",
    label: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    allow_coarse_dt: bool = False,
    design_checked: bool = False,
) -> SimulationResult:
    """Simulate the blade (``damper=None``), the blade–roller or the blade–TMD system by fixed-step RK4.

    Parameters
    ----------
    blade : BladeModal
        The blade.
    damper : RollerDamper, LinearTMD or None
        The roller (model ``blade_roller``), a linear tuned mass damper (model ``blade_tmd``, states q, z and
        their rates; `friction` and `eps` do not apply to it), or None: the uncontrolled blade (model ``blade``).
    load : LoadRecord or array
        Edgewise modal load f0 (N) sampled at t0, t0 + dt, …; an array needs `dt`.
    dt, t_end : float, optional
        Time step and duration (s); default from the record, which must hold round(t_end/dt) + 1 samples.
    friction : {"sign", "smooth"}
        sign(θ̇) exactly (eq. 18) or tanh(θ̇/ε).
    eps : float, optional
        ε of the smooth friction (rad/s); default: the model's own (``eps_default`` in its manifest,
        reasoned in derive/blade_roller.py).
    initial : array, optional
        Initial state in manifest order (default: at rest, zeros).
    backend : {"compiled", "vm"}
        Compiled C from the cache, or CasADi's VM.
    progress : callable, optional
        Called as ``progress(done_chunks, n_chunks)``: with 0 done at the start, then after each chunk
        (`rollersim.core.progress.Progress`).
    allow_coarse_dt : bool
        Accept a dt beyond RK4's accuracy bound (`RK4_ACCURACY`), with a warning; the stability bound
        still holds. Only for studies of the integrator itself.
    design_checked : bool
        The caller has already run `rollersim.blade.plausibility.check_design` on (blade, damper) (the CLI does,
        before it generates its load), so that its warnings are not repeated; by default simulate runs it.

    Raises
    ------
    InputError
        A bad input, a design that cannot be built or cannot work (`rollersim.blade.plausibility.check_design`), a dt
        beyond RK4's accuracy (or stability) bound, a load that would bend the blade beyond its length, or a
        record that needs more memory than the machine has.

    Warns
    -----
    RuntimeWarning
        An unusual design (`rollersim.blade.plausibility.check_design`, one line per field), or a roller that swung
        further than its track's arc that fits in the blade (`rollersim.blade.plausibility.track_arc`).
    DivergedError
        The state became non-finite; the message gives the time and the likely cause.
    """
    record = _as_record(load, dt)
    dt = record.dt if dt is None else check_range("dt", dt, 0, lo_open=True, unit="s")
    if t_end is None:
        t_end = record.t_end - record.t[0]
    check_range("t_end", t_end, dt, unit="s")
    n_steps = round(t_end / dt)
    record.check_matches(dt, n_steps)
    if backend not in ("compiled", "vm"):
        raise InputError(f"backend = {backend!r}; allowed: 'compiled', 'vm'")
    if friction not in ("sign", "smooth"):
        raise InputError(f"friction = {friction!r}; allowed: 'sign', 'smooth'")
    if eps is not None:
        check_range("eps", eps, 0, lo_open=True, unit="rad/s")

    tmd = isinstance(damper, LinearTMD)
    model = load_model("blade" if damper is None else "blade_tmd" if tmd else "blade_roller")
    variant = "smooth" if (friction == "smooth" and damper is not None and not tmd) else ""
    if eps is None:
        eps = model.manifest["derivation"]["options"].get("eps_default")  # None for models without ε
    values = parameter_values(blade, damper, eps)
    p = np.array([values[name] for name in model.param_names])
    check_time_step(model, p, dt, variant, allow_coarse_dt=allow_coarse_dt)
    _check_plausible(blade, damper, record, design_checked=design_checked)

    nx = len(model.state_names)
    x0 = np.zeros(nx) if initial is None else np.asarray(initial, dtype=float)
    if x0.shape != (nx,):
        raise InputError(f"initial must hold {nx} values ({', '.join(model.state_names)}); got {x0.shape}")
    check_finite("initial", x0)

    n_values = (n_steps + CHUNK + 1) * (nx + 1)
    check_memory(
        f"{t_end:g} s at dt = {dt:g} s ({n_steps + 1} samples)",
        n_values * BYTES_PER_SAMPLE_VALUE,
        "shorten the record or raise dt",
    )
    try:
        X, used = run_rk4(model, variant, x0, record.f0, float(record.t[0]), dt, p, backend=backend, progress=progress)
    except DivergedError as exc:
        raise DivergedError(exc.t, _divergence_cause(blade, damper, record, dt, model, p, variant)) from None
    result = SimulationResult(
        t=record.t,  # read-only, shared with the record
        states=dict(zip(model.state_names, X, strict=True)),
        load=record,
        model=model.name,
        backend=used,
        params={name: float(v) for name, v in zip(model.param_names, p, strict=True)},
        label=label or ("uncontrolled" if damper is None else "controlled"),
        units=model.units(),
    )
    if damper is not None and not tmd:
        _check_swing(blade, damper, result)
    return result
