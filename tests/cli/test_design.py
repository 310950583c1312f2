"""``rollersim design`` (rollersim.cli.design): every bad input refused in one line, exit 2, before any computation."""

import shutil
import time
from pathlib import Path

import pytest

from rollersim.cli import app as cli

DECK = Path(__file__).resolve().parents[3] / "shared" / "data" / "nrel5mw"


def _refused(capsys, tmp_path, *options) -> str:
    """Run `design` with `options`: exit 2, one error line, nothing written, before any computation."""
    out = tmp_path / "out"
    start = time.perf_counter()
    assert cli.main(["design", "--quick", "--out", str(out), *options]) == 2
    # Before any computation: no load generated, no turbine run (a run takes seconds; reading a deck ~5 s).
    assert time.perf_counter() - start < 15
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("rollersim: error: ")
    assert not out.exists()
    return err[0]


def test_a_climate_whose_bins_miss_the_operating_range_is_refused(capsys, tmp_path):
    table = tmp_path / "site.csv"
    table.write_text("V,probability\n" + "".join(f"{v},{1 / 6}\n" for v in range(3, 15, 2)))  # 3-13 m/s only
    line = _refused(capsys, tmp_path, "--bin-table", str(table))
    assert "no row in the wind bin [14, 25] m/s" in line  # --quick: 2 bins of 11 m/s


def test_a_mass_budget_below_every_design_is_refused(capsys, tmp_path):
    line = _refused(capsys, tmp_path, "--mass-budget", "5")
    assert "--mass-budget = 5 kg is below the lightest design's" in line


def test_a_position_outside_the_blade_is_refused(capsys, tmp_path):
    line = _refused(capsys, tmp_path, "--x0", "40,70")
    assert "--x0 = 70 m is outside the blade: allowed (1.5, 63) m" in line


def test_a_deck_the_turbine_model_cannot_take_is_refused(capsys, tmp_path):
    if not (DECK / "NREL-5MW.fst").is_file():
        pytest.skip(f"NREL 5 MW OpenFAST reference deck not found in {DECK}")
    deck = tmp_path / "deck"
    shutil.copytree(DECK, deck)
    ed = deck / "NRELOffshrBsline5MW_Onshore_ElastoDyn.dat"
    ed.write_text(ed.read_text().replace("          3   NumBl", "          2   NumBl"))
    line = _refused(capsys, tmp_path, "--deck", str(deck / "NREL-5MW.fst"))
    assert "NumBl" in line


def test_other_options_are_refused_with_their_range(capsys, tmp_path):
    line = _refused(capsys, tmp_path, "--family", "disc")
    assert "--family = 'disc'; allowed: ball, cylinder, flywheel, tmd" in line
    line = _refused(capsys, tmp_path, "--family", "tmd", "--damping-ratio", "0.05,1.5")
    assert "--damping-ratio = 1.5 is outside the allowed range [0, 1]" in line
    assert "--objective" in _refused(capsys, tmp_path, "--objective", "cost")
    assert "IEC wind class" in _refused(capsys, tmp_path, "--iec-class", "IV")
    assert "--weibull" in _refused(capsys, tmp_path, "--weibull", "2")
    assert "got --iec-class and --weibull" in _refused(capsys, tmp_path, "--iec-class", "II", "--weibull", "2,9")
