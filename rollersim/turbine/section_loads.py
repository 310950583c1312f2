"""Blade-root and tower-base loads and blade-tip deflections, by force summation as ElastoDyn computes them.

ElastoDyn (``ElastoDyn.f90``, the output channels of its OutListParameters) sums, over the blade elements
outboard of the root, the aerodynamic force minus the element's mass times (its acceleration + g ẑ, ẑ up),
and takes the moment of each about the root point: ``MomH0B = Σ r × (f_aero dr − m (a + g ẑ))``; ``RootMxc``,
``RootMyc`` are its components along the coned axes xc, yc, ``RootMxb``, ``RootMyb`` along the pitched blade
axes xb = cos θ xc − sin θ yc, yb = sin θ xc + cos θ yc (θ the blade pitch). The tower-base moment
``MomX0Trb`` sums in the same way everything above the tower base: the rotor, the nacelle, the yaw bearing
and the tower's own elements; ``TwrBsMxt``, ``TwrBsMyt`` are its components along xt (downwind) and yt
(lateral), the tower-base axes, inertial for an onshore tower. ``TipDxb``, ``TipDyb`` are the tip's
displacement from the undeflected pitch axis along xb, yb.

This module does the same on the model's own kinematics (`load_function`), so the loads are exactly those
the model's equations of motion balance. Force summation, not the mode-displacement estimate EI κ(root) q:
one assumed mode per direction misses part of a load's root curvature (the estimate is 0.85 of the summed
moment at 15 m/s in flap and edge; 0.891 for a uniform cantilever's first mode under a uniform load), while
the summation needs only the motion the modes give, which they describe well. The terms:

* **Aerodynamics**: the BEM loads at the 3 × 17 stations times their quadrature weights (the forces the
  virtual work of `rollersim.turbine.step` applies), at the stations' deflected positions.
* **Blade gravity and inertia**, distributed: a blade point's inertial position is affine in
  s̃ = (1, r, Φf, Φe, wf, we) (`rollersim.turbine.step._kinematics_function`), so are its velocity and its
  acceleration a = (∂v/∂x) ẋ (exact, forward AD along the state derivative the model gives). The moment
  ∫ μ (p − R) × (g − a) dr is then Σ_kl I_kl P_k × (g δ_l0 − A_l) with the blade's mass moments
  I_kl = ∫ μ s̃_k s̃_l dr, by the finite-element quadrature of the modal integrals (`load_parameters`): the
  entries the model has as parameters (mb0, mb1, Sf … Ge0, `derive.turbine`'s BLADE_INTEGRALS) are those
  to rounding, and the seven it does not (a mode shape or a foreshortening times a foreshortening, third and
  fourth order in the deflections) come with them.
* **The rest of the turbine** for the tower base, each body as the model has it: the hub mass at the apex,
  the hub's and the generator's spin inertia about the shaft (their angular momentum's rate, gyroscopic
  terms included), the nacelle's mass at its CM and its inertia, the yaw-bearing mass at the tower top, the
  rollers of turbine16 (inertia with their equivalent mass me, weight with their mass m, as in T and U), the
  TMD masses of turbine16_tmd (inertia and weight with their mass m).
* **The tower itself**: its two static shapes ψ1, ψ2 (unit top displacement, unit top slope,
  `rollersim.turbine.tower`) give the deflection u(z) = ψ1 q7 + ψ2 q10 (fore-aft; side-side q8, q9), so its
  weight adds g ∫ μ u dz about yt (P-delta) and its inertia −∫ μ (z − z_b) ü dz (`TowerTopPlane.mass_moments`).
  This is the model's own approximation of the tower (its Ritz reduction); the second tower mode's inertia,
  which the reduction does not represent, is missing from the moment too.

Not in the model, so not in the loads: the blades' pitch inertia and aerodynamic pitching moments (ElastoDyn
adds both to MomH0B), hub transverse inertia, tip brakes. SI units here (N m, m); the channels
(`rollersim.turbine.channels`) write the moments in kN m, as OpenFAST does.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from rollersim.blade.beam import beam_fe
from rollersim.turbine.coupled import N_BASIS, Coupled
from rollersim.turbine.structure import TurbineStructure


def _layout() -> dict[str, tuple[int, int]]:
    """Layout of the load-parameter vector (`load_parameters`): name → (offset, size)."""
    sizes = {"I": N_BASIS**2, "tip": N_BASIS, "r_root": 1, "z_base": 1, "tower": 8}
    offsets = np.concatenate([[0], np.cumsum(list(sizes.values()))])
    return {name: (int(offsets[i]), size) for i, (name, size) in enumerate(sizes.items())}


_LAYOUT = _layout()
N_LOAD_PARAMETERS = sum(size for _, size in _LAYOUT.values())


def _span_values(turbine: TurbineStructure, r: np.ndarray, Omega: float) -> np.ndarray:
    """s̃ = (1, r, Φf cos tw, Φe cos tw, wf, we, Φf sin tw, Φe sin tw) at radii `r` (N_BASIS × n).

    The station values of `coupled._stations` (with 1 for the blade index), tw the structural twist.
    """
    shapes = turbine.station_shapes(r, Omega)
    pf, pe, c, s = shapes["phi_f"], shapes["phi_e"], np.cos(shapes["twist"]), np.sin(shapes["twist"])
    return np.vstack([np.ones_like(r), r, pf * c, pe * c, shapes["w_f"], shapes["w_e"], pf * s, pe * s])


def load_parameters(turbine: TurbineStructure, Omega: float) -> np.ndarray:
    """The numbers `load_function` needs beyond the run vector p (module docstring), `N_LOAD_PARAMETERS` long.

    Parameters
    ----------
    turbine : TurbineStructure
        The structure.
    Omega : float
        Rotor speed of the mode shapes (rad/s), the run's operating speed.

    Returns
    -------
    numpy.ndarray
        The blade mass moments I (6 × 6, row-major; kg, kg m, … by entry) by the modes' own finite-element
        quadrature (Gauss points of `rollersim.blade.beam.beam_fe`), s̃ at the tip (-), the root radius (m),
        the tower-base height (m), and the tower's mass moments (fore-aft then side-side, each
        `TowerTopPlane.mass_moments` row-major).
    """
    blade = turbine.blade
    flap, _ = turbine.blade_modes(Omega)
    fe = beam_fe(
        blade.r, blade.mass_density, blade.flap_stiffness, blade.hub_radius, blade.tip_radius, flap.node_r.size - 1
    )
    s = _span_values(turbine, fe.x, Omega)
    moments = (s * (fe.w * fe.mu)) @ s.T
    tip = _span_values(turbine, np.array([blade.tip_radius]), Omega)[:, 0]
    tower = [turbine.tower_planes[plane].mass_moments.ravel() for plane in ("fore-aft", "side-side")]
    return np.concatenate([moments.ravel(), tip, [blade.hub_radius, turbine.tower.base_height], *tower])


def _rot(axis: int, angle):
    c, s = ca.cos(angle), ca.sin(angle)
    if axis == 1:
        return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))
    if axis == 2:
        return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def _nacelle(c: Coupled, x, pm):
    """R_N, the nacelle's body angular velocity (nacelle axes) and the tower top r_T (`derive.turbine._Kinematics`)."""
    q = {k: x[c.names[f"q{k}"]] for k in range(7, 12)}
    qd = {k: x[c.nq + c.names[f"q{k}"]] for k in range(7, 12)}
    R1, R2, R3 = _rot(1, -q[9]), _rot(2, q[10]), _rot(3, q[11])
    w3 = ca.mtimes(R1.T, ca.mtimes(R2.T, ca.vertcat(0, 0, qd[11])))
    w2 = ca.mtimes(R1.T, ca.vertcat(0, qd[10], 0))
    omega = w3 + w2 + ca.vertcat(-qd[9], 0, 0)
    r_T = ca.vertcat(q[7], q[8], pm[c.pidx("h_top")])
    return ca.mtimes(R3, ca.mtimes(R2, R1)), omega, r_T


