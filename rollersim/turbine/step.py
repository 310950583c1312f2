"""The compiled coupled step: generated structure, BEM aerodynamics and control as CasADi Functions.

One time step (`_step_function`) is one CasADi Function:

1. the controller's discrete update (`rollersim.turbine.control.Baseline`, DISCON order) on the generator
   speed at the step start gives the generator torque held over the step and the pitch command; the
   pitch actuator advances the blade pitch to the step end;
2. the BEM induction state φ0 (one inflow angle per blade station) takes its Newton update from the inflow
   at the step start (`BEM.induction_function`): with `AeroOptions.induction` ``"quasi-steady"`` the relative
   inflow including the structural velocities (AeroDyn's BEMT), ``"frozen"`` the wind and the rigid rotation
   (README, 'Aerodynamics'); a, a' are held over the step, and so are the induced velocities of the loads: a V_x,
   a' V_y, or with dynamic inflow the DBEMT state (`rollersim.turbine.unsteady`), which, like the
   dynamic-stall state f_s, takes its update once per step from the step start's values;
3. the aerodynamic loads at the step start (`_loads_function`): the exact station kinematics of the 3 × 17
   AeroDyn stations, the wind at their positions (with the tower's potential flow), the BEM loads with the
   structural velocities in the inflow (`BEM.loads_function`) and their virtual work on every DOF;
4. fixed-step RK4 of the generated ``{model}_xdot`` (M solved numerically inside it), its loads extrapolated
   over the step from those of this step's start and the two before, as OpenFAST's glue code extrapolates a
   module's inputs (explicit loose coupling, InterpOrder = 2: `_step_function`). The pitch is linear over the
   step between the actuator's values.

The augmented state z = [x; φ0; controller (ω_f, ∫e, θ_cmd, T_g); pitch (3); DBEMT y, v (4m, when on);
f_s (m, when dynamic stall is on); the loads of the two previous steps (`Coupled.loaded`)] (`Coupled.split`,
`Coupled.split_aero`, `Coupled.split_loads`) is advanced by `mapaccum` over
`CHUNK` steps inside one Function (`chunk_function`), which `rollersim.turbine.run` compiles and calls once
per chunk. The output channels (`rollersim.turbine.channels`, in `output_channels` order) come from a second
Function (`observe_function`) mapped over the stored samples; their loads are those of the step starting
there. `static_functions` give the accelerations at a state and their Jacobians, for the static start and
the time-step check (`rollersim.turbine.initial`).

Every Function is built from a `Coupled` (`rollersim.turbine.coupled`), the wind entering through the hook of
`rollersim.turbine.wind_input` (at the step starts: α = 0). The compile cache is keyed by the hash of a
Function's C source: their names and graphs are part of the key; the step's and the chunk's names carry
`AeroOptions.tag`.
"""

from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np

from rollersim.core.artefacts import Model, load_model
from rollersim.turbine import channels as ch
from rollersim.turbine import section_loads
from rollersim.turbine.bem import BEM
from rollersim.turbine.coupled import N_BASIS, Coupled, blade2_parameters, generator_rate_coefficient
from rollersim.turbine.unsteady import (
    DBEMT_K,
    dbemt_update_function,
    dynamic_stall_update_function,
    loads_function,
    tower_factors,
)

#: Steps per compiled chunk: a 600-s run at dt = 0.01 s is 59 calls; small enough for a live progress bar.
CHUNK = 1024
#: Steps of a chunk's inner loop (`chunk_function`): 16 columns of p and coefficients, 140 kB for turbine16.
BLOCK = 16


