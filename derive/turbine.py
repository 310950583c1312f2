"""The coupled NREL 5 MW turbine (Zhang et al. 2014, Section 2) as energies, with and without roller dampers.

Two models come from this module:

* ``turbine13``: flap and edge modes of three blades, a 5-DOF tower top, rotor azimuth and generator rotation;
* ``turbine16``: the same with the roller of `derive.blade_roller` in each blade (the 2-DOF roller energies
  on the moving hub and at the varying rotor speed);
* ``turbine16_tmd``: turbine13 with a linear tuned mass damper in each blade (`tmd_energies`), the coupled
  counterpart of `derive.blade_roller`'s ``blade_tmd``: a point mass on a spring and dashpot moving by z_j along
  the edgewise axis of the pitched, untwisted blade frame at x0, where OpenFAST's ServoDyn mounts a blade StC.

Only positions, energies and generalised forces are written here; `derive.lagrange` forms M q̈ = f. The
kinematics follow ``shared/docs/turbine-13dof-notes.md`` §1–3 (called "notes" below), with these design
decisions ([REC] items of the notes):

* Frames (notes §1.2): inertial X1 downwind, X3 up. Nacelle R_N = R3(q11) R2(q10) R1(−q9) at the tower top
  (q7, q8, h_top). Shaft S = R_N R2(tilt), tilt > 0 raising the hub. Azimuth frame A_j = S R1(ψ_j),
  ψ_j = q12 + 2π(j−1)/3, ψ = 0 blade up. Coned blade frame C_j = A_j R2(−cone), cone > 0 tilting the
  blade upwind. Flap along e_n = C e1, edge along e_t = C(−e2), the direction of rotation.
* q12 and q13 are measured relative to the nacelle (notes §1.1), so the generator torque and the drivetrain
  react on the nacelle through the Lagrangian itself. q12 is the rotor azimuth itself, not its deviation
  from Ω0 t: the Lagrangian is then autonomous (the Jacobi integral is the energy) and the expanded
  energies have a third fewer terms than with ψ̇ = Ω0 + q̇12. q13 is the generator (HSS) angle minus N q12,
  i.e. −N × the drivetrain twist: it stays small, and the expanded spring energy ½ k_dt (q13/N)² has no
  cancellation between two growing angles (½ k_dt (q12 − φ_gen/N)² expanded at q12 ≈ 760 rad after 600 s
  would lose 9 digits of the twist energy).
* A blade point at distance r from the apex sits at p = (Φ_f q_f, −Φ_e q_e, r − ½ w_f q_f² − ½ w_e q_e²) in
  C, with w(r) = ∫₀ʳ Φ'² (axial foreshortening, notes §2): centrifugal stiffening Ω² ∫μ r w and the gravity
  axial term come out of T and U at the actual rotor speed, so the Jacobi integral holds with Ω free.
* T and U are truncated at second order in the small DOFs (blade modes, tower top; ψ, ψ̇, q13 and the roller
  angle θ stay exact): linear structural dynamics on the exactly rotating rotor. M then depends on ψ, on the
  roller states and, in the rows of q12 (whose rate is not small), on the deflections. The span integrals of
  the truncated integrand are modal-integral parameters (`BLADE_INTEGRALS`), supplied at run time by the
  modal analysis. The rollers' kinetic energy is exact, as point masses in Kane's factored form
  (`roller_particles`, `derive.lagrange.Particle`).
* The station kinematics (`station_functions`) are exact in the same position: they project the BEM loads
  onto every DOF by virtual work.
* The blade modes are ElastoDyn's: flap and edge shapes along the section's principal axes, turned from the
  rotor-plane axes by pitch + structural twist (`_modal_point`); the pitch is a prescribed coordinate (inputs),
  the twist enters through twisted modal integrals and the pitch through the `Pitched` atoms.
* The roller (eqs. 8, 11, 17–20) sits at x0 along the blade axis, its track in the plane of the edgewise axis
  at x0 and the blade axis, as in eq. (11) (no foreshortening and no flap slope of the track), carried by
  Φ_e(x0) q_e along the edgewise axis and Φ_f(x0) q_f along the flapwise one: fixed in the blade, the track
  turns with pitch + tw0, tw0 = tw(x0).
* The TMD's mount is carried the same way; its axis is the pitched blade frame's edgewise one (no twist),
  turned toward the blade axis by the edgewise slope Φ_e'(x0) q_e as the roller's track. Its energies are
  truncated at second order like the blade's (z is small): a linear damper on the exactly rotating rotor.
"""

from __future__ import annotations

from functools import cache

import sympy as sp
from sympy.core.function import ArgumentIndexError

from derive.lagrange import LagrangianSystem, Particle
from derive.spec import ExtraFunction, ModelSpec, Quantity

SOURCE = "derive/turbine.py"

#: Default smoothing rate of the roller friction sign (rad/s); the reasoning is that of `derive.blade_roller`.
EPS_DEFAULT = 1e-3

N_BLADES = 3

t = sp.Symbol("t", real=True)

# ---------------------------------------------------------------- coordinates (notes §1.1)
QF = sp.symbols("qf1 qf2 qf3", real=True)
QE = sp.symbols("qe1 qe2 qe3", real=True)
QT = sp.symbols("q7 q8 q9 q10 q11", real=True)
q12, q13 = sp.symbols("q12 q13", real=True)
THETA = sp.symbols("theta1 theta2 theta3", real=True)
# The linear TMDs' displacements (turbine16_tmd): ServoDyn's blade StC Y DOF, one per blade.
ZT = sp.symbols("z1 z2 z3", real=True)
Q13 = (*QF, *QE, *QT, q12, q13)
Q16 = (*Q13, *THETA)
Q16T = (*Q13, *ZT)
# Blade pitch angles, rates and accelerations: prescribed coordinates (inputs), positive to feather as
# OpenFAST's BlPitch (ElastoDyn: the pitched frame j turns from the coned frame i about −i3, module docstring).
PITCH = sp.symbols("pitch1:4", real=True)
PITCH_RATE = sp.symbols("pitch1_dot pitch2_dot pitch3_dot", real=True)
PITCH_ACC = sp.symbols("pitch1_ddot pitch2_ddot pitch3_ddot", real=True)


def _rate(s: sp.Symbol) -> sp.Symbol:
    return sp.Symbol(f"{s.name}_dot", real=True)


RATE = {s: _rate(s) for s in (*Q16, *ZT)}
q7, q8, q9, q10, q11 = QT

#: Position of each coordinate in q, by name.
INDEX13 = {s.name: i for i, s in enumerate(Q13)}
INDEX16 = {s.name: i for i, s in enumerate(Q16)}
INDEX16T = {s.name: i for i, s in enumerate(Q16T)}

# ---------------------------------------------------------------- parameters
_P = {}


def _par(name: str, unit: str, description: str) -> sp.Symbol:
    sym = sp.Symbol(name, real=True)
    _P[name] = Quantity(sym, unit, description)
    return sym


