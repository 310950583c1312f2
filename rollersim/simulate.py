"""`simulate`: the blade with or without its roller damper over a load record, and its result."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from rollersim.analysis import fourier_amplitude, response_stats
from rollersim.artefacts import Model, load_model
from rollersim.integrate import run_rk4
from rollersim.loads import LoadRecord
from rollersim.params import BladeModal, RollerDamper, parameter_values
from rollersim.validation import InputError, check_finite, check_range

#: RK4 is stable on the imaginary axis for |λ dt| < 2√2.
RK4_STABILITY = 2 * math.sqrt(2)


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

    def to_xarray(self):
        """An `xarray.Dataset` with every state and the load on coordinate ``t``, units in attributes."""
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
        return xr.Dataset(data, coords={"t": ("t", self.t, {"units": "s"})}, attrs=attrs)


@functools.cache
def _linearisation(model: Model, variant: str) -> ca.Function:
    """∂ẋ/∂x, for the time-step check (sign(θ̇) has zero derivative; tanh(θ̇/ε) a stiff one, 1/ε)."""
    f = model.function("xdot", variant)
    x, u = ca.SX.sym("x", f.size1_in(0)), ca.SX.sym("u", f.size1_in(1))
    t, p = ca.SX.sym("t"), ca.SX.sym("p", f.size1_in(3))
    return ca.Function("lin", [x, u, t, p], [ca.jacobian(f(x, u, t, p), x)])


def max_frequency(model: Model, p: np.ndarray, variant: str = "") -> float:
    """Largest |eigenvalue| (rad/s) of the model linearised at rest (x = 0, zero load, t = 0)."""
    A = np.asarray(_linearisation(model, variant)(np.zeros(len(model.state_names)), 0.0, 0.0, p))
    return float(np.max(np.abs(np.linalg.eigvals(A))))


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
    damper: RollerDamper | None,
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
) -> SimulationResult:
    """Simulate the blade (``damper=None``) or the blade–roller system by fixed-step RK4.

    Parameters
    ----------
    blade : BladeModal
        The blade.
    damper : RollerDamper or None
        The roller; None simulates the uncontrolled blade (model ``blade``).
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
        Called as progress(done_chunks, n_chunks).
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

    model = load_model("blade" if damper is None else "blade_roller")
    variant = "smooth" if (friction == "smooth" and damper is not None) else ""
    if eps is None:
        eps = model.manifest["derivation"]["options"].get("eps_default")  # None for models without ε
    values = parameter_values(blade, damper, eps)
    p = np.array([values[name] for name in model.param_names])
    omega_max = max_frequency(model, p, variant)
    if not dt < RK4_STABILITY / omega_max:
        why = " (dominated by tanh(θ̇/ε): a larger eps relaxes it)" if variant == "smooth" else ""
        raise InputError(
            f"dt = {dt:g} s is outside the allowed range (0, {RK4_STABILITY / omega_max:.4g}) s: "
            f"RK4 is unstable for dt·|λ| ≥ 2√2 and the model linearised at rest has "
            f"|λ|max = {omega_max:.4g} rad/s{why}"
        )

    nx = len(model.state_names)
    x0 = np.zeros(nx) if initial is None else np.asarray(initial, dtype=float)
    if x0.shape != (nx,):
        raise InputError(f"initial must hold {nx} values ({', '.join(model.state_names)}); got {x0.shape}")
    check_finite("initial", x0)

    X, used = run_rk4(model, variant, x0, record.f0, float(record.t[0]), dt, p, backend=backend, progress=progress)
    return SimulationResult(
        t=record.t,  # read-only, shared with the record
        states=dict(zip(model.state_names, X, strict=True)),
        load=record,
        model=model.name,
        backend=used,
        params={name: float(v) for name, v in zip(model.param_names, p, strict=True)},
        label=label or ("uncontrolled" if damper is None else "controlled"),
        units=model.units(),
    )