@functools.cache
def _kinematics_function(c: Coupled, positions: bool = True) -> ca.Function:
    """The exact station kinematics of all 3 × n BEM stations, by their affine dependence on the station.

    A blade point's position in the coned blade frame (flap and edge shapes along the section's principal axes,
    turned by pitch + twist, derive/turbine.py) is affine in s̃ = (1, r, Φf cos tw, Φe cos tw, wf, we,
    Φf sin tw, Φe sin tw), and so are its inertial position, velocity and partial velocities (the frames do
    not depend on the station). ``{model}_basis`` gives the partial velocities J_n, J_t of each blade, and
    P_n, P_t along its pitch rate, as their coefficients in s̃ (derived in blade axes, exact), the velocities
    are v_n = J_n q̇ + P_n pitch_rate (the position does not depend on t), and station i of blade j is
    out_i = Σ_k s̃_ik out_jk: the numbers of
    ``{model}_station`` mapped over the stations (to rounding), at a seventh of the operations (5.1k, 2.9k
    without positions, instead of 34k for 51 stations). The positions come from ``{model}_station`` at
    the six basis points of each blade. The partial velocities are not expanded per station: the generalised force
    Q = Σ_i w_i (J_n,iᵀ p_n,i + J_t,iᵀ p_t,i) = Σ_jk J̃_n,jk (Σ_i w_i s̃_ik p_n,i) + … (`_virtual_work_fn`).

    The station values s̃ are part of the run's parameter vector (`Coupled.unpack`), so that one compiled
    loop serves every rotor speed (the mode shapes depend on it).

    ``kin(x, t, p, a) -> (vn[m], vt[m], pos[3×m], En[3×m], Et[3×m], JnB[nq×3·8], JtB[nq×3·8])``, stations
    blade-major, a = [pitch (3), pitch rate (3)] (rad, rad/s); En, Et the unit vectors e_n, e_t of each
    station's blade. Without `positions` (a wind that is uniform in space needs none) pos is zero, which
    saves a quarter of the operations.
    """
    st, basis = c.model.function("station"), c.model.function("basis")
    x, t, p, ap = ca.SX.sym("x", c.nx), ca.SX.sym("t"), ca.SX.sym("p", len(c.p)), ca.SX.sym("a", 6)
    pm, S = c.unpack(p)
    _, _, _, e_n, e_t = c.model.function("rotor")(x, t, pm)
    n = c.bem.n
    vn, vt, pos, En, Et, JnB, JtB = [], [], [], [], [], [], []
    for j in range(3):
        Jn, Jt, Pn, Pt = basis(x, t, pm, ap, j)
        JnB.append(Jn.T)
        JtB.append(Jt.T)
        vn_k = ca.mtimes(Jn, x[c.nq :]) + Pn * ap[3 + j]
        vt_k = ca.mtimes(Jt, x[c.nq :]) + Pt * ap[3 + j]
        if positions:
            base = []
            for k in range(N_BASIS):
                s = np.zeros(N_BASIS)
                s[0] = j
                if k:
                    s[k] = 1.0
                base.append(st(x, t, pm, ap, ca.DM(s))[4])
            pos_k = [base[k] - (base[0] if k else 0) for k in range(N_BASIS)]
        for i in range(j * n, (j + 1) * n):
            s_i = S[:, i]
            vn.append(ca.dot(s_i, vn_k))
            vt.append(ca.dot(s_i, vt_k))
            pos.append(sum(s_i[k] * pos_k[k] for k in range(N_BASIS)) if positions else ca.SX.zeros(3))
            En.append(e_n[:, j])
            Et.append(e_t[:, j])
    outs = [ca.vertcat(*vn), ca.vertcat(*vt), ca.horzcat(*pos), ca.horzcat(*En), ca.horzcat(*Et)]
    outs += [ca.horzcat(*JnB), ca.horzcat(*JtB)]
    outs = ca.cse(outs)
    # A blade's partial velocities vanish on the other blades' modes and the rollers, and some basis terms
    # on most DOFs (57 of turbine16's 288 entries of JnB, 66 of JtB, are nonzero): structural zeros, so that
    # the virtual work skips them.
    outs[5:] = [ca.sparsify(J) for J in outs[5:]]
    return ca.Function(
        "turbine_kinematics" + ("" if positions else "_lean"),
        [x, t, p, ap],
        outs,
        ["x", "t", "p", "a"],
        ["vn", "vt", "pos", "En", "Et", "JnB", "JtB"],
    )


def _basis_moments(c: Coupled, S, load):
    """Σ_i w_i s̃_ik load_i per blade j and basis k (3·8), so that Q = JnB·(moments of p_n) + JtB·(… of p_t)."""
    n, w = c.bem.n, ca.DM(c.bem.weights)
    return ca.vertcat(*(ca.mtimes(S[:, j * n : (j + 1) * n], w * load[j * n : (j + 1) * n]) for j in range(3)))


@functools.cache
def _loads_fn(c: Coupled, dynamic_stall: bool) -> ca.Function:
    return loads_function(c.bem, c.ua, dynamic_stall)


def _positions(c: Coupled) -> bool:
    """Whether the loads need the stations' positions: a wind that varies in space, or the tower's influence."""
    return c.wind.spatial or c.aero_options.tower_influence


def _tower_top(c: Coupled, x):
    """(q7, q8): the tower-top displacement (m), which moves the tower's centre line."""
    return ca.vertcat(x[c.names["q7"]], x[c.names["q8"]])


@functools.cache
def _tower_fn(c: Coupled) -> ca.Function:
    """``tower(pos[3×m], top[2], h_top) -> g[2×m]``: the tower's potential flow as factors (`tower_factors`).

    The disturbed wind is (U g_u, V_y + U g_v, V_z) for the undisturbed (U, V_y, V_z) (`_apply_tower`).
    """
    pos, top, h = ca.SX.sym("pos", 3, c.m), ca.SX.sym("top", 2), ca.SX.sym("h_top")
    g = tower_factors(pos, top, *c.tower_table, h)
    return ca.Function("tower_potential_flow", [pos, top, h], [g], ["pos", "top", "h_top"], ["g"])


def _apply_tower(V, g):
    """The wind V (3 × m) with the tower factors g (2 × m): u = U g_u, v = V_y + U g_v (TwrPotent 1)."""
    return ca.vertcat(V[0, :] * g[0, :], V[1, :] + V[0, :] * g[1, :], V[2, :])


