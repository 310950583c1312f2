"""A general Lagrangian engine: energies in, mass matrix and forcing out.

Given generalised coordinates q, their rates q̇, time t, the kinetic energy T(q, q̇, t), the potential energy
U(q, t) and the non-conservative generalised forces Q(q, q̇, t, u), Lagrange's equations

    d/dt ∂L/∂q̇ᵢ − ∂L/∂qᵢ = Qᵢ,      L = T − U,

are expanded by the chain rule on plain symbols (no `Function` of t): with g(q, q̇, t) = ∂L/∂q̇ᵢ,
dg/dt = Σⱼ ∂g/∂q̇ⱼ q̈ⱼ + Σⱼ ∂g/∂qⱼ q̇ⱼ + ∂g/∂t. This is ~5× faster than `LagrangesMethod` on a 16-DOF
proxy and keeps the result in the form the code generators want,

    M(q, t, p) q̈ = f(q, q̇, t, u, p),   Mᵢⱼ = ∂²L/∂q̇ᵢ∂q̇ⱼ,
    fᵢ = Qᵢ + ∂L/∂qᵢ − Σⱼ ∂²L/∂q̇ᵢ∂qⱼ q̇ⱼ − ∂²L/∂q̇ᵢ∂t.

M is never inverted symbolically (a symbolic inverse swells the expressions by orders of magnitude); the
first-order ODE ẋ = [q̇; M⁻¹ f] is formed numerically by the emitter.

Point masses may be kept out of T (`Particle`): a particle of mass m at the inertial position r(q, t, a) (a the
prescribed coordinates) adds ½ m |ṙ|² to T, and its terms of Lagrange's equations are taken in Kane's factored
form (Kane & Levinson, *Dynamics: Theory and Applications*, 1985, §6.1; Lagrange's equations of
½ m ṙ·ṙ, since ∂ṙ/∂q̇ = ∂r/∂q = J): d/dt ∂T/∂q̇ − ∂T/∂q = m Jᵀ r̈ with r̈ = J q̈ + a₀, so

    M += m JᵀJ,    f −= m Jᵀ a₀,    a₀ = ∂(J q̇ + ṙ_a)/∂q · q̇ + ∂(J q̇ + ṙ_a)/∂(t, a, ȧ) · (1, ȧ, ä),

ṙ_a = ∂r/∂t + Σ ∂r/∂a ȧ. J and a₀ are a few hundred terms where the expanded ½ m |ṙ|² of a point carried by
a rotating, pitched, deflecting body is thousands (`particle_terms`); the emitter forms JᵀJ numerically.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp


@dataclass(frozen=True)
class Particle:
    """A point mass whose kinetic energy ½ m |ṙ|² belongs to T but is kept factored (module docstring).

    Attributes
    ----------
    mass : sympy.Expr
        m (kg), in the system's parameters.
    position : sympy.ImmutableMatrix
        r (3 × 1, m) in an inertial frame, a function of q, t and the prescribed coordinates (not of q̇);
        immutable, so that a particle's terms are derived once for all the variants (`particle_terms`).
    """

    mass: sp.Expr
    position: sp.ImmutableMatrix


@dataclass(frozen=True)
class LagrangianSystem:
    """A mechanical system described by its energies.

    Attributes
    ----------
    name : str
        Model name, used as the prefix of every generated function (``{name}_{what}``).
    t : sympy.Symbol
        Time (s).
    q, qd : tuple of sympy.Symbol
        Generalised coordinates and their time derivatives, in state order.
    T, U : sympy.Expr
        Kinetic energy T(q, q̇, t) and potential energy U(q, t) (J).
    Q : tuple of sympy.Expr
        Non-conservative generalised forces, one per coordinate (N or N m).
    params : tuple of sympy.Symbol
        Parameters, in the order of the generated parameter vector.
    inputs : tuple of sympy.Symbol
        Exogenous inputs (loads), in the order of the generated input vector.
    prescribed : tuple of (sympy.Symbol, sympy.Symbol, sympy.Symbol)
        Coordinates whose motion is given, not solved for (e.g. blade pitch): (angle, rate, acceleration), all
        three among `inputs`. T and U may depend on them; d/dt of ∂L/∂q̇ then carries ∂/∂angle · rate and
        ∂/∂rate · acceleration, the rheonomic terms of Lagrange's equations for the free coordinates.
    small : tuple of sympy.Symbol
        First-order small quantities of energies truncated at second order (deflections, their rates, the
        prescribed rates and accelerations). If given, the rheonomic terms keep only their parts of order ≤ 1 in
        them, the order of Lagrange's equations of such energies (a prescribed rate times a deflection rate
        would need third-order terms of T to be complete).
    particles : tuple of Particle
        Point masses whose ½ m |ṙ|² adds to T, exact (not truncated), in Kane's factored form.
    """

    name: str
    t: sp.Symbol
    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    T: sp.Expr
    U: sp.Expr
    Q: tuple[sp.Expr, ...]
    params: tuple[sp.Symbol, ...]
    inputs: tuple[sp.Symbol, ...]
    prescribed: tuple[tuple[sp.Symbol, sp.Symbol, sp.Symbol], ...] = ()
    small: tuple[sp.Symbol, ...] = ()
    particles: tuple[Particle, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.q)
        if not (len(self.qd) == len(self.Q) == n):
            raise ValueError(
                f"{self.name}: q, qd and Q need one entry per coordinate; got {n}, {len(self.qd)}, {len(self.Q)}"
            )
        if self.U.has(*self.qd):
            raise ValueError(f"{self.name}: U must not depend on the rates q̇")
        known = {self.t, *self.q, *self.qd, *self.params, *self.inputs}
        loose = {s for triple in self.prescribed for s in triple} - set(self.inputs)
        if loose:
            raise ValueError(f"{self.name}: prescribed {', '.join(sorted(map(str, loose)))} must be inputs")
        exprs = [("T", self.T), ("U", self.U), *((f"Q[{i}]", e) for i, e in enumerate(self.Q))]
        for k, particle in enumerate(self.particles):
            exprs.append((f"particles[{k}].mass", particle.mass))
            exprs += [(f"particles[{k}].position", e) for e in particle.position]
            if particle.position.has(*self.qd):
                raise ValueError(f"{self.name}: particles[{k}].position must not depend on the rates q̇")
        for what, expr in exprs:
            stray = expr.free_symbols - known
            if stray:
                names = ", ".join(sorted(str(s) for s in stray))
                raise ValueError(f"{self.name}: {what} uses undeclared symbols {names}")

    @property
    def state(self) -> tuple[sp.Symbol, ...]:
        """State vector x = [q, q̇] of the first-order form."""
        return (*self.q, *self.qd)

    @property
    def lagrangian(self) -> sp.Expr:
        """L = T − U (J)."""
        return self.T - self.U


@dataclass(frozen=True)
class ParticleTerms:
    """A particle's share of Lagrange's equations: m, the partial velocities J = ∂r/∂q (3 × n) and a₀ (3 × 1).

    Its velocity is v = J q̇ + v_a (v_a the rheonomic part), its acceleration J q̈ + a₀ (module docstring).
    """

    mass: sp.Expr
    J: sp.Matrix
    v_a: sp.Matrix
    a0: sp.Matrix


@dataclass(frozen=True)
class EquationsOfMotion:
    """M q̈ = f, kept apart so that M is solved numerically, never inverted symbolically.

    `M` and `f` are those of T, U and Q; the `particles` add m JᵀJ and −m Jᵀ a₀ (`full`).
    """

    system: LagrangianSystem
    M: sp.Matrix
    f: sp.Matrix
    particles: tuple[ParticleTerms, ...] = ()

    def full(self) -> tuple[sp.Matrix, sp.Matrix]:
        """M and f with the particles' terms, as (unexpanded) SymPy matrices."""
        M, f = self.M, self.f
        for pt in self.particles:
            M = M + pt.mass * pt.J.T * pt.J
            f = f - pt.mass * pt.J.T * pt.a0
        return M, f

    @property
    def residual(self) -> sp.Matrix:
        """M q̈ − f with q̈ as symbols ``<q>_ddot``; zero on the system's trajectories."""
        qdd = sp.Matrix([sp.Symbol(f"{qi.name}_ddot", **qi.assumptions0) for qi in self.system.q])
        M, f = self.full()
        return M * qdd - f