mb0 = _par("mb0", "kg", "blade mass, int mu dr")
mb1 = _par("mb1", "kg m", "blade first moment about the apex, int mu r dr")
mb2 = _par("mb2", "kg m^2", "blade second moment about the apex, int mu r^2 dr")
# Twisted modal integrals: tw(r) is the structural twist (StrcTwst), c = cos tw, s = sin tw.
Sf_c = _par("Sf_c", "kg", "int mu Phi_f cos(tw) dr")
Sf_s = _par("Sf_s", "kg", "int mu Phi_f sin(tw) dr")
Se_c = _par("Se_c", "kg", "int mu Phi_e cos(tw) dr")
Se_s = _par("Se_s", "kg", "int mu Phi_e sin(tw) dr")
Sf1_c = _par("Sf1_c", "kg m", "int mu r Phi_f cos(tw) dr")
Sf1_s = _par("Sf1_s", "kg m", "int mu r Phi_f sin(tw) dr")
Se1_c = _par("Se1_c", "kg m", "int mu r Phi_e cos(tw) dr")
Se1_s = _par("Se1_s", "kg m", "int mu r Phi_e sin(tw) dr")
mff = _par("mff", "kg", "flap modal mass, int mu Phi_f^2 dr")
mee = _par("mee", "kg", "edge modal mass, int mu Phi_e^2 dr")
mfe = _par("mfe", "kg", "int mu Phi_f Phi_e dr")
Cff2 = _par("Cff2", "kg", "int mu Phi_f^2 cos(2 tw) dr")
Sff2 = _par("Sff2", "kg", "int mu Phi_f^2 sin(2 tw) dr")
Cee2 = _par("Cee2", "kg", "int mu Phi_e^2 cos(2 tw) dr")
See2 = _par("See2", "kg", "int mu Phi_e^2 sin(2 tw) dr")
Cfe2 = _par("Cfe2", "kg", "int mu Phi_f Phi_e cos(2 tw) dr")
Sfe2 = _par("Sfe2", "kg", "int mu Phi_f Phi_e sin(2 tw) dr")
kf = _par("kf", "N/m", "flap elastic modal stiffness int EI Phi_f''^2 dr (no centrifugal part)")
ke = _par("ke", "N/m", "edge elastic modal stiffness int EI Phi_e''^2 dr (no centrifugal part)")
Gf1 = _par("Gf1", "kg", "int mu r w_f dr, w_f(r) = int_0^r Phi_f'^2: centrifugal stiffening Omega^2 Gf1")
Ge1 = _par("Ge1", "kg", "int mu r w_e dr, w_e(r) = int_0^r Phi_e'^2: centrifugal stiffening Omega^2 Ge1")
Gf0 = _par("Gf0", "kg/m", "int mu w_f dr: gravity axial stiffness g Gf0 cos(psi)")
Ge0 = _par("Ge0", "kg/m", "int mu w_e dr: gravity axial stiffness g Ge0 cos(psi)")
cf = _par("cf", "N s/m", "flap modal viscous damping, 2 zeta omega m")
ce = _par("ce", "N s/m", "edge modal viscous damping, 2 zeta omega m")
_PLANE = {}
for _pl, _what in (("fa", "fore-aft (q7, q10)"), ("ss", "side-side (q8, q9)")):
    for _kind, _units, _label in (
        ("M", ("kg", "kg m", "kg m^2"), "tower Ritz mass"),
        ("K", ("N/m", "N", "N m/rad"), "tower-top stiffness"),
        ("C", ("N s/m", "N s", "N m s/rad"), "tower damping"),
    ):
        for _ij, _u in zip(("uu", "ut", "tt"), _units, strict=True):
            _PLANE[f"{_kind}{_pl}_{_ij}"] = _par(f"{_kind}{_pl}_{_ij}", _u, f"{_label} {_ij}, {_what}")
Mtw_yaw = _par("Mtw_yaw", "kg m^2", "tower torsion Ritz inertia (q11)")
Ktw_yaw = _par("Ktw_yaw", "N m/rad", "tower torsion stiffness (q11)")
Ctw_yaw = _par("Ctw_yaw", "N m s/rad", "tower torsion damping (q11)")
m_top = _par("m_top", "kg", "point mass at the tower top (yaw bearing), moves with q7, q8")
m_nac = _par("m_nac", "kg", "nacelle mass")
x_nac = _par("x_nac", "m", "nacelle CM downwind of the yaw axis (NacCMxn)")
z_nac = _par("z_nac", "m", "nacelle CM above the tower top (NacCMzn)")
Ixx_nac = _par("Ixx_nac", "kg m^2", "nacelle inertia about its CM, nacelle x axis")
Iyy_nac = _par("Iyy_nac", "kg m^2", "nacelle inertia about its CM, nacelle y axis")
Izz_nac = _par("Izz_nac", "kg m^2", "nacelle inertia about its CM, yaw axis (NacYIner - m_nac x_nac^2)")
m_hub = _par("m_hub", "kg", "hub mass, at the rotor apex")
J_hub = _par("J_hub", "kg m^2", "hub inertia about the shaft (HubIner; the blades are explicit)")
J_gen = _par("J_gen", "kg m^2", "generator inertia about the HSS (GenIner)")
N_gear = _par("N_gear", "-", "gearbox ratio, HSS/LSS speed")
k_dt = _par("k_dt", "N m/rad", "drivetrain torsional spring on q12 - q13/N_gear, LSS (DTTorSpr)")
c_dt = _par("c_dt", "N m s/rad", "drivetrain torsional damper, LSS (DTTorDmp)")
overhang = _par("overhang", "m", "yaw axis to rotor apex along the shaft, positive upwind (-OverHang)")
z_sh = _par("z_sh", "m", "shaft/yaw-axis intersection above the tower top (Twr2Shft)")
tilt = _par("tilt", "rad", "shaft tilt, positive raising the hub (-ShftTilt)")
cone = _par("cone", "rad", "precone, positive tilting the blades upwind (-PreCone)")
h_top = _par("h_top", "m", "tower-top height above the ground (positions and gravity reference only)")
g = _par("g", "m/s^2", "acceleration of gravity")
# The roller, with the names of derive.blade_roller; identical in the three blades.
me = _par("me", "kg", "equivalent pendulum mass of the roller (eq. 8)")
m = _par("m", "kg", "physical roller mass")
Re = _par("Re", "m", "equivalent pendulum length R - r (eq. 8)")
a = _par("a", "-", "edge mode shape at the damper, Phi_e(x0)")
b = _par("b", "1/m", "edge mode slope at the damper, Phi_e'(x0)")
af = _par("af", "-", "flap mode shape at the damper, Phi_f(x0)")
x0 = _par("x0", "m", "damper distance from the rotor apex along the blade axis")
tw0 = _par("tw0", "rad", "structural twist at the damper, tw(x0): the track turns with pitch + tw0")
mu = _par("mu", "-", "rolling-friction coefficient")
eps = _par("eps", "rad/s", "smoothing rate of tanh(theta_dot/eps); used by *_smooth functions only")
# The linear TMD (turbine16_tmd), with the names of derive.blade_roller's blade_tmd: mass m, spring kt, dashpot ct.
kt = _par("kt", "N/m", "spring stiffness of each blade's TMD (before the centrifugal softening m Omega^2)")
ct = _par("ct", "N s/m", "dashpot coefficient of each blade's TMD")
#: The TMD's mass is the roller's physical-mass symbol ``m``; described as the TMD's in turbine16_tmd.
TMD_MASS = Quantity(m, "kg", "mass of each blade's TMD")

TWISTED = (Sf_c, Sf_s, Se_c, Se_s, Sf1_c, Sf1_s, Se1_c, Se1_s, Cff2, Sff2, Cee2, See2, Cfe2, Sfe2)
PARAMS13 = (
    *(mb0, mb1, mb2, mff, mee, mfe, *TWISTED, kf, ke, Gf1, Ge1, Gf0, Ge0, cf, ce),
    *_PLANE.values(),
    *(Mtw_yaw, Ktw_yaw, Ctw_yaw, m_top, m_nac, x_nac, z_nac, Ixx_nac, Iyy_nac, Izz_nac),
    *(m_hub, J_hub, J_gen, N_gear, k_dt, c_dt, overhang, z_sh, tilt, cone, h_top, g),
)
ROLLER_PARAMS = (me, m, Re, a, b, af, x0, tw0, mu, eps)
PARAMS16 = (*PARAMS13, *ROLLER_PARAMS)
TMD_PARAMS = (m, kt, ct, a, b, af, x0, tw0)
PARAMS16T = (*PARAMS13, *TMD_PARAMS)


