"""Physical plausibility of a design: whether the roller fits inside the blade and its tuning can hold there.

`check_design` (one design), `check_designs` (a sweep's grid, each finding once), `design_findings` (the findings
as data). What cannot be built or cannot work is an `InputError`; what is merely unusual, one warning line per
field.
"""

from __future__ import annotations

import math
import warnings
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass

from rollersim.blade.params import BladeModal, LinearTMD, RollerDamper
from rollersim.core.validation import InputError

# # Eq. (22) linearised in θ at q = 0 is the roller on its track in two fields, centrifugal and gravity:
#     me Re θ̈ + (me Ω² x0 − m g cos Ωt) θ = m g sin Ωt,
# so with κ = m g / (me Ω² x0) gravity's share of the restoring field, the instantaneous tuning is
# ωd √(1 − κ cos Ωt) (ωd of eq. 24, which ignores gravity) and gravity alone swings the roller once a revolution
# to the equilibrium sin θ = κ sin(Ωt + θ) (eq. 22 at rest), at most ±asin κ. The required ratio of the fields
# is therefore Ω² x0 / g ≥ (m/me) / κ_max: ≥ 5 m/me without a warning, > m/me at all; for the paper's steel
# ball (m/me = 0.69 at x0 = 45 m) 3.5 and 0.69. Tuned by eq. (24) (m = 0.02 m0, ωd/ω0 = 0.952, paper preset) it
# warns below x0 = 20.4 m and is refused below 2.4 m from the hub centre (me/m grows as Re shrinks inboard).

#: κ at and above which the design is refused: the field then reverses once a revolution (m g ≥ me Ω² x0), the
#: bottom of the track is no stable position for part of it, and the roller is pulled over the top; the tuned
#: oscillation about θ = 0 of eq. (24) does not exist. (Measured on the synthetic load, paper preset: at κ = 1.13,
#: x0 = 1.5 m, the roller turned over 89 times in 600 s; it already turns over below 1, 45 times at κ = 0.90.)
GRAVITY_SHARE_MAX = 1.0
#: κ above which a design warns: its tuning then swings once a revolution between √(1 ∓ κ), beyond ±10 % of eq.
#: (24)'s ωd, the half-width of the ωd/ω0 range the paper tunes over (Fig. 7: 0.85–1.05 about the optimum
#: 0.952), and gravity alone swings the roller by more than ±0.2 rad, two thirds of the smallest peak swing of
#: an optimally tuned roller (0.3 rad, Section 4.1). Only a warning: the mean tuning moves by −κ²/16 (−0.25 %,
#: half a step of Fig. 7's 0.5 % grid), and η on the paper's design load changed by less than 1.1 points between
#: g = 9.81 and g = 0 for x0 = 10–50 m (κ = 0.38–0.085; measured for issue 15). The paper's position study
#: starts at x0/L = 0.3 (κ = 0.22): it warns, once per sweep.
GRAVITY_SHARE_WARN = 0.2
#: A roller where the mode shape is below this fraction of its tip value hardly couples to the blade.
MIN_MODE_AT_DAMPER = 0.05
#: Roller mass over the blade's mass above which a design is refused. The paper's rollers are 0.07–0.37 % of
#: the NREL 5 MW blade's 17.6 t (m/m0 = 0.01–0.05, Fig. 9); a tenth of the blade's mass at x0 ≥ 0.5 L adds
#: ≥ 10 % to the blade's root loads from gravity and the centrifugal force (m x0 against the blade's first mass
#: moment, 3.9e5 kg m for the NREL 5 MW: 20 % at 45 m), beyond the loads the blade was designed for, and
#: makes it another blade than the one whose mode and k0 the model uses.
MASS_FRACTION_MAX = 0.10
#: Roller mass over the blade's mass above which a design warns: 2.7 times the paper's heaviest roller, which
#: found the gain beyond m = 0.02 m0 "not worthwhile" (Section 4.1); it adds 1.4 % (x0 = 0.5 L) to 2 % (45 m)
#: to the root loads.
MASS_FRACTION_WARN = 0.01
#: m/m0 above which a design warns: the paper's designs span m/m0 = 0.01–0.05 (Figs. 7 and 9), and the 2-DOF
#: model (eq. 22) keeps the blade's mode shape and modal stiffness k0 as if the roller did not change them, an
#: assumption that weakens as the roller's mass grows against the mode's modal mass m0.
MASS_RATIO_WARN = 0.05
#: The densest engineering metal, tungsten (kg/m³): no homogeneous roller can be denser.
DENSITY_MAX = 19_300.0
#: The smallest peak swing of an optimally tuned roller in the paper (rad, Section 4.1: "0.3 rad to 0.95 rad"):
#: a track whose arc that fits in the blade section is shorter stops every optimal roller at its ends.
SWING_MIN = 0.3


