"""The wind options of ``rollersim turbine``, ``loads``, ``simulate``: IEC classes, .bts files, a deck's InflowWind."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from rollersim.cli.app import main
from rollersim.core.validation import UserError
from rollersim.turbine import run as run_module
from rollersim.turbine.wind_input import ShearWind
from rollersim.wind.iec import IECTurbulence
from rollersim.wind.turbsim import read_bts, write_bts
from rollersim.wind.turbulence import Grid

FST = "NREL-5MW.fst"
INFLOW = "NRELOffshrBsline5MW_InflowWind.dat"  # the name the reference .fst gives its (absent) InflowWind file


class _StopError(UserError):
    """Raised instead of a run: what is under test is what the command passes to it."""


@pytest.fixture
def captured(monkeypatch):
    """The (args, kwargs) of `rollersim.turbine.run.turbine`, which is replaced by an expected error."""
    calls = []

    def stop(*args, **kwargs):
        calls.append((args, kwargs))
        raise _StopError("stopped by the test")

    monkeypatch.setattr(run_module, "turbine", stop)
    return calls


def _refused(capsys, tmp_path, argv, text):
    rc = main([*argv, "--out", str(tmp_path / "o")])
    lines = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(lines) == 1, lines
    assert lines[0].startswith("rollersim: error: "), lines
    assert text in lines[0], lines
    assert not (tmp_path / "o").exists()


def _bts(tmp_path: Path, width: float) -> Path:
    path = tmp_path / f"w{width:g}.bts"
    write_bts(path, IECTurbulence(V_hub=14.0, grid=Grid(5, 5, width, 130.0, 90.0), duration=2.0, seed=1))
    return path


def test_unknown_class_and_options_that_do_not_apply(capsys, tmp_path, captured):
    allowed = "is not an IEC 61400-1 Ed. 3 turbulence class; allowed: A (I_ref 0.16), B (I_ref 0.14), C (I_ref 0.12)"
    _refused(capsys, tmp_path, ["turbine", "--wind", "turbulent", "--class", "D"], f"--class = 'D' {allowed}")
    _refused(capsys, tmp_path, ["turbine", "--class", "A"], "--class applies only to --wind turbulent")
    _refused(capsys, tmp_path, ["turbine", "--wind", "turbulent", "--turbulence", "paper", "--shear", "0.1"],
             "--shear does not apply to --turbulence paper")  # fmt: skip
    _refused(capsys, tmp_path, ["turbine", "--wind", "gust.wnd"], "allowed: steady, turbulent, or a TurbSim .bts file")
    bts = str(_bts(tmp_path, 130.0))
    _refused(capsys, tmp_path, ["turbine", "--wind", bts, "--V0", "12"], "--V0 do not apply to --wind FILE.bts")
    _refused(capsys, tmp_path, ["loads", "--wind", bts, "--seed", "3"], "--seed do not apply to --wind FILE.bts")
    _refused(capsys, tmp_path, ["simulate", "--load", "synthetic", "--wind", bts], "--wind applies only to turbine")
    assert captured == []


def test_turbulent_wind_is_the_iec_field_at_the_default_ti_or_a_class_on_the_rotor_grid(capsys, tmp_path, captured):
    argv = ["turbine", "--wind", "turbulent", "--seed", "5", "--tmax", "10", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    assert main([*argv, "--class", "B"]) == 2
    [(args, _), (by_class, _)] = captured
    wind = args[0]
    assert isinstance(wind, IECTurbulence)
    # The intensity is --ti's default, the paper's 0.1 as in `loads` and `simulate`; --class B gives IB's NTM.
    assert (wind.V_hub, wind.TI, wind.shear, wind.seed) == (15.0, 0.1, 0.2, 5)
    assert (by_class[0].turb_class, by_class[0].TI) == ("B", None)
    assert wind.grid == Grid.rotor(radius=63.0, hub_height=run_module.apex_height(run_module.nrel5mw_turbine()))
    assert wind.duration == pytest.approx(30.0 + 10.0 + 1.0)


def test_a_bts_that_misses_the_rotor_is_one_line_before_any_computation(capsys, tmp_path, monkeypatch):
    def no_build(*args, **kwargs):
        raise AssertionError("the run was built")

    monkeypatch.setattr(run_module, "build", no_build)
    _refused(capsys, tmp_path, ["turbine", "--wind", str(_bts(tmp_path, 120.0))], "does not cover the rotor")
    _refused(capsys, tmp_path, ["turbine", "--wind", str(_bts(tmp_path, 130.0))], "the run needs 630.01 s")


@pytest.fixture
def deck(tmp_path) -> Path:
    """A writable copy of the NREL 5 MW reference deck (skipped where it is not found)."""
    env = os.environ.get("ROLLERSIM_NREL5MW_DIR")
    folder = Path(env) if env else Path(__file__).resolve().parents[3] / "shared" / "data" / "nrel5mw"
    if not (folder / FST).is_file():
        pytest.skip(f"NREL 5 MW OpenFAST reference deck not found in {folder}; set ROLLERSIM_NREL5MW_DIR")
    copy = tmp_path / "deck"
    shutil.copytree(folder, copy)
    for path in [copy, *copy.rglob("*")]:
        path.chmod(0o644 if path.is_file() else 0o755)
    return copy


def _inflow(deck: Path, wind_type: int, extra: str = "") -> None:
    (deck / INFLOW).write_text(
        "------- InflowWind INPUT FILE ----\nwritten by the test\n---\n"
        "False         Echo           - Echo input data (flag)\n"
        f"          {wind_type}   WindType       - switch for wind file type (1=steady; 3=binary TurbSim FF)\n"
        "          0   PropagationDir - Direction of wind propagation (deg)\n"
        "       11.4   HWindSpeed     - Horizontal wind speed (m/s)\n"
        "         90   RefHt          - Reference height (m)\n"
        "       0.14   PLExp          - Power law exponent (-)\n" + extra,
        encoding="ascii",
    )


def test_deck_inflowwind_tmax_and_dt_are_honoured_and_said(capsys, tmp_path, captured, deck):
    _inflow(deck, 1)
    assert main(["turbine", "--deck", str(deck / FST), "--out", str(tmp_path / "o")]) == 2
    [(args, kwargs)] = captured
    wind = args[0]
    assert isinstance(wind, ShearWind)
    assert (wind.V_ref, wind.shear, wind.z_ref) == (11.4, 0.14, 90.0)
    assert (args[1], kwargs["dt"]) == (60.0, 0.00625)  # TMax and DT
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0] == (
        f"rollersim: note: from {deck / FST}: TMax = 60 s as --tmax, DT = 0.00625 s as --dt, InflowWind's steady wind "
        "(HWindSpeed, RefHt, PLExp) as the wind"
    )
    assert not any("TMax" in line or "InflowFile" in line for line in err[1:]), err
    # --wind and --t given: the deck's InflowWind and TMax are not used, one warning line each.
    captured.clear()
    argv = ["turbine", "--deck", str(deck / FST), "--wind", "steady", "--tmax", "5", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"{deck / FST}: TMax = 60 s is not used (the run takes --tmax)" in err
    assert f"{deck / FST}: InflowFile = {INFLOW} is not used (the wind is --wind steady)" in err
    assert captured[0][0][0].shear == 0.14  # the deck's PLExp still gives the shear


def test_deck_turbsim_wind_and_an_unsupported_wind_type(capsys, tmp_path, captured, deck):
    write_bts(deck / "w.bts", IECTurbulence(V_hub=14.0, grid=Grid(5, 5, 130.0, 130.0, 90.0), duration=2.0))
    _inflow(deck, 3, '"w.bts"    FileName_BTS   - Name of the Full field wind file to use (.bts)\n')
    assert main(["turbine", "--deck", str(deck / FST), "--out", str(tmp_path / "o")]) == 2
    wind = captured[0][0][0]
    assert read_bts(deck / "w.bts").path == wind.path
    capsys.readouterr()
    _inflow(deck, 4)
    _refused(capsys, tmp_path, ["turbine", "--deck", str(deck / FST)], "WindType = 4 is not supported; supported: 1 =")
