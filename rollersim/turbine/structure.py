"""The turbine's structure from data: blades, tower, hub, nacelle, drivetrain → the turbine model's parameters.

`TurbineStructure` holds the data a user brings (an OpenFAST deck through `rollersim.turbine.deck.from_openfast`,
or the shipped NREL 5 MW through `nrel5mw_turbine`), validated in one place. `model_parameters` turns it into
the parameter values of the generated 13/16-DOF models (`generated/turbine13.json`), by name, at a given rotor
speed: it runs the blade's flap and edge modal analysis with the centrifugal stiffening of that speed
(`rollersim.blade.modal.blade_mode`) and the tower-top reduction (`rollersim.turbine.tower`).

Sign conventions are those of the model (derive/turbine.py): `overhang` > 0
puts the rotor apex upwind of the yaw axis (= −OverHang of ElastoDyn), `tilt_deg` > 0
raises the hub (= −ShftTilt), `cone_deg` > 0 tilts the blades upwind (= −PreCone).

Modelling decisions (reconstruction choices, each documented where it is made):

* Blade damping: modal viscous c = 2 ζ √(k m) with k = k_E + Ω² k_G at the rotor speed of the modes, the
  2-DOF model's c0 = 2 ζ0 m0 ω0 (the in-plane −Ω² m softening left out, as there).
* Tower: 2-shape Ritz model per plane (`rollersim.turbine.tower`); its damping is stiffness-proportional,
  C = (2 ζ/ω1) K, with ω1 the first frequency of the plane with the rigid rotor–nacelle assembly (RNA) on
  top (`rna_top_mass_matrix`).
* Tower gravity: the model places the tower top at a fixed height, so the P-delta destiffening of the
  tower under its own weight and the RNA's (ElastoDyn includes it) is added to the tower-top stiffness
  here (`tower_gravity=True`); it is the only g-dependent term of K_twr.
* Tower torsion (q11): thin-tube GJ and polar inertia from EI (`tower.torsion_stiffness`,
  `tower.torsion_inertia`), damped like the fore-aft mode (ζ = TwrFADmp(1)) at its frequency with the RNA
  yaw inertia.
* Nacelle: ElastoDyn gives only its yaw inertia NacYIner (about the yaw axis); the roll and pitch inertias
  about its CM are zero there and here, and Izz about the CM is NacYIner − m x² (as ElastoDyn computes it).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import scipy.linalg

from rollersim.blade.modal import (
    BladeMode,
    blade_mass_integrals,
    blade_mode,
    cross_modal_mass,
    twist_at,
    twisted_integrals,
)
from rollersim.blade.structure import BladeStructure, nrel5mw_blade
from rollersim.blade.tables import Spec, read_lines, where
from rollersim.core.outputs import atomic_write_text
from rollersim.core.validation import InputError, check_range
from rollersim.turbine.tower import (
    PLANES,
    TowerStructure,
    TowerTopPlane,
    nrel5mw_tower,
    torsion_inertia,
    torsion_stiffness,
    tower_top_plane,
)

_SHIPPED_CSV = "nrel5mw_turbine.csv"
_NONNEG = {"lo": 0.0}
_POSITIVE = {"lo": 0.0, "lo_open": True}

#: Scalar fields of `TurbineStructure`: spec (name, range, unit), the ElastoDyn source, a description.
SCALARS: dict[str, tuple[Spec, str, str]] = {
    "n_blades": (Spec("n_blades", 3.0, 3.0), "NumBl", "number of blades (the model has three)"),
    "gravity": (Spec("gravity", **_NONNEG, unit="m/s^2"), "Gravity (.fst)", "acceleration of gravity"),
    "overhang": (
        Spec("overhang", unit="m"),
        "-OverHang",
        "distance along the shaft from the yaw axis to the rotor apex, positive upwind",
    ),
    "twr2shft": (Spec("twr2shft", unit="m"), "Twr2Shft", "height of the shaft above the tower top"),
    "tilt_deg": (Spec("tilt_deg", -45.0, 45.0, unit="deg"), "-ShftTilt", "shaft tilt, positive raises the hub"),
    "cone_deg": (Spec("cone_deg", -45.0, 45.0, unit="deg"), "-PreCone(1)", "precone, positive tilts blades upwind"),
    "hub_mass": (Spec("hub_mass", **_NONNEG, unit="kg"), "HubMass", "hub mass, at the rotor apex (HubCM = 0)"),
    "hub_inertia": (Spec("hub_inertia", **_NONNEG, unit="kg m^2"), "HubIner", "hub inertia about the shaft"),
    "generator_inertia": (  # > 0: the model's generator DOF has no other inertia (singular mass matrix)
        Spec("generator_inertia", **_POSITIVE, unit="kg m^2"),
        "GenIner",
        "generator inertia about the high-speed shaft",
    ),
    "nacelle_mass": (Spec("nacelle_mass", **_NONNEG, unit="kg"), "NacMass", "nacelle mass"),
    "nacelle_yaw_inertia": (
        Spec("nacelle_yaw_inertia", **_NONNEG, unit="kg m^2"),
        "NacYIner",
        "nacelle inertia about the yaw axis",
    ),
    "nacelle_cm_x": (Spec("nacelle_cm_x", unit="m"), "NacCMxn", "nacelle CM downwind of the tower top"),
    "nacelle_cm_z": (Spec("nacelle_cm_z", unit="m"), "NacCMzn", "nacelle CM above the tower top"),
    "yaw_bearing_mass": (
        Spec("yaw_bearing_mass", **_NONNEG, unit="kg"),
        "YawBrMass",
        "point mass at the tower top",
    ),
    "gear_ratio": (Spec("gear_ratio", **_POSITIVE, unit="-"), "GBRatio", "gearbox ratio"),
    "drivetrain_stiffness": (
        Spec("drivetrain_stiffness", **_POSITIVE, unit="N m/rad"),
        "DTTorSpr",
        "drivetrain torsional spring, low-speed shaft",
    ),
    "drivetrain_damping": (
        Spec("drivetrain_damping", **_NONNEG, unit="N m s/rad"),
        "DTTorDmp",
        "drivetrain torsional damper, low-speed shaft",
    ),
    "blade_flap_damping_ratio": (
        Spec("blade_flap_damping_ratio", 0.0, 1.0, hi_open=True, unit="-"),
        "BldFlDmp(1) / 100",
        "structural damping ratio of the first flap mode",
    ),
}

NREL5MW_SOURCE = (
    "NREL 5 MW reference turbine: Jonkman, Butterfield, Musial, Scott (2009), Definition of a 5-MW Reference "
    "Wind Turbine for Offshore System Development, NREL/TP-500-38060. Values: ElastoDyn main file "
    "NRELOffshrBsline5MW_Onshore_ElastoDyn.dat and Gravity of NREL-5MW.fst (NREL/ROSCO commit "
    "fc11f43984876559c8b355e5070dd8147c4225da, Examples/Test_Cases/NREL-5MW/; same values as OpenFAST/r-test "
    "glue-codes/openfast/5MW_Land_DLL_WTurb). Parsed by rollersim.turbine.deck.nrel5mw_from_openfast."
)

_CSV_HEADER = """\
# rollersim turbine scalars (hub, nacelle, drivetrain, geometry, damping). Written by
# rollersim.turbine.structure.write_turbine_csv; read by load_turbine_csv. The blade and the tower are in
# nrel5mw_blade.csv and nrel5mw_tower.csv beside this file.
# Columns: name, value (SI units, angles in deg where the name ends in _deg), unit, elastodyn (the ElastoDyn
#   keyword it is read from; a leading minus means the sign is flipped to the model's convention), description.
# Numbers are Python float repr (shortest exact round trip).
"""
_CSV_COLUMNS = ("name", "value", "unit", "elastodyn", "description")


@dataclass(frozen=True, eq=False)
class TurbineStructure:
    """Structure of a three-bladed upwind turbine: identical blades, tower, hub, nacelle and drivetrain.

    Parameters
    ----------
    blade : BladeStructure
        The blade (all three are identical).
    tower : TowerStructure
        The tower.
    n_blades : float
        Number of blades (-); must be 3.
    gravity : float
        Acceleration of gravity (m/s²).
    overhang : float
        Distance along the shaft from the yaw axis to the rotor apex, positive upwind (m): −OverHang.
    twr2shft : float
        Height of the shaft/yaw-axis intersection above the tower top (m): Twr2Shft.
    tilt_deg, cone_deg : float
        Shaft tilt (positive raises the hub) and precone (positive tilts the blades upwind) (deg).
    hub_mass, hub_inertia : float
        Hub mass at the apex (kg) and its inertia about the shaft (kg m²).
    generator_inertia : float
        Generator inertia about the high-speed shaft (kg m²).
    nacelle_mass, nacelle_yaw_inertia : float
        Nacelle mass (kg) and inertia about the yaw axis (kg m²).
    nacelle_cm_x, nacelle_cm_z : float
        Nacelle CM downwind of and above the tower top (m).
    yaw_bearing_mass : float
        Point mass at the tower top (kg).
    gear_ratio : float
        Gearbox ratio N (-).
    drivetrain_stiffness, drivetrain_damping : float
        Torsional spring (N m/rad) and damper (N m s/rad) of the drivetrain on the low-speed shaft.
    blade_flap_damping_ratio : float
        Damping ratio of the first flap mode (-); the edge ratio is `blade.edge_damping_ratio`.
    source : str
        Citation of the scalars, one line.
    """

    blade: BladeStructure
    tower: TowerStructure
    n_blades: float
    gravity: float
    overhang: float
    twr2shft: float
    tilt_deg: float
    cone_deg: float
    hub_mass: float
    hub_inertia: float
    generator_inertia: float
    nacelle_mass: float
    nacelle_yaw_inertia: float
    nacelle_cm_x: float
    nacelle_cm_z: float
    yaw_bearing_mass: float
    gear_ratio: float
    drivetrain_stiffness: float
    drivetrain_damping: float
    blade_flap_damping_ratio: float
    source: str

    def __post_init__(self) -> None:
        if not isinstance(self.blade, BladeStructure):
            raise InputError(f"turbine.blade must be a BladeStructure; got {type(self.blade).__name__}")
        if not isinstance(self.tower, TowerStructure):
            raise InputError(f"turbine.tower must be a TowerStructure; got {type(self.tower).__name__}")
        for name, (spec, _, _) in SCALARS.items():
            object.__setattr__(self, name, spec.validate(getattr(self, name), f"turbine.{name}"))
        # ElastoDyn stops on a negative nacelle inertia about its CM (NacYIner < NacMass NacCMxn²); so does this.
        check_range(
            "turbine.nacelle_yaw_inertia",
            self.nacelle_yaw_inertia,
            self.nacelle_mass * self.nacelle_cm_x**2,
            unit="kg m^2 (>= nacelle_mass * nacelle_cm_x^2)",
        )
        if not isinstance(self.source, str) or not self.source.strip() or "\n" in self.source:
            raise InputError("turbine.source must be a non-empty, single-line citation string")

    @functools.cached_property
    def blade_integrals(self):
        """Rigid-blade mass integrals (`rollersim.blade.modal.BladeMassIntegrals`)."""
        return blade_mass_integrals(self.blade)

    @property
    def rotor_mass(self) -> float:
        """Blades and hub (kg)."""
        return 3 * self.blade_integrals.mass + self.hub_mass

    @property
    def rotor_inertia(self) -> float:
        """Rotor inertia about the shaft, 3 ∫μr² cos²(cone) + HubIner (kg m²)."""
        return 3 * self.blade_integrals.second_moment * math.cos(math.radians(self.cone_deg)) ** 2 + self.hub_inertia

    @property
    def rna_mass(self) -> float:
        """Rotor–nacelle assembly plus yaw bearing (kg): the tower's top load."""
        return self.rotor_mass + self.nacelle_mass + self.yaw_bearing_mass

    def blade_modes(self, Omega: float, n_elements: int | None = None) -> tuple[BladeMode, BladeMode]:
        """Flap and edge modes of the blade spinning at `Omega` (rad/s), centrifugal stiffening included.

        Cached per (Omega, n_elements): the modes are immutable.
        """
        return _blade_modes(self, check_range("Omega", Omega, 0.0, unit="rad/s"), n_elements)

    def station_shapes(self, r, Omega: float) -> dict[str, np.ndarray]:
        """Mode values at blade stations for the model's ``{model}_station`` input (`rollersim.turbine.coupled`).

        Parameters
        ----------
        r : array_like
            Station distances from the rotor apex along the blade axis (m), in [0, tip radius].
        Omega : float
            Rotor speed of the mode shapes (rad/s).

        Returns
        -------
        dict
            ``phi_f``, ``phi_e`` (-), the foreshortening integrals ``w_f``, ``w_e`` (1/m) and the structural
            twist ``twist`` (rad, StrcTwst, positive to feather), arrays like `r`.
        """
        flap, edge = self.blade_modes(Omega)
        return {
            "phi_f": np.asarray(flap.phi(r)),
            "phi_e": np.asarray(edge.phi(r)),
            "w_f": np.asarray(flap.foreshortening(r)),
            "w_e": np.asarray(edge.foreshortening(r)),
            "twist": twist_at(self.blade, r),
        }

    @functools.cached_property
    def tower_planes(self) -> dict[str, TowerTopPlane]:
        """The tower reduced to its top, per plane ("fore-aft", "side-side")."""
        return {plane: tower_top_plane(self.tower, plane) for plane in PLANES}

    def rna_top_mass_matrix(self, plane: str, rotor_spin_inertia: bool = False) -> np.ndarray:
        """Rigid RNA in the tower-top coordinates (u, du/dz) of `plane`, 2×2 [[kg, kg m], [kg m, kg m²]].

        The rotor (blades and hub) is a point mass at the apex plus, fore-aft, its inertia about a diameter
        (1.5 ∫μr² for three blades, the hub's own omitted as ElastoDyn has none); the nacelle is a point mass
        at its CM, as in ElastoDyn apart from the yaw inertia. Side-side, the rotor's spin inertia about the
        shaft (3 J_b + HubIner + N² GenIner) joins only with a locked drivetrain (`rotor_spin_inertia`); a
        free rotor does not follow the roll.
        """
        if plane not in PLANES:
            raise InputError(f"plane = {plane!r}; allowed: 'fore-aft', 'side-side'")
        tilt = math.radians(self.tilt_deg)
        apex_x = -self.overhang * math.cos(tilt)
        apex_z = self.twr2shft + self.overhang * math.sin(tilt)
        bodies = [(self.rotor_mass, apex_x, apex_z), (self.nacelle_mass, self.nacelle_cm_x, self.nacelle_cm_z)]
        mass = sum(m for m, _, _ in bodies) + self.yaw_bearing_mass
        first = sum(m * z for m, _, z in bodies)
        if plane == "fore-aft":
            rotary = sum(m * (x**2 + z**2) for m, x, z in bodies) + 1.5 * self.blade_integrals.second_moment
        else:
            rotary = sum(m * z**2 for m, _, z in bodies)
            if rotor_spin_inertia:
                rotary += self.rotor_inertia + self.gear_ratio**2 * self.generator_inertia
        return np.array([[mass, first], [first, rotary]])

    def tower_frequencies_hz(self, *, gravity: bool = True, rotor_spin_inertia: bool = False) -> dict[str, float]:
        """First tower bending frequency (Hz) per plane of the 2-DOF tower-top model with the rigid RNA.

        `gravity` includes the P-delta destiffening; `rotor_spin_inertia` locks the drivetrain side-side.
        """
        out = {}
        for plane, top in self.tower_planes.items():
            extra = top.gravity_stiffness(self.gravity, self.rna_mass) if gravity else None
            out[plane] = float(top.frequencies_hz(self.rna_top_mass_matrix(plane, rotor_spin_inertia), extra)[0])
        return out

    def tower_buckling_mass(self) -> dict[str, float]:
        """Top mass (kg) per plane at which the model's gravity-stiffened tower-top stiffness stops being positive.

        The model's tower-top stiffness is K + g (K_self + m K_top) (`TowerTopPlane.gravity_stiffness`), with
        K_top negative semidefinite: it is positive definite for m < 1/μ_max, μ_max the largest eigenvalue of
        −g K_top v = μ (K + g K_self) v, and never for any m if K + g K_self is not (the tower buckles under
        its own weight: 0 returned). With g = 0 nothing buckles (inf). A Ritz reduction overestimates a
        buckling load, so this is the model's limit, not a conservative design value.
        """
        out = {}
        for plane, top in self.tower_planes.items():
            own = top.stiffness + self.gravity * top.self_weight_stiffness
            if self.gravity == 0.0:
                out[plane] = math.inf
            elif np.linalg.eigvalsh(own)[0] <= 0.0:
                out[plane] = 0.0
            else:
                mu = scipy.linalg.eigh(-self.gravity * top.top_load_stiffness, own, eigvals_only=True)[-1]
                out[plane] = 1.0 / float(mu) if mu > 0.0 else math.inf
        return out

    def blade_gravity_margin(self) -> dict[str, tuple[float, float]]:
        """(k_E, g G_0) per direction ("flap", "edge") of the parked blade's first mode (N/m).

        g G_0 cos ψ is the modal stiffness that gravity along the blade adds (`BladeMode.gravity_stiffness`);
        pointing up (ψ = 0) the blade is compressed, and the model's stiffness at rest is k_E − g G_0.
        """
        flap, edge = self.blade_modes(0.0)
        return {m.direction: (m.elastic_stiffness, self.gravity * m.gravity_stiffness) for m in (flap, edge)}

    def buckling(self) -> tuple[str, str, float, float] | None:
        """The first part that buckles under gravity, where the model's stiffness is not positive, or None.

        Returns
        -------
        tuple or None
            ``("blade", direction, k_E, g G_0)`` when the parked blade pointing up buckles under its own weight
            (k_E ≤ g G_0, `blade_gravity_margin`); ``("tower", plane, limit, top mass)`` when the tower does, under
            its own weight (limit 0) or under the rotor–nacelle assembly (top mass ≥ limit,
            `tower_buckling_mass`). No such structure can be built, and the model's modes and time step
            would take square roots of negative numbers.
        """
        for direction, (k, g0) in self.blade_gravity_margin().items():
            if k <= g0:
                return "blade", direction, k, g0
        for plane, limit in self.tower_buckling_mass().items():
            if self.rna_mass >= limit:
                return "tower", plane, limit, self.rna_mass
        return None

    def check_static_stability(self) -> None:
        """Refuse a structure that buckles under gravity (`buckling`), naming the fields of this class.

        Raises
        ------
        InputError
            A parked blade or the tower buckles.
        """
        problem = self.buckling()
        if problem is None:
            return
        part, which, a, b = problem
        if part == "blade":
            raise InputError(
                f"the blade buckles under its own weight when it points up: its first {which} mode has elastic "
                f"stiffness {a:.4g} N/m and gravity destiffening {b:.4g} N/m (turbine.blade mass_density against "
                "its stiffness); allowed: gravity destiffening below the stiffness"
            )
        what = "its own weight" if a == 0.0 else f"the rotor-nacelle assembly ({b:.4g} kg)"
        raise InputError(
            f"the tower buckles {which} under {what}: the gravity-stiffened tower-top stiffness is not positive "
            "definite (turbine.tower against turbine.hub_mass, nacelle_mass, yaw_bearing_mass, blade); allowed: a "
            f"top mass below {a:.4g} kg"
        )

    @property
    def rna_yaw_inertia(self) -> float:
        """Yaw inertia of the RNA about the tower axis (kg m²), rotor averaged over azimuth, no tilt or cone.

        Nacelle NacYIner, rotor mass at the overhang, and the blades' inertia about a diameter (1.5 ∫μr²).
        """
        return self.nacelle_yaw_inertia + self.rotor_mass * self.overhang**2 + 1.5 * self.blade_integrals.second_moment

    def mode_values_at(self, x0: float, Omega: float) -> dict[str, float]:
        """Roller-station values of the 16-DOF model: a = Φ_e(x0), b = Φ_e'(x0), af = Φ_f(x0), tw0 = twist(x0).

        Parameters
        ----------
        x0 : float
            Radius of the damper from the rotor apex (m), on the blade.
        Omega : float
            Rotor speed of the mode shapes (rad/s).
        """
        check_range("x0", x0, self.blade.hub_radius, self.blade.tip_radius, unit="m")
        flap, edge = self.blade_modes(Omega)
        values = {"a": float(edge.phi(x0)), "b": float(edge.phi_slope(x0)), "af": float(flap.phi(x0))}
        return values | {"tw0": float(twist_at(self.blade, x0))}


