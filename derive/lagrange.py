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
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp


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

    def __post_init__(self) -> None:
        n = len(self.q)
        if not (len(self.qd) == len(self.Q) == n):
            raise ValueError(
                f"{self.name}: q, qd and Q need one entry per coordinate; got {n}, {len(self.qd)}, {len(self.Q)}"
            )
        if self.U.has(*self.qd):
            raise ValueError(f"{self.name}: U must not depend on the rates q̇")
        known = {self.t, *self.q, *self.qd, *self.params, *self.inputs}
        for what, expr in (("T", self.T), ("U", self.U), *((f"Q[{i}]", e) for i, e in enumerate(self.Q))):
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
class EquationsOfMotion:
    """M q̈ = f, kept apart so that M is solved numerically, never inverted symbolically."""

    system: LagrangianSystem
    M: sp.Matrix
    f: sp.Matrix

    @property
    def residual(self) -> sp.Matrix:
        """M q̈ − f with q̈ as symbols ``<q>_ddot``; zero on the system's trajectories."""
        qdd = sp.Matrix([sp.Symbol(f"{qi.name}_ddot", **qi.assumptions0) for qi in self.system.q])
        return self.M * qdd - self.f


def equations_of_motion(system: LagrangianSystem) -> EquationsOfMotion:
    """Apply Lagrange's equations to `system` and return M and f (see module docstring)."""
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
            for i in range(n)
        ]
    )
    return EquationsOfMotion(system, M, f)


def jacobi_integral(system: LagrangianSystem) -> sp.Expr:
    """The Jacobi (energy) integral h = Σ q̇ᵢ ∂L/∂q̇ᵢ − L (J).

    Conserved along the motion when L does not depend explicitly on t and Q = 0.
    """
    L = system.lagrangian
    return sum(qdi * sp.diff(L, qdi) for qdi in system.qd) - L


def time_derivative(
    expr: sp.Expr, coords: tuple[sp.Symbol, ...], rates: tuple[sp.Symbol, ...], t: sp.Symbol
) -> sp.Expr:
    """Total time derivative of expr(q, t) by the chain rule: Σ ∂expr/∂qᵢ q̇ᵢ + ∂expr/∂t."""
    return sum(sp.diff(expr, c) * r for c, r in zip(coords, rates, strict=True)) + sp.diff(expr, t)