@dataclass(frozen=True)
class Finding:
    """One result of `design_findings`.

    Attributes
    ----------
    field : str
        The field it concerns, as ``blade.x0`` or ``damper.R``.
    subject : str
        The field and its value, the start of the message (``blade.x0 = 45 m``).
    text : str
        What is wrong and what would be right.
    error : bool
        True: the design cannot be built or cannot work (refused); False: merely unusual (a warning).
    """

    field: str
    subject: str
    text: str
    error: bool

    @property
    def message(self) -> str:
        """The one-line message."""
        return f"{self.subject}: {self.text}"


def gravity_share(blade: BladeModal, damper: RollerDamper) -> float:
    """κ = m g / (me Ω² x0), gravity's share of the roller's restoring field (eq. 22); inf without centrifugal field."""
    centrifugal = damper.me * blade.Omega**2 * blade.x0_hub
    return damper.m * blade.g / centrifugal if centrifugal > 0 else math.inf


def track_arc(blade: BladeModal, damper: RollerDamper) -> float | None:
    """The half-angle (rad) of the largest arc of the track that fits in the blade's chord at x0.

    The roller's centre runs on the circle of radius Re, so at ±θ (θ ≤ π/2) the roller spans 2(Re sin θ + r)
    along the chord, and the whole circle 2R. π: the full circle fits (the roller may turn over); 0: not even
    the roller fits; None: the planform is unknown. The layout ``"equivalent"`` has no r; it counts as 0.
    """
    chord = blade.chord
    if chord is None:
        return None
    r = damper.r or 0.0
    if 2 * (damper.Re + r) <= chord:
        return math.pi
    if 2 * r >= chord:
        return 0.0
    return math.asin((chord / 2 - r) / damper.Re)


def _x0_subject(blade: BladeModal) -> str:
    hub = f" ({blade.x0_hub:g} m from the hub centre)" if blade.x0_origin == "root" else ""
    return f"blade.x0 = {blade.x0:g} m{hub}"


def _gravity_findings(blade: BladeModal, damper: RollerDamper) -> list[Finding]:
    if blade.Omega == 0:
        text = "the rotor stands still: no centrifugal field restores the roller and eq. (24) tunes nothing"
        return [Finding("blade.Omega", "blade.Omega = 0 rad/s", text, True)]
    kappa = gravity_share(blade, damper)
    if kappa <= GRAVITY_SHARE_WARN:
        return []
    ratio = damper.m / damper.me
    # κ > 0 here, so g > 0.
    there = f"there at Ω = {blade.Omega:.4g} rad/s (m g / (me Ω² x0) = {kappa:.3g}, eq. 22)"
    fields = f"Ω² x0 / g = {blade.Omega**2 * blade.x0_hub / blade.g:.3g}"
    if kappa >= GRAVITY_SHARE_MAX:
        text = (
            f"gravity outweighs the roller's centrifugal restoring field {there}: once a revolution the bottom of "
            f"the track is no stable position and gravity pulls the roller over the top, so the tuning of eq. (24) "
            f"cannot hold; {fields} must exceed m/me = {ratio:.3g}: move the roller outboard"
        )
        return [Finding("blade.x0", _x0_subject(blade), text, True)]
    text = (
        f"gravity is {kappa:.2f} of the roller's restoring field {there}: once a revolution it swings the roller by "
        f"±{math.asin(kappa):.2f} rad and its tuning between {math.sqrt(1 - kappa):.2f} and "
        f"{math.sqrt(1 + kappa):.2f} times ωd of eq. (24), beyond ±10 %; {fields}, ≥ 5 m/me = "
        f"{ratio / GRAVITY_SHARE_WARN:.3g} would keep it within"
    )
    return [Finding("blade.x0", _x0_subject(blade), text, False)]


def _mass_findings(blade: BladeModal, damper: RollerDamper | LinearTMD) -> list[Finding]:
    subject = f"damper.m = {damper.m:.4g} kg (m/m0 = {damper.m / blade.m0:.3g})"
    found = []
    if damper.m / blade.m0 > MASS_RATIO_WARN:
        text = (
            f"more than {MASS_RATIO_WARN:g} of the blade's modal mass m0 = {blade.m0:.4g} kg, beyond the paper's "
            f"designs (m/m0 = 0.01–0.05, Figs. 7 and 9), where the model's unchanged mode shape and k0 hold"
        )
        found.append(Finding("damper.m", subject, text, False))
    return _blade_mass_findings(blade, damper, subject) + found