# ---------------------------------------------------------------- span integrals
class Pitched(sp.Function):
    """∫ μ g(r) cos(k(β + tw(r))) dr (kind 0) or ∫ μ g(r) sin(k(β + tw(r))) dr (kind 1), β a blade's pitch.

    Arguments (kind, k, C, S, β) with C = ∫ μ g cos(k tw) dr and S = ∫ μ g sin(k tw) dr, parameters: kind 0 is
    C cos kβ − S sin kβ, kind 1 is S cos kβ + C sin kβ. An atom of the energies, so that the pitch enters M and f
    through 14 such factors a blade (computed once per evaluation) instead of being expanded in cos β, sin β
    into every term. d/dβ turns kind 0 into −k · kind 1 and kind 1 into k · kind 0 (`fdiff`); `explicit`
    is the expression the emitter translates (cos 2β, sin 2β from cos β, sin β).
    """

    nargs = 5

    def _eval_is_real(self):
        return True

    def explicit(self) -> sp.Expr:
        """The closed form in cos β, sin β."""
        kind, k, C, S, beta = self.args
        c, s = sp.cos(beta), sp.sin(beta)
        ck, sk = (c, s) if k == 1 else (c**2 - s**2, 2 * s * c)
        return C * ck - S * sk if kind == 0 else S * ck + C * sk

    def fdiff(self, argindex=1):
        """∂/∂β (argument 5); the other arguments are constants of the model."""
        kind, k, C, S, beta = self.args
        if argindex != 5:
            raise ArgumentIndexError(self, argindex)
        return -k * Pitched(1, k, C, S, beta) if kind == 0 else k * Pitched(0, k, C, S, beta)


# Symbols standing for the functions of the span coordinate inside ∫ μ(r) (…) dr: r, the foreshortenings
# and the mode shapes' components along e_n and e_t at pitch β and twist tw(r), θ = β + tw:
# n_f = Φ_f cos θ, t_f = Φ_f sin θ, n_e = −Φ_e sin θ, t_e = Φ_e cos θ.
_r, _Wf, _We, _Nf, _Tf, _Ne, _Te = sp.symbols("_r _w_f _w_e _n_f _t_f _n_e _t_e", real=True)
_SPAN = (_r, _Wf, _We, _Nf, _Tf, _Ne, _Te)
#: The 14 pitched modal integrals of a blade, by name: (kind, k, C, S); their ring placeholders per blade.
_PITCHED = {
    "Nf": (0, 1, Sf_c, Sf_s),
    "Tf": (1, 1, Sf_c, Sf_s),
    "Ne": (1, 1, Se_c, Se_s),  # ∫ μ n_e = −(this)
    "Te": (0, 1, Se_c, Se_s),
    "Nf1": (0, 1, Sf1_c, Sf1_s),
    "Tf1": (1, 1, Sf1_c, Sf1_s),
    "Ne1": (1, 1, Se1_c, Se1_s),  # ∫ μ r n_e = −(this)
    "Te1": (0, 1, Se1_c, Se1_s),
    "ff_c": (0, 2, Cff2, Sff2),
    "ff_s": (1, 2, Cff2, Sff2),
    "ee_c": (0, 2, Cee2, See2),
    "ee_s": (1, 2, Cee2, See2),
    "fe_c": (0, 2, Cfe2, Sfe2),
    "fe_s": (1, 2, Cfe2, Sfe2),
}
_KP = {(name, j): sp.Symbol(f"_P_{name}{j + 1}", real=True) for name in _PITCHED for j in range(3)}


def _blade_integrals(j: int) -> dict:
    """∫ μ · monomial dr → its value for blade j: a parameter or a combination of blade j's pitched integrals.

    From θ = β + tw: cos²θ = (1 + cos 2θ)/2, sin θ cos θ = sin 2θ/2, sin²θ = (1 − cos 2θ)/2.
    """
    K = {name: _KP[name, j] for name in _PITCHED}
    h = sp.S.Half
    return {
        sp.S.One: mb0,
        _r: mb1,
        _r**2: mb2,
        _Wf: Gf0,
        _We: Ge0,
        _r * _Wf: Gf1,
        _r * _We: Ge1,
        _Nf: K["Nf"],
        _Tf: K["Tf"],
        _Ne: -K["Ne"],
        _Te: K["Te"],
        _r * _Nf: K["Nf1"],
        _r * _Tf: K["Tf1"],
        _r * _Ne: -K["Ne1"],
        _r * _Te: K["Te1"],
        _Nf**2: h * (mff + K["ff_c"]),
        _Nf * _Tf: h * K["ff_s"],
        _Tf**2: h * (mff - K["ff_c"]),
        _Ne**2: h * (mee - K["ee_c"]),
        _Ne * _Te: -h * K["ee_s"],
        _Te**2: h * (mee + K["ee_c"]),
        _Nf * _Ne: -h * K["fe_s"],
        _Nf * _Te: h * (mfe + K["fe_c"]),
        _Tf * _Ne: h * (K["fe_c"] - mfe),
        _Tf * _Te: h * K["fe_s"],
    }


#: The modal-integral parameters (supplied at run time by the modal analysis).
BLADE_INTEGRALS = (mb0, mb1, mb2, mff, mee, mfe, *TWISTED, Gf1, Ge1, Gf0, Ge0)

# ---------------------------------------------------------------- algebra
#: Bookkeeping factor of the small DOFs: every small coordinate and rate carries one power.
_EPS = sp.Symbol("_order", positive=True)
ORDER = 2
_TOWER = (*QT, *(RATE[s] for s in QT))
# Placeholders of the sines and cosines: azimuths ψ_j, roller angles β_j = b q_e,j + θ_j, the roller tracks'
# angles pitch_j + tw0 (`Pitched` atoms in the result), tilt, cone.
_SP = sp.symbols("_s_psi1:4", real=True)
_CP = sp.symbols("_c_psi1:4", real=True)
_SB = sp.symbols("_s_beta1:4", real=True)
_CB = sp.symbols("_c_beta1:4", real=True)
_SPI = sp.symbols("_s_track1:4", real=True)
_CPI = sp.symbols("_c_track1:4", real=True)
_ST, _CT, _SC, _CC = sp.symbols("_s_tilt _c_tilt _s_cone _c_cone", real=True)
_CIRCLES = (
    *zip(_SP, _CP, strict=True),
    *zip(_SB, _CB, strict=True),
    *zip(_SPI, _CPI, strict=True),
    (_ST, _CT),
    (_SC, _CC),
)

#: Azimuths ψ_j of the blades (notes §1.2): q12 is blade 1's.
PSI = tuple(q12 + 2 * sp.pi * j / N_BLADES for j in range(N_BLADES))


class _Exact:
    """Exact trigonometry in SymPy expressions (station kinematics)."""

    def __init__(self):
        self.zero, self.one, self.half = sp.S.Zero, sp.S.One, sp.S.Half

    def sym(self, s):
        return s

    def small(self, s):
        return s

    def trunc(self, e):
        return e

    def cos_sin_small(self, x):
        return sp.cos(x), sp.sin(x)

    def tilt(self):
        return sp.cos(tilt), sp.sin(tilt)

    def cone(self):
        return sp.cos(cone), sp.sin(cone)


