"""SymPy → CasADi: translate the equations of motion, build named Functions, write the artefacts.

For every model the emitter writes, into ``generated/``:

* ``{model}.casadi``: the CasADi Functions, serialized together (`casadi.FileSerializer`, read back
  with `casadi.FileDeserializer` or `rollersim.core.artefacts.load_model`);
* ``{model}.c`` / ``{model}.h``: CasADi's C code of the same Functions, host flavour (double, long long);
* ``{model}.json``: the manifest (see `rollersim.core.manifest`).

Functions, for each variant ``v`` (``""`` or e.g. ``"smooth"``, which suffixes ``_v``):

* ``{model}_xdot{_v}(x, u, t, p) -> xdot``: the first-order ODE ẋ = [q̇; M⁻¹f], M factorised numerically
  inside the function (`casadi.solve`, or the sparse LDLᵀ of `_ldl_solve`), never inverted symbolically;
* ``{model}_f{_v}(x, u, t, p) -> f`` and ``{model}_M(x, t, p) -> M`` (M is the same for all variants);
* ``{model}_energy(x, t, p) -> (T, U, h)``: energies and the Jacobi integral h = Σq̇∂L/∂q̇ − L;
  a model with prescribed coordinates (`LagrangianSystem.prescribed`, inputs such as the turbine's pitch)
  has ``{model}_M(x, u, t, p)`` and ``{model}_energy(x, u, t, p)``, which read them from u;
* ``{model}_coeffs{_v}(p) -> c`` and ``{model}_xdot_coeffs{_v}(x, u, t, p, c) -> xdot``: the same ẋ with
  its parameter-only coefficients hoisted (see `hoist`), for time loops that compute c once per run
  (p is still read by state-dependent factors such as cos(bq + θ));
* ``{model}_harmonics{_v}(p) -> (omega, phase)`` and ``{model}_xdot_harmonic{_v}(x, u, t, p, c, h)``:
  the same again with the harmonics sin(ωt + φ), cos(ωt + φ) as the argument h = [sin…; cos…] (see
  `harmonics`), for integrators that rotate them between stages instead of re-evaluating them.

`u` is named after the model's input when it has one (``f0``). Everything is deterministic: symbols come
from the model's explicit argument lists, never from `free_symbols`, so that artefacts are byte-identical
whatever PYTHONHASHSEED is.
"""

from __future__ import annotations

import os
import platform
import shutil
import tempfile
from collections.abc import Callable
from functools import cache
from pathlib import Path

import casadi as ca
import sympy as sp

from derive.lagrange import EquationsOfMotion, equations_of_motion, jacobi_integral, particle_energy
from derive.spec import ModelSpec
from rollersim.core import manifest

#: Sources every model's artefacts depend on, besides the model module itself.
ENGINE_SOURCES = ("derive/lagrange.py", "derive/spec.py", "derive/emit.py")

_UNARY: dict[type, Callable[[ca.SX], ca.SX]] = {
    sp.sin: ca.sin,
    sp.cos: ca.cos,
    sp.tan: ca.tan,
    sp.asin: ca.asin,
    sp.acos: ca.acos,
    sp.atan: ca.atan,
    sp.sinh: ca.sinh,
    sp.cosh: ca.cosh,
    sp.tanh: ca.tanh,
    sp.exp: ca.exp,
    sp.log: ca.log,
    sp.Abs: ca.fabs,
    sp.sign: ca.sign,
}


