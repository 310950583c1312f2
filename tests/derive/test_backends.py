"""Three independent evaluations of each generated model agree: the generated C (compiled here), CasADi's
virtual machine (the .casadi Functions, via rollersim.core.artefacts.load_model) and SymPy's NumPy lambdify of the
derived M and f (derive.lambdified), at random states, loads, times and parameters."""

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from derive import blade_roller as br
from derive.lagrange import jacobi_integral
from derive.lambdified import lambdified, xdot
from rollersim.core.artefacts import CFunction, load_model

ROOT = Path(__file__).resolve().parents[2]
GENERATED = ROOT / "generated"
N = 1000

# Norm-wise agreement per evaluation: ‖a − b‖ ≤ RTOL ‖b‖ + floor.
# The backends evaluate the same expressions in different orders (SymPy CSE + CasADi CSE vs lambdify's CSE,
# CasADi's symbolic 2×2 solve vs LAPACK's LU, hoisted coefficients vs inline products), so they differ by
# roundoff: a few ulps times the largest term over the result (terms like k0 q ~ 1e5 partly cancel) times
# cond(M) ≲ 1e3 for the solve; observed ≤ 2e-14 (blade f). 1e-12 leaves margin while a wrong sign or
# coefficient shows up as O(1e-3) or more.
RTOL = 1e-12
# Absolute floors, in the output's units, for evaluations whose exact value is (near) zero through
# cancellation; 1e-12 of the smallest magnitude of interest: forces ~1 N (f), mass entries ~1 kg (M),
# accelerations ~1 m/s² (xdot), energies ~1 J.
FLOOR = 1e-12


def sample(rng, model):
    """Random arguments in physically plausible ranges: x (N, nx), f0 (N, 1), t (N, 1), p (N, np)."""
    m0 = rng.uniform(500, 3000, N)
    k0 = rng.uniform(2e4, 2e5, N)
    Omega = rng.uniform(0, 2, N)
    assert np.all(k0 > m0 * Omega**2)  # below the centrifugal-softening divergence, eq. (21)
    c0 = 2 * rng.uniform(0.002, 0.05, N) * np.sqrt(k0 * m0)  # 2 ζ0 m0 ω0
    q = rng.uniform(-2, 2, N)
    q_dot = rng.uniform(-10, 10, N)
    f0 = rng.uniform(-5e4, 5e4, (N, 1))
    t = rng.uniform(0, 1000, (N, 1))
    if model == "blade":
        return np.column_stack([q, q_dot]), f0, t, np.column_stack([m0, k0, c0, Omega])
    m = rng.uniform(0.005, 0.1, N) * m0  # roller 0.5–10 % of the modal mass
    me = m * rng.uniform(1, 3, N)  # me = m + J R²/(r²(R−r)²) ≥ m (eq. 8)
    Re = rng.uniform(0.5, 5, N)
    x0 = rng.uniform(20, 60, N)
    assert np.all(Re < x0)
    a = rng.uniform(0.05, 1, N)  # Φ(x0)
    b = rng.uniform(0, 0.06, N)  # Φ'(x0), 1/m
    mu = rng.uniform(0, 0.1, N)
    g = rng.uniform(9.78, 9.83, N)
    eps = 10 ** rng.uniform(-3, 0, N)
    if model == "blade_tmd":
        # A TMD tuned at 0.8–1.1 ω0 in operation (k = m (ωt² + Ω²) > m Ω²), ζt 0–30 %, strokes up to ±2 m.
        omega_t = rng.uniform(0.8, 1.1, N) * np.sqrt(k0 / m0)
        kt, ct = m * (omega_t**2 + Omega**2), 2 * rng.uniform(0, 0.3, N) * m * omega_t
        x = np.column_stack([q, rng.uniform(-2, 2, N), q_dot, rng.uniform(-10, 10, N)])
        return x, f0, t, np.column_stack([m0, k0, c0, m, kt, ct, a, b, x0, Omega, g])
    theta = rng.uniform(-np.pi, np.pi, N)
    theta_dot = rng.uniform(-10, 10, N)
    theta_dot[::20] = 0.0  # sign(0) = 0 in every backend
    theta_dot[1::20] = eps[1::20] * rng.uniform(-3, 3, 50)  # inside tanh's smoothing band
    x = np.column_stack([q, theta, q_dot, theta_dot])
    p = np.column_stack([m0, k0, c0, me, m, Re, a, b, x0, mu, Omega, g, eps])
    return x, f0, t, p


