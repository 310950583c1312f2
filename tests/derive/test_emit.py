"""The SymPy → CasADi emitter (derive.emit) and the committed artefacts it wrote (generated/)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from derive import blade_roller as br
from derive.__main__ import MODEL_NAMES
from derive.emit import Translator, _expanded, _ldl_solve, hoist, horner, translate
from derive.lagrange import equations_of_motion

ROOT = Path(__file__).resolve().parents[2]
GENERATED = ROOT / "generated"
BASELINE = Path(__file__).with_name("op_counts.json")

x, y, z = sp.symbols("x y z", real=True)
X, Y, Z = (ca.SX.sym(n) for n in "xyz")
LEAVES = {x: X, y: Y, z: Z}
N_POINTS = 200


def evaluate_both(exprs, lo, hi, points=None, seed=0):
    """Each expression through the Translator (CasADi VM) and through SymPy's NumPy lambdify.

    Returns two arrays (len(exprs), n_points).
    """
    if points is None:
        points = np.random.default_rng(seed).uniform(lo, hi, size=(3, N_POINTS))
    tr = Translator(LEAVES)
    fn = ca.Function("f", [X, Y, Z], [ca.vertcat(*(tr(e) for e in exprs))]).map(points.shape[1])
    got = np.array(fn(*(p[None, :] for p in points)))
    want = np.array(
        [
            np.broadcast_to(
                np.asarray(sp.lambdify((x, y, z), e, modules="numpy")(*points), dtype=float), points.shape[1]
            )
            for e in exprs
        ]
    )
    return got, want


# Each case: expression and the interval the three variables are drawn from (inside the function's domain).
CASES = {
    "sin": (sp.sin(x), -10, 10),
    "cos": (sp.cos(x), -10, 10),
    "tan": (sp.tan(x), -1.5, 1.5),
    "asin": (sp.asin(x), -0.99, 0.99),
    "acos": (sp.acos(x), -0.99, 0.99),
    "atan": (sp.atan(x), -50, 50),
    "sinh": (sp.sinh(x), -5, 5),
    "cosh": (sp.cosh(x), -5, 5),
    "tanh": (sp.tanh(x), -5, 5),
    "exp": (sp.exp(x), -20, 20),
    "log": (sp.log(x), 1e-3, 1e3),
    "Abs": (sp.Abs(x), -5, 5),
    "sign": (sp.sign(x), -5, 5),
    "sqrt": (sp.sqrt(x), 0, 100),
    "pow_2": (x**2, -5, 5),
    "pow_7": (x**7, -3, 3),
    "pow_neg1": (1 / x, 0.1, 5),
    "pow_neg2": (x**-2, -5, -0.1),
    "pow_neg5": (x**-5, 0.2, 3),
    "pow_neg_half": (x ** sp.Rational(-1, 2), 0.01, 100),
    "pow_three_halves": (x ** sp.Rational(3, 2), 0, 10),
    "pow_neg_two_thirds": (x ** sp.Rational(-2, 3), 0.01, 10),
    "pow_symbolic": (x**y, 0.1, 3),
    "pow_symbolic_exponent_numeric_base": (2**x + x ** (y - z), 0.1, 3),
    "atan2": (sp.atan2(y, x), -3, 3),
    "Min": (sp.Min(x, y, z), -3, 3),
    "Max": (sp.Max(x, y, z), -3, 3),
    "Piecewise": (sp.Piecewise((x, x < y), (y**2, x >= z), (z, True)), -3, 3),
    "lt": (x < y, -1, 1),
    "le": (x <= y, -1, 1),
    "gt": (x > y, -1, 1),
    "ge": (x >= y, -1, 1),
    "constants": (sp.Rational(1, 3) * x - sp.Float(2.5) * y + 7 * z - sp.Integer(4), -5, 5),
    "composite": (sp.exp(-(x**2)) * sp.cos(y * z) / (1 + sp.Abs(x * y)) + sp.atan2(z, x**2 + 1), -3, 3),
}


@pytest.mark.parametrize("case", CASES)
def test_translator_matches_lambdify(case):
    expr, lo, hi = CASES[case]
    got, want = evaluate_both([expr], lo, hi)
    # 1e-13 relative: both sides evaluate one libm call (or a handful of flops) per point, so they differ
    # by a few ulps (~1e-16 relative) at most; exact results (sign, relationals, Min/Max) must be equal.
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=0)


def test_relationals_equality_and_ties():
    # Eq/Ne need equal arguments to be interesting; ties exercise <= and >= at equality.
    rng = np.random.default_rng(1)
    xs = rng.uniform(-1, 1, N_POINTS)
    ys = np.where(rng.random(N_POINTS) < 0.5, xs, rng.uniform(-1, 1, N_POINTS))
    points = np.vstack([xs, ys, np.zeros(N_POINTS)])
    exprs = [sp.Eq(x, y), sp.Ne(x, y), x <= y, x >= y, x < y, x > y]
    got, want = evaluate_both(exprs, None, None, points=points)
    assert 0 < want[0].sum() < N_POINTS  # both outcomes present
    np.testing.assert_array_equal(got, want)


def test_piecewise_guard_at_singularity():
    # The branch not taken must not leak its NaN/inf: sin(x)/x guarded at x = 0.
    expr = sp.Piecewise((sp.sin(x) / x, sp.Ne(x, 0)), (1, True))
    fn = ca.Function("f", [X], [Translator(LEAVES)(expr)])
    assert float(fn(0.0)) == 1.0
    assert float(fn(0.5)) == pytest.approx(np.sin(0.5) / 0.5, rel=1e-15)


def test_sign_at_zero():
    fn = ca.Function("f", [X], [Translator(LEAVES)(sp.sign(x))])
    assert float(fn(0.0)) == 0.0  # like numpy.sign and SymPy's sign(0)


@pytest.mark.parametrize(
    "expr",
    [sp.erf(x), sp.gamma(x), sp.asinh(x), sp.floor(x), sp.besselj(0, x)],
    ids=lambda e: type(e).__name__,
)
def test_unsupported_function_raises_naming_it(expr):
    name = type(expr).__name__
    with pytest.raises(NotImplementedError, match=rf"no CasADi translation for {name}\b"):
        Translator(LEAVES)(sp.sin(x) + expr)


def test_piecewise_without_default_branch_raises():
    with pytest.raises(NotImplementedError, match="final True branch"):
        Translator(LEAVES)(sp.Piecewise((x, x < 0), (y, x > 1)))


def test_stray_symbol_raises():
    w = sp.Symbol("w", real=True)
    with pytest.raises(KeyError, match="symbol w is not an argument"):
        Translator(LEAVES)(x * sp.cos(w))
    with pytest.raises(KeyError, match="symbol w is not an argument"):
        translate([x + y, sp.sin(x + y) * w], LEAVES)


def test_translate_shares_subexpressions():
    # CSE over the whole list: sin(xy + z), common to all three expressions, is computed once.
    s = sp.sin(x * y + z)
    exprs = [s * x, s**2 + y, sp.exp(s) - z]
    fn = ca.Function("f", [X, Y, Z], [ca.vertcat(*translate(exprs, LEAVES))])
    assert sum(fn.instruction_id(k) == ca.OP_SIN for k in range(fn.n_instructions())) == 1
    points = np.random.default_rng(2).uniform(-2, 2, size=(3, N_POINTS))
    got = np.array(fn.map(N_POINTS)(*(p[None, :] for p in points)))
    _, want = evaluate_both(exprs, None, None, points=points)
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=0)  # as in test_translator_matches_lambdify


# ---------------------------------------------------------------- hoist


def test_hoist_small_example():
    a, b, c = sp.symbols("a b c", real=True)
    params = {a, b, c}
    exprs = [a * b * x + c * x + a * b * sp.cos(b * y), a * b * sp.cos(b * y) + 3 * z]
    coefs, reduced = hoist(exprs, params)
    for coef in coefs:
        assert coef.free_symbols <= params
    assert len(set(coefs)) == len(coefs)  # equal coefficients are shared, not repeated
    assert a * b in coefs  # cos(by)'s coefficient, shared by both expressions
    csyms = {sp.Symbol(f"coef_{i}", real=True): cf for i, cf in enumerate(coefs)}
    for e, r in zip(exprs, reduced, strict=True):
        assert sp.expand(r.subs(csyms) - e) == 0
    # b is still read by the state-dependent factor cos(by), never by a coefficient-only term.
    assert reduced[0].has(sp.cos(b * y))


def test_expanded_is_sympy_expand_with_its_argument_order():
    # hoist expands only the terms that are no monomials yet; the result must be sympy.expand's expression
    # itself, argument order included (the artefacts are byte-identical to a full expansion).
    a, b = sp.symbols("a b", real=True)
    cases = [
        3 * a * x**2 * sp.cos(y) + a * (x + y) * z - b * sp.sin(x + 2 * sp.pi / 3) + (x + a) ** 2,
        a * b * x + b * sp.cos(b * (x + y)) * z - a * b * x,  # a cancelling term, a sum inside a function
        x * sp.exp(a + b) + x / (y + 1),  # factors that expand themselves (exp of a sum, a rational function)
        a * (x + 1),  # a single term
    ]
    for e in cases:
        got, want = _expanded(e), sp.expand(e)
        assert got == want
        assert sp.Add.make_args(got) == sp.Add.make_args(want)


@pytest.fixture(scope="module")
def roller_eom():
    return equations_of_motion(br.blade_roller_system(smooth=False))


def test_hoist_blade_roller_equals_original(roller_eom):
    system = roller_eom.system
    exprs = [*roller_eom.M, *roller_eom.f]
    coefs, reduced = hoist(exprs, set(system.params))
    params = set(system.params)
    states = {*system.q, *system.qd, system.t, *system.inputs}
    csyms = {sp.Symbol(f"coef_{i}", real=True): cf for i, cf in enumerate(coefs)}
    for coef in coefs:
        assert coef.free_symbols <= params
    for r in reduced:
        assert r.free_symbols <= params | states | set(csyms)
    for e, r in zip(exprs, reduced, strict=True):
        assert sp.expand(r.subs(csyms) - e) == 0
    # The generated coefficient vector has one entry per hoisted coefficient.
    fns = load_functions("blade_roller")
    assert fns["blade_roller_coeffs"].size1_out(0) == len(coefs)
    assert fns["blade_roller_xdot_coeffs"].size1_in(4) == len(coefs)


def test_horner_equals_the_expanded_sum():
    c0, c1, c2 = sp.symbols("coef_0 coef_1 coef_2", real=True)
    e = c0 * x**2 * y + 3 * c1 * x * y * sp.cos(z) + c2 * x * sp.cos(z) ** 2 - c0 * y + c2
    h = horner(e, frozenset((c0, c1, c2)))
    assert sp.expand(h - e) == 0
    # x, in four of the five terms, is taken out first; the coefficients stay inside.
    assert any(isinstance(a, sp.Mul) and x in a.args for a in sp.Add.make_args(h))
    assert sp.count_ops(h) < sp.count_ops(e)


@pytest.mark.parametrize("seed", range(5))
def test_ldl_solve_of_a_badly_scaled_arrow_matrix(seed):
    # The turbine's pattern in small: leaf DOFs coupled to the hub block only, diagonal from 1 to 1e6
    # (cond ≈ 1e6, as the turbine's M). The sparse LDLᵀ must agree with a 40-digit solve to the rounding of
    # the diagonally scaled matrix (cond ≈ 10 here), ~1e-15, far below LAPACK's cond · eps ≈ 1e-10 bound.
    import mpmath  # noqa: PLC0415

    rng = np.random.default_rng(seed)
    n_leaf, n_hub = 6, 4
    n = n_leaf + n_hub
    B = rng.normal(size=(n, n)) * 0.3
    A = B @ B.T + n * np.eye(n)
    A[:n_leaf, :n_leaf] = np.diag(np.diag(A)[:n_leaf])  # leaves are not coupled to each other
    A[n_leaf, n_leaf + 1] = A[n_leaf + 1, n_leaf] = 0.0  # a hub zero that eliminating the leaves fills in
    scale = np.logspace(0, 3, n)[rng.permutation(n)]
    A = scale[:, None] * A * scale[None, :]
    f = rng.normal(size=n)
    Ms = ca.SX.sym("M", ca.Sparsity.dense(n, n))
    pattern = ca.SX.zeros(n, n)
    for i in range(n):
        for j in range(n):
            if A[i, j] != 0:
                pattern[i, j] = Ms[min(i, j), max(i, j)]
    fs = ca.SX.sym("f", n)
    fn = ca.Function("ldl", [Ms, fs], [_ldl_solve(pattern, fs)])
    got = np.array(fn(A, f)).ravel()
    with mpmath.workdps(40):
        want = np.array(mpmath.lu_solve(mpmath.matrix(A.tolist()), mpmath.matrix(f.tolist())).tolist(), dtype=float)
    assert np.linalg.norm(got - want.ravel()) < 1e-13 * np.linalg.norm(want)
    # The leaves' structural zeros are skipped: fewer operations than CasADi's dense symbolic solve.
    assert fn.n_instructions() < ca.Function("dense", [Ms, fs], [ca.solve(pattern, fs)]).n_instructions()


# ---------------------------------------------------------------- committed artefacts


def manifest(name):
    return json.loads((GENERATED / f"{name}.json").read_text())


def load_functions(name):
    fns = ca.FileDeserializer(str(GENERATED / f"{name}.casadi")).unpack()
    return {f.name(): f for f in fns}


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_casadi_functions_match_manifest(name):
    data = manifest(name)
    fns = load_functions(name)
    assert set(fns) == set(data["functions"])
    nx, nu, npar = len(data["states"]), len(data["inputs"]), len(data["parameters"])
    sizes = {"x": nx, "t": 1, "p": npar, **{q["name"]: 1 for q in data["inputs"]}, "u": nu}
    for fname, entry in data["functions"].items():
        fn = fns[fname]
        assert fn.name_in() == entry["inputs"], fname
        assert fn.name_out() == entry["outputs"], fname
        assert fn.n_instructions() == entry["n_instructions"], fname
        for i, arg in enumerate(entry["inputs"]):
            if arg in sizes:
                assert (fn.size1_in(i), fn.size2_in(i)) == (sizes[arg], 1), (fname, arg)
        assert fname.startswith(f"{name}_")
    for variant in data["variants"]:
        suffix = f"_{variant}" if variant else ""
        for what in ("xdot", "f", "coeffs", "xdot_coeffs"):
            assert f"{name}_{what}{suffix}" in fns
        assert fns[f"{name}_xdot{suffix}"].size_out(0) == (nx, 1)
    n = nx // 2
    assert fns[f"{name}_M"].size_out(0) == (n, n)
    assert fns[f"{name}_f"].size_out(0) == (n, 1)
    assert fns[f"{name}_energy"].name_out() == ["T", "U", "h"]


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_c_and_header_declare_every_function(name):
    c_text = (GENERATED / f"{name}.c").read_text()
    h_text = (GENERATED / f"{name}.h").read_text()
    for fname in manifest(name)["functions"]:
        args = "const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem"
        sig = f"int {fname}({args})"
        assert sig in c_text, fname
        assert sig in h_text, fname


def run_derive(out_dir, seed):
    env = {
        **os.environ,
        "PYTHONHASHSEED": str(seed),
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    return subprocess.Popen(
        [sys.executable, "-m", "derive", "--out", str(out_dir)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_derivation_is_deterministic_and_reproduces_committed(tmp_path):
    # Two full derivations in parallel (2–5 min each on a shared 2-core machine since the pitched, twisted
    # modes; SymPy's CSE of turbine16 is most of it), under different hash seeds: set/dict iteration order
    # must never reach the artefacts. Byte-for-byte equality with generated/ holds because SymPy and
    # CasADi are pinned (pyproject.toml); the manifests' version fields make a mismatch visible.
    dirs = [tmp_path / "seed1", tmp_path / "seed12345"]
    procs = [run_derive(d, s) for d, s in zip(dirs, (1, 12345), strict=True)]
    for p in procs:
        out, err = p.communicate(timeout=900)  # a hang, not a slow machine, is what this bound catches
        assert p.returncode == 0, err
        assert "derived blade_roller" in out
    committed = sorted(p.name for p in GENERATED.iterdir())
    for d in dirs:
        assert sorted(p.name for p in d.iterdir()) == committed  # and no leftover temporary folder
        for fname in committed:
            new, old = (d / fname).read_bytes(), (GENERATED / fname).read_bytes()
            assert new == (dirs[0] / fname).read_bytes(), f"{fname} differs between hash seeds"
            assert new == old, f"{fname} differs from the committed generated/{fname}"


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_generated_c_compiles_pedantic(name, tmp_path):
    assert shutil.which("gcc"), "gcc is required to check the generated C"
    # CasADi entry points share one calling convention (arg, res, iw, w, mem) whatever a function uses,
    # so -Wno-unused-parameter is the one justified suppression.
    cmd = [
        "gcc",
        "-std=c99",
        "-pedantic",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-Wno-unused-parameter",
        "-c",
        str(GENERATED / f"{name}.c"),
        "-o",
        str(tmp_path / f"{name}.o"),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / f"{name}.o").stat().st_size > 0


# ---------------------------------------------------------------- operation-count baseline

UPDATE_HINT = (
    "If the change is intended, update the baseline from the committed manifests with\n"
    "    PYTHONPATH=. python tests/derive/test_emit.py --update-op-counts\n"
    "and commit tests/derive/op_counts.json with the regenerated artefacts."
)


def manifest_counts():
    return {fn: entry["n_instructions"] for name in MODEL_NAMES for fn, entry in manifest(name)["functions"].items()}


def baseline_counts():
    return json.loads(BASELINE.read_text())["n_instructions"]


def test_op_counts_do_not_exceed_baseline():
    base = baseline_counts()
    grown = {fn: (base[fn], n) for fn, n in manifest_counts().items() if fn in base and n > base[fn]}
    assert not grown, (
        "operation count above the baseline (baseline -> now): "
        + ", ".join(f"{fn} {b} -> {n}" for fn, (b, n) in sorted(grown.items()))
        + "\n"
        + UPDATE_HINT
    )


def test_op_count_baseline_lists_only_existing_functions():
    gone = sorted(set(baseline_counts()) - set(manifest_counts()))
    assert not gone, f"the baseline lists functions no manifest has: {', '.join(gone)}\n" + UPDATE_HINT


def test_op_count_baseline_covers_every_function():
    new = sorted(set(manifest_counts()) - set(baseline_counts()))
    assert not new, f"functions without an operation-count baseline: {', '.join(new)}\n" + UPDATE_HINT


def update_baseline():
    """Rewrite op_counts.json from the committed manifests (run on purpose, see UPDATE_HINT)."""
    data = json.loads(BASELINE.read_text())
    data["n_instructions"] = dict(sorted(manifest_counts().items()))
    BASELINE.write_text(json.dumps(data, indent=2) + "\n")


if __name__ == "__main__" and sys.argv[1:] == ["--update-op-counts"]:
    update_baseline()
