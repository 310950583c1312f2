"""Aeroelastic linearisation of the coupled turbine: frequencies, damping ratios and participation of every mode.

`linearize` (``rollersim.turbine.linearize``) linearises the **compiled discrete step** of the coupled run
(`rollersim.turbine.step._step_function`: controller, pitch actuator, induction update and the RK4 step of
structure + BEM), z_{k+1} = F(z_k), so that whatever the step holds (aerodynamic states, controller, pitch) is
in the linear model without edits here (a reconstruction choice, README 'Modelling decisions'):

1. **Operating point.** The run starts at its trimmed static state (`rollersim.turbine.initial.initial_state`)
   and is settled in steady wind for `T_SETTLE_LIN` seconds towards its periodic state; then one revolution is
   simulated and `n_azimuth` of its steps, equally spaced in time, are the linearisation points z_k.
2. **Jacobians.** Φ_k = ∂F/∂z at z_k, by CasADi's algorithmic differentiation of the step's graph (exact to
   rounding; `tests/turbine/test_aeroelastic.py` checks them against finite differences of the step).
3. **Multi-blade coordinates** (Bir 2008, "Multi-blade coordinate transformation and its application to wind
   turbine analysis", AIAA 2008-1300; the MBC3 of OpenFAST, ``mbc3.py`` Eqs. 9-16, 29): every per-blade triple
   of z becomes collective, cosine and sine, u_j = u_0 + u_c cos ψ_j + u_s sin ψ_j, ψ_j blade j's azimuth from
   the model. Second-order pairs (a DOF q and its rate q̇) take MBC3's velocity row, q̇ = T q̇_m + Ω T′ q_m; the
   first-order per-blade states (the induction angles φ0 per station, the blade pitch, and any other per-blade
   block of `blade_blocks`) take u = T u_m. For the discrete map the transform is applied at both ends of the
   step: Φ_m,k = T(z_{k+1})⁻¹ Φ_k T(z_k), the discrete form of MBC3's A_m = T⁻¹(A T − Ṫ).
4. **Azimuth average and continuous time.** Φ̄ = mean_k Φ_m,k (MBC3 averages A_m the same way). Its
   eigenvalues μ are the multipliers of one step; λ = log(μ)/dt are the continuous-time eigenvalues of the
   discrete model (exact for it: the step is what the time simulation runs). Against the continuous equations
   the step's RK4 makes log(R(λ dt))/dt = λ (1 − (λ dt)⁴/120 + …): at the edgewise modes' 1.1-1.3 Hz and
   dt = 0.01 s, (ω dt)⁴/120 = 4e-7 in frequency and (ω dt)⁵/120 = 3e-8 in damping ratio, far below the
   figures reported (`rk4_error`). The controller and the pitch actuator are discrete by definition (DISCON
   updates once a step); the induction update lags the motion by one step, as in the time simulation.
   Multipliers with |arg μ| > π/2 (frequency above a quarter of the sampling rate, 25 Hz at dt = 0.01 s,
   beyond RK4's accurate range |λ| dt ≤ 0.43 for every resolved mode) are the Newton update's near-zero or
   negative multipliers of the induction states, not modes, and are left out, as are the real (non-oscillatory)
   eigenvalues and the rigid rotation (MBC3's ``eiganalysis`` keeps the eigenvalues with Im λ > 0).

Results per mode (`AeroelasticMode`): natural frequency |λ|/2π, damped frequency Im λ/2π (Hz), damping ratio
−Re λ/|λ|, and the **participation** of each coordinate group: OpenFAST's MBC3 convention, the magnitudes
|v_i| of the eigenvector's displacement states in MBC coordinates (``eiganalysis``: ``MagnitudeModes``), with
blade and tower translations scaled by 1/blade length and 1/tower height (OpenFAST's ``getScaleFactors``), here
normalised to sum 1 over the structural DOFs; the label is the group with the largest share, with OpenFAST's
names for the whirls: a cosine/sine pair is *backward* (regressive) when the sine component leads the cosine by
90° (Im(v_s/v_c) > 0: the pattern turns against the rotor, q_j ∝ cos(ψ_j + ωt)) and *forward* (progressive)
otherwise. Seen from a blade (the rotating frame) a whirl at fixed-frame ω has the frequency ω + Ω (backward)
or ω − Ω (forward), the same decay rate −Re λ, so its rotating-frame damping ratio is
ζ_rot = −Re λ / |Re λ + i ω_rot| (`AeroelasticMode.rotating_hz`, `rotating_damping_ratio`).

**Rollers** (turbine16). The roller's Coulomb friction μ N sign(θ̇) has no slope off θ̇ = 0 and an infinite one
at it; the step's derivative of sign() is zero, so by default the roller is linearised as sliding: a
frictionless tuned pendulum on its track about the periodic state (its friction dissipates only through its
amplitude). `friction_rate` Θ̇_a (rad/s) instead uses the smooth friction tanh(θ̇/ε) with ε = π Θ̇_a/4, whose
slope at θ̇ = 0, μN/ε = 4μN/(π Θ̇_a), is the describing-function equivalent viscous damping of Coulomb friction
at the velocity amplitude Θ̇_a (Den Hartog's equivalent damping); along the periodic state the slope is taken
where the roller's rate actually is.

**Parked** (`parked=True`): blades at 90° pitch, generator torque zero and the rotor free (idling), linearised at
its static state with blade 1 up (Ω = 0: the transform is constant, one azimuth).
"""

