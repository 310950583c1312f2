"""The turbine models derived from their energies (derive/turbine.py → generated/turbine13, turbine16, turbine16_tmd).

* locked to one blade at constant rotor speed, turbine16 is the 2-DOF blade–roller model (eqs. 21–22);
* turbine16_tmd's energies are turbine13's plus terms proportional to the TMD mass (and the springs), and locked
  to one blade at constant rotor speed they are the 2-DOF ``blade_tmd`` model's to second order (exact, SymPy);
* with only the TMDs' dashpots dissipating, the energy lost in a free decay in rotation is their dissipation;
* M is symmetric positive definite at random states;
* with aerodynamics, damping, friction and control off and the rotor free, the Jacobi integral is conserved;
* the station kinematics (the aerodynamics' virtual work) are those of T: Σ∫μ JᵀJ = M at zero deflection,
  pitched and twisted; their velocities are the time derivatives of their positions (∂pos/∂q q̇ + ∂pos/∂pitch
  pitch rate) at pitched, twisted, deflected states;
* generated C, CasADi VM and SymPy lambdify agree.
"""

import functools
import shutil
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from numpy.polynomial import polynomial as npoly

from derive import turbine as tb
from derive.lambdified import lambdified
from rollersim.core.artefacts import CFunction, load_model

ROOT = Path(__file__).resolve().parents[2]
GENERATED = ROOT / "generated"
N = 1000
R_HUB, R_TIP = 1.5, 63.0  # NREL 5 MW, notes §10
# ElastoDyn mode shapes of the NREL 5 MW blade in the span fraction (notes §10), Φ(1) = 1.
FLAP = [0, 0, 0.0622, 1.7254, -3.2452, 4.7131, -2.2555]
EDGE = [0, 0, 0.3627, 2.5337, -3.5772, 2.376, -0.6952]
# Norm-wise agreement ‖a − b‖ ≤ RTOL ‖b‖ + FLOOR: the two sides evaluate differently ordered sums of
# terms up to ~1e7 (k q, Ω² J ψ̇) that cancel to the result, so a few ulps of the largest term over the
# result, times cond(M) ≲ 1e6 for solves; observed ≤ 1e-13. A wrong term is off by ≥ 1e-6 relative.
RTOL = 1e-12
FLOOR = 1e-9  # N, kg or m/s²: 1e-12 of the smallest entries of interest (~1e3 N, kg)


def blade_integrals(rng, n_nodes=48, twist=True):
    """Modal integrals of a random NREL-like blade by Gauss quadrature, and the quadrature itself.

    Returns the parameter dict (BLADE_INTEGRALS names) and the nodes r, weights w·μ, Φ_f, Φ_e, w_f, w_e, the
    structural twist tw (rad; zero without `twist`) and the station values s[1:] of each node (``s``).
    """
    L = R_TIP - R_HUB
    xi, wq = np.polynomial.legendre.leggauss(n_nodes)
    x = (xi + 1) / 2  # span fraction
    r = R_HUB + L * x
    # μ from ~700 kg/m at the root to ~10 kg/m at the tip, randomly reshaped (keeps the integrals consistent)
    mu = rng.uniform(500, 900) * (1 - x) ** rng.uniform(1.5, 3) + rng.uniform(5, 20)
    wmu = wq * L / 2 * mu
    shapes = {}
    for key, coef in (("f", FLAP), ("e", EDGE)):
        # Blend with x² (Φ(tip) = 1 kept): shapes between ElastoDyn's and a parabola.
        c = np.array(coef) * (1 - (alpha := rng.uniform(0, 0.3)))
        c[2] += alpha
        dphi = npoly.polyder(c) / L  # dΦ/dr
        w_int = npoly.polyint(npoly.polymul(dphi, dphi)) * L  # ∫₀ˣ Φ'² dr as a polynomial in x
        shapes[key] = (npoly.polyval(x, c), npoly.polyval(x, w_int), c)
    phi_f, w_f, cf_ = shapes["f"]
    phi_e, w_e, ce_ = shapes["e"]
    integral = lambda g: float(np.sum(wmu * g))  # noqa: E731
    # Twist falling from ~13° at the root to 0 at the tip like the NREL 5 MW's, randomly reshaped.
    tw = np.deg2rad(rng.uniform(8, 20)) * (1 - x) ** rng.uniform(1, 3) * twist
    c, sn = np.cos(tw), np.sin(tw)
    p = {
        "mb0": integral(1),
        "mb1": integral(r),
        "mb2": integral(r**2),
        "Sf_c": integral(phi_f * c),
        "Sf_s": integral(phi_f * sn),
        "Se_c": integral(phi_e * c),
        "Se_s": integral(phi_e * sn),
        "Sf1_c": integral(r * phi_f * c),
        "Sf1_s": integral(r * phi_f * sn),
        "Se1_c": integral(r * phi_e * c),
        "Se1_s": integral(r * phi_e * sn),
        "Cff2": integral(phi_f**2 * np.cos(2 * tw)),
        "Sff2": integral(phi_f**2 * np.sin(2 * tw)),
        "Cee2": integral(phi_e**2 * np.cos(2 * tw)),
        "See2": integral(phi_e**2 * np.sin(2 * tw)),
        "Cfe2": integral(phi_f * phi_e * np.cos(2 * tw)),
        "Sfe2": integral(phi_f * phi_e * np.sin(2 * tw)),
        "mff": integral(phi_f**2),
        "mee": integral(phi_e**2),
        "mfe": integral(phi_f * phi_e),
        "Gf1": integral(r * w_f),
        "Ge1": integral(r * w_e),
        "Gf0": integral(w_f),
        "Ge0": integral(w_e),
    }
    p["kf"] = p["mff"] * (2 * np.pi * rng.uniform(0.6, 0.75)) ** 2  # 1st flap ≈ 0.68 Hz
    p["ke"] = p["mee"] * (2 * np.pi * rng.uniform(1.0, 1.15)) ** 2  # 1st edge ≈ 1.09 Hz
    p["cf"] = 2 * 0.00477465 * np.sqrt(p["kf"] * p["mff"])
    p["ce"] = 2 * 0.00477465 * np.sqrt(p["ke"] * p["mee"])
    quad = {"r": r, "wmu": wmu, "phi_f": phi_f, "phi_e": phi_e, "w_f": w_f, "w_e": w_e, "c_f": cf_, "c_e": ce_}
    quad["tw"], quad["x"] = tw, x
    quad["s"] = np.column_stack([r, phi_f * c, phi_e * c, w_f, w_e, phi_f * sn, phi_e * sn])
    return p, quad