def _tower(c: Coupled, x, kin, p):
    """The tower factors g at the stations' positions of `kin`, or None without the tower's influence."""
    if not c.aero_options.tower_influence:
        return None
    return _tower_fn(c)(kin[2], _tower_top(c, x), p[c.pidx("h_top")])


@functools.cache
def _induction_fn(bem: BEM) -> ca.Function:
    return bem.induction_function()


@functools.cache
def _induction_factors_fn(bem: BEM) -> ca.Function:
    """a, a' of `BEM.induction_function` alone (its Newton update pruned away), for the output channels."""
    f = _induction_fn(bem)
    args = [ca.SX.sym(f.name_in(i), f.size1_in(i)) for i in range(f.n_in())]
    _, a, ap = f(*args)
    return ca.Function("bem_induction_factors", args, [a, ap])


def _wind_fn(c: Coupled, n: int) -> ca.Function:
    return c.wind.function(n)


@functools.cache
def _relative_inflow_fn(c: Coupled) -> ca.Function:
    """``inflow(pos[3×m], d, En, Et, vn, vt[, g]) -> (wn, wt)``: wn = V·e_n − v_n, wt = v_t − V·e_t.

    V is the wind at the stations' positions, with the tower factors g when the tower is on (`_apply_tower`).
    An SX wind (`UniformWind`) is inlined into straight-line SX, so that its zero components drop out of the
    products; any other wind is called from MX.
    """
    wind = _wind_fn(c, c.m)
    X = ca.SX if wind.is_a("SXFunction") else ca.MX
    m, nd = c.m, c.wind.n_data
    pos, En, Et = (X.sym(n, 3, m) for n in ("pos", "En", "Et"))
    d = X.sym("d", nd)
    vn, vt = X.sym("vn", m), X.sym("vt", m)
    g = [X.sym("g", 2, m)] if c.aero_options.tower_influence else []
    V = wind(pos, d)
    V = _apply_tower(V, g[0]) if g else V
    wn = ca.sum1(V * En).T - vn
    wt = vt - ca.sum1(V * Et).T
    return ca.Function("turbine_relative_inflow", [pos, d, En, Et, vn, vt, *g], [wn, wt])


@functools.cache
def _virtual_work_fn(c: Coupled) -> ca.Function:
    """``work(JnB, JtB, pn, pt, p) -> Q``: the generalised forces of the station loads (`_basis_moments`).

    Straight-line SX on the partial velocities' nonzeros, instead of MX's general sparse products.
    """
    kin = _kinematics_function(c, False)
    JnB, JtB = ca.SX.sym("JnB", kin.sparsity_out(5)), ca.SX.sym("JtB", kin.sparsity_out(6))
    pn, pt, p = ca.SX.sym("pn", c.m), ca.SX.sym("pt", c.m), ca.SX.sym("p", len(c.p))
    _, S = c.unpack(p)
    Q = ca.mtimes(JnB, _basis_moments(c, S, pn)) + ca.mtimes(JtB, _basis_moments(c, S, pt))
    return ca.Function("turbine_virtual_work", [JnB, JtB, pn, pt, p], [ca.cse(Q)])


def _relative(c: Coupled, g, kin, d):
    """(wn, wt): the relative inflow at the stations of `kin` in the wind sample d, with the tower factors g.

    Computed once a step and shared by the induction update and the loads: a field's interpolation at the
    51 stations is a sizeable part of a step.
    """
    vn, vt, pos, En, Et = kin[:5]
    return _relative_inflow_fn(c)(pos, d, En, Et, vn, vt, *([] if g is None else [g]))


def _aero(c: Coupled, w, kin, pitch, un, ut, fs, p, dynamic_stall: bool):
    """BEM loads at the stations and their generalised forces (MX), README 'Aerodynamics'.

    w = (wn, wt), the relative inflow of the interface (turbine_interface.md, `_relative`): wn = V·e_n − v_n,
    wt = v_t − V·e_t, with V the wind at the stations' actual positions; un, ut the induced velocities
    (`_induced`), fs the dynamic-stall state (`unsteady.loads_function`).
    """
    _, _, pos, En, Et, JnB, JtB = kin
    wn, wt = w
    pn, pt, al, W, fst = _loads_fn(c, dynamic_stall)(un, ut, wn, wt, pitch, fs)
    Q = _virtual_work_fn(c)(JnB, JtB, pn, pt, p)
    return {"Q": Q, "pn": pn, "pt": pt, "pos": pos, "En": En, "Et": Et, "alpha": al, "W": W, "fst": fst}


