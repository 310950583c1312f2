"""Fixed-step RK4 (the paper's method, Section 4) over a whole load record, compiled or in CasADi's VM.

One Python→CasADi call costs ~25 µs whatever the work, so the time loop runs inside compiled code. The
RK4 step is built here in SX from the generated ``{model}_xdot_harmonic`` (`rk4_step`). The compiled
path runs it in `rollersim.optimize.kernel` with one lane: the same generated C as the batched sweeps
and the exported C package, called once per chunk of `CHUNK` steps (a 600-s run at dt = 0.01 is 30
calls). The VM path repeats the step by `Function.mapaccum` over a chunk (`rk4_chunk`), the last chunk
padded with zero load and its surplus steps dropped.

The load is sampled at the step instants t_k = t0 + k dt; RK4's mid-step load is the mean of f_k and
f_{k+1} (linear interpolation between samples).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import casadi as ca
import numpy as np

from rollersim.artefacts import Model
from rollersim.validation import UserError

CHUNK = 2048


def _rotate(h: ca.SX, cos_w: ca.SX, sin_w: ca.SX) -> ca.SX:
    """[sin a; cos a] → [sin(a + w); cos(a + w)] by angle addition."""
    nh = h.numel() // 2
    sn, cs = h[:nh], h[nh:]
    return ca.vertcat(sn * cos_w + cs * sin_w, cs * cos_w - sn * sin_w)


class DivergedError(UserError, FloatingPointError):
    """The state became non-finite (overflow or NaN) at time `t` (s); callers add the likely cause."""

    def __init__(self, t: float, cause: str = "the state overflowed"):
        self.t = t
        self.cause = cause
        super().__init__(f"diverged at t = {t:g} s: {cause}")


def rk4_step(xdot: ca.Function) -> ca.Function:
    """One RK4 step ``step(x, f_a, f_b, t, dt, p, c, h, rot) -> x_next`` of ẋ = xdot(x, u, t, p, c, h).

    `xdot` is a generated ``{model}_xdot_harmonic``: c are the hoisted parameter coefficients and
    h = [sin(ωt + φ); cos(ωt + φ)] the model's harmonics at the step start t; `rot` holds cos and sin of
    ω dt/2 and ω dt, which rotate h exactly to the later stage times (two sincos fewer per step).
    `f_a`, `f_b` are the input at t and t + dt. Built in SX so that the four RHS evaluations are
    inlined into one flat instruction list, then CSE'd.
    """
    nx, nu, npar, nc, nh2 = (xdot.size1_in(i) for i in (0, 1, 3, 4, 5))
    nh = nh2 // 2
    x = ca.SX.sym("x", nx)
    fa, fb = ca.SX.sym("f_a", nu), ca.SX.sym("f_b", nu)
    t, dt, p, c = ca.SX.sym("t"), ca.SX.sym("dt"), ca.SX.sym("p", npar), ca.SX.sym("c", nc)
    h, rot = ca.SX.sym("h", nh2), ca.SX.sym("rot", 4 * nh)
    h_mid = _rotate(h, rot[:nh], rot[nh : 2 * nh])
    h_end = _rotate(h, rot[2 * nh : 3 * nh], rot[3 * nh :])
    fm = 0.5 * (fa + fb)
    k1 = xdot(x, fa, t, p, c, h)
    k2 = xdot(x + 0.5 * dt * k1, fm, t + 0.5 * dt, p, c, h_mid)
    k3 = xdot(x + 0.5 * dt * k2, fm, t + 0.5 * dt, p, c, h_mid)
    k4 = xdot(x + dt * k3, fb, t + dt, p, c, h_end)
    x_next = ca.cse(x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    return ca.Function(
        f"{xdot.name()}_rk4",
        [x, fa, fb, t, dt, p, c, h, rot],
        [x_next],
        ["x", "f_a", "f_b", "t", "dt", "p", "c", "h", "rot"],
        ["x_next"],
    )


def rk4_chunk(xdot: ca.Function, coeffs: ca.Function, harmonics: ca.Function, n_steps: int = CHUNK) -> ca.Function:
    """``chunk(x0, F, t0, dt, p) -> X``: `n_steps` RK4 steps from t0.

    F is nu × (n_steps + 1), the load at t0 + k dt for k = 0 … n_steps; X is nx × n_steps, the state
    after each step. The coefficients c = coeffs(p) and the harmonics' rotation constants are computed
    once per chunk. Step k starts at t_k = t0 + k dt, k counted exactly in the accumulator (a running
    sum t += dt would drift by ~1e-12 s over a 600-s record).
    """
    step = rk4_step(xdot)
    nx, nu, npar, nc, nh2 = (xdot.size1_in(i) for i in (0, 1, 3, 4, 5))
    nh = nh2 // 2
    # The accumulator carries [x; k; h]: the step counter and the harmonics at t_k, rotated by ω dt from
    # step to step. They are evaluated exactly at each chunk start, so the rotation's rounding (~1 ulp a
    # step) stays below ~5e-13 over a chunk, far under RK4's truncation error; one sincos per harmonic
    # per chunk instead of per step (the sincos calls dominate a step's cost).
    xa, fa, fb = ca.SX.sym("xa", nx + 1 + nh2), ca.SX.sym("f_a", nu), ca.SX.sym("f_b", nu)
    t0, dt, p, c = ca.SX.sym("t0"), ca.SX.sym("dt"), ca.SX.sym("p", npar), ca.SX.sym("c", nc)
    rot = ca.SX.sym("rot", 4 * nh)
    tk = t0 + xa[nx] * dt
    h = xa[nx + 1 :]
    counted = ca.Function(
        "counted",
        [xa, fa, fb, t0, dt, p, c, rot],
        [
            ca.vertcat(
                step(xa[:nx], fa, fb, tk, dt, p, c, h, rot), xa[nx] + 1, _rotate(h, rot[2 * nh : 3 * nh], rot[3 * nh :])
            )
        ],
    )
    x0 = ca.MX.sym("x0", nx)
    F = ca.MX.sym("F", nu, n_steps + 1)
    T0, DT, P = ca.MX.sym("t0"), ca.MX.sym("dt"), ca.MX.sym("p", npar)
    Om, Ph = harmonics(P)
    Rot = ca.vertcat(ca.cos(Om * DT / 2), ca.sin(Om * DT / 2), ca.cos(Om * DT), ca.sin(Om * DT))
    h0 = ca.vertcat(ca.sin(Om * T0 + Ph), ca.cos(Om * T0 + Ph))
    per_chunk = (T0, DT, P, coeffs(P), Rot)
    acc = counted.mapaccum("acc", n_steps)
    Xa = acc(ca.vertcat(x0, 0, h0), F[:, :-1], F[:, 1:], *(ca.repmat(v, 1, n_steps) for v in per_chunk))
    return ca.Function(
        f"{xdot.name()}_rk4_chunk{n_steps}", [x0, F, T0, DT, P], [Xa[:nx, :]], ["x0", "F", "t0", "dt", "p"], ["X"]
    )


@functools.cache
def _chunk_function(model: Model, variant: str, backend: str):
    """The compiled one-lane kernel, or the VM's chunk Function when compiled code is unavailable."""
    if backend == "compiled":
        from rollersim.optimize.kernel import compiled  # noqa: PLC0415  (the kernel builds on this module)

        kern = compiled(model, variant, 1)
        if kern is not None:
            return kern, "compiled"
    fn = rk4_chunk(
        model.function("xdot_harmonic", variant),
        model.function("coeffs", variant),
        model.function("harmonics", variant),
    )
    return fn, "vm"