@functools.lru_cache(maxsize=16)
def _blade_modes(turbine: TurbineStructure, Omega: float, n_elements: int | None) -> tuple[BladeMode, BladeMode]:
    kwargs = {} if n_elements is None else {"n_elements": n_elements}
    flap = blade_mode(turbine.blade, Omega, "flap", damping_ratio=turbine.blade_flap_damping_ratio, **kwargs)
    edge = blade_mode(turbine.blade, Omega, "edge", **kwargs)
    return flap, edge


def roller_parameters(turbine: TurbineStructure, damper, x0: float, Omega: float) -> dict[str, float]:
    """The turbine16 roller parameters (identical rollers at radius `x0` in the three blades), by name.

    Parameters
    ----------
    turbine : TurbineStructure
        The structure (for the mode values at x0).
    damper : rollersim.blade.params.RollerDamper
        The roller: m, me, Re, mu.
    x0 : float
        Damper radius from the rotor apex along the blade axis (m).
    Omega : float
        Rotor speed of the mode shapes (rad/s), as given to `model_parameters`.

    Returns
    -------
    dict
        ``me, m, Re, a, b, af, x0, tw0, mu``; ``eps`` (friction smoothing) is the caller's, as for the 2-DOF
        model. tw0 is the structural twist at x0: the track, fixed in the blade, turns with pitch + tw0.
    """
    values = turbine.mode_values_at(x0, Omega)
    return {
        "me": float(damper.me),
        "m": float(damper.m),
        "Re": float(damper.Re),
        "a": values["a"],
        "b": values["b"],
        "af": values["af"],
        "x0": float(x0),
        "tw0": values["tw0"],
        "mu": float(damper.mu),
    }