def _inflow(c: Coupled, kin, Omega, p, w):
    """The inflow (vx0, vy0) of the induction update at the step start (`rollersim.turbine.unsteady`).

    ``"quasi-steady"`` (AeroDyn's BEMT): the relative inflow with the structural velocities, vx0 = V·e_n − v_n,
    vy0 = v_t − V·e_t: w, the loads' relative inflow (`_relative`). ``"frozen"``: vx0 = V·e_n = wn + v_n (the
    wind at the step start), vy0 = Ω r cos(cone) (rigid rotation).
    """
    if c.aero_options.induction == "quasi-steady":
        return w
    vy0 = Omega * ca.cos(p[c.pidx("cone")]) * ca.DM(c.stations[1])
    return w[0] + kin[0], vy0


def _pitch_inputs(pitch, pitch_rate):
    """The pitch entries of the model's u: angles, rates, accelerations (0: the pitch is linear over a step)."""
    return ca.vertcat(pitch, pitch_rate, ca.MX.zeros(3))


def _induced(c: Coupled, a, ap, vx0, vy0, dbemt_v):
    """Induced velocities (un, ut) of the loads: the DBEMT state, or the quasi-steady a vx0, a' vy0."""
    if c.n_dbemt:
        return dbemt_v[: c.m], dbemt_v[c.m :]
    return a * vx0, ap * vy0


def _stage_args(c: Coupled, dynamic_stall: bool):
    """MX symbols of the stage's aerodynamic inputs: un, ut (m/s) and, with dynamic stall, f_s."""
    m = c.m
    syms = [ca.MX.sym("un", m), ca.MX.sym("ut", m)]
    return syms + ([ca.MX.sym("fs", m)] if dynamic_stall else [])


def _structure(c: Coupled, xdot: ca.Function | None) -> ca.Function:
    """The generated ``{model}_xdot_coeffs`` of the run's variant, or `xdot` standing for it (`chunk_function`)."""
    return c.model.function("xdot_coeffs", c.variant) if xdot is None else xdot


def _loads_function(c: Coupled, dynamic_stall: bool) -> ca.Function:
    """``loads(kin…, wn, wt, pitch, un, ut[, fs], p) -> (Q, W, fst)``: the aerodynamic loads at one state.

    Q (nq) the generalised forces of the BEM loads at the stations (`_aero`) in the relative inflow wn, wt
    (`_relative`), zero on the DOFs that no load acts on (the generator, the dampers: `Coupled.loaded`);
    W, fst the stations' relative speed and f_s^st (the dynamic-stall update's inputs).
    """
    kin_fn = _kinematics_function(c, _positions(c))
    kin = [ca.MX.sym(kin_fn.name_out(i), kin_fn.sparsity_out(i)) for i in range(kin_fn.n_out())]
    w = [ca.MX.sym("wn", c.m), ca.MX.sym("wt", c.m)]
    pitch, p = ca.MX.sym("pitch", 3), ca.MX.sym("p", len(c.p))
    ind = _stage_args(c, dynamic_stall)
    fs = ind[2] if dynamic_stall else 0
    aero = _aero(c, w, kin, pitch, ind[0], ind[1], fs, p, dynamic_stall)
    Q = ca.densify(aero["Q"])
    return ca.Function(
        "turbine_loads" + "_ds" * dynamic_stall, [*kin, *w, pitch, *ind, p], [Q, aero["W"], aero["fst"]]
    )


def _rhs_function(c: Coupled, dynamic_stall: bool) -> ca.Function:
    """``rhs(x, t, d, pitch, Tg, un, ut[, fs], p, c) -> xdot``: ẋ with the loads of this state, the pitch held.

    For the static start and the time-step check (`static_functions`); the run's step holds the loads over
    the step instead (`_step_function`).
    """
    nx, nd = c.nx, c.wind.n_data
    x, t, d, pitch, Tg = ca.MX.sym("x", nx), ca.MX.sym("t"), ca.MX.sym("d", nd), ca.MX.sym("pitch", 3), ca.MX.sym("Tg")
    ind = _stage_args(c, dynamic_stall)
    p = ca.MX.sym("p", len(c.p))
    coef = ca.MX.sym("c", c.model.function("coeffs", c.variant).size1_out(0))
    still = ca.MX.zeros(3)
    kin = _kinematics_function(c, _positions(c))(x, t, p, ca.vertcat(pitch, still))
    w = _relative(c, _tower(c, x, kin, p), kin, d)
    Q = _loads_function(c, dynamic_stall)(*kin, *w, pitch, *ind, p)[0]
    xd = _structure(c, None)(x, ca.vertcat(Q, Tg, _pitch_inputs(pitch, still)), t, c.unpack(p)[0], coef)
    args = [x, t, d, pitch, Tg, *ind, p, coef]
    names = ["x", "t", "d", "pitch", "Tg", *(i.name() for i in ind), "p", "c"]
    return ca.Function("turbine_rhs" + "_ds" * dynamic_stall, args, [xd], names, ["xdot"])


def _extrapolation_weights(s: float) -> tuple[float, float, float]:
    """The weights of the loads at t_k, t_k − dt, t_k − 2 dt for the fraction s ∈ [0, 1] of the step from t_k.

    The quadratic through the three (OpenFAST's InterpOrder = 2), evaluated at t_k + s dt (`_step_function`).
    """
    return 1 + 1.5 * s + 0.5 * s * s, -(2 * s + s * s), 0.5 * s + 0.5 * s * s