def run_rk4(
    model: Model,
    variant: str,
    x0: np.ndarray,
    load: np.ndarray,
    t0: float,
    dt: float,
    p: np.ndarray,
    *,
    backend: str = "compiled",
    progress: Callable[[int, int], None] | None = None,
) -> tuple[np.ndarray, str]:
    """Integrate over the whole record `load` (nu × (n+1), or length n+1 for one input).

    Parameters
    ----------
    backend : {"compiled", "vm"}
        ``"compiled"`` runs C from the hash-keyed cache (falling back to the VM with a warning when no
        compiler works); ``"vm"`` runs CasADi's virtual machine.

    Returns
    -------
    X : ndarray, shape (nx, n + 1)
        States at t0, t0 + dt, …, the first column being `x0`.
    backend : str
        The path that actually ran.
    """
    if backend not in ("compiled", "vm"):
        raise ValueError(f"backend = {backend!r}; allowed: 'compiled', 'vm'")
    F = np.atleast_2d(np.asarray(load, dtype=float))
    nu, n = F.shape[0], F.shape[1] - 1
    fn, used = _chunk_function(model, variant, backend)
    nx = len(x0)
    n_chunks = -(-n // CHUNK)
    # Row-major (steps × channels) buffers are CasADi's column-major (channels × steps): a chunk reads and
    # writes them in place. Padding to whole chunks keeps the surplus steps of the last one in bounds.
    Fp = np.zeros((n_chunks * CHUNK + 1, nu))
    Fp[: n + 1] = F.T
    Xt = np.empty((n_chunks * CHUNK + 1, nx))
    Xt[0] = x0
    p = np.ascontiguousarray(p, dtype=float)
    if used == "compiled":
        # One lane: the kernel's struct-of-arrays buffers are the plain row-major (steps × states) ones.
        x = np.array(x0, dtype=float).reshape(nx, 1)
        P = p.reshape(-1, 1)
        stats = fn.initial_stats(x)
        lane_bad = np.full(1, -1, dtype=np.int64)
    for c in range(n_chunks):
        k = c * CHUNK
        tc = np.array([t0 + k * dt])
        if used == "compiled":
            m = min(CHUNK, n - k)
            fn.call(k, Fp[k : k + m + 1], t0, dt, P, x, stats, lane_bad, Xt[k : k + m + 1])
        else:
            Xt[k + 1 : k + 1 + CHUNK] = np.asarray(fn(Xt[k], Fp[k : k + CHUNK + 1].T, tc, dt, p)).T
        last = min(k + CHUNK, n)
        if not np.all(np.isfinite(Xt[last])):
            bad = k + 1 + int(np.argmax(~np.all(np.isfinite(Xt[k + 1 : last + 1]), axis=1)))
            raise DivergedError(t0 + bad * dt)
        if progress is not None:
            progress(c + 1, n_chunks)
    return Xt[: n + 1].T, used  # a view: copying 600 s of states would cost ~10 % of the run


def run_reference(
    model: Model,
    variant: str,
    x0: np.ndarray,
    load: np.ndarray,
    t0: float,
    dt: float,
    p: np.ndarray,
    *,
    rtol: float = 1e-12,
    atol: float = 1e-14,
) -> np.ndarray:
    """Adaptive reference solution by CasADi's CVODES (variable-order Adams), for verification.

    The load between samples is the same piecewise-linear f0 that `run_rk4` integrates, so the two
    solve the same ODE and differ only by RK4's truncation error. CVODES restarts at every sample,
    where the load's slope jumps (one run across the kinks reached only 2e-5 relative at rtol 1e-12);
    the intervals run as one `mapaccum` call. Measured on 20 s of a resonant, undamped case against RK4
    at dt/64: 2.9e-7 relative at the default tolerances. Use the smooth friction variant: sign(θ̇) is
    discontinuous and stalls any error-controlled step size at every stick of the roller.

    Returns
    -------
    X : ndarray, shape (nx, n + 1)
        States at t0, t0 + dt, …
    """
    xdot = model.function("xdot", variant)
    nx, nu, npar = xdot.size1_in(0), xdot.size1_in(1), xdot.size1_in(3)
    x, s = ca.SX.sym("x", nx), ca.SX.sym("s")  # s: time within the interval, 0 … dt
    fa, fb, ta, h, pp = (ca.SX.sym(n, k) for n, k in (("f_a", nu), ("f_b", nu), ("t_a", 1), ("h", 1), ("p", npar)))
    ode = {"x": x, "t": s, "p": ca.vertcat(fa, fb, ta, h, pp), "ode": xdot(x, fa + (fb - fa) * s / h, ta + s, pp)}
    opts = {"abstol": atol, "reltol": rtol, "linear_multistep_method": "adams"}
    step = ca.integrator("reference", "cvodes", ode, 0.0, dt, opts)
    F = np.atleast_2d(np.asarray(load, dtype=float))
    n = F.shape[1] - 1
    params = np.vstack(
        [
            F[:, :-1],
            F[:, 1:],
            t0 + dt * np.arange(n)[None, :],
            np.full((1, n), dt),
            np.repeat(np.asarray(p, dtype=float)[:, None], n, axis=1),
        ]
    )
    out = step.mapaccum("reference_record", n, ["x0"], ["xf"])(x0=x0, p=params)
    return np.hstack([np.asarray(x0, dtype=float)[:, None], np.asarray(out["xf"])])
