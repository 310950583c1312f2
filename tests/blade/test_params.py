"""rollersim.blade.params: eq. (8), eq. (24) tuning, the presets, and every input check."""

from __future__ import annotations

import dataclasses
import math
import re

import pytest

from rollersim.blade import params
from rollersim.blade.params import (
    OMEGA_RATED,
    PARAMETER_RULES,
    STEEL_DENSITY,
    BladeModal,
    RollerDamper,
    check_pair,
    check_parameters,
    parameter_values,
)
from rollersim.core.validation import InputError

NAN = math.nan


def _message(fn, *args, **kwargs) -> str:
    with pytest.raises(InputError) as info:
        fn(*args, **kwargs)
    return str(info.value)


def _names_field_and_range(msg: str, field: str, rng: str | None) -> None:
    assert field in msg, f"{field!r} not named in: {msg}"
    if rng is not None:
        assert rng in msg, f"range {rng!r} not stated in: {msg}"


def _range_of(msg: str) -> str:
    """The '(lo, hi]'-style interval of a check_range message, unit included."""
    m = re.search(r"allowed range ([\[(].*)$", msg)
    assert m, msg
    return m.group(1)


@pytest.fixture(scope="module")
def blade() -> BladeModal:
    return params.paper()


@pytest.fixture(scope="module")
def damper(blade) -> RollerDamper:
    return RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031)


@pytest.fixture(scope="module")
def nrel():
    # The FE modal analysis takes ~1 s per call: compute the two needed presets once.
    return {"hub45": params.nrel5mw(x0=45.0), "root43.5": params.nrel5mw(x0=43.5, x0_origin="root")}


# --- eq. (8) -----------------------------------------------------------------------------------------
# m = 10 kg, r = 0.1 m, R = 1 m: Re = 0.9 m, r²Re² = 0.0081 m⁴, R² = 1 m², me = m + J R²/(r² Re²).


@pytest.mark.parametrize(
    ("layout", "kw", "J", "me"),
    [
        ("ball", {}, 0.04, 14.938271604938272),  # J = 2/5 · 10 · 0.01
        ("cylinder", {}, 0.05, 16.172839506172840),  # J = 1/2 · 10 · 0.01
        # 2αm r² + (1 − 2α) m R0² = 0.05 + 0.45 with α = 0.25, R0 = 0.3 m
        ("flywheel", {"alpha": 0.25, "R0": 0.3}, 0.5, 71.728395061728395),
        ("flywheel", {"alpha": 0.5, "R0": 0.3}, 0.1, 22.345679012345679),  # two rail wheels only
        ("flywheel", {"alpha": 0.0, "R0": 0.3}, 0.9, 121.11111111111111),  # flywheel only
    ],
)
def test_eq8_equivalent_mass_and_length(layout, kw, J, me):
    d = RollerDamper.from_layout(layout, 10.0, 0.1, 1.0, 0.03, **kw)
    assert d.Re == pytest.approx(0.9, rel=1e-15)
    assert d.me == pytest.approx(10.0 + J / 0.0081, rel=1e-14)
    assert d.me == pytest.approx(me, rel=1e-14)
    assert (d.m, d.mu, d.layout, d.r, d.R) == (10.0, 0.03, layout, 0.1, 1.0)


def test_from_tuning_default_steel_ball(blade):
    d = RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031)
    assert d.m == pytest.approx(26.0, rel=1e-15)  # 0.02 · 1300 kg
    # A solid steel ball of 26 kg: r = (3m / (4π ρ))^(1/3) = (78 / 98646.0)^(1/3) = 0.09247 m.
    assert d.r == pytest.approx(0.092471, abs=1e-6)
    assert 4 / 3 * math.pi * d.r**3 * STEEL_DENSITY == pytest.approx(d.m, rel=1e-12)
    assert d.layout == "ball"
    assert d.Re + d.r == pytest.approx(d.R, rel=1e-15)
    assert d.me == pytest.approx(d.m * (1 + 0.4 * (d.R / d.Re) ** 2), rel=1e-14)  # eq. (8), ball
    assert d.omega_d(blade) == pytest.approx(0.952 * blade.omega0, rel=1e-12)  # eq. (24) inverted
    assert d.notes == {"mass_ratio": 0.02, "freq_ratio": 0.952, "omega_d": pytest.approx(6.35886, abs=1e-5)}
    # A given radius is used as is.
    assert RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031, r=0.05).r == 0.05


# --- presets -----------------------------------------------------------------------------------------


