"""rollersim.turbine.step: the loose coupling of the loads and the structure (OpenFAST's glue code, InterpOrder 2)."""

import casadi as ca
import numpy as np
import pytest

from rollersim.turbine import step
from rollersim.turbine.coupled import build
from rollersim.turbine.initial import initial_state
from rollersim.turbine.unsteady import AeroOptions


@pytest.mark.parametrize("s", [0.0, 0.5, 1.0, 0.3])
def test_load_extrapolation_is_the_quadratic_through_the_last_three_step_starts(s):
    # Any quadratic Q(t) sampled at t_k, t_k − dt, t_k − 2 dt is reproduced at t_k + s dt (to rounding).
    coef = np.array([0.7, -1.9, 2.3])
    Q = np.polyval(coef, np.array([0.0, -1.0, -2.0]))
    w = step._extrapolation_weights(s)
    assert np.dot(w, Q) == pytest.approx(np.polyval(coef, s), abs=1e-14)


@pytest.fixture(scope="module")
def released():
    """turbine13 at 8 m/s (region 2: the pitch stays at 0), blade 1 released from q_e + 0.3 m; VM Functions."""
    options = AeroOptions("frozen", "off", 4.0, False, False)
    c = build(8.0, aero_options=options)
    z = initial_state(c, 0.01)
    z[c.names["qe1"]] += 0.3
    return c, z


def _induction(c, z, d):
    """The step start's inflow inputs and a, a' of the step's induction update at z."""
    x, phi0, _, pitch = c.split(z)
    _, Om, *_ = c.model.function("rotor")(x, 0.0, c.unpack(c.p)[0])
    kin = step._kinematics_function(c)(x, 0.0, c.p, np.concatenate([pitch, np.zeros(3)]))
    w = step._relative(c, None, kin, d)
    vx0, vy0 = step._inflow(c, kin, Om, c.p, w)
    _, a, ap = step._induction_fn(c.bem)(phi0, vx0, vy0, pitch)
    return kin, vx0, vy0, a, ap


def _tight_step(c, z, d, dt, coef, un, ut):
    """One RK4 step whose four stages evaluate the loads at their own states: the tight-coupling reference.

    The controller's torque is that of the step's start and the induced velocities un, ut are given, as in
    the loose step with them held; the pitch is held (region 2).
    """
    x, _, xc, pitch = c.split(z)
    _, _, wg, _, _ = c.model.function("rotor")(x, 0.0, c.unpack(c.p)[0])
    _, Tg, _ = c.controller.step_function()(xc, wg, dt)
    rhs = step._rhs_function(c, False)

    def f(xs):
        return np.asarray(rhs(xs, 0.0, d, pitch, Tg, un, ut, c.p, coef)).ravel()

    x = np.asarray(x).ravel()
    k1 = f(x)
    k2 = f(x + dt / 2 * k1)
    k3 = f(x + dt / 2 * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def test_loose_coupling_error_is_fourth_order_in_a_step(released, monkeypatch):
    # The loads over a step are the quadratic through those of its start and the two before: their error is
    # O(dt³), so a step's state differs from the tight RK4 (loads at every stage's own state) by O(dt⁴), and
    # halving dt divides the difference by 16. The induced velocities are held at the released state's (the
    # induction is a state updated once per step and held over it by either scheme, which would add its own
    # O(dt²) difference). The release at t = 0 breaks the history (its loads are the unreleased state's);
    # 0.4 s of loose steps of the same dt let that start-up decay (the history's own modes shrink by a
    # factor of 10 or more a step) before the step is compared.
    c, z0 = released
    d = c.wind.data(np.array([0.0]))[:, 0]
    _, vx0, vy0, a, ap = _induction(c, z0, d)
    un, ut = np.asarray(a * vx0).ravel(), np.asarray(ap * vy0).ravel()
    monkeypatch.setattr(step, "_induced", lambda *args: (ca.MX(ca.DM(un)), ca.MX(ca.DM(ut))))
    coef = np.asarray(c.model.function("coeffs", c.variant)(c.unpack(c.p)[0])).ravel()
    f = step._step_function(c)
    gaps = []
    for dt in (0.02, 0.01, 0.005):
        z = z0.copy()
        for _ in range(round(0.4 / dt)):
            z = np.asarray(f(z, d, 0.0, dt, c.p, coef)).ravel()
        loose = np.asarray(f(z, d, 0.0, dt, c.p, coef)).ravel()[: c.nx]
        tight = _tight_step(c, z, d, dt, coef, un, ut)
        gaps.append(np.max(np.abs(loose - tight)[c.nq :]))  # the rates, where the loads act first
    orders = np.log2(np.array(gaps[:-1]) / np.array(gaps[1:]))
    # 4 in the limit; 3.5 leaves room for the next term of the series at dt = 0.02 s (ω dt = 0.14 for the
    # 1.1-Hz edge mode), well above the 3 that a linear extrapolation (InterpOrder 1) would give.
    assert np.all(orders > 3.5), (gaps, orders)


def test_the_history_of_a_steady_start_is_the_loads_there(released):
    # The initial state carries the loads of its own start twice (a steady past), so the first step's
    # extrapolation is flat: its loads equal the static state's.
    c, _ = released
    z = initial_state(c, 0.01)
    Q1, Q2 = (np.asarray(v) for v in c.split_loads(z))
    assert np.array_equal(Q1, Q2)
    pitch = c.split(z)[3]
    d = c.wind.data(np.array([0.0]))[:, 0]
    kin, vx0, vy0, a, ap = _induction(c, z, d)
    w = step._relative(c, None, kin, d)
    Q = step._loads_function(c, False)(*kin, *w, pitch, a * vx0, ap * vy0, c.p)[0]
    Q = np.asarray(ca.DM(Q)).ravel()[list(c.loaded)]
    # The static start solved the induction to convergence: one more Newton update moves φ0 by ~1e-12.
    assert np.allclose(Q1, Q, rtol=1e-9, atol=1e-6 * np.max(np.abs(Q)))
