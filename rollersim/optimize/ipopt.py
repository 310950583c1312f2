"""The damper's optimum by CasADi/IPOPT, with exact gradients of the simulated η through the RK4.

η(z) = (σ_q,0 − σ_q(z)) / σ_q,0 (eq. 25) over the design z ⊂ (ωd/ω0, μ, x0, m/m0) is maximised subject to
bounds and optionally max|θ| ≤ θmax. Its gradient comes from forward sensitivities of the compiled RK4
(`rollersim.kernel.batched` with ``n_sens`` directions): dσ_q/dz is the co-moment of q and dq/dz over
the record, accumulated in the same pass. The constraint uses the Kreisselmeier–Steinhauser aggregate
of |θ| over the record (ρ = 200/rad: at most ~0.01 rad above max|θ|, so slightly conservative), whose
gradient is continuous, where max|θ| jumps whenever the instant of the largest swing switches. The
design-to-parameter map (eq. 24 for Re, eq. 8 for me, the mode shape at x0) is a closed-form function
of z; its derivative, the inner factor of the chain rule, is taken by central differences with a
relative step of 1e-6 (error ~1e-10 relative).

**The friction non-smoothness.** sign(θ̇) (eq. 18) makes σ_q a non-differentiable function of z, and
its sensitivity ignores the jumps of the friction force, so the gradient would be wrong. IPOPT therefore
works on the smooth law tanh(θ̇/ε), by continuation: ε = `EPS_SCHEDULE` (rad/s) in turn, each solve
starting from the last optimum, loose tolerances first. ε stops where RK4 at the load's dt would turn
unstable (the friction slope ~1/ε is a real eigenvalue, `rollersim.blade.simulate.check_time_step`). The final
optimum is then **re-evaluated with the exact sign(θ̇)**, and that η is the one reported.

**Multi-start.** The paper reports a local maximum for m = 0.01 m0. The starts are the local maxima of
a coarse grid scan (sign friction, batched kernel) over the (ωd/ω0, μ) bounds; the best re-evaluated
optimum wins, and every start's outcome is reported. A narrow maximum can vanish at the continuation's
large ε (measured: m/m0 = 0.01 on 200 s of the synthetic load, a ridge at ωd/ω0 ≈ 1.04, μ ≈ 0.015 with
η 5 pp above the broad maximum): a start whose continuation merges into another start's optimum is
solved once more directly at the final ε.

IPOPT's failure (any return status other than a solved one) is reported with its status and never
returned as an optimum: `OptimizeError` when no start succeeds.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

import rollersim.kernel.batched as kmod
from rollersim.blade.simulate import check_time_step
from rollersim.core.validation import InputError, UserError, as_written, check_int, check_range
from rollersim.optimize.problem import DESIGN, DESIGN_UNITS, Problem, check_mass_ratio

#: ε of tanh(θ̇/ε) by continuation stage (rad/s): 0.3 (smooth, a wide basin) down to 0.03. Measured on
#: the synthetic load (600 s) for m/m0 = 0.01–0.04, the optimum's sign-friction η then lies within
#: 0.03 pp of the 41 × 41 grid's best (or above it); going on to 0.01 moved it by < 0.01 pp while
#: η(z) turns rough on the scale of IPOPT's steps (stick–slip transitions sharpen as ε → 0).
EPS_SCHEDULE = (0.3, 0.1, 0.03)
#: IPOPT tolerance per stage: loose while ε is still large, tight at the last.
STAGE_TOL = 1e-4
FINAL_TOL = 1e-6
#: Relative step of the central differences of the design-to-parameter map.
MAP_STEP = 1e-6
#: Default bounds of the design variables: Fig. 7's ranges; x0 and m/m0 as wide as the model allows.
DEFAULT_BOUNDS = {"freq_ratio": (0.85, 1.05), "mu": (0.0, 0.08), "x0": (20.0, 60.0), "mass_ratio": (0.005, 0.05)}
SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: Two optima closer than this in the scaled variables (1/1000 of each bound's span) are one.
MERGED = 1e-3


class OptimizeError(UserError, RuntimeError):
    """IPOPT did not converge from any start; the message gives each start's return status."""