class _Series:
    """Polynomials in a SymPy ring (energies), truncated at second order after every product.

    Every sine and cosine is a placeholder symbol and the small DOFs carry the bookkeeping factor. Ring
    arithmetic is ~10× faster than `sympy.expand` on these sums (energies of both models in ~3 s).
    """

    #: Placeholder pairs (sin, cos) reduced by `on_circle`; further generators of a subclass's ring.
    circles = _CIRCLES
    extra_symbols: tuple[sp.Symbol, ...] = ()

    def __init__(self):
        symbols = [_EPS, *Q16, *(RATE[s] for s in Q16), *PITCH_RATE, *_SPAN, *PARAMS16, *_KP.values()]
        symbols += [s for pair in self.circles for s in pair]
        symbols += self.extra_symbols
        unique = list(dict.fromkeys(symbols))
        self.ring, *gens = sp.ring(unique, sp.QQ)
        self.gen = dict(zip(unique, gens, strict=True))
        self.pos = {s: i for i, s in enumerate(unique)}
        self.zero, self.one, self.half = self.ring.zero, self.ring.one, self.ring(sp.S.Half)

    def sym(self, s):
        return self.gen[s]

    def small(self, s):
        return self.gen[_EPS] * self.gen[s]

    def _filter(self, e, keep):
        return self.ring.from_dict({m: c for m, c in e.items() if keep(m)})

    def trunc(self, e):
        i = self.pos[_EPS]
        return self._filter(e, lambda m: m[i] <= ORDER)

    def cos_sin_small(self, x):
        return self.one - x * x * self.half, x  # second-order series

    def tilt(self):
        return self.gen[_CT], self.gen[_ST]

    def cone(self):
        return self.gen[_CC], self.gen[_SC]

    def first_order_in_tower(self, e):
        """Drop the terms of second order in the tower-top DOFs (used for the TMDs, see `tmd_energies`)."""
        idx = [self.pos[s] for s in _TOWER]
        return self._filter(e, lambda m: sum(m[i] for i in idx) < 2)

    def on_circle(self, e):
        """Reduce modulo s² + c² = 1 for every placeholder pair (canonical: s of degree ≤ 1)."""
        for s, c in self.circles:
            i, cg = self.pos[s], self.gen[c]
            out = self.zero
            for mono, coef in e.items():
                k = mono[i]
                if k < 2:
                    out += self.ring({mono: coef})
                else:
                    reduced = list(mono)
                    reduced[i] = k % 2
                    out += self.ring({tuple(reduced): coef}) * (self.one - cg * cg) ** (k // 2)
            e = out
        return e

    def span_integral(self, e, j: int):
        """∫ μ (e) dr over blade j, term by term, by the modal integrals of `_blade_integrals`."""
        idx = [self.pos[s] for s in _SPAN]
        table = {key: self.ring(value) for key, value in _blade_integrals(j).items()}
        out = self.zero
        for mono, coef in e.items():
            key = sp.Mul(*(s ** mono[i] for s, i in zip(_SPAN, idx, strict=True)))
            if key not in table:
                raise ValueError(f"no modal integral for ∫ μ {key} dr")
            rest = list(mono)
            for i in idx:
                rest[i] = 0
            out += self.ring({tuple(rest): coef}) * table[key]
        return out

    def to_expr(self, e) -> sp.Expr:
        """Back to SymPy, with the bookkeeping removed and the sines and cosines put back."""
        expr = e.as_expr().subs(_EPS, 1)
        sub = {_ST: sp.sin(tilt), _CT: sp.cos(tilt), _SC: sp.sin(cone), _CC: sp.cos(cone)}
        for j in range(N_BLADES):
            beta = b * QE[j] + THETA[j]
            sub |= {_SP[j]: sp.sin(PSI[j]), _CP[j]: sp.cos(PSI[j]), _SB[j]: sp.sin(beta), _CB[j]: sp.cos(beta)}
            track = (sp.cos(tw0), sp.sin(tw0), PITCH[j])  # cos, sin of pitch_j + tw0
            sub |= {_CPI[j]: Pitched(0, 1, *track), _SPI[j]: Pitched(1, 1, *track)}
            sub |= {_KP[name, j]: Pitched(*args, PITCH[j]) for name, args in _PITCHED.items()}
        return expr.xreplace(sub)


def _rot1(c, s, z, o):
    return [[o, z, z], [z, c, -s], [z, s, c]]


def _rot2(c, s, z, o):
    return [[c, z, s], [z, o, z], [-s, z, c]]


def _rot3(c, s, z, o):
    return [[c, -s, z], [s, c, z], [z, z, o]]


def _mm(A, B):
    return [[sum((A[i][k] * B[k][j] for k in range(1, 3)), A[i][0] * B[0][j]) for j in range(3)] for i in range(3)]


def _mv(A, v):
    return [sum((A[i][k] * v[k] for k in range(1, 3)), A[i][0] * v[0]) for i in range(3)]


def _tr(A):
    return [[A[j][i] for j in range(3)] for i in range(3)]


def _cross(u, v):
    return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]


def _add(*vs):
    return [sum(c[1:], c[0]) for c in zip(*vs, strict=True)]


class _Kinematics:
    """Positions and velocities of the turbine's points, as 3-lists in the algebra `alg` (`_Exact`, `_Series`)."""

    def __init__(self, alg):
        self.alg = A = alg
        z, o = A.zero, A.one
        tr = A.trunc
        # Tower-top rotation R_N = R3(q11) R2(q10) R1(−q9) (notes §1.2).
        angles = (-A.small(q9), A.small(q10), A.small(q11))
        rates = (-A.small(RATE[q9]), A.small(RATE[q10]), A.small(RATE[q11]))
        cs = [A.cos_sin_small(x) for x in angles]
        R1, R2, R3 = _rot1(*cs[0], z, o), _rot2(*cs[1], z, o), _rot3(*cs[2], z, o)
        self.R_N = [[tr(x) for x in row] for row in _mm(_mm(R3, R2), R1)]
        # Body angular velocity of the nacelle, in nacelle axes.
        w3 = _mv(_tr(R1), _mv(_tr(R2), [z, z, rates[2]]))
        w2 = _mv(_tr(R1), [z, rates[1], z])
        self.omega_N = [tr(x) for x in _add(w3, w2, [rates[0], z, z])]
        self.ct, self.st = A.tilt()
        self.cc, self.sc = A.cone()
        self.R_tilt = _rot2(self.ct, self.st, z, o)
        self.b1 = [self.ct, z, -self.st]  # shaft axis in N, downwind
        self.rho_H = [-A.sym(overhang) * self.ct, z, A.sym(z_sh) + A.sym(overhang) * self.st]
        self.r_T = [A.small(q7), A.small(q8), A.sym(h_top)]
        self.v_T = [tr(x) for x in _mv(_tr(self.R_N), [A.small(RATE[q7]), A.small(RATE[q8]), z])]
        self.psi_dot = A.sym(RATE[q12])

    def fixed_point_velocity(self, rho):
        """Velocity, in nacelle axes, of a point fixed in the nacelle at rho: R_Nᵀ ṙ_T + ω_N × rho (m/s)."""
        return [self.alg.trunc(x) for x in _add(self.v_T, _cross(self.omega_N, rho))]

    def height(self, rho):
        """Height above the ground of the point at rho in nacelle axes (m)."""
        return self.alg.trunc(self.r_T[2] + _mv(self.R_N, rho)[2])

    def azimuth_frame(self, cpsi, spsi):
        """R_CN = R2(tilt) R1(ψ) R2(−cone): coned blade axes in nacelle axes."""
        z, o = self.alg.zero, self.alg.one
        return _mm(_mm(self.R_tilt, _rot1(cpsi, spsi, z, o)), _rot2(self.cc, -self.sc, z, o))

    def rotor_velocity(self, R_CN, p, p_dot):
        """Velocity, in coned blade axes, of the point at p (blade axes) moving at ṗ relative to them.

        v = R_CNᵀ (v_T + ω_N × ρ_H) + ω_C × p + ṗ with ω_C = R_CNᵀ ω_N + ψ̇ R2(cone) e1 (notes §2), where
        R2(cone) e1 = (cos cone, 0, −sin cone) is the shaft axis in coned blade axes.
        """
        v_H = self.fixed_point_velocity(self.rho_H)
        RT = _tr(R_CN)
        omega_C = _add(_mv(RT, self.omega_N), [self.psi_dot * self.cc, self.alg.zero, -self.psi_dot * self.sc])
        v = _add(_mv(RT, v_H), _cross([self.alg.trunc(x) for x in omega_C], p), p_dot)
        return [self.alg.trunc(x) for x in v]

    def spin_rate(self):
        """Absolute spin rate of the rotor about the shaft, ψ̇ + ω_N·b1 (rad/s)."""
        return self.alg.trunc(self.psi_dot + sum(w * b_ for w, b_ in zip(self.omega_N, self.b1, strict=True)))