def turbine_params(rng, roller=True, scale=0.3, twist=True, tmd=False):
    """A random NREL 5 MW-like parameter set (notes §4, §10), each rigid-body value scaled by 1 ± scale.

    `roller` adds the damper's values (the roller's, and with `tmd` a TMD's spring and dashpot too: m is then
    the TMD's mass, tuned near the edgewise mode, 1.1 Hz, in operation).
    """
    s = lambda v: v * rng.uniform(1 - scale, 1 + scale)  # noqa: E731
    p, quad = blade_integrals(rng, twist=twist)
    # Tower-top Ritz mass and stiffness per plane (notes §4.3 [CALC]); 1 % damping, stiffness-proportional.
    M_pl = np.array([[8.559e4, -8.860e5], [-8.860e5, 1.1347e7]])
    K_pl = np.array([[5.052e6, -1.615e8], [-1.615e8, 8.047e9]])
    for pl in ("fa", "ss"):
        k = s(1.0)
        for ij, (i, j) in (("uu", (0, 0)), ("ut", (0, 1)), ("tt", (1, 1))):
            p[f"M{pl}_{ij}"] = M_pl[i, j] * k
            p[f"K{pl}_{ij}"] = K_pl[i, j] * k
            p[f"C{pl}_{ij}"] = K_pl[i, j] * k * 0.01 / (np.pi * 0.32)
    p |= {"Mtw_yaw": s(1e5), "Ktw_yaw": s(2.22e9), "Ctw_yaw": s(2e7), "m_top": s(1e4)}
    p |= {"m_nac": s(2.4e5), "x_nac": s(1.9), "z_nac": s(1.75)}
    p |= {"Ixx_nac": s(1e6), "Iyy_nac": s(2.6e6), "Izz_nac": s(1.74e6)}
    p |= {"m_hub": s(56780), "J_hub": s(115926), "J_gen": s(534.116), "N_gear": 97.0}
    p |= {"k_dt": s(8.67637e8), "c_dt": s(6.215e6), "overhang": s(5.0191), "z_sh": s(1.96256)}
    p |= {"tilt": np.deg2rad(rng.uniform(-8, 8)), "cone": np.deg2rad(rng.uniform(-5, 5)), "h_top": 87.6}
    p["g"] = 9.80665
    if roller:
        x0 = rng.uniform(20, 60)  # from the apex
        xf = (x0 - R_HUB) / (R_TIP - R_HUB)
        p |= {"me": s(60.0), "m": s(26.0), "Re": s(1.8), "x0": x0, "mu": rng.uniform(0, 0.1), "eps": 1e-3}
        p |= {"a": npoly.polyval(xf, quad["c_e"]), "af": npoly.polyval(xf, quad["c_f"])}
        p["b"] = npoly.polyval(xf, npoly.polyder(quad["c_e"])) / (R_TIP - R_HUB)
        p["tw0"] = float(np.interp(xf, quad["x"], quad["tw"]))
    if roller and tmd:
        p["kt"] = p["m"] * ((2 * np.pi * s(1.1)) ** 2 + 1.27**2)  # omega_t² + Ω² at 12.1 rpm
        p["ct"] = 2 * s(0.05) * p["m"] * 2 * np.pi * 1.1
    return p, quad


def model_params(rng, model, **kwargs):
    """`turbine_params` for the generated `model` (its damper's values)."""
    return turbine_params(rng, roller=model.name != "turbine13", tmd=model.name == "turbine16_tmd", **kwargs)


