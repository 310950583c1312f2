"""First edgewise mode of a rotating blade: the Φ, m0, m1, m2, k0 of the 2-DOF model (paper eqs. 2, 15, 16).

The blade is an Euler–Bernoulli cantilever, clamped at the blade root (r = hub_radius) and free at the tip,
discretised with Hermite cubic finite elements. The eigenproblem is (K_E + K_G(Ω)) u = ω² M u with

* K_E from the edgewise stiffness EI(r) (ElastoDyn EdgStff),
* K_G from the centrifugal axial force F(r) = Ω² ∫_r^tip μ(ξ) ξ dξ, ξ from the hub centre (rotation axis),
* M from the mass per unit length μ(r).

Modelling decisions:

* Edge stiffness only: no flap/edge coupling and no structural twist, matching the paper's single
  edgewise mode Φ(x3) with EI(x3) (eq. 15).
* No in-plane "softening" term −Ω² ∫μΦ² in the eigenproblem: in the paper it belongs to the kinetic energy
  ½ m0 Ω² q² of the 2-DOF model, not to k0. `EdgewiseMode.rotating_freq_hz` adds it back for reference.
* x3 is measured from the hub centre, and the modal integrals m0, m1, m2, k0 run over the flexible blade,
  x3 from hub_radius to tip_radius (Φ = 0 inside the hub, whose mass is not part of the blade).

Station data vary linearly between stations. Each element is integrated with 4-point Gauss quadrature on
the pieces into which the stations split it, which is exact for the (piecewise) polynomial integrands:
μ N N (degree 7), EI N'' N'' (3), F N' N' (7, F being piecewise cubic).
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from rollersim.blade_data import BladeStructure
from rollersim.validation import InputError, check_finite, check_range

# Mesh convergence, first edgewise frequency of the shipped NREL 5 MW blade at Ω = 1.26711 rad/s against
# 2048 elements (relative error): 8 elements 3.3e-3, 16: 2.7e-4, 32: 7.9e-5, 64: 1.5e-5, 128: 1.2e-6,
# 256: 1.6e-7, 512: 2.4e-8, an observed order of about 2.9 (the piecewise-linear station data put kinks in
# Φ'' that a uniform mesh does not follow; a uniform beam shows the full order 4). At 128 elements m0, m1,
# k0 are within 1.3e-6 and Φ(45 m) within 4e-7 of the 2048-element values, in about 8 ms.
DEFAULT_N_ELEMENTS = 128
# Round-off grows with the condition number of K (~ n^4): at 1024 elements the LAPACK eigenvalue already
# differs from the (more accurate) Rayleigh quotient k0/m0 by 1e-6, more than the discretisation error.
MAX_N_ELEMENTS = 1024

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(4)


def _hermite(s: np.ndarray, h: np.ndarray, derivative: int) -> np.ndarray:
    """Hermite cubic shape functions (or their x-derivatives) at local coordinates `s` in [0, 1].

    Returns an array of shape s.shape + (4,) for the element dofs (w_a, w'_a, w_b, w'_b).
    """
    if derivative == 0:
        basis = (1 - 3 * s**2 + 2 * s**3, h * (s - 2 * s**2 + s**3), 3 * s**2 - 2 * s**3, h * (s**3 - s**2))
    elif derivative == 1:
        basis = ((6 * s**2 - 6 * s) / h, 1 - 4 * s + 3 * s**2, (6 * s - 6 * s**2) / h, 3 * s**2 - 2 * s)
    else:
        basis = ((12 * s - 6) / h**2, (6 * s - 4) / h, (6 - 12 * s) / h**2, (6 * s - 2) / h)
    return np.stack(np.broadcast_arrays(*basis), axis=-1)


def _axial_force(structure: BladeStructure, Omega: float, x: np.ndarray) -> np.ndarray:
    """Centrifugal axial force F(x) = Ω² ∫_x^tip μ(ξ) ξ dξ (N), exact for piecewise-linear μ."""
    r, mu = structure.r, structure.mass_density
    slope = np.diff(mu) / np.diff(r)

    # Antiderivative of (μ_i + s (ξ - r_i)) ξ on station interval i, taken from r_i.
    def partial(i: np.ndarray, upper: np.ndarray) -> np.ndarray:
        a = mu[i] - slope[i] * r[i]
        return a * (upper**2 - r[i] ** 2) / 2 + slope[i] * (upper**3 - r[i] ** 3) / 3

    intervals = np.arange(r.size - 1)
    cumulative = np.concatenate(([0.0], np.cumsum(partial(intervals, r[1:]))))
    i = np.clip(np.searchsorted(r, x, side="right") - 1, 0, r.size - 2)
    return Omega**2 * (cumulative[-1] - cumulative[i] - partial(i, x))


def _check_points(x3, tip_radius: float) -> np.ndarray:
    x = np.asarray(x3, dtype=float)
    check_finite("x3", x)
    outside = (x < 0.0) | (x > tip_radius)
    if np.any(outside):
        bad = float(x[outside].flat[0])
        raise InputError(f"x3 = {bad:g} m is outside the allowed range [0, {tip_radius:g}] m (from the hub centre)")
    return x


@dataclass(frozen=True, eq=False)
class EdgewiseMode:
    """First edgewise mode of the rotating blade and its modal quantities for the 2-DOF model.

    Parameters
    ----------
    Omega : float
        Rotor speed the mode was computed at (rad/s).
    m0 : float
        Modal mass ∫ μ Φ² dx3 (kg).
    m1 : float
        First moment ∫ μ x3 Φ dx3 (kg m), x3 from the hub centre.
    m2 : float
        Second moment ∫ μ x3² dx3 (kg m²), x3 from the hub centre.
    k0 : float
        Modal stiffness ∫ EI Φ''² + F Φ'² dx3 (N/m), eq. (15), centrifugal stiffening included.
    eigenvalue : float
        Eigenvalue ω² of the finite-element problem as returned by LAPACK (rad²/s²), kept as a consistency
        check: k0/m0 is the Rayleigh quotient of its eigenvector, equal to it up to round-off (2e-10 relative
        at the default mesh). k0/m0 is the more accurate of the two and the one used for ω0.
    hub_radius, tip_radius : float
        Radii of the blade root and tip from the hub centre (m); the modal integrals run over
        [hub_radius, tip_radius].
    damping_ratio : float
        Structural damping ratio of the mode (-), from the blade data.
    node_r : numpy.ndarray
        Finite-element node radii from the hub centre (m), node_r[0] = hub_radius, node_r[-1] = tip_radius.
    node_phi : numpy.ndarray
        Mode shape at the nodes (-), normalised so that Φ(tip) = 1.
    node_slope : numpy.ndarray
        Mode-shape slope dΦ/dx3 at the nodes (1/m).
    """

    Omega: float
    m0: float
    m1: float
    m2: float
    k0: float
    eigenvalue: float
    hub_radius: float
    tip_radius: float
    damping_ratio: float
    node_r: np.ndarray
    node_phi: np.ndarray
    node_slope: np.ndarray

    def __post_init__(self) -> None:
        check_range("Omega", self.Omega, 0.0, unit="rad/s")
        for name, unit in (("m0", "kg"), ("m2", "kg m^2"), ("k0", "N/m"), ("eigenvalue", "rad^2/s^2")):
            check_range(name, getattr(self, name), 0.0, lo_open=True, unit=unit)
        check_finite("m1", self.m1)
        check_range("hub_radius", self.hub_radius, 0.0, unit="m")
        check_range("tip_radius", self.tip_radius, self.hub_radius, lo_open=True, unit="m")
        check_range("damping_ratio", self.damping_ratio, 0.0, 1.0, hi_open=True, unit="-")
        # k0/m0 > Ω² always: with Φ = 0 at the root, Cauchy–Schwarz gives ∫ F Φ'² >= Ω² ∫ μ Φ², and EI adds
        # to it, so the rotating-frame frequency is real.
        check_range("k0/m0", self.k0 / self.m0, self.Omega**2, lo_open=True, unit="rad^2/s^2 (> Omega^2)")
        arrays = {}
        for name in ("node_r", "node_phi", "node_slope"):
            arr = np.array(getattr(self, name), dtype=float)
            check_finite(name, arr)
            arr.setflags(write=False)
            arrays[name] = arr
            object.__setattr__(self, name, arr)
        r = arrays["node_r"]
        if r.ndim != 1 or r.size < 2 or any(a.shape != r.shape for a in arrays.values()):
            raise InputError("node_r, node_phi, node_slope must be 1-D arrays of equal length >= 2")
        if r[0] != self.hub_radius or r[-1] != self.tip_radius or np.any(np.diff(r) <= 0.0):
            raise InputError("node_r must increase strictly from hub_radius to tip_radius (m)")

    @property
    def omega0(self) -> float:
        """Edgewise angular eigenfrequency √(k0/m0) (rad/s), eq. (16)."""
        return math.sqrt(self.k0 / self.m0)

    @property
    def freq_hz(self) -> float:
        """Edgewise eigenfrequency ω0 / 2π (Hz)."""
        return self.omega0 / (2 * math.pi)

    @property
    def rotating_freq_hz(self) -> float:
        """In-plane frequency in the rotating frame, √(k0/m0 − Ω²) / 2π (Hz).

        This is the 2-DOF model's blade-alone frequency: the −Ω² m0 of its kinetic energy ½ m0 Ω² q²
        (in-plane centrifugal softening) added to eq. (16).
        """
        return math.sqrt(self.k0 / self.m0 - self.Omega**2) / (2 * math.pi)

    def _interpolate(self, x3, derivative: int):
        x = _check_points(x3, self.tip_radius)
        r = self.node_r
        e = np.clip(np.searchsorted(r, x, side="right") - 1, 0, r.size - 2)
        h = r[e + 1] - r[e]
        s = np.clip((x - r[e]) / h, 0.0, 1.0)
        dofs = np.stack((self.node_phi[e], self.node_slope[e], self.node_phi[e + 1], self.node_slope[e + 1]), -1)
        value = np.where(x < self.hub_radius, 0.0, np.sum(_hermite(s, h, derivative) * dofs, axis=-1))
        return float(value) if value.ndim == 0 else value

    def phi(self, x3):
        """Mode shape Φ(x3) (-), Hermite interpolation of the finite-element solution.

        Parameters
        ----------
        x3 : float or array_like
            Radius from the hub centre (m), in [0, tip_radius]; Φ = 0 inside the hub.
        """
        return self._interpolate(x3, 0)

    def phi_slope(self, x3):
        """Mode-shape slope dΦ/dx3 (1/m) at radius `x3` from the hub centre (m); 0 inside the hub."""
        return self._interpolate(x3, 1)


def edgewise_mode(structure: BladeStructure, Omega: float, n_elements: int = DEFAULT_N_ELEMENTS) -> EdgewiseMode:
    """Compute the first edgewise mode of the rotating blade by finite elements.

    Parameters
    ----------
    structure : BladeStructure
        Blade stations (mass per length, edge stiffness, radii).
    Omega : float
        Rotor speed (rad/s), >= 0.
    n_elements : int
        Number of equal-length Hermite cubic elements over the flexible blade, in [1, MAX_N_ELEMENTS].

    Returns
    -------
    EdgewiseMode
        Mode shape (Φ(tip) = 1) and m0, m1, m2, k0 evaluated with it by quadrature of eqs. (13) and (15).
    """
    Omega = check_range("Omega", Omega, 0.0, unit="rad/s")
    try:
        n = operator.index(n_elements)
    except TypeError:
        raise InputError(
            f"n_elements = {n_elements!r} is not an integer; allowed range [1, {MAX_N_ELEMENTS}]"
        ) from None
    n = int(check_range("n_elements", n, 1, MAX_N_ELEMENTS))

    hub, tip = structure.hub_radius, structure.tip_radius
    edges = hub + (tip - hub) * np.arange(n + 1) / n
    edges[-1] = tip  # exact, so that the node list ends on the tip radius
    # Quadrature pieces: elements split at the stations, so that μ and EI are linear on each piece.
    cuts = np.union1d(edges, structure.r)
    a, b = cuts[:-1], cuts[1:]
    x = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * _GAUSS_X
    w = (0.5 * (b - a)[:, None] * _GAUSS_W).ravel()
    x = x.ravel()
    element = np.clip(np.searchsorted(edges, np.repeat(0.5 * (a + b), _GAUSS_X.size), side="right") - 1, 0, n - 1)
    h = edges[element + 1] - edges[element]
    s = (x - edges[element]) / h

    mu = np.interp(x, structure.r, structure.mass_density)
    ei = np.interp(x, structure.r, structure.edge_stiffness)
    force = _axial_force(structure, Omega, x)
    n0, n1, n2 = (_hermite(s, h, d) for d in (0, 1, 2))

    dofs = 2 * element[:, None] + np.arange(4)
    size = 2 * (n + 1)
    mass = np.zeros((size, size))
    stiffness = np.zeros((size, size))
    index = (dofs[:, :, None], dofs[:, None, :])
    np.add.at(mass, index, (w * mu)[:, None, None] * n0[:, :, None] * n0[:, None, :])
    np.add.at(
        stiffness,
        index,
        (w * ei)[:, None, None] * n2[:, :, None] * n2[:, None, :]
        + (w * force)[:, None, None] * n1[:, :, None] * n1[:, None, :],
    )

    # Clamped root: drop the first node's displacement and slope. The pencil is solved as M u = (1/ω²) K u
    # for its largest eigenvalue rather than K u = ω² M u for its smallest: eigh then factorises K, not M,
    # and the round-off in the lowest eigenvalue (measured against the Rayleigh quotient on the NREL blade)
    # drops from 7e-8 to 2e-10 at 64 elements and from 2e-3 to 1e-6 at 1024.
    free = slice(2, None)
    inverse, vectors = scipy.linalg.eigh(mass[free, free], stiffness[free, free], subset_by_index=[size - 3, size - 3])
    u = np.concatenate(([0.0, 0.0], vectors[:, 0]))
    u /= u[-2]  # Φ(tip) = 1

    u_q = u[dofs]
    phi = np.sum(n0 * u_q, axis=1)
    slope = np.sum(n1 * u_q, axis=1)
    curvature = np.sum(n2 * u_q, axis=1)
    return EdgewiseMode(
        Omega=Omega,
        m0=float(np.sum(w * mu * phi**2)),
        m1=float(np.sum(w * mu * x * phi)),
        m2=float(np.sum(w * mu * x**2)),
        k0=float(np.sum(w * (ei * curvature**2 + force * slope**2))),
        eigenvalue=float(1.0 / inverse[0]),
        hub_radius=hub,
        tip_radius=tip,
        damping_ratio=structure.edge_damping_ratio,
        node_r=edges,
        node_phi=u[0::2],
        node_slope=u[1::2],
    )