@dataclass
class Evaluation:
    """η and max|θ| at one design, with their gradients along the free variables.

    ``theta_max`` is the kernel's smooth KS bound of max|θ| (`rollersim.kernel.batched.KS_RHO`): the
    maximum itself is not differentiable where the instant of the largest swing switches.
    """

    eta: float
    grad_eta: np.ndarray
    theta_max: float
    grad_theta_max: np.ndarray


class Evaluator:
    """η(z) and its gradient by the sensitivity kernel, for one friction law and ε.

    Parameters
    ----------
    problem : Problem
        Blade, load; its friction law is replaced by `variant`.
    free : tuple of str
        The free design variables (a subset of `DESIGN`, in that order).
    fixed : dict
        Values of the other design variables.
    eps : float
        ε of tanh(θ̇/ε) (rad/s).
    variant : str
        ``"smooth"`` (IPOPT) or ``""`` (sign; sensitivities then ignore the friction's jumps).
    """

    def __init__(self, problem: Problem, free: tuple[str, ...], fixed: dict, eps: float, variant: str = "smooth"):
        self.problem, self.free, self.fixed, self.eps, self.variant = problem, free, dict(fixed), eps, variant
        self.kernel = kmod.compiled(problem.model, variant, 1, len(free))
        if self.kernel is None:
            raise UserError("the optimiser needs the compiled kernel, and no C compiler works (set CC)")
        self.evaluations = 0
        self._last: tuple[bytes, Evaluation] | None = None
        self.history: list[np.ndarray] = []

    def design(self, z: np.ndarray) -> dict[str, float]:
        """All four design variables, the free ones from `z`."""
        d = dict(self.fixed)
        d.update(zip(self.free, (float(v) for v in z), strict=True))
        return d

    def _vector(self, d: dict) -> np.ndarray:
        return self.problem.vector(d["freq_ratio"], d["mu"], d["x0"], d["mass_ratio"], self.eps)

    def directions(self, z: np.ndarray) -> np.ndarray:
        """dp/dz (n_params × n_free) by central differences of the closed-form design map."""
        d = self.design(z)
        cols = []
        for name in self.free:
            h = MAP_STEP * max(abs(d[name]), 1e-2)
            lo, hi = dict(d), dict(d)
            lo[name] -= h
            hi[name] += h
            if name == "mu" and lo[name] < 0:  # μ enters p linearly: a one-sided difference is exact
                lo[name] = d[name]
                cols.append((self._vector(hi) - self._vector(lo)) / h)
                continue
            cols.append((self._vector(hi) - self._vector(lo)) / (2 * h))
        D = np.stack(cols, axis=1)
        i_om = self.problem.model.param_names.index("Omega")
        if np.any(D[i_om] != 0):
            raise InputError("a design direction changes Omega, which the sensitivity kernel holds fixed")
        return D

    def __call__(self, z: np.ndarray) -> Evaluation:
        """Evaluate at `z` (memoised for the last point: IPOPT asks for f, g and their gradients apart)."""
        z = np.asarray(z, dtype=float).ravel()
        key = z.tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        p = self._vector(self.design(z))
        P = np.concatenate([p, self.directions(z).T.ravel()])[:, None]
        pb = self.problem
        r = self.kernel.run(pb.load.f0, pb.t0, pb.dt, P, x0=pb.initial_states(self.kernel.source.nx, 1))
        self.evaluations += 1
        self.history.append(z.copy())
        sigma0 = self.problem.sigma0
        if r.diverged[0]:
            ev = Evaluation(math.nan, np.full(len(self.free), math.nan), math.nan, np.full(len(self.free), math.nan))
        else:
            ev = Evaluation(
                eta=float((sigma0 - r.sigma_q[0]) / sigma0),  # eq. (25)
                grad_eta=-r.d_sigma_q[:, 0] / sigma0,
                theta_max=float(r.ks_theta[0]),
                grad_theta_max=r.d_ks_theta[:, 0].copy(),
            )
        self._last = (key, ev)
        return ev