from __future__ import annotations

import cmath
import dataclasses
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from rollersim.blade.params import LinearTMD
from rollersim.core.validation import InputError, check_range
from rollersim.kernel.rk4 import DivergedError
from rollersim.turbine.bem import BEM
from rollersim.turbine.coupled import Coupled, build, generator_rate_coefficient
from rollersim.turbine.initial import initial_state
from rollersim.turbine.run import DT_DEFAULT, T_SETTLE, _compiled, check_wind_speed
from rollersim.turbine.step import CHUNK, _step_function

#: Linearisation points per revolution (MBC3 users take 8-36). At 15 m/s the edgewise whirls' damping ratios
#: change by 1e-5 relative between 8 and 36 points, by 3e-4 between 2 and 36 (the gravity and controller terms
#: are smooth in ψ).
N_AZIMUTH = 12
#: Settling time before the linearisation revolution (s): `rollersim.turbine.run.T_SETTLE`'s start-up.
T_SETTLE_LIN = T_SETTLE
#: Air density that stands for "aerodynamics off" (kg/m³): the aerodynamic forces scale with it, so at 1e-9 of
#: sea level's 1.225 they change a damping ratio by ~1e-11 (`AeroBlade` refuses 0).
NO_AIR = 1e-9
#: Multipliers beyond this argument (rad) are not modes (module docstring): a quarter of the sampling rate.
_ARG_MAX = math.pi / 2
#: Eigenvalues below this modulus (rad/s) are the rigid rotation; beyond this damping ratio not modes (MBC3's
#: ``IdentifyModes`` skips ζ > 0.98).
_RIGID, _OVERDAMPED = 1e-3, 0.98
#: Share of the rollers beyond which they name a mode (-): the tuned pairs of the NREL 5 MW hold 75-84 %, the
#: roller-only modes (the collective, away from the edge collective at 1.69 Hz) over 95 %.
_ROLLER_ONLY = 0.9
#: Parked pitch (rad), 90° (feathered).
PARKED_PITCH = math.pi / 2

#: Coordinate groups of the participation, in MBC names (blade triples become _0, _c, _s).
GROUPS = {
    "tower fore-aft": ("q7", "q10"),
    "tower side-side": ("q8", "q9"),
    "tower torsion": ("q11",),
    "rotor azimuth": ("q12",),
    "drivetrain": ("twist",),
    "flap collective": ("qf_0",),
    "flap whirl": ("qf_c", "qf_s"),
    "edge collective": ("qe_0",),
    "edge whirl": ("qe_c", "qe_s"),
    "roller collective": ("theta_0",),
    "roller whirl": ("theta_c", "theta_s"),
    "tmd collective": ("z_0",),
    "tmd whirl": ("z_c", "z_s"),
}
_WHIRL_PAIRS = {"flap whirl": ("qf_c", "qf_s"), "edge whirl": ("qe_c", "qe_s"), "roller whirl": ("theta_c", "theta_s")}
_WHIRL_PAIRS["tmd whirl"] = ("z_c", "z_s")


# ------------------------------------------------------------------------------------------------ results
@dataclass(frozen=True)
class AeroelasticMode:
    """One mode of the azimuth-averaged MBC system (module docstring).

    Attributes
    ----------
    label : str
        Dominant coordinate group, whirls as ``"edge backward whirl"`` / ``"edge forward whirl"``.
    natural_hz : float
        |λ|/2π (Hz).
    damped_hz : float
        Im λ/2π (Hz), fixed frame.
    damping_ratio : float
        −Re λ/|λ| (-).
    participation : dict
        Share of each `GROUPS` group (-), summing to 1 (OpenFAST's MBC3 magnitudes, scaled).
    rotating_hz : float
        Frequency seen from a blade (Hz): damped_hz ± Ω/2π for a backward/forward whirl, damped_hz otherwise.
    rotating_damping_ratio : float
        −Re λ / |Re λ + i 2π rotating_hz| (-).
    """

    label: str
    natural_hz: float
    damped_hz: float
    damping_ratio: float
    participation: dict
    rotating_hz: float
    rotating_damping_ratio: float


