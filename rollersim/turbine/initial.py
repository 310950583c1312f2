"""The start of a coupled turbine run: the trimmed initial state at its static equilibrium, the dt check.

Initialisation (a reconstruction choice, README 'Modelling decisions'): the steady operating point of the rigid rotor
(`rollersim.turbine.coupled.operating_point`: region 2 from the torque law's balance with the steady BEM
torque at zero pitch, region 3 at the reference speed with constant power and the BEM trim pitch); the rotor
spins at that speed (q̇12 = Ω, q̇13 = N Ω), the blade modes are computed at it, the controller starts in its
steady state (DISCON's integrator start), φ0 at the in-loop BEM's fixed point, and the structure at its static
equilibrium at t = 0 (q̇ = 0, q̈ = 0 on every DOF but the rotor azimuth, solved by Newton). Gravity is
instantaneous at t = 0 (blade 1 up), so a small 1P transient remains, which the run simulates first and does
not write (`rollersim.turbine.run.T_SETTLE`).

`check_time_step` refuses a time step beyond RK4's bounds on the eigenvalues of the coupled turbine linearised
at that state (`linearised_eigenvalues`). Both use the Functions of `rollersim.turbine.step.static_functions`,
expanded into SX once per structure (`fast_static_functions`): p is their input, so every run of a structure,
and every lane of a batch (`rollersim.turbine.run.run_lanes`), shares them.
"""

from __future__ import annotations

import threading

import casadi as ca
import numpy as np

from rollersim.blade.simulate import check_rk4_step
from rollersim.turbine.bem import ConvergenceError
from rollersim.turbine.coupled import Coupled, generator_rate_coefficient
from rollersim.turbine.step import static_functions

#: Newton iterations of the static start (each followed by `_PHI_SWEEPS` induction sweeps), and its tolerance
#: on the accelerations (m/s², rad/s²), far below what a 1P transient of the blade produces. The NREL 5 MW
#: reaches 1e-13 to 6e-11 within the cap from 4 to 25 m/s, with and without rollers: a start that does not
#: reach the tolerance is reported, not run.
_NEWTON_ITERATIONS = 12
_PHI_SWEEPS = 20
_STATIC_TOL = 1e-9


def structure_key(c: Coupled) -> tuple:
    """What the Functions of a run depend on besides p: runs with the same key share them (and the compiled loop)."""
    # The wind's compile key: its grid and components (a field), its shear (a steady sheared wind).
    key = (c.model, c.variant, type(c.wind), c.wind.compile_key, c.bem.blade, c.bem.options, c.controller)
    return (*key, c.damper is None, c.aero_options)


_FAST: dict = {}
_FAST_LOCK = threading.Lock()


def fast_static_functions(c: Coupled) -> tuple[ca.Function, ca.Function, ca.Function, ca.Function]:
    """`static_functions` expanded into SX, and the φ0 update alone: ``(f, jac, aero_eq, phi)``, one set per structure.

    CasADi's VM ran the MX Functions of the static start in 68 ms (f) and 98 ms (jac) per call, 218 calls, ~8 s
    a run on a loaded machine, twice the loop of a 60-s run; expanded (2 s each, once) they take 3.7 and 21 ms,
    and ``phi(z, t, d, dt, p) -> φ0_next`` (the induction sweeps, without the accelerations) 1.8 ms. Same
    arithmetic, on the same inputs (checked: identical φ0 and Jacobian).
    """
    key = structure_key(c)
    with _FAST_LOCK:
        if key not in _FAST:
            f, jac, aero_eq = (fn.expand() for fn in static_functions(c))
            args = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
            phi = ca.Function("turbine_static_phi", args, [f(*args)[1]], f.name_in(), ["phi0_next"])
            _FAST[key] = (f, jac, aero_eq, phi)
        return _FAST[key]


