"""The rotating blade with a roller damper (Zhang, Li, Nielsen, Basu, JSV 333, 2014, Section 3), as energies.

Three models come from this one module:

* ``blade_roller``: the 2-DOF blade–roller pendulum, states [q, θ, q̇, θ̇];
* ``blade``: the same blade without the damper (me = m = 0 and no θ), states [q, q̇], the reference σ_q,0
  of the reduction ratio (eq. 25);
* ``blade_tmd``: the same blade with a linear tuned mass damper instead of the roller (`blade_tmd_system`),
  states [q, z, q̇, ż], the alternative the roller is compared with.

Only kinematics, energies and generalised forces are written here; the equations of motion (eqs. 21–22)
follow from `derive.lagrange`. Signs are those of `shared/docs/equations-2dof.md`, which restores the minus
signs the PDF extraction lost. Azimuth of blade 1: Ψ = Ωt (eq. 1, j = 1).
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from derive.lagrange import LagrangianSystem, time_derivative
from derive.spec import ModelSpec, Quantity

SOURCE = "derive/blade_roller.py"

#: Default smoothing rate of the friction sign, ε in tanh(θ̇/ε) (rad/s). θ̇ of a tuned roller reaches
#: ~ωd·θmax ≈ 6.4 rad/s × 0.6 rad ≈ 4 rad/s (paper Fig. 11), so ε = 1e-3 rad/s smooths only the
#: reversal instants (|θ̇| < 3ε spans ~1e-3 s of a 1 s roller period) while keeping the RHS C¹ for
#: adaptive integrators and IPOPT.
EPS_DEFAULT = 1e-3

t = sp.Symbol("t", real=True)
q, theta = sp.symbols("q theta", real=True)
q_dot, theta_dot = sp.symbols("q_dot theta_dot", real=True)
f0 = sp.Symbol("f0", real=True)
m0, m1, m2, k0, c0 = sp.symbols("m0 m1 m2 k0 c0", real=True)
me, m, Re, a, b, x0 = sp.symbols("me m Re a b x0", real=True)
mu, Omega, g, eps = sp.symbols("mu Omega g eps", real=True)
z, z_dot = sp.symbols("z z_dot", real=True)
kt, ct = sp.symbols("kt ct", real=True)

Psi = Omega * t  # eq. (1), blade j = 1
phi = b * q  # eq. (3): blade slope at the damper, φ = Φ'(x0) q


def blade_kinetic_energy() -> sp.Expr:
    """Blade kinetic energy from eq. (10) integrated over the span (first line of eq. 13).

    ½∫μ(v2² + v3²) dx3 with v2 = −(Ωx3 + Φq̇), v3 = −ΩΦq and the modal integrals m0 = ∫μΦ²,
    m1 = ∫μx3Φ, m2 = ∫μx3².
    """
    return (
        sp.Rational(1, 2) * m0 * (q_dot**2 + Omega**2 * q**2) + m1 * Omega * q_dot + sp.Rational(1, 2) * Omega**2 * m2
    )


def roller_position() -> tuple[sp.Expr, sp.Expr]:
    """Position (X2, X3) of the equivalent pendulum mass in the fixed frame (eq. 11), X3 vertical (m).

    sin(Ψ + φ + θ) and cos(Ψ + φ + θ) are written by angle addition, which keeps the time-dependent
    trigonometry apart from the state-dependent one: the generated code then needs only sincos(Ωt) and
    sincos(bq + θ), half the transcendental calls of the compact form.
    """
    beta = phi + theta
    sin_sum = sp.sin(Psi) * sp.cos(beta) + sp.cos(Psi) * sp.sin(beta)  # sin(Ψ + β)
    cos_sum = sp.cos(Psi) * sp.cos(beta) - sp.sin(Psi) * sp.sin(beta)  # cos(Ψ + β)
    X2 = -x0 * sp.sin(Psi) - a * q * sp.cos(Psi) - Re * sin_sum
    X3 = x0 * sp.cos(Psi) - a * q * sp.sin(Psi) + Re * cos_sum
    return X2, X3


@cache
def roller_kinetic_energy() -> sp.Expr:
    """½ me (V2² + V3²), the velocity being the time derivative of eq. (11) (eqs. 7–8, 12).

    The equivalent mass me carries the roller's rotary inertia (eq. 8), so it enters T only.
    """
    V2, V3 = (time_derivative(X, (q, theta), (q_dot, theta_dot), t) for X in roller_position())
    # trigsimp folds sin²Ψ + cos²Ψ = 1, leaving eq. (13)'s compact form for Lagrange's equations: the
    # derived f is then ~4x smaller (~5 s once; unchanged models are not re-derived, see derive --check).
    return sp.Rational(1, 2) * me * sp.trigsimp(sp.expand(V2**2 + V3**2))


def friction_sign(rate: sp.Expr, smooth: bool) -> sp.Expr:
    """sign(θ̇) of eq. (18), exact or smoothed as tanh(θ̇/ε)."""
    return sp.tanh(rate / eps) if smooth else sp.sign(rate)


def normal_force() -> sp.Expr:
    """Normal force of the track on the roller, centrifugal part dominant (eq. 17), N."""
    return m * Re * theta_dot**2 + m * x0 * Omega**2 * sp.cos(phi + theta)


def blade_roller_system(smooth: bool) -> LagrangianSystem:
    """The 2-DOF system: T (eq. 13), U (eq. 14), F_q and F_θ (eq. 20, the reaction f_r of eq. 19 neglected)."""
    _, X3 = roller_position()
    T = blade_kinetic_energy() + roller_kinetic_energy()
    U = m * g * X3 + sp.Rational(1, 2) * k0 * q**2  # eq. (14): physical mass m in the potential
    F_q = f0 - c0 * q_dot  # eq. (20)
    F_theta = -mu * Re * normal_force() * friction_sign(theta_dot, smooth)  # eqs. (18), (20)
    return LagrangianSystem(
        name="blade_roller",
        t=t,
        q=(q, theta),
        qd=(q_dot, theta_dot),
        T=T,
        U=U,
        Q=(F_q, F_theta),
        params=(m0, m1, m2, k0, c0, me, m, Re, a, b, x0, mu, Omega, g, eps),
        inputs=(f0,),
    )


def tmd_position() -> tuple[sp.Expr, sp.Expr]:
    """Position (X2, X3) of the tuned mass in the fixed frame (m), X3 vertical, the frame of eq. (11).

    The mass sits on the deformed blade at x0 and slides by z along the section's edgewise axis, which the
    blade's slope φ = bq turns as it turns the roller's track (eq. 11): with the radial and edgewise unit
    vectors e_r = (−sin Ψ, cos Ψ) and e_e = (−cos Ψ, −sin Ψ) of eq. (11) (the blade point at x0 is
    x0 e_r + a q e_e), the mass is at x0 e_r + a q e_e + z (cos φ e_e − sin φ e_r). Nothing of the rotating
    frame is added by hand: the centrifugal softening −½ m Ω² z², the Coriolis terms and the centrifugal
    pull along the turned axis (m Ω² x0 b q z) all come out of ½ m |V|².
    """
    s_psi, c_psi, s_phi, c_phi = sp.sin(Psi), sp.cos(Psi), sp.sin(phi), sp.cos(phi)
    radial = x0 - z * s_phi  # along e_r
    edgewise = a * q + z * c_phi  # along e_e
    return -radial * s_psi - edgewise * c_psi, radial * c_psi - edgewise * s_psi


@cache
def tmd_kinetic_energy() -> sp.Expr:
    """½ m (V2² + V3²) of the tuned mass, V the time derivative of `tmd_position` (a point mass: no J)."""
    V2, V3 = (time_derivative(X, (q, z), (q_dot, z_dot), t) for X in tmd_position())
    square = sp.expand(V2**2 + V3**2)
    # sin² = 1 − cos² of Ψ and φ, expanded: the same fold as the roller's trigsimp, 8x faster on this sum.
    for angle in (Psi, phi):
        square = sp.expand(square.subs(sp.sin(angle) ** 2, 1 - sp.cos(angle) ** 2))
    return sp.Rational(1, 2) * m * square


def blade_tmd_system() -> LagrangianSystem:
    """The blade with a linear TMD: T (eq. 13's blade + the mass), U (eq. 14's form), F_q (eq. 20) and F_z.

    The spring kt and the dashpot ct act between the mass and the blade along z, the mass's coordinate
    relative to the blade: the spring's energy is ½ kt z² and the dashpot's generalised forces are
    (F_q, F_z) = (0, −ct ż) (virtual work −ct ż δz). Gravity acts on the mass as on the roller (m g X3).
    """
    _, X3 = tmd_position()
    return LagrangianSystem(
        name="blade_tmd",
        t=t,
        q=(q, z),
        qd=(q_dot, z_dot),
        T=blade_kinetic_energy() + tmd_kinetic_energy(),
        U=m * g * X3 + sp.Rational(1, 2) * k0 * q**2 + sp.Rational(1, 2) * kt * z**2,
        Q=(f0 - c0 * q_dot, -ct * z_dot),
        params=(m0, m1, m2, k0, c0, m, kt, ct, a, b, x0, Omega, g),
        inputs=(f0,),
    )


def blade_system() -> LagrangianSystem:
    """The blade alone: eq. (13) first line, eq. (14) with m = 0, F_q of eq. (20)."""
    return LagrangianSystem(
        name="blade",
        t=t,
        q=(q,),
        qd=(q_dot,),
        T=blade_kinetic_energy(),
        U=sp.Rational(1, 2) * k0 * q**2,
        Q=(f0 - c0 * q_dot,),
        params=(m0, m1, m2, k0, c0, Omega),
        inputs=(f0,),
    )


_Q = Quantity(q, "m", "edgewise tip displacement of blade 1, positive along -x2")
_QD = Quantity(q_dot, "m/s", "rate of q")
_THETA = Quantity(theta, "rad", "roller angle, clockwise from the deformed blade axis (0 = radially outward)")
_THETAD = Quantity(theta_dot, "rad/s", "rate of theta")
_F0 = Quantity(f0, "N", "edgewise modal load on the blade (turbulence, gravity, aerodynamic damping)")
_T = Quantity(t, "s", "time; azimuth of blade 1 is Omega*t")
_PARAMS = {
    "m0": Quantity(m0, "kg", "modal mass of the 1st edgewise mode, Phi(L) = 1"),
    "k0": Quantity(k0, "N/m", "modal stiffness incl. centrifugal stiffening (eq. 15)"),
    "c0": Quantity(c0, "N s/m", "modal viscous damping, 2 zeta0 m0 omega0"),
    "me": Quantity(me, "kg", "equivalent pendulum mass of the roller (eq. 8)"),
    "m": Quantity(m, "kg", "physical roller mass"),
    "Re": Quantity(Re, "m", "equivalent pendulum length R - r (eq. 8)"),
    "a": Quantity(a, "-", "mode shape at the damper, Phi(x0)"),
    "b": Quantity(b, "1/m", "mode slope at the damper, Phi'(x0)"),
    "x0": Quantity(x0, "m", "damper radius from the rotation axis (hub centre)"),
    "mu": Quantity(mu, "-", "rolling-friction coefficient"),
    "Omega": Quantity(Omega, "rad/s", "rotor speed, constant"),
    "g": Quantity(g, "m/s^2", "acceleration of gravity"),
    "eps": Quantity(eps, "rad/s", "smoothing rate of tanh(theta_dot/eps); used by *_smooth functions only"),
    "m_tmd": Quantity(m, "kg", "mass of the tuned mass damper"),
    "kt": Quantity(kt, "N/m", "spring stiffness of the tuned mass damper (before the centrifugal softening m Omega^2)"),
    "ct": Quantity(ct, "N s/m", "dashpot coefficient of the tuned mass damper"),
}
_Z = Quantity(z, "m", "TMD displacement from the blade point at x0 along the section's edgewise axis, positive as q")
_ZD = Quantity(z_dot, "m/s", "rate of z")


def models() -> list[ModelSpec]:
    """The models this module defines, ready for `derive.emit`."""
    blade_roller = ModelSpec(
        name="blade_roller",
        description="Rotating blade with roller damper, 2-DOF (Zhang et al. 2014, eqs. 10-22)",
        source=SOURCE,
        variants={"": blade_roller_system(smooth=False), "smooth": blade_roller_system(smooth=True)},
        states=(_Q, _THETA, _QD, _THETAD),
        inputs=(_F0,),
        time=_T,
        params=tuple(
            _PARAMS[k] for k in ("m0", "k0", "c0", "me", "m", "Re", "a", "b", "x0", "mu", "Omega", "g", "eps")
        ),
        options={"friction": {"": "sign(theta_dot)", "smooth": "tanh(theta_dot/eps)"}, "eps_default": EPS_DEFAULT},
    )
    blade = ModelSpec(
        name="blade",
        description="Rotating blade, 1st edgewise mode only, no damper (Zhang et al. 2014, eqs. 13-14, 20)",
        source=SOURCE,
        variants={"": blade_system()},
        states=(_Q, _QD),
        inputs=(_F0,),
        time=_T,
        params=tuple(_PARAMS[k] for k in ("m0", "k0", "c0", "Omega")),
    )
    blade_tmd = ModelSpec(
        name="blade_tmd",
        description="Rotating blade with a linear tuned mass damper, 2-DOF (blade: Zhang et al. 2014, eqs. 13-14, 20)",
        source=SOURCE,
        variants={"": blade_tmd_system()},
        states=(_Q, _Z, _QD, _ZD),
        inputs=(_F0,),
        time=_T,
        params=tuple(_PARAMS[k] for k in ("m0", "k0", "c0", "m_tmd", "kt", "ct", "a", "b", "x0", "Omega", "g")),
    )
    return [blade_roller, blade, blade_tmd]
