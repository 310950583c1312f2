"""Output channels of a turbine run, named, scaled and defined as OpenFAST's wherever OpenFAST has one.

Every channel is computed inside the compiled output function of `rollersim.turbine.step` from the state of
the coupled model at a sample (structure, BEM induction, controller, pitch actuator) by `channel_values`:
this module holds the definitions, step.py supplies the physical quantities they are made of.

OpenFAST definitions followed (ElastoDyn, ServoDyn, AeroDyn output lists; OpenFAST's OutListParameters):

* ``RotSpeed`` [rpm]: rotor speed about the shaft relative to the nacelle (ElastoDyn LSSTipVxa), q̇12.
* ``GenSpeed`` [rpm]: generator (HSS) speed relative to the nacelle, q̇13.
* ``Azimuth`` [deg]: blade 1 azimuth, 0 blade 1 up, positive with the rotation (ElastoDyn LSSTipPxa), in [0, 360).
* ``BldPitch1..3`` [deg]: blade pitch (the actuator's output).
* ``GenTq`` [kN m]: generator torque on the HSS (ServoDyn GenTq).
* ``GenPwr`` [kW]: electrical power, GenEff·GenTq·GenSpeed (ServoDyn GenPwr; GenEff = 94.4 % for the
  NREL 5 MW, `Baseline.generator_efficiency`, which is why its region-3 mechanical power is 5 MW/0.944).
* ``RotTorq`` [kN m]: low-speed-shaft torque (ElastoDyn LSShftMxa): the drivetrain spring and damper,
  k_dt (q12 − q13/N) + c_dt (q̇12 − q̇13/N). ``RotPwr`` [kW] = RotTorq·RotSpeed (ElastoDyn RotPwr).
* ``RotThrust`` [kN]: low-speed-shaft axial force (ElastoDyn LSShftFxa), the force the rotor (blades and
  hub) puts on the shaft along the shaft axis b1 (downwind): b1·(F_aero + F_gravity − m_rotor a_cm). It
  includes the rotor weight's component along the tilted shaft (m_rotor g sin(tilt), +94 kN for the NREL
  5 MW) and the rotor's inertial load; a_cm is the exact acceleration of the rotor's centre of mass.
* ``RtAeroFxh`` [N], ``RtAeroMxh`` [N m], ``RtAeroPwr`` [W]: aerodynamic thrust along the shaft, torque
  about it, and aerodynamic power RtAeroMxh·RotSpeed (AeroDyn, hub coordinates).
* ``OoPDefl1..3``, ``IPDefl1..3`` [m]: out-of-plane and in-plane tip deflection (ElastoDyn TipDxc, TipDyc;
  coned coordinates: xc downwind, yc = zc × xc): the deflected tip's position minus the undeflected one's
  along xc, yc (`rollersim.turbine.section_loads`). With Φ(tip) = 1, e_n = xc, e_t = −yc (the edge
  coordinate is positive in the direction of rotation, yc points against it) and the modes along the tip
  section's principal axes, turned by θ = pitch + tw(tip) (derive/turbine.py, as ElastoDyn), this is
  OoPDefl = q_f cos θ − q_e sin θ and IPDefl = −(q_f sin θ + q_e cos θ) to first order.
* ``TTDspFA``, ``TTDspSS`` [m]: tower-top translation along xt (downwind) and yt (lateral, = X2): q7, q8.
  ``TTDspRoll``, ``TTDspPtch``, ``TTDspTwst`` [deg]: tower-top rotation about xt (= −q9), yt (= q10) and
  zt (= q11).
* ``Wind1VelX`` [m/s]: wind speed along X1 at the rotor apex (InflowWind).
* ``RootMxc1..3``, ``RootMyc1..3`` [kN m]: blade root moments about the coned axes xc (in-plane moment, from
  the in-plane forces) and yc (out-of-plane moment), ElastoDyn's MomH0B components: the moment about the
  root of the aerodynamic, gravitational and inertial loads on the blade outboard of it (force summation,
  `rollersim.turbine.section_loads`). ``RootMxb1..3``, ``RootMyb1..3`` [kN m]: the same about the pitched
  blade axes xb = cos θ xc − sin θ yc, yb = sin θ xc + cos θ yc (θ = BldPitch, ElastoDyn's j1, j2). Positive
  RootMyc: thrust bending the blade downwind; positive RootMxc: a load along the rotation (blade 1 at 90°
  azimuth under its weight).
* ``TwrBsMxt``, ``TwrBsMyt`` [kN m]: tower-base roll (side-side) and pitch (fore-aft) moments about xt, yt,
  ElastoDyn's MomX0Trb: every load above the tower base, the tower's own weight and inertia included.
  Positive TwrBsMyt: thrust.
* ``TipDxb1..3``, ``TipDyb1..3`` [m]: blade-tip displacement from the undeflected pitch axis along xb, yb
  (ElastoDyn TipDxb, TipDyb; flapwise and edgewise in the pitched blade frame). OoPDefl, IPDefl are the same
  displacement along xc, yc.

* ``BStC1_B1_YQ`` … ``BStC1_B3_YQ`` [m], ``BStC1_B1_YQD`` … [m/s]: with a linear TMD in each blade
  (turbine16_tmd), the displacement and rate of blade j's TMD along the pitched blade frame's yb, the Y DOF of
  ServoDyn's blade structural control (StC) number 1 on blade j (ServoDyn outputs BStC<n>_B<j>_YQ, YQD). The
  model's z_j is along −yb (the direction of rotation at zero pitch, as q_e), so YQ = −z_j.

The project's own channels: every state of the model by its manifest name (``qf1`` … ``q13_dot``, with
rollers ``theta1..3``, with TMDs ``z1..3``), and the edgewise modal loads ``f0_1..3`` (N) defined in
`F0_DEFINITION`, ``f0``
(= ``f0_1``, the name `rollersim simulate --load` reads), and their aerodynamic part ``f0aero_1..3`` (N); the
consistent reduced model's excitation built from them is defined in `EXCITATION_DEFINITION`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

RPM = 60 / (2 * math.pi)
DEG = 180 / math.pi

F0_DEFINITION = """\
f0_j (N), the edgewise modal load of blade j, is defined as the load that makes the reduced 2-DOF model of
rollersim simulate (the `blade` model without a damper, `blade_roller` with a roller; paper eqs. 21-22;
`blade_tmd` with a linear TMD) reproduce exactly the edgewise motion q_e,j(t) of blade j in this run:

    f0_j = (M2 x2_ddot - f2(x2, f0 = 0))[0],   x2 = (q_e,j, theta_j) (a TMD: z_j) and their rates from this run,