class Translator:
    """Expression-tree translation of SymPy expressions into CasADi SX (no string evaluation).

    Parameters
    ----------
    symbols : dict of sympy.Symbol to casadi.SX
        The leaves: every symbol an expression may contain.
    """

    def __init__(self, symbols: dict[sp.Symbol, ca.SX]):
        self._memo: dict[sp.Basic, ca.SX] = dict(symbols)

    def __call__(self, expr: sp.Basic) -> ca.SX:
        """Translate one expression; shared subtrees are translated once."""
        try:
            return self._memo[expr]
        except KeyError:
            pass
        out = self._translate(expr)
        self._memo[expr] = out
        return out

    def _translate(self, e: sp.Basic) -> ca.SX:
        if isinstance(e, sp.Symbol):
            raise KeyError(f"symbol {e} is not an argument of the generated function")
        if e.is_number:  # also π, E and closed-form constants such as 2π/3 (azimuths of blades 2, 3)
            return ca.SX(float(e))
        if isinstance(e, sp.Add):
            out = self(e.args[0])
            for arg in e.args[1:]:
                out = out + self(arg)
            return out
        if isinstance(e, sp.Mul):
            out = self(e.args[0])
            for arg in e.args[1:]:
                out = out * self(arg)
            return out
        if isinstance(e, sp.Pow):
            return self._pow(e)
        if isinstance(e, sp.atan2):
            return ca.atan2(self(e.args[0]), self(e.args[1]))
        if isinstance(e, sp.Piecewise):
            return self._piecewise(e)
        if isinstance(e, (sp.Min, sp.Max)):
            op = ca.fmin if isinstance(e, sp.Min) else ca.fmax
            out = self(e.args[0])
            for arg in e.args[1:]:
                out = op(out, self(arg))
            return out
        if callable(getattr(e, "explicit", None)):  # a model's named function (e.g. derive.turbine.Pitched)
            return self(e.explicit())
        if isinstance(e, sp.Function) and type(e) in _UNARY:
            return _UNARY[type(e)](self(e.args[0]))
        if isinstance(e, sp.Rel):
            return self._relational(e)
        raise NotImplementedError(f"no CasADi translation for {type(e).__name__}: {e}")

    def _pow(self, e: sp.Pow) -> ca.SX:
        base, expo = self(e.base), e.exp
        if expo == sp.Rational(1, 2):
            return ca.sqrt(base)
        if expo == -sp.Rational(1, 2):
            return 1 / ca.sqrt(base)
        if expo == -1:
            return 1 / base
        if expo.is_Integer and expo > 0:
            return base ** int(expo)  # CasADi emits sq() for 2, constpow otherwise
        if expo.is_Integer:
            return 1 / base ** int(-expo)
        return ca.power(base, self(expo))

    def _piecewise(self, e: sp.Piecewise) -> ca.SX:
        *branches, (last, last_cond) = e.args
        if last_cond != sp.true:
            raise NotImplementedError(f"Piecewise without a final True branch: {e}")
        out = self(last)
        for value, cond in reversed(branches):
            out = ca.if_else(self(cond), self(value), out)
        return out

    def _relational(self, e: sp.Rel) -> ca.SX:
        lhs, rhs = self(e.lhs), self(e.rhs)
        ops = {
            sp.StrictLessThan: ca.lt,
            sp.LessThan: ca.le,
            sp.StrictGreaterThan: ca.gt,
            sp.GreaterThan: ca.ge,
            sp.Eq: ca.eq,
            sp.Ne: ca.ne,
        }
        return ops[type(e)](lhs, rhs)


def translate(exprs: list[sp.Expr], symbols: dict[sp.Symbol, ca.SX]) -> list[ca.SX]:
    """Translate expressions after SymPy's common-subexpression elimination.

    CSE runs on all expressions together, so that a subexpression shared between M and f is computed once.
    """
    temps = sp.numbered_symbols("_cse")
    replacements, reduced = sp.cse(exprs, symbols=temps, order="canonical")
    tr = Translator(symbols)
    for sym, sub in replacements:
        tr._memo[sym] = tr(sub)
    return [tr(e) for e in reduced]