class _Scalar(ca.Callback):
    """f(u) = scale · value(z(u)) as a CasADi Function with an exact Jacobian, for nlpsol."""

    def __init__(self, name: str, evaluator: Evaluator, lo: np.ndarray, span: np.ndarray, which: str, scale: float):
        ca.Callback.__init__(self)
        self.ev, self.lo, self.span, self.which, self.scale = evaluator, lo, span, which, scale
        self.n = len(lo)
        self._jac = None
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.n, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(1, 1)

    def value(self, u) -> tuple[float, np.ndarray]:
        """Value and gradient in the scaled variables u ∈ [0, 1]."""
        # IPOPT relaxes the bounds by its bound_relax_factor (1e-8): a μ of −8e-18 at the lower bound is 0.
        e = self.ev(self.lo + self.span * np.clip(np.asarray(u, dtype=float).ravel(), 0.0, 1.0))
        if self.which == "eta":
            return self.scale * e.eta, self.scale * e.grad_eta * self.span
        return self.scale * e.theta_max, self.scale * e.grad_theta_max * self.span

    def eval(self, arg):
        return [self.value(arg[0])[0]]

    def has_jacobian(self, *args):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        outer = self

        class Jac(ca.Callback):
            def __init__(self):
                ca.Callback.__init__(self)
                self.construct(name, {"enable_fd": False})

            def get_n_in(self):
                return 2  # u and the nominal output

            def get_n_out(self):
                return 1

            def get_sparsity_in(self, i):
                return ca.Sparsity.dense(outer.n, 1) if i == 0 else ca.Sparsity.dense(1, 1)

            def get_sparsity_out(self, i):
                return ca.Sparsity.dense(1, outer.n)

            def eval(self, arg):
                return [ca.DM(outer.value(arg[0])[1]).T]

        self._jac = Jac()  # CasADi holds no reference to a Python callback: keep it alive
        return self._jac


@dataclass
class StartOutcome:
    """One start of the multi-start: where it began, where IPOPT ended, and how."""

    start: dict[str, float]
    design: dict[str, float] | None
    eta: float | None
    eta_smooth: float | None
    theta_max: float | None
    status: str
    iterations: int
    path: str = "continuation"


@dataclass
class Optimum:
    """The damper's optimum (see `optimize`); every quantity in SI units, η as a fraction.

    ``eta`` and ``theta_max`` are those of the exact sign(θ̇) friction at the optimum; ``eta_smooth``
    that of the last continuation stage (ε = ``eps``). ``sensitivities`` are ∂η/∂(ωd/ω0, μ, x0, m/m0)
    at the optimum (smooth law at ε), and ``d_eta_d_m`` ∂η/∂m in 1/kg.
    """

    method: str
    freq_ratio: float
    mu: float
    x0: float
    mass_ratio: float
    eta: float
    theta_max: float
    Re: float
    omega_d: float
    load: dict
    evaluations: int
    wall_s: float
    eta_smooth: float | None = None
    eps: float | None = None
    sensitivities: dict[str, float] = field(default_factory=dict)
    d_eta_d_m: float | None = None
    starts: list[StartOutcome] = field(default_factory=list)
    rotations: float | None = None

    def as_json(self) -> dict:
        """The CLI's JSON object (issue fields first)."""
        out = {
            "freq_ratio": self.freq_ratio,
            "mu": self.mu,
            "eta": self.eta,
            "Re": self.Re,
            "omega_d": self.omega_d,
            "theta_max": self.theta_max,
            "method": self.method,
            "load": self.load,
            "evaluations": self.evaluations,
            "wall_s": self.wall_s,
            "x0": self.x0,
            "mass_ratio": self.mass_ratio,
            "rotations": self.rotations,
        }
        if self.sensitivities:
            out["sensitivities"] = dict(self.sensitivities) | {"m": self.d_eta_d_m}
            out["sensitivities_eps"] = self.eps
        if self.method == "ipopt":
            out |= {"eta_smooth": self.eta_smooth, "eps": self.eps, "starts": [s.__dict__ for s in self.starts]}
        return out