@pytest.fixture(scope="module")
def clib(tmp_path_factory):
    cc = shutil.which("cc")
    assert cc, "a C compiler (cc) is required"
    lib = tmp_path_factory.mktemp("clib") / "models.so"
    # -ffp-contract=off as in rollersim.core.artefacts.CFLAGS: no fused multiply-adds, results stay VM-close.
    cmd = [
        cc,
        "-O2",
        "-shared",
        "-fPIC",
        "-ffp-contract=off",
        str(GENERATED / "blade_roller.c"),
        str(GENERATED / "blade.c"),
        str(GENERATED / "blade_tmd.c"),
        "-o",
        str(lib),
        "-lm",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    return lib


@pytest.fixture(scope="module")
def specs():
    return {s.name: s for s in br.models()}


def vm(model, fname, *args):
    """Evaluate through CasADi's VM, all samples at once (Function.map); args are (N, k) arrays."""
    fn = load_model(model).functions[fname]
    out = fn.map(N)(*(np.ascontiguousarray(a.T) for a in args))
    outs = out if isinstance(out, tuple) else (out,)
    return [
        np.array(o).reshape(fn.size1_out(i), N, fn.size2_out(i)).transpose(1, 2, 0).reshape(N, -1)
        for i, o in enumerate(outs)
    ]  # per sample, column-major like the C outputs


def c_eval(lib, fname, n_out_sizes, *args):
    """Evaluate through the compiled C entry point, sample by sample."""
    fn = CFunction(lib, fname)
    outs = [np.empty((N, k)) for k in n_out_sizes]
    args = [np.ascontiguousarray(a, dtype=float) for a in args]
    for i in range(N):
        row_out = [np.empty(k) for k in n_out_sizes]
        fn([a[i] for a in args], row_out)
        for o, r in zip(outs, row_out, strict=True):
            o[i] = r
    return outs


def assert_agree(got, want, what, floor=FLOOR):
    err = np.linalg.norm(got - want, axis=1)
    bound = RTOL * np.linalg.norm(want, axis=1) + floor
    worst = int(np.argmax(err / bound))
    assert np.all(err <= bound), (
        f"{what}: {np.count_nonzero(err > bound)}/{len(err)} evaluations disagree; "
        f"worst #{worst}: |diff| {err[worst]:.3e} vs bound {bound[worst]:.3e}, "
        f"value {want[worst]}"
    )


def lambdify_all(spec, variant, args):
    """M (N, n²) column-major, f (N, n) and xdot (N, 2n) from derive.lambdified, sample by sample."""
    x, f0, t, p = args
    M_fn, f_fn = lambdified(spec, variant)
    rhs = xdot(spec, variant)
    M = np.array([M_fn(x[i], t[i, 0], p[i]).ravel(order="F") for i in range(N)])
    f = np.array([f_fn(x[i], f0[i], t[i, 0], p[i]) for i in range(N)])
    xd = np.array([rhs(x[i], f0[i], t[i, 0], p[i]) for i in range(N)])
    return M, f, xd


CASES = [("blade_roller", ""), ("blade_roller", "smooth"), ("blade", ""), ("blade_tmd", "")]


@pytest.mark.parametrize(("model", "variant"), CASES, ids=["blade_roller", "blade_roller_smooth", "blade", "blade_tmd"])
def test_backends_agree(model, variant, clib, specs):
    rng = np.random.default_rng(2014 + len(variant) + len(model))
    spec = specs[model]
    x, f0, t, p = sample(rng, model)
    n = len(spec.default.q)
    sfx = f"_{variant}" if variant else ""

    M_ref, f_ref, xdot_ref = lambdify_all(spec, variant, (x, f0, t, p))
    assert np.all(np.isfinite(xdot_ref))

    (M_vm,) = vm(model, f"{model}_M", x, t, p)
    (f_vm,) = vm(model, f"{model}_f{sfx}", x, f0, t, p)
    (xdot_vm,) = vm(model, f"{model}_xdot{sfx}", x, f0, t, p)
    (c_vm,) = vm(model, f"{model}_coeffs{sfx}", p)
    (xdotc_vm,) = vm(model, f"{model}_xdot_coeffs{sfx}", x, f0, t, p, c_vm)

    (M_c,) = c_eval(clib, f"{model}_M", [n * n], x, t, p)
    (f_c,) = c_eval(clib, f"{model}_f{sfx}", [n], x, f0, t, p)
    (xdot_c,) = c_eval(clib, f"{model}_xdot{sfx}", [2 * n], x, f0, t, p)
    (c_c,) = c_eval(clib, f"{model}_coeffs{sfx}", [c_vm.shape[1]], p)
    (xdotc_c,) = c_eval(clib, f"{model}_xdot_coeffs{sfx}", [2 * n], x, f0, t, p, c_c)
    # The harmonics h = [sin(ωt + φ); cos(ωt + φ)] as the integrator supplies them.
    omega, phase = vm(model, f"{model}_harmonics{sfx}", p)
    arg = omega * t + phase
    h = np.hstack([np.sin(arg), np.cos(arg)])
    (xdoth_vm,) = vm(model, f"{model}_xdot_harmonic{sfx}", x, f0, t, p, c_vm, h)
    (xdoth_c,) = c_eval(clib, f"{model}_xdot_harmonic{sfx}", [2 * n], x, f0, t, p, c_c, h)

    for name, (vm_out, c_out, ref) in {
        "M": (M_vm, M_c, M_ref),
        "f": (f_vm, f_c, f_ref),
        "xdot": (xdot_vm, xdot_c, xdot_ref),
        "xdot_coeffs": (xdotc_vm, xdotc_c, xdot_ref),
        "xdot_harmonic": (xdoth_vm, xdoth_c, xdot_ref),
    }.items():
        assert_agree(vm_out, ref, f"{model}{sfx} {name}: VM vs lambdify")
        assert_agree(c_out, ref, f"{model}{sfx} {name}: C vs lambdify")
        assert_agree(c_out, vm_out, f"{model}{sfx} {name}: C vs VM")
    assert_agree(c_c, c_vm, f"{model}{sfx} coeffs: C vs VM")


@pytest.mark.parametrize("model", ["blade_roller", "blade", "blade_tmd"])
def test_energy_backends_agree(model, clib, specs):
    rng = np.random.default_rng(25)
    spec = specs[model]
    system = spec.default
    x, _, t, p = sample(rng, model)
    inert = {s: 0 for s in system.params if s not in {q.symbol for q in spec.params}}  # m1, m2: not in p
    args = ([s.symbol for s in spec.states], spec.time.symbol, [s.symbol for s in spec.params])
    energy = sp.lambdify(
        args,
        [e.subs(inert) for e in (system.T, system.U, jacobi_integral(system))],
        modules="numpy",
        cse=True,
    )
    ref = np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), N) for v in energy(x.T, t[:, 0], p.T)])
    got_vm = np.column_stack(vm(model, f"{model}_energy", x, t, p))
    got_c = np.column_stack(c_eval(clib, f"{model}_energy", [1, 1, 1], x, t, p))
    assert_agree(got_vm, ref, f"{model} energy: VM vs lambdify")
    assert_agree(got_c, ref, f"{model} energy: C vs lambdify")
    assert_agree(got_c, got_vm, f"{model} energy: C vs VM")


def test_comparison_can_fail(clib, specs):
    # The tolerance is far below physics-level differences: perturbing one parameter by 1e-9 relative
    # (here m0) is already detected in xdot.
    rng = np.random.default_rng(3)
    x, f0, t, p = sample(rng, "blade_roller")
    (ref,) = vm("blade_roller", "blade_roller_xdot", x, f0, t, p)
    p2 = p.copy()
    p2[:, 0] *= 1 + 1e-9
    (got,) = c_eval(clib, "blade_roller_xdot", [4], x, f0, t, p2)
    with pytest.raises(AssertionError, match="disagree"):
        assert_agree(got, ref, "perturbed")
