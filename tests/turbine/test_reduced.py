"""The consistent reduced model against turbine13, its blade at the coupled mode, and one f0 default everywhere."""

from __future__ import annotations

import math
import os
import re

import numpy as np
import pytest
import xarray as xr

from rollersim.blade import params
from rollersim.cli.app import main
from rollersim.loads.format import read_load
from rollersim.turbine import loads as wl
from rollersim.turbine import reduced as rd

FULL = os.environ.get("ROLLERSIM_FULL") == "1"
# ROLLERSIM_FULL=1: issue 17's acceptance, three 600-s seeds at the default linearisation, 5 % on both bands.
# CI: 30 s of seed 1 after the default 30-s start-up, linearised at 2 azimuths after 5 s of settling (the
# whirls' rotating-frame figures change by 2e-3 relative against the default linearisation, measured). On
# 30 s the edgewise band holds some 30 cycles, and what the reduced model leaves out (the collective part of
# the loads, a random share of so few cycles) moves its σ ratio by up to ±15 % from record to record
# (0.90, 0.95, 1.14 measured on three short records; 0.98, 1.00, 1.01 on the three 600-s seeds): 15 % there.
CASES = [{"seed": s, "t": 600.0} for s in (1, 2, 3)] if FULL else [{"seed": 1, "t": 30.0}]
LIN = {} if FULL else {"n_azimuth": 2, "t_settle": 5.0}
EDGE_TOLERANCE = 0.05 if FULL else 0.15


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"seed{c['seed']}-{c['t']:g}s")
def test_the_consistent_model_reproduces_turbine13s_edgewise_motion_of_blade_1(case):
    # Issue 17, point 1: the reduced model's blade without a damper on the record's f_exc, from blade 1's state
    # at the record's start, against turbine13's q_e,1 of the same run (`reduced.reproduction`): the σ ratio in
    # the edgewise band within EDGE_TOLERANCE (above), and in the 1P band within 5 %: that band is the blade's
    # gravity swing, which the excitation carries whole (1.000 on every 600-s seed, measured).
    spec = wl.LoadSpec(V0=15.0, I=0.1, seed=case["seed"], t=case["t"])
    with xr.open_dataset(wl.cached_loads(spec), engine="scipy", decode_times=False) as opened:
        ds = opened.load()
    inputs = rd.reduced_inputs(ds, model="consistent", **LIN)
    ratios = rd.reproduction(ds, inputs)
    print(f"seed {case['seed']}, {case['t']:g} s: reduced over turbine13", {k: round(v, 3) for k, v in ratios.items()})
    assert abs(ratios["edge"] - 1) <= EDGE_TOLERANCE, ratios
    assert abs(ratios["1P"] - 1) <= 0.05, ratios


@pytest.fixture
def edge(monkeypatch):
    """A fixed coupled mode (the 15-m/s linearisation's figures) instead of the linearisation: f0 paths only."""
    fixed = rd.CoupledEdge(
        wind_speed=15.0, rotor_speed=1.26711, frequency=6.9018, damping_ratio=0.0100, n_azimuth=12,
        m0=1419.67, c0=95.10, k0=69866.0,
    )  # fmt: skip
    monkeypatch.setattr(rd, "coupled_edge", lambda V0, **kw: fixed)
    monkeypatch.setattr(rd, "prefetch_coupled_edge", lambda V0, **kw: None)  # nor its subprocess
    return fixed


def test_the_consistent_blade_has_the_coupled_modes_frequency_and_damping_in_the_rotating_frame(edge):
    blade = rd.consistent_blade(15.0, x0=45.0)
    # eq. (21) without a roller: m0 q̈ + c0 q̇ + (k0 − m0 Ω²) q, its rotating-frame natural frequency and damping.
    wn = math.sqrt((blade.k0 - blade.m0 * blade.Omega**2) / blade.m0)
    assert wn == pytest.approx(edge.natural_frequency, rel=1e-12)
    assert blade.c0 / (2 * blade.m0 * wn) == pytest.approx(edge.damping_ratio, rel=1e-12)
    # The tuning refers to the coupled rotating-frame frequency, and every output says so.
    damper = params.RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031)
    assert damper.omega_d(blade) == pytest.approx(0.952 * edge.frequency, rel=1e-12)
    assert "coupled edgewise frequency in the rotating frame" in blade.tuning_reference


