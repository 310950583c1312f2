"""Physically implausible designs: refused when they cannot be built or cannot work, one warning when unusual.

The cases of issue 15, point 4, through the command line (exit code, the one line, nothing computed or written)
and through the API; the rotation count against a count by hand; the paper's own study ranges still allowed.
"""

from __future__ import annotations

import dataclasses
import math
import re
import warnings

import numpy as np
import pytest
import xarray as xr

import rollersim
from rollersim.blade import params
from rollersim.blade.analysis import roller_rotations
from rollersim.blade.params import Planform, RollerDamper
from rollersim.blade.plausibility import (
    GRAVITY_SHARE_WARN,
    MASS_RATIO_WARN,
    check_design,
    check_designs,
    design_findings,
    gravity_share,
    track_arc,
)
from rollersim.cli import app as cli
from rollersim.core.validation import InputError
from rollersim.optimize.problem import Problem
from rollersim.optimize.sweep import Grid, paper_grid, sweep
from rollersim.studies import position
from rollersim.studies.common import Context, Size


def _cli(capsys, *argv: str) -> tuple[int, str, str]:
    rc = cli.main(["simulate", *argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _no_load(*args, **kwargs):
    raise AssertionError("the load was generated although the design is refused")


@pytest.fixture
def no_turbine_load(monkeypatch):
    """The turbine load (minutes of work when not cached) must not be generated for a refused design."""
    import rollersim.turbine.loads as turbine_loads  # noqa: PLC0415  (patched where the CLI imports it from)
    from rollersim.turbine import reduced  # noqa: PLC0415

    monkeypatch.setattr(turbine_loads, "turbine_load", _no_load)
    monkeypatch.setattr(turbine_loads, "cached_loads", _no_load)
    monkeypatch.setattr(reduced, "turbine_reduced", _no_load)


def _tuned(blade, mass_ratio=0.02, freq_ratio=0.952, **kw) -> RollerDamper:
    return RollerDamper.from_tuning(blade, mass_ratio, freq_ratio, 0.031, **kw)


def _findings(blade, damper) -> list[tuple[str, bool]]:
    return [(f.field, f.error) for f in design_findings(blade, damper)]


# --- the measured cases, through the CLI ---------------------------------------------------------------------

REFUSED = [
    # --x0 1.5 (the blade root): gravity outweighs the centrifugal field, m g / (me Ω² x0) = 1.13.
    (["--x0", "1.5"], "blade.x0 = 1.5 m: gravity outweighs the roller's centrifugal restoring field"),
    # --r 100: a ball 200 m across in a section 2.98 m long.
    (["--r", "100"], "damper.r = 100 m: the roller is 200 m across"),
    (["--layout", "cylinder", "--r", "5"], "damper.r = 5 m: the roller is 10 m across"),
    # m/m0 = 0.5: a 650-kg steel ball is 0.541 m across, the NACA 64-618 section at 45 m 0.537 m thick.
    (["--mass-ratio", "0.5"], "damper.r = 0.2704 m: the ball is 0.541 m across, but the blade's section"),
]


@pytest.mark.parametrize(("argv", "message"), REFUSED, ids=[" ".join(a) for a, _ in REFUSED])
def test_a_design_that_cannot_be_built_exits_2_with_one_line_before_any_work(
    argv, message, capsys, tmp_path, no_turbine_load
):
    out = tmp_path / "out"
    # The paper's blade (Table 1, m0 = 1300 kg), whose figures the messages hold, on turbine loads.
    rc, stdout, err = _cli(capsys, *argv, "--reduced-model", "paper", "--out", str(out))
    assert rc == 2
    assert err.splitlines() == [err.strip()], err  # one line
    assert err.startswith(f"rollersim: error: {message}"), err
    assert stdout == ""
    assert not out.exists()


def test_x0_5_runs_with_one_warning_line_naming_x0(capsys, tmp_path):
    rc, stdout, err = _cli(capsys, "--x0", "5", "--load", "synthetic", "--tmax", "20", "--out", str(tmp_path / "o"))
    assert rc == 0, err
    lines = [ln for ln in err.splitlines() if ln.startswith("rollersim: warning:")]
    assert len(lines) == 1, err
    # Both findings about x0 in the one line: the mode shape there and gravity's share (κ = 0.657).
    assert lines[0].startswith("rollersim: warning: blade.x0 = 5 m: the mode shape there is Φ(x0) = 0.00161")
    assert "gravity is 0.66 of the roller's restoring field" in lines[0]
    assert "roller rotations: " in stdout


def test_the_default_design_runs_without_any_warning(capsys, tmp_path):
    rc, stdout, err = _cli(capsys, "--load", "synthetic", "--tmax", "60", "--out", str(tmp_path / "o"))
    assert rc == 0, err
    assert "warning" not in err
    assert "roller rotations: 0 " in stdout


@pytest.mark.parametrize("preset", ["paper", "nrel5mw"])
def test_the_papers_design_has_no_finding(preset):
    blade = params.preset(preset)
    damper = _tuned(blade)
    assert design_findings(blade, damper) == []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_design(blade, damper)


# --- gravity against the centrifugal field -------------------------------------------------------------------


def test_gravity_share_is_eq_22s_ratio_of_the_two_restoring_terms():
    blade = rollersim.paper()
    damper = _tuned(blade)
    # eq. (22): me Ω² x0 sin(bq + θ) restores, m g sin(Ωt + bq + θ) disturbs.
    assert gravity_share(blade, damper) == pytest.approx(
        damper.m * blade.g / (damper.me * blade.Omega**2 * blade.x0_hub), rel=1e-15
    )
    assert gravity_share(dataclasses.replace(blade, g=0.0), damper) == 0.0


@pytest.mark.parametrize("x0", [20.0, 45.0])
@pytest.mark.filterwarnings("ignore:blade.x0 = 20 m. gravity is 0.20:RuntimeWarning")  # κ = 0.204, as it should
def test_gravity_alone_swings_the_roller_by_asin_kappa(x0):
    # The derivation behind the bounds: with no load the roller follows the equilibrium sin θ = κ sin(Ωt + θ),
    # at most asin κ. Over the last 100 s of 300 s (the start-up transient decayed) the swing matches within
    # 15 %: the quasi-static equilibrium leaves out the forced response's 1/(1 − Ω²/ωd²) = 1.04, the blade's
    # rotation bq and friction's sticking; measured 2 % (x0 = 20 m) and 5 % (45 m).
    blade = rollersim.paper(x0=x0)
    damper = _tuned(blade)
    kappa = gravity_share(blade, damper)
    run = rollersim.simulate(blade, damper, np.zeros(30_001), dt=0.01)
    swing = float(np.max(np.abs(run.theta[-10_000:])))
    assert swing == pytest.approx(math.asin(kappa), rel=0.15)
    assert run.rotations == 0


def test_a_refused_gravity_share_really_turns_the_roller_over_without_any_load():
    # κ = 1.13 at the blade root: bypassing the check, the roller goes over the top although nothing but
    # gravity drives it (49 passages in 300 s measured); the tuned oscillation about θ = 0 does not exist.
    blade = rollersim.paper(x0=1.5)
    damper = _tuned(blade)
    assert gravity_share(blade, damper) > 1
    run = rollersim.simulate(blade, damper, np.zeros(30_001), dt=0.01, design_checked=True)
    assert run.rotations >= 10


def test_the_gravity_warning_starts_where_kappa_passes_its_bound():
    # Tuned by eq. (24), κ falls through GRAVITY_SHARE_WARN between x0 = 20 and 21 m (20.4 m, paper preset).
    inboard, outboard = rollersim.paper(x0=20.0), rollersim.paper(x0=21.0)
    assert gravity_share(inboard, _tuned(inboard)) > GRAVITY_SHARE_WARN > gravity_share(outboard, _tuned(outboard))
    assert _findings(inboard, _tuned(inboard)) == [("blade.x0", False)]
    assert _findings(outboard, _tuned(outboard)) == []


def test_root_origin_is_named_with_its_hub_radius():
    blade = rollersim.paper(x0=1.5, x0_origin="root")  # 3 m from the hub centre: κ = 0.90, a warning
    with pytest.warns(RuntimeWarning) as caught:
        check_design(blade, _tuned(blade))
    (w,) = caught
    assert str(w.message).startswith("blade.x0 = 1.5 m (3 m from the hub centre): the mode shape there")
    assert "; and gravity is 0.90" in str(w.message)


def test_a_standing_rotor_is_refused_naming_omega():
    damper = RollerDamper(m=26.0, me=37.5, Re=1.8, mu=0.03)
    blade = dataclasses.replace(rollersim.paper(), Omega=0.0, k0=5.8e4)
    with pytest.raises(InputError, match=r"^blade\.Omega = 0 rad/s: the rotor stands still"):
        check_design(blade, damper)


# --- the roller's mass and size ------------------------------------------------------------------------------


def test_mass_warns_above_one_percent_of_the_blade_and_is_refused_above_ten():
    blade = rollersim.paper()
    assert blade.blade_mass == pytest.approx(17_609, abs=1)  # ∫μ dx3 of the NREL 5 MW data
    heavy = _tuned(blade, mass_ratio=0.2)  # 260 kg, 1.5 % of the blade: fits (0.40 m ball in 0.54 m)
    assert _findings(blade, heavy) == [("damper.m", False)] * 2  # of the blade's mass, and of m0: one line
    with pytest.warns(RuntimeWarning, match=r"^damper\.m = 260 kg \(m/m0 = 0\.2\): the roller is 1\.5% of the blade"):
        check_design(blade, heavy)
    too_heavy = RollerDamper.from_layout("ball", 2000.0, 0.3, 2.1, 0.03)  # 11 % of the blade
    with pytest.raises(InputError, match=r"^damper\.m = 2000 kg .* 11\.4% of the blade's mass .* more than the 10%"):
        check_design(blade, too_heavy)


def test_mass_is_not_bounded_without_the_blade_mass():
    blade = dataclasses.replace(rollersim.paper(), blade_mass=None)
    assert _findings(blade, _tuned(blade, mass_ratio=0.05)) == []
    # Beyond the paper's m/m0 <= 0.05 the modal-mass warning alone remains: it needs only m0.
    assert _findings(blade, _tuned(blade, mass_ratio=0.2)) == [("damper.m", False)]


@pytest.mark.parametrize("preset", ["paper", "nrel5mw"])
def test_mass_ratio_warns_beyond_the_papers_designs_at_five_percent_of_the_modal_mass(preset):
    blade = rollersim.preset(preset)
    assert _findings(blade, _tuned(blade, mass_ratio=MASS_RATIO_WARN)) == []  # the paper's heaviest, Fig. 9
    # 0.08 m0 (104 kg on the paper preset) is 0.6 % of the blade's 17.6 t, under MASS_FRACTION_WARN: only m/m0 warns.
    heavy = _tuned(blade, mass_ratio=0.08)
    assert _findings(blade, heavy) == [("damper.m", False)]
    with pytest.warns(RuntimeWarning) as record:
        check_design(blade, heavy)
    assert len(record) == 1
    assert re.match(r"damper\.m = \d+(\.\d+)? kg \(m/m0 = 0\.08\): more than 0\.05 of the blade's modal mass",
                    str(record[0].message))  # fmt: skip


def test_a_heavy_roller_that_fits_runs_with_one_warning_line_for_its_mass(capsys, tmp_path):
    """Issue 19: an absurd mass ran without a word (0.5 m0 is now refused: `test_a_design_that_cannot_be_built...`).

    0.08 m0 fits (a 0.29-m steel ball in the 0.54-m section at 45 m): it runs, with one line for the mass.
    """
    rc, _, err = _cli(capsys, "--mass-ratio", "0.08", "--load", "synthetic", "--tmax", "10",
                      "--out", str(tmp_path / "o"))  # fmt: skip
    assert rc == 0, err
    lines = [line for line in err.splitlines() if line.startswith("rollersim: warning:")]
    assert len(lines) == 1, err
    assert lines[0].startswith("rollersim: warning: damper.m = 104 kg (m/m0 = 0.08): more than 0.05 of the blade's")


@pytest.mark.parametrize(
    ("layout", "r", "kw", "field", "match"),
    [
        # 26 kg in a ball of 5 cm radius: 4.97e4 kg/m³, denser than tungsten.
        ("ball", 0.05, {}, "damper.r", "would be 4.966e\\+04 kg/m³ dense"),
        # A cylinder of 26 kg and 2 cm radius is ≥ 1.07 m long even of tungsten, the section 0.537 m thick.
        ("cylinder", 0.02, {}, "damper.r", "is at least 1.07 m long"),
        # A flywheel 3.2 m across in a chord of 2.98 m.
        ("flywheel", 0.05, {"alpha": 0.1, "R0": 1.6}, "damper.R0", "the flywheel is 3.2 m across"),
    ],
)
def test_a_roller_body_that_cannot_exist_or_fit_is_refused(layout, r, kw, field, match):
    damper = RollerDamper.from_layout(layout, 26.0, r, 1.9, 0.03, **kw)
    with pytest.raises(InputError, match=rf"^{re.escape(field)} = .*{match}"):
        check_design(rollersim.paper(), damper)


def test_a_roller_larger_than_its_track_is_refused():
    with pytest.raises(InputError, match=r"damper\.R = 1\.9 m is outside the allowed range \(2, inf\] m"):
        RollerDamper(m=26.0, me=37.5, Re=1.8, mu=0.03, layout="ball", r=2.0, R=1.9)


# --- the track in the blade section --------------------------------------------------------------------------


def _narrow(blade, chord: float):
    """`blade` with a constant chord (m) and a thickness of half of it."""
    return dataclasses.replace(blade, planform=Planform((1.5, 63.0), (chord, chord), (chord / 2, chord / 2)))


def test_track_arc_is_the_geometry_of_the_roller_on_its_circle():
    blade = _narrow(rollersim.paper(), 2.0)
    whole = RollerDamper(m=26.0, me=37.5, Re=0.9, mu=0.03, layout="ball", r=0.1, R=1.0)
    assert track_arc(blade, whole) == math.pi  # 2R = chord: the whole circle fits
    arc = RollerDamper(m=26.0, me=37.5, Re=1.9, mu=0.03, layout="ball", r=0.1, R=2.0)
    # At ±θ the roller spans 2(Re sin θ + r) of chord.
    assert track_arc(blade, arc) == pytest.approx(math.asin(0.9 / 1.9), rel=1e-15)
    assert track_arc(dataclasses.replace(blade, planform=None), arc) is None


def test_a_track_that_holds_less_than_the_gravity_swing_is_refused_and_a_short_arc_warns():
    blade = rollersim.paper()  # κ ≈ 0.094 at 45 m: gravity alone swings the roller ±0.094 rad
    with pytest.raises(InputError, match=r"^damper\.R = 3\.1 m: the chord at x0 \(0\.5 m\) holds an arc .* gravity"):
        check_design(_narrow(blade, 0.5), RollerDamper.from_layout("ball", 26.0, 0.1, 3.1, 0.03))
    damper = RollerDamper.from_layout("ball", 26.0, 0.1, 5.0, 0.03)  # arc ±0.29 rad of the 2.98-m chord
    assert _findings(blade, damper) == [("damper.R", False)]
    with pytest.warns(RuntimeWarning, match=r"^damper\.R = 5 m: .* only ±0\.29 rad, less than the 0\.3 rad"):
        check_design(blade, damper)


def test_a_roller_swinging_beyond_its_arc_warns_after_the_run():
    # The paper's design holds ±0.90 rad of its track in the 2.98-m chord; a 2-kN sine near the blade's
    # frequency (test_extreme_inputs' load) swings it further (measured 1.3 rad), the default design on the
    # synthetic load does not (test_the_default_design_runs_without_any_warning).
    blade = rollersim.paper()
    damper = _tuned(blade)
    t = np.arange(30_001) * 0.01
    with pytest.warns(RuntimeWarning, match=r"^damper\.R = 1\.879 m: the roller swung to max \|θ\| = .* ±0\.90 rad"):
        rollersim.simulate(blade, damper, 2000.0 * np.sin(0.9 * blade.omega0 * t), dt=0.01)


def test_planform_agrees_with_the_turbine_rooms_reading_of_the_same_files():
    from rollersim.turbine.airfoils import nrel5mw_aero  # noqa: PLC0415  (tests may cross rooms)

    aero = nrel5mw_aero()
    planform = params.nrel5mw_planform()
    assert planform.r == tuple(aero.r)
    assert planform.chord == tuple(aero.chord)
    relative = [params.RELATIVE_THICKNESS[aero.polars[k - 1].name] for k in aero.airfoil_id]
    assert planform.thickness == tuple(np.asarray(relative) * aero.chord)
    # Section 4.1: "the chord of the blade section at x0 = 45 m is about 3 m".
    assert rollersim.paper().chord == pytest.approx(3.0, abs=0.05)


# --- rotations -----------------------------------------------------------------------------------------------


def _count_by_hand(theta: np.ndarray) -> int:
    """Passages over the top, by walking θ: the roller sits in the well (2k − 1)π < θ < (2k + 1)π of its k."""
    k, count = 0, 0
    for value in theta:
        while value > (2 * k + 1) * math.pi:
            k, count = k + 1, count + 1
        while value < (2 * k - 1) * math.pi:
            k, count = k - 1, count + 1
    return count


def test_rotations_of_a_turning_roller_match_a_count_by_hand_in_summary_and_netcdf(capsys, tmp_path):
    # x0 = 3 m (κ = 0.90, a warning): on the synthetic load the roller turns over (26 times in 300 s with no load).
    out = tmp_path / "o"
    rc, stdout, err = _cli(capsys, "--x0", "3", "--load", "synthetic", "--tmax", "200", "--out", str(out))
    assert rc == 0, err
    with xr.open_dataset(out / "controlled.nc", engine="scipy", decode_timedelta=False) as ds:
        theta, attrs = ds["theta"].values, dict(ds.attrs)
    assert theta[0] == 0.0  # the walk by hand starts in the well k = 0
    count = _count_by_hand(theta)
    assert count >= 5  # it does turn over
    assert attrs["roller_rotations"] == count
    assert "over the top of the track" in attrs["roller_rotations_description"]
    assert attrs["theta_max_abs"] == float(np.max(np.abs(theta)))
    assert attrs["theta_max_abs_units"] == "rad"
    assert f"roller rotations: {count} (passages of theta over the top" in stdout
    with xr.open_dataset(out / "uncontrolled.nc", engine="scipy", decode_timedelta=False) as ds:
        assert "roller_rotations" not in ds.attrs


def test_rotations_count_back_and_forth_passages_and_whole_turns():
    # Over the top and back counts two; two whole turns backwards count two; swinging below π counts none.
    assert roller_rotations([0.0, 3.0, 3.3, 3.0, 0.0]) == 2
    assert roller_rotations(np.linspace(0, -4 * math.pi, 400)) == 2
    assert roller_rotations(3.1 * np.sin(np.linspace(0, 20, 400))) == 0


def test_the_sweep_counts_rotations_the_same_way():
    from rollersim.optimize.sweep import trajectory_stats  # noqa: PLC0415

    theta = np.linspace(0, 6.5 * math.pi, 1000)
    assert trajectory_stats(np.zeros(1000), theta)["rotations"] == roller_rotations(theta) == _count_by_hand(theta) == 3


# --- the paper's study ranges --------------------------------------------------------------------------------


def _grid_designs(preset: str, grid: Grid):
    for mr in grid.mass_ratio:
        for x0 in grid.x0:
            blade = params.preset(preset, x0=x0)
            for fr in grid.freq_ratio:
                yield f"m/m0 = {mr:g}, x0 = {x0:g} m, omega_d/omega0 = {fr:g}", blade, _tuned(blade, mr, fr)


@pytest.mark.parametrize("preset", ["paper", "nrel5mw"])
def test_fig7s_grid_passes_without_a_warning(preset):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_designs(_grid_designs(preset, paper_grid()))


@pytest.mark.parametrize("preset", ["paper", "nrel5mw"])
def test_the_position_studys_range_passes_with_at_most_one_warning_per_field(preset):
    # Figs. 9–10: x0 from 0.3 L (κ = 0.22 at the root end) to 0.95 L (a short arc for ωd/ω0 = 0.85).
    ctx = Context(".", Size("test", t=60.0, grid=5, position_grid=5, n_x0=14, seeds=(1,)))
    grid = Grid(position.MASS_RATIOS_9, position.positions(ctx, 63.0), (0.85, 0.952, 1.05), (0.0,))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_designs(_grid_designs(preset, grid))
    fields = [str(w.message).split(" = ")[0] for w in caught]
    assert len(fields) == len(set(fields)) <= 2, [str(w.message) for w in caught]
    assert all("\n" not in str(w.message) for w in caught)


def test_a_sweep_checks_its_grid_once_before_computing(tmp_path):
    load = rollersim.synthetic_load(5.0, 0.01, omega0=rollersim.paper().omega0, Omega=rollersim.paper().Omega)
    problem = Problem("paper", load)
    inboard = Grid((0.01, 0.02), (18.9, 19.5), (0.9, 0.95), (0.02, 0.03))  # all 8 designs warn on x0
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = sweep(problem, inboard, tmp_path / "s1", progress=False, stop_after=0)
    assert result.computed == 0
    (w,) = caught
    assert str(w.message).startswith("blade.x0 = 18.9 m: gravity is")
    assert str(w.message).endswith(
        "(case m/m0 = 0.01, x0 = 18.9 m, omega_d/omega0 = 0.9; so do 7 more of the 8 designs)"
    )
    with pytest.raises(
        InputError, match=r"^case m/m0 = 0\.02, x0 = 2 m, omega_d/omega0 = 0\.9: blade\.x0 = 2 m: gravity"
    ):
        sweep(problem, Grid((0.02,), (2.0,), (0.9,), (0.03,)), tmp_path / "s2", progress=False)
    assert not (tmp_path / "s2").exists()