def index_of(model):
    """Position of each coordinate in q of the generated `model`, by name."""
    return {"turbine13": tb.INDEX13, "turbine16": tb.INDEX16, "turbine16_tmd": tb.INDEX16T}[model.name]


def pitch_inputs(rng, model, n, rates=True):
    """Inputs u (n_u × n): no loads, random pitch in [−10°, 95°] (parked included), rates and accelerations."""
    names = model.manifest["inputs"]
    u = np.zeros((len(names), n))
    rows = {q["name"]: i for i, q in enumerate(names)}
    for j in range(1, 4):
        u[rows[f"pitch{j}"]] = np.deg2rad(rng.uniform(-10, 95, n))
        if rates:
            u[rows[f"pitch{j}_dot"]] = np.deg2rad(rng.uniform(-8, 8, n))  # the NREL 5 MW's rate limit, 8°/s
            u[rows[f"pitch{j}_ddot"]] = np.deg2rad(rng.uniform(-30, 30, n))
    return u


def pvec(model, p):
    return np.array([p[name] for name in model.param_names])


def random_states(rng, model, n=N):
    """Random states: deflections of a few m (blade) and cm (tower), any azimuth and roller angle."""
    nq = len(model.state_names) // 2
    index = index_of(model)
    q = np.zeros((n, nq))
    qd = np.zeros((n, nq))
    for j in range(3):
        q[:, index[f"qf{j + 1}"]] = rng.uniform(-6, 6, n)
        q[:, index[f"qe{j + 1}"]] = rng.uniform(-2, 2, n)
        qd[:, index[f"qf{j + 1}"]] = rng.uniform(-5, 5, n)
        qd[:, index[f"qe{j + 1}"]] = rng.uniform(-5, 5, n)
        if f"theta{j + 1}" in index:
            q[:, index[f"theta{j + 1}"]] = rng.uniform(-np.pi, np.pi, n)
            qd[:, index[f"theta{j + 1}"]] = rng.uniform(-8, 8, n)
        if f"z{j + 1}" in index:  # TMD travel of a metre (m), rates of 5 m/s
            q[:, index[f"z{j + 1}"]] = rng.uniform(-1, 1, n)
            qd[:, index[f"z{j + 1}"]] = rng.uniform(-5, 5, n)
    for name, amp in (("q7", 1), ("q8", 0.5), ("q9", 0.02), ("q10", 0.02), ("q11", 0.01)):
        q[:, index[name]] = rng.uniform(-amp, amp, n)  # m or rad
        qd[:, index[name]] = rng.uniform(-amp, amp, n)  # m/s or rad/s
    q[:, index["q12"]] = rng.uniform(0, 200, n)
    qd[:, index["q12"]] = rng.uniform(0, 2, n)
    q[:, index["q13"]] = rng.uniform(-1, 1, n)  # −N × the drivetrain twist
    qd[:, index["q13"]] = rng.uniform(-5, 5, n)
    return np.hstack([q, qd])