def test_the_design_precheck_refuses_only_what_the_coupled_mode_refuses_and_never_linearises(edge, monkeypatch):
    from rollersim.core.validation import InputError  # noqa: PLC0415
    from rollersim.turbine import aeroelastic  # noqa: PLC0415

    monkeypatch.setattr(aeroelastic, "linearize", lambda *a, **k: pytest.fail("the pre-check linearised"))
    blade = rd.consistent_blade(15.0, x0=45.0)
    boundary = blade.Omega / edge.frequency  # eq. (24): Re < x0 exactly when ωd > Ω
    params.RollerDamper.from_tuning(blade, 0.02, 1.001 * boundary, 0.031)  # the exact check accepts it ...
    rd.check_design(15.0, 0.02, 1.001 * boundary, 0.031)  # ... and so does the pre-check
    low = boundary / (1.001 * rd.TUNING_CHECK_MARGIN)
    with pytest.raises(InputError, match=r"^damper\.Re >= .* must be < x0 = 45 m"):
        rd.check_design(15.0, 0.02, low, 0.031)
    with pytest.raises(InputError, match=r"^damper\.Re = .* must be < x0 = 45 m"):
        params.RollerDamper.from_tuning(blade, 0.02, low, 0.031)  # what it refuses, the exact check refuses


@pytest.mark.parametrize(
    "argv", [["simulate"], ["sweep", "--load", "turbine"], ["optimize", "--load", "turbine"]], ids=lambda a: a[0]
)
def test_every_command_defaults_to_the_same_f0_part_and_reduced_model(argv):
    from rollersim.cli import app  # noqa: PLC0415
    from rollersim.cli.simulate import check_load_options, check_reduced_options  # noqa: PLC0415

    args = app._parser().parse_args(argv)
    if argv[0] == "simulate":
        check_load_options(args)  # --load defaults to the turbine loads there
    check_reduced_options(args, turbine=True)
    assert (args.f0_part, args.reduced_model, args.preset) == (wl.DEFAULT_PART, rd.DEFAULT_REDUCED_MODEL, "paper")


