"""NumPy callables of a model's M and f by SymPy `lambdify`: the independent reference backend.

Used to cross-check the CasADi VM and the generated C, and as the scipy `solve_ivp` baseline of
`rollersim bench sim2dof`. Arguments follow the generated functions exactly: (x, u, t, p) in manifest order.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import sympy as sp

from derive.lagrange import equations_of_motion
from derive.spec import ModelSpec


def _explicit(e: sp.Matrix) -> sp.Matrix:
    """Named functions of a model (nodes with an ``explicit`` method) replaced by their closed forms."""
    return e.replace(lambda n: callable(getattr(n, "explicit", None)), lambda n: n.explicit())


def lambdified(spec: ModelSpec, variant: str = "") -> tuple[Callable, Callable]:
    """``M(x, t, p)`` and ``f(x, u, t, p)`` of a model variant as NumPy functions (dense arrays).

    A model with prescribed coordinates has ``M(x, u, t, p)``, as its generated M.
    """
    system = spec.variants[variant]
    eom = equations_of_motion(system, spec.options.get("lagrange", "chain"))
    vector = {s.symbol for s in spec.params}
    inert = {s: 0 for s in system.params if s not in vector}
    xs = [s.symbol for s in spec.states]
    us = [s.symbol for s in spec.inputs]
    ps = [s.symbol for s in spec.params]
    t = spec.time.symbol
    Mx, fx = (_explicit(e.subs(inert)) for e in eom.full())  # with the particles' m JᵀJ, −m Jᵀ a₀
    # M reads the prescribed coordinates from u, as the generated M(x, u, t, p) of such a model.
    m_args = (xs, us, t, ps) if system.prescribed else (xs, t, ps)
    M = sp.lambdify(m_args, Mx, modules="numpy", cse=True)
    f = sp.lambdify((xs, us, t, ps), fx, modules="numpy", cse=True)

    def mass_fn(*args):
        return np.asarray(M(*args), dtype=float)

    def f_fn(x, u, tt, p):
        return np.asarray(f(x, u, tt, p), dtype=float).ravel()

    return mass_fn, f_fn


def xdot(spec: ModelSpec, variant: str = "") -> Callable:
    """``xdot(x, u, t, p)`` = [q̇; M⁻¹ f] with M solved by `numpy.linalg.solve`."""
    mass_fn, f_fn = lambdified(spec, variant)
    n = len(spec.default.q)
    with_u = bool(spec.variants[variant].prescribed)

    def rhs(x, u, tt, p):
        x = np.asarray(x, dtype=float)
        Mv = mass_fn(x, u, tt, p) if with_u else mass_fn(x, tt, p)
        return np.concatenate([x[n:], np.linalg.solve(Mv, f_fn(x, u, tt, p))])

    return rhs