def _step_function(c: Coupled, xdot: ca.Function | None = None) -> ca.Function:
    """``step(z, d, t, dt, p, c) -> z_next``: controller, actuator, induction and loads, then one RK4 step.

    The coupling is OpenFAST's explicit loose coupling (its glue code with NumCrctn = 0; Jonkman, "The New
    Modularization Framework for the FAST Wind Turbine CAE Tool", NREL/CP-5000-57228, 2013; Sprague, Jonkman
    and Jonkman, AIAA 2015-1461): the aerodynamics are evaluated once per step, at its start, from the
    structure's state there, and the structure's RK4 stages take the loads extrapolated over the step on the
    quadratic through the loads at t_k, t_k − dt and t_k − 2 dt (InterpOrder = 2, the shipped deck's), carried in
    z (`Coupled.split_loads`). The loads at every step start follow the motion there, so the aerodynamic damping
    is kept; the coupling error is third order in dt (`tests/turbine/test_step.py` measures its order).
    """
    z, d = ca.MX.sym("z", c.nz), ca.MX.sym("d", c.wind.n_data)
    t, dt, p = ca.MX.sym("t"), ca.MX.sym("dt"), ca.MX.sym("p", len(c.p))
    coef = ca.MX.sym("c", c.model.function("coeffs", c.variant).size1_out(0))
    x, phi0, xc, pitch = c.split(z)
    dbemt_y, dbemt_v, fs = c.split_aero(z)
    Q1, Q2 = c.split_loads(z)
    ds = c.aero_options.dynamic_stall
    pm = c.unpack(p)[0]
    _, Om, omega_gen, _, _ = c.model.function("rotor")(x, t, pm)
    xc_next, Tg, cmd = c.controller.step_function()(xc, omega_gen, dt)
    pitch_next = c.controller.actuator_function(3)(pitch, cmd, dt)
    rate = (pitch_next - pitch) / dt  # the pitch is linear over the step
    kin0 = _kinematics_function(c, _positions(c))(x, t, p, ca.vertcat(pitch, rate))
    g0 = _tower(c, x, kin0, p)
    w = _relative(c, g0, kin0, d)
    vx0, vy0 = _inflow(c, kin0, Om, p, w)
    phi0_next, a, ap = _induction_fn(c.bem)(phi0, vx0, vy0, pitch)
    un, ut = _induced(c, a, ap, vx0, vy0, dbemt_v)
    Q, W0, fst0 = _loads_function(c, ds)(*kin0, *w, pitch, un, ut, *([fs] if ds else []), p)
    loaded = list(c.loaded)
    Q0 = Q[loaded]
    structure = _structure(c, xdot)

    def stage(xs, s):
        w0, w1, w2 = _extrapolation_weights(s)
        Qs = ca.MX.zeros(c.nq)
        Qs[loaded] = w0 * Q0 + w1 * Q1 + w2 * Q2
        pitch_s = pitch + s * (pitch_next - pitch)
        return structure(xs, ca.vertcat(Qs, Tg, _pitch_inputs(pitch_s, rate)), t + s * dt, pm, coef)

    k1 = stage(x, 0)
    k2 = stage(x + dt / 2 * k1, 0.5)
    k3 = stage(x + dt / 2 * k2, 0.5)
    k4 = stage(x + dt * k3, 1)
    x_next = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    aero_next = []
    if c.n_dbemt:  # Øye's filters, once per step, on the quasi-steady induced velocity of this step's start
        vqs = ca.vertcat(a * vx0, ap * vy0)
        aero_next += dbemt_update_function(c.aero_options, np.tile(c.bem.r, 3), c.bem.blade.tip_radius)(
            dbemt_y, dbemt_v, vqs, a, vx0, dt
        )
    if ds:  # f_s relaxes towards f_s^st(α) of the step start, α and W held over the step
        chord = np.tile(c.bem.chord, 3)
        t_f0 = [c.ua[int(k)].t_f0 for k in np.tile(c.bem.airfoil, 3)]
        aero_next.append(dynamic_stall_update_function(chord, t_f0)(fs, fst0, W0, dt))
    return ca.Function(
        "turbine_step_" + c.aero_options.tag,
        [z, d, t, dt, p, coef],
        [ca.vertcat(x_next, phi0_next, xc_next, pitch_next, *aero_next, Q0, Q1)],
        ["z", "d", "t", "dt", "p", "c"],
        ["z_next"],
    )


