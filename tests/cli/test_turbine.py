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
    main(["turbine", "--tmax", "1", "--out", str(tmp_path / "o.nc"), *argv])  # 1: the stand-in's error
    assert CALLS[0]["aero_options"] == expected


def test_a_bad_choice_is_refused(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(turbine_run, "turbine", _capture)
    with pytest.raises(SystemExit) as stop:
        main(["turbine", "--induction", "steady", "--out", str(tmp_path / "o.nc")])
    assert stop.value.code == 2
    assert "--induction: invalid choice: 'steady'" in capsys.readouterr().err
