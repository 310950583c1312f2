"""Parameters of the blade and the roller damper, validated in one place, and the presets.

A design's physical plausibility against the blade is checked in `rollersim.blade.plausibility`.

SI units throughout; angles in rad. Notation of Zhang et al. (2014): m0, k0, ω0, ζ0, x0, a = Φ(x0),
b = Φ′(x0), me, Re, μ.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from importlib import resources
from typing import Literal

import numpy as np

from rollersim.core.validation import InputError, check_range

#: Rated rotor speed of the NREL 5 MW, 12.1 rpm (Jonkman et al. 2009, Table 1-1).
OMEGA_RATED = 12.1 * 2 * math.pi / 60
#: Table 1 of Zhang et al. (2014), as printed (Ω aside: see `paper`).
PAPER_TABLE1 = {"m0": 1.3e3, "k0": 5.8e4, "zeta0": 0.005, "L": 63.0, "g": 9.81}
#: Density of steel, for the default ball radius of a tuned ball roller (kg/m³).
STEEL_DENSITY = 7850.0

Origin = Literal["hub", "root"]
Layout = Literal["ball", "cylinder", "flywheel", "equivalent"]

#: Relative thickness (largest thickness over chord) of the NREL 5 MW's airfoils by AeroDyn name: the largest
#: upper-minus-lower distance at equal x/c of their public coordinates (``Airfoils/*_coords.txt``, NREL/ROSCO
#: commit fc11f43984876559c8b355e5070dd8147c4225da, Examples/Test_Cases/NREL-5MW/, computed for issue 15), which
#: match the percentages in the names (DU40 … DU21; the NACA 64-618's last two digits, 18 %).
RELATIVE_THICKNESS = {
    "Cylinder1": 1.0,
    "Cylinder2": 1.0,
    "DU40_A17": 0.405,
    "DU35_A17": 0.351,
    "DU30_A17": 0.300,
    "DU25_A17": 0.250,
    "DU21_A17": 0.210,
    "NACA64_A17": 0.180,
}


@dataclass(frozen=True)
class Planform:
    """The blade's sections along the span: what room a roller and its track have (`design_findings`).

    Chord and thickness vary linearly between the stations, as the blade's other tables; beyond the end
    stations the end values hold.

    Attributes
    ----------
    r : tuple of float
        Station radius from the rotation axis (m), strictly increasing.
    chord : tuple of float
        Chord (m), > 0. At the small twist of a blade's outer half the chord lies in the plane of rotation,
        the plane of the track.
    thickness : tuple of float
        Largest thickness of the section (m), in (0, chord]: the room across the plane of rotation.
    source : str
        Where the numbers come from.
    """

    r: tuple[float, ...]
    chord: tuple[float, ...]
    thickness: tuple[float, ...]
    source: str = ""

    def __post_init__(self) -> None:
        for key in ("r", "chord", "thickness"):
            object.__setattr__(self, key, tuple(float(v) for v in getattr(self, key)))
        n = len(self.r)
        if n < 2 or len(self.chord) != n or len(self.thickness) != n:
            raise InputError(
                f"planform: r, chord and thickness must have the same number (≥ 2) of stations; got "
                f"{n}, {len(self.chord)}, {len(self.thickness)}"
            )
        if any(b <= a for a, b in zip(self.r, self.r[1:], strict=False)):
            raise InputError("planform.r must be strictly increasing")
        for i, (c, t) in enumerate(zip(self.chord, self.thickness, strict=True)):
            check_range(f"planform.chord[{i}]", c, 0, lo_open=True, unit="m")
            check_range(f"planform.thickness[{i}]", t, 0, c, lo_open=True, unit="m")

    def chord_at(self, r: float) -> float:
        """Chord at radius `r` from the rotation axis (m)."""
        return float(np.interp(r, self.r, self.chord))

    def thickness_at(self, r: float) -> float:
        """Largest section thickness at radius `r` from the rotation axis (m)."""
        return float(np.interp(r, self.r, self.thickness))


@functools.cache
def nrel5mw_planform() -> Planform:
    """The NREL 5 MW's chord and thickness at its 19 AeroDyn nodes, from the planform rollersim ships.

    The chord and airfoil of each node are the columns ``r``, ``chord``, ``airfoil_id`` of
    ``rollersim/data/nrel5mw_aero_blade.csv``, the airfoil names the ``airfoils`` line of
    ``nrel5mw_polars.csv``: the files that `rollersim.turbine.airfoils.nrel5mw_aero` reads in full. They are read
    here by column because the blade room may not import the turbine room; a test checks that both agree.
    The thickness is the chord times the airfoil's `RELATIVE_THICKNESS`.
    """
    data = resources.files("rollersim") / "data"
    lines = (data / "nrel5mw_aero_blade.csv").read_text().splitlines()
    source = next(ln.split("=", 1)[1].strip() for ln in lines if ln.startswith("# source ="))
    rows = [ln.split(",") for ln in lines if ln.strip() and not ln.startswith("#")]
    column = {name.strip(): i for i, name in enumerate(rows[0])}
    table = np.array([[float(cell) for cell in row] for row in rows[1:]])
    names = next(
        ln.split("=", 1)[1].split()
        for ln in (data / "nrel5mw_polars.csv").read_text().splitlines()
        if ln.startswith("# airfoils =")
    )
    chord = table[:, column["chord"]]
    relative = np.array([RELATIVE_THICKNESS[names[int(k) - 1]] for k in table[:, column["airfoil_id"]]])
    return Planform(tuple(table[:, column["r"]]), tuple(chord), tuple(relative * chord), source=source)


@dataclass(frozen=True)
class BladeModal:
    """The rotating blade reduced to its 1st edgewise mode, with the mode data at the damper station.

    Attributes
    ----------
    m0 : float
        Modal mass ∫μΦ² (kg), Φ(tip) = 1.
    k0 : float
        Modal stiffness incl. centrifugal stiffening (N/m, eq. 15).
    zeta0 : float
        Modal damping ratio (-).
    L : float
        Blade tip radius from the hub centre (m).
    Omega : float
        Rotor speed (rad/s).
    g : float
        Acceleration of gravity (m/s²).
    x0 : float
        Damper position (m), measured from `x0_origin`.
    a, b : float
        Φ(x0) (-) and Φ′(x0) (1/m) (eq. 4).
    m1, m2 : float
        ∫μx3Φ (kg m) and ∫μx3² (kg m²); they enter T (eq. 13) but not the equations of motion at
        constant Ω (m1Ωq̇ is a total time derivative, ½Ω²m2 a constant).
    x0_origin : {"hub", "root"}
        Whether x0 is measured from the hub centre (the rotation axis) or from the blade root.
    hub_radius : float
        Blade root distance from the hub centre (m); 1.5 m for the NREL 5 MW.
    name : str
        Preset name, carried into outputs.
    blade_mass : float or None
        The whole blade's mass ∫μ dx3 (kg), for `design_findings`' bound on the roller's mass; None: unknown.
    planform : Planform or None
        The blade's chord and thickness along the span, for `design_findings`' bounds on the roller's and the
        track's size; None: unknown (those checks are then not made).
    omega_ref : float or None
        The frequency (rad/s) a tuning ratio ωd/ω of this blade refers to (`RollerDamper.from_tuning`); None:
        ω0 = √(k0/m0) of eq. (16), the paper's. The consistent reduced model of a turbine
        (`rollersim.turbine.reduced`) sets the coupled edgewise frequency in the rotating frame.
    omega_ref_name : str
        What `omega_ref` is, for outputs (`tuning_reference`).
    """

    m0: float
    k0: float
    zeta0: float
    L: float
    Omega: float
    g: float
    x0: float
    a: float
    b: float
    m1: float = 0.0
    m2: float = 0.0
    x0_origin: Origin = "hub"
    hub_radius: float = 1.5
    name: str = "custom"
    blade_mass: float | None = None
    planform: Planform | None = None
    omega_ref: float | None = None
    omega_ref_name: str = ""

    def __post_init__(self) -> None:
        check_range("blade.m0", self.m0, 0, lo_open=True, unit="kg")
        check_range("blade.Omega", self.Omega, 0, unit="rad/s")
        # k0 > m0 Ω²: eq. (21) leaves k0 − m0 Ω² as the rotating blade's restoring stiffness.
        check_range("blade.k0", self.k0, self.m0 * self.Omega**2, lo_open=True, unit="N/m")
        check_range("blade.zeta0", self.zeta0, 0, 1, hi_open=True)
        check_range("blade.L", self.L, 0, lo_open=True, unit="m")
        check_range("blade.g", self.g, 0, unit="m/s^2")
        check_range("blade.hub_radius", self.hub_radius, 0, self.L, hi_open=True, unit="m")
        if self.x0_origin not in ("hub", "root"):
            raise InputError(f"blade.x0_origin = {self.x0_origin!r}; allowed: 'hub', 'root'")
        check_range("blade.x0 (from the hub centre)", self.x0_hub, self.hub_radius, self.L, unit="m")
        check_range("blade.a", self.a, -10, 10)
        check_range("blade.b", self.b, -10 / self.L, 10 / self.L, unit="1/m")
        check_range("blade.m1", self.m1)
        check_range("blade.m2", self.m2, 0)
        if self.blade_mass is not None:
            check_range("blade.blade_mass", self.blade_mass, 0, lo_open=True, unit="kg")
        if self.omega_ref is not None:
            check_range("blade.omega_ref", self.omega_ref, 0, lo_open=True, hi_open=True, unit="rad/s")
        if self.planform is not None and not isinstance(self.planform, Planform):
            raise InputError(f"blade.planform must be a Planform or None; got {type(self.planform).__name__}")

    @property
    def x0_hub(self) -> float:
        """Damper radius from the rotation axis (m): the x0 of eqs. (11)–(24)."""
        return self.x0 + (self.hub_radius if self.x0_origin == "root" else 0.0)

    @property
    def chord(self) -> float | None:
        """Chord at the damper station (m); None when the planform is unknown."""
        return None if self.planform is None else self.planform.chord_at(self.x0_hub)

    @property
    def thickness(self) -> float | None:
        """Largest section thickness at the damper station (m); None when the planform is unknown."""
        return None if self.planform is None else self.planform.thickness_at(self.x0_hub)

    @property
    def omega0(self) -> float:
        """√(k0/m0) (rad/s, eq. 16)."""
        return math.sqrt(self.k0 / self.m0)

    @property
    def tuning_frequency(self) -> float:
        """The frequency (rad/s) that ωd/ω of a tuning refers to: `omega_ref`, or ω0 when it is None."""
        return self.omega0 if self.omega_ref is None else self.omega_ref

    @property
    def tuning_reference(self) -> str:
        """What `tuning_frequency` is, in words with its value, for every output that states a freq_ratio."""
        name = self.omega_ref_name or "omega0 = sqrt(k0/m0) of the blade (eq. 16)"
        return f"{name}, {self.tuning_frequency:.4f} rad/s ({self.tuning_frequency / (2 * math.pi):.4f} Hz)"

    @property
    def c0(self) -> float:
        """2 ζ0 m0 ω0 (N s/m, below eq. 20)."""
        return 2 * self.zeta0 * self.m0 * self.omega0


@dataclass(frozen=True)
class RollerDamper:
    """A roller in a circular track, reduced to the equivalent pendulum of eq. (8).

    Attributes
    ----------
    m : float
        Physical roller mass (kg); enters the potential energy and the normal force.
    me : float
        Equivalent mass m + J R²/(r²(R − r)²) (kg, eq. 8); enters the kinetic energy.
    Re : float
        Equivalent length R − r (m, eq. 8).
    mu : float
        Rolling-friction coefficient (-).
    layout : str
        ``"ball"``, ``"cylinder"``, ``"flywheel"`` or ``"equivalent"`` (me, Re given directly).
    r, R : float or None
        Roller and track radius (m) when the layout defines them; then r < R (the roller fits its track).
    R0 : float or None
        Flywheel radius (m) of a ``"flywheel"`` layout.
    """

    m: float
    me: float
    Re: float
    mu: float
    layout: Layout = "equivalent"
    r: float | None = None
    R: float | None = None
    notes: dict = field(default_factory=dict, compare=False)
    R0: float | None = None

    def __post_init__(self) -> None:
        check_range("damper.m", self.m, 0, lo_open=True, unit="kg")
        check_range("damper.me", self.me, self.m, unit="kg")
        check_range("damper.Re", self.Re, 0, lo_open=True, unit="m")
        check_range("damper.mu", self.mu, 0, 1)
        if self.layout not in ("ball", "cylinder", "flywheel", "equivalent"):
            raise InputError(f"damper.layout = {self.layout!r}; allowed: ball, cylinder, flywheel, equivalent")
        if self.r is not None:
            check_range("damper.r", self.r, 0, lo_open=True, unit="m")
        if self.R is not None:
            # Eq. (8): the roller rolls inside the track, so it must be the smaller of the two.
            check_range("damper.R", self.R, self.r or 0.0, lo_open=True, unit="m")
        if self.R0 is not None:
            check_range("damper.R0", self.R0, 0, lo_open=True, unit="m")

    @classmethod
    def from_layout(
        cls,
        layout: Layout,
        m: float,
        r: float,
        R: float,
        mu: float,
        *,
        alpha: float | None = None,
        R0: float | None = None,
    ) -> RollerDamper:
        """A roller of given geometry: J by Fig. 4, then me and Re by eq. (8).

        Parameters
        ----------
        layout : {"ball", "cylinder", "flywheel"}
            J = 2/5 m r², 1/2 m r², or 2αm r² + (1 − 2α) m R0² (two rail wheels of mass αm each and a
            flywheel of radius R0).
        m, r, R, mu : float
            Mass (kg), roller radius (m), track radius (m), friction coefficient (-).
        """
        check_range("damper.m", m, 0, lo_open=True, unit="kg")
        check_range("damper.r", r, 0, lo_open=True, unit="m")
        check_range("damper.R", R, r, lo_open=True, unit="m")
        if layout == "ball":
            J = 0.4 * m * r**2
        elif layout == "cylinder":
            J = 0.5 * m * r**2
        elif layout == "flywheel":
            if alpha is None or R0 is None:
                raise InputError("a flywheel layout needs alpha (in [0, 0.5]) and R0 (m)")
            check_range("damper.alpha", alpha, 0, 0.5)
            check_range("damper.R0", R0, 0, lo_open=True, unit="m")
            J = 2 * alpha * m * r**2 + (1 - 2 * alpha) * m * R0**2
        else:
            raise InputError(f"damper.layout = {layout!r}; allowed: ball, cylinder, flywheel")
        Re = R - r
        me = m + J * R**2 / (r**2 * Re**2)  # eq. (8)
        return cls(m=m, me=me, Re=Re, mu=mu, layout=layout, r=r, R=R, R0=R0 if layout == "flywheel" else None)

    @classmethod
    def from_tuning(
        cls,
        blade: BladeModal,
        mass_ratio: float,
        freq_ratio: float,
        mu: float,
        *,
        layout: Layout = "ball",
        r: float | None = None,
        alpha: float | None = None,
        R0: float | None = None,
        omega_ref: float | None = None,
    ) -> RollerDamper:
        """A roller tuned to the blade: m = (m/m0) m0 and Re = x0 Ω² / ωd² with ωd = (ωd/ω) ω (eq. 24).

        ω is `omega_ref` when given, else the blade's `BladeModal.tuning_frequency`: ω0 = √(k0/m0) of the
        paper's blades, the coupled rotating-frame edgewise frequency of a turbine's consistent reduced model.

        Parameters
        ----------
        blade : BladeModal
            The blade; its x0 (from the hub centre) and Ω set the centrifugal restoring acceleration.
        mass_ratio, freq_ratio, mu : float
            m/m0 (-), ωd/ω (-) and the friction coefficient (-).
        omega_ref : float, optional
            The frequency ω (rad/s) that `freq_ratio` refers to; default `BladeModal.tuning_frequency`.
        r : float, optional
            Roller radius (m). A ball defaults to a solid steel ball of mass m (the paper does not state
            r; for m = 26 kg this gives r = 0.092 m and me = 1.44 m).
        """
        check_range("damper.mass_ratio", mass_ratio, 0, 1, lo_open=True)
        check_range("damper.freq_ratio", freq_ratio, 0, lo_open=True)
        if omega_ref is not None:
            check_range("damper.omega_ref", omega_ref, 0, lo_open=True, hi_open=True, unit="rad/s")
        omega = blade.tuning_frequency if omega_ref is None else float(omega_ref)
        m = mass_ratio * blade.m0
        omega_d = freq_ratio * omega
        Re = blade.x0_hub * blade.Omega**2 / omega_d**2  # eq. (24)
        if Re >= blade.x0_hub:
            raise InputError(
                f"damper.Re = {Re:g} m from eq. (24) must be < x0 = {blade.x0_hub:g} m; "
                f"raise freq_ratio above {blade.Omega / omega:g}"
            )
        if r is None:
            if layout != "ball":
                raise InputError(f"damper.r is required for a {layout} layout")
            r = (3 * m / (4 * math.pi * STEEL_DENSITY)) ** (1 / 3)
        damper = cls.from_layout(layout, m, r, Re + r, mu, alpha=alpha, R0=R0)
        notes = {"mass_ratio": mass_ratio, "freq_ratio": freq_ratio, "omega_d": omega_d, "omega_ref": omega}
        return replace(damper, notes=notes)

    def omega_d(self, blade: BladeModal) -> float:
        """Small-angle roller frequency √(x0 Ω² / Re) (rad/s, eq. 24), gravity ignored."""
        return math.sqrt(blade.x0_hub * blade.Omega**2 / self.Re)


@dataclass(frozen=True)
class LinearTMD:
    """A linear tuned mass damper in the blade: a point mass on a spring and a dashpot, edgewise at x0.

    The model ``blade_tmd`` (derive/blade_roller.py) moves the mass by z along the section's edgewise axis at
    x0, in the rotating blade. Its kinetic energy holds ½ m Ω² z², which softens the spring: in operation the
    damper alone (the blade held) vibrates at ωt = √(k/m − Ω²), not √(k/m). `k` is the spring itself, as
    OpenFAST's StC_Y_K (`rollersim.export.stc`), whose equations add the same softening.

    Attributes
    ----------
    m : float
        Mass (kg).
    k : float
        Spring stiffness (N/m), > m Ω² at the rotor speeds it runs at.
    c : float
        Dashpot coefficient (N s/m).
    notes : dict
        How it was tuned (``mass_ratio``, ``freq_ratio``, ``damping_ratio``, ``Omega``, ``tuning``).
    """

    m: float
    k: float
    c: float
    notes: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        check_range("damper.m", self.m, 0, lo_open=True, unit="kg")
        check_range("damper.k", self.k, 0, lo_open=True, unit="N/m")
        check_range("damper.c", self.c, 0, unit="N s/m")

    @classmethod
    def from_tuning(cls, blade: BladeModal, mass_ratio: float, freq_ratio: float, damping_ratio: float) -> LinearTMD:
        """A TMD tuned in operation: m = (m/m0) m0, ωt = (ωt/ω0) ω0, c = 2 ζt m ωt, k = m (ωt² + Ω²).

        Parameters
        ----------
        blade : BladeModal
            The blade; ω0 = √(k0/m0) (eq. 16) and its rotor speed Ω.
        mass_ratio, freq_ratio, damping_ratio : float
            m/m0 (-, the roller's mass ratio), ωt/ω0 (-, ωt the TMD's frequency in operation, as the roller's
            ωd/ω0) and ζt = c/(2 m ωt) (-).
        """
        check_range("damper.mass_ratio", mass_ratio, 0, 1, lo_open=True)
        check_range("damper.freq_ratio", freq_ratio, 0, lo_open=True)
        check_range("damper.damping_ratio", damping_ratio, 0, 1)
        m = mass_ratio * blade.m0
        omega_t = freq_ratio * blade.omega0
        notes = {
            "mass_ratio": mass_ratio,
            "freq_ratio": freq_ratio,
            "damping_ratio": damping_ratio,
            "Omega": blade.Omega,
            "omega_t": omega_t,
            "tuning": "given",
        }
        # ½ m Ω² z² of the kinetic energy softens the spring (LinearTMD docstring): k = m (ωt² + Ω²).
        return cls(m=m, k=m * (omega_t**2 + blade.Omega**2), c=2 * damping_ratio * m * omega_t, notes=notes)

    @classmethod
    def from_den_hartog(cls, blade: BladeModal, mass_ratio: float) -> LinearTMD:
        """Den Hartog's tuning for an undamped primary under a harmonic force.

        J.P. Den Hartog, Mechanical Vibrations, 4th ed., McGraw-Hill, 1956, ch. 3 (the damped vibration absorber).
        The primary is the blade's mode reduced to x0: mass m0/a², frequency ωp = √(k0/m0 − Ω²) (eq. 21 at
        rest), so the effective mass ratio is μ = m a²/m0. Den Hartog: ωt/ωp = 1/(1 + μ) (equal fixed points)
        and c/(2 m ωp) = √(3μ / (8 (1 + μ)³)); as ζt = c/(2 m ωt) this is √(3μ / (8 (1 + μ))). Exact at Ω = 0;
        in rotation a starting point (the centrifugal coupling of the blade and the mass detunes it slightly).

        Parameters
        ----------
        blade : BladeModal
            The blade and its damper position x0 (a = Φ(x0)).
        mass_ratio : float
            m/m0 (-), the roller's mass ratio.
        """
        check_range("damper.mass_ratio", mass_ratio, 0, 1, lo_open=True)
        mu_eff = mass_ratio * blade.a**2
        omega_p = math.sqrt(blade.k0 / blade.m0 - blade.Omega**2)
        freq = 1 / (1 + mu_eff)
        zeta_primary = math.sqrt(3 * mu_eff / (8 * (1 + mu_eff) ** 3))
        damper = cls.from_tuning(blade, mass_ratio, freq * omega_p / blade.omega0, zeta_primary * (1 + mu_eff))
        notes = damper.notes | {"tuning": "den_hartog", "mu_eff": mu_eff}
        return replace(damper, notes=notes)

    def omega_t(self, Omega: float) -> float:
        """The TMD's own frequency in operation at rotor speed Ω, √(k/m − Ω²) (rad/s; the blade held)."""
        softened = self.k / self.m - Omega**2
        if softened <= 0:
            raise InputError(
                f"damper.k = {self.k:.4g} N/m is outside the allowed range (m Ω² = {self.m * Omega**2:.4g}, inf) "
                f"N/m at Ω = {Omega:.4g} rad/s: the centrifugal softening m Ω² would leave no restoring spring"
            )
        return math.sqrt(softened)

    def damping_ratio(self, Omega: float) -> float:
        """ζt = c / (2 m ωt) at rotor speed Ω (-)."""
        return self.c / (2 * self.m * self.omega_t(Omega))


