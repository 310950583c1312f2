"""Bad inputs to `simulate` and to ``rollersim simulate``: an InputError (exit 2) naming the field and its
allowed range, and, from the CLI, no output written."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from rollersim.blade import params
from rollersim.blade.simulate import RK4_STABILITY, simulate
from rollersim.cli.app import main
from rollersim.core.artefacts import load_model
from rollersim.core.validation import InputError
from rollersim.loads.format import write_load
from rollersim.loads.record import LoadRecord

DT = 0.01
N = 100  # steps: 1 s


@pytest.fixture(scope="module")
def blade():
    return params.paper()


@pytest.fixture(scope="module")
def damper(blade):
    return params.RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031)


def _record(n=N, dt=DT, f0=None):
    t = dt * np.arange(n + 1)
    return LoadRecord(t=t, f0=np.zeros(n + 1) if f0 is None else f0, label="test", synthetic=False)


def _error(fn, *args, **kwargs) -> str:
    with pytest.raises(InputError) as info:
        fn(*args, **kwargs)
    return str(info.value)


def _has(msg: str, *parts: str) -> None:
    for part in parts:
        assert part in msg, f"{part!r} not in: {msg}"


def _max_abs_eigenvalue(model_name, blade, damper, variant="", eps=1e-3):
    """max |λ| of ∂ẋ/∂x at rest, computed here from the generated xdot (not from simulate's helper)."""
    model = load_model(model_name)
    values = params.parameter_values(blade, damper, eps)
    p = np.array([values[k] for k in model.param_names])
    f = model.function("xdot", variant)
    x = ca.SX.sym("x", len(model.state_names))
    A = ca.Function("A", [x], [ca.jacobian(f(x, 0.0, 0.0, p), x)])(np.zeros(len(model.state_names)))
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(A)))))


# --- the load ----------------------------------------------------------------------------------------


def test_nan_in_load_array(blade, damper):
    f0 = np.zeros(N + 1)
    f0[37] = np.nan
    msg = _error(simulate, blade, damper, f0, dt=DT)
    _has(msg, "load.f0", "finite", "index 37")
    f0[37] = np.inf
    assert "load.f0" in _error(simulate, blade, None, f0, dt=DT)


def test_nan_in_load_record():
    f0 = np.zeros(N + 1)
    f0[5] = np.nan
    msg = _error(_record, f0=f0)
    _has(msg, "load.f0", "index 5")


@pytest.mark.parametrize("t_end", [0.5, 2.0])
def test_wrong_load_length(blade, damper, t_end):
    msg = _error(simulate, blade, damper, _record(), t_end=t_end)
    need = round(t_end / DT) + 1
    _has(msg, f"load has {N + 1} samples", f"needs {need}")
    # Same with a plain array and explicit dt.
    msg = _error(simulate, blade, damper, np.zeros(N + 1), dt=DT, t_end=t_end)
    assert f"needs {need}" in msg, msg


def test_dt_mismatch_vs_record(blade, damper):
    for dt in (0.02, 0.005, DT * (1 + 1e-6)):
        msg = _error(simulate, blade, damper, _record(), dt=dt)
        _has(msg, "load.dt", "differs from the simulation's dt", "1e-09")
    # Within the relative 1e-9 the record is accepted.
    assert simulate(blade, damper, _record(), dt=DT * (1 + 1e-12)).t.size == N + 1


def test_load_shape_and_missing_dt(blade, damper):
    msg = _error(simulate, blade, damper, np.zeros((2, N + 1)), dt=DT)
    _has(msg, "load must be", "1-D", "(2, 101)")
    msg = _error(simulate, blade, damper, np.zeros(N + 1))
    assert "dt is required" in msg, msg


@pytest.mark.parametrize("dt", [0.0, -0.01, math.nan])
def test_non_positive_dt(blade, damper, dt):
    msg = _error(simulate, blade, damper, np.zeros(N + 1), dt=dt)
    assert "dt" in msg, msg
    if not math.isnan(dt):
        assert "(0, inf] s" in msg, msg


