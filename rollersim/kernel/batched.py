"""The batched RK4 kernel: B parameter sets of one generated model over one shared load record, in C.

The kernel is generated from the committed artefacts: the RK4 step of ``{model}_xdot_harmonic`` (built
by `rollersim.kernel.rk4.rk4_step`, the four stages inlined and CSE'd in SX) together with the harmonics'
rotation, ``{model}_coeffs`` and ``{model}_harmonics``, emitted by `rollersim.kernel.emit` as lane
loops into ``c_templates/kernel.c.in`` and compiled once per content hash into the cache of
`rollersim.core.artefacts` (``$ROLLERSIM_CACHE``).

Two flavours of the same code:

* ``lanes=1``, scalar: `rollersim.kernel.run.run_rk4`'s compiled single-run path, and the optimiser's
  sensitivity runs.
* ``lanes=LANES``, vectorised (``-O3 -fopenmp-simd -fno-math-errno``, AVX2 and glibc's libmvec when the
  host has them): sweeps. Every lane of a block runs the same vector instructions, so a case gives the
  same bits whichever block and lane it lands in: a sweep's result does not depend on its chunking or
  worker split. The scalar flavour calls the same libmvec functions on a broadcast vector
  (`rollersim.kernel.emit.vector_math`), so batched and single runs agree bit for bit too.

Not ``-ffast-math``: its finite-math assumption would remove the divergence check (``isfinite``), and
its reassociation would make the batched and single-run paths differ. Without it the vectorised kernel
costs about a fifth of a single run per case (`rollersim bench optimize`: 0.17–0.2).

Forward sensitivities (``n_sens > 0``) extend the state with dx/dp·d_j for given parameter directions
d_j: x, S ↦ step(x), ∂step/∂x S + ∂step/∂p d + ∂step/∂c ∂c/∂p d, exact derivatives of the very RK4
arithmetic (``casadi.jtimes`` on the SX step), for the gradient of η in `rollersim.optimize.ipopt`.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import math
import platform
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from rollersim.core import artefacts
from rollersim.core.artefacts import Model, cpu_flags
from rollersim.kernel.emit import emit_function, vector_math
from rollersim.kernel.rk4 import CHUNK, _rotate, rk4_step
from rollersim.kernel.templates import render_template

#: Lanes per block of the vectorised kernel: two AVX2 vectors of doubles per instruction, which keeps
#: both FP pipes busy. Measured per 600-s run: 4 lanes 2.3 ms, 8 lanes 1.4 ms, 16 lanes 2.5 ms (register
#: spills); AVX-512 with 8 or 16 lanes 2.0 and 1.8 ms.
LANES = 8
#: Flags of both flavours. -ffp-contract=off: no fused multiply-add, so that the scalar kernel gives the
#: CasADi VM's bits and the vectorised one differs from it only through libmvec's sin/cos (< 4 ulp).
BASE_FLAGS = ("-std=gnu99", "-O3", "-fPIC", "-shared", "-ffp-contract=off", "-fno-math-errno")
SIMD_FLAGS = ("-fopenmp-simd",)
#: ρ of the KS aggregate of |θ| (1/rad): it exceeds max|θ| by at most log(n)/ρ for n samples within
#: ~1/ρ of the maximum, ~0.01 rad for the few samples at the top of the largest swings.
KS_RHO = 200.0
#: Statistics per lane, in the order of kernel.c.in's S_* indices.
STAT_NAMES = ("mean_q", "m2_q", "max_abs_theta", "rotations", "wind")


@functools.cache
def isa_flags() -> tuple[str, ...]:
    """AVX2 + FMA code generation when this CPU has both and glibc's libmvec is there; else none.

    Without them (another CPU or OS) both flavours call libm's scalar functions: slower, still the same
    bits in the batched and the single-run kernel. The flags enter the cache key, so a cache shared
    between machines never hands AVX2 code to a CPU without it. (-ffp-contract=off keeps FMA
    instructions out of the model's own arithmetic; libmvec uses them inside its functions.)
    """
    if platform.machine() not in ("x86_64", "AMD64") or ctypes.util.find_library("mvec") is None:
        return ()
    return ("-mavx2", "-mfma") if {"avx2", "fma"} <= cpu_flags() else ()


def step_functions(model: Model, variant: str, n_sens: int = 0) -> tuple[ca.Function, ca.Function, ca.Function]:
    """The SX Functions the kernel runs: ``step``, ``coeffs`` and ``harmonics``.

    ``step(x, f_a, f_b, t, dt, p, c, h, rot) -> (x_next, h_next)`` is `rollersim.kernel.rk4.rk4_step`
    followed by the rotation of h by ω dt (as `rollersim.kernel.rk4.rk4_chunk` carries it).
    With ``n_sens`` directions the state is [x; S_1; …] (nx (1 + n_sens)), the parameters [p; d_1; …]
    and the coefficients [c; ∂c/∂p d_1; …]; the directions must not change the harmonics' ω (checked
    by `Kernel.run`).
    """
    xdot = model.function("xdot_harmonic", variant)
    coeffs, harmonics = model.function("coeffs", variant), model.function("harmonics", variant)
    base = rk4_step(xdot)
    nx, nu, npar, nc, nh2 = (xdot.size1_in(i) for i in (0, 1, 3, 4, 5))
    nh = nh2 // 2
    x = ca.SX.sym("x", nx * (1 + n_sens))
    fa, fb, t, dt = ca.SX.sym("f_a", nu), ca.SX.sym("f_b", nu), ca.SX.sym("t"), ca.SX.sym("dt")
    p, c = ca.SX.sym("p", npar * (1 + n_sens)), ca.SX.sym("c", nc * (1 + n_sens))
    h, rot = ca.SX.sym("h", nh2), ca.SX.sym("rot", 4 * nh)
    x0, p0, c0 = x[:nx], p[:npar], c[:nc]
    xn = base(x0, fa, fb, t, dt, p0, c0, h, rot)
    c_out = coeffs(p0)
    outs_x, outs_c = [xn], [c_out]
    for j in range(n_sens):
        sl = slice(nx * (j + 1), nx * (j + 2))
        d_p, d_c = p[npar * (j + 1) : npar * (j + 2)], c[nc * (j + 1) : nc * (j + 2)]
        outs_x.append(ca.jtimes(xn, ca.vertcat(x0, p0, c0), ca.vertcat(x[sl], d_p, d_c)))
        outs_c.append(ca.jtimes(c_out, p0, d_p))
    hn = _rotate(h, rot[2 * nh : 3 * nh], rot[3 * nh :])
    suffix = f"_sens{n_sens}" if n_sens else ""
    step = ca.Function(
        f"{xdot.name()}_step{suffix}",
        [x, fa, fb, t, dt, p, c, h, rot],
        [ca.cse(ca.vertcat(*outs_x)), hn],
        ["x", "f_a", "f_b", "t", "dt", "p", "c", "h", "rot"],
        ["x_next", "h_next"],
    )
    om, ph = harmonics(p0)
    coeffs_aug = ca.Function(f"{coeffs.name()}{suffix}", [p], [ca.cse(ca.vertcat(*outs_c))], ["p"], ["c"])
    harm_aug = ca.Function(f"{harmonics.name()}{suffix}", [p], [om, ph], ["p"], ["omega", "phase"])
    return step, coeffs_aug, harm_aug


@dataclass(frozen=True, eq=False)  # identity hash: one source object per (model, variant, lanes)
class KernelSource:
    """The C source of one kernel and what it was made from."""

    name: str
    text: str
    lanes: int
    simd: bool
    nx: int
    nx_base: int
    n_params: int
    n_sens: int
    iq: int
    ith: int

    @property
    def has_theta(self) -> bool:
        """Whether the model has the roller angle θ (and q, which its statistics need too)."""
        return self.iq >= 0 and self.ith >= 0


def kernel_source(model: Model, variant: str, lanes: int, n_sens: int = 0, simd: bool | None = None) -> KernelSource:
    """Render ``kernel.c.in`` for a model; `simd` (vector math, `isa_flags`) defaults to the host's support."""
    simd = bool(isa_flags()) if simd is None else simd
    step, coeffs, harmonics = step_functions(model, variant, n_sens)
    names = model.state_names
    nxb = len(names)
    # The statistics follow q (σ_q, eq. 25) and θ by name; a model without them gets none.
    iq = names.index("q") if "q" in names else -1
    ith = names.index("theta") if "theta" in names else -1
    tag = f"{model.name}{'_' + variant if variant else ''}_l{lanes}{'_s' + str(n_sens) if n_sens else ''}"
    emit = functools.partial(emit_function, lanes=str(lanes), simd=simd)
    functions = "\n".join(
        [
            emit(coeffs, "model_coeffs"),
            emit(harmonics, "model_harmonics"),
            emit(step, "model_step", uniform=frozenset({1, 2, 3, 4})),
        ]
    )
    values = {
        "name": f"rollersim_kernel_{tag}",
        "model": model.name,
        "variant_label": variant or "base",
        "lanes": str(lanes),
        "nx": str(step.size1_in(0)),
        "nxb": str(nxb),
        "nu": str(step.size1_in(1)),
        "np": str(step.size1_in(5)),
        "nc": str(step.size1_in(6)),
        "nh": str(step.size1_in(7) // 2),
        "chunk": str(CHUNK),
        "iq": str(iq),
        "ith": str(ith),
        "nsens": str(n_sens),
        "simd_decl": vector_math(lanes) if simd else "",
        "simd_pragma": "#pragma omp simd" if simd and lanes > 1 else "",
        "ks_rho": repr(KS_RHO),
        "exp": "rs_exp" if simd else "exp",
        "sin": "rs_sin" if simd else "sin",
        "cos": "rs_cos" if simd else "cos",
        "functions": functions,
        "coeffs_fn": "model_coeffs",
        "harmonics_fn": "model_harmonics",
        "step_fn": "model_step",
    }
    return KernelSource(
        name=values["name"],
        text=render_template("kernel.c.in", values),
        lanes=lanes,
        simd=simd,
        nx=step.size1_in(0),
        nx_base=nxb,
        n_params=step.size1_in(5),
        n_sens=n_sens,
        iq=iq,
        ith=ith,
    )


@dataclass
class KernelRun:
    """What a kernel run returns, per case (the padding lanes dropped).

    Attributes
    ----------
    sigma_q : ndarray, shape (B,)
        Population standard deviation of q over the record's n + 1 samples (m).
    mean_q : ndarray, shape (B,)
        Mean of q (m).
    max_abs_theta : ndarray, shape (B,)
        max |θ| (rad); NaN for a model without θ.
    rotations : ndarray, shape (B,)
        Passages of the roller over the top of its track (θ through an odd multiple of π).
    diverged : ndarray of bool, shape (B,)
        Whether the case's state became non-finite (its statistics are then NaN).
    traj : ndarray, shape (n + 1, nx, B), or None
        The states, when asked for.
    d_sigma_q, d_max_abs_theta : ndarray, shape (n_sens, B), or None
        Derivatives along the sensitivity directions.
    ks_theta, d_ks_theta : ndarray, shapes (B,) and (n_sens, B), or None
        The smooth upper bound `KS_RHO` gives of max|θ| (rad), and its derivatives.
    """

    sigma_q: np.ndarray
    mean_q: np.ndarray
    max_abs_theta: np.ndarray
    rotations: np.ndarray
    diverged: np.ndarray
    traj: np.ndarray | None = None
    d_sigma_q: np.ndarray | None = None
    d_max_abs_theta: np.ndarray | None = None
    ks_theta: np.ndarray | None = None
    d_ks_theta: np.ndarray | None = None


class Kernel:
    """A compiled kernel, called through ctypes (which releases the GIL: threads run blocks in parallel)."""

    def __init__(self, source: KernelSource, path: Path):
        self.source = source
        self._lib = ctypes.CDLL(str(path))
        self._fn = getattr(self._lib, source.name)
        self._fn.argtypes = [ctypes.c_long, ctypes.c_long, ctypes.c_void_p, ctypes.c_double, ctypes.c_double]
        self._fn.argtypes += [ctypes.c_void_p] * 5
        self._fn.restype = ctypes.c_int

    @property
    def lanes(self) -> int:
        """Lanes per block."""
        return self.source.lanes

    def call(
        self,
        k0: int,
        F: np.ndarray,
        t0: float,
        dt: float,
        P: np.ndarray,
        x: np.ndarray,
        stats: np.ndarray,
        bad: np.ndarray,
        traj: np.ndarray | None = None,
    ) -> int:
        """Raw call on one block: steps k0 … k0 + n − 1 with F of n + 1 rows (see kernel.c.in).

        All arrays are C-contiguous float64 (`bad` int64) in the kernel's layouts; `x`, `stats`, `bad`
        and `traj` are written in place. Returns the number of steps taken.
        """
        n = F.shape[0] - 1
        return self._fn(
            k0,
            n,
            F.ctypes.data,
            t0,
            dt,
            P.ctypes.data,
            x.ctypes.data,
            None if traj is None else traj.ctypes.data,
            stats.ctypes.data,
            bad.ctypes.data,
        )

    def initial_stats(self, x: np.ndarray) -> np.ndarray:
        """Statistics of the first sample (k = 0) for the states `x` (nx × lanes)."""
        src = self.source
        st = np.zeros((self.n_stats, src.lanes))
        iq, ith, nxb = src.iq, src.ith, src.nx_base
        if iq < 0:
            return st
        st[0] = x[iq]
        for j in range(src.n_sens):
            st[5 + 3 * j] = x[nxb * (j + 1) + iq]
        if src.has_theta:
            th = x[ith]
            st[2] = np.abs(th)
            st[4] = np.round(th / (2 * math.pi))
            if src.n_sens:
                ks = 5 + 3 * src.n_sens
                st[ks] = np.abs(th)  # the first sample: running max |θ|0, sum exp(0) = 1, weights dθ/dp_j
                st[ks + 1] = 1.0
                for j in range(src.n_sens):
                    st[ks + 2 + j] = np.sign(th) * x[nxb * (j + 1) + ith]
        return st

    @property
    def n_stats(self) -> int:
        """Rows of the statistics array (kernel.c.in's NSTAT)."""
        n = self.source.n_sens
        return 5 + 3 * n + (2 + n if n else 0)

    def run(
        self,
        F: np.ndarray,
        t0: float,
        dt: float,
        P: np.ndarray,
        x0: np.ndarray | None = None,
        *,
        traj: bool = False,
    ) -> KernelRun:
        """Run B cases over the record F (n + 1 samples of the nu inputs, shape (n + 1, nu) or (n + 1,)).

        Parameters
        ----------
        F : ndarray
            The shared load (N), sampled at t0 + k dt.
        t0, dt : float
            Start time and step (s).
        P : ndarray, shape (n_params, B)
            Parameters per case (manifest order; then the sensitivity directions).
        x0 : ndarray, shape (nx, B), optional
            Initial states (default: at rest).
        traj : bool
            Also return the trajectories.
        """
        src = self.source
        F = np.ascontiguousarray(np.asarray(F, dtype=float).reshape(F.shape[0], -1))
        P = np.asarray(P, dtype=float)
        n_cases = P.shape[1]
        L = src.lanes
        n_blocks = -(-n_cases // L)
        # Padding lanes repeat the last case: valid parameters, results dropped.
        cols = np.minimum(np.arange(n_blocks * L), n_cases - 1)
        Pp = P[:, cols]
        X0 = np.zeros((src.nx, n_cases)) if x0 is None else np.asarray(x0, dtype=float)
        Xp = X0[:, cols]
        n = F.shape[0] - 1
        out_stats = np.empty((self.n_stats, n_blocks * L))
        out_bad = np.empty(n_blocks * L, dtype=np.int64)
        out_traj = np.empty((n + 1, src.nx, n_blocks * L)) if traj else None
        for b in range(n_blocks):
            sl = slice(b * L, (b + 1) * L)
            Pb = np.ascontiguousarray(Pp[:, sl])
            xb = np.ascontiguousarray(Xp[:, sl])
            st = self.initial_stats(xb)
            bad = np.full(L, -1, dtype=np.int64)
            tb = np.empty((n + 1, src.nx, L)) if traj else None
            self.call(0, F, t0, dt, Pb, xb, st, bad, tb)
            out_stats[:, sl], out_bad[sl] = st, bad
            if traj:
                out_traj[:, :, sl] = tb
        return self._result(out_stats[:, :n_cases], out_bad[:n_cases], n + 1, out_traj)

    def _result(self, st: np.ndarray, bad: np.ndarray, n_samples: int, traj: np.ndarray | None) -> KernelRun:
        src = self.source
        diverged = bad >= 0
        nan = np.where(diverged, np.nan, 1.0)
        sigma = np.sqrt(st[1] / n_samples) * nan
        d_sigma = d_max = ks = d_ks = None
        n = src.n_sens
        if n:
            co = st[6 : 5 + 3 * n : 3]
            with np.errstate(invalid="ignore", divide="ignore"):
                d_sigma = co / (n_samples * sigma)  # d sqrt(v) = dv / (2 sqrt v), dv = 2 cov(q, dq)
            d_max = st[7 : 5 + 3 * n : 3] * nan
            k = 5 + 3 * n
            ks = (st[k] + np.log(st[k + 1]) / KS_RHO) * nan
            d_ks = st[k + 2 : k + 2 + n] / st[k + 1] * nan
        return KernelRun(
            sigma_q=sigma,
            mean_q=st[0] * nan,
            max_abs_theta=(st[2] if src.has_theta else np.full(st.shape[1], np.nan)) * nan,
            rotations=st[3] * nan,
            diverged=diverged,
            traj=None if traj is None else traj[:, :, : st.shape[1]],
            d_sigma_q=d_sigma,
            d_max_abs_theta=d_max,
            ks_theta=ks,
            d_ks_theta=d_ks,
        )


def compiled(model: Model, variant: str, lanes: int = LANES, n_sens: int = 0) -> Kernel | None:
    """The compiled kernel of a model; None (after artefacts' one warning) when no compiler works.

    The source is generated once per process; the compiler and the cache are consulted at every call
    (a hash and a file check), so that a changed ``$CC`` or cache is seen as by `rollersim.kernel.run`.
    """
    src = _source(model, variant, lanes, n_sens)
    flags = BASE_FLAGS + (SIMD_FLAGS + isa_flags() if src.simd else ())
    libs = ("-lmvec", "-lm") if src.simd else ("-lm",)
    path = artefacts.compile_source(src.name, src.text, flags, libs, what=f"{model.name} model")
    if path is None:
        return None
    try:
        return _loaded(src, path)
    except (OSError, AttributeError) as exc:  # the loader rejects the library: fall back, warning once
        artefacts.warn_fallback(f"the compiled kernel {path} cannot be loaded ({exc})")
        return None


@functools.cache
def _source(model: Model, variant: str, lanes: int, n_sens: int) -> KernelSource:
    return kernel_source(model, variant, lanes, n_sens)


@functools.cache
def _loaded(src: KernelSource, path: Path) -> Kernel:
    return Kernel(src, path)