def _dot(alg, u, v):
    return alg.trunc(sum((x * y for x, y in zip(u, v, strict=True)), alg.zero))


def _turn(c, s, v):
    """R3(−γ) v for cos γ = c, sin γ = s: a vector given in axes turned by γ to feather, in the unturned axes."""
    return [c * v[0] + s * v[1], c * v[1] - s * v[0], v[2]]


def _turned_point(c, s, rate, local, local_dot, zero):
    """Position and rate of a point at `local` (moving at `local_dot`) in axes turned by γ(t) about e3, γ̇ = rate.

    d/dt R3(−γ) = γ̇ R3(−γ) (−[e3]×): the rotation adds γ̇ (local1, −local0, 0) turned.
    """
    p = _turn(c, s, local)
    spin = [local[1] * rate, -local[0] * rate, zero]
    return p, _add(_turn(c, s, local_dot), _turn(c, s, spin))


def _modal_point(A, shapes, r, w, q, q_d, rate):
    """Position and rate in coned blade axes of a blade point with mode components `shapes` = (n_f, t_f, n_e, t_e).

    ElastoDyn's modes (OpenFAST ElastoDyn theory; Jonkman et al. 2009 §2 for the NREL 5 MW): the flap shape
    Φ_f q_f acts along the section's flapwise principal axis and the edge shape Φ_e q_e along its edgewise one
    (toward the leading edge), both turned from (e_n, e_t) by θ = pitch + tw(r) to feather, pitch = BlPitch and
    tw = StrcTwst: p = (n_f q_f + n_e q_e, −(t_f q_f + t_e q_e), r − ½ w_f q_f² − ½ w_e q_e²). The pitch turns
    (n, t) at `rate`: d(n, t)/dt = rate · (−t, n).
    """
    (nf, tf, ne, te), (wf, we), (qf, qe), (qf_d, qe_d) = shapes, w, q, q_d
    n, t = nf * qf + ne * qe, tf * qf + te * qe
    p = [n, -t, r - (wf * qf * qf + we * qe * qe) * A.half]
    p_dot = [nf * qf_d + ne * qe_d - rate * t, -(tf * qf_d + te * qe_d + rate * n), -(wf * qf * qf_d + we * qe * qe_d)]
    return p, p_dot


def _blade_point(kin: _Kinematics, j: int, span: dict):
    """Position and rate of a point of blade j in coned blade axes (`_modal_point`, notes §2 foreshortening).

    The pitch rate is first order (like the deflections), so its products with the deflections' rates drop from
    T: ElastoDyn's blade kinematics neglect the pitch rate altogether.
    """
    A = kin.alg
    r, Wf, We, Nf, Tf, Ne, Te = (span[s] for s in _SPAN)
    q = (A.small(QF[j]), A.small(QE[j]))
    q_d = (A.small(RATE[QF[j]]), A.small(RATE[QE[j]]))
    return _modal_point(A, (Nf, Tf, Ne, Te), r, (Wf, We), q, q_d, A.small(PITCH_RATE[j]))


@cache
def energies(with_roller: bool) -> tuple[sp.Expr, sp.Expr]:
    """Kinetic and potential energy T, U of the turbine (J), truncated at second order (module docstring).

    T (notes §3): blades ½∫μ|ṙ|², tower Ritz mass, tower-top point mass, nacelle (translation and rotation),
    hub mass at the apex and its spin inertia, generator spin inertia (HSS parallel to the shaft). U: blade
    bending, tower-top stiffness, drivetrain torsion (notes §4.4), gravity of blades, nacelle, hub and rollers
    (physical mass m, eq. 14). The rollers' ½ me |V|² (eqs. 8, 12) is not in T: it is exact, in Kane's
    factored form (`roller_particles`).
    """
    A = _Series()
    G = A.sym
    kin = _Kinematics(A)
    T, U = A.zero, A.zero
    span = {s: G(s) for s in _SPAN}
    for j in range(N_BLADES):
        R_CN = kin.azimuth_frame(G(_CP[j]), G(_SP[j]))
        p, p_dot = _blade_point(kin, j, span)
        v = kin.rotor_velocity(R_CN, p, p_dot)
        T += A.span_integral(_dot(A, v, v), j) * A.half
        U += G(g) * A.span_integral(kin.height(_add(kin.rho_H, _mv(R_CN, p))), j)
        U += (G(kf) * G(QF[j]) ** 2 + G(ke) * G(QE[j]) ** 2) * A.half
        if with_roller:  # the roller's weight (eq. 14); its kinetic energy is a particle (`roller_particles`)
            qf, qe = A.small(QF[j]), G(QE[j])  # exact in q_e and θ, as the 2-DOF model (eq. 11)
            local = [G(af) * qf, -(G(a) * qe + G(Re) * G(_SB[j])), G(x0) + G(Re) * G(_CB[j])]
            p_r = _turn(G(_CPI[j]), G(_SPI[j]), local)  # the track turns with pitch + tw0
            U += G(m) * G(g) * kin.height(_add(kin.rho_H, _mv(R_CN, p_r)))
    # Tower top (notes §4.3): the same 2×2 Ritz form in both planes, q9 and q10 being the bending slopes.
    for pl, (u, th) in (("fa", (q7, q10)), ("ss", (q8, q9))):
        Muu, Mut, Mtt = (G(_PLANE[f"M{pl}_{k}"]) for k in ("uu", "ut", "tt"))
        Kuu, Kut, Ktt = (G(_PLANE[f"K{pl}_{k}"]) for k in ("uu", "ut", "tt"))
        du, dth = G(RATE[u]), G(RATE[th])
        T += (Muu * du * du + 2 * Mut * du * dth + Mtt * dth * dth) * A.half
        U += (Kuu * G(u) ** 2 + 2 * Kut * G(u) * G(th) + Ktt * G(th) ** 2) * A.half
    T += (G(Mtw_yaw) * G(RATE[q11]) ** 2 + G(m_top) * (G(RATE[q7]) ** 2 + G(RATE[q8]) ** 2)) * A.half
    U += G(Ktw_yaw) * G(q11) ** 2 * A.half
    # Nacelle, rigid in N.
    rho_nac = [G(x_nac), A.zero, G(z_nac)]
    v_nac = kin.fixed_point_velocity(rho_nac)
    w = kin.omega_N
    T += G(m_nac) * _dot(A, v_nac, v_nac) * A.half
    T += A.trunc(G(Ixx_nac) * w[0] ** 2 + G(Iyy_nac) * w[1] ** 2 + G(Izz_nac) * w[2] ** 2) * A.half
    U += G(g) * (G(m_nac) * kin.height(rho_nac) + G(m_hub) * kin.height(kin.rho_H))
    # Hub and generator: spin inertias about the shaft (transverse inertias neglected).
    v_hub = kin.fixed_point_velocity(kin.rho_H)
    T += G(m_hub) * _dot(A, v_hub, v_hub) * A.half
    spin = kin.spin_rate()
    T += G(J_hub) * A.trunc(spin * spin) * A.half
    # HSS parallel to the shaft, spinning at N ψ̇ + q̇13 relative to the nacelle.
    gen = G(N_gear) * kin.psi_dot + G(RATE[q13]) + spin - kin.psi_dot
    T += G(J_gen) * A.trunc(gen * gen) * A.half
    T_expr, U_expr = (A.to_expr(A.on_circle(A.trunc(e))) for e in (T, U))
    U_expr += k_dt * (q13 / N_gear) ** 2 / 2  # notes §4.4: twist q12 − φ_gen/N = −q13/N
    return T_expr, U_expr


# Placeholders of cos, sin of the twist at the TMD, tw0: its axis is the pitched blade frame's, untwisted.
_STW, _CTW = sp.symbols("_s_tw0 _c_tw0", real=True)


