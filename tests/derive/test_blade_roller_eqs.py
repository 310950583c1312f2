"""The derived blade–roller equations against the paper's eqs. (13), (14), (21), (22) as restated, with every
sign restored, in shared/docs/equations-2dof.md. The derivation starts from T, U and the generalised forces;
eqs. (21)–(22) appear only here, as the check."""

import pytest
import sympy as sp

from derive import blade_roller as br
from derive.blade_roller import (
    Omega,
    Re,
    a,
    b,
    c0,
    eps,
    f0,
    g,
    k0,
    m,
    m0,
    m1,
    m2,
    me,
    mu,
    q,
    q_dot,
    t,
    theta,
    theta_dot,
    x0,
)
from derive.lagrange import equations_of_motion

# The residual's acceleration symbols, as EquationsOfMotion.residual names them.
q_ddot = sp.Symbol("q_ddot", real=True)
theta_ddot = sp.Symbol("theta_ddot", real=True)
beta = b * q + theta  # bq + θ
Psi = Omega * t  # blade 1


def is_zero(expr):
    return sp.simplify(sp.expand_trig(sp.expand(expr))) == 0


def eq21_lhs():
    """Eq. (21), left-hand side."""
    return (
        (m0 + me * (a**2 + Re**2 * b**2)) * q_ddot
        + me * Re**2 * b * theta_ddot
        + c0 * q_dot
        + (k0 - Omega**2 * (m0 + me * a**2)) * q
        + me * Re * (2 * a * b * q_ddot + a * theta_ddot - a * b * Omega**2 * q) * sp.cos(beta)
        - me
        * Re
        * ((a - b * x0) * Omega**2 + 2 * a * Omega * theta_dot + a * (b * q_dot + theta_dot) ** 2)
        * sp.sin(beta)
        - m * g * (a * sp.sin(Omega * t) + b * Re * sp.sin(Omega * t + beta))
    )


def eq22_lhs(sign):
    """Eq. (22), left-hand side, with `sign` standing for sign(θ̇) (or its smoothed form)."""
    return (
        me * Re * b * q_ddot
        + me * Re * theta_ddot
        + mu * (m * Re * theta_dot**2 + m * x0 * Omega**2 * sp.cos(beta)) * sign
        + me * a * (q_ddot - Omega**2 * q) * sp.cos(beta)
        + me * (2 * a * Omega * q_dot + Omega**2 * x0) * sp.sin(beta)
        - m * g * sp.sin(Omega * t + beta)
    )


@pytest.fixture(scope="module")
def eom_sign():
    return equations_of_motion(br.blade_roller_system(smooth=False))


@pytest.fixture(scope="module")
def eom_smooth():
    return equations_of_motion(br.blade_roller_system(smooth=True))


def test_residual_symbols(eom_sign):
    assert {q_ddot, theta_ddot} <= eom_sign.residual.free_symbols
    assert eom_sign.residual.shape == (2, 1)


def test_eq21(eom_sign):
    assert is_zero(eom_sign.residual[0] - (eq21_lhs() - f0))


def test_eq22(eom_sign):
    # The θ Lagrange equation is Re × eq. (22).
    assert is_zero(eom_sign.residual[1] - Re * eq22_lhs(sp.sign(theta_dot)))


def test_smooth_variant_eq21_eq22(eom_smooth):
    assert is_zero(eom_smooth.residual[0] - (eq21_lhs() - f0))
    assert is_zero(eom_smooth.residual[1] - Re * eq22_lhs(sp.tanh(theta_dot / eps)))
    assert eom_smooth.f.has(eps)
    assert not eom_smooth.f.has(sp.sign)


def nonzero_somewhere(expr):
    """A cheap proof of non-zeroness: the value at one generic point (simplify is slow on nonzero input)."""
    point = {s: sp.Rational(k + 2, 7) for k, s in enumerate(sorted(expr.free_symbols, key=str))}
    return abs(float(expr.subs(point))) > 1e-9


def test_check_detects_a_wrong_sign(eom_sign, eom_smooth):
    # The comparison can fail: flipping the Coriolis term 2aΩq̇ of eq. (22) leaves a nonzero residual ...
    wrong = eq22_lhs(sp.sign(theta_dot)) - 4 * me * a * Omega * q_dot * sp.sin(beta)
    assert nonzero_somewhere(eom_sign.residual[1] - Re * wrong)
    assert nonzero_somewhere(eom_sign.residual[0] - (eq21_lhs().subs(m, 2 * m) - f0))
    # ... and using sign where the smooth model has tanh is caught too.
    assert nonzero_somewhere(eom_smooth.residual[1] - Re * eq22_lhs(sp.sign(theta_dot)))


def test_mass_matrix_symmetric_and_state_dependent(eom_sign, eom_smooth):
    M = eom_sign.M
    assert sp.simplify(M - M.T) == sp.zeros(2, 2)
    assert M == eom_smooth.M  # the variants differ by friction only
    assert M.free_symbols == {m0, me, Re, a, b, q, theta}


def test_roller_kinetic_energy_is_eq13_bracket():
    bracket = (
        (x0 * Omega + a * q_dot) ** 2
        + a**2 * q**2 * Omega**2
        + Re**2 * (Omega + b * q_dot + theta_dot) ** 2
        + 2
        * Re
        * (Omega + b * q_dot + theta_dot)
        * ((x0 * Omega + a * q_dot) * sp.cos(beta) + a * q * Omega * sp.sin(beta))
    )
    assert is_zero(br.roller_kinetic_energy() - me * bracket / 2)
    assert not br.roller_kinetic_energy().has(t)  # sin²Ψ + cos²Ψ folded