with the 2-DOF parameters taken from the turbine model itself: m0 = mee, c0 = ce, k0 = ke + Omega0^2 Ge1
(the elastic and centrifugal stiffness of eq. 15) with Omega0 the run's operating rotor speed, Omega = Omega0,
and the roller's me, m, Re, a, b, x0, mu (a TMD's m, kt, ct, a, b, x0).
It therefore holds every term of blade j's edgewise equation in the 13/16-DOF model that the 2-DOF model does
not have: the aerodynamic edgewise load (with the aerodynamic damping of the motion as it happened), the
blade's own gravity (g Se sin psi, 1P), the periodic gravity stiffness (g Ge0 cos psi), the change of the
centrifugal terms with the actual rotor speed, and the inertial coupling to the tower top, the drivetrain and
the flap mode. It holds none of the 2-DOF model's own terms (m0 q_ddot, c0 q_dot, (k0 - m0 Omega^2) q and,
with a roller, the roller's reaction and gravity of eqs. 21-22), which are subtracted by construction: feeding
f0_j to the 2-DOF model counts each term once. f0aero_j is the aerodynamic part alone (the virtual work of
the BEM loads on q_e,j, notes section 6.4). Known limit (notes section 9, item 2): a record taken without a
damper carries the aerodynamic damping of the undamped blade's motion, open loop; the consistent reduced model's
excitation (EXCITATION_DEFINITION) puts that force back into the loop."""

EXCITATION_DEFINITION = """\
f_exc,j (N), the excitation of blade j's edgewise mode that the consistent reduced model of rollersim
(`rollersim.turbine.reduced`, the default for turbine loads) takes: f0 of F0_DEFINITION (its part "total" or
"aero") with the motion-dependent force of the coupled edgewise mode put back, then its collective part removed:

    f_exc,j = f0_j + c_a q_e,j_dot + k_a q_e,j,      f_exc = f_exc,1 - (f_exc,1 + f_exc,2 + f_exc,3)/3,