def particle_terms(system: LagrangianSystem) -> tuple[ParticleTerms, ...]:
    """J, v_a and a₀ of every particle of `system` (module docstring), by SymPy differentiation.

    Cached on the particles and the coordinates: a model's variants (which differ in Q only) and its Jacobi
    integral share them (turbine16's rollers: 5.5 s each time).
    """
    return _particle_terms(system.particles, system.q, system.qd, system.t, system.prescribed)


@lru_cache(maxsize=8)
def _particle_terms(particles, q, qd, t, prescribed) -> tuple[ParticleTerms, ...]:
    out = []
    for particle in particles:
        r = particle.position
        J = r.jacobian(q)
        v_a = sp.diff(r, t) + sum((sp.diff(r, a) * ad for a, ad, _ in prescribed), sp.zeros(3, 1))
        v = J * sp.Matrix(qd) + v_a
        a0 = v.jacobian(q) * sp.Matrix(qd) + sp.diff(v, t)
        for a, ad, add in prescribed:
            a0 += sp.diff(v, a) * ad + sp.diff(v, ad) * add
        out.append(ParticleTerms(particle.mass, J, v_a, a0))
    return tuple(out)


def equations_of_motion(system: LagrangianSystem, method: str = "chain") -> EquationsOfMotion:
    """Apply Lagrange's equations to `system` and return M and f (see module docstring).

    Parameters
    ----------
    system : LagrangianSystem
        The energies and forces.
    method : {"chain", "polynomial"}
        ``"chain"`` differentiates L as a whole, as SymPy expressions. ``"polynomial"`` computes the same
        M and f in a SymPy polynomial ring whose generators are the energies' atoms (symbols, sines,
        cosines, negative powers), differentiating by the chain rule through the atoms
        (`_polynomial_equations`): for the 16-DOF turbine 2 s instead of ~60 s, and M and f come out
        expanded, as `derive.emit.hoist` wants them. It needs T and U polynomial in their atoms.
    """
    particles = particle_terms(system)
    if method == "polynomial":
        M, f = _polynomial_equations(system.T, system.U, system.q, system.qd, system.t, system.prescribed, system.small)
        f = sp.Matrix([Qi + fi for Qi, fi in zip(system.Q, f, strict=True)])
        return EquationsOfMotion(system, M, f, particles)
    if method != "chain":
        raise ValueError(f"method = {method!r} is not one of 'chain', 'polynomial'")
    L = system.lagrangian
    q, qd, t = system.q, system.qd, system.t
    n = len(q)
    dL_dqd = [sp.diff(L, qd[i]) for i in range(n)]
    M = sp.Matrix(n, n, lambda i, j: sp.diff(dL_dqd[i], qd[j]))
    f = sp.Matrix(
        [
            system.Q[i]
            + sp.diff(L, q[i])
            - sum(sp.diff(dL_dqd[i], q[j]) * qd[j] for j in range(n))
            - sp.diff(dL_dqd[i], t)
            - _first_order(
                sum(sp.diff(dL_dqd[i], a) * ad + sp.diff(dL_dqd[i], ad) * add for a, ad, add in system.prescribed),
                system.small,
            )
            for i in range(n)
        ]
    )
    return EquationsOfMotion(system, M, f, particles)