def _bounds(free: tuple[str, ...], bounds: dict | None) -> tuple[np.ndarray, np.ndarray]:
    b = DEFAULT_BOUNDS | (bounds or {})
    lo, hi = [], []
    for name in free:
        a, c = (float(v) for v in b[name])
        if not (math.isfinite(a) and math.isfinite(c)) or not c > a:
            raise InputError(f"bounds of {name} = ({a:g}, {c:g}): the upper bound must exceed the lower one")
        lo.append(a)
        hi.append(c)
    return np.array(lo), np.array(hi)


#: Points per axis of the coarse scan whose local maxima are the starts: at most 9 × 9 = 81 starts.
SCAN_POINTS = 9


def check_options(
    free: tuple[str, ...], n_starts: int, bounds: dict | None, theta_max: float | None
) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """The optimiser's own options, before any work: the free variables in `DESIGN` order and their bounds."""
    unknown = [k for k in free if k not in DESIGN]
    if unknown or not free or len(set(free)) != len(free):
        raise InputError(f"free = {as_written(tuple(free))}; allowed: distinct names among {', '.join(DESIGN)}")
    free = tuple(k for k in DESIGN if k in free)
    if theta_max is not None:
        check_range("theta_max", theta_max, 0, lo_open=True, unit="rad")
    # A start is a local maximum of the coarse scan, which has SCAN_POINTS² cells.
    check_int("n_starts", n_starts, 1, SCAN_POINTS**2)
    lo, hi = _bounds(free, bounds)
    return free, lo, hi


def _check_sign_time_step(problem: Problem, fixed: dict, free: tuple[str, ...], lo, hi) -> None:
    """RK4's bounds at the load's dt for sign friction at the corners of the bounds (the final evaluation's law).

    The eigenvalues at rest grow with ωd/ω0 and m/m0 (`rollersim.optimize.sweep`'s `_check_stability`); the
    corners bound the box. Before the continuation, whose smooth-friction check would blame ε for a dt that is
    too coarse for the model itself.
    """
    ends = {k: (lo[free.index(k)], hi[free.index(k)]) if k in free else (fixed[k],) for k in DESIGN}
    for fr, mu, x0, mr in itertools.product(*ends.values()):
        try:
            check_time_step(problem.model, problem.vector(fr, mu, x0, mr), problem.dt, "")
        except InputError as exc:
            raise InputError(
                f"the load's time step at the design m/m0 = {mr:g}, x0 = {x0:g} m, omega_d/omega0 = {fr:g}, "
                f"mu = {mu:g} (a corner of the bounds): {exc}"
            ) from None


def _eps_stages(problem: Problem, hi_design: dict, schedule: tuple[float, ...]) -> list[float]:
    """The continuation's ε values that RK4 at the load's dt integrates stably at the stiffest design."""
    out = []
    for eps in schedule:
        p = problem.vector(hi_design["freq_ratio"], hi_design["mu"], hi_design["x0"], hi_design["mass_ratio"], eps)
        try:
            check_time_step(problem.model, p, problem.dt, "smooth")
        except InputError:
            break
        out.append(eps)
    if not out:
        raise InputError(
            f"dt = {problem.dt:g} s is too coarse for tanh(θ̇/ε) friction even at ε = {schedule[0]:g} rad/s; reduce dt"
        )
    return out