@dataclass(frozen=True)
class AeroelasticLinearization:
    """The linearised coupled turbine at one operating point (`linearize`).

    Attributes
    ----------
    wind_speed : float
        V0 (m/s).
    rotor_speed : float
        Mean rotor speed over the linearisation revolution (rad/s).
    pitch : float
        Mean blade pitch (rad).
    damper : bool
        Rollers in the blades (turbine16).
    parked : bool
        Parked at 90° pitch, idling.
    dt : float
        Time step of the linearised step (s).
    n_azimuth : int
        Linearisation points averaged.
    modes : tuple of AeroelasticMode
        Sorted by damped frequency.
    state_names : tuple of str
        MBC names of the states of `matrix`.
    matrix : numpy.ndarray
        The azimuth-averaged MBC step matrix Φ̄ (nz × nz).
    """

    wind_speed: float
    rotor_speed: float
    pitch: float
    damper: bool
    parked: bool
    dt: float
    n_azimuth: int
    modes: tuple
    state_names: tuple
    matrix: np.ndarray

    def __post_init__(self) -> None:
        check_range("linearization.rotor_speed", self.rotor_speed, 0, unit="rad/s")
        check_range("linearization.dt", self.dt, 0, lo_open=True, unit="s")
        if self.matrix.shape != (len(self.state_names),) * 2 or not np.all(np.isfinite(self.matrix)):
            raise InputError(f"linearization.matrix: shape {self.matrix.shape} or non-finite entries")

    def mode(self, label: str) -> AeroelasticMode:
        """The first mode (lowest frequency) whose label starts with `label`."""
        for m in self.modes:
            if m.label.startswith(label):
                return m
        raise InputError(f"mode = {label!r} not found; labels: {', '.join(m.label for m in self.modes)}")

    def rows(self, max_hz: float = 3.0) -> list[dict]:
        """The modes up to `max_hz` as rows (frequencies in Hz, damping ratios in -)."""
        out = []
        for m in self.modes:
            if m.damped_hz > max_hz:
                continue
            top = sorted(m.participation.items(), key=lambda kv: -kv[1])[:3]
            out.append(
                {
                    "mode": m.label,
                    "natural_hz": m.natural_hz,
                    "damped_hz": m.damped_hz,
                    "damping_ratio": m.damping_ratio,
                    "rotating_hz": m.rotating_hz,
                    "rotating_damping_ratio": m.rotating_damping_ratio,
                    "participation": "; ".join(f"{g} {100 * s:.0f} %" for g, s in top if s >= 0.01),
                }
            )
        return out

    def table(self, max_hz: float = 3.0) -> str:
        """A Markdown table of the modes up to `max_hz`."""
        head = (
            f"V0 = {self.wind_speed:g} m/s{', parked' if self.parked else ''}, "
            f"rotor {self.rotor_speed * 30 / math.pi:.3g} rpm, pitch {math.degrees(self.pitch):.3g}°, "
            f"{'rollers' if self.damper else 'no rollers'}, "
            f"{self.n_azimuth} azimuths, dt = {self.dt:g} s"
        )
        lines = [head, "", "| mode | f_n (Hz) | f_d (Hz) | ζ (%) | f_rot (Hz) | ζ_rot (%) | participation |"]
        lines.append("|---|---|---|---|---|---|---|")
        lines += [
            f"| {r['mode']} | {r['natural_hz']:.4f} | {r['damped_hz']:.4f} | {100 * r['damping_ratio']:.3f} | "
            f"{r['rotating_hz']:.4f} | {100 * r['rotating_damping_ratio']:.3f} | {r['participation']} |"
            for r in self.rows(max_hz)
        ]
        return "\n".join(lines)