with c_a = c_coupled - c0, k_a = k_coupled - k0 the coupled edgewise mode's damping and stiffness beyond the
2-DOF model's structural c0 = ce, k0 = ke + Omega0^2 Ge1 (F0_DEFINITION): c_coupled = 2 zeta_rot m0 omega_n,
k_coupled = m0 (omega_n^2 + Omega0^2), from the edgewise whirls of the aeroelastic linearisation of the operating
point (MBC3, Bir 2008; `rollersim.turbine.aeroelastic.linearize`) in the rotating frame, omega_n their natural
frequency and zeta_rot their damping ratio there. Since the 2-DOF model of the blade is then run with c_coupled,
k_coupled, the linearised motion-dependent force (aerodynamic damping and stiffness of the blade's own motion and
the coupling to the rest of the turbine) acts in the loop on the reduced model's own motion instead of being
frozen, open loop, into the load. The collective part of the three blades' loads drives the collective edge
mode, coupled to the drivetrain (1.67 Hz at 15 m/s), not the asymmetric whirls near 1.1 Hz a blade's roller
is tuned to; the blade's gravity, 1P with 120 deg between the blades, has no collective part and stays."""


@dataclass(frozen=True)
class Channel:
    """One output channel.

    Attributes
    ----------
    name, unit : str
        OpenFAST name and unit where OpenFAST has the channel.
    description : str
        What it is, with its OpenFAST definition or the project's.
    """

    name: str
    unit: str
    description: str


def channel_list(n_blades: int = 3) -> list[Channel]:
    """The derived channels, in output order (the states and f0 channels follow, see `channel_values`)."""
    out = [
        Channel("Azimuth", "deg", "blade 1 azimuth, 0 up, positive with the rotation (ElastoDyn LSSTipPxa)"),
        Channel("RotSpeed", "rpm", "rotor speed relative to the nacelle (ElastoDyn LSSTipVxa)"),
        Channel("GenSpeed", "rpm", "generator speed relative to the nacelle (ElastoDyn HSShftV)"),
    ]
    out += [
        Channel(f"BldPitch{j + 1}", "deg", f"blade {j + 1} pitch angle (ServoDyn/ElastoDyn BldPitch)")
        for j in range(n_blades)
    ]
    out += [
        Channel("GenTq", "kN m", "generator torque, HSS (ServoDyn GenTq)"),
        Channel("GenPwr", "kW", "electrical power GenEff GenTq GenSpeed (ServoDyn GenPwr)"),
        Channel(
            "RotTorq", "kN m", "low-speed-shaft torque: drivetrain spring and damper (ElastoDyn RotTorq, LSShftMxa)"
        ),
        Channel("RotPwr", "kW", "rotor power RotTorq RotSpeed (ElastoDyn RotPwr)"),
        Channel(
            "RotThrust",
            "kN",
            "low-speed-shaft axial force of the rotor on the shaft, aerodynamic + weight along the tilted shaft "
            "- rotor inertia (ElastoDyn RotThrust, LSShftFxa)",
        ),
        Channel("RtAeroFxh", "N", "aerodynamic rotor thrust along the shaft (AeroDyn RtAeroFxh)"),
        Channel("RtAeroMxh", "N m", "aerodynamic rotor torque about the shaft (AeroDyn RtAeroMxh)"),
        Channel("RtAeroPwr", "W", "aerodynamic rotor power RtAeroMxh RotSpeed (AeroDyn RtAeroPwr)"),
    ]
    for j in range(n_blades):
        out.append(
            Channel(
                f"OoPDefl{j + 1}", "m", f"blade {j + 1} out-of-plane tip deflection, along xc (ElastoDyn TipDxc{j + 1})"
            )
        )
        out.append(
            Channel(f"IPDefl{j + 1}", "m", f"blade {j + 1} in-plane tip deflection, along yc (ElastoDyn TipDyc{j + 1})")
        )
    out += [
        Channel("TTDspFA", "m", "tower-top fore-aft displacement along xt (ElastoDyn TTDspFA)"),
        Channel("TTDspSS", "m", "tower-top side-side displacement along yt (ElastoDyn TTDspSS)"),
        Channel("TTDspRoll", "deg", "tower-top roll about xt (ElastoDyn TTDspRoll)"),
        Channel("TTDspPtch", "deg", "tower-top pitch about yt (ElastoDyn TTDspPtch)"),
        Channel("TTDspTwst", "deg", "tower-top torsion about zt (ElastoDyn TTDspTwst)"),
        Channel("Wind1VelX", "m/s", "wind speed along X1 at the rotor apex (InflowWind Wind1VelX)"),
    ]
    force_sum = "force summation of aerodynamic, gravity and inertial loads outboard"
    for j in range(1, n_blades + 1):
        out += [
            Channel(f"RootMxc{j}", "kN m", f"blade {j} root in-plane moment about xc, {force_sum} (ElastoDyn)"),
            Channel(f"RootMyc{j}", "kN m", f"blade {j} root out-of-plane moment about yc, {force_sum} (ElastoDyn)"),
            Channel(f"RootMxb{j}", "kN m", f"blade {j} root edgewise moment about xb, pitched (ElastoDyn RootMxb{j})"),
            Channel(f"RootMyb{j}", "kN m", f"blade {j} root flapwise moment about yb, pitched (ElastoDyn RootMyb{j})"),
        ]
    out += [
        Channel("TwrBsMxt", "kN m", f"tower-base roll (side-side) moment about xt, {force_sum} (ElastoDyn TwrBsMxt)"),
        Channel("TwrBsMyt", "kN m", f"tower-base pitch (fore-aft) moment about yt, {force_sum} (ElastoDyn TwrBsMyt)"),
    ]
    for j in range(1, n_blades + 1):
        out += [
            Channel(f"TipDxb{j}", "m", f"blade {j} flapwise tip deflection along xb, pitched (ElastoDyn TipDxb{j})"),
            Channel(f"TipDyb{j}", "m", f"blade {j} edgewise tip deflection along yb, pitched (ElastoDyn TipDyb{j})"),
        ]
    return out