def _coarse_starts(problem: Problem, free, fixed, lo, hi, n_starts: int) -> list[np.ndarray]:
    """Local maxima of a 9 × 9 sign-friction scan over the (ωd/ω0, μ) bounds, best first."""
    from rollersim.optimize.sweep import parameter_matrix  # noqa: PLC0415

    n = SCAN_POINTS
    names = list(free)
    fr = np.linspace(*_range(names, "freq_ratio", lo, hi, fixed), n)
    mu = np.linspace(*_range(names, "mu", lo, hi, fixed), n)
    mid = {
        k: (0.5 * (lo[names.index(k)] + hi[names.index(k)]) if k in names else fixed[k]) for k in ("x0", "mass_ratio")
    }
    F, M = np.meshgrid(fr, mu, indexing="ij")
    cases = np.stack([np.full(F.size, mid["mass_ratio"]), np.full(F.size, mid["x0"]), F.ravel(), M.ravel()], axis=1)
    kern = kmod.compiled(problem.model, "")
    if kern is None:
        raise UserError("the optimiser needs the compiled kernel, and no C compiler works (set CC)")
    P = parameter_matrix(problem, cases)
    scan = kern.run(problem.load.f0, problem.t0, problem.dt, P, x0=problem.initial_states(kern.source.nx, P.shape[1]))
    eta = ((problem.sigma0 - scan.sigma_q) / problem.sigma0).reshape(n, n)
    if not np.isfinite(eta).any():
        raise OptimizeError(
            f"no start: every design of the {n} × {n} scan over the bounds (sign friction) "
            f"{'diverged' if np.all(scan.diverged) else 'gave no finite eta'}, although dt and the load passed "
            f"their checks; check the load (max |f0| = {float(np.max(np.abs(problem.load.f0))):.4g} N) and the bounds"
        )
    padded = np.pad(eta, 1, constant_values=-np.inf)
    peaks = []
    for i in range(n):
        for j in range(n):
            window = padded[i : i + 3, j : j + 3]
            if eta[i, j] >= np.max(window):
                peaks.append((eta[i, j], i, j))
    peaks.sort(reverse=True)
    starts = []
    for _, i, j in peaks[:n_starts]:
        d = {"freq_ratio": fr[i], "mu": mu[j], **mid}
        starts.append(np.array([d[k] for k in names]))
    return starts


def _range(names, key, lo, hi, fixed) -> tuple[float, float]:
    if key in names:
        k = names.index(key)
        return float(lo[k]), float(hi[k])
    return float(fixed[key]), float(fixed[key])


def _solve(ev: Evaluator, u0, lo, span, theta_max, tol, max_iter) -> tuple[np.ndarray, str, int]:
    """One IPOPT solve in the scaled variables; returns (u, return_status, iterations)."""
    n = len(lo)
    u = ca.MX.sym("u", n)
    # -100 η: the objective in percentage points, gradients of order 1–10 in the scaled variables.
    f_cb = _Scalar("neg_eta", ev, lo, span, "eta", -100.0)
    nlp = {"x": u, "f": f_cb(u)}
    keep = [f_cb]
    lbg = ubg = None
    if theta_max is not None:
        g_cb = _Scalar("theta_max", ev, lo, span, "theta", 1.0)
        keep.append(g_cb)
        nlp["g"] = g_cb(u)
        lbg, ubg = -np.inf, theta_max
    opts = {
        "ipopt.hessian_approximation": "limited-memory",
        "ipopt.tol": tol,
        "ipopt.acceptable_tol": 10 * tol,
        "ipopt.max_iter": max_iter,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
    }
    solver = ca.nlpsol("damper", "ipopt", nlp, opts)
    args = {"x0": u0, "lbx": 0.0, "ubx": 1.0}
    if theta_max is not None:
        args |= {"lbg": lbg, "ubg": ubg}
    sol = solver(**args)
    stats = solver.stats()
    del keep
    return np.asarray(sol["x"]).ravel(), str(stats["return_status"]), int(stats.get("iter_count", 0))