#: Allowed range of every generated-model parameter by manifest name: (lo, hi, lo_open, hi_open), a bound
#: being a number, another parameter's name, or a product of names ("m0*Omega*Omega"). The one table
#: behind `check_parameters` and the validation of exported C packages, so that both accept exactly the
#: same values. k0 > m0 Ω²: eq. (21) leaves the rotating blade k0 − Ω² m0 as restoring stiffness.
PARAMETER_RULES: dict[str, tuple[float | str, float | str, bool, bool]] = {
    "m0": (0.0, math.inf, True, False),
    "k0": ("m0*Omega*Omega", math.inf, True, False),
    "c0": (0.0, math.inf, False, False),
    "m": (0.0, math.inf, True, False),
    "me": ("m", math.inf, False, False),
    "Re": (0.0, "x0", True, True),
    "a": (-10.0, 10.0, False, False),
    "b": (-1.0, 1.0, False, False),
    "x0": (0.0, math.inf, True, False),
    "mu": (0.0, 1.0, False, False),
    "Omega": (0.0, math.inf, False, False),
    "g": (0.0, math.inf, False, False),
    "eps": (0.0, math.inf, True, False),
    # The TMD's spring must outlast the centrifugal softening m Ω² (LinearTMD.omega_t).
    "kt": ("m*Omega*Omega", math.inf, True, False),
    "ct": (0.0, math.inf, False, False),
}

