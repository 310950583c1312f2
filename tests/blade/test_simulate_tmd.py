"""The blade with a linear TMD (model ``blade_tmd``, `rollersim.blade.params.LinearTMD`) against Den Hartog's
closed-form optimum at rest and against its own energy balance in rotation, through `simulate`."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from rollersim.blade import params
from rollersim.blade.simulate import simulate
from rollersim.core.artefacts import load_model
from rollersim.core.validation import InputError
from rollersim.loads.record import LoadRecord
from rollersim.loads.synthetic import synthetic_load

MASS_RATIO = 0.1  # m/m0: μ = m a²/m0 ≈ 0.03 at x0 = 45 m, peaks broad enough for a 0.0005-wide frequency grid


def _pvec(model, blade, damper):
    values = params.parameter_values(blade, damper, None)
    return np.array([values[name] for name in model.param_names])


def _at_rest_undamped() -> params.BladeModal:
    """Den Hartog's primary: the paper's blade at Ω = 0, undamped (ζ0 = 0), without gravity."""
    return dataclasses.replace(params.paper(), Omega=0.0, zeta0=0.0, g=0.0)


def _frf(blade, damper, ratios):
    """|q| k0 / |f0| of the generated model linearised at rest, at ω = ratios · ωp (Den Hartog's x1/x_st)."""
    model = load_model("blade_tmd")
    f = model.function("xdot")
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 1)
    p = _pvec(model, blade, damper)
    lin = ca.Function("lin", [x, u], [ca.jacobian(f(x, u, 0.0, p), x), ca.jacobian(f(x, u, 0.0, p), u)])
    A, B = (np.asarray(m) for m in lin(np.zeros(4), 0.0))
    omega_p = math.sqrt(blade.k0 / blade.m0)
    iq = model.state_names.index("q")
    out = np.empty(len(ratios))
    for i, r in enumerate(ratios):
        H = np.linalg.solve(1j * r * omega_p * np.eye(4) - A, B[:, 0])
        out[i] = abs(H[iq]) * blade.k0
    return out


def test_den_hartog_tuning_numbers():
    blade = params.paper()
    tmd = params.LinearTMD.from_den_hartog(blade, 0.02)
    mu = 0.02 * blade.a**2
    omega_p = math.sqrt(blade.k0 / blade.m0 - blade.Omega**2)
    # In operation the damper alone vibrates at ωp/(1 + μ), its dashpot c = 2 m ωp √(3μ/(8(1 + μ)³)).
    assert tmd.omega_t(blade.Omega) == pytest.approx(omega_p / (1 + mu), rel=1e-12)
    assert tmd.c == pytest.approx(2 * tmd.m * omega_p * math.sqrt(3 * mu / (8 * (1 + mu) ** 3)), rel=1e-12)
    assert tmd.damping_ratio(blade.Omega) == pytest.approx(math.sqrt(3 * mu / (8 * (1 + mu))), rel=1e-12)
    assert tmd.k == pytest.approx(tmd.m * (tmd.omega_t(blade.Omega) ** 2 + blade.Omega**2), rel=1e-12)
    assert tmd.notes["tuning"] == "den_hartog"


def test_fixed_points_are_den_hartogs_at_equal_height():
    # Den Hartog: every damping's curve passes through two fixed points; at f = 1/(1 + μ) both stand at
    # √(1 + 2/μ), at g² = (1 ∓ √(μ/(2 + μ)))/(1 + μ). Exact for the linear 2-DOF system, so only roundoff and
    # the solve's conditioning (a few 1e-12) separate the model from it; 1e-9 leaves margin.
    blade = _at_rest_undamped()
    base = params.LinearTMD.from_den_hartog(blade, MASS_RATIO)
    mu = base.notes["mu_eff"]
    g = np.sqrt((1 + np.array([-1, 1]) * math.sqrt(mu / (2 + mu))) / (1 + mu))
    for scale in (0.1, 1.0, 5.0):
        tmd = dataclasses.replace(base, c=base.c * scale)
        assert _frf(blade, tmd, g) == pytest.approx(math.sqrt(1 + 2 / mu), rel=1e-9)
    # Mistuned, the points part: the comparison can fail.
    off = dataclasses.replace(base, k=base.k * 1.05**2)
    low, high = _frf(blade, off, g)
    assert abs(low - high) > 0.1 * low


def test_den_hartog_damping_is_the_optimum():
    blade = _at_rest_undamped()
    ratios = np.linspace(0.8, 1.2, 801)
    best = params.LinearTMD.from_den_hartog(blade, MASS_RATIO)
    mu = best.notes["mu_eff"]
    peak = _frf(blade, best, ratios).max()
    # Den Hartog's damping puts the curve's maxima at (near) the fixed points: his optimum, whose peak the exact
    # H∞ optimum undercuts by under 0.5 % at μ ≤ 0.1 (Nishihara & Asami, J. Vib. Acoust. 124, 2002); 1 % also
    # covers the 0.0005 ωp grid.
    assert peak == pytest.approx(math.sqrt(1 + 2 / mu), rel=1e-2)
    for change in ({"c": best.c * 0.6}, {"c": best.c * 1.6}, {"k": best.k * 0.95**2}, {"k": best.k * 1.05**2}):
        assert _frf(blade, dataclasses.replace(best, **change), ratios).max() > 1.03 * peak, change


