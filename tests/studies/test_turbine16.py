"""Fig. 15 and Table 3: the optimum dampers in the 16-DOF turbine (rollersim.studies.turbine16)."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from rollersim.studies import turbine16 as t16
from rollersim.studies.common import FULL, Context, Size

# 100 s of record after the 30-s start-up: the resonant part needs a few of its decay times 1/(ζω0) ≈ 30 s to
# show the damper (on 40 s, seed 1's resonant std fell by 2 % only; on 100 s by 21 %, on 600 s by 18 %).
# Two seeds give the spread. Section 4.3's coupled grid: 2 × 2 (its corners) and the search's start, the least that
# has a coupled optimum to set beside the two reduced models' (5 turbine16 lanes of 100 s). ROLLERSIM_FULL=1 runs
# the study at full size (600 s, five seeds, the 9 × 9 grid and the search).
TINY = Size("tiny", t=100.0, grid=5, position_grid=3, n_x0=2, seeds=(1, 2), coupled_grid=2)
SIZE = FULL if os.environ.get("ROLLERSIM_FULL") == "1" else TINY


def _context(tmp_path, size: Size) -> Context:
    out = tmp_path / "out"
    out.mkdir()
    return Context(out, size, store_root=tmp_path / "store", presets=(t16.PRESET,))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    ctx = _context(tmp_path_factory.mktemp("turbine16"), SIZE)
    return ctx, t16.fig15_table3(ctx)


def _row(result, quantity: str):
    rows = [c for c in result.comparisons if c.quantity == quantity]
    assert len(rows) == 1, quantity
    return rows[0]


def test_edgewise_stats_separates_the_1p_peak_and_the_resonant_part():
    # Two sines on FFT bins (100 s at 0.01 s: bins of 2π/100 rad/s): amplitude A at Ω, B at 5Ω (near ω0). The
    # resonant std is B/√2 (Parseval), the 1P peak A; both crests meet on a sample at t = 1.25 s: max A + B.
    dt, n = 0.01, 10_000
    t = dt * np.arange(n)
    Omega, omega0 = 2 * np.pi * 20 / (n * dt), 2 * np.pi * 100 / (n * dt)  # 1.257, 6.283 rad/s
    A, B = 0.44, 0.03
    q = 0.2 + A * np.sin(Omega * t) + B * np.sin(omega0 * t)
    s = t16.edgewise_stats(q, dt, Omega)
    assert s["peak_1p"] == pytest.approx(A, rel=1e-9)
    assert s["std_res"] == pytest.approx(B / math.sqrt(2), rel=1e-9)
    assert s["std"] == pytest.approx(math.hypot(A, B) / math.sqrt(2), rel=1e-9)
    assert s["max"] == pytest.approx(0.2 + A + B, rel=1e-12)


@pytest.mark.slow
def test_dampers_act_on_blade_1s_resonant_edgewise_response_and_leave_1p(study):
    _, res = study
    # The resonant part (above 2.5Ω) falls by ~10 % (9.9 % on the head seed, 10.3 % over the seeds) since the
    # edge mode vibrates along the pitched, twisted chord (issue 16; ~20 % in the rotor plane before): 5 % is
    # far from both the measured value and from a damper that does nothing (0 %).
    reduction = _row(res, "reduction of the std above 2.5Ω")
    assert reduction.ours[t16.TURBINE] > 5.0, reduction
    # The paper: 'the frequency component related to Ω is unaffected'. The rollers' weight adds m·a/Se = 0.5 %
    # to the blade's 1P gravity load; 2 % allows that and nothing like the resonant reduction.
    change = _row(res, "change of the 1P Fourier peak with dampers")
    assert abs(change.ours[t16.TURBINE]) < 2.0, change
    # So the total std, dominated by 1P, moves by little: within 2 % either way (measured: it rises by 0.3 %).
    std = _row(res, "reduction of the std")
    assert abs(std.ours[t16.TURBINE]) < 2.0, std
    # The 2-DOF model (Fig. 11 case, aerodynamic load, no 1P gravity) shows the damper's effect on the std:
    # 3.7 % on the head seed and 7.9 % over the study's seeds since the edge mode turns with pitch and twist
    # (issue 16: its aerodynamic load holds the thrust's share −sin(pitch), broadband, off resonance); a
    # damper doing nothing gives 0 %.
    assert std.ours[t16.TWO_DOF] > 2.0, std


def test_undamped_and_damped_runs_share_the_wind_the_record_and_the_operating_point(tmp_path):
    from rollersim.blade.params import RollerDamper  # noqa: PLC0415

    # A short record is enough here: 5 s after the start-up.
    ctx = _context(tmp_path, Size("short", t=5.0, grid=3, position_grid=3, n_x0=2, seeds=(1,)))
    damper = RollerDamper.from_tuning(ctx.blade(t16.PRESET, t16.X0), 0.02, 0.95, 0.02)
    without, with_ = ctx.turbine_run(seed=1), t16.damped_run(ctx, 1, damper)
    assert (without.attrs["model"], with_.attrs["model"]) == ("turbine13", "turbine16")
    for key in ("dt", "dt_out", "t_settle", "trim_rotor_speed_rpm", "trim_pitch_deg", "wind"):
        assert with_.attrs[key] == without.attrs[key], key
    np.testing.assert_array_equal(with_["t"].values, without["t"].values)
    # The hub wind is sampled at the moving rotor apex, which the dampers move by millimetres: the runs agree
    # to ~1e-4 m/s (measured over 600 s), another realisation would differ by ~σu = 1.5 m/s.
    np.testing.assert_allclose(with_["Wind1VelX"].values, without["Wind1VelX"].values, rtol=0, atol=1e-2)
    assert float(np.ptp(without["Wind1VelX"].values)) > 0.1  # the check is on a turbulent record
    assert "theta1" in with_
    assert "theta1" not in without
    # Section 4.3 reworked reads these runs every DT_OUT instead of running its designs again: the samples are
    # those of the same run written every DT_OUT (a lane of `run_lanes`, as the coupled grid runs it), bit for bit.
    from rollersim.optimize.coupled import DT_OUT  # noqa: PLC0415
    from rollersim.turbine.run import turbine  # noqa: PLC0415

    spec = ctx.load_spec(seed=1)
    lane = turbine(spec.field(), spec.t, dt=spec.dt, t_settle=spec.t_settle, damper=damper, x0=t16.X0, dt_out=DT_OUT)
    read = t16._decimated(with_, DT_OUT)
    np.testing.assert_array_equal(read.t, lane.t)
    for name in ("IPDefl1", "RootMxc1", "theta1", "theta3"):
        np.testing.assert_array_equal(read[name], lane[name], err_msg=name)


@pytest.mark.slow
def test_table3_rows_are_the_stds_of_their_channels_in_si_units(study):
    ctx, res = study
    without = ctx.turbine_run(seed=1)
    rows = {r[0]: r for r in t16.TABLE3}
    expected = {
        "q1": np.std(without["qf1"].values),
        "q7": np.std(without["q7"].values),
        "q8": np.std(without["q8"].values),
        # The rotor speed's std, in rad/s (RotSpeed is in rpm): the deviation from nominal has the same std.
        "q12_dot": np.std(without["RotSpeed"].values) * 2 * math.pi / 60,
        "pitch": np.std(np.deg2rad(without["BldPitch1"].values)),
    }
    for key, value in expected.items():
        row = _row(res, f"std of {rows[key][1]} without dampers")
        assert row.unit == rows[key][2]
        assert row.source == "Table 3"
        # q12_dot against RotSpeed: the same rate in two units, equal to rounding.
        assert row.ours[t16.TURBINE] == pytest.approx(value, rel=1e-9), key
    assert _row(res, "std of pitch angle without dampers").unit == "rad"
    # In rad the pitch std of region 3 is a few hundredths (the paper's 0.045); in deg it would be ~2.
    assert 0.005 < _row(res, "std of pitch angle with dampers").ours[t16.TURBINE] < 0.2


@pytest.mark.slow
def test_comparisons_carry_the_papers_numbers_as_printed(study):
    _, res = study
    printed = {
        ("Section 4.3", "max of blade 1's edgewise tip displacement without dampers"): 0.751,
        ("Section 4.3", "max of blade 1's edgewise tip displacement with dampers"): 0.628,
        ("Section 4.3", "reduction of the max"): 16.38,
        ("Section 4.3", "std of blade 1's edgewise tip displacement without dampers"): 0.138,
        ("Section 4.3", "std of blade 1's edgewise tip displacement with dampers"): 0.099,
        ("Section 4.3", "reduction of the std"): 28.26,
        ("Table 3", "std of q1 (blade-1 flap tip) without dampers"): 0.9732,
        ("Table 3", "std of q1 (blade-1 flap tip) with dampers"): 0.9738,
        ("Table 3", "std of q7 (tower-top fore-aft) without dampers"): 0.0759,
        ("Table 3", "std of q7 (tower-top fore-aft) with dampers"): 0.0760,
        ("Table 3", "std of q8 (tower-top side-side) without dampers"): 0.0145,
        ("Table 3", "std of q8 (tower-top side-side) with dampers"): 0.0143,
        ("Table 3", "std of q̇12 (rotor speed deviation) without dampers"): 0.0149,
        ("Table 3", "std of q̇12 (rotor speed deviation) with dampers"): 0.0147,
        ("Table 3", "std of pitch angle without dampers"): 0.04519,
        ("Table 3", "std of pitch angle with dampers"): 0.04522,
        # Section 4.3's −28 % beside the three designs' reductions (of the edgewise band and of the whole std).
        ("Section 4.3 reworked", "turbine16: reduction of the edge-band std (0.8–1.4 Hz) of −IPDefl1"): 28.26,
        ("Section 4.3 reworked", "turbine16: reduction of the std of −IPDefl1"): 28.26,
    }
    with_paper = {(c.source, c.quantity): c.paper for c in res.comparisons if c.paper is not None}
    assert with_paper == printed
    assert {c.unit for c in res.comparisons if "reduction" in c.quantity} == {"%"}
    for c in res.comparisons:
        assert all(math.isfinite(v) for v in c.ours.values()), c.quantity


@pytest.mark.slow
def test_spread_has_one_entry_per_model_over_the_seeds(study):
    ctx, res = study
    assert len(ctx.size.seeds) > 1
    for c in res.comparisons:
        if c.source == "Section 4.3 reworked":  # the three designs, on the headline seed alone
            assert not c.spread, c.quantity
            assert not c.mean, c.quantity
            continue
        # The gravity-free pair is seed 1's alone (a contrast, not a scatter case).
        assert set(c.spread) == set(c.mean) == set(c.ours) - {t16.NO_GRAVITY}, c.quantity
        assert all(math.isfinite(v) and v >= 0 for v in c.spread.values()), c.quantity
    # Two turbulence realisations give different responses: a zero spread would mean one seed run twice.
    assert _row(res, "std of q1 (blade-1 flap tip) without dampers").spread[t16.TURBINE] > 1e-3
    for seed in ctx.size.seeds:
        assert f"| {seed} | turbine16 |" in res.text


@pytest.mark.slow
def test_figure_is_a_png_in_the_output_folder(study):
    ctx, res = study
    assert res.key == "fig15_table3"
    assert res.figures == ["fig15.png"]
    assert ctx.figure("fig15.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_without_gravity_the_blades_1p_response_is_gone(study):
    # The blade's weight is the 1P load (g·Se sin ψ): with g = 0 the edgewise std falls from the gravity
    # sinusoid's (≈ 0.31 m at 0.44 m amplitude) to the aerodynamic part's, well under half of it.
    _, res = study
    row = _row(res, "std of blade 1's edgewise tip displacement without dampers")
    assert row.ours[t16.NO_GRAVITY] < 0.5 * row.ours[t16.TURBINE]


def _designs(res) -> dict:
    return {c.quantity: c for c in res.comparisons if c.source == "Section 4.3 reworked"}


@pytest.mark.slow
def test_section43_sets_the_three_designs_side_by_side_and_the_coupled_optimum_is_best_in_turbine16(study):
    ctx, res = study
    rows = _designs(res)
    assert len(rows) == 8
    for c in rows.values():
        expected = {t16.PAPER_DESIGN, t16.CONSISTENT_DESIGN} if "own prediction" in c.quantity else set(t16.DESIGNS)
        assert set(c.ours) == expected, c.quantity
        assert all(math.isfinite(v) for v in c.ours.values()), c.quantity
    # (a) is the design the study puts in the turbine above: the Fig. 7 optimum of the nrel5mw preset.
    opt = ctx.optimum(t16.PRESET)
    assert rows["design: ωd/ω0 of the nrel5mw preset"].ours[t16.PAPER_DESIGN] == pytest.approx(opt["freq_ratio"])
    assert rows["design: μ"].ours[t16.PAPER_DESIGN] == pytest.approx(opt["mu"])
    # The coupled optimum minimises the edge-band std over every evaluated design, (a) and (b) among them: its
    # reduction is at least theirs (equal when one of them is the best).
    edge = rows["turbine16: reduction of the edge-band std (0.8–1.4 Hz) of −IPDefl1"]
    assert edge.paper == t16.PAPER["std_reduction"]
    for d in (t16.PAPER_DESIGN, t16.CONSISTENT_DESIGN):
        assert edge.ours[t16.COUPLED_DESIGN] >= edge.ours[d], d
    # A roller on the edgewise mode cuts its band: every design tuned near it does (measured 8-15 %); 1 % is far
    # below all of them and above a damper that does nothing.
    assert min(edge.ours.values()) > 1.0, edge


@pytest.mark.slow
def test_section43_says_which_model_predicts_turbine16_with_the_figures_of_its_rows(study):
    from rollersim.optimize import coupled as cp  # noqa: PLC0415

    ctx, res = study
    rows = _designs(res)
    got = rows["turbine16: reduction of the edge-band std (0.8–1.4 Hz) of −IPDefl1"].ours
    predicted = rows["reduced model's own prediction of the edge-band reduction"].ours
    miss = {d: predicted[d] - got[d] for d in predicted}
    better = min(miss, key=lambda d: abs(miss[d]))
    assert f"Which model predicts the coupled result: **{better}**" in res.text
    assert f"({miss[better]:+.1f} pp)" in res.text
    assert f"by {got[t16.COUPLED_DESIGN] - got[t16.PAPER_DESIGN]:.1f} pp with its design" in res.text
    # The run without dampers is the turbine13 run behind the design load, read every DT_OUT (not run again).
    without = ctx.turbine_run(seed=1)
    Omega = float(without.attrs["trim_rotor_speed_rpm"]) * 2 * math.pi / 60
    base = cp.design_objectives(t16._decimated(without, cp.DT_OUT), Omega)
    note = rows[f"turbine16: change of the DEL of {cp.DEL_CHANNEL} (m = 10)"].note
    assert f"{100 * cp.one_p_share(base):.1f} %" in note