def tmd_parameters(turbine: TurbineStructure, damper, x0: float, Omega: float) -> dict[str, float]:
    """The turbine16_tmd parameters (identical linear TMDs at radius `x0` in the three blades), by name.

    Parameters
    ----------
    turbine : TurbineStructure
        The structure (for the mode values at x0).
    damper : rollersim.blade.params.LinearTMD
        The TMD: m, k, c.
    x0 : float
        Damper radius from the rotor apex along the blade axis (m).
    Omega : float
        Rotor speed of the mode shapes (rad/s), as given to `model_parameters`.

    Returns
    -------
    dict
        ``m, kt, ct, a, b, af, x0, tw0`` (derive/turbine.py's names): kt is the spring itself, softened in
        operation by m Ω² through the model's kinetic energy, as in ``blade_tmd``; tw0, the structural twist at
        x0, places the blade's deflection there (the TMD's own axis is the pitched blade frame's, untwisted).
    """
    values = turbine.mode_values_at(x0, Omega)
    return {
        "m": float(damper.m),
        "kt": float(damper.k),
        "ct": float(damper.c),
        "a": values["a"],
        "b": values["b"],
        "af": values["af"],
        "x0": float(x0),
        "tw0": values["tw0"],
    }


def model_parameters(
    turbine: TurbineStructure,
    Omega: float,
    *,
    tower_gravity: bool = True,
    n_elements: int | None = None,
) -> dict[str, float]:
    """The turbine13 parameter values by name (interface of derive/turbine.py) at rotor speed `Omega`.

    Parameters
    ----------
    turbine : TurbineStructure
        The structure.
    Omega : float
        Rotor speed (rad/s) at which the blade modes are computed: their shapes, and so every modal integral,
        include the centrifugal stiffening of this speed. The model itself scales Gf1, Ge1 by the actual ψ̇².
    tower_gravity : bool
        Add the tower's gravity (P-delta) geometric stiffness to K_fa, K_ss (module docstring).
    n_elements : int, optional
        Blade finite elements (default `rollersim.blade.beam.DEFAULT_N_ELEMENTS`).

    Returns
    -------
    dict
        name → value in the interface's units (kg, m, rad, N/m, ...). The roller parameters of turbine16 are
        not included (`TurbineStructure.mode_values_at` gives a, b, af).
    """
    Omega = check_range("Omega", Omega, 0.0, unit="rad/s")
    flap, edge = turbine.blade_modes(Omega, n_elements)
    mass = turbine.blade_integrals
    p: dict[str, float] = {
        "mb0": mass.mass,
        "mb1": mass.first_moment,
        "mb2": mass.second_moment,
        "mff": flap.mass,
        "mee": edge.mass,
        "mfe": cross_modal_mass(turbine.blade, flap, edge),
        **twisted_integrals(turbine.blade, flap, edge),
        "kf": flap.elastic_stiffness,
        "ke": edge.elastic_stiffness,
        "Gf1": flap.centrifugal_stiffness,
        "Ge1": edge.centrifugal_stiffness,
        "Gf0": flap.gravity_stiffness,
        "Ge0": edge.gravity_stiffness,
        "cf": flap.damping,
        "ce": edge.damping,
    }
    for plane, prefix in (("fore-aft", "fa"), ("side-side", "ss")):
        top = turbine.tower_planes[plane]
        stiffness = top.stiffness
        if tower_gravity:
            stiffness = stiffness + top.gravity_stiffness(turbine.gravity, turbine.rna_mass)
        omega1 = 2 * math.pi * top.frequencies_hz(turbine.rna_top_mass_matrix(plane), stiffness - top.stiffness)[0]
        damping = 2 * top.damping_ratio / omega1 * stiffness  # stiffness-proportional, ζ at ω1
        for matrix, letter in ((top.mass, "M"), (stiffness, "K"), (damping, "C")):
            p[f"{letter}{prefix}_uu"] = float(matrix[0, 0])
            p[f"{letter}{prefix}_ut"] = float(matrix[0, 1])
            p[f"{letter}{prefix}_tt"] = float(matrix[1, 1])
    k_yaw = torsion_stiffness(turbine.tower)
    m_yaw = torsion_inertia(turbine.tower)
    omega_yaw = math.sqrt(k_yaw / (m_yaw + turbine.rna_yaw_inertia))
    p["Mtw_yaw"] = m_yaw
    p["Ktw_yaw"] = k_yaw
    p["Ctw_yaw"] = 2 * turbine.tower.fa_damping_ratio / omega_yaw * k_yaw
    p.update(
        m_top=turbine.yaw_bearing_mass,
        m_nac=turbine.nacelle_mass,
        x_nac=turbine.nacelle_cm_x,
        z_nac=turbine.nacelle_cm_z,
        Ixx_nac=0.0,
        Iyy_nac=0.0,
        Izz_nac=turbine.nacelle_yaw_inertia - turbine.nacelle_mass * turbine.nacelle_cm_x**2,
        m_hub=turbine.hub_mass,
        J_hub=turbine.hub_inertia,
        J_gen=turbine.generator_inertia,
        N_gear=turbine.gear_ratio,
        k_dt=turbine.drivetrain_stiffness,
        c_dt=turbine.drivetrain_damping,
        overhang=turbine.overhang,
        z_sh=turbine.twr2shft,
        tilt=math.radians(turbine.tilt_deg),
        cone=math.radians(turbine.cone_deg),
        h_top=turbine.tower.tower_height,
        g=turbine.gravity,
    )
    return {name: float(value) for name, value in p.items()}