class _TmdSeries(_Series):
    """`_Series` with the TMDs' coordinates, rates and parameters and the placeholders of cos tw0, sin tw0."""

    circles = (*_CIRCLES, (_STW, _CTW))
    extra_symbols = (*ZT, *(RATE[s] for s in ZT), kt, ct)

    def to_expr(self, e) -> sp.Expr:
        """`_Series.to_expr` with cos tw0, sin tw0 put back."""
        return super().to_expr(e).xreplace({_STW: sp.sin(tw0), _CTW: sp.cos(tw0)})


def _tmd_point(A, j: int):
    """Position and rate of blade j's TMD mass in coned blade axes (second order in the small DOFs).

    The mount is the blade point at x0, carried by the deflection Φ_f(x0) q_f, Φ_e(x0) q_e along the section's
    principal axes at x0 (turned by pitch + tw0, as the roller's track). The mass moves by z along the edgewise
    axis of the pitched, untwisted blade frame: the frame in which OpenFAST's ServoDyn mounts a blade StC and
    moves it with the blade's deflection (OpenFAST docs, ServoDyn "Structural Control", blade StC; its Y DOF,
    `rollersim.export.stc`). In the section's axes at x0 that axis is (sin tw0, −cos tw0, 0) (`_turn` by
    −tw0), and the blade's edgewise slope φ = Φ_e'(x0) q_e turns it toward the blade axis as it turns the roller's
    track (eq. 11; derive.blade_roller.tmd_position): −e2 → cos φ (−e2) − sin φ e3. Nothing of the rotating
    frame is added by hand: ½ m |v|² with v = `_Kinematics.rotor_velocity` holds the centrifugal softening
    −½ m Ω² z², the Coriolis coupling with the rotor and the blades, and the centrifugal pull along the
    turned axis.
    """
    G = A.sym
    qf, qe, z = (A.small(s[j]) for s in (QF, QE, ZT))
    qf_d, qe_d, z_d = (A.small(RATE[s[j]]) for s in (QF, QE, ZT))
    st, c_tw = G(_STW), G(_CTW)
    phi, phi_d = G(b) * qe, G(b) * qe_d
    c_phi, s_phi = A.cos_sin_small(phi)
    local = [G(af) * qf + st * z, -(G(a) * qe + c_tw * c_phi * z), G(x0) - c_tw * s_phi * z]
    # d/dt of the second-order series: d(cos φ) = −φ φ̇ = −s_phi φ̇, d(sin φ) = φ̇ (1 − φ²/2) ≈ c_phi φ̇.
    local_dot = [
        G(af) * qf_d + st * z_d,
        -(G(a) * qe_d + c_tw * (c_phi * z_d - s_phi * phi_d * z)),
        -c_tw * (s_phi * z_d + c_phi * phi_d * z),
    ]
    local, local_dot = ([A.trunc(x) for x in v] for v in (local, local_dot))
    # The section's axes at x0 turn with pitch + tw0 (placeholders of its cos, sin, as for the roller's track).
    return _turned_point(G(_CPI[j]), G(_SPI[j]), A.small(PITCH_RATE[j]), local, local_dot, A.zero)


@cache
def tmd_energies() -> tuple[sp.Expr, sp.Expr]:
    """T, U of ``turbine16_tmd`` (J): turbine13's and a linear TMD's in each blade (`_tmd_point`).

    T adds ½ m |v|² of each mass (a point mass, no rotary inertia), U its weight m g h and the spring ½ kt z².
    The masses' terms of second order in the tower-top DOFs are dropped (their share of the tower-top mass
    and gyroscopic matrices, m/(rotor–nacelle mass) ≲ 1e-4); the first-order ones carry the hub motion into
    the TMD and its reaction onto the tower.
    """
    T13, U13 = energies(False)
    A = _TmdSeries()
    G = A.sym
    kin = _Kinematics(A)
    T, U = A.zero, A.zero
    for j in range(N_BLADES):
        R_CN = kin.azimuth_frame(G(_CP[j]), G(_SP[j]))
        p, p_dot = _tmd_point(A, j)
        v = kin.rotor_velocity(R_CN, p, p_dot)
        T += G(m) * A.first_order_in_tower(_dot(A, v, v)) * A.half
        U += G(m) * G(g) * kin.height(_add(kin.rho_H, _mv(R_CN, p)))
        U += G(kt) * A.small(ZT[j]) ** 2 * A.half
    T_tmd, U_tmd = (A.to_expr(A.on_circle(A.trunc(e))) for e in (T, U))
    return T13 + T_tmd, U13 + U_tmd


def _coordinates(with_roller: bool, tmd: bool = False) -> tuple[sp.Symbol, ...]:
    """The coordinates of turbine13, turbine16 (`with_roller`) or turbine16_tmd (`tmd`)."""
    return Q16T if tmd else Q16 if with_roller else Q13


def generalised_forces(
    with_roller: bool, smooth: bool, tmd: bool = False
) -> tuple[tuple[sp.Expr, ...], tuple[sp.Symbol, ...]]:
    """Non-conservative generalised forces and the input symbols (notes §3, §4.2; eqs. 17–20 for the rollers).

    Q = u_Q (external, e.g. aerodynamic, one per DOF) − structural damping; the generator torque Tg (HSS)
    does work −Tg δφ_gen = −Tg (N δq12 + δq13); the drivetrain damper acts on the twist rate −q̇13/N; the
    roller friction is eq. (18) with the
    normal force of eq. (17) at the rotor's absolute spin rate. A TMD's dashpot ct acts between the mass and the
    blade along z: virtual work −ct ż δz (as derive.blade_roller's blade_tmd).
    """
    coords = _coordinates(with_roller, tmd)
    u_Q = {s: sp.Symbol(f"Q_{s.name}", real=True) for s in coords}
    Tg = sp.Symbol("Tg", real=True)
    d = {s: RATE[s] for s in coords}
    Q = {s: u_Q[s] for s in coords}
    for j in range(N_BLADES):
        Q[QF[j]] -= cf * d[QF[j]]
        Q[QE[j]] -= ce * d[QE[j]]
    for pl, (u, th) in (("fa", (q7, q10)), ("ss", (q8, q9))):
        Q[u] -= _PLANE[f"C{pl}_uu"] * d[u] + _PLANE[f"C{pl}_ut"] * d[th]
        Q[th] -= _PLANE[f"C{pl}_ut"] * d[u] + _PLANE[f"C{pl}_tt"] * d[th]
    Q[q11] -= Ctw_yaw * d[q11]
    twist_rate = -d[q13] / N_gear  # δ(twist) = −δq13/N
    Q[q13] += c_dt * twist_rate / N_gear - Tg
    Q[q12] -= N_gear * Tg
    if with_roller:
        # ω_N·b1 at first order in the tower-top angles: −q̇9 cos(tilt) − q̇11 sin(tilt).
        spin = _Kinematics(_Exact()).spin_rate().subs(dict.fromkeys((q9, q10, q11), 0))
        for j in range(N_BLADES):
            rate = d[THETA[j]]
            normal = m * Re * rate**2 + m * x0 * spin**2 * sp.cos(b * QE[j] + THETA[j])  # eq. (17)
            sign = sp.tanh(rate / eps) if smooth else sp.sign(rate)
            Q[THETA[j]] -= mu * Re * normal * sign  # eqs. (18), (20)
    if tmd:
        for j in range(N_BLADES):
            Q[ZT[j]] -= ct * d[ZT[j]]
    return tuple(Q[s] for s in coords), (*u_Q.values(), Tg, *PITCH, *PITCH_RATE, *PITCH_ACC)