# -------------------------------------------------------------------------------------------- state layout
def blade_blocks(c: Coupled) -> list[tuple[str, int, int]]:
    """The per-blade first-order blocks of z beyond the structure: (name, start, length per blade), blade-major.

    The induction angles φ0 (one per BEM station and blade) and the blade pitch (one per blade), from
    `Coupled.split`, and the aerodynamic states of `Coupled.split_aero` (each blade-major): DBEMT's filtered
    and induced velocities (axial, then tangential) and the dynamic-stall separation f_s, and the flap and edge
    loads of the two previous steps (`Coupled.split_loads`). A new per-blade state of the step is listed here
    so that the MBC transforms it too.
    """
    idx = np.arange(c.nz)
    _, phi, _, pitch = c.split(idx)
    blocks = [("phi0", int(phi[0]), phi.size // 3), ("pitch", int(pitch[0]), 1)]
    y, v, fs = c.split_aero(idx)
    for name, part in (("dbemt_y", y), ("dbemt_v", v)):
        if part.size:  # axial then tangential, m each
            half = part.size // 2
            blocks += [(f"{name}_axial", int(part[0]), half // 3), (f"{name}_tangential", int(part[half]), half // 3)]
    if fs.size:
        blocks.append(("fs", int(fs[0]), fs.size // 3))
    # The load history (`Coupled.split_loads`, in DOF order): the generalised loads on each blade's modes.
    coords = list(c.model.state_names[: c.nq])
    for lag, part in enumerate(c.split_loads(idx), start=1):
        for stem in ("qf", "qe"):
            blocks.append((f"Q{lag}_{stem}", int(part[c.loaded.index(coords.index(f"{stem}1"))]), 1))
    return blocks


def state_layout(c: Coupled) -> tuple[list[str], list[tuple[int, int, int]], list[tuple[int, int]]]:
    """Names of z's entries, its per-blade triples (indices of blades 1, 2, 3) and its (q, q̇) triple pairs.

    Returns
    -------
    names : list of str
        The model's state names, then ``<block>[<blade>,<k>]`` for `blade_blocks` and ``z<i>`` for the rest.
    triples : list of tuple
        Index triples of every per-blade quantity (structure: names ending in 1, 2, 3 of one stem).
    pairs : list of tuple
        (k, l): triple k is a DOF whose rate is triple l (MBC3's second-order states).
    """
    names = [f"z{i}" for i in range(c.nz)]
    names[: c.nx] = c.model.state_names
    triples, pairs = [], []
    coords = list(c.model.state_names[: c.nq])
    for stem in ("qf", "qe", "theta", "z"):
        if f"{stem}1" in coords:
            q = tuple(coords.index(f"{stem}{j}") for j in (1, 2, 3))
            triples += [q, tuple(c.nq + i for i in q)]
            pairs.append((len(triples) - 2, len(triples) - 1))
    for block, start, n in blade_blocks(c):
        for k in range(n):
            tri = tuple(start + j * n + k for j in range(3))
            triples.append(tri)
            for j, i in enumerate(tri):
                names[i] = f"{block}[{j + 1},{k}]"
    return names, triples, pairs


def mbc_names(names: list[str], triples) -> list[str]:
    """MBC names: each triple's entries become <stem>_0, _c, _s (stem: the name without the blade index)."""
    out = list(names)
    for tri in triples:
        for i, suffix in zip(tri, ("_0", "_c", "_s"), strict=True):
            n = names[tri[0]]
            stem = n.replace("1_dot", "_dot").removesuffix("1") if "[" not in n else n.replace("[1,", "[")
            out[i] = stem.replace("_dot", suffix + "_dot") if stem.endswith("_dot") else stem + suffix
    return out


def mbc_matrix(nz: int, triples, pairs, psi: np.ndarray, omega: float) -> np.ndarray:
    """T (nz × nz) with z = T z_m at blade azimuths `psi` (3,) and rotor speed `omega` (module docstring, 3)."""
    T = np.eye(nz)
    t = np.column_stack([np.ones(3), np.cos(psi), np.sin(psi)])  # MBC3 Eq. 9, t̃
    t2 = np.column_stack([np.zeros(3), -np.sin(psi), np.cos(psi)])  # MBC3 Eq. 16a, dt̃/dψ
    for tri in triples:
        T[np.ix_(tri, tri)] = t
    for k, k_rate in pairs:  # q̇ = t̃ q̇_m + Ω dt̃/dψ q_m (MBC3 Eq. 29, its L2 row)
        T[np.ix_(triples[k_rate], triples[k])] = omega * t2
    return T


# ------------------------------------------------------------------------------------------- linearisation
_FUNCTIONS: dict = {}


def _step_and_jacobian(c: Coupled) -> tuple[ca.Function, ca.Function, ca.Function]:
    """The step F(z, d, t, dt, p, c), its Jacobian ∂F/∂z, and ``rotor(x, p) -> (ψ_1..3, Ω)``.

    Built once per structure of the step (the key of `rollersim.turbine.run._compiled`: everything that varies
    between operating points is an input).
    """
    grid = getattr(c.wind, "grid", None)
    key = (c.model, c.variant, type(c.wind), grid, c.bem.blade, c.bem.options, c.controller, c.damper is None)
    if key not in _FUNCTIONS:
        _FUNCTIONS[key] = _build_functions(c)
    return _FUNCTIONS[key]


def _build_functions(c: Coupled) -> tuple[ca.Function, ca.Function, ca.Function]:
    f = _step_function(c)
    z = ca.MX.sym("z", c.nz)
    args = [ca.MX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(1, f.n_in())]
    zn = f(z, *args)
    jac = ca.Function("turbine_step_jacobian", [z, *args], [ca.jacobian(zn, z)])
    x, p = ca.MX.sym("x", c.nx), ca.MX.sym("p", len(c.p))
    psi, om, *_ = c.model.function("rotor")(x, 0.0, c.unpack(p)[0])
    rotor = ca.Function("turbine_azimuth", [x, p], [psi, om])
    return f, jac, rotor


def _coef(c: Coupled) -> np.ndarray:
    return np.asarray(c.model.function("coeffs", c.variant)(c.unpack(c.p)[0])).ravel()


def simulate_states(
    c: Coupled, z0: np.ndarray, n: int, dt: float, t0: float = 0.0, backend: str = "compiled"
) -> np.ndarray:
    """States z_0 … z_n (n+1 × nz) of `n` steps in steady wind: the run's loop, compiled or in CasADi's VM.

    The compiled loop is the run's (`rollersim.turbine.run`, shared with it); the VM saves its compile (about
    15 s) for a short run of a structure no run has compiled.
    """
    chunk = _compiled(c, "chunk", backend)
    out = [np.asarray(z0, dtype=float)[None, :]]
    z = out[0][0]
    for k0 in range(0, n, CHUNK):
        T = t0 + dt * (k0 + np.arange(CHUNK))
        D = np.ascontiguousarray(c.wind.data(T).T)
        if chunk.cfn is not None:
            Z = np.empty((CHUNK, c.nz))
            chunk.cfn([z, D, T, np.array([dt]), np.ascontiguousarray(c.p)], [Z])
        else:
            Z = np.asarray(chunk.fn(z, D.T, T[None, :], dt, c.p)).T
        out.append(Z[: min(CHUNK, n - k0)])
        z = out[-1][-1]
    Z = np.vstack(out)
    bad = ~np.all(np.isfinite(Z), axis=1)
    if bad.any():
        raise DivergedError(t0 + dt * int(np.argmax(bad)), "the settling run before the linearisation diverged")
    return Z


def linearize_coupled(
    c: Coupled,
    states: np.ndarray,
    *,
    dt: float = DT_DEFAULT,
    structure_only: bool = False,
    parked: bool = False,
) -> AeroelasticLinearization:
    """Discrete MBC linearisation of the step of `c` at the consecutive states `states` (n × nz, module docstring).

    Parameters
    ----------
    c : Coupled
        The run.
    states : numpy.ndarray
        Linearisation points z_k (each row a state; the step is linearised at every row).
    dt : float
        Time step (s).
    structure_only : bool
        Keep only the structure's block of Φ (controller, pitch and induction held): the structural modes.
    parked : bool
        Recorded in the result.
    """
    f, jac, rotor = _step_and_jacobian(c)
    names, triples, pairs = state_layout(c)
    # Steady wind: the step does not depend on t (the generated equations are autonomous in it).
    d = c.wind.data(np.array([0.0]))[:, 0]
    coef = _coef(c)
    keep = np.arange(c.nx) if structure_only else np.arange(c.nz)
    if structure_only:
        triples = [tri for tri in triples if max(tri) < c.nx]
    n = keep.size
    acc = np.zeros((n, n))
    speeds = []
    for z in np.atleast_2d(states):
        zn = np.asarray(f(z, d, 0.0, dt, c.p, coef)).ravel()
        Phi = np.asarray(jac(z, d, 0.0, dt, c.p, coef))[np.ix_(keep, keep)]
        ends = []
        for zz in (z, zn):
            psi, om = (np.asarray(v).ravel() for v in rotor(zz[: c.nx], c.p))
            ends.append(mbc_matrix(n, triples, pairs, psi, float(om[0])))
            speeds.append(float(om[0]))
        acc += np.linalg.solve(ends[1], Phi @ ends[0])
    Phi_avg = acc / len(np.atleast_2d(states))
    mnames = mbc_names(names, triples)[:n]
    modes = _modes(Phi_avg, dt, mnames, c, float(np.mean(speeds)))
    pitch = np.atleast_2d(states)[:, c.split(np.arange(c.nz))[3]]
    return AeroelasticLinearization(
        wind_speed=c.op.wind_speed,
        rotor_speed=max(float(np.mean(speeds)), 0.0),
        pitch=float(np.mean(pitch)),
        damper=c.damper is not None,
        parked=parked,
        dt=dt,
        n_azimuth=len(np.atleast_2d(states)),
        modes=tuple(modes),
        state_names=tuple(mnames),
        matrix=Phi_avg,
    )


def is_backward(v_c: complex, v_s: complex) -> bool:
    """Whether the cosine and sine components (v_c, v_s) of a mode e^(iωt), ω > 0, whirl backward.

    q_j = Re[(v_c cos ψ_j + v_s sin ψ_j) e^(iωt)]: v_s = i v_c gives q_j ∝ cos(ψ_j + ωt), a pattern turning
    against the rotor (backward, regressive); v_s = −i v_c gives cos(ψ_j − ωt), forward (progressive).
    """
    return (v_s * np.conj(v_c)).imag > 0


def _scales(c: Coupled, names: list[str]) -> np.ndarray:
    """OpenFAST's ``getScaleFactors``: 1/blade length for blade translations, 1/tower height for the tower's."""
    blade = c.bem.blade.tip_radius - c.bem.blade.hub_radius
    tower = float(c.p[c.pidx("h_top")])
    out = np.ones(len(names))
    for i, n in enumerate(names):
        if n.startswith(("qf", "qe", "z_")):  # z_: the TMDs' travel (m), a blade translation
            out[i] = 1 / blade
        elif n.startswith("theta"):  # the roller's travel along its track, Re θ (m), as a blade translation
            out[i] = float(c.p[c.pidx("Re")]) / blade
        elif n in ("q7", "q8"):
            out[i] = 1 / tower
    return out


def _modes(Phi: np.ndarray, dt: float, names: list[str], c: Coupled, omega: float) -> list[AeroelasticMode]:
    mu, vec = np.linalg.eig(Phi)
    nq = c.nq
    # The drivetrain as OpenFAST's DOFs: the rotor azimuth q12 and the twist q12 − φ_gen/N (φ_gen = α q12 + q13,
    # `generator_rate_coefficient`) in place of the generator angle q13, which is N times the rotor's.
    i12, i13 = names.index("q12"), names.index("q13")
    gear = float(c.p[c.pidx("N_gear")])
    alpha = generator_rate_coefficient(c.model) * gear
    dofs = list(names[:nq])
    dofs[i13] = "twist"
    twist = np.eye(nq)
    twist[i13, i12], twist[i13, i13] = 1 - alpha / gear, -1 / gear
    scale = _scales(c, dofs)
    out = []
    for k in range(mu.size):
        if mu[k] == 0 or abs(cmath.phase(mu[k])) > _ARG_MAX:
            continue
        lam = cmath.log(mu[k]) / dt
        if lam.imag <= 0 or abs(lam) < _RIGID or -lam.real / abs(lam) > _OVERDAMPED:
            continue
        v = vec[:nq, k]
        mag = np.abs(twist @ v) * scale
        if mag.sum() == 0:
            continue
        mag = mag / mag.sum()
        share = {g: float(sum(mag[dofs.index(n)] for n in ns if n in dofs)) for g, ns in GROUPS.items()}
        share = {g: s for g, s in share.items() if any(n in dofs for n in GROUPS[g])}
        # The rigid rotation (ElastoDyn's generator DOF, "not shown" in OpenFAST's mode identification) names a
        # mode only when it holds most of it (the speed loop); otherwise the elastic groups do. The rollers never
        # name a mode unless they hold more than `_ROLLER_ONLY` of it (the blade barely moves): a tuned roller
        # splits the blade mode it is tuned to into a pair, both named after that mode.
        elastic = {g: s for g, s in share.items() if g != "rotor azimuth" and not g.startswith(("roller", "tmd"))}
        rollers = {g: s for g, s in share.items() if g.startswith(("roller", "tmd"))}  # the TMDs alike
        label = "rotor azimuth" if share["rotor azimuth"] >= 0.5 else max(elastic, key=elastic.get)
        if sum(rollers.values()) > _ROLLER_ONLY:
            label = max(rollers, key=rollers.get)
        f_hz = lam.imag / (2 * math.pi)
        f_rot = f_hz
        if label in _WHIRL_PAIRS and omega < _RIGID:  # parked: no whirl, two asymmetric modes
            label = label.replace("whirl", "asymmetric")
        elif label in _WHIRL_PAIRS:
            ic, is_ = (names.index(n) for n in _WHIRL_PAIRS[label])
            backward = is_backward(v[ic], v[is_])
            label = label.replace("whirl", "backward whirl" if backward else "forward whirl")
            f_rot = f_hz + (omega if backward else -omega) / (2 * math.pi)
        w_rot = 2 * math.pi * abs(f_rot)
        out.append(
            AeroelasticMode(
                label=label,
                natural_hz=abs(lam) / (2 * math.pi),
                damped_hz=f_hz,
                damping_ratio=-lam.real / abs(lam),
                participation=share,
                rotating_hz=abs(f_rot),
                rotating_damping_ratio=-lam.real / math.hypot(lam.real, w_rot),
            )
        )
    out.sort(key=lambda m: m.damped_hz)
    seen: dict[str, int] = {}
    for i, m in enumerate(out):
        seen[m.label] = seen.get(m.label, 0) + 1
        if seen[m.label] > 1:
            out[i] = dataclasses.replace(m, label=f"{m.label} {seen[m.label]}")
    return out


def rk4_error(freq_hz: float, dt: float = DT_DEFAULT) -> tuple[float, float]:
    """RK4's relative frequency error and damping-ratio error at an undamped `freq_hz` (module docstring, 4).

    log(R(iω dt))/dt against iω, R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 the RK4 amplification.
    """
    z = 2j * math.pi * freq_hz * dt
    lam = cmath.log(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) / dt
    w = 2 * math.pi * freq_hz
    return lam.imag / w - 1, -lam.real / abs(lam)


def parked_coupled(V0: float, *, damper=None, x0: float = 45.0, friction: str = "sign", eps=None) -> Coupled:
    """The run `build(V0)` parked: blades held at 90° pitch, generator torque zero, rotor free (idling).

    The controller's pitch range becomes [90° − 1e-6 rad, 90°] (DISCON clamps the command to it) and region 3's
    torque is never selected (VS_Rgn3MP above the range), so the torque law gives zero below cut-in speed; the
    operating point is the idle rotor (Ω = 0) at 90° pitch, the blade modes computed at rest, without tangential
    induction.
    """
    from rollersim.turbine.coupled import OperatingPoint, _stations  # noqa: PLC0415
    from rollersim.turbine.structure import model_parameters, roller_parameters  # noqa: PLC0415

    c = build(V0, damper=damper, x0=x0, friction=friction, eps=eps)
    ctrl = dataclasses.replace(c.controller, pitch_min=PARKED_PITCH - 1e-6, region3_min_pitch=2 * math.pi)
    op = OperatingPoint(V0, 0.0, PARKED_PITCH, 0.0, "parked", 0.0, 0.0, 0.0)
    values = model_parameters(c.turbine, 0.0)
    if damper is not None:
        values |= roller_parameters(c.turbine, damper, x0, 0.0)
        values["eps"] = float(c.p[c.pidx("eps")])
    stations = _stations(c.turbine, c.bem, 0.0)
    s_tilde = np.vstack([np.ones(stations.shape[1]), stations[1:]])
    p = np.concatenate([[values[n] for n in c.model.param_names], s_tilde.ravel(order="F"), [0.0]])
    # Tangential induction off (AeroDyn's TanInd = False): a' ∝ 1/(local speed ratio) is singular at rest (the
    # in-loop BEM gives a' up to 100 at Ω = 0, a 100-fold tangential inflow response to the rotor speed).
    bem = BEM(c.bem.blade, dataclasses.replace(c.bem.options, tangential_induction=False))
    return dataclasses.replace(c, controller=ctrl, op=op, p=p, stations=stations, bem=bem)


def _check(V0, n_azimuth, dt, t_settle, friction_rate, backend) -> None:
    check_wind_speed("V0", V0)
    if not isinstance(n_azimuth, int | np.integer) or n_azimuth < 1:
        raise InputError(f"n_azimuth = {n_azimuth!r}; allowed: an integer ≥ 1")
    check_range("dt", dt, 0, lo_open=True, unit="s")
    check_range("t_settle", t_settle, 0, unit="s")
    if friction_rate is not None:
        check_range("friction_rate", friction_rate, 0, lo_open=True, unit="rad/s")
    if backend not in ("compiled", "vm"):
        raise InputError(f"backend = {backend!r}; allowed: 'compiled', 'vm'")


def operating_states(
    c: Coupled, *, n_azimuth: int, dt: float, t_settle: float, parked: bool, backend: str = "compiled"
) -> np.ndarray:
    """The linearisation points: settled, then `n_azimuth` steps over one revolution (parked: the static state)."""
    z0 = initial_state(c, dt)
    if parked:
        return z0[None, :]
    n_settle = round(t_settle / dt)
    z = simulate_states(c, z0, n_settle, dt, backend=backend)[-1]
    n_rev = max(round(2 * math.pi / (c.op.rotor_speed * dt)), n_azimuth)
    Z = simulate_states(c, z, n_rev, dt, t0=n_settle * dt, backend=backend)
    return Z[np.round(np.arange(n_azimuth) * n_rev / n_azimuth).astype(int)]


def linearize(
    V0: float = 15.0,
    *,
    damper=None,
    x0: float = 45.0,
    parked: bool = False,
    n_azimuth: int = N_AZIMUTH,
    dt: float = DT_DEFAULT,
    t_settle: float = T_SETTLE_LIN,
    friction_rate: float | None = None,
    backend: str = "compiled",
) -> AeroelasticLinearization:
    """The aeroelastic linearisation of the coupled turbine at steady wind `V0` (module docstring).

    Parameters
    ----------
    V0 : float
        Wind speed (m/s), cut-in to cut-out.
    damper : rollersim.RollerDamper or rollersim.LinearTMD, optional
        A roller in each blade at `x0` (m from the rotor apex): turbine16; a linear TMD: turbine16_tmd.
    parked : bool
        Blades at 90° pitch, generator torque zero, rotor idling; linearised at its static state.
    n_azimuth : int
        Linearisation points over one revolution (1 when parked).
    dt : float
        Time step of the step map (s).
    t_settle : float
        Settling time before the revolution (s).
    friction_rate : float, optional
        Roller velocity amplitude (rad/s) of the describing-function friction damping (module docstring);
        default the sliding roller (no linear friction).
    backend : {"compiled", "vm"}
        The settling run's loop: the run's compiled one (shared with `rollersim.turbine`) or CasADi's VM.

    Returns
    -------
    AeroelasticLinearization

    Raises
    ------
    InputError
        V0 outside cut-in/cut-out, n_azimuth < 1, dt ≤ 0, t_settle < 0, friction_rate ≤ 0.
    """
    _check(V0, n_azimuth, dt, t_settle, friction_rate, backend)
    if friction_rate is not None and damper is None:
        raise InputError("friction_rate is the rollers' friction: it needs a damper")
    if friction_rate is not None and isinstance(damper, LinearTMD):
        raise InputError("friction_rate is the rollers' friction: a LinearTMD has none (its dashpot is linear)")
    opts = {"damper": damper, "x0": x0}
    if friction_rate is not None:
        opts |= {"friction": "smooth", "eps": math.pi * friction_rate / 4}  # ε = π Θ̇_a/4 (module docstring)
    c = parked_coupled(V0, **opts) if parked else build(V0, **opts)
    Z = operating_states(c, n_azimuth=n_azimuth, dt=dt, t_settle=t_settle, parked=parked, backend=backend)
    return linearize_coupled(c, Z, dt=dt, parked=parked)


# ---------------------------------------------------------------------------------------------- free decays
@dataclass(frozen=True)
class FreeDecay:
    """A single-blade edgewise free decay of the coupled turbine (`free_decay`).

    Attributes
    ----------
    wind_speed : float
        V0 (m/s).
    parked : bool
        Parked at 90° pitch, idling.
    t : numpy.ndarray
        Time from the release (s).
    response : numpy.ndarray
        Blade 1's edgewise tip deflection q_e,1 of the released run minus that of the undisturbed one (m).
    freq_hz : float
        Fitted damped frequency (Hz), the rotating frame's.
    damping_ratio : float
        Fitted damping ratio (-).
    amplitude : float
        Initial deflection (m).
    """

    wind_speed: float
    parked: bool
    t: np.ndarray
    response: np.ndarray
    freq_hz: float
    damping_ratio: float
    amplitude: float


#: Release deflection of the free decays (m): 0.1 m of the edge tip, a quarter of its 1P gravity swing's
#: amplitude at 15 m/s (0.45 m); the decay is linear there: at 15 m/s releases of 0.05 and 0.2 m fit damping
#: ratios within 8e-7 of each other.
DECAY_AMPLITUDE = 0.1
#: Length of the free decays (s): about 30 cycles at 1.1 Hz, over which a 1.3 % damping ratio decays to 8 %.
DECAY_TIME = 30.0


def fit_damped_cosine(t: np.ndarray, y: np.ndarray, freq_hz: float | None = None) -> tuple[float, float]:
    """(f_d in Hz, ζ) of the least-squares fit y ≈ e^(−σt)(a cos ωt + b sin ωt), ζ = σ/√(σ² + ω²).

    Started at `freq_hz`, by default the peak of y's spectrum, and σ = 0.
    """
    from scipy.optimize import least_squares  # noqa: PLC0415

    if freq_hz is None:
        spec = np.abs(np.fft.rfft(y * np.hanning(y.size), 8 * y.size))
        freq_hz = np.fft.rfftfreq(8 * y.size, t[1] - t[0])[1 + int(np.argmax(spec[1:]))]
    w0 = 2 * math.pi * freq_hz

    def resid(x):
        s, w, a, b = x
        return np.exp(-s * t) * (a * np.cos(w * t) + b * np.sin(w * t)) - y

    sol = least_squares(resid, [0.0, w0, y[0], 0.0], x_scale=[0.1, 0.1 * w0, np.ptp(y), np.ptp(y)])
    sigma, w = sol.x[0], abs(sol.x[1])
    return w / (2 * math.pi), sigma / math.hypot(sigma, w)


def free_decay(
    V0: float = 15.0,
    *,
    parked: bool = False,
    damper=None,
    x0: float = 45.0,
    amplitude: float = DECAY_AMPLITUDE,
    t: float = DECAY_TIME,
    dt: float = DT_DEFAULT,
    t_settle: float = T_SETTLE_LIN,
    backend: str = "compiled",
) -> FreeDecay:
    """Blade 1's edgewise free decay in steady wind `V0` (or parked), with its fitted frequency and damping.

    The settled run (as `linearize`) is released from q_e,1 + `amplitude` and simulated for `t` seconds beside
    the undisturbed run (`backend` as `linearize`); their difference (the 1P forced response cancels) is fitted
    by `fit_damped_cosine`. A
    single blade's release excites the collective and both whirls; the blade sees the whirls at about the
    same rotating-frame frequency (`AeroelasticMode.rotating_hz`), so the fit gives their rotating-frame blend.
    """
    _check(V0, 1, dt, t_settle, None, backend)
    check_range("amplitude", amplitude, 0, lo_open=True, unit="m")
    check_range("t", t, 10 * dt, unit="s")
    c = parked_coupled(V0, damper=damper, x0=x0) if parked else build(V0, damper=damper, x0=x0)
    settle = 0.0 if parked else t_settle
    z0 = operating_states(c, n_azimuth=1, dt=dt, t_settle=settle, parked=parked, backend=backend)[0]
    return decay_from(c, z0, parked=parked, amplitude=amplitude, t=t, dt=dt, backend=backend)


def decay_from(
    c: Coupled,
    z0: np.ndarray,
    *,
    parked: bool = False,
    amplitude: float = DECAY_AMPLITUDE,
    t: float = DECAY_TIME,
    dt: float = DT_DEFAULT,
    backend: str = "compiled",
) -> FreeDecay:
    """The free decay of `free_decay` from the settled state `z0` of the run `c` (`parked` is recorded)."""
    n = round(t / dt)
    k = c.names["qe1"]
    released = z0.copy()
    released[k] += amplitude
    ref = simulate_states(c, z0, n, dt, backend=backend)[:, k]
    y = simulate_states(c, released, n, dt, backend=backend)[:, k] - ref
    tt = dt * np.arange(n + 1)
    # The fit starts after two cycles of the spectrum's peak: by then the flap and tower responses of the release
    # (ζ ≈ 10-80 %) have decayed and the edgewise one dominates.
    f_peak, _ = fit_damped_cosine(tt, y)
    start = min(round(2 / (f_peak * dt)), n // 2)
    f_hz, zeta = fit_damped_cosine(tt[start:] - tt[start], y[start:], f_peak)
    return FreeDecay(c.op.wind_speed, parked, tt, y, f_hz, zeta, amplitude)