def _turbine_csv_text(turbine: TurbineStructure) -> str:
    out = [_CSV_HEADER, f"# source = {turbine.source}\n", ",".join(_CSV_COLUMNS) + "\n"]
    for name, (spec, keyword, description) in SCALARS.items():
        out.append(f"{name},{float(getattr(turbine, name))!r},{spec.unit or '-'},{keyword},{description}\n")
    return "".join(out)


def write_turbine_csv(turbine: TurbineStructure, path) -> Path:
    """Write the turbine's scalars in the project's CSV format, atomically; return the path.

    The blade and the tower go to their own files (`rollersim.blade.structure.write_blade_csv`,
    `rollersim.turbine.tower.write_tower_csv`).
    """
    return atomic_write_text(path, _turbine_csv_text(turbine))


def load_turbine_csv(path, blade: BladeStructure, tower: TowerStructure) -> TurbineStructure:
    """Read the scalars written by `write_turbine_csv` and combine them with `blade` and `tower`.

    Raises
    ------
    InputError
        Unknown, repeated or missing name, non-numeric or out-of-range value, wrong number of cells; the
        message names the file, the line and the field.
    """
    path = Path(path)
    source: str | None = None
    header: int | None = None
    values: dict[str, tuple[int, float]] = {}
    for number, text in enumerate(read_lines(path), start=1):
        stripped = text.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            if stripped[1:].strip().startswith("source ="):
                source = stripped.split("=", 1)[1].strip()
            continue
        cells = [cell.strip() for cell in stripped.split(",", len(_CSV_COLUMNS) - 1)]
        if header is None:
            if tuple(cells) != _CSV_COLUMNS:
                raise InputError(f"{where(path, number)}: the header row must be {','.join(_CSV_COLUMNS)}")
            header = number
            continue
        if len(cells) != len(_CSV_COLUMNS):
            raise InputError(f"{where(path, number)}: {len(cells)} cell(s); each row must have {len(_CSV_COLUMNS)}")
        name = cells[0]
        if name not in SCALARS:
            raise InputError(f"{where(path, number)}: unknown name {name!r}; allowed: {', '.join(SCALARS)}")
        if name in values:
            raise InputError(f"{where(path, number)}: {name} already given on line {values[name][0]}; give it once")
        spec = SCALARS[name][0]
        if cells[2] != (spec.unit or "-"):
            raise InputError(
                f"{where(path, number)}: {name} has unit {cells[2]!r}; it must be given in {spec.unit or '-'}"
            )
        values[name] = (number, spec.parse(cells[1], where(path, number)))
    missing = [name for name in SCALARS if name not in values]
    if header is None or missing:
        raise InputError(f"{path}: missing row(s) {', '.join(missing or SCALARS)}; each of {', '.join(SCALARS)}")
    if source is None:
        raise InputError(f"{path}: no '# source = ...' line in the comment header; allowed: a one-line citation")
    try:
        return TurbineStructure(
            blade=blade, tower=tower, source=source, **{name: value for name, (_, value) in values.items()}
        )
    except InputError as err:
        raise InputError(f"{path}: {err}") from None