def hoist(exprs: list[sp.Expr], params: set[sp.Symbol]) -> tuple[list[sp.Expr], list[sp.Expr]]:
    """Split expressions into parameter-only coefficients times state-dependent monomials.

    Each expression is expanded into terms; a term's parameter-only factors form its coefficient. Equal
    coefficients are shared. The time loop then computes the coefficients once per run instead of once per
    RHS evaluation: for the blade–roller M and f, 26 monomials over 20 coefficients, which halves the
    instructions of an RK4 step.

    Returns
    -------
    coefficients : list of sympy.Expr
        Parameter-only expressions, in order of first appearance (deterministic).
    reduced : list of sympy.Expr
        `exprs` rewritten in the symbols ``coef_0, coef_1, …`` standing for the coefficients.
    """
    index: dict[sp.Expr, sp.Symbol] = {}
    reduced = []
    frozen = frozenset(params)
    for e in exprs:
        out = sp.S.Zero
        for monomial, coef in _monomial_groups(e, frozen):
            if coef not in index:
                index[coef] = sp.Symbol(f"coef_{len(index)}", real=True)
            out += index[coef] * monomial
        reduced.append(out)
    return list(index), reduced


@cache
def _monomial_groups(e: sp.Expr, params: frozenset) -> tuple[tuple[sp.Expr, sp.Expr], ...]:
    """(monomial, parameter-only coefficient) pairs of the expanded e, in order of first appearance.

    Cached: the variants of a model share most rows of M and f.
    """
    groups: dict[sp.Expr, sp.Expr] = {}
    for term in sp.Add.make_args(_expanded(e)):
        pc, sc = [], []
        for factor in sp.Mul.make_args(term):
            (pc if factor.free_symbols <= params else sc).append(factor)
        key = sp.Mul(*sc)
        groups[key] = groups.get(key, sp.S.Zero) + sp.Mul(*pc)
    return tuple(groups.items())


def _expanded(e: sp.Expr) -> sp.Expr:
    """``sympy.expand(e)``, expanding only the terms that are not monomials already.

    The polynomial-ring equations of motion (`derive.lagrange`) arrive expanded, and `sympy.expand` of a
    10k-term sum re-walks every term (most of turbine16's derivation time). A term is kept as it is when it
    has no Add factor and every factor is its own expansion (a monomial of such factors is then its own
    expansion); the others are expanded, and the sum is rebuilt by `sympy.Add`, so the result is the same
    expression as ``sympy.expand(e)``, with its canonical argument order.
    """
    if not isinstance(e, sp.Add):
        return sp.expand(e)
    return sp.Add(*(t if all(map(_is_expanded_factor, sp.Mul.make_args(t))) else sp.expand(t) for t in e.args))


@cache
def _is_expanded_factor(factor: sp.Expr) -> bool:
    """Whether a factor of a product is no sum and is its own expansion (cached: the factors are few atoms)."""
    return not isinstance(factor, sp.Add) and sp.expand(factor) == factor


@cache
def horner(expr: sp.Expr, coefficients: frozenset) -> sp.Expr:
    """A sum of coefficient × monomial terms (`hoist`'s form) as a greedy multivariate Horner scheme.

    The factor shared by most terms is taken out, x·(Σ of those terms / x) + (the others), recursively: each
    factor of a monomial is then multiplied once per group instead of once per term. `coefficients` are the
    symbols that stay with their term (the hoisted ``coef_i``); every other factor, state or function of
    the state, is a variable of the scheme. Ties go to the least factor in SymPy's canonical order, so the
    result does not depend on hashing. The value is the same polynomial, rounded differently: turbine16's M
    and f take 15 % fewer instructions. Cached: the variants of a model share most rows.
    """
    terms = []
    for term in sp.Add.make_args(expr):
        coef, powers = [], {}
        for factor in sp.Mul.make_args(term):
            base, expo = factor.as_base_exp()
            if factor.is_number or factor in coefficients:
                coef.append(factor)
            elif expo.is_Integer and expo > 0:
                powers[base] = powers.get(base, 0) + int(expo)
            else:
                powers[factor] = powers.get(factor, 0) + 1
        terms.append((sp.Mul(*coef), powers))
    return _horner(terms)