def test_paper_preset_is_table1(blade):
    assert (blade.m0, blade.k0, blade.zeta0, blade.L, blade.g) == (1.3e3, 5.8e4, 0.005, 63.0, 9.81)
    assert blade.Omega == OMEGA_RATED == pytest.approx(1.26711, abs=5e-6)  # 12.1 rpm
    assert blade.omega0 == pytest.approx(math.sqrt(5.8e4 / 1.3e3), rel=1e-15)
    assert abs(blade.omega0 - 6.67) < 0.01  # Table 1 prints 6.67 (√(k0/m0) = 6.6795)
    assert blade.c0 == pytest.approx(2 * 0.005 * 1.3e3 * blade.omega0, rel=1e-15)
    assert (blade.x0, blade.x0_origin, blade.x0_hub, blade.hub_radius) == (45.0, "hub", 45.0, 1.5)
    # a = Φ(45 m), b = Φ′(45 m) of the NREL 5 MW edgewise mode: printed to 3 significant figures.
    assert blade.a == pytest.approx(0.516, abs=5e-4)
    assert blade.b == pytest.approx(0.0242, abs=5e-5)
    assert blade.name == "paper"


def test_paper_preset_root_origin_shifts_by_hub_radius(blade):
    root = params.paper(x0=43.5, x0_origin="root")
    assert root.x0_hub == 45.0
    assert (root.a, root.b) == (blade.a, blade.b)
    assert params.paper(x0=45.0, x0_origin="root").x0_hub == 46.5


def test_nrel5mw_preset(nrel):
    b = nrel["hub45"]
    # Public NREL 5 MW data at 12.1 rpm (equations-2dof.md): m0 ≈ 1.42e3 kg, k0 ≈ 7.0e4 N/m, ω0 ≈ 7.015
    # rad/s, each to its printed digits (half a unit of the last digit).
    assert abs(b.m0 - 1.42e3) <= 5.0
    assert abs(b.k0 - 7.0e4) <= 500.0
    assert abs(b.omega0 - 7.015) <= 5e-4
    # In the rotating frame √(ω0² − Ω²) is the published first edgewise frequency, 1.09–1.10 Hz.
    assert 1.09 <= math.sqrt(b.omega0**2 - b.Omega**2) / (2 * math.pi) <= 1.10
    assert b.omega0 == pytest.approx(math.sqrt(b.k0 / b.m0), rel=1e-15)
    assert b.Omega == OMEGA_RATED
    assert (b.L, b.hub_radius, b.x0_hub, b.g, b.name) == (63.0, 1.5, 45.0, 9.81, "nrel5mw")
    assert abs(b.a - 0.516) <= 5e-4
    assert abs(b.b - 0.0242) <= 5e-5
    assert 0 < b.zeta0 < 0.01
    root = nrel["root43.5"]
    assert root.x0_hub == 45.0  # 43.5 m from the root = 45 m from the hub centre
    assert root.a == pytest.approx(b.a, rel=1e-12)
    assert root.b == pytest.approx(b.b, rel=1e-12)
    assert (root.m0, root.k0) == (b.m0, b.k0)


def test_preset_by_name():
    assert params.preset("paper").name == "paper"
    _names_field_and_range(_message(params.preset, "nrel"), "preset", "paper, nrel5mw")


# --- BladeModal checks -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("change", "field", "rng"),
    [
        ({"m0": 0.0}, "blade.m0", "(0, inf] kg"),
        ({"m0": -1.0}, "blade.m0", "(0, inf] kg"),
        ({"k0": 0.0}, "blade.k0", "(2087.23, inf] N/m"),  # the lower bound is m0 Ω² (eq. 21)
        ({"k0": -5.0}, "blade.k0", "(2087.23, inf] N/m"),
        ({"zeta0": -0.1}, "blade.zeta0", "[0, 1)"),
        ({"zeta0": 1.0}, "blade.zeta0", "[0, 1)"),
        ({"L": 0.0}, "blade.L", "(0, inf] m"),
        ({"Omega": -1.0}, "blade.Omega", "[0, inf] rad/s"),
        ({"g": -9.81}, "blade.g", "[0, inf] m/s^2"),
        ({"a": 11.0}, "blade.a", "[-10, 10]"),
        ({"b": 0.2}, "blade.b", "[-0.15873, 0.15873] 1/m"),  # ±10/L
        ({"m2": -1.0}, "blade.m2", "[0, inf]"),
        ({"hub_radius": 63.0}, "blade.hub_radius", "[0, 63) m"),
        # x0 outside the blade, from the hub centre: [hub radius, L].
        ({"x0": 70.0}, "blade.x0", "[1.5, 63] m"),
        ({"x0": 1.0}, "blade.x0", "[1.5, 63] m"),
        ({"x0": 62.0, "x0_origin": "root"}, "blade.x0", "[1.5, 63] m"),  # 63.5 m from the hub
        ({"x0_origin": "tip"}, "blade.x0_origin", "'hub', 'root'"),
        ({"x0_origin": "Hub"}, "blade.x0_origin", "'hub', 'root'"),
    ],
)
def test_blade_rejects_out_of_range(blade, change, field, rng):
    _names_field_and_range(_message(dataclasses.replace, blade, **change), field, rng)