@functools.cache
def nrel5mw_turbine() -> TurbineStructure:
    """The NREL 5 MW turbine shipped with rollersim (``rollersim/data/nrel5mw_{blade,tower,turbine}.csv``).

    The result is cached; it is immutable (frozen dataclasses, read-only arrays).
    """
    with resources.as_file(resources.files("rollersim") / "data" / _SHIPPED_CSV) as path:
        return load_turbine_csv(path, nrel5mw_blade(), nrel5mw_tower())


#: Published (or notes-recomputed) NREL 5 MW figures that `validation_figures` compares against.
_RATED = 12.1 * 2 * math.pi / 60
_PUBLISHED = {
    "blade mass": (17740.0, "kg", "Jonkman et al. 2009, as quoted in shared/data/nrel5mw/README.md"),
    "rotor inertia about the shaft": (38759228.0, "kg m^2", "Jonkman et al. 2009, as quoted there (with precone)"),
    "1st flap, parked": (0.685, "Hz", "Jonkman et al. 2009, Table 9-1: 0.67-0.70 Hz (coupled)"),
    "1st flap, 12.1 rpm": (0.734, "Hz", "the deck's ElastoDyn mode-shape polynomials"),
    "1st edge, parked": (1.08, "Hz", "Jonkman et al. 2009, Table 9-1: 1.079-1.090 Hz (coupled)"),
    "1st edge, 12.1 rpm (rotating frame)": (1.104, "Hz", "the deck's ElastoDyn mode-shape polynomials"),
    "tower 1st fore-aft with RNA": (0.324, "Hz", "Jonkman et al. 2009, Table 9-1 (FAST)"),
    "tower 1st side-side with RNA": (0.312, "Hz", "Jonkman et al. 2009, Table 9-1 (FAST)"),
    "tower-top K_uu": (5.052e6, "N/m", "2-shape Ritz model, rollersim.turbine.tower"),
    "tower-top K_ut": (-1.615e8, "N", "2-shape Ritz model, rollersim.turbine.tower"),
    "tower-top K_tt": (8.047e9, "N m/rad", "2-shape Ritz model, rollersim.turbine.tower"),
    "tower Ritz M_uu": (8.559e4, "kg", "2-shape Ritz model, rollersim.turbine.tower"),
    "tower Ritz M_ut": (-8.860e5, "kg m", "2-shape Ritz model, rollersim.turbine.tower"),
    "tower Ritz M_tt": (1.1347e7, "kg m^2", "2-shape Ritz model, rollersim.turbine.tower"),
    "tower torsion stiffness": (2.22e9, "N m/rad", "thin tube, rollersim.turbine.tower"),
}