def _blade_basis(c: Coupled, x, t, pm, a, j: int):
    """Blade j's position and velocity coefficients P_k, V_k (inertial) of s̃ (`_span_values`).

    The one place that calls the model's ``{model}_point`` (a blade point is Σ_k s̃_k P_k); the pitched modes
    move with the pitch a of `load_function`, and `rate` differentiates along ȧ.
    """
    point = c.model.function("point")
    pos, vel = [], []
    for k in range(N_BASIS):
        s = np.zeros(N_BASIS)
        s[0] = j
        if k:
            s[k] = 1.0
        p_k, v_k, _ = point(x, t, pm, a, ca.DM(s))
        pos.append(p_k - (pos[0] if k else 0))
        vel.append(v_k - (vel[0] if k else 0))
    return pos, vel


@functools.cache
def load_function(c: Coupled) -> ca.Function:
    """``loads(x, xd, t, p, a, a_dot, pos, force, L) -> (root_c, root_b, tower, tip_c, tip_b)`` (module docstring).

    Inputs: the structural state x and its derivative xd (the model's accelerations), the run vector p, the
    blade pitch a = (θ1..3, θ̇1..3) (rad, rad/s) and its rate a_dot = (θ̇1..3, θ̈1..3), the BEM stations'
    positions pos (3 × m, m) and forces (3 × m, N: load per length times the quadrature weight), the load
    parameters L (`load_parameters`). Outputs in N m and m:
    root_c (2 × 3: RootMxc, RootMyc of each blade), root_b (2 × 3: RootMxb, RootMyb), tower (2: TwrBsMxt,
    TwrBsMyt), tip_c (2 × 3: TipDxc, TipDyc), tip_b (2 × 3: TipDxb, TipDyb).
    """
    X = ca.SX
    x, xd, t = X.sym("x", c.nx), X.sym("xd", c.nx), X.sym("t")
    p, a, a_dot, L = X.sym("p", len(c.p)), X.sym("a", 6), X.sym("a_dot", 6), X.sym("L", N_LOAD_PARAMETERS)
    pitch = a[:3]
    pos, force = X.sym("pos", 3, c.m), X.sym("force", 3, c.m)
    pm = c.unpack(p)[0]
    par = {n: pm[i] for i, n in enumerate(c.model.param_names)}

    def field(name):
        k, n = _LAYOUT[name]
        return L[k : k + n]

    moments = ca.reshape(field("I"), N_BASIS, N_BASIS).T
    tip, r_root, z_base = field("tip"), field("r_root"), field("z_base")
    tower = ca.reshape(field("tower"), 4, 2)  # columns: fore-aft, side-side; rows: S0 (ψ1, ψ2), S1 (ψ1, ψ2)
    gvec = ca.vertcat(0, 0, -par["g"])
    base = ca.vertcat(0, 0, z_base)

    def rate(v):
        """d/dt of v(x, a) along the trajectory, ∂v/∂x · ẋ + ∂v/∂a · ȧ (the model is autonomous)."""
        return ca.jtimes(v, x, xd) + ca.jtimes(v, a, a_dot)

    def velocity(r):
        """The velocity of a point at r(q, θ) from the state's and the pitch's own rates, ∂r/∂q q̇ + ∂r/∂θ θ̇."""
        return ca.jtimes(r, x, ca.vertcat(x[c.nq :], ca.SX.zeros(c.nq))) + ca.jtimes(
            r, a, ca.vertcat(a[3:], ca.SX.zeros(3))
        )

    _, _, omega_gen, e_n, e_t = c.model.function("rotor")(x, t, pm)
    n = c.bem.n
    root_c, root_b, tip_c, tip_b = [], [], [], []
    M_base = ca.SX.zeros(3)
    bases = [_blade_basis(c, x, t, pm, a, j) for j in range(3)]
    # One forward sweep for all 3 × 6 acceleration coefficients (separate sweeps repeat the shared terms).
    acc = ca.vertsplit(rate(ca.vertcat(*(v for _, V in bases for v in V))), 3)
    for j, (P, _) in enumerate(bases):
        A = acc[j * N_BASIS : (j + 1) * N_BASIS]
        root = P[0] + r_root * P[1]
        xc, yc = e_n[:, j], -e_t[:, j]

        # ∫ μ (p − R) × (g − a) dr = Σ_kl I_kl P̃_k × (g δ_l0 − A_l), P̃_0 = P_0 − R, P̃_k = P_k (k ≥ 1), and
        # the resultant ∫ μ (g − a) dr, which carries the moment from the root to the tower base.
        arms = [P[0] - root, *P[1:]]
        loads = [gvec - A[0], *(-a for a in A[1:])]
        weighted = [sum(moments[k, l_] * loads[l_] for l_ in range(N_BASIS)) for k in range(N_BASIS)]
        M_root = sum(ca.cross(arms[k], weighted[k]) for k in range(N_BASIS))
        F_blade = weighted[0]
        sl = slice(j * n, (j + 1) * n)
        M_root += ca.sum2(ca.cross(pos[:, sl] - ca.repmat(root, 1, n), force[:, sl], 1))
        F_blade += ca.sum2(force[:, sl])
        if c.damper is not None:
            point = (_tmd if c.tmd else _roller)(c, x, par, P, e_n[:, j], e_t[:, j], pitch[j], j)
            inertia = par["m"] if c.tmd else par["me"]
            load = par["m"] * gvec - inertia * rate(velocity(point))
            M_root += ca.cross(point - root, load)
            F_blade += load
        M_base += M_root + ca.cross(root - base, F_blade)
        mxc, myc = ca.dot(M_root, xc), ca.dot(M_root, yc)
        d = sum(tip[k] * P[k] for k in range(N_BASIS)) - root  # tip minus the undeflected pitch axis's tip
        dxc, dyc = ca.dot(d, xc), ca.dot(d, yc)
        cp, sp = ca.cos(pitch[j]), ca.sin(pitch[j])
        root_c.append(ca.vertcat(mxc, myc))
        root_b.append(ca.vertcat(cp * mxc - sp * myc, sp * mxc + cp * myc))
        tip_c.append(ca.vertcat(dxc, dyc))
        tip_b.append(ca.vertcat(cp * dxc - sp * dyc, sp * dxc + cp * dyc))
    R_N, omega_N, r_T = _nacelle(c, x, pm)
    nac = r_T + ca.mtimes(R_N, ca.vertcat(par["x_nac"], 0, par["z_nac"]))
    for mass, point, acc in (
        (par["m_hub"], bases[0][0][0], rate(bases[0][1][0])),  # the apex: every blade's s̃ = 0 point
        (par["m_nac"], nac, rate(velocity(nac))),
        (par["m_top"], r_T, rate(velocity(r_T))),
    ):
        M_base += ca.cross(point - base, mass * (gvec - acc))
    b1 = ca.vertcat(ca.cos(par["tilt"]), 0, -ca.sin(par["tilt"]))  # shaft axis in nacelle axes, downwind
    spin_N = ca.dot(omega_N, b1)
    Omega = x[c.nq + c.names["q12"]]
    spin_momentum = par["J_hub"] * (Omega + spin_N) + par["J_gen"] * (omega_gen + spin_N)
    inertia_N = ca.diag(ca.vertcat(par["Ixx_nac"], par["Iyy_nac"], par["Izz_nac"]))
    H = ca.mtimes(R_N, spin_momentum * b1 + ca.mtimes(inertia_N, omega_N))
    M_base -= rate(H)
    q = {k: x[c.names[f"q{k}"]] for k in range(7, 11)}
    qdd = {k: xd[c.nq + c.names[f"q{k}"]] for k in range(7, 11)}
    for col, axis, (u, th), sign in ((0, 1, (7, 10), 1), (1, 0, (8, 9), -1)):
        S0, S1 = tower[0:2, col], tower[2:4, col]
        weight = par["g"] * (S0[0] * q[u] + S0[1] * q[th])
        inertia = S1[0] * qdd[u] + S1[1] * qdd[th]
        M_base[axis] += sign * (weight - inertia)
    outs = [ca.horzcat(*root_c), ca.horzcat(*root_b), M_base[:2], ca.horzcat(*tip_c), ca.horzcat(*tip_b)]
    return ca.Function(
        "turbine_section_loads",
        [x, xd, t, p, a, a_dot, pos, force, L],
        ca.cse(outs),
        ["x", "xd", "t", "p", "a", "a_dot", "pos", "force", "L"],
        ["root_c", "root_b", "tower", "tip_c", "tip_b"],
    )