def test_blade_rejects_k0_without_rotating_stiffness(blade):
    # k0 − m0 Ω² ≤ 0: no restoring stiffness in the rotating frame (m0 Ω² = 2087.2 N/m).
    bound = blade.m0 * blade.Omega**2
    for k0 in (bound, 0.99 * bound, 2000.0):
        msg = _message(dataclasses.replace, blade, k0=k0)
        _names_field_and_range(msg, "blade.k0", f"({bound:g}, inf] N/m")
    assert dataclasses.replace(blade, k0=1.001 * bound).k0 == 1.001 * bound


@pytest.mark.parametrize("field", ["m0", "k0", "zeta0", "L", "Omega", "g", "x0", "a", "b", "m1", "m2", "hub_radius"])
def test_blade_rejects_nan_in_every_field(blade, field):
    msg = _message(dataclasses.replace, blade, **{field: NAN})
    _names_field_and_range(msg, f"blade.{field}", "finite")
    msg = _message(dataclasses.replace, blade, **{field: math.inf})
    assert f"blade.{field}" in msg, msg


def test_preset_x0_near_hub_names_x0():
    _names_field_and_range(_message(params.paper, x0=1.0), "blade.x0", "[1.5, 63] m")


# The range is stated in the user's own coordinate: from the blade root the blade spans [0, 61.5] m.
@pytest.mark.parametrize(
    ("kw", "allowed"),
    [({"x0": 70.0}, "[1.5, 63] m"), ({"x0": 62.0, "x0_origin": "root"}, "[0, 61.5] m"), ({"x0": -1.0}, "[1.5, 63] m")],
)
def test_preset_x0_beyond_tip_names_x0(kw, allowed):
    _names_field_and_range(_message(params.paper, **kw), "x0", allowed)


# --- RollerDamper checks -----------------------------------------------------------------------------

GOOD_DAMPER = {"m": 26.0, "me": 37.5, "Re": 1.8, "mu": 0.031}


@pytest.mark.parametrize(
    ("change", "field", "rng"),
    [
        ({"m": 0.0}, "damper.m", "(0, inf] kg"),
        ({"m": -1.0}, "damper.m", "(0, inf] kg"),
        ({"me": 25.0}, "damper.me", "[26, inf] kg"),  # me < m
        ({"Re": 0.0}, "damper.Re", "(0, inf] m"),
        ({"Re": -0.5}, "damper.Re", "(0, inf] m"),
        ({"mu": -0.01}, "damper.mu", "[0, 1]"),
        ({"mu": 1.5}, "damper.mu", "[0, 1]"),
        ({"layout": "sphere"}, "damper.layout", "ball, cylinder, flywheel, equivalent"),
    ],
)
def test_damper_rejects_out_of_range(change, field, rng):
    _names_field_and_range(_message(RollerDamper, **{**GOOD_DAMPER, **change}), field, rng)


def test_damper_me_equal_m_is_allowed():
    assert RollerDamper(**{**GOOD_DAMPER, "me": 26.0}).me == 26.0  # a point mass, J = 0


@pytest.mark.parametrize("field", ["m", "me", "Re", "mu"])
def test_damper_rejects_nan_in_every_field(field):
    msg = _message(RollerDamper, **{**GOOD_DAMPER, field: NAN})
    _names_field_and_range(msg, f"damper.{field}", "finite")