def close(a, b, rtol=RTOL, floor=FLOOR):
    """Norm-wise per column (one evaluation per column)."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    err = np.linalg.norm(a - b, axis=0)
    return err <= rtol * np.linalg.norm(b, axis=0) + floor, err / np.maximum(np.linalg.norm(b, axis=0), 1e-300)


# ---------------------------------------------------------------- reduction to the 2-DOF model


def test_turbine16_reduces_to_blade_roller_per_blade():
    # Flap, tower and drivetrain locked (q = q̇ = 0, q12 = Ω t prescribed, so q̈ = 0 for all of them), no
    # tilt, cone, pitch, twist or gravity axial stiffening (the 2-DOF model has none), no aerodynamics: the
    # rows of blade j's edge mode and roller are eqs. (21)–(22) with k0 = ke + Ω² Ge1 (centrifugal stiffening
    # at Ω), m0 = mee, c0 = ce and f0 = the blade's edgewise gravity load g Se sin ψ_j plus its external load.
    rng = np.random.default_rng(7)
    t16, br = load_model("turbine16"), load_model("blade_roller")
    M16, f16 = (t16.function(w).map(N) for w in ("M", "f"))
    M2, f2 = (br.function(w).map(N) for w in ("M", "f"))
    P16 = np.empty((len(t16.param_names), N))
    P2 = np.empty((len(br.param_names), N))
    X16 = np.zeros((len(t16.state_names), N))
    U16 = np.zeros((len(t16.manifest["inputs"]), N))  # zero pitch
    idx = tb.INDEX16
    X2 = {j: np.empty((4, N)) for j in range(3)}
    T2 = {j: np.empty((1, N)) for j in range(3)}
    F0 = {j: np.empty((1, N)) for j in range(3)}
    for k in range(N):
        p, _ = turbine_params(rng, twist=False)
        p |= {"tilt": 0.0, "cone": 0.0, "Ge0": 0.0, "tw0": 0.0}
        Omega = rng.uniform(0.2, 2.0)
        P16[:, k] = pvec(t16, p)
        p2 = {
            "m0": p["mee"],
            "k0": p["ke"] + Omega**2 * p["Ge1"],
            "c0": p["ce"],
            **{n: p[n] for n in ("me", "m", "Re", "a", "b", "x0", "mu", "g", "eps")},
            "Omega": Omega,
        }
        P2[:, k] = pvec(br, p2)
        psi1 = rng.uniform(0, 100)
        X16[idx["q12"], k], X16[16 + idx["q12"], k] = psi1, Omega
        for j in range(3):
            qe, th = rng.uniform(-2, 2), rng.uniform(-np.pi, np.pi)
            qe_d, th_d = rng.uniform(-5, 5), rng.uniform(-8, 8) * (k % 10 != 0)  # sign(0) = 0 too
            load = rng.uniform(-5e4, 5e4)
            X16[[idx[f"qe{j + 1}"], idx[f"theta{j + 1}"]], k] = qe, th
            X16[[16 + idx[f"qe{j + 1}"], 16 + idx[f"theta{j + 1}"]], k] = qe_d, th_d
            U16[idx[f"qe{j + 1}"], k] = load
            psi = psi1 + 2 * np.pi * j / 3
            X2[j][:, k] = qe, th, qe_d, th_d
            T2[j][0, k] = psi / Omega
            F0[j][0, k] = load + p["g"] * p["Se_c"] * np.sin(psi)
    M = np.array(M16(X16, U16, np.zeros((1, N)), P16)).reshape(16, 16, N, order="F")
    f = np.array(f16(X16, U16, np.zeros((1, N)), P16))
    worst = 0.0
    for j in range(3):
        rows = [idx[f"qe{j + 1}"], idx[f"theta{j + 1}"]]
        m2 = np.array(M2(X2[j], T2[j], P2)).reshape(2, 2, N, order="F")
        ff2 = np.array(f2(X2[j], F0[j], T2[j], P2))
        ok_m, e_m = close(M[np.ix_(rows, rows)].reshape(4, N), m2.reshape(4, N))
        ok_f, e_f = close(f[rows], ff2)
        assert ok_m.all(), f"blade {j + 1}: M differs by up to {e_m.max():.2e} relative"
        assert ok_f.all(), f"blade {j + 1}: f differs by up to {e_f.max():.2e} relative"
        worst = max(worst, e_m.max(), e_f.max())
    print(f"turbine16 -> blade_roller: largest relative difference {worst:.1e}")


# ---------------------------------------------------------------- turbine16_tmd: its energies


def test_turbine16_tmd_energies_are_turbine13_plus_the_tmds_and_reduce_to_blade_tmd():
    # Exact, in SymPy. (1) With the TMD mass m = 0 the energies are turbine13's and the springs' ½ kt z²: the
    # structural equations of the 13 DOFs are turbine13's, and the TMD terms are all proportional to m.
    # (2) Flap, tower and drivetrain locked, q12 = Ω t − 2π j/3 prescribed, no tilt, cone, pitch, twist, hub
    # offset: blade j's TMD terms are the 2-DOF blade_tmd's (derive/blade_roller.py, exact in q and z) truncated
    # at second order in (q, z, q̇, ż), the truncation of the turbine's energies; what remains is free of (q, z)
    # and their rates: the other two blades' masses at x0 (½ m Ω² x0² each, and their weight, which sums with
    # blade j's to zero over the three azimuths).
    from derive import blade_roller as br  # noqa: PLC0415

    T, U = tb.tmd_energies()
    T13, U13 = tb.energies(False)
    dT, dU = sp.expand(T - T13), sp.expand(U - U13)
    assert dT.subs(tb.m, 0) == 0
    assert sp.expand(dU.subs(tb.m, 0) - sum(tb.kt * z**2 for z in tb.ZT) / 2) == 0
    Om, e = sp.Symbol("Om", positive=True), sp.Symbol("e")

    def explicit(x):
        return x.replace(lambda a: isinstance(a, tb.Pitched), lambda a: a.explicit())

    small = {br.q: e * br.q, br.z: e * br.z, br.q_dot: e * br.q_dot, br.z_dot: e * br.z_dot}

    def second_order(x):
        return sp.expand(sp.series(x.xreplace(small), e, 0, 3).removeO().subs(e, 1))

    T2 = second_order(br.tmd_kinetic_energy())
    U2 = second_order(br.m * br.g * br.tmd_position()[1] + br.kt * br.z**2 / 2)
    held = (*tb.QF, *tb.QT, tb.q13)
    for j in range(3):
        others = [k for k in range(3) if k != j]
        lock = dict.fromkeys((*held, *(tb.RATE[s] for s in held), *tb.PITCH, *tb.PITCH_RATE), 0)
        lock |= {s: 0 for k in others for s in (tb.QE[k], tb.ZT[k], tb.RATE[tb.QE[k]], tb.RATE[tb.ZT[k]])}
        lock |= dict.fromkeys((tb.tilt, tb.cone, tb.tw0, tb.overhang, tb.z_sh, tb.h_top), 0)
        lock |= {tb.q12: Om * br.t - 2 * sp.pi * j / 3, tb.RATE[tb.q12]: Om}
        to2 = {tb.QE[j]: br.q, tb.RATE[tb.QE[j]]: br.q_dot, tb.ZT[j]: br.z, tb.RATE[tb.ZT[j]]: br.z_dot, Om: br.Omega}
        to2 |= {tb.m: br.m, tb.kt: br.kt, tb.a: br.a, tb.b: br.b, tb.x0: br.x0, tb.g: br.g}
        Tj, Uj = (sp.expand(sp.expand_trig(explicit(d.xreplace(lock))).xreplace(to2)) for d in (dT, dU))
        rest_T = sp.simplify(Tj - T2)
        rest_U = sp.simplify(sp.expand_trig(Uj - U2))
        assert sp.simplify(rest_T - 2 * br.m * br.Omega**2 * br.x0**2 / 2) == 0, (j, rest_T)
        assert sp.simplify(rest_U + br.m * br.g * br.x0 * sp.cos(br.Omega * br.t)) == 0, (j, rest_U)


def test_tmd_dashpot_dissipation_is_the_energy_lost_in_a_free_decay_in_rotation():
    # turbine16_tmd with every dissipation off but the TMDs' dashpots ct: no aerodynamics (zero loads), no
    # generator torque, no structural or drivetrain damping; gravity on (conservative, in U), the rotor free at
    # 12.1 rpm, the blades and TMDs released from a deflection. The Jacobi integral h (the energy: L has no t)
    # then falls at the dashpots' power, dh/dt = −ct Σ ż_j², so h(t) + D(t) = h(0) with D = ∫ ct Σ ż² dt,
    # integrated as a further state. CVODES at rtol 1e-13 holds h to ~1e-11 of T(0) (the conservative test
    # above); the bound 1e-9 T(0) is ~1e-5 of what the dashpots dissipate, which a missing or doubled term (a
    # Coriolis or centrifugal term of the TMD not in T) would exceed by orders of magnitude.
    rng = np.random.default_rng(19)
    model = load_model("turbine16_tmd")
    p, _ = model_params(rng, model)
    p |= {k: 0.0 for k in p if k[0] == "C" or k in ("cf", "ce", "c_dt", "Ctw_yaw")}
    pv = pvec(model, p)
    n = len(model.state_names) // 2
    index = index_of(model)
    x0 = np.zeros(2 * n + 1)
    for j in range(3):
        x0[index[f"qf{j + 1}"]], x0[index[f"qe{j + 1}"]] = 1.0, 0.5 * (j - 1)
        x0[index[f"z{j + 1}"]] = 0.5 * (j + 1)
    x0[n + index["q12"]] = 1.26711  # 12.1 rpm
    xdot = model.function("xdot")
    x = ca.SX.sym("x", 2 * n + 1)
    u = pitch_inputs(rng, model, 1, rates=False)
    zd = ca.vertcat(*(x[n + index[f"z{j + 1}"]] for j in range(3)))
    power = p["ct"] * ca.sumsqr(zd)
    ode = {"x": x, "ode": ca.vertcat(xdot(x[: 2 * n], u, 0.0, pv), power)}
    grid = np.linspace(0, 20, 41)
    opts = {"abstol": 1e-12, "reltol": 1e-13, "linear_multistep_method": "adams", "max_num_steps": 10**6}
    sim = ca.integrator("decay", "cvodes", ode, 0.0, grid[1:], opts)
    X = np.hstack([x0[:, None], np.array(sim(x0=x0)["xf"])])
    T, _, h = (np.array(v).ravel() for v in model.function("energy").map(X.shape[1])(X[: 2 * n], u, 0.0, pv))
    D = X[-1]
    balance = np.max(np.abs(h + D - h[0])) / T[0]
    print(f"turbine16_tmd: dissipated {D[-1]:.4g} J in 20 s; |h + D - h(0)| <= {balance:.1e} of T(0) = {T[0]:.3e} J")
    assert balance <= 1e-9
    assert D[-1] > 1e4 * 1e-9 * T[0]  # the dashpots dissipate far beyond the bound: the check is not empty
    assert np.ptp(X[index["z1"]]) > 0.1  # the TMDs swing
    assert X[index["q12"], -1] > 20  # the rotor turns


# ---------------------------------------------------------------- mass matrix


@pytest.mark.parametrize("name", ["turbine13", "turbine16", "turbine16_tmd"])
def test_mass_matrix_symmetric_positive_definite(name):
    rng = np.random.default_rng(3)
    model = load_model(name)
    n = len(model.state_names) // 2
    X = random_states(rng, model).T
    Pm = np.column_stack([pvec(model, model_params(rng, model)[0]) for _ in range(N)])
    U = pitch_inputs(rng, model, N)
    M = np.array(model.function("M").map(N)(X, U, np.zeros((1, N)), Pm)).reshape(n, n, N, order="F")
    M = np.moveaxis(M, 2, 0)
    # Exactly symmetric: M_ij and M_ji are one expression (∂²T/∂q̇_i∂q̇_j), generated once.
    np.testing.assert_array_equal(M, np.swapaxes(M, 1, 2))
    eig = np.linalg.eigvalsh(M)
    # Positive definite: the smallest eigenvalue (~40, in mixed kg and kg m² units) is far above the
    # roundoff of the largest (eps · 1e8 ≈ 1e-8); smallest/largest ≈ 1e-6 at these parameters.
    ratio = eig[:, 0] / eig[:, -1]
    print(f"{name}: smallest eigenvalue {eig[:, 0].min():.3g}, smallest/largest {ratio.min():.2e}")
    assert ratio.min() > 1e-9


# ---------------------------------------------------------------- Jacobi integral


@pytest.mark.parametrize("name", ["turbine13", "turbine16", "turbine16_tmd"])
def test_jacobi_integral_conserved_over_100_s(name):
    # Conservative turbine: no damping, friction, aerodynamics or generator torque; rotor free, gravity on.
    # L has no explicit t (q12 is the azimuth) and the pitch (different per blade, twist on) is constant, so
    # h = Σq̇∂L/∂q̇ − L is constant along the motion.
    rng = np.random.default_rng(11)
    model = load_model(name)
    p, _ = model_params(rng, model)
    p |= {k: 0.0 for k in p if k[0] == "C" or k in ("cf", "ce", "c_dt", "Ctw_yaw", "mu", "ct")}
    pv = pvec(model, p)
    n = len(model.state_names) // 2
    index = index_of(model)
    x0 = np.zeros(2 * n)
    for j in range(3):
        x0[index[f"qf{j + 1}"]], x0[index[f"qe{j + 1}"]] = 1.0, 0.5 * (j - 1)
        if f"theta{j + 1}" in index:
            x0[index[f"theta{j + 1}"]] = 0.3 * (j + 1)
        if f"z{j + 1}" in index:
            x0[index[f"z{j + 1}"]] = 0.4 * (j - 1)
    x0[index["q7"]], x0[index["q8"]] = 0.3, 0.1
    x0[n + index["q12"]] = 1.26711  # 12.1 rpm
    xdot = model.function("xdot")
    x = ca.SX.sym("x", 2 * n)
    u = pitch_inputs(rng, model, 1, rates=False)
    ode = {"x": x, "ode": xdot(x, u, 0.0, pv)}
    grid = np.linspace(0, 100, 101)
    opts = {"abstol": 1e-12, "reltol": 1e-13, "linear_multistep_method": "adams", "max_num_steps": 10**6}
    sim = ca.integrator("jacobi", "cvodes", ode, 0.0, grid[1:], opts)
    X = np.hstack([x0[:, None], np.array(sim(x0=x0)["xf"])])
    T, _, h = (np.array(v).ravel() for v in model.function("energy").map(X.shape[1])(X, u, 0.0, pv))
    drift = np.max(np.abs(h - h[0])) / T[0]
    print(f"{name}: Jacobi integral drift over 100 s {drift:.1e} of T(0) = {T[0]:.3e} J")
    # The bound; CVODES at rtol 1e-13 keeps h to ~1e-11.
    assert drift <= 1e-9
    # The motion is not trivial: the blades swing through their deflections and the rotor turns.
    assert np.ptp(X[index["qe1"]]) > 0.1
    assert X[index["q12"], -1] > 100


# ---------------------------------------------------------------- station kinematics vs T


def pitch_arg(rng, rates=True):
    """The station functions' a = [pitch (3), pitch rate (3)]: random pitch in [−10°, 95°], rates ≤ 8°/s."""
    return np.concatenate([np.deg2rad(rng.uniform(-10, 95, 3)), np.deg2rad(rng.uniform(-8, 8, 3)) * rates])