def chunk_function(c: Coupled, n_steps: int = CHUNK, xdot: ca.Function | None = None) -> ca.Function:
    """``chunk(z0, D, T, dt, p) -> Z``: `n_steps` steps; D (n_data × n_steps) the wind at t_k, T (1 × n_steps).

    `xdot` stands for the generated ``{model}_xdot_coeffs`` (default: that SX Function, inlined): the compiled
    loop passes it as a `casadi.external` of its own library (`rollersim.turbine.run`), so that the 17k-line
    structure is compiled once per model instead of once in every loop and output Function.

    Two nested loops: `mapaccum` gives every step its own column of p and of the coefficients, so the inner
    loop runs `BLOCK` steps on a `BLOCK`-column copy, which stays in the cache, and the outer loop over the
    blocks copies them once per block. One `mapaccum` over the chunk streamed 1024 columns (9 MB for
    turbine16) through memory, about 10 % of the loop's time. The steps and their order are the same.
    """
    step = _step_function(c, xdot)
    nd = c.wind.n_data
    ncoef = c.model.function("coeffs", c.variant).size1_out(0)
    n_inner = math.gcd(n_steps, BLOCK)
    z, d = ca.MX.sym("z", c.nz), ca.MX.sym("d", nd, n_inner)
    T, dt, p, coef = ca.MX.sym("T", 1, n_inner), ca.MX.sym("dt"), ca.MX.sym("p", len(c.p)), ca.MX.sym("c", ncoef)
    inner = step.mapaccum("turbine_block_acc", n_inner)
    held = (ca.repmat(dt, 1, n_inner), ca.repmat(p, 1, n_inner), ca.repmat(coef, 1, n_inner))
    block = ca.Function("turbine_block", [z, d, T, dt, p, coef], [inner(z, d, T, *held)])
    n_outer = n_steps // n_inner
    z0, D = ca.MX.sym("z0", c.nz), ca.MX.sym("D", nd, n_steps)
    T, dt, p = ca.MX.sym("T", 1, n_steps), ca.MX.sym("dt"), ca.MX.sym("p", len(c.p))
    coef = c.model.function("coeffs", c.variant)(c.unpack(p)[0])
    outer = block.mapaccum("turbine_acc", n_outer)
    held = (ca.repmat(dt, 1, n_outer), ca.repmat(p, 1, n_outer), ca.repmat(coef, 1, n_outer))
    Z = outer(z0, D, T, *held)
    return ca.Function(
        f"{c.model.name}_{c.wind.__class__.__name__.lower()}_{c.aero_options.tag}_chunk{n_steps}",
        [z0, D, T, dt, p],
        [Z],
        ["z0", "D", "T", "dt", "p"],
        ["Z"],
    )


def _blade2_symbolic(c: Coupled, p) -> dict:
    """The 2-DOF model's parameters as expressions of the run vector p (`blade2_parameters`)."""
    pm = c.unpack(p)[0]
    values = {n: pm[i] for i, n in enumerate(c.model.param_names)}
    eps = values.get("eps", 1e-3)
    return blade2_parameters(values, c.operating_speed(p), c.damper, eps)


def _f0_2dof(c: Coupled, x, xd, t, j: int, p2: dict):
    """f0_j of `channels.F0_DEFINITION`: the 2-DOF model's residual on blade j's motion (MX)."""
    nq, idx = c.nq, c.names
    qe, qe_d, qe_dd = x[idx[f"qe{j + 1}"]], x[nq + idx[f"qe{j + 1}"]], xd[nq + idx[f"qe{j + 1}"]]
    if c.damper is None:
        blade = load_model("blade")
        x2, a2 = ca.vertcat(qe, qe_d), qe_dd
    else:
        blade = load_model("blade_tmd" if c.tmd else "blade_roller")
        k = idx[f"z{j + 1}" if c.tmd else f"theta{j + 1}"]
        x2 = ca.vertcat(qe, x[k], qe_d, x[nq + k])
        a2 = ca.vertcat(qe_dd, xd[nq + k])
    p2 = ca.vertcat(*(p2[n] for n in blade.param_names))
    M2 = blade.function("M")(x2, t, p2)
    f2 = blade.function("f")(x2, 0, t, p2)
    return (ca.mtimes(M2, a2) - f2)[0]