UNITS = {
    "m0": "kg",
    "k0": "N/m",
    "c0": "N s/m",
    "m": "kg",
    "me": "kg",
    "Re": "m",
    "a": "",
    "b": "1/m",
    "x0": "m",
    "mu": "",
    "Omega": "rad/s",
    "g": "m/s^2",
    "eps": "rad/s",
    "kt": "N/m",
    "ct": "N s/m",
}


def check_parameters(values: dict[str, float]) -> None:
    """Check a parameter vector (by name) against `PARAMETER_RULES`; raise InputError naming the field."""
    for name, value in values.items():
        if name not in PARAMETER_RULES:
            continue
        lo, hi, lo_open, hi_open = PARAMETER_RULES[name]
        lo = math.prod(values[n] for n in lo.split("*")) if isinstance(lo, str) else lo
        hi = math.prod(values[n] for n in hi.split("*")) if isinstance(hi, str) else hi
        check_range(f"p.{name}", value, lo, hi, lo_open=lo_open, hi_open=hi_open, unit=UNITS.get(name, ""))


def check_pair(blade: BladeModal, damper: RollerDamper) -> None:
    """Checks that need both: the pendulum must fit inside the blade radius (Re < x0)."""
    if damper.Re >= blade.x0_hub:
        raise InputError(f"damper.Re = {damper.Re:g} m is outside the allowed range (0, x0 = {blade.x0_hub:g}) m")