def test_energy_balance_in_rotation():
    # The Jacobi integral h = Σ q̇ ∂L/∂q̇ − L of the rotating system changes by the power of the non-conservative
    # forces plus −∂L/∂t (gravity's once-per-revolution work): dh/dt = f0 q̇ − c0 q̇² − ct ż² − ∂L/∂t.
    blade = params.paper()  # rated Ω, gravity on, ζ0 = 0.005
    tmd = params.LinearTMD.from_den_hartog(blade, 0.02)
    dt = 0.002
    # RK4 drives the model with the load interpolated linearly between its samples. The load here is smooth
    # (near-resonant, 1P and a mean) sampled every 2 dt and interpolated at the odd samples, so that its kinks
    # fall on the ends of Simpson's panels below: within each panel the power is smooth.
    t = dt * np.arange(10001)
    coarse = t[::2]
    smooth = 1.2e4 + 3e3 * np.sin(0.97 * blade.omega0 * coarse) + 2e3 * np.sin(blade.Omega * coarse + 0.3)
    load = LoadRecord(t=t, f0=np.interp(t, coarse, smooth), label="sines", synthetic=False, meta={})
    res = simulate(blade, tmd, load)
    model = load_model("blade_tmd")
    p = _pvec(model, blade, tmd)
    X = np.vstack([res.states[n] for n in model.state_names])
    energy = model.function("energy").map(X.shape[1])
    t = res.t[None, :]
    h = np.asarray(energy(X, t, np.repeat(p[:, None], X.shape[1], 1))[2]).ravel()
    step = 1e-5  # central difference of L in t at fixed x: error ~ step² ω² L, far below the balance's
    L_plus, L_minus = (
        np.asarray(energy(X, t + s, np.repeat(p[:, None], X.shape[1], 1))[0])
        - np.asarray(energy(X, t + s, np.repeat(p[:, None], X.shape[1], 1))[1])
        for s in (step, -step)
    )
    dL_dt = ((L_plus - L_minus) / (2 * step)).ravel()
    q_dot, z_dot = res.states["q_dot"], res.states["z_dot"]
    dissipated = blade.c0 * q_dot**2 + tmd.c * z_dot**2
    power = load.f0 * q_dot - dissipated - dL_dt
    # Simpson's rule on the RK4 samples (even number of intervals).
    n = (len(power) - 1) // 2 * 2
    w = np.ones(n + 1)
    w[1:-1:2], w[2:-1:2] = 4, 2
    work = dt / 3 * np.sum(w * power[: n + 1])
    damper_work = dt / 3 * np.sum(w * tmd.c * z_dot[: n + 1] ** 2)
    # RK4 at ω dt ≈ 0.013 (local error ~ (ω dt)⁵) and Simpson's rule on smooth panels (~ (ω dt)⁴ / 180) both
    # err by ~1e-9 of the work (measured: 1.2e-4 J of the damper's 9.7e4 J). 1e-6 of the damper's dissipation is
    # far above that and far below a missing or wrong force term (the damper's work itself, 1e6 times larger).
    assert h[n] - h[0] == pytest.approx(work, abs=1e-6 * damper_work)
    assert damper_work > 0.01 * abs(work)  # the damper works: the check is not of a silent damper


def test_simulate_runs_the_tmd_and_reduces_the_response():
    blade = params.paper()
    load = synthetic_load(120.0, 0.01, omega0=blade.omega0, Omega=blade.Omega, seed=0)
    tmd = params.LinearTMD.from_den_hartog(blade, 0.02)
    controlled, uncontrolled = simulate(blade, tmd, load), simulate(blade, None, load)
    assert controlled.model == "blade_tmd"
    assert controlled.theta is None
    assert controlled.rotations is None
    assert set(controlled.states) == {"q", "z", "q_dot", "z_dot"}
    # A tuned TMD of 2 % of the modal mass damps the resonant part of the synthetic load: σ_q drops.
    assert controlled.stats("q")["std"] < 0.95 * uncontrolled.stats("q")["std"]
    ds = controlled.to_xarray()
    assert ds.attrs["p_kt"] == tmd.k
    assert "theta_max_abs" not in ds.attrs


def test_bad_tmd_inputs_name_the_field():
    blade = params.paper()
    with pytest.raises(InputError, match=r"damper\.k"):
        params.LinearTMD(m=26.0, k=-1.0, c=10.0)
    with pytest.raises(InputError, match=r"damper\.c"):
        params.LinearTMD(m=26.0, k=1e3, c=-1.0)
    with pytest.raises(InputError, match=r"damper\.mass_ratio"):
        params.LinearTMD.from_den_hartog(blade, 0.0)
    soft = params.LinearTMD(m=26.0, k=0.5 * 26.0 * blade.Omega**2, c=10.0)  # below the centrifugal softening
    with pytest.raises(InputError, match=r"damper\.k"):
        soft.omega_t(blade.Omega)
    load = LoadRecord(t=0.01 * np.arange(101), f0=np.zeros(101), label="zero", synthetic=False, meta={})
    with pytest.raises(InputError, match=r"p\.kt"):
        simulate(blade, soft, load)
    heavy = params.LinearTMD(m=2000.0, k=2000.0 * (blade.omega0**2 + blade.Omega**2), c=1e3)  # > 10 % of 17.6 t
    with pytest.raises(InputError, match=r"damper\.m"):
        simulate(blade, heavy, load)