def test_every_f0_path_agrees_on_its_default(counted_loads, edge, tmp_path, capsys):
    spec = wl.LoadSpec(t=2.0, t_settle=1.0)
    path = wl.cached_loads(spec)
    with xr.open_dataset(path, engine="scipy", decode_times=False) as ds:
        f0 = {part: ds[rd.PART_VARIABLES[part].format(j=1)].values for part in wl.PARTS}
    assert wl.DEFAULT_PART == "total"
    # The file's variable, the cached-load API, the paper procedure's record and a run's f0: the whole f0.
    np.testing.assert_array_equal(read_load(path).f0, f0[wl.DEFAULT_PART])
    np.testing.assert_array_equal(wl.turbine_load(spec).f0, f0[wl.DEFAULT_PART])
    np.testing.assert_array_equal(rd.reduced_inputs(path, model="paper").excitation.f0, f0[wl.DEFAULT_PART])
    assert rd.reduced_inputs(path).part == wl.DEFAULT_PART
    # The command on the file prints the default model and part and what freq_ratio refers to, and records them.
    assert main(["simulate", "--load", str(path), "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert re.search(r"reduced model 'consistent'.*f0 part 'total'", out)
    assert "freq_ratio refers to" in out
    with xr.open_dataset(tmp_path / "o" / "controlled.nc", engine="scipy") as ds:
        assert (ds.attrs["reduced_model"], ds.attrs["f0_part"]) == (rd.DEFAULT_REDUCED_MODEL, wl.DEFAULT_PART)
        assert "coupled edgewise frequency" in ds.attrs["freq_ratio_reference"]
    # A file's aerodynamic part and the paper's procedure are taken when asked for.
    argv = ["simulate", "--load", str(path), "--f0-part", "aero", "--reduced-model", "paper"]
    assert main([*argv, "--out", str(tmp_path / "aero")]) == 0
    assert re.search(r"reduced model 'paper'.*f0 part 'aero'", capsys.readouterr().out)


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["simulate", "--freq-ratio", "0.1"], "damper.Re >= "),
        (["simulate", "--mass-ratio", "0.5"], "damper.r = "),
        (["turbine", "--damper", "--mass-ratio", "0.5"], "damper.r = "),
        (["sweep", "--load", "turbine", "--freq-ratio", "0.1,0.9"], "omega_d/omega0 = 0.1: damper.Re >= "),
        (["sweep", "--load", "turbine", "--mass-ratio", "0.5", "--reduced-model", "paper"], "damper.r = "),
        (["optimize", "--load", "turbine", "--mass-ratio", "0.5"], "damper.r = "),
        (["optimize", "--load", "turbine", "--freq-ratio", "0.1:0.9:3"], "damper.Re >= "),
    ],
    ids=lambda v: "-".join(v) if isinstance(v, list) else None,
)
def test_a_turbine_loads_design_is_refused_before_its_loads_or_linearisation(argv, field, monkeypatch, tmp_path,
                                                                            capsys):  # fmt: skip
    from rollersim.turbine import aeroelastic, run  # noqa: PLC0415

    monkeypatch.setattr(aeroelastic, "linearize", lambda *a, **k: pytest.fail("linearised before the check"))
    monkeypatch.setattr(rd, "turbine_reduced", lambda *a, **k: pytest.fail("made the loads before the check"))
    monkeypatch.setattr(run, "turbine", lambda *a, **k: pytest.fail("ran the turbine before the check"))
    out = ["--out", str(tmp_path / "o")] if argv[0] != "optimize" else []
    assert main([*argv, *out]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1, err  # one line, no compile notice before it
    assert err[0].startswith("rollersim: error: ")
    assert field in err[0]
    assert list(tmp_path.iterdir()) == []


def test_a_prefetched_linearisation_is_the_one_computed_here(tmp_path, monkeypatch):
    """`prefetch_coupled_edge` runs `coupled_edge` in a subprocess that writes its cache entry; the call here then
    reads it (the in-process linearisation is never run) and it equals what this process computes itself."""
    from rollersim.turbine import aeroelastic  # noqa: PLC0415

    monkeypatch.setenv("ROLLERSIM_CACHE", str(tmp_path / "cache"))
    args = {"n_azimuth": 2, "t_settle": 2.0}  # a short settling: the figures only need to be the same, not converged
    rd.prefetch_coupled_edge(14.0, **args)
    linearize = aeroelastic.linearize
    with monkeypatch.context() as m:
        m.setattr(aeroelastic, "linearize", lambda *a, **k: pytest.fail("linearised here, not in the subprocess"))
        child = rd.coupled_edge(14.0, **args)
    assert rd._edge_path(14.0, **args).is_file()
    rd._edge_path(14.0, **args).unlink()
    rd.coupled_edge.cache_clear()
    monkeypatch.setattr(aeroelastic, "linearize", linearize)
    assert rd.coupled_edge(14.0, **args) == child  # the same arithmetic in either process, to the bit


def test_a_failed_prefetch_is_computed_here(tmp_path, monkeypatch):
    import sys  # noqa: PLC0415

    monkeypatch.setenv("ROLLERSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(sys, "executable", str(tmp_path / "no-python"))  # the subprocess cannot start
    rd.prefetch_coupled_edge(13.0, n_azimuth=2, t_settle=2.0)
    edge = rd.coupled_edge(13.0, n_azimuth=2, t_settle=2.0)
    assert edge.wind_speed == 13.0
    assert rd._edge_path(13.0, 2, 2.0).is_file()