@pytest.mark.parametrize("name", ["turbine13", "turbine16", "turbine16_tmd"])
def test_station_partial_velocities_reproduce_blade_mass_matrix(name):
    # At zero deflection the truncated T is exact, so its mass matrix is Σ_j ∫ μ JᵀJ dr of the station
    # kinematics (the Jacobian the aerodynamic loads use for their virtual work) plus the rigid bodies.
    # With all non-blade masses and the rollers' masses zero, both sides must agree, at any pitch and twist
    # (the twisted modal integrals of M against the station's turned mode directions).
    rng = np.random.default_rng(5)
    model = load_model(name)
    n = len(model.state_names) // 2
    point = model.function("point")
    Mfn = model.function("M")
    names = [q["name"] for q in model.manifest["inputs"]]
    for _ in range(10):
        p, quad = model_params(rng, model)
        rigid = ("Mtw_yaw", "m_top", "m_nac", "Ixx_nac", "Iyy_nac", "Izz_nac", "m_hub", "J_hub", "J_gen", "me", "m")
        for k in list(p):
            if k in rigid or k[:3] in ("Mfa", "Mss"):
                p[k] = 0.0
        pv = pvec(model, p)
        x = random_states(rng, model, 1)[0]
        small = [tb.INDEX16[s] for s in ("qf1", "qf2", "qf3", "qe1", "qe2", "qe3", "q7", "q8", "q9", "q10", "q11")]
        x[small] = 0.0
        a = pitch_arg(rng)
        u = np.zeros(len(names))
        u[[names.index(f"pitch{j}") for j in (1, 2, 3)]] = a[:3]
        want = np.zeros((n, n))
        for j in range(3):
            for wmu, s_i in zip(quad["wmu"], quad["s"], strict=True):
                J = np.array(point(x, 0.0, pv, a, [j, *s_i])[2])
                want += wmu * J.T @ J
        got = np.array(Mfn(x, u, 0.0, pv))
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9 * np.abs(want).max())