def jacobi_integral(system: LagrangianSystem, method: str = "chain") -> sp.Expr:
    """The Jacobi (energy) integral h = Σ q̇ᵢ ∂L/∂q̇ᵢ − L (J), the particles' included.

    Conserved along the motion when L does not depend explicitly on t and Q = 0. `method` as in
    `equations_of_motion` (``"polynomial"``: in the ring of the energies' atoms, expanded). A particle adds
    m (J q̇)·v − ½ m v·v (`particle_energy`).
    """
    h_particles = sum((particle_energy(system, pt)[1] for pt in particle_terms(system)), sp.S.Zero)
    if method == "polynomial":
        gens = _generators((system.T, system.U), ())
        R, *elements = sp.ring(gens, sp.QQ)
        G = dict(zip(gens, elements, strict=True))
        Lp = R(system.T) - R(system.U)
        return sum((Lp.diff(G[r]) * G[r] for r in system.qd if r in G), -Lp).as_expr() + h_particles
    L = system.lagrangian
    return sum(qdi * sp.diff(L, qdi) for qdi in system.qd) - L + h_particles


def particle_energy(system: LagrangianSystem, pt: ParticleTerms) -> tuple[sp.Expr, sp.Expr]:
    """A particle's kinetic energy ½ m v·v and its share m (J q̇)·v − ½ m v·v of the Jacobi integral (J)."""
    Jqd = pt.J * sp.Matrix(system.qd)
    v = Jqd + pt.v_a
    T = pt.mass * (v.T * v)[0] / 2
    return T, pt.mass * (Jqd.T * v)[0] - T