def _horner(terms: list[tuple[sp.Expr, dict]]) -> sp.Expr:
    out = []
    while terms:
        count: dict[sp.Expr, int] = {}
        for _, powers in terms:
            for v in powers:
                count[v] = count.get(v, 0) + 1
        top = max(count.values(), default=0)
        if top < 2:
            out += [c * sp.Mul(*(v**k for v, k in powers.items())) for c, powers in terms]
            break
        var = min((v for v, k in count.items() if k == top), key=sp.default_sort_key)
        inner, rest = [], []
        for c, powers in terms:
            if var in powers:
                reduced = {v: k - (v == var) for v, k in powers.items()}
                inner.append((c, {v: k for v, k in reduced.items() if k}))
            else:
                rest.append((c, powers))
        out.append(var * _horner(inner))
        terms = rest
    return sp.Add(*out)


def harmonics(
    exprs: list[sp.Expr], t: sp.Symbol, params: set[sp.Symbol]
) -> tuple[list[tuple[sp.Expr, sp.Expr]], list[sp.Expr]]:
    """Replace every sin(ωt + φ) and cos(ωt + φ) with parameter-only ω, φ by the symbols ``hs_i``, ``hc_i``.

    A fixed-step integrator then evaluates each harmonic once per step and rotates it exactly to the
    other stage times by the constants cos(ωτ), sin(ωτ): for the blade–roller (one harmonic, Ω t) that
    saves two of the seven sincos calls of an RK4 step, which dominate its cost.

    Returns
    -------
    pairs : list of (omega, phase)
        The harmonics' arguments ω t + φ, in order of first appearance (deterministic).
    replaced : list of sympy.Expr
        `exprs` in the symbols ``hs_i`` (sin) and ``hc_i`` (cos).
    """
    pairs: list[tuple[sp.Expr, sp.Expr]] = []
    sub: dict[sp.Expr, sp.Symbol] = {}
    for e in exprs:
        for node in sp.preorder_traversal(e):
            if not isinstance(node, (sp.sin, sp.cos)) or not node.args[0].has(t):
                continue
            arg = node.args[0]
            phase, rest = arg.as_independent(t, as_Add=True)
            omega = sp.simplify(rest / t)
            if omega.has(t) or not (omega.free_symbols | phase.free_symbols) <= params:
                continue
            key = (omega, phase)
            if key not in pairs:
                pairs.append(key)
            i = pairs.index(key)
            sub[sp.sin(arg)] = sp.Symbol(f"hs_{i}", real=True)
            sub[sp.cos(arg)] = sp.Symbol(f"hc_{i}", real=True)
    return pairs, [e.xreplace(sub) for e in exprs]


def _matrix(exprs: list[ca.SX], rows: int, cols: int) -> ca.SX:
    """Row-major list → CasADi dense matrix."""
    return ca.vertcat(*[ca.horzcat(*exprs[i * cols : (i + 1) * cols]) for i in range(rows)])


def _elimination_order(pattern: list[list[bool]]) -> list[int]:
    """Greedy minimum-degree elimination order of a symmetric sparsity pattern (ties: lowest index first).

    On the turbine's M (blade and roller DOFs coupled to their own blade and to the hub DOFs only) it
    eliminates the blade and roller DOFs first, so that the fill stays in the 7 × 7 hub block.
    """
    adj = {i: {j for j, nz in enumerate(row) if nz and j != i} for i, row in enumerate(pattern)}
    order = []
    while adj:
        k = min(adj, key=lambda i: (len(adj[i]), i))
        neighbours = adj.pop(k)
        for i in neighbours:
            adj[i] |= neighbours - {i}
            adj[i].discard(k)
        order.append(k)
    return order