def optimize_problem(
    problem: Problem,
    mass_ratio: float,
    x0: float,
    *,
    free: tuple[str, ...] = ("freq_ratio", "mu"),
    fixed: dict | None = None,
    bounds: dict | None = None,
    theta_max: float | None = None,
    n_starts: int = 3,
    eps_schedule: tuple[float, ...] = EPS_SCHEDULE,
    max_iter: int = 60,
) -> Optimum:
    """Maximise η on `problem` by IPOPT (see the module notes); the core of `optimize`."""
    t_start = time.perf_counter()
    check_mass_ratio(mass_ratio)
    free, lo, hi = check_options(free, n_starts, bounds, theta_max)
    base = {"freq_ratio": 0.95, "mu": 0.03, "x0": x0, "mass_ratio": mass_ratio} | (fixed or {})
    fixed_vals = {k: float(v) for k, v in base.items() if k not in free}
    span = hi - lo
    _check_sign_time_step(problem, fixed_vals, free, lo, hi)
    hi_design = fixed_vals | dict(zip(free, hi, strict=True))
    stages = _eps_stages(problem, hi_design, eps_schedule)
    starts = _coarse_starts(problem, free, fixed_vals, lo, hi, n_starts)
    sign_kernel = kmod.compiled(problem.model, "", 1)
    evaluations = 9 * 9
    outcomes: list[StartOutcome] = []
    best = None
    ends: list[np.ndarray] = []
    queue = [(z0, stages) for z0 in starts]
    while queue:
        z0, path = queue.pop(0)
        u = (z0 - lo) / span
        status, iters, ev = "", 0, None
        for k, eps in enumerate(path):
            ev = Evaluator(problem, free, fixed_vals, eps)
            tol = FINAL_TOL if k == len(path) - 1 else STAGE_TOL
            u, status, it = _solve(ev, u, lo, span, theta_max, tol, max_iter)
            iters += it
            evaluations += ev.evaluations
            if status not in SOLVED:
                break
        start = dict(zip(free, (float(v) for v in z0), strict=True))
        how = "continuation" if len(path) > 1 else f"direct at eps = {path[0]:g}"
        if status not in SOLVED:
            outcomes.append(StartOutcome(start, None, None, None, None, status, iters, how))
            continue
        u = np.clip(u, 0.0, 1.0)
        # A narrow maximum of the sharp objective can vanish at large ε: a continuation from its start
        # then lands on another start's optimum. Such a start is solved again directly at the final ε.
        if len(path) > 1 and any(np.max(np.abs(u - v)) < MERGED for v in ends):
            queue.append((z0, stages[-1:]))
        ends.append(u)
        z = lo + span * u
        smooth = ev(z)
        d = ev.design(z)
        p = problem.vector(d["freq_ratio"], d["mu"], d["x0"], d["mass_ratio"])
        exact = sign_kernel.run(
            problem.load.f0, problem.t0, problem.dt, p[:, None], x0=problem.initial_states(sign_kernel.source.nx, 1)
        )
        evaluations += 1
        eta = float((problem.sigma0 - exact.sigma_q[0]) / problem.sigma0)  # eq. (25), exact sign(θ̇)
        if theta_max is not None and exact.max_abs_theta[0] > theta_max * (1 + 1e-3):
            status = f"{status}; max|θ| = {exact.max_abs_theta[0]:.4g} rad > {theta_max:g} rad with sign friction"
        outcomes.append(StartOutcome(start, d, eta, smooth.eta, float(exact.max_abs_theta[0]), status, iters, how))
        if best is None or eta > best[0]:
            best = (eta, d, smooth, exact, path[-1])
    if best is None:
        lines = "; ".join(
            f"start ({', '.join(f'{k} {v:.4g}' for k, v in o.start.items())}): IPOPT status {o.status} after "
            f"{o.iterations} iterations"
            for o in outcomes
        )
        raise OptimizeError(f"IPOPT did not converge from any of {len(starts)} start(s): {lines}")
    eta, d, smooth, exact, eps = best
    sens_ev = Evaluator(problem, DESIGN, {}, eps)
    sens = sens_ev(np.array([d[k] for k in DESIGN]))
    evaluations += 1
    sensitivities = dict(zip(DESIGN, (float(v) for v in sens.grad_eta), strict=True))
    m0 = problem.blade(d["x0"]).m0
    return Optimum(
        method="ipopt",
        freq_ratio=d["freq_ratio"],
        mu=d["mu"],
        x0=d["x0"],
        mass_ratio=d["mass_ratio"],
        eta=eta,
        theta_max=float(exact.max_abs_theta[0]),
        Re=problem.Re(d["freq_ratio"], d["x0"]),
        omega_d=problem.omega_d(d["freq_ratio"], d["x0"]),
        load=problem.describe_load(),
        evaluations=evaluations,
        wall_s=time.perf_counter() - t_start,
        eta_smooth=smooth.eta,
        eps=eps,
        sensitivities=sensitivities,
        d_eta_d_m=sensitivities["mass_ratio"] / m0,
        starts=outcomes,
        rotations=float(exact.rotations[0]),
    )


__all__ = ["DESIGN_UNITS", "EPS_SCHEDULE", "Evaluator", "OptimizeError", "Optimum", "optimize_problem"]
