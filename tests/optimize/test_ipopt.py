"""The IPOPT optimum: its gradient, agreement with the grid (Fig. 7), constraint, failures, CLI."""

import argparse
import json
import os

import numpy as np
import pytest

from rollersim.blade import params
from rollersim.cli import optimize as cli
from rollersim.core.validation import InputError
from rollersim.loads.synthetic import synthetic_load
from rollersim.optimize import ipopt
from rollersim.optimize import sweep as sw
from rollersim.optimize.api import optimize
from rollersim.optimize.problem import Problem

DT = 0.01
FREE = ("freq_ratio", "mu")
FIXED = {"x0": 45.0, "mass_ratio": 0.02}


def _load(t_end):
    blade = params.paper()
    return synthetic_load(t_end, DT, omega0=blade.omega0, Omega=blade.Omega, seed=0)


@pytest.fixture(scope="module")
def short_problem():
    return Problem("paper", _load(100.0))


@pytest.mark.parametrize("eps", ipopt.EPS_SCHEDULE)
def test_gradient_agrees_with_central_differences_at_ipopts_steps(short_problem, eps):
    lo, hi = ipopt._bounds(FREE, None)
    ev = ipopt.Evaluator(short_problem, FREE, FIXED, eps)
    _u, status, _ = ipopt._solve(ev, (np.array([0.93, 0.05]) - lo) / (hi - lo), lo, hi - lo, None, 1e-6, 60)
    assert status in ipopt.SOLVED
    path = np.array(ev.history)
    steps = np.abs(np.diff(path, axis=0))
    z = path[len(path) // 2]  # a point on IPOPT's way, where the gradient is not ~0
    g = ev(z).grad_eta
    for k in range(len(FREE)):
        h = float(np.median(steps[steps[:, k] > 0, k]))  # IPOPT's typical step in this variable
        fd = []
        for step in (h, h / 2):
            zp, zm = z.copy(), z.copy()
            zp[k] += step
            zm[k] -= step
            fd.append((ev(zp).eta - ev(zm).eta) / (2 * step))
        # A central difference differs from the derivative by its truncation error c h² (curvature of η over
        # the step); Richardson's estimate of that error is (4/3)|D(h) − D(h/2)|. The exact gradient must lie
        # within twice the estimate (and 1e-6 relative, for rounding); a wrong one would not.
        bound = 2 * 4 / 3 * abs(fd[0] - fd[1]) + 1e-6 * abs(g[k])
        assert abs(g[k] - fd[0]) <= bound, (FREE[k], h, g[k], fd)


# The acceptance case: 600 s as in the paper with ROLLERSIM_FULL=1, 200 s in CI (the optimum's position
# moves little with the record length; the comparison is on one and the same load either way).
T_ACCEPT = 600.0 if os.environ.get("ROLLERSIM_FULL") == "1" else 200.0


@pytest.mark.slow
def test_ipopt_agrees_with_the_41x41_grid_for_the_four_mass_ratios(tmp_path):
    problem = Problem("paper", _load(T_ACCEPT))
    grid = sw.paper_grid()
    ds = sw.sweep(problem, grid, tmp_path / "store", progress=False).dataset
    cell_fr = grid.freq_ratio[1] - grid.freq_ratio[0]
    cell_mu = grid.mu[1] - grid.mu[0]
    for mr in grid.mass_ratio:
        best = sw.grid_optimum(ds, mr)
        opt = ipopt.optimize_problem(problem, mr, 45.0)
        assert abs(opt.freq_ratio - best["freq_ratio"]) <= cell_fr * (1 + 1e-9), (mr, opt.freq_ratio, best)
        assert abs(opt.mu - best["mu"]) <= cell_mu * (1 + 1e-9), (mr, opt.mu, best)
        assert opt.eta >= best["eta"] - 0.002, (mr, opt.eta, best["eta"])  # 0.2 percentage points


def test_theta_max_constraint_holds(short_problem):
    free = ipopt.optimize_problem(short_problem, 0.02, 45.0, n_starts=1)
    limit = 0.8 * free.theta_max
    opt = ipopt.optimize_problem(short_problem, 0.02, 45.0, theta_max=limit, n_starts=1)
    # IPOPT keeps the smooth model's max|θ| within the limit; the sign law's re-evaluation may differ by the
    # smooth/sign gap (~1 % of max|θ| at ε = 0.03), which `StartOutcome.status` would report if larger.
    assert opt.theta_max <= limit * 1.01
    assert opt.eta < free.eta  # the constraint binds: the free optimum violates it


def test_ipopt_failure_is_reported_with_its_status(short_problem, monkeypatch):
    real = ipopt._solve
    monkeypatch.setattr(ipopt, "_solve", lambda ev, u0, lo, span, th, tol, it: real(ev, u0, lo, span, th, tol, 1))
    with pytest.raises(ipopt.OptimizeError, match="Maximum_Iterations_Exceeded"):
        ipopt.optimize_problem(short_problem, 0.02, 45.0, n_starts=2)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"mass_ratio": 0.0}, "mass_ratio = 0 is outside the allowed range"),
        ({"method": "newton"}, "method = 'newton'"),
        ({"free": ("freq_ratio", "Re")}, "free = "),
        ({"theta_max": -1.0}, "theta_max = -1 rad is outside"),
        ({"bounds": {"mu": (0.05, 0.01)}}, "upper bound must exceed"),
    ],
)
def test_bad_input(kwargs, words):
    args = {"load": _load(10.0)} | kwargs
    with pytest.raises(InputError, match=words):
        optimize(**args)


