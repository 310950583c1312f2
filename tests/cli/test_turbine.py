"""``rollersim turbine``: the aerodynamic switches reach the run, bad values are refused before any work."""

from __future__ import annotations

import pytest

from rollersim.cli.app import main
from rollersim.turbine import run as turbine_run
from rollersim.turbine.unsteady import AeroOptions

CALLS: list[dict] = []


class StoppedError(Exception):
    """Raised by the stand-in of the run once it has recorded its keyword arguments."""


def _capture(*args, **kwargs):
    CALLS.append(kwargs)
    raise StoppedError("the run is not needed")


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        ([], AeroOptions()),
        (
            ["--induction", "frozen", "--dbemt", "constant", "--tau1", "2.5", "--no-dynamic-stall"],
            AeroOptions("frozen", "constant", 2.5, False, True),
        ),
        (
            ["--dbemt", "time-dependent", "--no-tower-influence"],
            AeroOptions(dbemt="time-dependent", tower_influence=False),
        ),
    ],
)
def test_switches_reach_the_run(monkeypatch, tmp_path, argv, expected):
    monkeypatch.setattr(turbine_run, "turbine", _capture)
    CALLS.clear()
    main(["turbine", "--tmax", "1", "--out", str(tmp_path / "o"), *argv])  # 1: the stand-in's error
    assert CALLS[0]["aero_options"] == expected


def test_a_bad_choice_is_refused(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(turbine_run, "turbine", _capture)
    with pytest.raises(SystemExit) as stop:
        main(["turbine", "--induction", "steady", "--out", str(tmp_path / "o")])
    assert stop.value.code == 2
    assert "--induction: invalid choice: 'steady'" in capsys.readouterr().err


def test_a_damper_the_blade_cannot_hold_is_refused_before_any_work(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(turbine_run, "turbine", _capture)
    CALLS.clear()
    # 0.5 m0 of the NREL 5 MW mode: a 710-kg steel ball 0.56 m across, in a section 0.54 m thick at 45 m.
    assert main(["turbine", "--damper", "--mass-ratio", "0.5", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert err[0].startswith("rollersim: error: damper.r = ")
    assert CALLS == []
    assert not (tmp_path / "o").exists()


def test_a_heavy_damper_that_fits_warns_in_one_line_and_x0_may_be_from_the_root(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(turbine_run, "turbine", _capture)
    CALLS.clear()
    argv = ["turbine", "--damper", "--mass-ratio", "0.08", "--x0", "43.5", "--x0-origin", "root"]
    main([*argv, "--out", str(tmp_path / "o")])  # 1: the stand-in's error
    warnings_ = [line for line in capsys.readouterr().err.splitlines() if line.startswith("rollersim: warning:")]
    assert len(warnings_) == 1
    assert warnings_[0].startswith("rollersim: warning: damper.m = ")
    assert CALLS[0]["x0"] == pytest.approx(45.0)  # 43.5 m from the root of the NREL 5 MW (hub radius 1.5 m)


def test_family_tmd_runs_a_den_hartog_tmd_tuned_on_the_consistent_blade(monkeypatch, tmp_path):
    # --damper --family tmd: a LinearTMD in each blade, Den Hartog's tuning (Den Hartog 1956, ch. 3) on the
    # consistent reduced model's blade at the run's V0 (`reduced.consistent_blade`), the mass m/m0 of it.
    from rollersim.blade.params import LinearTMD  # noqa: PLC0415
    from rollersim.turbine.reduced import consistent_blade  # noqa: PLC0415

    monkeypatch.setattr(turbine_run, "turbine", _capture)
    CALLS.clear()
    main(["turbine", "--damper", "--family", "tmd", "--out", str(tmp_path / "o")])  # 1: the stand-in's error
    tmd = CALLS[0]["damper"]
    assert tmd == LinearTMD.from_den_hartog(consistent_blade(15.0, x0=45.0), 0.02)
    assert tmd.notes["tuning"] == "den_hartog"
    CALLS.clear()
    argv = ["--freq-ratio", "0.97", "--damping-ratio", "0.06", "--mass-ratio", "0.03"]
    main(["turbine", "--damper", "--family", "tmd", *argv, "--out", str(tmp_path / "o")])
    assert CALLS[0]["damper"] == LinearTMD.from_tuning(consistent_blade(15.0, x0=45.0), 0.03, 0.97, 0.06)


@pytest.mark.parametrize(
    ("argv", "start"),
    [
        (["--family", "tmd"], "--family tmd applies only with --damper"),
        (["--damper", "--damping-ratio", "0.05"], "--damping-ratio is a linear TMD's"),
        (["--damper", "--family", "tmd", "--friction", "smooth"], "--friction is the roller's friction law"),
        (["--damper", "--family", "tmd", "--damping-ratio", "1.5"], "--damping-ratio = 1.5"),
        (["--damper", "--family", "tmd", "--mass-ratio", "0"], "--mass-ratio = 0"),
    ],
)
def test_bad_tmd_options_are_refused_in_one_line_before_any_work(monkeypatch, tmp_path, capsys, argv, start):
    monkeypatch.setattr(turbine_run, "turbine", _capture)
    CALLS.clear()
    assert main(["turbine", *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert err[0].startswith(f"rollersim: error: {start}")
    assert CALLS == []
    assert not (tmp_path / "o").exists()