def _roller(c: Coupled, x, par: dict, P: list, e_n, e_t, pitch, j: int):
    """Roller j's inertial position (turbine16; `derive.turbine.energies`).

    In the track's axes (flapwise, −edgewise, blade axis) at x0: (af qf, −(a qe + Re sin β), x0 + Re cos β)
    with β = b qe + θ; the track turns with γ = pitch + tw0 to feather about the blade axis zc = P_1 (the
    apex P_0, the coned axes e_n, −e_t).
    """
    qe, qf, theta = x[c.names[f"qe{j + 1}"]], x[c.names[f"qf{j + 1}"]], x[c.names[f"theta{j + 1}"]]
    beta = par["b"] * qe + theta
    l0, l1 = par["af"] * qf, -(par["a"] * qe + par["Re"] * ca.sin(beta))
    cg, sg = ca.cos(pitch + par["tw0"]), ca.sin(pitch + par["tw0"])
    p0, p1 = cg * l0 + sg * l1, cg * l1 - sg * l0  # derive.turbine._turn
    return P[0] + p0 * e_n - p1 * e_t + (par["x0"] + par["Re"] * ca.cos(beta)) * P[1]


def _tmd(c: Coupled, x, par: dict, P: list, e_n, e_t, pitch, j: int):
    """TMD j's inertial position (turbine16_tmd; `derive.turbine._tmd_point`, exact in the slope φ = b qe).

    In the section's axes at x0 (flapwise, −edgewise, blade axis): (af qf + z sin tw0, −(a qe + z cos tw0 cos φ),
    x0 − z cos tw0 sin φ), z along the pitched, untwisted blade frame's edgewise axis; turned with γ = pitch + tw0
    as the roller's track.
    """
    qe, qf, z = x[c.names[f"qe{j + 1}"]], x[c.names[f"qf{j + 1}"]], x[c.names[f"z{j + 1}"]]
    phi, ct, st = par["b"] * qe, ca.cos(par["tw0"]), ca.sin(par["tw0"])
    l0, l1 = par["af"] * qf + st * z, -(par["a"] * qe + ct * ca.cos(phi) * z)
    cg, sg = ca.cos(pitch + par["tw0"]), ca.sin(pitch + par["tw0"])
    p0, p1 = cg * l0 + sg * l1, cg * l1 - sg * l0  # derive.turbine._turn
    return P[0] + p0 * e_n - p1 * e_t + (par["x0"] - ct * ca.sin(phi) * z) * P[1]
