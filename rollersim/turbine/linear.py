"""Linearised turbine: natural frequencies, damping ratios, mode labels and the Campbell diagram.

Method (a reconstruction choice, README 'Modelling decisions'): the generated ``turbine13_xdot`` is linearised by
CasADi (the exact Jacobian A(ψ) = ∂ẋ/∂x) at
the undeflected state spinning at Ω (q = 0 and q̇ = 0 but for the rotor and generator angles: rotor at Ω,
generator at N Ω, drivetrain untwisted; the blade modes computed at Ω), without aerodynamics or control, for
the structural frequencies that Jonkman et al. (2009, Table 9-1) publish. Gravity is off (g = 0): the
undeflected state is an equilibrium only without it, and linearising about a gravity-loaded, non-equilibrium
state would add spurious terms (the derivative of the 1P gravity loads with respect to the azimuth); gravity's
own contribution to the linear system, the periodic axial stiffness g Ge0 cos ψ, is negligible for the
frequencies. The tower's P-delta softening stays (it is in the tower-top stiffness, `model_parameters`). The
rotor's blades sit in the rotating frame and the tower in the fixed one, so A is periodic in the azimuth. It
is transformed to multiblade coordinates (Coleman / MBC3, as OpenFAST's MBC3 and Bir 2008): for each set of
blade coordinates (flap, edge, roller) q_j = q_0 + q_c cos ψ_j + q_s sin ψ_j, and with x = T_x x_m, T_x = [[T,
0], [Ω T′, T]], the system matrix becomes A_m(ψ) = T_x⁻¹ (A T_x − Ω ∂T_x/∂ψ). For an isotropic rotor A_m is
constant up to the gravity and tilt terms; its average over `N_AZIMUTH` azimuths is the time-invariant system
whose eigenvalues λ give the fixed-frame frequencies (Im λ/2π, Hz) and damping ratios (−Re λ/|λ|). Parked (Ω =
0) the transform is the constant Coleman one.

Each mode is labelled by the group of coordinates that holds most of its kinetic energy
(|v_i|² (M_m)_ii with the MBC-averaged mass matrix): tower fore-aft (q7, q10), side-side (q8, q9), torsion
(q11), drivetrain (q12, q13 relative twist), collective or whirling flap and edge, rollers. The rigid rotation
(λ = 0) is left out.

The drivetrain: with the generator free, rotor and generator turn together as a rigid body and twist against
each other at the free-free frequency (≈ 1.7 Hz here, 2.2 Hz for rigid blades, ElastoDyn's theory). Jonkman's 0.62 Hz
"1st drivetrain torsion" is that of the rotor twisting against a held generator (FAST linearises with the
high-speed shaft fixed); `modes(..., locked_generator=True)` holds the generator's angle to give that mode.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from rollersim.core.artefacts import Model, load_model
from rollersim.turbine.coupled import generator_rate_coefficient
from rollersim.turbine.structure import TurbineStructure, model_parameters, nrel5mw_turbine

#: Azimuths over which the MBC system matrix is averaged.
N_AZIMUTH = 36
#: Rated rotor speed of the NREL 5 MW (rad/s), 12.1 rpm.
RATED = 12.1 * 2 * math.pi / 60
#: Eigenvalues below this modulus (rad/s) are the rigid rotation of rotor and generator.
_RIGID = 1e-3

#: Published coupled frequencies of the NREL 5 MW (Hz), Jonkman et al. 2009, Table 9-1 (FAST), as quoted in
#: issue 7.
PUBLISHED = {
    "tower 1st fore-aft": (0.324, "Jonkman et al. 2009, Table 9-1 (FAST): 0.3240 Hz"),
    "tower 1st side-side": (0.312, "Jonkman et al. 2009, Table 9-1 (FAST): 0.3120 Hz"),
    "drivetrain": (0.620, "Jonkman et al. 2009, Table 9-1 (FAST): 0.6205 Hz, generator held"),
    "flap collective": (0.699, "Jonkman et al. 2009, Table 9-1: 1st collective flap 0.6993 Hz"),
    "flap whirl 1": (0.666, "Jonkman et al. 2009, Table 9-1: 1st asymmetric flap (yaw) 0.6664 Hz"),
    "flap whirl 2": (0.668, "Jonkman et al. 2009, Table 9-1: 1st asymmetric flap (pitch) 0.6675 Hz"),
    "edge whirl 1": (1.079, "Jonkman et al. 2009, Table 9-1: 1st asymmetric edge (pitch) 1.0793 Hz"),
    "edge whirl 2": (1.090, "Jonkman et al. 2009, Table 9-1: 1st asymmetric edge (yaw) 1.0898 Hz"),
}


@dataclass(frozen=True)
class Mode:
    """One mode of the MBC-averaged linear system.

    Attributes
    ----------
    label : str
        Dominant coordinate group (module docstring); whirling pairs are numbered by frequency.
    freq_hz : float
        Damped frequency Im λ/2π (Hz).
    natural_hz : float
        |λ|/2π (Hz).
    damping_ratio : float
        −Re λ/|λ| (-).
    energy : dict
        Share of the mode's kinetic energy in each group (-), summing to 1.
    """

    label: str
    freq_hz: float
    natural_hz: float
    damping_ratio: float
    energy: dict


def _groups(model: Model) -> dict[str, list[str]]:
    """Coordinate groups in MBC names (blade sets become _0, _c, _s)."""
    names = _coordinates(model)
    out = {
        "tower fore-aft": ["q7", "q10"],
        "tower side-side": ["q8", "q9"],
        "tower torsion": ["q11"],
        "drivetrain": ["q12", "q13"],
        "flap collective": ["qf_0"],
        "flap whirl": ["qf_c", "qf_s"],
        "edge collective": ["qe_0"],
        "edge whirl": ["qe_c", "qe_s"],
    }
    if "theta1" in names:
        out |= {"roller collective": ["theta_0"], "roller whirl": ["theta_c", "theta_s"]}
    return out


def _coordinates(model: Model) -> list[str]:
    return list(model.state_names[: len(model.state_names) // 2])


def _blade_sets(names: list[str]) -> list[tuple[str, list[int]]]:
    index = {n: i for i, n in enumerate(names)}
    stems = ["qf", "qe"] + (["theta"] if "theta1" in index else [])
    return [(stem, [index[f"{stem}{j}"] for j in (1, 2, 3)]) for stem in stems]


def mbc_names(names: list[str]) -> list[str]:
    """Names of the MBC coordinates of the coordinates `names` (blade triples replaced by _0, _c, _s)."""
    out = list(names)
    for stem, idx in _blade_sets(names):
        for k, suffix in zip(idx, ("_0", "_c", "_s"), strict=True):
            out[k] = stem + suffix
    return out


def mbc_transform(names: list[str], psi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """T(ψ), T′ = dT/dψ, T″ (nq × nq): q = T q_m with q_j = q_0 + q_c cos ψ_j + q_s sin ψ_j for each blade set."""
    nq = len(names)
    T, T1, T2 = np.eye(nq), np.zeros((nq, nq)), np.zeros((nq, nq))
    for _, idx in _blade_sets(names):
        for j, row in enumerate(idx):
            pj = psi + 2 * math.pi * j / 3
            T[row, idx] = [1.0, math.cos(pj), math.sin(pj)]
            T1[row, idx] = [0.0, -math.sin(pj), math.cos(pj)]
            T2[row, idx] = [0.0, -math.cos(pj), -math.sin(pj)]
    return T, T1, T2


def _held_generator(A: np.ndarray, M: np.ndarray, names: list[str], alpha: float):
    """The system with the generator held, φ_gen = α q12 + q13 = 0 (q = P q_r): PᵀMP, PᵀCP, PᵀKP.

    K = −M A21 and C = −M A22 are the stiffness (with its centrifugal and gyroscopic parts) and damping of the
    linearised equations M q̈ + C q̇ + K q = 0 at the undeflected, spinning state.
    """
    nq = M.shape[0]
    k12, k13 = names.index("q12"), names.index("q13")
    keep = [i for i in range(nq) if i != k13]
    P = np.eye(nq)[:, keep]
    P[k13, keep.index(k12)] = -alpha
    K, C = -M @ A[nq:, :nq], -M @ A[nq:, nq:]
    Mr, Kr, Cr = P.T @ M @ P, P.T @ K @ P, P.T @ C @ P
    n = len(keep)
    Ar = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(Mr, Kr), -np.linalg.solve(Mr, Cr)]])
    return Ar, Mr, [names[i] for i in keep]


@functools.cache
def _jacobians(model: Model) -> ca.Function:
    f = model.function("xdot")
    nx, nu, npar = f.size1_in(0), f.size1_in(1), f.size1_in(3)
    x, t, p = ca.SX.sym("x", nx), ca.SX.sym("t"), ca.SX.sym("p", npar)
    u = ca.SX.zeros(nu)  # no loads, zero pitch (u's pitch entries): the structural modes of the unpitched rotor
    xd = f(x, u, t, p)
    M = model.function("M")(x, u, t, p)
    return ca.Function("turbine_lin", [x, t, p], [ca.jacobian(xd, x), M])


def mbc_system(
    model: Model, p: np.ndarray, Omega: float, n_azimuth: int = N_AZIMUTH, *, locked_generator: bool = False
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """The azimuth-averaged MBC system matrix A_m, mass matrix M_m and the coordinate names, at rotor speed Ω.

    With `locked_generator` the generator is held (`_held_generator`) before the transform.
    """
    lin = _jacobians(model)
    nx = len(model.state_names)
    nq = nx // 2
    i12, i13 = model.state_names.index("q12"), model.state_names.index("q13")
    gear = float(p[model.param_names.index("N_gear")])
    gear_q13 = gear * (1 - generator_rate_coefficient(model))  # q13 of an untwisted drivetrain per rad of q12
    names = _coordinates(model)
    if locked_generator:
        nq -= 1
        nx -= 2
    A_avg, M_avg = np.zeros((nx, nx)), np.zeros((nq, nq))
    for psi in 2 * math.pi * np.arange(n_azimuth) / n_azimuth:
        # The rotor at azimuth ψ spinning at Ω, drivetrain untwisted (q12, q13 are the rotor and generator
        # angles relative to the nacelle; the equations are autonomous).
        nq0 = len(names)
        x = np.zeros(2 * nq0)
        x[i12], x[i13], x[nq0 + i12], x[nq0 + i13] = psi, gear_q13 * psi, Omega, gear_q13 * Omega
        A, M = (np.asarray(v) for v in lin(x, 0.0, p))
        coords = names
        if locked_generator:
            A, M, coords = _held_generator(A, M, names, gear - gear_q13)
        T, T1, T2 = mbc_transform(coords, psi)
        Z = np.zeros((nq, nq))
        Tx = np.block([[T, Z], [Omega * T1, T]])
        dTx = np.block([[Omega * T1, Z], [Omega**2 * T2, Omega * T1]])
        A_avg += np.linalg.solve(Tx, A @ Tx - dTx)
        M_avg += T.T @ M @ T
    return A_avg / n_azimuth, M_avg / n_azimuth, mbc_names(coords)


def modes(
    turbine: TurbineStructure | None = None,
    Omega: float = RATED,
    *,
    model: Model | None = None,
    params: dict | None = None,
    n_azimuth: int = N_AZIMUTH,
    locked_generator: bool = False,
) -> list[Mode]:
    """Modes of the linearised turbine at rotor speed Ω (rad/s), sorted by frequency (module docstring).

    Parameters
    ----------
    turbine : TurbineStructure, optional
        Default `nrel5mw_turbine`.
    Omega : float
        Rotor speed (rad/s), ≥ 0; the blade modes are computed at it.
    model : Model, optional
        Default ``turbine13``; ``turbine16`` needs the roller values in `params`.
    params : dict, optional
        Extra or overriding parameter values by name.
    locked_generator : bool
        Hold the generator (its angle fixed): the drivetrain mode of Jonkman's Table 9-1 (module docstring).
    """
    turbine = turbine or nrel5mw_turbine()
    model = model or load_model("turbine13")
    values = model_parameters(turbine, Omega) | {"g": 0.0} | (params or {})
    p = np.array([values[n] for n in model.param_names])
    A, M, names = mbc_system(model, p, Omega, n_azimuth, locked_generator=locked_generator)
    lam, vec = np.linalg.eig(A)
    nq = M.shape[0]
    groups = _groups(model)
    out = []
    for k in np.flatnonzero((lam.imag > 0) & (np.abs(lam) > _RIGID)):
        v = vec[:nq, k]
        energy = np.abs(v) ** 2 * np.abs(np.diag(M))
        energy = energy / energy.sum()
        shares = {g: float(sum(energy[names.index(n)] for n in ns if n in names)) for g, ns in groups.items()}
        label = max(shares, key=shares.get)
        out.append(
            Mode(
                label,
                float(lam[k].imag / (2 * math.pi)),
                float(abs(lam[k]) / (2 * math.pi)),
                float(-lam[k].real / abs(lam[k])),
                shares,
            )
        )
    out.sort(key=lambda m: m.freq_hz)
    _number_repeated(out)
    return out


def _number_repeated(modes_: list[Mode]) -> None:
    """Label the modes of one group after the first as '… 2', '… 3' in order of frequency (in place)."""
    seen: dict[str, int] = {}
    for i, m in enumerate(modes_):
        seen[m.label] = seen.get(m.label, 0) + 1
        if m.label.endswith("whirl") or seen[m.label] > 1:
            label = f"{m.label} {seen[m.label]}"
            modes_[i] = Mode(label, m.freq_hz, m.natural_hz, m.damping_ratio, m.energy)
    for i, m in enumerate(modes_):
        if m.label in ("tower fore-aft", "tower side-side"):
            modes_[i] = Mode(
                m.label.replace("tower ", "tower 1st "), m.freq_hz, m.natural_hz, m.damping_ratio, m.energy
            )
        elif m.label in ("tower fore-aft 2", "tower side-side 2"):
            label = m.label.replace("tower ", "tower 2nd ")[:-2]
            modes_[i] = Mode(label, m.freq_hz, m.natural_hz, m.damping_ratio, m.energy)


def frequency_table(turbine: TurbineStructure | None = None, Omegas=(0.0, RATED)) -> list[dict]:
    """Each labelled mode's frequency (Hz) at the rotor speeds `Omegas` with the published value, as rows.

    Rows: ``mode``, ``f_<k>`` (Hz at Omegas[k]), ``zeta_<k>`` (-), ``reference`` (Hz or None), ``source``,
    ``difference`` (relative, at Omegas[0], or None).
    """
    per_speed = []
    for Om in Omegas:
        table = {m.label: m for m in modes(turbine, Om)}
        locked = [m for m in modes(turbine, Om, locked_generator=True) if m.label == "drivetrain"]
        if locked:
            table["drivetrain"], table["drivetrain, generator free"] = locked[0], table.get("drivetrain")
        per_speed.append({k: v for k, v in table.items() if v is not None})
    labels = list(per_speed[0])
    for table in per_speed[1:]:
        labels += [lab for lab in table if lab not in labels]
    rows = []
    for lab in labels:
        row = {"mode": lab}
        for k, table in enumerate(per_speed):
            m = table.get(lab)
            row[f"f_{k}"] = m.freq_hz if m else None
            row[f"zeta_{k}"] = m.damping_ratio if m else None
        ref = PUBLISHED.get(lab)
        row["reference"] = ref[0] if ref else None
        row["source"] = ref[1] if ref else ""
        row["difference"] = row["f_0"] / ref[0] - 1 if ref and row["f_0"] else None
        rows.append(row)
    return rows


def campbell(turbine: TurbineStructure | None = None, rpm=None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Frequencies (Hz) of every labelled mode against rotor speed (rpm), NaN where a label is absent."""
    rpm = np.arange(0.0, 14.01, 1.0) if rpm is None else np.asarray(rpm, dtype=float)
    tables = [{m.label: m.freq_hz for m in modes(turbine, r * 2 * math.pi / 60)} for r in rpm]
    labels: list[str] = []
    for tb in tables:
        labels += [lab for lab in tb if lab not in labels]
    return rpm, {lab: np.array([tb.get(lab, np.nan) for tb in tables]) for lab in labels}
