"""What can be built: the roller and track that realise an equivalent pendulum length Re in the blade's section.

A tuning fixes Re = x0 Ω² / ωd² (eq. 24). A roller of mass m, radius r and moment of inertia J on a circular track
of radius R has Re = R − r and the equivalent mass me = m + J R² / (r² Re²) (eq. 8, Fig. 4). The family and the
material fix r from m (a solid body of the material's density), so R = Re + r follows:

* ``ball``: a solid sphere, m = ρ 4/3 π r³, J = 2/5 m r²; it must fit in the section's thickness, 2r ≤ t;
* ``cylinder``: a solid cylinder with its axis across the section, as long as the section is thick
  (L = `CYLINDER_FILL` t), m = ρ π r² L, J = 1/2 m r²;
* ``flywheel``: two rail wheels of mass α m each (radius r) on the axle of a flywheel disc of mass (1 − 2α) m
  and radius R0 = `FLYWHEEL_RADIUS_RATIO` r, the disc as thick as `FLYWHEEL_FILL` t; J = 2α m r² + (1 − 2α) m R0².

In the plane of the track (the edgewise axis and the blade axis) the roller at ±θ spans 2(Re sin θ + r) along the
chord (θ ≤ π/2), the whole circle 2(Re + r) (`rollersim.blade.plausibility.track_arc`): a track whose arc holds
the roller's largest swing must fit in the chord c at x0. Chord and thickness come from the blade's planform
(the AeroDyn chord and the airfoils' relative thickness).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from rollersim.blade.params import STEEL_DENSITY, RollerDamper
from rollersim.core.validation import InputError, check_range

FAMILIES = ("ball", "cylinder", "flywheel")
#: A cylinder's length over the section's thickness: the room across the section, less a tenth for the track's
#: housing and the skin.
CYLINDER_FILL = 0.9
#: The flywheel's disc width over the section's thickness (the rail wheels beside it take the rest).
FLYWHEEL_FILL = 0.5
#: Rail-wheel mass share α of the flywheel layout (each of the two wheels) and the disc radius over r.
FLYWHEEL_ALPHA = 0.1
FLYWHEEL_RADIUS_RATIO = 3.0


@dataclass(frozen=True)
class Build:
    """A buildable roller (or why it is not): the specification that realises a tuning at x0.

    Attributes
    ----------
    family : str
        ``ball``, ``cylinder`` or ``flywheel``.
    m, r, R, Re, me : float
        Mass (kg), roller radius (m), track radius (m), equivalent length R − r (m), equivalent mass (kg, eq. 8).
    R0, alpha : float or None
        The flywheel's disc radius (m) and rail-wheel mass share (flywheel only).
    length : float or None
        The cylinder's length or the flywheel disc's width across the section (m).
    chord, thickness : float
        The section at x0 (m).
    arc_fits : float
        Half-angle of the largest arc of the track that fits in the chord (rad; π: the whole circle).
    problems : tuple of str
        What does not fit (empty: buildable).
    """

    family: str
    m: float
    r: float
    R: float
    Re: float
    me: float
    R0: float | None
    alpha: float | None
    length: float | None
    chord: float
    thickness: float
    arc_fits: float
    problems: tuple[str, ...] = ()

    @property
    def buildable(self) -> bool:
        """True when it fits."""
        return not self.problems

    def damper(self, mu: float) -> RollerDamper:
        """The roller as a `RollerDamper` (J by Fig. 4, me and Re by eq. 8) with friction coefficient `mu`."""
        return RollerDamper.from_layout(self.family, self.m, self.r, self.R, mu, alpha=self.alpha, R0=self.R0)

    def as_dict(self) -> dict:
        """The specification, JSON-ready."""
        return {**asdict(self), "problems": list(self.problems), "buildable": self.buildable}


def tmd_travel(m: float, stroke: float, density: float = STEEL_DENSITY) -> float:
    """The chordwise length (m) a linear TMD needs: its stroke both ways plus its mass, a solid cube of `density`.

    A TMD moves edgewise, along the chord of the section at x0 (the pitched blade frame's edgewise axis, as
    ServoDyn mounts a blade StC), so 2 stroke + (m / density)^(1/3) must fit in the chord there.
    """
    check_range("damper.m", m, 0, lo_open=True, unit="kg")
    check_range("stroke", stroke, 0, unit="m")
    return 2 * stroke + (m / density) ** (1 / 3)


def roller_radius(
    family: str, m: float, thickness: float, density: float = STEEL_DENSITY
) -> tuple[float, float | None]:
    """The roller radius r (m) of a solid body of mass `m` (kg) and `density` (kg/m³) in a section `thickness` m thick.

    Returns r and the body's length across the section (cylinder; flywheel: the disc's width), None for a ball.
    """
    check_range("damper.m", m, 0, lo_open=True, unit="kg")
    check_range("section thickness", thickness, 0, lo_open=True, unit="m")
    if family == "ball":
        return (3 * m / (4 * math.pi * density)) ** (1 / 3), None
    if family == "cylinder":
        length = CYLINDER_FILL * thickness
        return math.sqrt(m / (density * math.pi * length)), length
    if family == "flywheel":
        width = FLYWHEEL_FILL * thickness
        R0 = math.sqrt((1 - 2 * FLYWHEEL_ALPHA) * m / (density * math.pi * width))
        return R0 / FLYWHEEL_RADIUS_RATIO, width
    raise InputError(f"--family = {family!r}; allowed: {', '.join(FAMILIES)}")


def realise(
    family: str, m: float, Re: float, chord: float, thickness: float, *, density: float = STEEL_DENSITY
) -> Build:
    """The roller of `family` and mass `m` (kg) whose track realises `Re` (m) in a section of `chord` × `thickness`.

    The problems listed: a ball thicker than the section, a roller (or flywheel disc) wider than the chord, or a
    track of which not even the roller itself fits in the chord.
    """
    check_range("Re", Re, 0, lo_open=True, unit="m")
    check_range("section chord", chord, 0, lo_open=True, unit="m")
    r, length = roller_radius(family, m, thickness, density)
    R = Re + r
    R0 = FLYWHEEL_RADIUS_RATIO * r if family == "flywheel" else None
    alpha = FLYWHEEL_ALPHA if family == "flywheel" else None
    if family == "ball":
        J = 0.4 * m * r**2
    elif family == "cylinder":
        J = 0.5 * m * r**2
    else:
        J = 2 * alpha * m * r**2 + (1 - 2 * alpha) * m * R0**2
    me = m + J * R**2 / (r**2 * Re**2)  # eq. (8)
    problems = []
    if family == "ball" and 2 * r > thickness:
        problems.append(f"the ball is {2 * r:.3g} m across, thicker than the section ({thickness:.3g} m)")
    widest = 2 * (R0 if R0 is not None else r)
    if widest >= chord:
        problems.append(f"the roller is {widest:.3g} m across, as wide as the chord ({chord:.3g} m)")
    if 2 * r >= chord:
        arc = 0.0
    elif 2 * (Re + r) <= chord:
        arc = math.pi
    else:
        arc = math.asin((chord / 2 - r) / Re)
    return Build(family, m, r, R, Re, me, R0, alpha, length, chord, thickness, arc, tuple(problems))


def arc_needed(theta_max: float) -> float:
    """The track arc (half-angle, rad) a roller swinging to ±`theta_max` needs: π once it turns over."""
    return math.pi if not math.isfinite(theta_max) or theta_max >= math.pi else float(theta_max)