def parameter_values(blade: BladeModal, damper: RollerDamper | LinearTMD | None, eps: float | None) -> dict[str, float]:
    """Every parameter a generated model may ask for, by its manifest name (eps left out when None)."""
    values = {
        "m0": blade.m0,
        "k0": blade.k0,
        "c0": blade.c0,
        "a": blade.a,
        "b": blade.b,
        "x0": blade.x0_hub,
        "Omega": blade.Omega,
        "g": blade.g,
    }
    if eps is not None:
        values["eps"] = eps
    if isinstance(damper, LinearTMD):
        values |= {"m": damper.m, "kt": damper.k, "ct": damper.c}
    elif damper is not None:
        check_pair(blade, damper)
        values |= {"me": damper.me, "m": damper.m, "Re": damper.Re, "mu": damper.mu}
    check_parameters(values)
    return values


def _blade_integrals(mode, r: np.ndarray, mu: np.ndarray) -> tuple[float, float]:
    """m1 = ∫μ x3 Φ and m2 = ∫μ x3² over the blade stations (trapezoidal rule)."""
    return float(np.trapezoid(mu * r * mode(r), r)), float(np.trapezoid(mu * r**2, r))


def _blade_mass(structure) -> float:
    """∫μ dx3 over the blade (kg): exact by the trapezoidal rule, μ varying linearly between the stations."""
    return float(np.trapezoid(structure.mass_density, structure.r))