@pytest.mark.parametrize(
    ("args", "kw", "field", "rng"),
    [
        (("ball", 0.0, 0.1, 1.0, 0.03), {}, "damper.m", "(0, inf] kg"),
        (("ball", 10.0, 0.0, 1.0, 0.03), {}, "damper.r", "(0, inf] m"),
        (("ball", 10.0, 0.1, 0.1, 0.03), {}, "damper.R", "(0.1, inf] m"),  # R = r: Re = 0
        (("ball", 10.0, 0.1, 0.05, 0.03), {}, "damper.R", "(0.1, inf] m"),
        (("ball", 10.0, 0.1, 1.0, -0.03), {}, "damper.mu", "[0, 1]"),
        (("ball", NAN, 0.1, 1.0, 0.03), {}, "damper.m", None),
        (("ball", 10.0, NAN, 1.0, 0.03), {}, "damper.r", None),
        (("ball", 10.0, 0.1, NAN, 0.03), {}, "damper.R", None),
        (("ball", 10.0, 0.1, 1.0, NAN), {}, "damper.mu", None),
        (("disc", 10.0, 0.1, 1.0, 0.03), {}, "damper.layout", "ball, cylinder, flywheel"),
        (("equivalent", 10.0, 0.1, 1.0, 0.03), {}, "damper.layout", "ball, cylinder, flywheel"),
        (("flywheel", 10.0, 0.1, 1.0, 0.03), {}, "alpha", "[0, 0.5]"),
        (("flywheel", 10.0, 0.1, 1.0, 0.03), {"alpha": 0.6, "R0": 0.3}, "damper.alpha", "[0, 0.5]"),
        (("flywheel", 10.0, 0.1, 1.0, 0.03), {"alpha": 0.2, "R0": 0.0}, "damper.R0", "(0, inf] m"),
        (("flywheel", 10.0, 0.1, 1.0, 0.03), {"alpha": NAN, "R0": 0.3}, "damper.alpha", None),
    ],
)
def test_from_layout_rejects_bad_geometry(args, kw, field, rng):
    _names_field_and_range(_message(RollerDamper.from_layout, *args, **kw), field, rng)


@pytest.mark.parametrize(
    ("args", "kw", "field", "rng"),
    [
        ((0.0, 0.952, 0.031), {}, "damper.mass_ratio", "(0, 1]"),
        ((-0.02, 0.952, 0.031), {}, "damper.mass_ratio", "(0, 1]"),
        ((1.5, 0.952, 0.031), {}, "damper.mass_ratio", "(0, 1]"),
        ((0.02, 0.0, 0.031), {}, "damper.freq_ratio", "(0, inf]"),
        ((0.02, 0.952, -0.031), {}, "damper.mu", "[0, 1]"),
        ((NAN, 0.952, 0.031), {}, "damper.mass_ratio", None),
        ((0.02, NAN, 0.031), {}, "damper.freq_ratio", None),
        ((0.02, 0.952, NAN), {}, "damper.mu", None),
        ((0.02, 0.952, 0.031), {"layout": "cylinder"}, "damper.r", "required"),
        ((0.02, 0.952, 0.031), {"r": -0.1}, "damper.r", "(0, inf] m"),
    ],
)
def test_from_tuning_rejects_bad_inputs(blade, args, kw, field, rng):
    _names_field_and_range(_message(RollerDamper.from_tuning, blade, *args, **kw), field, rng)


def test_from_tuning_rejects_re_beyond_x0(blade):
    # Re = x0 Ω²/ωd² < x0 needs ωd > Ω, i.e. ωd/ω0 > Ω/ω0 = 0.1897.
    limit = blade.Omega / blade.omega0
    for ratio in (0.1, 0.999 * limit):
        msg = _message(RollerDamper.from_tuning, blade, 0.02, ratio, 0.031)
        _names_field_and_range(msg, "damper.Re", "must be < x0 = 45 m")
        _names_field_and_range(msg, "freq_ratio", f"{limit:g}")
    assert RollerDamper.from_tuning(blade, 0.02, 1.01 * limit, 0.031).Re < blade.x0_hub


# --- pair checks and the parameter vector ------------------------------------------------------------


@pytest.mark.parametrize("Re", [45.0, 50.0])
def test_re_not_below_x0_rejected_by_check_pair_and_parameter_values(blade, Re):
    d = RollerDamper(m=26.0, me=37.5, Re=Re, mu=0.031)  # valid alone
    for fn in (lambda: check_pair(blade, d), lambda: parameter_values(blade, d, 1e-3)):
        _names_field_and_range(_message(fn), "damper.Re", "(0, x0 = 45) m")