def _cli(*argv):
    ap = argparse.ArgumentParser(prog="rollersim")
    cli.register(ap.add_subparsers(dest="command", required=True))
    args = ap.parse_args(list(argv))
    return args.run(args)


@pytest.mark.parametrize("method", ["ipopt", "grid"])
def test_cli_optimize_json(method, capsys):
    grid = ["--freq-ratio", "0.9:1.0:5", "--mu", "0:0.06:4"] if method == "grid" else ["--starts", "1"]
    assert _cli("optimize", "--load", "synthetic", "--tmax", "60", "--method", method, "--json", *grid) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("freq_ratio", "mu", "eta", "Re", "omega_d", "theta_max", "method", "load", "evaluations", "wall_s"):
        assert key in out, key
    assert out["method"] == method
    assert len(out["load"]["sha256"]) == 64
    assert set(out["sensitivities"]) == {"freq_ratio", "mu", "x0", "mass_ratio", "m"}
    blade = params.paper()
    assert out["Re"] == pytest.approx(45.0 * blade.Omega**2 / (out["freq_ratio"] * blade.omega0) ** 2, rel=1e-12)


def test_cli_optimize_summary(capsys):
    assert _cli("optimize", "--load", "synthetic", "--tmax", "60", "--starts", "1") == 0
    text = capsys.readouterr().out
    assert "omega_d/omega0 =" in text
    assert "d eta/d mu" in text
    assert "Solve_Succeeded" in text


def test_the_package_is_the_entry_point():
    import rollersim.optimize  # noqa: PLC0415

    opt = rollersim.optimize(load=_load(20.0), method="grid", freq_ratio="0.9:1.0:3", mu="0:0.04:3")
    assert isinstance(opt, ipopt.Optimum)
    assert opt.method == "grid"
    assert opt.evaluations == 9 + 2
    assert rollersim.optimize.sweep.TASK_CASES > 0  # the subpackage's modules stay reachable


def test_ipopts_relaxed_bounds_never_reach_the_design():
    """IPOPT evaluates up to its bound_relax_factor outside the bounds: a μ of −8e-18 failed the range check."""
    seen = []

    class Recorder:
        def __call__(self, z):
            seen.append(np.array(z))
            return type("E", (), {"eta": 0.0, "grad_eta": np.zeros(2)})()

    lo, span = np.array([0.85, 0.0]), np.array([0.2, 0.08])
    f = ipopt._Scalar("probe", Recorder(), lo, span, "eta", 1.0)
    f.value(np.array([-1e-16, 1.0 + 1e-9]))
    assert seen[0].tolist() == [0.85, 0.08]  # the bounds exactly, not beyond them