def observe_function(c: Coupled, xdot: ca.Function | None = None) -> ca.Function:
    """``observe(z, t, d, dt, p, L) -> y``: every output channel of one sample (`output_channels` order).

    `xdot` as in `chunk_function`.

    L holds the load parameters of `rollersim.turbine.section_loads.load_parameters` (the blade and tower mass
    moments of the force summation), an input like p so that one compiled library serves every run.
    """
    nd, nq, nx = c.wind.n_data, c.nq, c.nx
    x, rest = ca.MX.sym("x", nx), ca.MX.sym("rest", c.nz - nx)
    t, d, dt, p = ca.MX.sym("t"), ca.MX.sym("d", nd), ca.MX.sym("dt"), ca.MX.sym("p", len(c.p))
    L = ca.MX.sym("L", section_loads.N_LOAD_PARAMETERS)
    pm = c.unpack(p)[0]
    coef = c.model.function("coeffs", c.variant)(pm)
    _, phi0, xc, pitch = c.split(ca.vertcat(x, rest))
    _, dbemt_v, fs = c.split_aero(ca.vertcat(x, rest))
    psi, Om, wg, e_n, _ = c.model.function("rotor")(x, t, pm)
    _, Tg, cmd = c.controller.step_function()(xc, wg, dt)
    # The pitch rate over the step from this sample (the actuator's update; the pitch is linear over a step).
    pitch_rate = (c.controller.actuator_function(3)(pitch, cmd, dt) - pitch) / dt
    a_pitch = ca.vertcat(pitch, pitch_rate)
    kin = _kinematics_function(c)(x, t, p, a_pitch)
    g = _tower(c, x, kin, p)
    w = _relative(c, g, kin, d)
    vx0, vy0 = _inflow(c, kin, Om, p, w)
    a, ap = _induction_factors_fn(c.bem)(phi0, vx0, vy0, pitch)
    un, ut = _induced(c, a, ap, vx0, vy0, dbemt_v)
    ds = c.aero_options.dynamic_stall
    aero = _aero(c, w, kin, pitch, un, ut, fs if ds else 0, p, ds)
    Q = aero["Q"]
    xd = _structure(c, xdot)(x, ca.vertcat(Q, Tg, _pitch_inputs(pitch, pitch_rate)), t, pm, coef)
    w = ca.DM(np.tile(c.bem.weights, 3))
    force_density = aero["En"] * ca.repmat((w * aero["pn"]).T, 3, 1) + aero["Et"] * ca.repmat((w * aero["pt"]).T, 3, 1)
    F_aero = ca.sum2(force_density)
    b1 = ca.sum2(e_n) / (3 * ca.cos(p[c.pidx("cone")]))
    point = c.model.function("point")
    pi = c.pidx
    mb0, m_hub = p[pi("mb0")], p[pi("m_hub")]
    hub_s = ca.DM.zeros(N_BASIS)
    H, v_hub, _ = point(x, t, pm, a_pitch, hub_s)
    arm = aero["pos"] - ca.repmat(H, 1, c.m)
    M_aero = ca.sum2(ca.cross(arm, force_density, 1))
    # The blade's mass-weighted mean station: the position is affine in s (`coupled._stations`), so one point
    # at ∫μ s / mb0 moves exactly as the blade's centre of mass (module docstring of channels).
    momentum = m_hub * v_hub
    cm = [p[pi(n)] / mb0 for n in ("mb1", "Sf_c", "Se_c", "Gf0", "Ge0", "Sf_s", "Se_s")]
    for j in range(3):
        _, v_cm, _ = point(x, t, pm, a_pitch, ca.vertcat(j, *cm))
        momentum += mb0 * v_cm
    # d/dt of the momentum along the trajectory: ∂/∂x · ẋ + ∂/∂t (exact, by forward AD).
    force_inertia = ca.jtimes(momentum, x, xd) + ca.jacobian(momentum, t)
    m_rotor = 3 * mb0 + m_hub
    F_gravity = ca.vertcat(0, 0, -m_rotor * p[pi("g")])
    N = p[pi("N_gear")]
    iq12, iq13 = c.names["q12"], c.names["q13"]
    alpha = generator_rate_coefficient(c.model) * N
    twist = x[iq12] - (alpha * x[iq12] + x[iq13]) / N
    twist_rate = x[nq + iq12] - wg / N
    hub_wind = _wind_fn(c, 1)(H, d)[0]
    tower = ca.vertcat(*(x[c.names[f"q{k}"]] for k in range(7, 12)))
    blade_pitch, blade_pitch_rate = ca.vertcat(pitch, pitch_rate), ca.vertcat(pitch_rate, ca.MX.zeros(3))
    root_c, root_b, tower_base, tip_c, tip_b = section_loads.load_function(c)(
        x, xd, t, p, blade_pitch, blade_pitch_rate, aero["pos"], force_density, L
    )
    quantities = {
        "psi1": psi[0],
        "Omega": Om,
        "omega_gen": wg,
        "pitch": pitch,
        "Tg": Tg,
        "efficiency": c.controller.generator_efficiency,
        "shaft_torque": p[pi("k_dt")] * twist + p[pi("c_dt")] * twist_rate,
        "rotor_thrust": ca.dot(b1, F_aero + F_gravity - force_inertia),
        "aero_thrust": ca.dot(b1, F_aero),
        "aero_torque": ca.dot(b1, M_aero),
        "tower": tower,
        "hub_wind": hub_wind,
        "root_c": root_c,
        "root_b": root_b,
        "tower_base": tower_base,
        "tip_c": tip_c,
        "tip_b": tip_b,
    }
    y = ch.channel_values(quantities)
    y += [x[i] for i in range(nx)]
    p2 = _blade2_symbolic(c, p)
    f0 = [_f0_2dof(c, x, xd, t, j, p2) for j in range(3)]
    y += [*f0, f0[0]]
    y += [Q[c.names[f"qe{j + 1}"]] for j in range(3)]
    if c.tmd:  # ServoDyn's blade StC Y displacement and rate (channels.stc_channels): along yb = −z's axis
        y += [-x[k + c.names[f"z{j + 1}"]] for k in (0, nq) for j in range(3)]
    inner = ca.Function("turbine_channels", [x, rest, t, d, dt, p, L], [ca.vertcat(*y)])
    z = ca.MX.sym("z", c.nz)
    return ca.Function(
        "turbine_observe",
        [z, t, d, dt, p, L],
        [inner(z[:nx], z[nx:], t, d, dt, p, L)],
        ["z", "t", "d", "dt", "p", "L"],
        ["y"],
    )