def _ldl_solve(M: ca.SX, f: ca.SX) -> ca.SX:
    """M⁻¹f by a sparse LDLᵀ factorisation of the symmetric positive definite M, as straight-line code.

    A numerical factorisation inside the function (M is never inverted symbolically): structural zeros of
    M are skipped and the pivots follow `_elimination_order`, so for turbine16 the solve takes 1.0k
    instructions instead of 7.4k for CasADi's dense symbolic solve with diagonal scaling. Without pivoting
    LDLᵀ is backward stable on a positive definite matrix, and its rounding error is that of the
    diagonally scaled matrix (van der Sluis: Cholesky is invariant under diagonal scaling), cond ≈ 40 for
    the turbine's M against cond ≈ 1e6 unscaled: the accelerations agree with a 40-digit solve to 3e-15
    (LAPACK's partial-pivoting LU: 8e-14) without a scaling step.
    Only the upper triangle of M is read.
    """
    n = M.size1()
    pattern = [[not M[min(i, j), max(i, j)].is_zero() for j in range(n)] for i in range(n)]
    order = _elimination_order(pattern)
    a = {(i, j): M[i, j] for i in range(n) for j in range(i, n) if pattern[i][j]}  # upper triangle, i ≤ j
    done: set[int] = set()
    inv_d, L = {}, {}
    for k in order:
        done.add(k)
        inv_d[k] = 1 / a[k, k]
        col = {i: a[min(i, k), max(i, k)] for i in range(n) if i not in done and pattern[i][k]}
        L[k] = {i: v * inv_d[k] for i, v in col.items()}
        rows = sorted(col)
        for ii, i in enumerate(rows):
            for j in rows[ii:]:
                key = (min(i, j), max(i, j))
                update = L[k][i] * col[j]
                a[key] = a[key] - update if key in a else -update
                pattern[i][j] = pattern[j][i] = True
    y = [f[i] for i in range(n)]
    for k in order:  # L z = f
        for i, lik in L[k].items():
            y[i] = y[i] - lik * y[k]
    for k in order:  # D w = z
        y[k] = y[k] * inv_d[k]
    for k in reversed(order):  # Lᵀ x = w
        for i, lik in L[k].items():
            y[k] = y[k] - lik * y[i]
    return ca.vertcat(*y)


def _particles_sx(system, leaves: dict) -> list[tuple[ca.SX, ca.SX, ca.SX, ca.SX]]:
    """The particles' m, J (3 × n), v_a and a₀ (`derive.lagrange.particle_terms`) in SX.

    From the translated position by CasADi's AD, which keeps the shared factors of the rotations that SymPy's
    expanded derivatives repeat (`derive.lagrange.particle_terms` is the SymPy reference of the same terms).
    """
    q = ca.vertcat(*(leaves[s] for s in system.q))
    qd = ca.vertcat(*(leaves[s] for s in system.qd))
    a, ad, add = (ca.vertcat(*(leaves[tr[k]] for tr in system.prescribed)) for k in range(3))
    t = leaves[system.t]
    out = []
    for particle in system.particles:
        m, *r = translate([particle.mass, *particle.position], leaves)
        r = ca.vertcat(*r)
        J = ca.jacobian(r, q)
        v_a = ca.jacobian(r, t) + (ca.jtimes(r, a, ad) if a.numel() else 0)
        v = ca.mtimes(J, qd) + v_a
        a0 = ca.jtimes(v, q, qd) + ca.jacobian(v, t)
        if a.numel():
            a0 += ca.jtimes(v, a, ad) + ca.jtimes(v, ad, add)
        out.append((m, J, v_a, a0))
    return out


def _parameter_atoms(system, params: set[sp.Symbol]) -> list[sp.Expr]:
    """The sines and cosines of parameters alone in the particles' positions (tilt, cone, …), in a fixed order."""
    atoms = {
        node
        for particle in system.particles
        for e in particle.position
        for node in sp.preorder_traversal(e)
        if isinstance(node, (sp.sin, sp.cos)) and node.free_symbols <= params
    }
    return sorted(atoms, key=sp.default_sort_key)


def _with_particles(M: ca.SX, f: ca.SX, particles) -> tuple[ca.SX, ca.SX]:
    """M + Σ m JᵀJ and f − Σ m Jᵀ a₀: the particles' terms in Kane's factored form (`derive.lagrange`)."""
    for m, J, _, a0 in particles:
        M = M + m * ca.mtimes(J.T, J)
        f = f - m * ca.mtimes(J.T, a0)
    return M, f