def test_t_end_shorter_than_dt(blade, damper):
    msg = _error(simulate, blade, damper, _record(), t_end=0.001)
    _has(msg, "t_end", "[0.01, inf] s")


# --- the time step -----------------------------------------------------------------------------------


@pytest.mark.parametrize("with_damper", [True, False])
def test_unstable_dt_refused_with_its_range(blade, damper, with_damper):
    d = damper if with_damper else None
    msg = _error(simulate, blade, d, np.zeros(11), dt=0.5)
    limit = RK4_STABILITY / _max_abs_eigenvalue("blade_roller" if with_damper else "blade", blade, d)
    assert 0.3 < limit < 0.5  # |λ|max ≈ ω of the blade's edgewise mode, 6.6–6.7 rad/s
    _has(msg, "dt = 0.5 s is outside the allowed range", f"(0, {limit:.4g}) s")
    # Just inside the limit RK4 is stable but not accurate: accepted only when asked, with a warning.
    with pytest.raises(InputError, match="too coarse for an accurate result"):
        simulate(blade, d, np.zeros(11), dt=0.98 * limit)
    with pytest.warns(RuntimeWarning, match="too coarse"):
        simulate(blade, d, np.zeros(11), dt=0.98 * limit, allow_coarse_dt=True)


def test_smooth_friction_small_eps_refused_mentioning_eps(blade, damper):
    # tanh(θ̇/ε) adds a damping rate ~ μ m x0 Ω²/(me Re ε) ≈ 0.88/ε rad/s: 880 rad/s at ε = 1e-3.
    msg = _error(simulate, blade, damper, np.zeros(N + 1), dt=DT, friction="smooth", eps=1e-3)
    limit = RK4_STABILITY / _max_abs_eigenvalue("blade_roller", blade, damper, "smooth", 1e-3)
    assert limit < DT
    _has(msg, "dt = 0.01 s", f"(0, {limit:.4g}) s", "eps")
    # The same eps is fine with sign friction, and a larger eps is accepted at this dt.
    simulate(blade, damper, np.zeros(N + 1), dt=DT, friction="sign", eps=1e-3)
    simulate(blade, damper, np.zeros(N + 1), dt=DT, friction="smooth", eps=0.1)


@pytest.mark.parametrize("eps", [0.0, -1.0, math.nan])
def test_bad_eps(blade, damper, eps):
    msg = _error(simulate, blade, damper, np.zeros(N + 1), dt=DT, friction="smooth", eps=eps)
    assert "eps" in msg, msg
    if not math.isnan(eps):
        assert "(0, inf] rad/s" in msg, msg


# --- initial state, friction, backend ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("with_damper", "initial", "shape"),
    [
        (True, np.zeros(3), "(3,)"),
        (True, np.zeros(5), "(5,)"),
        (True, np.zeros((2, 2)), "(2, 2)"),
        (False, np.zeros(4), "(4,)"),
        (False, [0.1], "(1,)"),
    ],
)
def test_bad_initial_shape(blade, damper, with_damper, initial, shape):
    msg = _error(simulate, blade, damper if with_damper else None, np.zeros(N + 1), dt=DT, initial=initial)
    names = "q, theta, q_dot, theta_dot" if with_damper else "q, q_dot"
    count = 4 if with_damper else 2
    assert f"initial must hold {count} values ({names}); got {shape}" in msg, msg


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_initial(blade, damper, bad):
    msg = _error(simulate, blade, damper, np.zeros(N + 1), dt=DT, initial=[0.0, 0.0, bad, 0.0])
    _has(msg, "initial must be finite", "index 2")


@pytest.mark.parametrize("friction", ["coulomb", "Sign", "", "tanh"])
def test_bad_friction(blade, damper, friction):
    msg = _error(simulate, blade, damper, np.zeros(N + 1), dt=DT, friction=friction)
    _has(msg, f"friction = {friction!r}", "'sign', 'smooth'")