def time_derivative(
    expr: sp.Expr, coords: tuple[sp.Symbol, ...], rates: tuple[sp.Symbol, ...], t: sp.Symbol
) -> sp.Expr:
    """Total time derivative of expr(q, t) by the chain rule: Σ ∂expr/∂qᵢ q̇ᵢ + ∂expr/∂t."""
    return sum(sp.diff(expr, c) * r for c, r in zip(coords, rates, strict=True)) + sp.diff(expr, t)


def _generators(exprs, variables) -> list[sp.Expr]:
    """The atoms of `exprs` as polynomial-ring generators, sorted structurally (hash-seed independent).

    Atoms are symbols, function applications and non-polynomial powers, closed under differentiation by
    `variables`.
    """
    gens: set[sp.Expr] = set()
    todo = list(exprs)
    while todo:
        for node in sp.preorder_traversal(todo.pop()):
            atom = isinstance(node, (sp.Symbol, sp.Function)) or (
                isinstance(node, sp.Pow) and not (node.exp.is_Integer and node.exp >= 0)
            )
            if atom and node not in gens:
                gens.add(node)
                if not isinstance(node, sp.Symbol):
                    todo += [sp.diff(node, v) for v in variables if node.has(v)]
    return sorted(gens, key=sp.default_sort_key)


@lru_cache(maxsize=8)
def _first_order(expr: sp.Expr, small: tuple[sp.Symbol, ...]) -> sp.Expr:
    """The terms of `expr` of degree ≤ 1 in `small` (all of it when `small` is empty)."""
    if not small:
        return expr
    terms = sp.Add.make_args(sp.expand(expr))
    return sp.Add(*(term for term in terms if sum(term.as_powers_dict().get(s, 0) for s in small) <= 1))


def _polynomial_equations(T, U, q, qd, t, prescribed=(), small=()) -> tuple[sp.Matrix, list[sp.Expr]]:
    """M and the conservative part of f by polynomial-ring arithmetic (cached: variants share T and U).

    With p_i = ∂T/∂q̇_i: M_ij = ∂p_i/∂q̇_j and f_i = ∂T/∂q_i − ∂U/∂q_i − Σ_k ∂p_i/∂q_k q̇_k − ∂p_i/∂t
    − Σ_a (∂p_i/∂a ȧ + ∂p_i/∂ȧ ä) over the prescribed coordinates a, where ∂/∂v of a polynomial in the atoms
    a is Σ_a ∂P/∂a · ∂a/∂v.
    """
    variables = (*q, t, *(a for a, _, _ in prescribed))
    gens = _generators((T, U, *(s for triple in prescribed for s in triple)), variables)
    R, *elements = sp.ring(gens, sp.QQ)
    G = dict(zip(gens, elements, strict=True))
    chain = {
        v: [(G[a], R(sp.diff(a, v))) for a in gens if not isinstance(a, sp.Symbol) and a.has(v)] for v in variables
    }

    def d(P, v):
        out = P.diff(G[v]) if v in G else R.zero
        for a, da in chain[v]:
            out += P.diff(a) * da
        return out

    Tp, Up = R(T), R(U)
    n = len(q)
    p = [Tp.diff(G[r]) if r in G else R.zero for r in qd]
    M = sp.Matrix(n, n, lambda i, j: p[i].diff(G[qd[j]]).as_expr() if qd[j] in G else sp.S.Zero)
    rates = [G.get(r, R.zero) for r in qd]
    f = []
    for i in range(n):
        fi = d(Tp, q[i]) - d(Up, q[i]) - d(p[i], t)
        for k in range(n):
            fi -= d(p[i], q[k]) * rates[k]
        rheonomic = R.zero
        for a, ad, add in prescribed:
            rheonomic += d(p[i], a) * G[ad] + p[i].diff(G[ad]) * G[add]
        if small:
            at = [gens.index(s) for s in small if s in G]
            rheonomic = R.from_dict({m: c for m, c in rheonomic.items() if sum(m[k] for k in at) <= 1})
        fi -= rheonomic
        f.append(fi.as_expr())
    return M, f