@pytest.mark.parametrize("name", ["turbine13", "turbine16", "turbine16_tmd"])
def test_station_velocities_are_the_rate_of_their_positions(name):
    # At pitched (−10° to 95°, pitching at up to 8°/s), twisted, deflected, coned and tilted states:
    # * {model}_point's and {model}_station's velocities equal d pos/dt = ∂pos/∂q q̇ + ∂pos/∂pitch pitch_rate
    #   + ∂pos/∂t by CasADi's AD of {model}_point's position (∂/∂t = 0: the model is autonomous);
    # * {model}_basis, derived from the blade-axes velocity T is built from (_Kinematics.rotor_velocity), gives
    #   the same velocities along e_n, e_t and the same partial velocities as the inertial position's Jacobian.
    # This checks the rotor's angular velocity in coned blade axes (its cone component once had the wrong
    # sign) and the pitch rotation of the modes, which the undeflected mass-matrix test cannot see.
    rng = np.random.default_rng(11)
    model = load_model(name)
    basis, station, point = (model.function(w) for w in ("basis", "station", "point"))
    nx = len(model.state_names)
    xs, as_, ss = ca.SX.sym("x", nx), ca.SX.sym("a", 6), ca.SX.sym("s", 8)
    ts, ps = ca.SX.sym("t"), ca.SX.sym("p", len(model.param_names))
    pos = point(xs, ts, ps, as_, ss)[0]
    rate = ca.jtimes(pos, xs[: nx // 2], xs[nx // 2 :]) + ca.jtimes(pos, as_[:3], as_[3:]) + ca.jacobian(pos, ts)
    d_dt = ca.Function("d_dt", [xs, ts, ps, as_, ss], [rate])
    for x in random_states(rng, model, 20):
        p, quad = model_params(rng, model)
        p["cone"] = np.deg2rad(rng.choice([-1, 1]) * rng.uniform(2, 5))
        pv = pvec(model, p)
        a = pitch_arg(rng)
        for j in range(3):
            Jn_k, Jt_k, Pn_k, Pt_k = (np.array(v) for v in basis(x, 0.0, pv, a, j))
            for i in rng.choice(quad["r"].size, 4, replace=False):
                s = [j, *quad["s"][i]]
                s_tilde = np.array([1.0, *s[1:]])
                v_n, v_t, Jn, Jt, _ = (np.array(v) for v in station(x, 0.0, pv, a, s))
                _, vel, _ = (np.array(v) for v in point(x, 0.0, pv, a, s))
                want = np.array(d_dt(x, 0.0, pv, a, s)).ravel()
                # Rounding of algebraically equal forms: ~1e-16 of the largest term (Ω r ≈ 1e2 m/s).
                np.testing.assert_allclose(vel.ravel(), want, rtol=0, atol=1e-12 * np.abs(want).max())
                e_n, e_t = (np.array(v)[:, j] for v in model.function("rotor")(x, 0.0, pv)[3:])
                qd = x[nx // 2 :]
                pairs = [
                    (v_n.item(), e_n @ want),
                    (v_t.item(), e_t @ want),
                    (s_tilde @ Jn_k @ qd + (s_tilde @ Pn_k).item() * a[3 + j], e_n @ want),
                    (s_tilde @ Jt_k @ qd + (s_tilde @ Pt_k).item() * a[3 + j], e_t @ want),
                ]
                for got, ref in pairs:
                    assert got == pytest.approx(ref, abs=1e-12 * np.abs(want).max())
                for got, ref in ((s_tilde @ Jn_k, Jn.ravel()), (s_tilde @ Jt_k, Jt.ravel())):
                    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_station_velocity_of_rigid_rotation_and_pitched_modes():
    # Undeflected rotor turning at Ω on a still tower: a station moves at Ω r cos(cone) along e_t, 0 along e_n.
    # The modes' partial velocities turn with pitch + twist to feather (ElastoDyn's j and n frames): unpitched,
    # untwisted, flap along e_n and edge along e_t; at 90° (parked) flap along e_t and edge along −e_n (upwind).
    model = load_model("turbine13")
    rng = np.random.default_rng(9)
    p, _ = turbine_params(rng, roller=False)
    x = np.zeros(26)
    x[tb.INDEX13["q12"]], x[13 + tb.INDEX13["q12"]] = 0.7, 1.2
    for blade in (0, 1, 2):
        for pitch, (fn, ft, en, et) in ((0.0, (0.5, 0, 0, 0.4)), (np.pi / 2, (0, 0.5, -0.4, 0))):
            a = np.zeros(6)
            a[blade] = pitch
            v_n, v_t, J_n, J_t, _ = (
                np.array(v)
                for v in model.function("station")(x, 0.0, pvec(model, p), a, [blade, 40.0, 0.5, 0.4, 0, 0, 0, 0])
            )
            assert v_n.item() == pytest.approx(0.0, abs=1e-12)
            assert v_t.item() == pytest.approx(1.2 * 40.0 * np.cos(p["cone"]), rel=1e-13)
            # Partial velocities: flap and edge of this blade only, with the mode shape values.
            for got, want in (
                (J_n[0, blade], fn),
                (J_t[0, blade], ft),
                (J_n[0, 3 + blade], en),
                (J_t[0, 3 + blade], et),
            ):
                assert got == pytest.approx(want, abs=1e-15)
            others = [k for k in range(3) if k != blade]
            assert np.all(J_n[0, others] == 0)
            assert np.all(J_t[0, [3 + k for k in others]] == 0)
            assert J_t[0, tb.INDEX13["q12"]] == pytest.approx(40.0 * np.cos(p["cone"]), rel=1e-13)


# ---------------------------------------------------------------- backends


@pytest.fixture(scope="module")
def turbine_clib(tmp_path_factory):
    """The shared library of a model's generated C, compiled when a test first asks for it."""
    cc = shutil.which("cc")
    assert cc, "a C compiler (cc) is required"
    libs = {}

    def lib_of(name):
        if name not in libs:
            lib = tmp_path_factory.mktemp("tlib") / f"{name}.so"
            # -O0: the check is of the values, and turbine16.c (4.7 MB since the pitched modes) takes minutes at
            # -O1.
            src = str(GENERATED / f"{name}.c")
            cmd = [cc, "-O0", "-shared", "-fPIC", "-ffp-contract=off", src, "-o", str(lib), "-lm"]
            subprocess.run(cmd, check=True, capture_output=True)
            libs[name] = lib
        return libs[name]

    return lib_of


@functools.cache
def model_specs():
    """The models' specs, built once for the module (the energies and station kinematics of all three: ~15 s)."""
    return {s.name: s for s in tb.models()}


@pytest.mark.parametrize("name", ["turbine13", "turbine16", "turbine16_tmd"])
def test_generated_c_vm_and_lambdify_agree(name, turbine_clib):
    rng = np.random.default_rng(13)
    n_points = 100  # lambdify evaluates one state per call (~10 ms for turbine16)
    model = load_model(name)
    spec = model_specs()[name]
    M_ref, f_ref = lambdified(spec)
    nx, nu = len(model.state_names), len(spec.inputs)
    X = random_states(rng, model, n_points)
    worst = {}
    c_fns = {w: CFunction(turbine_clib(name), f"{name}_{w}") for w in ("M", "f", "xdot")}
    for k in range(n_points):
        p = pvec(model, model_params(rng, model)[0])
        x, u, t = X[k], rng.uniform(-1e5, 1e5, nu), np.array([0.0])
        u[-9:] = pitch_inputs(rng, model, 1)[-9:, 0]  # pitch angles, rates, accelerations
        Mv = np.array(model.function("M")(x, u, t, p))
        fv = np.array(model.function("f")(x, u, t, p)).ravel()
        xv = np.array(model.function("xdot")(x, u, t, p)).ravel()
        Mc, fc, xc = np.zeros((nx // 2) ** 2), np.zeros(nx // 2), np.zeros(nx)
        c_fns["M"]([x, u, t, p], [Mc])
        c_fns["f"]([x, u, t, p], [fc])
        c_fns["xdot"]([x, u, t, p], [xc])
        Ml, fl = M_ref(x, u, 0.0, p), f_ref(x, u, 0.0, p)
        xl = np.concatenate([x[nx // 2 :], np.linalg.solve(Ml, fl)])
        # Accelerations come out of a solve with cond(M) ≈ 1e6; the generated xdot's LDLᵀ has the rounding of
        # the diagonally scaled M, cond ≈ 40 (derive.emit._ldl_solve), so they agree with LAPACK's to RTOL.
        cond = np.linalg.cond(Ml)
        rtol_solve = RTOL
        pairs = {
            "M C/VM": (Mc.reshape(Mv.shape, order="F"), Mv, RTOL),
            "M VM/lambdify": (Mv, Ml, RTOL),
            "f C/VM": (fc, fv, RTOL),
            "f VM/lambdify": (fv, fl, RTOL),
            "xdot C/VM": (xc, xv, rtol_solve),
            "xdot VM/lambdify": (xv, xl, rtol_solve),
        }
        for label, (a, b, rtol) in pairs.items():
            ok, err = close(a.ravel()[:, None], b.ravel()[:, None], rtol=rtol)
            assert ok.all(), f"{name} {label}: differ by {err.max():.2e} relative (norm-wise), cond(M) {cond:.1e}"
            worst[label] = max(worst.get(label, 0.0), err.max())
    print(f"{name}: largest relative differences", {k: f"{v:.1e}" for k, v in worst.items()})