def _blade_mass_findings(blade: BladeModal, damper: RollerDamper | LinearTMD, subject: str) -> list[Finding]:
    if blade.blade_mass is None:
        return []
    share = damper.m / blade.blade_mass
    of_blade = f"{share:.1%} of the blade's mass ({blade.blade_mass:.4g} kg)"
    what = "the tuned mass" if isinstance(damper, LinearTMD) else "the roller"
    if share > MASS_FRACTION_MAX:
        text = f"{what} is {of_blade}, more than the {MASS_FRACTION_MAX:.0%} a blade can carry"
        return [Finding("damper.m", subject, text, True)]
    if share > MASS_FRACTION_WARN:
        text = (
            f"{what} is {of_blade}, over {MASS_FRACTION_WARN:.0%}: far heavier than the paper's rollers "
            f"(m/m0 = 0.01–0.05, 0.07–0.37 % of the NREL 5 MW blade)"
        )
        return [Finding("damper.m", subject, text, False)]
    return []


def _body_findings(blade: BladeModal, damper: RollerDamper) -> list[Finding]:
    """The roller itself: a density no material has, or a body that does not fit in the section at x0."""
    r, m = damper.r, damper.m
    if r is None:
        return []
    subject = f"damper.r = {r:.4g} m"
    where = f"the blade's section at x0 = {blade.x0_hub:g} m from the hub centre"
    found = []
    if damper.layout == "ball" and m > DENSITY_MAX * 4 / 3 * math.pi * r**3:
        r_min = (3 * m / (4 * math.pi * DENSITY_MAX)) ** (1 / 3)
        text = (
            f"a homogeneous ball of {m:.4g} kg this small would be {m / (4 / 3 * math.pi * r**3):.4g} kg/m³ dense, "
            f"more than tungsten ({DENSITY_MAX:g} kg/m³): r ≥ {r_min:.3g} m"
        )
        found.append(Finding("damper.r", subject, text, True))
    chord, thickness = blade.chord, blade.thickness
    if chord is None:
        return found
    if chord <= 2 * r:
        text = f"the roller is {2 * r:.4g} m across, as wide as or wider than the chord of {where} ({chord:.3g} m)"
        found.append(Finding("damper.r", subject, text, True))
    elif damper.layout == "ball" and 2 * r > thickness:
        text = f"the ball is {2 * r:.3g} m across, but {where} is at most {thickness:.3g} m thick (chord {chord:.3g} m)"
        found.append(Finding("damper.r", subject, text, True))
    elif damper.layout == "cylinder" and m / (DENSITY_MAX * math.pi * r**2) > thickness:
        # The cylinder's axis is normal to the plane of rotation, across the section's thickness.
        length = m / (DENSITY_MAX * math.pi * r**2)
        text = (
            f"a homogeneous cylinder of {m:.4g} kg and this radius is at least {length:.3g} m long (of tungsten, "
            f"{DENSITY_MAX:g} kg/m³), but {where} is at most {thickness:.3g} m thick"
        )
        found.append(Finding("damper.r", subject, text, True))
    if damper.R0 is not None and chord <= 2 * damper.R0:
        text = f"the flywheel is {2 * damper.R0:.4g} m across, wider than the chord of {where} ({chord:.3g} m)"
        found.append(Finding("damper.R0", f"damper.R0 = {damper.R0:.4g} m", text, True))
    return found


def _track_findings(blade: BladeModal, damper: RollerDamper) -> list[Finding]:
    """The track's arc that fits in the chord at x0 against the roller's swing (`track_arc`)."""
    arc = track_arc(blade, damper)
    kappa = gravity_share(blade, damper)
    if arc is None or arc == 0.0 or kappa >= GRAVITY_SHARE_MAX:
        return []  # no planform, or already refused: the roller does not fit, gravity turns it over
    field_, value = ("damper.R", damper.R) if damper.R is not None else ("damper.Re", damper.Re)
    subject = f"{field_} = {value:.4g} m"
    fits = f"the chord at x0 ({blade.chord:.3g} m) holds an arc of this track of only ±{arc:.2f} rad"
    if arc < math.asin(kappa):
        text = (
            f"{fits}, less than the ±{math.asin(kappa):.2f} rad that gravity alone swings the roller once a "
            f"revolution (eq. 22): the track does not fit in the blade"
        )
        return [Finding(field_, subject, text, True)]
    if arc < SWING_MIN:
        text = f"{fits}, less than the {SWING_MIN:g} rad an optimally tuned roller swings at least (Section 4.1)"
        return [Finding(field_, subject, text, False)]
    return []