def validation_figures(turbine: TurbineStructure) -> list[dict]:
    """The structure's figures against the published NREL 5 MW values, for a validation report.

    Each row has ``quantity``, ``value``, ``reference``, ``unit``, ``source`` and ``difference`` (relative).
    The Table 9-1 frequencies are quoted from memory in the shared README, not re-read. Blade frequencies
    are of the blade clamped at its root (the published ones are of the coupled turbine); tower frequencies
    of the 2-shape tower with the rigid RNA and gravity (side-side with a free rotor).
    """
    parked_flap, parked_edge = turbine.blade_modes(0.0)
    flap, edge = turbine.blade_modes(_RATED)
    towers = turbine.tower_frequencies_hz()
    stiffness = turbine.tower_planes["fore-aft"].stiffness
    mass = turbine.tower_planes["fore-aft"].mass
    values = {
        "blade mass": turbine.blade_integrals.mass,
        "rotor inertia about the shaft": turbine.rotor_inertia,
        "1st flap, parked": parked_flap.freq_hz,
        "1st flap, 12.1 rpm": flap.rotating_freq_hz,
        "1st edge, parked": parked_edge.freq_hz,
        "1st edge, 12.1 rpm (rotating frame)": edge.rotating_freq_hz,
        "tower 1st fore-aft with RNA": towers["fore-aft"],
        "tower 1st side-side with RNA": towers["side-side"],
        "tower-top K_uu": stiffness[0, 0],
        "tower-top K_ut": stiffness[0, 1],
        "tower-top K_tt": stiffness[1, 1],
        "tower Ritz M_uu": mass[0, 0],
        "tower Ritz M_ut": mass[0, 1],
        "tower Ritz M_tt": mass[1, 1],
        "tower torsion stiffness": torsion_stiffness(turbine.tower),
    }
    return [
        {
            "quantity": name,
            "value": float(values[name]),
            "reference": reference,
            "unit": unit,
            "source": source,
            "difference": float(values[name] / reference - 1),
        }
        for name, (reference, unit, source) in _PUBLISHED.items()
    ]