def initial_state(c: Coupled, dt: float, t0: float = 0.0) -> np.ndarray:
    """The augmented state at the trimmed operating point (module docstring), static equilibrium at t0."""
    op = c.op
    z = np.zeros(c.nz)
    nx, m = c.nx, c.m
    st = c.bem.steady(op.wind_speed, op.rotor_speed, op.pitch)
    z[nx : nx + m] = np.tile(np.asarray(st.phi).ravel(), 3)
    z[nx + m : nx + m + 4] = c.controller.initial_state(c.controller.gear_ratio * op.rotor_speed, op.pitch)
    z[nx + m + 4 : nx + m + 7] = op.pitch
    # q12: rotor azimuth relative to the nacelle, spinning at the operating speed, blade 1 up at t0; the
    # generator at N times that speed; q13 (its angle) follows from the static drivetrain twist.
    gear = c.p[c.pidx("N_gear")]
    alpha = generator_rate_coefficient(c.model) * gear
    z[c.nq + c.names["q12"]] = op.rotor_speed
    z[c.nq + c.names["q13"]] = (gear - alpha) * op.rotor_speed
    f, jac, aero_eq, phi = fast_static_functions(c)
    d = c.wind.data(np.array([t0]))[:, 0]
    free = [i for i in range(c.nq) if i != c.names["q12"]]
    names = c.model.state_names
    for iteration in range(_NEWTON_ITERATIONS + 1):  # the last pass only checks the last step
        for _ in range(_PHI_SWEEPS):
            z[nx : nx + m] = np.asarray(phi(z, t0, d, dt, c.p)).ravel()
        acc = np.asarray(f(z, t0, d, dt, c.p)[0]).ravel()
        if not np.all(np.isfinite(acc[free])) or not np.all(np.isfinite(z)):
            raise ConvergenceError(_static_failure(c, "the accelerations are not finite", acc, free, names))
        if np.max(np.abs(acc[free])) < _STATIC_TOL:
            z[nx + m + 7 :] = np.asarray(aero_eq(z, t0, d, dt, c.p)).ravel()  # DBEMT, f_s, load history
            return z
        if iteration == _NEWTON_ITERATIONS:
            break
        J = np.asarray(jac(z, t0, d, dt, c.p)[0])[np.ix_(free, free)]
        try:
            z[free] -= np.linalg.solve(J, acc[free])
        except np.linalg.LinAlgError:  # singular or non-finite: no Newton step exists
            raise ConvergenceError(
                _static_failure(c, "the stiffness of the structure is singular there", acc, free, names)
            ) from None
    raise ConvergenceError(
        _static_failure(
            c,
            f"it is not reached in {_NEWTON_ITERATIONS} Newton iterations (tolerance {_STATIC_TOL:g})",
            acc,
            free,
            names,
        )
    )


def _static_failure(c: Coupled, why: str, acc: np.ndarray, free: list[int], names) -> str:
    """The message of a static start that failed: why, the worst DOF and its acceleration, the operating point."""
    worst = max(free, key=lambda i: abs(acc[i]) if np.isfinite(acc[i]) else np.inf)
    return (
        f"static start: no static equilibrium of the structure at V0 = {c.op.wind_speed:g} m/s, rotor speed "
        f"{c.op.rotor_speed:.4g} rad/s, pitch {np.degrees(c.op.pitch):.4g} deg: {why} (largest acceleration "
        f"{acc[worst]:.3g} on {names[worst]}); check the structure's masses and stiffnesses"
    )


def linearised_eigenvalues(c: Coupled, z: np.ndarray, t: float, dt: float) -> np.ndarray:
    """Eigenvalues (1/s) of the coupled structure + aerodynamics linearised at z (a, a', T_g, pitch frozen)."""
    _, jac, _, _ = fast_static_functions(c)
    d = c.wind.data(np.array([t]))[:, 0]
    A = np.asarray(jac(z, t, d, dt, c.p)[1])
    if not np.all(np.isfinite(A)):
        raise ConvergenceError(
            f"time-step check: the turbine linearised at V0 = {c.op.wind_speed:g} m/s has non-finite entries (the "
            "structure's masses or stiffnesses overflow); check them"
        )
    try:
        return np.linalg.eigvals(A)
    except np.linalg.LinAlgError:  # LAPACK's QR iteration did not converge (its own cap)
        raise ConvergenceError(
            f"time-step check: the eigenvalues of the turbine linearised at V0 = {c.op.wind_speed:g} m/s did not "
            "converge; check the structure's masses and stiffnesses"
        ) from None


def check_time_step(c: Coupled, z: np.ndarray, dt: float, *, allow_coarse_dt: bool = False) -> float:
    """Refuse a dt beyond RK4's stability bound, and beyond its accuracy bound unless `allow_coarse_dt`.

    The bounds of `rollersim.blade.simulate.check_time_step` (|λ|dt < 2√2 for every mode, |λ|dt ≤ 0.43 for the
    oscillatory ones), on the eigenvalues of the coupled turbine linearised at its initial state: structure,
    aerodynamic stiffness and damping (the BEM loads as functions of the state), controller and induction
    frozen. Returns the largest accurate dt (s).
    """
    lam = linearised_eigenvalues(c, z, 0.0, dt)
    return check_rk4_step(lam, dt, "the turbine linearised at its operating point", allow_coarse_dt=allow_coarse_dt)