def roller_particles() -> tuple[Particle, ...]:
    """The rollers as point masses me (eq. 8: the rolling inertia in the equivalent mass) at their exact positions.

    The roller of blade j sits on its track at (a_f q_f, −(a q_e + Re sin β), x0 + Re cos β) in the section's
    axes at x0, β = b q_e + θ (eqs. 11-12), turned by pitch + tw0 (fixed in the blade), carried by the coned
    blade frame, the nacelle and the tower top (`_Kinematics`, exact). Its ½ me |ṙ|² is exact in every DOF
    (`derive.lagrange.Particle`): the expanded energy had to drop its second order in the tower top and
    took three quarters of turbine16's M and f.
    """
    kin = _Kinematics(_Exact())
    out = []
    for j in range(N_BLADES):
        R_CN = kin.azimuth_frame(sp.cos(PSI[j]), sp.sin(PSI[j]))
        beta = b * QE[j] + THETA[j]
        local = [af * QF[j], -(a * QE[j] + Re * sp.sin(beta)), x0 + Re * sp.cos(beta)]
        c, s = sp.cos(PITCH[j]), sp.sin(PITCH[j])  # cos, sin of pitch + tw0, expanded (tw0 is a parameter)
        p_r = _turn(c * sp.cos(tw0) - s * sp.sin(tw0), s * sp.cos(tw0) + c * sp.sin(tw0), local)
        out.append(Particle(me, sp.ImmutableMatrix(_add(kin.r_T, _mv(kin.R_N, _add(kin.rho_H, _mv(R_CN, p_r)))))))
    return tuple(out)


def turbine_system(with_roller: bool, smooth: bool = False, tmd: bool = False) -> LagrangianSystem:
    """The Lagrangian system of ``turbine16`` (with_roller), ``turbine16_tmd`` (tmd) or ``turbine13``."""
    T, U = tmd_energies() if tmd else energies(with_roller)
    Q, inputs = generalised_forces(with_roller, smooth, tmd)
    coords = _coordinates(with_roller, tmd)
    small = (*QF, *QE, *QT, *(ZT if tmd else ()))
    return LagrangianSystem(
        name=_model_name(with_roller, tmd),
        t=t,
        q=coords,
        qd=tuple(RATE[s] for s in coords),
        T=T,
        U=U,
        Q=Q,
        params=PARAMS16T if tmd else PARAMS16 if with_roller else PARAMS13,
        inputs=inputs,
        prescribed=tuple(zip(PITCH, PITCH_RATE, PITCH_ACC, strict=True)),
        small=(*small, *(RATE[s] for s in small), *PITCH_RATE, *PITCH_ACC),
        particles=roller_particles() if with_roller and not tmd else (),
    )


def _model_name(with_roller: bool, tmd: bool = False) -> str:
    return "turbine16_tmd" if tmd else "turbine16" if with_roller else "turbine13"


# ---------------------------------------------------------------- station kinematics (exact)
s_blade, s_r, s_fc, s_ec, s_w_f, s_w_e, s_fs, s_es = sp.symbols(
    "blade r phi_fc phi_ec w_f w_e phi_fs phi_es", real=True
)
STATION = (
    Quantity(s_blade, "-", "blade index 0, 1, 2 (azimuth offset 2 pi blade/3)"),
    Quantity(s_r, "m", "distance of the station from the rotor apex along the blade axis"),
    Quantity(s_fc, "-", "flap mode shape times cos(twist) at the station, Phi_f(r) cos tw(r)"),
    Quantity(s_ec, "-", "edge mode shape times cos(twist) at the station, Phi_e(r) cos tw(r)"),
    Quantity(s_w_f, "1/m", "int_0^r Phi_f'^2 (foreshortening; 0 ignores this second-order term)"),
    Quantity(s_w_e, "1/m", "int_0^r Phi_e'^2 (foreshortening; 0 ignores this second-order term)"),
    Quantity(s_fs, "-", "flap mode shape times sin(twist) at the station, Phi_f(r) sin tw(r)"),
    Quantity(s_es, "-", "edge mode shape times sin(twist) at the station, Phi_e(r) sin tw(r)"),
)
#: The pitch argument ``a`` of the station functions: angles then rates (the u entries of the same names).
PITCH_ARG = tuple(Quantity(s, "rad", f"pitch angle of blade {j + 1}, positive to feather") for j, s in enumerate(PITCH))
PITCH_ARG += tuple(Quantity(s, "rad/s", f"pitch rate of blade {j + 1}") for j, s in enumerate(PITCH_RATE))
_PITCH_INPUTS = PITCH_ARG + tuple(
    Quantity(s, "rad/s^2", f"pitch acceleration of blade {j + 1}") for j, s in enumerate(PITCH_ACC)
)


def _selected() -> tuple[sp.Expr, ...]:
    """The station's blade: its flap and edge coordinates, their rates, its pitch and pitch rate.

    The blade index selects them by Lagrange weights in it, exactly 1 and 0 at the integers 0, 1, 2 (a symbolic
    index keeps one Function for all three blades).
    """
    weights = [sp.prod([(s_blade - k) / (j - k) for k in range(N_BLADES) if k != j]) for j in range(N_BLADES)]
    return tuple(
        sum(wj * dof[j] for j, wj in enumerate(weights))
        for dof in (QF, QE, [RATE[q] for q in QF], [RATE[q] for q in QE], PITCH, PITCH_RATE)
    )


def _station_frame():
    """Kinematics, azimuth and coned blade axes R_CN of the station's blade."""
    kin = _Kinematics(_Exact())
    psi = q12 + 2 * sp.pi * s_blade / N_BLADES
    return kin, kin.azimuth_frame(sp.cos(psi), sp.sin(psi))


def _station_point(pitch_rate=None):
    """Position and rate of the station in coned blade axes: `_blade_point` in the station's affine values.

    `pitch_rate` replaces the selected blade's pitch rate (a symbol standing for it, for `_station_basis`).
    """
    qf, qe, qf_d, qe_d, pitch, rate = _selected()
    rate = rate if pitch_rate is None else pitch_rate
    c, s = sp.cos(pitch), sp.sin(pitch)
    # cos θ, sin θ of θ = pitch + tw expanded: Φ cos θ = c Φc − s Φs, Φ sin θ = s Φc + c Φs.
    shapes = (c * s_fc - s * s_fs, s * s_fc + c * s_fs, -(s * s_ec + c * s_es), c * s_ec - s * s_es)
    return _modal_point(_Exact(), shapes, s_r, (s_w_f, s_w_e), (qf, qe), (qf_d, qe_d), rate)


def _station_geometry(coords: tuple[sp.Symbol, ...]):
    """Exact inertial position, velocity, partial velocities ∂pos/∂q and unit vectors e_n, e_t of a station.

    The velocity is ∂pos/∂q q̇ + ∂pos/∂pitch pitch_rate (the position does not depend on t).
    """
    kin, R_CN = _station_frame()
    p, _ = _station_point()
    pos = sp.Matrix(_add(kin.r_T, _mv(kin.R_N, _add(kin.rho_H, _mv(R_CN, p)))))
    J = pos.jacobian(coords)
    vel = J * sp.Matrix([RATE[s] for s in coords]) + pos.jacobian(PITCH) * sp.Matrix(PITCH_RATE)
    R = sp.Matrix(_mm(kin.R_N, R_CN))
    e_n, e_t = R.col(0), -R.col(1)
    return pos, vel, J, e_n, e_t


def _station_basis(coords: tuple[sp.Symbol, ...]) -> tuple[sp.Matrix, ...]:
    """Partial velocities along e_n, e_t of a station as coefficients of s̃ = (1, r, Φfc, Φec, wf, we, Φfs, Φes).

    The velocity in coned blade axes (`_Kinematics.rotor_velocity`, the rate form of `_station_geometry`'s
    position, exact) is linear in the rates q̇ and the blade's pitch rate and affine in s̃: row k ≥ 1 is
    ∂J/∂s̃_k, row 0 is J at s̃ = 0. Taken in blade axes, where e_n and e_t are unit vectors, and unexpanded,
    the three blades' coefficients cost about half the instructions of the inertial Jacobian projected on
    e_n, e_t. Returns J_n, J_t (N_BASIS × ndof, rates q̇) and P_n, P_t (N_BASIS × 1, the pitch rate).
    """
    kin, R_CN = _station_frame()
    rate = sp.Symbol("_pitch_rate", real=True)
    p, p_dot = _station_point(rate)
    v = kin.rotor_velocity(R_CN, p, p_dot)
    span = (s_r, s_fc, s_ec, s_w_f, s_w_e, s_fs, s_es)
    at_zero = dict.fromkeys(span, 0)
    out = [
        sp.Matrix([[Ji.xreplace(at_zero) for Ji in J], *([sp.diff(Ji, s) for Ji in J] for s in span)])
        for w in (v[0], -v[1])  # along e_n = C e1 and e_t = −C e2
        for J in ([sp.diff(w, RATE[s]) for s in coords], [sp.diff(w, rate)])
    ]
    return out[0], out[2], out[1], out[3]


