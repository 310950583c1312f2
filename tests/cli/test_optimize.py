"""``rollersim optimize --model turbine16``: options refused before any run, one line, exit 2."""

from __future__ import annotations

import pytest

from rollersim.cli.app import main
from rollersim.optimize import coupled as cp


def _never(*args, **kwargs):
    raise AssertionError("the optimisation started before its options were checked")


BAD = [
    (["--model", "turbine16", "--objective", "rms"], "--objective = 'rms'; allowed: edge_std, total_std, max, del"),
    (["--model", "turbine16", "--method", "grid"], "--method does not apply to --model turbine16"),
    (["--model", "turbine16", "--load", "f0.csv"], "--load does not apply to --model turbine16"),
    (["--model", "turbine16", "--start", "0.95"], "--start = '0.95'; expected FREQ_RATIO,MU"),
    (["--model", "turbine16", "--start", "2,0.03"], "--start freq_ratio = 2 is outside the allowed range [0.5, 1.5]"),
    (["--model", "turbine16", "--mu", "0:0.5:3"], "--mu = 0.5 is outside the allowed range [0, 0.3]"),
    (["--model", "turbine16", "--theta-max", "4"], "--theta-max = 4 rad is outside the allowed range"),
    (["--model", "turbine16", "--workers", "0"], "--workers = 0 is outside the allowed range [1, inf)"),
    (["--model", "turbine16", "--V0", "30"], "--V0 = 30 m/s is outside the allowed range [3, 25] m/s"),
    (["--model", "turbine16", "--turbulence", "kaimal"], "argument --turbulence: invalid choice: 'kaimal'"),
    (["--model", "turbine16", "--scheduler", "http://127.0.0.1:8787"], "is a web address"),
    (["--objective", "del"], "--objective applies only to --model turbine16"),
    (["--store", "s"], "--store applies only to --model turbine16"),
]


@pytest.mark.parametrize(("argv", "expected"), BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_options_are_refused_in_one_line_before_any_run(capsys, monkeypatch, argv, expected):
    monkeypatch.setattr(cp, "optimize_coupled", _never)
    try:
        rc = main(["optimize", *argv])
    except SystemExit as stop:  # argparse's own refusals (choices) exit from the parser
        rc = stop.code
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2, err
    assert len(err) == 1, err
    assert err[0].startswith("rollersim: error: "), err
    assert expected in err[0], err


def test_options_reach_the_coupled_optimiser(capsys, monkeypatch):
    seen = {}

    def capture(problem, **kwargs):
        seen.update(kwargs, problem=problem)
        raise cp.InputError("stopped")

    monkeypatch.setattr(cp, "optimize_coupled", capture)
    argv = ["--model", "turbine16", "--objective", "del", "--start", "0.95,0.03", "--freq-ratio", "0.9,1",
            "--mu", "0.02", "--t-end", "20", "--turbulence", "paper", "--theta-max", "1"]  # fmt: skip
    assert main(["optimize", *argv]) == 2
    assert seen["objective"] == "del"
    assert seen["start"] == (0.95, 0.03)
    assert (seen["freq_ratio"], seen["mu"]) == ((0.9, 1.0), (0.02,))
    p = seen["problem"]
    assert (p.t, p.turbulence, p.theta_max, p.seed, p.V0) == (20.0, "paper", 1.0, 1, 15.0)