def f0_channels(n_blades: int = 3) -> list[Channel]:
    """The edgewise modal load channels (`F0_DEFINITION`)."""
    out = [
        Channel(f"f0_{j + 1}", "N", f"edgewise modal load of blade {j + 1} for the 2-DOF model")
        for j in range(n_blades)
    ]
    out.append(
        Channel("f0", "N", "f0_1: the edgewise modal load of blade 1, the variable `rollersim simulate --load` reads")
    )
    out += [
        Channel(f"f0aero_{j + 1}", "N", f"aerodynamic part of f0_{j + 1}: virtual work of the BEM loads on qe{j + 1}")
        for j in range(n_blades)
    ]
    return out


def stc_channels(n_blades: int = 3) -> list[Channel]:
    """The blade TMDs' channels of turbine16_tmd runs, ServoDyn's names (module docstring): YQ, then YQD."""
    what = {"YQ": ("m", "displacement"), "YQD": ("m/s", "velocity")}
    return [
        Channel(name := f"BStC1_B{j + 1}_{kind}", unit, f"TMD {label} in blade {j + 1} along yb (ServoDyn {name})")
        for kind, (unit, label) in what.items()
        for j in range(n_blades)
    ]


def channel_values(q: dict) -> list:
    """The derived channels of `channel_list`, in its order, from the physical quantities `q` (SI, CasADi).

    Parameters
    ----------
    q : dict
        ``psi1`` (rad), ``Omega``, ``omega_gen`` (rad/s), ``pitch`` (3, rad), ``Tg`` (N m), ``efficiency``
        (-, the controller's GenEff), ``shaft_torque``
        (N m), ``rotor_thrust``, ``aero_thrust`` (N), ``aero_torque`` (N m),
        ``tower`` (q7 … q11: m, m, rad, rad, rad), ``hub_wind`` (m/s); from
        `rollersim.turbine.section_loads.load_function`: ``root_c``, ``root_b`` (2 × 3, N m: about xc, yc and
        xb, yb), ``tower_base`` (2, N m: about xt, yt), ``tip_c`` and ``tip_b`` (2 × 3, m: along xc, yc and xb,
        yb).
    """
    two_pi = 2 * math.pi
    psi = q["psi1"]
    out = [
        DEG * (psi - two_pi * ca.floor(psi / two_pi)),
        RPM * q["Omega"],
        RPM * q["omega_gen"],
    ]
    out += [DEG * q["pitch"][j] for j in range(q["pitch"].numel())]
    out += [
        q["Tg"] / 1e3,
        q["efficiency"] * q["Tg"] * q["omega_gen"] / 1e3,
        q["shaft_torque"] / 1e3,
        q["shaft_torque"] * q["Omega"] / 1e3,
        q["rotor_thrust"] / 1e3,
        q["aero_thrust"],
        q["aero_torque"],
        q["aero_torque"] * q["Omega"],
    ]
    for j in range(q["tip_c"].shape[1]):
        out += [q["tip_c"][0, j], q["tip_c"][1, j]]
    tw = q["tower"]
    out += [tw[0], tw[1], -DEG * tw[2], DEG * tw[3], DEG * tw[4], q["hub_wind"]]
    for j in range(q["root_c"].shape[1]):
        out += [q["root_c"][0, j] / 1e3, q["root_c"][1, j] / 1e3, q["root_b"][0, j] / 1e3, q["root_b"][1, j] / 1e3]
    out += [q["tower_base"][0] / 1e3, q["tower_base"][1] / 1e3]
    for j in range(q["tip_b"].shape[1]):
        out += [q["tip_b"][0, j], q["tip_b"][1, j]]
    return out