def build_functions(spec: ModelSpec) -> list[ca.Function]:
    """The model's CasADi Functions (see module docstring), in a fixed order.

    ``spec.options["solve"] == "ldl"`` solves M q̈ = f by the sparse LDLᵀ of `_ldl_solve`, otherwise by
    CasADi's symbolic solve. ``spec.options["evaluation"] == "horner"`` evaluates the hoisted M and f
    of ``xdot_coeffs`` and ``xdot_harmonic`` by `horner`.
    """
    solve = _ldl_solve if spec.options.get("solve") == "ldl" else ca.solve
    sys0 = spec.default
    n = len(sys0.q)
    nx, nu, npar = len(spec.states), len(spec.inputs), len(spec.params)
    x = ca.SX.sym("x", nx)
    u = ca.SX.sym(spec.inputs[0].name if nu == 1 else "u", nu)
    t = ca.SX.sym(spec.time.name)
    p = ca.SX.sym("p", npar)
    u_name = u.name() if nu == 1 else "u"

    leaves = {s.symbol: x[i] for i, s in enumerate(spec.states)}
    leaves |= {s.symbol: u[i] for i, s in enumerate(spec.inputs)}
    leaves |= {spec.time.symbol: t} | {s.symbol: p[i] for i, s in enumerate(spec.params)}
    vector = {s.symbol for s in spec.params}
    state_syms = [s.symbol for s in spec.states]
    if state_syms != [*sys0.q, *sys0.qd]:
        raise ValueError(f"{spec.name}: states must be q then qd of the system, in order")

    functions = []
    for variant, system in spec.variants.items():
        suffix = f"_{variant}" if variant else ""
        eom: EquationsOfMotion = equations_of_motion(system, spec.options.get("lagrange", "chain"))
        particle_exprs = [e for pt in eom.particles for e in (pt.mass, *pt.J, *pt.v_a, *pt.a0)]
        used = set().union(*(e.free_symbols for e in (*eom.M, *eom.f, *particle_exprs)))
        inert = {s for s in system.params if s not in vector}
        if used & inert:
            names = ", ".join(sorted(str(s) for s in used & inert))
            raise ValueError(f"{spec.name}: M or f depend on {names}, which are not in the parameter vector")
        coefs, reduced = hoist([*eom.M, *eom.f], set(system.params))
        n_hoisted = len(coefs)
        atoms = _parameter_atoms(system, set(system.params))
        coefs += atoms  # the particles' parameter-only sines and cosines, evaluated once per run as well
        csyms = [sp.Symbol(f"coef_{i}", real=True) for i in range(n_hoisted)]
        if spec.options.get("evaluation") == "horner":
            reduced = [horner(e, frozenset(csyms)) for e in reduced]
        c = ca.SX.sym("c", len(coefs))
        coeffs = ca.Function(
            f"{spec.name}_coeffs{suffix}", [p], [ca.cse(ca.vertcat(*translate(coefs, leaves)))], ["p"], ["c"]
        )
        particles = _particles_sx(system, leaves)
        particles_c = _particles_sx(system, {**leaves, **dict(zip(atoms, ca.vertsplit(c)[n_hoisted:], strict=True))})
        Mf_c = translate(reduced, {**leaves, **dict(zip(csyms, ca.vertsplit(c)[:n_hoisted], strict=True))})
        M_c, f_c = _with_particles(_matrix(Mf_c[: n * n], n, n), ca.vertcat(*Mf_c[n * n :]), particles_c)
        xdot_c = ca.cse(ca.vertcat(x[n:], solve(M_c, f_c)))
        xdot_coeffs = ca.Function(
            f"{spec.name}_xdot_coeffs{suffix}", [x, u, t, p, c], [xdot_c], ["x", u_name, "t", "p", "c"], ["xdot"]
        )
        Mf = translate([*eom.M, *eom.f], leaves)
        M, f = _with_particles(_matrix(Mf[: n * n], n, n), ca.vertcat(*Mf[n * n :]), particles)
        xdot = ca.cse(ca.vertcat(x[n:], solve(M, f)))
        functions.append(
            ca.Function(f"{spec.name}_xdot{suffix}", [x, u, t, p], [xdot], ["x", u_name, "t", "p"], ["xdot"])
        )
        pairs, with_h = harmonics(reduced, sys0.t, set(system.params))
        nh = len(pairs)
        h = ca.SX.sym("h", 2 * nh)
        hsyms = {sp.Symbol(f"hs_{i}", real=True): h[i] for i in range(nh)}
        hsyms |= {sp.Symbol(f"hc_{i}", real=True): h[nh + i] for i in range(nh)}
        # Without harmonics the expressions are those of xdot_coeffs: reuse their translation.
        c_leaves = {**leaves, **dict(zip(csyms, ca.vertsplit(c)[:n_hoisted], strict=True))}
        Mf_h = Mf_c if not nh else translate(with_h, {**c_leaves, **hsyms})
        M_h, f_h = _with_particles(_matrix(Mf_h[: n * n], n, n), ca.vertcat(*Mf_h[n * n :]), particles_c)
        xdot_h = ca.cse(ca.vertcat(x[n:], solve(M_h, f_h)))
        om_ph = translate([e for pair in pairs for e in pair], leaves)
        harm = ca.Function(
            f"{spec.name}_harmonics{suffix}",
            [p],
            [ca.vertcat(*om_ph[0::2]), ca.vertcat(*om_ph[1::2])],
            ["p"],
            ["omega", "phase"],
        )
        xdot_harmonic = ca.Function(
            f"{spec.name}_xdot_harmonic{suffix}",
            [x, u, t, p, c, h],
            [xdot_h],
            ["x", u_name, "t", "p", "c", "h"],
            ["xdot"],
        )
        functions += [coeffs, xdot_coeffs, harm, xdot_harmonic]
        functions.append(
            ca.Function(f"{spec.name}_f{suffix}", [x, u, t, p], [ca.cse(f)], ["x", u_name, "t", "p"], ["f"])
        )
        if not variant:
            # With prescribed coordinates (e.g. pitch, among the inputs) M and the energies depend on u.
            mx, mn = ([x, u, t, p], ["x", u_name, "t", "p"]) if system.prescribed else ([x, t, p], ["x", "t", "p"])
            functions.append(ca.Function(f"{spec.name}_M", mx, [ca.cse(M)], mn, ["M"]))
            zero = dict.fromkeys(sorted(inert, key=str), 0)
            h = jacobi_integral(system, spec.options.get("lagrange", "chain"))
            T_all = system.T + sum((particle_energy(system, pt)[0] for pt in eom.particles), sp.S.Zero)
            energies = [e.subs(zero) for e in (T_all, system.U, h)]
            T, U, h = (ca.cse(e) for e in translate(energies, leaves))
            functions.append(ca.Function(f"{spec.name}_energy", mx, [T, U, h], mn, ["T", "U", "h"]))
    standard = {"x": x, "t": t, "p": p, u_name: u}
    for extra in spec.extra:
        args = {k: standard[k] for k in extra.args if k in standard}
        arg_leaves = dict(leaves)
        for k, qs in extra.extra_args.items():
            args[k] = ca.SX.sym(k, len(qs))
            arg_leaves |= {s.symbol: args[k][i] for i, s in enumerate(qs)}
        names = [k for k, _ in extra.outputs]
        mats = [mat for _, mat in extra.outputs]
        flat = translate([e for mat in mats for e in mat], arg_leaves)
        outs, k = [], 0
        for mat in mats:
            outs.append(_matrix(flat[k : k + mat.rows * mat.cols], mat.rows, mat.cols))
            k += mat.rows * mat.cols
        outs = ca.cse(outs)
        functions.append(
            ca.Function(f"{spec.name}_{extra.what}", [args[k] for k in extra.args], outs, list(extra.args), names)
        )
    return functions