def _damper_radius(x0: float, origin: Origin, hub_radius: float, tip_radius: float) -> float:
    """x0 from the hub centre, checked against the blade before the mode shape is evaluated there."""
    if origin not in ("hub", "root"):
        raise InputError(f"blade.x0_origin = {origin!r}; allowed: 'hub', 'root'")
    shift = hub_radius if origin == "root" else 0.0
    check_range(
        f"blade.x0 (from the {'blade root' if shift else 'hub centre'})",
        x0,
        hub_radius - shift,
        tip_radius - shift,
        unit="m",
    )
    return x0 + shift


def paper(x0: float = 45.0, x0_origin: Origin = "hub") -> BladeModal:
    """Table 1 of Zhang et al. (2014): m0 = 1.3e3 kg, k0 = 5.8e4 N/m, ζ0 = 0.005, L = 63 m, g = 9.81 m/s².

    Ω is 12.1 rpm = 1.26711 rad/s, the rated speed that Table 1 prints rounded as 1.27: only this value
    reproduces the paper's Re of Fig. 7 from eq. (24) (e.g. ωd/ω0 = 0.952 → Re = 1.785 m; 1.27 would give
    1.795 m). a and b, which the paper does not list, are ElastoDyn's edgewise mode polynomial (BldEdgSh)
    of the NREL 5 MW at x0, and m1, m2 its blade integrals. The paper's blade is the NREL 5 MW's ("calibrated
    to" it, Section 1; "the chord of the blade section at x0 = 45 m is about 3 m [15]", Section 4.1), so its
    mass and planform, which bound the roller's size (`design_findings`), are the NREL 5 MW's too.
    """
    from rollersim.blade.structure import nrel5mw_blade  # noqa: PLC0415  (data file read on demand)

    s = nrel5mw_blade()
    xh = _damper_radius(x0, x0_origin, s.hub_radius, s.tip_radius)
    m1, m2 = _blade_integrals(s.edge_mode_polynomial, s.r, s.mass_density)
    return BladeModal(
        **PAPER_TABLE1,
        Omega=OMEGA_RATED,
        x0=x0,
        a=float(s.edge_mode_polynomial(xh)),
        b=float(s.edge_mode_polynomial_slope(xh)),
        m1=m1,
        m2=m2,
        x0_origin=x0_origin,
        hub_radius=s.hub_radius,
        name="paper",
        blade_mass=_blade_mass(s),
        planform=nrel5mw_planform(),
    )