def test_parameter_values_of_valid_inputs(blade, damper):
    values = parameter_values(blade, damper, 1e-3)
    assert values == {
        "m0": 1.3e3,
        "k0": 5.8e4,
        "c0": blade.c0,
        "a": blade.a,
        "b": blade.b,
        "x0": 45.0,
        "Omega": blade.Omega,
        "g": 9.81,
        "eps": 1e-3,
        "me": damper.me,
        "m": damper.m,
        "Re": damper.Re,
        "mu": 0.031,
    }
    check_parameters(values)
    tmd = params.LinearTMD.from_den_hartog(blade, 0.02)
    tmd_values = parameter_values(blade, tmd, None)
    assert tmd_values == {k: values[k] for k in ("m0", "k0", "c0", "a", "b", "x0", "Omega", "g")} | {
        "m": tmd.m,
        "kt": tmd.k,
        "ct": tmd.c,
    }
    # One table of rules for both dampers' models.
    assert set(values) | set(tmd_values) == set(PARAMETER_RULES)
    assert "me" not in parameter_values(blade, None, 1e-3)  # the blade model has no damper parameters
    # x0 of the model is measured from the hub centre whatever the origin the user chose.
    assert parameter_values(params.paper(x0=43.5, x0_origin="root"), damper, 1e-3)["x0"] == 45.0


@pytest.mark.parametrize("eps", [0.0, -1e-3, NAN])
def test_parameter_values_rejects_bad_eps(blade, damper, eps):
    _names_field_and_range(_message(parameter_values, blade, damper, eps), "p.eps", None)


# Each case: a parameter, a value out of its range, and the dataclass construction that must reject it
# too (the dataclass message gives the same interval, or None where the dataclass states it otherwise).
AGREE = [
    ("m0", 0.0, lambda b, d: dataclasses.replace(b, m0=0.0), True),
    ("m0", -3.0, lambda b, d: dataclasses.replace(b, m0=-3.0), True),
    ("k0", 0.0, lambda b, d: dataclasses.replace(b, k0=0.0), True),
    ("c0", -1.0, lambda b, d: dataclasses.replace(b, zeta0=-1.0 / (2 * b.m0 * b.omega0)), False),
    ("m", 0.0, lambda b, d: dataclasses.replace(d, m=0.0), True),
    ("me", 20.0, lambda b, d: dataclasses.replace(d, me=20.0), True),
    ("Re", 0.0, lambda b, d: dataclasses.replace(d, Re=0.0), False),
    ("Re", 45.0, lambda b, d: check_pair(b, dataclasses.replace(d, Re=45.0)), True),
    ("Re", 60.0, lambda b, d: check_pair(b, dataclasses.replace(d, Re=60.0)), True),
    ("a", -10.5, lambda b, d: dataclasses.replace(b, a=-10.5), True),
    ("mu", -0.01, lambda b, d: dataclasses.replace(d, mu=-0.01), True),
    ("mu", 1.01, lambda b, d: dataclasses.replace(d, mu=1.01), True),
    ("Omega", -1.0, lambda b, d: dataclasses.replace(b, Omega=-1.0), True),
    ("g", -1.0, lambda b, d: dataclasses.replace(b, g=-1.0), True),
    ("x0", 0.0, lambda b, d: dataclasses.replace(b, x0=0.0), False),
    *((name, NAN, None, False) for name in PARAMETER_RULES),
]


@pytest.mark.parametrize("case", AGREE, ids=[f"{c[0]}={c[1]}" for c in AGREE])
def test_check_parameters_agrees_with_dataclass_checks(blade, damper, case):
    name, bad, construct, same_range = case
    values = {**parameter_values(blade, damper, 1e-3), name: bad}
    msg = _message(check_parameters, values)
    assert f"p.{name}" in msg, msg
    if math.isnan(bad):
        assert "finite" in msg, msg
        return
    dataclass_msg = _message(construct, blade, damper)
    if same_range:
        assert _range_of(msg).replace("x0 = ", "") == _range_of(dataclass_msg).replace("x0 = ", ""), (
            msg,
            dataclass_msg,
        )


@pytest.mark.parametrize(
    ("blade_kw", "damper_args"),
    [
        ({}, (0.01, 0.975, 0.0312)),
        ({"x0": 30.0}, (0.04, 0.938, 0.0)),
        ({"x0": 60.0}, (1.0, 3.0, 1.0)),
        ({"x0": 40.0, "x0_origin": "root"}, (0.02, 0.5, 0.1)),
    ],
)
def test_valid_dataclasses_pass_check_parameters(blade_kw, damper_args):
    b = params.paper(**blade_kw)
    d = RollerDamper.from_tuning(b, *damper_args)
    check_parameters(parameter_values(b, d, 1e-3))  # must not raise
    check_parameters(parameter_values(b, None, 1e-3))


def test_check_parameters_refuses_k0_without_rotating_stiffness(blade, damper):
    values = {**parameter_values(blade, damper, 1e-3), "k0": 0.5 * blade.m0 * blade.Omega**2}
    with pytest.raises(InputError, match="k0"):
        check_parameters(values)