def _describe(spec: ModelSpec, functions: list[ca.Function]) -> dict:
    """The manifest's description of arguments and functions (names, units, order, op counts)."""

    def quantities(qs):
        return [{"name": s.name, "unit": s.unit, "description": s.description} for s in qs]

    return {
        "model": spec.name,
        "description": spec.description,
        "states": quantities(spec.states),
        "inputs": quantities(spec.inputs),
        "time": quantities([spec.time])[0],
        "parameters": quantities(spec.params),
        "variants": list(spec.variants),
        **(
            {"extra_arguments": {k: quantities(qs) for e in spec.extra for k, qs in e.extra_args.items()}}
            if spec.extra
            else {}
        ),
        "functions": {
            fn.name(): {
                "inputs": [fn.name_in(i) for i in range(fn.n_in())],
                "outputs": [fn.name_out(i) for i in range(fn.n_out())],
                "n_instructions": int(fn.n_instructions()),
            }
            for fn in functions
        },
    }


def _header_comment(spec: ModelSpec, functions: list[ca.Function]) -> str:
    """A C comment stating every function's argument order and units, for readers of the .c/.h."""
    lines = [
        f"/* {spec.name}: {spec.description}",
        f" * Generated by `rollersim derive` from {spec.source}; do not edit.",
        " *",
    ]
    lines.append(" * x  = [" + ", ".join(f"{s.name} ({s.unit})" for s in spec.states) + "]")
    lines.append(" * " + ", ".join(f"{s.name} ({s.unit})" for s in spec.inputs) + f"; t ({spec.time.unit})")
    lines.append(" * p  = [" + ", ".join(f"{s.name} ({s.unit})" for s in spec.params) + "]")
    lines.extend(
        f" * {fn.name()}("
        + ", ".join(fn.name_in(i) for i in range(fn.n_in()))
        + ") -> "
        + ", ".join(fn.name_out(i) for i in range(fn.n_out()))
        for fn in functions
    )
    lines.append(" */\n")
    return "\n".join(lines)