@pytest.mark.parametrize("backend", ["gpu", "C", ""])
def test_bad_backend(blade, damper, backend):
    msg = _error(simulate, blade, damper, np.zeros(N + 1), dt=DT, backend=backend)
    _has(msg, "backend", "'compiled', 'vm'")


# --- the CLI -----------------------------------------------------------------------------------------


def _load_csv(path, n=1000, dt=DT, f0=None):
    t = dt * np.arange(n + 1)
    rec = LoadRecord(t=t, f0=np.full(n + 1, 1000.0) if f0 is None else f0, label="file", synthetic=False)
    return write_load(rec, path)


def _edit_rows(path, edit):
    """Rewrite the data rows of a CSV load written by write_load through `edit(rows) -> rows`."""
    lines = path.read_text().splitlines()
    head = lines.index("t,f0") + 1
    path.write_text("\n".join(lines[:head] + edit(lines[head:])) + "\n")
    return path


def _nan_at(k):
    def edit(rows):
        rows[k] = rows[k].split(",")[0] + ",nan"
        return rows

    return edit


def _drop(k):
    def edit(rows):
        del rows[k]
        return rows

    return edit


def _assert_refused(capsys, argv, out, field, *more):
    rc = main(["simulate", "--out", str(out), *argv])
    cap = capsys.readouterr()
    assert rc == 2, cap.err
    assert cap.err.startswith("rollersim: error: "), cap.err
    _has(cap.err, field, *more)
    assert "reduction ratio" not in cap.out


CLI_CASES = [
    # (id, argv, file setup or None, field named, other texts)
    ("negative-mass-ratio", ["--mass-ratio", "-0.02"], None, "--mass-ratio", "(0, 1]"),
    ("zero-mass-ratio", ["--mass-ratio", "0"], None, "--mass-ratio", "(0, 1]"),
    ("re-beyond-x0", ["--freq-ratio", "0.1"], None, "damper.Re", "< x0 = 45 m"),
    ("negative-mu", ["--mu", "-0.1"], None, "--mu", "[0, 1]"),
    ("smooth-small-eps", ["--friction", "smooth", "--load", "synthetic", "--tmax", "10"], None, "dt = 0.01 s", "eps"),
    ("load-nan", [], ("nan.csv", _nan_at(300)), "f0", "must be finite"),
    ("load-dropped-row", [], ("gap.csv", _drop(500)), "(t)", "uniformly spaced"),
    ("load-dt-too-coarse", [], ("coarse.csv", 0.5), "dt = 0.5 s", "outside the allowed range (0, "),
    ("load-missing", [], ("missing.csv", None), "missing.csv", "does not exist"),
]


@pytest.mark.parametrize("case", [c[1:] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES])
@pytest.mark.parametrize("out_exists", [False, True])
def test_cli_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, case, out_exists):
    argv, setup, field, more = case
    argv = list(argv)
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    if setup is not None:
        name, how = setup
        path = inputs / name
        if callable(how):
            _edit_rows(_load_csv(path), how)
        elif how is not None:  # a coarse time step (s); 20 samples
            _load_csv(path, n=20, dt=how)
        argv += ["--load", str(path)]
    before = sorted(p.name for p in inputs.iterdir())
    out = tmp_path / "out"
    if out_exists:
        out.mkdir()
    _assert_refused(capsys, argv, out, field, more)
    if out_exists:
        assert list(out.iterdir()) == []
    else:
        assert not out.exists()
    assert sorted(p.name for p in inputs.iterdir()) == before  # no stray temporary files either
    assert sorted(p.name for p in tmp_path.iterdir()) == (["inputs", "out"] if out_exists else ["inputs"])


def test_cli_error_after_simulation_writes_nothing(tmp_path, capsys):
    path = _load_csv(tmp_path / "zero.csv", n=200, f0=np.zeros(201))
    out = tmp_path / "out"
    rc = main(["simulate", "--load", str(path), "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 2, cap.err
    _has(cap.err, "standard deviation 0")
    assert not out.exists() or list(out.iterdir()) == [], sorted(p.name for p in out.iterdir())