def station_functions(with_roller: bool, tmd: bool = False) -> tuple[ExtraFunction, ...]:
    """``{model}_station``, ``{model}_basis``, ``{model}_point`` and ``{model}_rotor`` (the README's interface)."""
    coords = _coordinates(with_roller, tmd)
    pos, vel, J, e_n, e_t = _station_geometry(coords)
    station = ExtraFunction(
        what="station",
        args=("x", "t", "p", "a", "s"),
        extra_args={"a": PITCH_ARG, "s": STATION},
        outputs=(
            ("v_n", sp.Matrix([(e_n.T * vel)[0]])),
            ("v_t", sp.Matrix([(e_t.T * vel)[0]])),
            ("J_n", e_n.T * J),
            ("J_t", e_t.T * J),
            ("pos", pos),
        ),
        description="blade station: velocity along e_n, e_t (m/s), partial velocities (1 x ndof), position (m)",
    )
    Jn, Jt, Pn, Pt = _station_basis(coords)
    basis = ExtraFunction(
        what="basis",
        args=("x", "t", "p", "a", "b"),
        extra_args={"a": PITCH_ARG, "b": STATION[:1]},
        outputs=(("Jn", Jn), ("Jt", Jt), ("Pn", Pn), ("Pt", Pt)),
        description="J_n, J_t (1 x ndof) and P_n, P_t (along blade b's pitch rate) of blade b's stations = sum "
        "over k of s_k row k, s = (1, r, phi_fc, phi_ec, w_f, w_e, phi_fs, phi_es)",
    )
    point = ExtraFunction(
        what="point",
        args=("x", "t", "p", "a", "s"),
        extra_args={"a": PITCH_ARG, "s": STATION},
        outputs=(("pos", pos), ("vel", vel), ("J", J)),
        description="blade station in the inertial frame: position (m), velocity (m/s), d pos/dq (3 x ndof)",
    )
    kin = _Kinematics(_Exact())
    psis = list(PSI)
    frames = [sp.Matrix(_mm(kin.R_N, kin.azimuth_frame(sp.cos(ps), sp.sin(ps)))) for ps in psis]
    rotor = ExtraFunction(
        what="rotor",
        args=("x", "t", "p"),
        extra_args={},
        outputs=(
            ("psi", sp.Matrix(psis)),
            ("Omega", sp.Matrix([kin.psi_dot])),
            ("omega_gen", sp.Matrix([N_gear * RATE[q12] + RATE[q13]])),
            ("e_n", sp.Matrix.hstack(*(R.col(0) for R in frames))),
            ("e_t", sp.Matrix.hstack(*(-R.col(1) for R in frames))),
        ),
        description="azimuths (rad), rotor and generator speed relative to the nacelle (rad/s), blade axes",
    )
    return station, basis, point, rotor


# ---------------------------------------------------------------- model specs
def _quantities(with_roller: bool, tmd: bool = False) -> tuple[tuple[Quantity, ...], tuple[Quantity, ...]]:
    desc = {}
    for j in range(N_BLADES):
        desc[QF[j]] = ("m", f"flap tip displacement of blade {j + 1}, along e_n (downwind)")
        desc[QE[j]] = ("m", f"edge tip displacement of blade {j + 1}, along e_t (direction of rotation)")
        desc[THETA[j]] = ("rad", f"roller angle in blade {j + 1}, as theta of blade_roller")
        desc[ZT[j]] = (
            "m",
            f"TMD displacement in blade {j + 1} from its mount at x0 along the pitched, untwisted blade frame's "
            "edgewise axis (ServoDyn's blade StC Y), positive as qe",
        )
    desc |= {
        q7: ("m", "tower-top fore-aft translation along X1 (downwind)"),
        q8: ("m", "tower-top side-side translation along X2"),
        q9: ("rad", "tower-top rotation about -X1 (side-side slope)"),
        q10: ("rad", "tower-top rotation about +X2 (fore-aft slope)"),
        q11: ("rad", "tower-top rotation about +X3 (torsion)"),
        q12: ("rad", "rotor azimuth of blade 1 relative to the nacelle, 0 = blade up (LSS)"),
        q13: ("rad", "generator (HSS) rotation relative to the nacelle minus N_gear q12 (= -N_gear x twist)"),
    }
    coords = _coordinates(with_roller, tmd)
    states = tuple(Quantity(s, *desc[s]) for s in coords)
    states += tuple(Quantity(RATE[s], f"{desc[s][0]}/s", f"rate of {s.name}") for s in coords)
    _, inputs = generalised_forces(with_roller, smooth=False, tmd=tmd)
    units = {s.name: "m" for s in (*QF, *QE, *ZT, q7, q8)}
    n = len(coords)
    inq = tuple(
        Quantity(u, "N" if units.get(s.name) else "N m", f"external generalised force on {s.name} (aerodynamics)")
        for s, u in zip(coords, inputs[:n], strict=True)
    )
    inq += (Quantity(inputs[n], "N m", "generator torque on the HSS, braking the generator when > 0"),)
    return states, inq + _PITCH_INPUTS


def models() -> list[ModelSpec]:
    """The models this module defines, ready for `derive.emit`."""
    specs = []
    for with_roller in (False, True):
        name = "turbine16" if with_roller else "turbine13"
        states, inputs = _quantities(with_roller)
        if with_roller:
            variants = {"": turbine_system(True, smooth=False), "smooth": turbine_system(True, smooth=True)}
            options = {
                "friction": {"": "sign(theta_dot)", "smooth": "tanh(theta_dot/eps)"},
                "eps_default": EPS_DEFAULT,
                "order": ORDER,
                "lagrange": "polynomial",
                "solve": "ldl",
                "evaluation": "horner",
            }
            description = "NREL 5 MW turbine with a roller damper in each blade, 16-DOF (Zhang et al. 2014, Sec. 2-3)"
        else:
            variants = {"": turbine_system(False)}
            options = {"order": ORDER, "lagrange": "polynomial", "solve": "ldl", "evaluation": "horner"}
            description = (
                "NREL 5 MW turbine, 13-DOF: blade flap/edge, tower top, rotor, generator (Zhang et al. 2014, Sec. 2)"
            )
        specs.append(
            ModelSpec(
                name=name,
                description=description,
                source=SOURCE,
                variants=variants,
                states=states,
                inputs=inputs,
                time=Quantity(t, "s", "time (the turbine's equations are autonomous; t is unused)"),
                params=tuple(_P[s.name] for s in (PARAMS16 if with_roller else PARAMS13)),
                options=options,
                extra=station_functions(with_roller),
            )
        )
    states, inputs = _quantities(False, tmd=True)
    specs.append(
        ModelSpec(
            name="turbine16_tmd",
            description="NREL 5 MW turbine with a linear tuned mass damper in each blade, 16-DOF "
            "(turbine13 + ServoDyn-style blade StC Y DOFs)",
            source=SOURCE,
            variants={"": turbine_system(False, tmd=True)},
            states=states,
            inputs=inputs,
            time=Quantity(t, "s", "time (the turbine's equations are autonomous; t is unused)"),
            params=tuple(TMD_MASS if s is m else _P[s.name] for s in PARAMS16T),
            options={"order": ORDER, "lagrange": "polynomial", "solve": "ldl", "evaluation": "horner"},
            extra=station_functions(False, tmd=True),
        )
    )
    return specs