def test_blade_kinetic_energy_is_eq13_first_line():
    expected = m0 * (q_dot**2 + Omega**2 * q**2) / 2 + m1 * Omega * q_dot + Omega**2 * m2 / 2
    assert sp.expand(br.blade_kinetic_energy() - expected) == 0
    T = br.blade_roller_system(smooth=False).T
    assert is_zero(T - br.blade_kinetic_energy() - br.roller_kinetic_energy())


def test_potential_energy_is_eq14():
    expected = m * g * (x0 * sp.cos(Psi) - a * q * sp.sin(Psi) + Re * sp.cos(Psi + beta)) + k0 * q**2 / 2
    assert is_zero(br.blade_roller_system(smooth=False).U - expected)


def test_roller_position_eq11():
    X2, X3 = br.roller_position()
    assert is_zero(X2 - (-x0 * sp.sin(Psi) - a * q * sp.cos(Psi) - Re * sp.sin(Psi + beta)))
    assert is_zero(X3 - (x0 * sp.cos(Psi) - a * q * sp.sin(Psi) + Re * sp.cos(Psi + beta)))


def test_generalised_forces_eq17_20():
    s = br.blade_roller_system(smooth=False)
    N = m * Re * theta_dot**2 + m * x0 * Omega**2 * sp.cos(beta)
    assert sp.expand(s.Q[0] - (f0 - c0 * q_dot)) == 0
    assert sp.expand(s.Q[1] - (-mu * Re * N * sp.sign(theta_dot))) == 0
    smooth = br.blade_roller_system(smooth=True)
    assert sp.expand(smooth.Q[1] - (-mu * Re * N * sp.tanh(theta_dot / eps))) == 0


def test_blade_model_is_eq21_without_roller():
    eom = equations_of_motion(br.blade_system())
    (residual,) = eom.residual
    no_roller = (eq21_lhs() - f0).subs({me: 0, m: 0})
    assert not no_roller.has(theta, theta_dot, theta_ddot)
    assert is_zero(residual - no_roller)
    assert sp.expand(residual - (m0 * q_ddot + c0 * q_dot + (k0 - Omega**2 * m0) * q - f0)) == 0


def test_small_angle_roller_frequency_eq24(eom_sign):
    # Blade clamped (q ≡ 0), gravity and friction off, linearised in θ: θ̈ = −(x0 Ω²/Re) θ, ωd² = x0Ω²/Re.
    clamp = {q: 0, q_dot: 0, g: 0, mu: 0}
    f1 = eom_sign.f[1].subs(clamp)
    stiffness = -sp.diff(f1, theta).subs({theta: 0, theta_dot: 0})
    assert sp.simplify(f1.subs({theta: 0, theta_dot: 0})) == 0
    assert sp.simplify(stiffness / eom_sign.M[1, 1].subs(clamp) - x0 * Omega**2 / Re) == 0


def test_models_cover_both_systems():
    specs = {s.name: s for s in br.models()}
    assert set(specs) == {"blade_roller", "blade", "blade_tmd"}
    roller = specs["blade_roller"]
    assert set(roller.variants) == {"", "smooth"}
    assert [s.name for s in roller.states] == ["q", "theta", "q_dot", "theta_dot"]
    assert [s.name for s in roller.inputs] == ["f0"]
    # m1 and m2 are left out of the parameter vector: they must not reach M or f.
    eom = equations_of_motion(roller.default)
    assert not (eom.M.free_symbols | eom.f.free_symbols) & {m1, m2}
    assert [s.name for s in specs["blade"].states] == ["q", "q_dot"]


def test_tmd_linearised_equations():
    # The blade with a TMD linearised at rest, derived by hand in the rotating frame: the mass m at
    # r = (x0 − z b q) e_r + (a q + z) e_e moves at ṙ + Ω × r, so ½ m |v|² holds ½ m Ω² ((a q + z)² + (x0 − z b q)²)
    # (centrifugal softening of both, and m Ω² x0 b q z from the pull along the turned axis) and
    # ½ m (a q̇ + ż)²; gravity forces once a revolution, m g sin(Ωt) (a, 1).
    eom = equations_of_motion(br.blade_tmd_system())
    rest = {q: 0, br.z: 0, q_dot: 0, br.z_dot: 0}
    coords = (q, br.z)
    M = eom.M.subs(rest)
    K = -sp.Matrix(2, 2, lambda i, j: sp.diff(eom.f[i], coords[j]).subs(rest))
    C = -sp.Matrix(2, 2, lambda i, j: sp.diff(eom.f[i], (q_dot, br.z_dot)[j]).subs(rest))
    assert sp.simplify(M - sp.Matrix([[m0 + m * a**2, m * a], [m * a, m]])) == sp.zeros(2)
    K_hand = sp.Matrix(
        [
            [k0 - Omega**2 * (m0 + m * a**2), m * Omega**2 * (b * x0 - a)],
            [m * Omega**2 * (b * x0 - a), br.kt - m * Omega**2],
        ]
    )
    assert sp.simplify(K.subs(g, 0) - K_hand) == sp.zeros(2)
    # Linear damping only: the dashpot on z and c0 on q (Coriolis terms cancel in the edgewise line).
    assert sp.simplify(C - sp.Matrix([[c0, 0], [0, br.ct]])) == sp.zeros(2)
    force = eom.f.subs(rest)
    assert sp.simplify(force - sp.Matrix([f0 + m * g * a * sp.sin(Psi), m * g * sp.sin(Psi)])) == sp.zeros(2, 1)
