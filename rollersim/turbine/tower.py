"""The tower: ElastoDyn distributed properties → the tower-top 2×2 stiffness and mass of each bending plane.

Method (the 2-shape Ritz model). The tower is an Euler–Bernoulli cantilever clamped at
its base, with μ(z) and EI(z) linear between the ElastoDyn stations, discretised with the Hermite cubic
finite elements of `rollersim.blade.beam.beam_fe`. Each bending plane is reduced to its tower-top displacement
and slope (u, du/dz) by static (Guyan) condensation:

* the stiffness is the condensed FE stiffness, i.e. the inverse of the top flexibility
  G = [[∫(h−z)²/EI, ∫(h−z)/EI], [∫(h−z)/EI, ∫1/EI]] (exact in the FE limit; `tests/turbine/test_tower.py`
  checks it against G by adaptive quadrature);
* the mass is the Ritz mass ∫ μ ψ_i ψ_j dz of the two static shapes ψ_1 (unit top displacement, zero top
  slope) and ψ_2 (unit top slope, zero top displacement).

With a heavy rotor–nacelle assembly (RNA) on top, the first bending mode is close to the static shape under
a top force, so this 2-DOF reduction keeps the first tower frequency within 0.02 % of the full FE model with
the same top body (0.05 % tested); the second bending mode of each plane is not represented faithfully.

Why not ElastoDyn's mode-shape polynomials: they are fitted by BModes for one
particular RNA, and a generalised coordinate per mode does not give the 5-DOF tower-top description
(translation and slope) the turbine model is written in.

Gravity (P-delta) destiffening, −∫ N(z) ψ_i' ψ_j' dz with the compression N from the tower's own weight and
the top mass, is available separately (`TowerTopPlane.gravity_stiffness`); it lowers the first frequency by
about 1.7 % for the NREL 5 MW (ElastoDyn has the same terms, KTFAGrav and the tower-top-mass part).

Tower torsion (q11) is not in ElastoDyn. As a reconstruction choice, a thin circular steel tube has
GJ = (G/E) 2 EI and polar mass moment μ r² = 2 (ρ/E) EI per unit length (I = π r³ t, μ = 2π r t ρ), so both
follow from EI alone with E = 210 GPa, G = 80.8 GPa and ρ = 8500 kg/m³ (Jonkman et al. 2009, Sec. 6:
the effective density includes paint, bolts, welds and flanges).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Literal

import numpy as np
import scipy.linalg

from rollersim.blade.beam import DEFAULT_N_ELEMENTS, beam_fe, tail_integral
from rollersim.blade.tables import Spec, readonly, scan_station_csv, span_fraction_problem, station_columns, where
from rollersim.core.outputs import atomic_write_text
from rollersim.core.validation import InputError, check_range

Plane = Literal["fore-aft", "side-side"]
PLANES: tuple[Plane, Plane] = ("fore-aft", "side-side")

#: Tower steel (Jonkman et al. 2009, Sec. 6): Young's and shear moduli (Pa), effective density (kg/m³).
STEEL_E = 210.0e9
STEEL_G = 80.8e9
STEEL_DENSITY = 8500.0

_SHIPPED_CSV = "nrel5mw_tower.csv"
_N_MODE_COEFFS = 5
_POSITIVE = {"lo": 0.0, "lo_open": True}

_COLUMNS = {
    "height_fraction": Spec("height_fraction", 0.0, 1.0),
    "z": Spec("z", unit="m"),
    "mass_density": Spec("mass_density", **_POSITIVE, unit="kg/m"),
    "fa_stiffness": Spec("fa_stiffness", **_POSITIVE, unit="N m^2"),
    "ss_stiffness": Spec("ss_stiffness", **_POSITIVE, unit="N m^2"),
}
_SCALARS = {
    "base_height": Spec("base_height", unit="m"),
    "tower_height": Spec("tower_height", unit="m"),
    "adj_mass": Spec("adj_mass", **_POSITIVE),
    "fa_damping_ratio": Spec("fa_damping_ratio", 0.0, 1.0, hi_open=True),
    "ss_damping_ratio": Spec("ss_damping_ratio", 0.0, 1.0, hi_open=True),
}
_MODES = ("fa_mode_coeffs", "ss_mode_coeffs")
_R_TOL = 1e-9  # the informative z column must agree with the scalars to this fraction of the tower length
_CSV_HEADER = """\
# rollersim tower structural data. Written by rollersim.turbine.tower.write_tower_csv; read by load_tower_csv.
# One row per input station of the tower model; properties vary linearly between stations.
# Columns and units:
#   height_fraction (-): fraction of the flexible tower, ElastoDyn HtFract; 0 = tower base, 1 = tower top
#   z (m): base_height + height_fraction * (tower_height - base_height), height above ground
#   mass_density (kg/m): mass per unit length, TMassDen * AdjTwMa (adj_mass ALREADY applied)
#   fa_stiffness, ss_stiffness (N m^2): fore-aft and side-side bending stiffness, TwFAStif * AdjFASt and
#     TwSSStif * AdjSSSt
# Scalars: base_height, tower_height (m above ground: ElastoDyn TowerBsHt, TowerHt); adj_mass (-, informative);
#   fa_damping_ratio, ss_damping_ratio (-, fraction of critical: TwrFADmp(1) / 100, TwrSSDmp(1) / 100);
#   fa_mode_coeffs, ss_mode_coeffs (-): TwFAM1Sh(2..6), TwSSM1Sh(2..6), ElastoDyn's first-mode polynomials
#     in x = height_fraction (reference only: the tower-top model uses its own static shapes)
# Numbers are Python float repr (shortest exact round trip).
"""


@dataclass(frozen=True, eq=False)
class TowerStructure:
    """Distributed structural properties of the tower, stations from base to top.

    Properties vary linearly between stations. Comparison is by identity (``eq=False``).

    Parameters
    ----------
    height_fraction : array_like
        Station position as a fraction of the flexible tower (-), strictly increasing from 0 to 1.
    mass_density : array_like
        Mass per unit length (kg/m), with ElastoDyn's AdjTwMa already applied.
    fa_stiffness, ss_stiffness : array_like
        Fore-aft and side-side bending stiffness (N m²), AdjFASt and AdjSSSt applied.
    base_height, tower_height : float
        Height of the tower base and of the tower top above ground (m): ElastoDyn TowerBsHt and TowerHt.
    adj_mass : float
        ElastoDyn's AdjTwMa (-), recorded for traceability; it is already in `mass_density`.
    fa_damping_ratio, ss_damping_ratio : float
        Structural damping ratios of the first fore-aft and side-side modes (-), fraction of critical.
    fa_mode_coeffs, ss_mode_coeffs : array_like
        ElastoDyn's TwFAM1Sh(2..6) and TwSSM1Sh(2..6) (-), coefficients of x²..x⁶, x = height fraction.
    source : str
        Citation of the data, one line.

    Attributes
    ----------
    z : numpy.ndarray
        Station height above ground (m).
    """

    height_fraction: np.ndarray
    mass_density: np.ndarray
    fa_stiffness: np.ndarray
    ss_stiffness: np.ndarray
    base_height: float
    tower_height: float
    adj_mass: float
    fa_damping_ratio: float
    ss_damping_ratio: float
    fa_mode_coeffs: np.ndarray
    ss_mode_coeffs: np.ndarray
    source: str
    z: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        n = None
        for name in ("height_fraction", "mass_density", "fa_stiffness", "ss_stiffness"):
            arr = readonly(getattr(self, name), name)
            for i, value in enumerate(arr):
                _COLUMNS[name].validate(value, f"tower.{name}[{i}]")
            object.__setattr__(self, name, arr)
            n = arr.size if n is None else n
            if arr.size != n:
                raise InputError(f"tower.{name} has {arr.size} stations; it must have as many as height_fraction ({n})")
        if n < 2:
            raise InputError(f"tower.height_fraction has {n} stations; the allowed number is [2, inf)")
        problem = span_fraction_problem(self.height_fraction, "tower.height_fraction")
        if problem is not None:
            raise InputError(problem[1])
        for name, spec in _SCALARS.items():
            object.__setattr__(self, name, spec.validate(getattr(self, name), f"tower.{name}"))
        check_range("tower.tower_height", self.tower_height, self.base_height, lo_open=True, unit="m")
        for name in _MODES:
            coeffs = readonly(getattr(self, name), name)
            if coeffs.size != _N_MODE_COEFFS:
                raise InputError(f"tower.{name} has {coeffs.size} values; it must have {_N_MODE_COEFFS} (x^2..x^6)")
            object.__setattr__(self, name, coeffs)
        if not isinstance(self.source, str) or not self.source.strip() or "\n" in self.source:
            raise InputError("tower.source must be a non-empty, single-line citation string")
        z = readonly(self.base_height + self.height_fraction * self.length, "z")
        object.__setattr__(self, "z", z)

    @property
    def length(self) -> float:
        """Flexible tower length, tower_height − base_height (m)."""
        return self.tower_height - self.base_height

    @property
    def mass(self) -> float:
        """Tower mass ∫ μ dz (kg), exact for piecewise-linear μ."""
        return float(tail_integral(self.z, self.mass_density, np.array(self.z[0]), 0))

    def stiffness(self, plane: Plane) -> np.ndarray:
        """Bending stiffness EI (N m²) at the stations for `plane` ("fore-aft" or "side-side")."""
        if plane not in PLANES:
            raise InputError(f"plane = {plane!r}; allowed: 'fore-aft', 'side-side'")
        return self.fa_stiffness if plane == "fore-aft" else self.ss_stiffness

    def damping_ratio(self, plane: Plane) -> float:
        """First-mode structural damping ratio (-) of `plane`."""
        self.stiffness(plane)  # validates the plane name
        return self.fa_damping_ratio if plane == "fore-aft" else self.ss_damping_ratio


@dataclass(frozen=True, eq=False)
class TowerTopPlane:
    """One bending plane of the tower reduced to the tower-top displacement and slope (u, du/dz).

    Attributes
    ----------
    plane : {"fore-aft", "side-side"}
        Fore-aft pairs (q7, q10), side-side (q8, q9) of derive/turbine.py; both use u and its slope.
    stiffness : numpy.ndarray
        2×2 top stiffness [[N/m, N], [N, N m/rad]] (condensed FE stiffness = inverse top flexibility).
    mass : numpy.ndarray
        2×2 Ritz mass of the tower itself [[kg, kg m], [kg m, kg m²]] from the two static shapes.
    self_weight_stiffness : numpy.ndarray
        −∫ N_self ψ_i' ψ_j' dz per unit gravity (kg m, kg, kg/m by entry; times g gives N/m, N, N m), with
        N_self(z) = ∫_z^top μ dζ the compression from the tower's own weight.
    top_load_stiffness : numpy.ndarray
        −∫ ψ_i' ψ_j' dz (1/m, -, m by entry): the geometric stiffness per newton of vertical top load.
    damping_ratio : float
        First-mode structural damping ratio (-).
    node_z : numpy.ndarray
        Finite-element node heights above ground (m).
    node_shapes : numpy.ndarray
        (2, n_nodes) displacement of the two static shapes at the nodes (-, m).
    mass_moments : numpy.ndarray
        2×2 [[∫ μ ψ_1 dz, ∫ μ ψ_2 dz], [∫ μ (z − z_b) ψ_1 dz, ∫ μ (z − z_b) ψ_2 dz]] ([[kg, kg m], [kg m, kg m²]]),
        z_b the base height: the tower's weight moment and inertial moment about its base per unit top
        displacement and slope (`rollersim.turbine.section_loads`).
    """

    plane: Plane
    stiffness: np.ndarray
    mass: np.ndarray
    self_weight_stiffness: np.ndarray
    top_load_stiffness: np.ndarray
    damping_ratio: float
    node_z: np.ndarray
    node_shapes: np.ndarray
    mass_moments: np.ndarray

    def gravity_stiffness(self, g: float, top_mass: float) -> np.ndarray:
        """Gravity (P-delta) geometric stiffness (2×2, N/m, N, N m/rad) with `top_mass` (kg) at the top, g in m/s²."""
        return g * (self.self_weight_stiffness + top_mass * self.top_load_stiffness)

    def frequencies_hz(self, top_mass_matrix, extra_stiffness=None) -> np.ndarray:
        """Both natural frequencies (Hz) of the plane with a rigid body on top.

        Parameters
        ----------
        top_mass_matrix : array_like
            2×2 mass matrix of the body in (u, du/dz) [[kg, kg m], [kg m, kg m²]], e.g.
            [[m, m z_c], [m z_c, I + m z_c²]] for a body of mass m, CM z_c above the top, inertia I.
        extra_stiffness : array_like, optional
            2×2 stiffness added to the tower's, e.g. `gravity_stiffness`.
        """
        stiffness = self.stiffness if extra_stiffness is None else self.stiffness + np.asarray(extra_stiffness)
        omega2 = scipy.linalg.eigh(stiffness, self.mass + np.asarray(top_mass_matrix, float), eigvals_only=True)
        return np.sqrt(omega2) / (2 * math.pi)

    def stiffness_proportional_damping(self, omega1: float) -> np.ndarray:
        """C = (2 ζ / ω1) K (2×2, N s/m, N s, N m s/rad): ζ at the first frequency `omega1` (rad/s)."""
        check_range("omega1", omega1, 0.0, lo_open=True, unit="rad/s")
        return 2 * self.damping_ratio / omega1 * self.stiffness


def tower_fe(tower: TowerStructure, plane: Plane, n_elements: int = DEFAULT_N_ELEMENTS):
    """Finite-element matrices of one tower plane (`rollersim.blade.beam.BeamFE`), clamped at the base.

    The geometric matrix is for the self-weight compression per unit g: P(z) = −∫_z^top μ dζ (kg).
    """
    return beam_fe(
        tower.z,
        tower.mass_density,
        tower.stiffness(plane),
        tower.base_height,
        tower.tower_height,
        n_elements,
        axial=lambda z: -tail_integral(tower.z, tower.mass_density, z, 0),
    )


def tower_top_plane(tower: TowerStructure, plane: Plane, n_elements: int = DEFAULT_N_ELEMENTS) -> TowerTopPlane:
    """Reduce one bending plane of the tower to its top: static condensation + Ritz mass.

    Parameters
    ----------
    tower : TowerStructure
        Tower stations.
    plane : {"fore-aft", "side-side"}
        Which bending stiffness to use.
    n_elements : int
        Finite elements over the tower; at 128, K is within 3e-9 of the exact condensed stiffness (the
        inverse flexibility) and M within 1e-7 of its converged value.

    Returns
    -------
    TowerTopPlane
    """
    fe = tower_fe(tower, plane, n_elements)
    # dofs 0, 1 (base) are clamped; the last two are the master dofs (top u, du/dz).
    size = fe.mass.shape[0]
    slave, master = np.arange(2, size - 2), np.arange(size - 2, size)
    k_ss = fe.elastic[np.ix_(slave, slave)]
    k_sm = fe.elastic[np.ix_(slave, master)]
    shapes = np.zeros((size, 2))
    shapes[master, [0, 1]] = 1.0
    shapes[slave] = -scipy.linalg.solve(k_ss, k_sm, assume_a="pos")

    def reduce(matrix: np.ndarray) -> np.ndarray:
        reduced = shapes.T @ matrix @ shapes
        return 0.5 * (reduced + reduced.T)  # symmetric by construction; remove round-off asymmetry

    unit_top_load = beam_fe(
        tower.z,
        tower.mass_density,
        tower.stiffness(plane),
        tower.base_height,
        tower.tower_height,
        n_elements,
        axial=lambda z: -np.ones_like(z),
    ).geometric
    return TowerTopPlane(
        plane=plane,
        stiffness=reduce(fe.elastic),
        mass=reduce(fe.mass),
        self_weight_stiffness=reduce(fe.geometric),
        top_load_stiffness=reduce(unit_top_load),
        damping_ratio=tower.damping_ratio(plane),
        node_z=fe.nodes,
        node_shapes=shapes[0::2].T,
        # The consistent mass matrix on the nodal vectors of the fields 1 and z − z_b (both exact in the
        # Hermite cubic basis): ∫ μ ψ_i · 1 dz and ∫ μ ψ_i (z − z_b) dz.
        mass_moments=np.stack([shapes.T @ fe.mass @ field for field in _rigid_fields(fe.nodes, tower.base_height)]),
    )


def _rigid_fields(nodes: np.ndarray, base: float) -> tuple[np.ndarray, np.ndarray]:
    """Nodal vectors (w, w' per node) of the displacement fields 1 and z − `base` over the FE `nodes` (m)."""
    one, arm = np.zeros(2 * nodes.size), np.zeros(2 * nodes.size)
    one[0::2] = 1.0
    arm[0::2], arm[1::2] = nodes - base, 1.0
    return one, arm


def fixed_base_frequency_hz(
    tower: TowerStructure,
    plane: Plane,
    top_mass_matrix,
    n_elements: int = DEFAULT_N_ELEMENTS,
    g: float = 0.0,
    top_mass: float = 0.0,
) -> float:
    """First bending frequency (Hz) of the full finite-element tower with a rigid body on top (no reduction).

    The reference for the 2-DOF tower-top model. `top_mass_matrix` is as in `TowerTopPlane.frequencies_hz`;
    g (m/s²) and `top_mass` (kg) add the gravity compression of the tower's own weight and of the top body.
    """
    fe = tower_fe(tower, plane, n_elements)
    unit = beam_fe(
        tower.z,
        tower.mass_density,
        tower.stiffness(plane),
        tower.base_height,
        tower.tower_height,
        n_elements,
        axial=lambda z: -np.ones_like(z),
    ).geometric
    mass = fe.mass.copy()
    mass[-2:, -2:] += np.asarray(top_mass_matrix, float)
    stiffness = fe.elastic + g * (fe.geometric + top_mass * unit)
    free = slice(2, None)
    omega2 = scipy.linalg.eigh(stiffness[free, free], mass[free, free], eigvals_only=True, subset_by_index=[0, 0])
    return float(math.sqrt(omega2[0]) / (2 * math.pi))


def torsion_stiffness(tower: TowerStructure, shear_modulus: float = STEEL_G, young_modulus: float = STEEL_E) -> float:
    """Tower-top torsional stiffness 1 / ∫ dz / GJ (N m/rad), thin circular tube GJ = (G/E) 2 EI.

    EI is the mean of the fore-aft and side-side values (equal for the NREL 5 MW); GJ is then linear between
    stations and the integral is exact.
    """
    check_range("shear_modulus", shear_modulus, 0.0, lo_open=True, unit="Pa")
    check_range("young_modulus", young_modulus, 0.0, lo_open=True, unit="Pa")
    gj = shear_modulus / young_modulus * (tower.fa_stiffness + tower.ss_stiffness)
    dz, a, b = np.diff(tower.z), gj[:-1], gj[1:]
    # ∫ dz / GJ over a station interval where GJ varies linearly from a to b: dz ln(b/a) / (b − a).
    same = np.isclose(a, b, rtol=1e-12)
    pieces = np.where(same, dz / a, dz * np.log(b / a) / np.where(same, 1.0, b - a))
    return float(1.0 / np.sum(pieces))


def torsion_inertia(tower: TowerStructure, density: float = STEEL_DENSITY, young_modulus: float = STEEL_E) -> float:
    """Ritz polar inertia of the tower for top twist (kg m²): ∫ μ r² ψ² dz with the static twist shape ψ.

    Thin tube: μ r² = 2 (ρ/E) EI per unit length. The static twist shape under a top torque is
    ψ(z) = ∫_base^z dζ/GJ / ∫_base^top dζ/GJ; it is evaluated by 64-point Gauss quadrature per station interval
    (GJ and μ r² are linear there, ψ smooth: converged to round-off).
    """
    check_range("density", density, 0.0, lo_open=True, unit="kg/m^3")
    check_range("young_modulus", young_modulus, 0.0, lo_open=True, unit="Pa")
    ei = 0.5 * (tower.fa_stiffness + tower.ss_stiffness)
    gauss_x, gauss_w = np.polynomial.legendre.leggauss(64)
    a, b = tower.z[:-1, None], tower.z[1:, None]
    z = (0.5 * (a + b) + 0.5 * (b - a) * gauss_x).ravel()
    w = (0.5 * (b - a) * gauss_w).ravel()
    ei_z = np.interp(z, tower.z, ei)
    # Compliance from the base to z: exact per interval for linear EI (GJ ∝ EI), as in torsion_stiffness.
    i = np.clip(np.searchsorted(tower.z, z, side="right") - 1, 0, tower.z.size - 2)
    e0, dz_i = ei[:-1], np.diff(tower.z)
    slope = (ei[1:] - e0) / dz_i

    def compliance(index: np.ndarray, upper: np.ndarray) -> np.ndarray:
        flat = np.abs(slope[index]) < 1e-12 * e0[index] / dz_i[index]
        ratio = np.log1p(slope[index] * (upper - tower.z[index]) / e0[index]) / np.where(flat, 1.0, slope[index])
        return np.where(flat, (upper - tower.z[index]) / e0[index], ratio)

    full = np.concatenate(([0.0], np.cumsum(compliance(np.arange(dz_i.size), tower.z[1:]))))
    psi = (full[i] + compliance(i, z)) / full[-1]
    return float(np.sum(w * 2.0 * density / young_modulus * ei_z * psi**2))


def _tower_csv_text(tower: TowerStructure) -> str:
    out = [_CSV_HEADER, f"# source = {tower.source}\n"]
    out.extend(f"# {name} = {float(getattr(tower, name))!r}\n" for name in _SCALARS)
    out.extend(f"# {name} = {' '.join(repr(float(c)) for c in getattr(tower, name))}\n" for name in _MODES)
    out.append(",".join(_COLUMNS) + "\n")
    table = np.column_stack([getattr(tower, name) for name in _COLUMNS])
    out.extend(",".join(repr(float(v)) for v in row) + "\n" for row in table)
    return "".join(out)


def write_tower_csv(tower: TowerStructure, path) -> Path:
    """Write `tower` in the project's CSV format, atomically (`atomic_write_text`); return the path."""
    return atomic_write_text(path, _tower_csv_text(tower))


def load_tower_csv(path) -> TowerStructure:
    """Read a tower written by `write_tower_csv`.

    Raises
    ------
    InputError
        Missing or repeated scalar or column, non-numeric or out-of-range value, wrong number of cells,
        height_fraction not strictly increasing from 0 to 1, z inconsistent with the scalars; the message
        names the file, the line and the field.
    """
    path = Path(path)
    header, rows, scalar = scan_station_csv(path, (*_SCALARS, *_MODES, "source"))

    values: dict[str, object] = {}
    for key, spec in _SCALARS.items():
        number, token = scalar(key, f"a number in {spec.range_text()}")
        values[key] = spec.parse(token, where(path, number))
    for key in _MODES:
        number, token = scalar(key, f"{_N_MODE_COEFFS} numbers")
        tokens = token.split()
        if len(tokens) != _N_MODE_COEFFS:
            raise InputError(f"{where(path, number)}: {key} has {len(tokens)} values; it must have {_N_MODE_COEFFS}")
        values[key] = [Spec(key).parse(t, where(path, number)) for t in tokens]
    values["source"] = scalar("source", "a one-line citation")[1]

    columns = station_columns(path, header, rows, _COLUMNS, "height_fraction")
    try:
        tower = TowerStructure(**{k: v for k, v in columns.items() if k != "z"}, **values)
    except InputError as err:
        raise InputError(f"{path}: {err}") from None
    mismatch = np.abs(columns["z"] - tower.z) > _R_TOL * tower.length
    if np.any(mismatch):
        i = int(np.flatnonzero(mismatch)[0])
        raise InputError(
            f"{where(path, rows[i][0])}: z = {float(columns['z'][i])!r} m disagrees with base_height + "
            f"height_fraction * (tower_height - base_height) = {float(tower.z[i])!r} m; allowed difference "
            f"{_R_TOL:g} * tower length"
        )
    return tower


def nrel5mw_tower() -> TowerStructure:
    """Return the NREL 5 MW tower shipped with rollersim (``rollersim/data/nrel5mw_tower.csv``)."""
    with resources.as_file(resources.files("rollersim") / "data" / _SHIPPED_CSV) as path:
        return load_tower_csv(path)