def emit(spec: ModelSpec, root: Path, out_dir: Path | None = None) -> dict:
    """Derive `spec` and write its artefacts into `out_dir` (default ``root/generated``).

    Files are written to a temporary folder first and moved into place only when all exist, so that an
    interrupted run leaves no half-written artefact set. Returns the manifest.
    """
    root = Path(root)
    out_dir = Path(out_dir) if out_dir is not None else root / "generated"
    out_dir.mkdir(parents=True, exist_ok=True)
    functions = build_functions(spec)
    sources = [spec.source, *ENGINE_SOURCES]
    entries, digest = manifest.inputs_digest(root, sources, spec.options)

    with tempfile.TemporaryDirectory(dir=out_dir, prefix=f".{spec.name}-") as tmp_name:
        tmp = Path(tmp_name)
        ser = ca.FileSerializer(str(tmp / f"{spec.name}.casadi"))
        ser.pack(functions)
        del ser  # the file is flushed and closed when the serializer goes
        cg = ca.CodeGenerator(f"{spec.name}.c", {"with_header": True})
        for fn in functions:
            cg.add(fn)
        cg.generate(str(tmp) + os.sep)
        comment = _header_comment(spec, functions)
        for ext in ("c", "h"):
            path = tmp / f"{spec.name}.{ext}"
            path.write_text(comment + path.read_text())
        names = [f"{spec.name}.{ext}" for ext in ("casadi", "c", "h")]
        data = {
            "schema": manifest.SCHEMA,
            "derivation": {"sources": entries, "options": spec.options, "sha256": digest},
            "versions": {
                "sympy": sp.__version__,
                "casadi": ca.__version__,
                "python": ".".join(platform.python_version_tuple()[:2]),
            },
            "artefacts": {nm: manifest.file_sha256(tmp / nm) for nm in names},
            **_describe(spec, functions),
        }
        (tmp / f"{spec.name}.json").write_text(manifest.dumps(data))
        for nm in [*names, f"{spec.name}.json"]:
            shutil.move(tmp / nm, out_dir / nm)
    return data