def nrel5mw(x0: float = 45.0, x0_origin: Origin = "hub", Omega: float = OMEGA_RATED) -> BladeModal:
    """The NREL 5 MW blade by the project's own modal analysis (`rollersim.blade.modal`) at rotor speed Ω.

    Its mass and planform, which bound the roller's size (`design_findings`), are those of the same data.
    """
    from rollersim.blade.structure import nrel5mw_blade  # noqa: PLC0415

    return modal_blade(nrel5mw_blade(), nrel5mw_planform(), x0=x0, x0_origin=x0_origin, Omega=Omega, name="nrel5mw")


def modal_blade(
    structure, planform: Planform, *, x0: float = 45.0, x0_origin: Origin = "hub", Omega: float = OMEGA_RATED,
    name: str = "nrel5mw",
) -> BladeModal:  # fmt: skip
    """The 2-DOF blade of a blade `structure` (an ElastoDyn blade's data): its first edgewise mode at Ω.

    The mode (`rollersim.blade.modal.edgewise_mode`) gives m0, k0, ζ0 and the shape at x0; the blade's mass and
    `planform` (chord and thickness, `Planform`) bound the roller's size.
    """
    from rollersim.blade.modal import edgewise_mode  # noqa: PLC0415

    xh = _damper_radius(x0, x0_origin, structure.hub_radius, structure.tip_radius)
    mode = edgewise_mode(structure, Omega)
    return BladeModal(
        m0=mode.m0,
        k0=mode.k0,
        zeta0=mode.damping_ratio,
        L=mode.tip_radius,
        Omega=Omega,
        g=9.81,
        x0=x0,
        a=float(mode.phi(xh)),
        b=float(mode.phi_slope(xh)),
        m1=mode.m1,
        m2=mode.m2,
        x0_origin=x0_origin,
        hub_radius=mode.hub_radius,
        name=name,
        blade_mass=_blade_mass(structure),
        planform=planform,
    )


PRESETS = {"paper": paper, "nrel5mw": nrel5mw}


def preset(name: str, **kwargs) -> BladeModal:
    """A blade preset by name (``paper`` or ``nrel5mw``)."""
    try:
        return PRESETS[name](**kwargs)
    except KeyError:
        raise InputError(f"preset = {name!r}; allowed: {', '.join(PRESETS)}") from None
