"""The roller that realises a tuning in the blade's section (rollersim.blade.buildability), worked by hand."""

import math

import pytest

from rollersim.blade import buildability as bb
from rollersim.blade.buildability import realise
from rollersim.core.validation import InputError


def test_a_steel_ball_in_a_three_metre_section_against_the_hand_worked_numbers():
    # 30 kg of steel (7850 kg/m³) as a ball: r = (3 * 30 / (4 π 7850))^(1/3) = (9.1235e-4)^(1/3) = 0.096989 m.
    # Re = 1.5 m: R = Re + r = 1.596989 m; eq. (8) with J = 2/5 m r²: me = m (1 + 0.4 (R/Re)²)
    # = 30 (1 + 0.4 * 1.133501) = 43.602 kg. In a 3 m chord the track's arc holds ±θ while 2 (Re sin θ + r) ≤ 3:
    # sin θ = (1.5 − 0.096989) / 1.5 = 0.935341, θ = 1.20922 rad. The ball (0.194 m across) fits 0.5 m thickness.
    b = realise("ball", 30.0, 1.5, chord=3.0, thickness=0.5)
    assert b.r == pytest.approx(0.096989, rel=1e-5)  # hand values to 5-6 digits
    assert pytest.approx(1.596989, rel=1e-6) == b.R
    assert b.me == pytest.approx(43.602, rel=1e-4)
    assert b.arc_fits == pytest.approx(1.20922, rel=1e-5)
    assert b.buildable
    # The same roller as a damper: eq. (8) from its geometry gives back Re and me.
    d = b.damper(0.03)
    assert d.Re == pytest.approx(1.5, rel=1e-12)
    assert d.me == pytest.approx(b.me, rel=1e-12)


def test_what_does_not_fit_is_listed():
    # A section 0.15 m thick cannot hold the 0.194 m ball; a 0.15 m chord not even the roller (arc 0).
    thin = realise("ball", 30.0, 1.5, chord=3.0, thickness=0.15)
    assert not thin.buildable
    assert "thicker than the section" in thin.problems[0]
    narrow = realise("ball", 30.0, 1.5, chord=0.15, thickness=0.15)
    assert narrow.arc_fits == 0.0
    assert any("wide as the chord" in p for p in narrow.problems)
    # A short track (Re + r ≤ c/2) fits whole: the roller may turn over without leaving the blade.
    assert realise("ball", 30.0, 1.0, chord=3.0, thickness=0.5).arc_fits == math.pi


def test_a_cylinder_fills_nine_tenths_of_the_thickness():
    # L = 0.9 * 0.5 = 0.45 m, r = sqrt(30 / (7850 π 0.45)) = 0.051993 m; J = 1/2 m r²:
    # me = 30 (1 + 0.5 ((1.5 + 0.051993)/1.5)²) = 30 (1 + 0.5 * 1.070526) = 46.058 kg.
    c = realise("cylinder", 30.0, 1.5, chord=3.0, thickness=0.5)
    assert c.length == pytest.approx(0.45)
    assert c.r == pytest.approx(0.051993, rel=1e-5)
    assert c.me == pytest.approx(46.058, rel=1e-4)


def test_a_tmd_needs_its_stroke_both_ways_and_its_mass_along_the_chord():
    # 7.85 kg of steel (7850 kg/m³) is a 0.1-m cube; ±0.5 m of stroke: 1.1 m of chord, by hand.
    assert bb.tmd_travel(7.85, 0.5) == pytest.approx(1.1, rel=1e-12)
    with pytest.raises(InputError, match="stroke"):
        bb.tmd_travel(7.85, -0.1)