def design_findings(blade: BladeModal, damper: RollerDamper | LinearTMD) -> list[Finding]:
    """What is physically implausible about a roller design, errors and warnings, each naming its field.

    Errors (cannot be built or cannot work): gravity outweighing the centrifugal field at x0
    (`GRAVITY_SHARE_MAX`), a roller heavier than `MASS_FRACTION_MAX` of the blade, a roller denser than
    tungsten, a roller or flywheel wider than the chord or a ball (a cylinder's length) thicker than the section
    at x0, a track of which no arc holds the swing gravity forces. Warnings (merely unusual): a gravity share
    above `GRAVITY_SHARE_WARN`, a mode shape at x0 under `MIN_MODE_AT_DAMPER`, m/m0 above `MASS_RATIO_WARN`, a
    roller heavier than `MASS_FRACTION_WARN` of the blade, a track arc shorter than `SWING_MIN`. The bounds on
    the blade's mass and size need its `blade_mass` and `planform` (the presets have both) and are skipped
    without them.

    A `LinearTMD` has no track and no body of given size: only the mode shape at x0 and the mass are checked.
    """
    found = []
    if abs(blade.a) < MIN_MODE_AT_DAMPER:
        text = (
            f"the mode shape there is Φ(x0) = {blade.a:.3g}, under {MIN_MODE_AT_DAMPER:.0%} of its tip value: "
            "a damper so near the hub hardly damps the blade"
        )
        found.append(Finding("blade.x0", _x0_subject(blade), text, False))
    if isinstance(damper, LinearTMD):
        return found + _mass_findings(blade, damper)
    found += _gravity_findings(blade, damper)
    found += _mass_findings(blade, damper)
    found += _body_findings(blade, damper)
    found += _track_findings(blade, damper)
    return found


def check_untuned(blade: BladeModal, damper: RollerDamper) -> None:
    """Refuse a roller on the errors that do not depend on its tuning: gravity, mass and body, not its track.

    For a check before the frequency the roller is tuned to is known (a turbine's coupled mode, which a
    linearisation gives): Re, and with it the track, follow that frequency; m, me, r and the section at x0 do not.
    No warnings: `check_design` gives them once the tuning is known.
    """
    for f in _gravity_findings(blade, damper) + _mass_findings(blade, damper) + _body_findings(blade, damper):
        if f.error:
            raise InputError(f.message)


def _warning_lines(findings: list[Finding]) -> dict[str, str]:
    """One line per field of the warnings among `findings`, their texts joined."""
    by_field: dict[str, list[Finding]] = defaultdict(list)
    for f in findings:
        if not f.error:
            by_field[f.field].append(f)
    return {k: f"{v[0].subject}: " + "; and ".join(f.text for f in v) for k, v in by_field.items()}


def check_design(blade: BladeModal, damper: RollerDamper | LinearTMD, *, stacklevel: int = 2) -> None:
    """Refuse a design that cannot be built or cannot work; warn, one line per field, about an unusual one.

    The checks of `design_findings`, before any computation (`simulate` makes them unless told they are made).

    Raises
    ------
    InputError
        The first error of `design_findings`.
    """
    findings = design_findings(blade, damper)
    for f in findings:
        if f.error:
            raise InputError(f.message)
    for line in _warning_lines(findings).values():
        warnings.warn(line, RuntimeWarning, stacklevel=stacklevel)


def check_designs(designs: Iterable[tuple[str, BladeModal, RollerDamper]]) -> None:
    """`check_design` over many designs (a sweep's grid): the first error, one warning per field for them all.

    Parameters
    ----------
    designs : iterable of (label, blade, damper)
        The designs, each with a label that says which it is (``m/m0 = 0.02, x0 = 45 m, …``).

    Raises
    ------
    InputError
        The first error of any design, with its label.
    """
    first: dict[str, tuple[str, str]] = {}
    count: dict[str, int] = defaultdict(int)
    n = 0
    for label, blade, damper in designs:
        n += 1
        findings = design_findings(blade, damper)
        for f in findings:
            if f.error:
                raise InputError(f"case {label}: {f.message}")
        for key, line in _warning_lines(findings).items():
            first.setdefault(key, (label, line))
            count[key] += 1
    for key, (label, line) in first.items():
        more = f"; so do {count[key] - 1} more of the {n} designs" if count[key] > 1 else f", 1 of the {n} designs"
        warnings.warn(f"{line} (case {label}{more})", RuntimeWarning, stacklevel=2)
