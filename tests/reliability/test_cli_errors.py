"""No traceback reaches a user: one line and exit 2 for expected errors, a hint for bugs, signals."""

from __future__ import annotations

import pytest

from rollersim.cli import app as cli
from rollersim.cli import validate


def _run(capsys, *argv: str) -> tuple[int, str]:
    rc = cli.main(list(argv))
    return rc, capsys.readouterr().err


BAD = [
    (["simulate", "--mass-ratio", "-1"], "--mass-ratio = -1 is outside the allowed range (0, 1]"),
    (["simulate", "--mu", "nan"], "--mu must be finite"),
    (["simulate", "--x0", "100"], "--x0 (from the hub centre) = 100 m is outside the allowed range [1.5, 63] m"),
    (["simulate", "--preset", "nope"], "preset = 'nope'"),
    (["simulate", "--load", "synthetic", "--dt", "0.3"], "dt = 0.3 s is too coarse"),
    (["simulate", "--load", "synthetic", "--dt", "0"], "--dt = 0 s is outside the allowed range"),
    (["simulate", "--dt", "0"], "--dt = 0 s is outside the allowed range"),
    (["simulate", "--V0", "-1"], "--V0 = -1 m/s is outside the allowed range [3, 25] m/s: it is below"),
    (["simulate", "--ti", "2"], "--ti = 2 is outside the allowed range [0, 1]"),
    (["simulate", "--load", "synthetic", "--V0", "12"], "--V0 applies only to turbine loads"),
    (["simulate", "--load", "synthetic", "--f0-part", "total"], "--f0-part applies only to turbine loads"),
    (["simulate", "--load", "synthetic", "--reduced-model", "paper"], "--reduced-model applies only to turbine loads"),
    (["simulate", "--preset", "paper"], "--preset applies to --reduced-model paper"),
    (["sweep", "--load", "turbine", "--preset", "nrel5mw"], "--preset applies to --reduced-model paper"),
    (["bench", "turbine", "--keep", "x"], "--keep applies only to `bench paper`"),
    (["paper", "--only", "fig7_fig8", "--out", "/proc/no/such"], "/proc/no"),
    (["simulate", "--load", "/no/such/load.csv"], "/no/such/load.csv"),
    (["simulate", "--eps", "0.1"], "--eps applies only to --friction smooth"),
    (["simulate", "--load", "f.csv", "--tmax", "10"], "--tmax applies only to generated loads"),
    (["simulate", "--load", "f.csv", "--seed", "2", "--dt", "0.1"], "--dt, --seed apply only to generated loads"),
    (["simulate", "--load", "f.csv", "--V0", "12", "--ti", "0.2"], "--V0, --ti apply only to generated loads"),
    (
        ["simulate", "--load", "synthetic", "--dt", "1e-12", "--tmax", "1e-10"],
        "too fine for the synthetic load's band-pass filter",
    ),
    (["simulate", "--load", "synthetic", "--dt", "1e-6", "--tmax", "1e7"], "needs about"),
    (["export-c", "--model", "nope"], "nope"),
    (["validate", "nope"], "validate: unknown section(s) nope"),
]


@pytest.mark.parametrize(("argv", "expected"), BAD, ids=[" ".join(a) for a, _ in BAD])
def test_expected_errors_are_one_line_exit_2(capsys, tmp_path, argv, expected):
    rc, err = _run(capsys, *argv, *(["--out", str(tmp_path / "o")] if argv[0] == "simulate" else []))
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert expected in lines[0], err
    assert "Traceback" not in err
    assert "np.float64" not in err
    assert not (tmp_path / "o").exists()


def test_out_that_is_a_file_is_refused_before_the_computation(capsys, tmp_path):
    (tmp_path / "out").write_text("x")
    rc, err = _run(capsys, "simulate", "--tmax", "1e6", "--out", str(tmp_path / "out"))
    assert rc == 2
    assert err.strip() == f"rollersim: error: {tmp_path / 'out'} exists and is not a folder; choose another --out"
    assert (tmp_path / "out").read_text() == "x"


def _boom(argv):
    raise RuntimeError("an unforeseen bug")


def test_unexpected_errors_give_one_line_with_a_hint_and_the_traceback_under_debug(capsys, monkeypatch):
    monkeypatch.setattr(cli, "_dispatch", _boom)
    rc, err = _run(capsys, "simulate")
    assert rc == 1
    assert err.strip().splitlines() == [
        "rollersim: internal error (RuntimeError: an unforeseen bug); "
        "rerun with --debug for the traceback, and please report it"
    ]
    rc, err = _run(capsys, "simulate", "--debug")
    assert rc == 1
    assert "Traceback (most recent call last)" in err
    assert "an unforeseen bug" in err


def _interrupt(argv):
    raise KeyboardInterrupt


def test_ctrl_c_exits_130_with_one_word(capsys, monkeypatch):
    monkeypatch.setattr(cli, "_dispatch", _interrupt)
    rc, err = _run(capsys, "simulate")
    assert (rc, err.strip()) == (130, "rollersim: interrupted")


def test_warnings_are_one_line_each(capsys, tmp_path):
    rc, err = _run(
        capsys,
        "simulate",
        "--preset",
        "nrel5mw",
        "--x0",
        "3",
        "--load",
        "synthetic",
        "--tmax",
        "10",
        "--out",
        str(tmp_path / "o"),
    )
    assert rc == 0, err
    warning_lines = [ln for ln in err.splitlines() if ln.startswith("rollersim: warning:")]
    assert len(warning_lines) == 1
    assert "blade.x0 = 3 m" in warning_lines[0]
    assert "warnings.warn" not in err


def fake_section(out_dir, quick=False, progress=None):
    for done in range(3):
        progress(done, 2)
    (out_dir / "fake.png").write_bytes(b"png")
    return f"## fake (quick={quick})\n"


def test_validate_writes_its_sections_and_plots_as_one_set(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(validate._VALIDATION_SECTIONS, "fake", f"{__name__}:fake_section")
    rc, err = _run(capsys, "validate", "fake", "--quick", "--out", str(tmp_path / "v"))
    assert rc == 0, err
    progress = [line.split(" [")[0] for line in err.splitlines() if line.startswith("validate fake: ")]
    assert progress == ["validate fake: 50% 1/2", "validate fake: 100% 2/2"], err
    assert sorted(p.name for p in (tmp_path / "v").iterdir()) == [".rollersim-output.json", "fake.png", "report.md"]
    assert "## fake (quick=True)" in (tmp_path / "v" / "report.md").read_text()