def output_channels(model: Model) -> list[ch.Channel]:
    """The channels of a run, in the order of the observe Function's output."""
    units = model.units()
    descr = {q["name"]: q["description"] for q in model.manifest["states"]}
    states = [ch.Channel(n, units[n] or "-", descr[n]) for n in model.state_names]
    stc = ch.stc_channels() if "z1" in model.state_names else []
    return [*ch.channel_list(), *states, *ch.f0_channels(), *stc]


@functools.cache
def static_functions(c: Coupled):
    """(accelerations, φ0 update) at a state and its Jacobians in x, for the static start and the dt check.

    ``f(z, t, d, dt, p) -> (q̈, φ0_next)``, ``jac(z, t, d, dt, p) -> (∂q̈/∂x, ∂ẋ/∂x)`` with the controller's torque,
    the pitch and the induction a, a' frozen at their values in z, and the aerodynamic states (DBEMT, f_s) at
    their quasi-steady values there; ``aero_eq(z, t, d, dt, p)`` gives those values (y, v of DBEMT, f_s) and
    the loads at z twice (the load history of a steady past), in the order of `Coupled.split_aero` and
    `Coupled.split_loads`.
    """
    nd = c.wind.n_data
    x, rest = ca.MX.sym("x", c.nx), ca.MX.sym("rest", c.nz - c.nx)
    t, d, dt, p = ca.MX.sym("t"), ca.MX.sym("d", nd), ca.MX.sym("dt"), ca.MX.sym("p", len(c.p))
    coef = c.model.function("coeffs", c.variant)(c.unpack(p)[0])
    _, phi0, xc, pitch = c.split(ca.vertcat(x, rest))
    _, Om, wg, _, _ = c.model.function("rotor")(x, t, c.unpack(p)[0])
    _, Tg, _ = c.controller.step_function()(xc, wg, dt)
    still = ca.MX.zeros(3)  # the pitch frozen
    kin = _kinematics_function(c)(x, t, p, ca.vertcat(pitch, still))
    g = _tower(c, x, kin, p)
    w = _relative(c, g, kin, d)
    vx0, vy0 = _inflow(c, kin, Om, p, w)
    phi_next, a, ap = _induction_fn(c.bem)(phi0, vx0, vy0, pitch)
    ds = c.aero_options.dynamic_stall
    # The aerodynamic states at their quasi-steady values: DBEMT's v = (a vx0, a' vy0), f_s = f_s^st(α); the
    # loads of a steady past, the same at the last two step starts.
    fst = _aero(c, w, kin, pitch, a * vx0, ap * vy0, 0, p, ds)["fst"]
    Q = _aero(c, w, kin, pitch, a * vx0, ap * vy0, fst, p, ds)["Q"]
    Q_loaded = ca.densify(Q)[list(c.loaded)]
    frozen = ca.Function("frozen", [x, rest, t, d, dt, p], [a * vx0, ap * vy0, fst, Tg, Q_loaded, phi_next])
    un_f, ut_f, fs_f, Tg_f = (ca.MX.sym(s, n) for s, n in (("un", c.m), ("ut", c.m), ("fs", c.m), ("Tg", 1)))
    rhs = _rhs_function(c, ds)(x, t, d, pitch, Tg_f, un_f, ut_f, *([fs_f] if ds else []), p, coef)
    lin = ca.Function("lin", [x, rest, t, d, p, un_f, ut_f, fs_f, Tg_f], [rhs[c.nq :], ca.jacobian(rhs, x)])
    z = ca.MX.sym("z", c.nz)
    zx, zr = z[: c.nx], z[c.nx :]
    *fr, phi_z = frozen(zx, zr, t, d, dt, p)
    acc, A = lin(zx, zr, t, d, p, fr[0], fr[1], fr[2], fr[3])
    f = ca.Function("turbine_static", [z, t, d, dt, p], [acc, phi_z])
    jac = ca.Function("turbine_static_jac", [z, t, d, dt, p], [A[c.nq :, :], A])
    k = c.nx + c.m + 7
    states = ([(1 - DBEMT_K) * fr[0], (1 - DBEMT_K) * fr[1], fr[0], fr[1]] if c.n_dbemt else []) + [fr[2]] * ds
    states += [fr[4], fr[4]]
    aero_eq = ca.Function("turbine_aero_equilibrium", [z, t, d, dt, p], [ca.vertcat(z[k:k], *states)])
    return f, jac, aero_eq
