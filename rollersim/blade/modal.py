"""Bending modes of a rotating blade (flap and edge) and the modal integrals of the 2-DOF and turbine models.

The blade is an Euler–Bernoulli cantilever, clamped at the blade root (r = hub_radius) and free at the tip,
discretised with the Hermite cubic finite elements of `rollersim.blade.beam`. The eigenproblem is
(K_E + Ω² K_G) u = ω² M u with

* K_E from the bending stiffness EI(r): ElastoDyn EdgStff for the edgewise mode, FlpStff for the flapwise one,
* K_G from the centrifugal axial force F(r) = Ω² ∫_r^tip μ(ξ) ξ dξ, ξ from the hub centre (rotation axis),
* M from the mass per unit length μ(r).

Modelling decisions:

* One stiffness per direction: no flap/edge coupling and no structural twist, matching the paper's single
  edgewise mode Φ(x3) with EI(x3) (eq. 15) and derive/turbine.py (one flap and one edge mode per
  blade, principal axes aligned with the rotor plane).
* The same centrifugal stiffening for both directions. Flap motion is parallel to the rotation axis, so
  (K_E + Ω² K_G) is its whole rotating-frame stiffness. In-plane motion also has the "centrifugal
  softening" −Ω² ∫μΦ²; it belongs to the kinetic energy (½ m0 Ω² q² in the 2-DOF model and in the
  turbine model), not to k0, and it shifts every eigenvalue by −Ω² without changing the mode shape.
  `EdgewiseMode.rotating_freq_hz` and `BladeMode.rotating_freq_hz` add it back for reference.
* No precone, no gravity in the axial force (derive/turbine.py: the gravity part is optional and periodic).
* x3 is measured from the hub centre, and the modal integrals run over the flexible blade, x3 from
  hub_radius to tip_radius (Φ = 0 inside the hub, whose mass is not part of the blade).

The beam finite elements are in `rollersim.blade.beam`. Their public names that were here before issue 14
are still found here for this release, with a `DeprecationWarning` (`__getattr__`).
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg

from rollersim.blade import beam
from rollersim.blade.structure import BladeStructure
from rollersim.core.validation import InputError, check_finite, check_range

#: The public names that moved to `rollersim.blade.beam` (issue 14); `__getattr__` forwards them. This module
#: reaches them as ``beam.<name>`` so that none is bound here and an old ``modal.<name>`` still warns.
_MOVED = ("BeamFE", "DEFAULT_N_ELEMENTS", "MAX_N_ELEMENTS", "beam_fe", "check_n_elements", "tail_integral")


def __getattr__(name: str):
    """A name that moved to `rollersim.blade.beam` (`_MOVED`), with a `DeprecationWarning`."""
    if name in _MOVED:
        warnings.warn(f"{__name__}.{name} moved to {beam.__name__}", DeprecationWarning, stacklevel=2)
        return getattr(beam, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


Direction = Literal["flap", "edge"]
_STIFFNESS_FIELD = {"flap": "flap_stiffness", "edge": "edge_stiffness"}


def _axial_force(structure: BladeStructure, Omega: float, x: np.ndarray) -> np.ndarray:
    """Centrifugal axial force F(x) = Ω² ∫_x^tip μ(ξ) ξ dξ (N), exact for piecewise-linear μ (the paper's eq. 15)."""
    return Omega**2 * beam.tail_integral(structure.r, structure.mass_density, x, 1)


def _check_points(x3, tip_radius: float) -> np.ndarray:
    x = np.asarray(x3, dtype=float)
    check_finite("x3", x)
    outside = (x < 0.0) | (x > tip_radius)
    if np.any(outside):
        bad = float(x[outside].flat[0])
        raise InputError(f"x3 = {bad:g} m is outside the allowed range [0, {tip_radius:g}] m (from the hub centre)")
    return x


def _blade_fe(structure: BladeStructure, direction: Direction, n_elements: int) -> beam.BeamFE:
    """Blade matrices for one bending direction; `geometric` is K_G per Ω² (axial force F/Ω², kg m)."""
    return beam.beam_fe(
        structure.r,
        structure.mass_density,
        getattr(structure, _STIFFNESS_FIELD[direction]),
        structure.hub_radius,
        structure.tip_radius,
        n_elements,
        axial=lambda x: _axial_force(structure, 1.0, x),
    )


def _first_clamped_mode(mass: np.ndarray, stiffness: np.ndarray) -> tuple[np.ndarray, float]:
    """Lowest mode of the beam clamped at node 0: (nodal vector with w(free end) = 1, eigenvalue ω²)."""
    size = mass.shape[0]
    # Clamped root: drop the first node's displacement and slope. The pencil is solved as M u = (1/ω²) K u
    # for its largest eigenvalue rather than K u = ω² M u for its smallest: eigh then factorises K, not M,
    # and the round-off in the lowest eigenvalue (measured against the Rayleigh quotient on the NREL blade)
    # drops from 7e-8 to 2e-10 at 64 elements and from 2e-3 to 1e-6 at 1024.
    free = slice(2, None)
    inverse, vectors = scipy.linalg.eigh(mass[free, free], stiffness[free, free], subset_by_index=[size - 3, size - 3])
    u = np.concatenate(([0.0, 0.0], vectors[:, 0]))
    u /= u[-2]  # Φ(tip) = 1
    return u, float(1.0 / inverse[0])


def _interpolate(node_r, node_phi, node_slope, hub_radius: float, tip_radius: float, x3, derivative: int):
    """Hermite interpolation of a nodal mode shape (derivative 0) or its slope (1) at radii `x3` (m)."""
    x = _check_points(x3, tip_radius)
    e = np.clip(np.searchsorted(node_r, x, side="right") - 1, 0, node_r.size - 2)
    h = node_r[e + 1] - node_r[e]
    s = np.clip((x - node_r[e]) / h, 0.0, 1.0)
    dofs = np.stack((node_phi[e], node_slope[e], node_phi[e + 1], node_slope[e + 1]), -1)
    value = np.where(x < hub_radius, 0.0, np.sum(beam.hermite(s, h, derivative) * dofs, axis=-1))
    return float(value) if value.ndim == 0 else value


def _check_nodes(obj) -> None:
    """Freeze and check node_r, node_phi, node_slope of a mode dataclass in place."""
    arrays = {}
    for name in ("node_r", "node_phi", "node_slope"):
        arr = np.array(getattr(obj, name), dtype=float)
        check_finite(name, arr)
        arr.setflags(write=False)
        arrays[name] = arr
        object.__setattr__(obj, name, arr)
    r = arrays["node_r"]
    if r.ndim != 1 or r.size < 2 or any(a.shape != r.shape for a in arrays.values()):
        raise InputError("node_r, node_phi, node_slope must be 1-D arrays of equal length >= 2")
    if r[0] != obj.hub_radius or r[-1] != obj.tip_radius or np.any(np.diff(r) <= 0.0):
        raise InputError("node_r must increase strictly from hub_radius to tip_radius (m)")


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
        _check_nodes(self)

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
        return _interpolate(
            self.node_r, self.node_phi, self.node_slope, self.hub_radius, self.tip_radius, x3, derivative
        )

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


def edgewise_mode(structure: BladeStructure, Omega: float, n_elements: int = beam.DEFAULT_N_ELEMENTS) -> EdgewiseMode:
    """Compute the first edgewise mode of the rotating blade by finite elements.

    Parameters
    ----------
    structure : BladeStructure
        Blade stations (mass per length, edge stiffness, radii).
    Omega : float
        Rotor speed (rad/s), >= 0.
    n_elements : int
        Number of equal-length Hermite cubic elements over the flexible blade, in [1, `beam.MAX_N_ELEMENTS`].

    Returns
    -------
    EdgewiseMode
        Mode shape (Φ(tip) = 1) and m0, m1, m2, k0 evaluated with it by quadrature of eqs. (13) and (15).
    """
    mode = blade_mode(structure, Omega, "edge", n_elements)
    return EdgewiseMode(
        Omega=mode.Omega,
        m0=mode.mass,
        m1=mode.rotor_moment,
        m2=blade_mass_integrals(structure).second_moment,
        k0=mode.stiffness,
        eigenvalue=mode.eigenvalue,
        hub_radius=mode.hub_radius,
        tip_radius=mode.tip_radius,
        damping_ratio=mode.damping_ratio,
        node_r=mode.node_r,
        node_phi=mode.node_phi,
        node_slope=mode.node_slope,
    )


@dataclass(frozen=True, eq=False)
class BladeMode:
    """First flapwise or edgewise mode of the rotating blade and the modal integrals of the turbine model.

    The notation of derive/turbine.py: m = ∫μΦ², S = ∫μΦ, S1 = ∫μ r Φ, k = ∫EIΦ''² and the
    centrifugal part Ω² k_G with k_G = ∫ [∫_r^tip μ(ξ) ξ dξ] Φ'² dr (§4.2). All integrals run over the
    flexible blade with r from the hub centre; Φ(tip) = 1, so the modal coordinate is the tip deflection.

    Parameters
    ----------
    direction : {"flap", "edge"}
        Out-of-plane (FlpStff) or in-plane (EdgStff) bending.
    Omega : float
        Rotor speed the mode shape was computed at (rad/s).
    mass : float
        Modal mass m = ∫ μ Φ² dr (kg).
    first_moment : float
        S = ∫ μ Φ dr (kg): couples the mode to a translation of the hub.
    rotor_moment : float
        S1 = ∫ μ r Φ dr (kg m): couples the mode to a rotation about the hub centre.
    elastic_stiffness : float
        k_E = ∫ EI Φ''² dr (N/m).
    centrifugal_stiffness : float
        k_G = ∫ F̂ Φ'² dr (kg) with F̂(r) = ∫_r^tip μ ξ dξ; the stiffening at spin rate Ω is Ω² k_G (N/m).
        Integrating by parts, k_G = ∫ μ r w dr with the foreshortening w(r) = ∫_root^r Φ'² dξ (`foreshortening`).
    gravity_stiffness : float
        ∫ μ w dr = ∫ [∫_r^tip μ dξ] Φ'² dr (kg/m): the axial-gravity counterpart of k_G, ∝ g cos ψ.
    eigenvalue : float
        LAPACK eigenvalue of (K_E + Ω² K_G) u = ω² M u (rad²/s²), kept as a consistency check: the
        Rayleigh quotient (k_E + Ω² k_G)/m equals it up to round-off and is the more accurate value.
    hub_radius, tip_radius : float
        Radii of the blade root and tip from the hub centre (m).
    damping_ratio : float
        Structural damping ratio of the mode (-).
    node_r, node_phi, node_slope : numpy.ndarray
        Finite-element node radii (m), mode shape (-) and slope (1/m) at the nodes.
    """

    direction: Direction
    Omega: float
    mass: float
    first_moment: float
    rotor_moment: float
    elastic_stiffness: float
    centrifugal_stiffness: float
    gravity_stiffness: float
    eigenvalue: float
    hub_radius: float
    tip_radius: float
    damping_ratio: float
    node_r: np.ndarray
    node_phi: np.ndarray
    node_slope: np.ndarray

    def __post_init__(self) -> None:
        if self.direction not in _STIFFNESS_FIELD:
            raise InputError(f"direction = {self.direction!r}; allowed: 'flap', 'edge'")
        check_range("Omega", self.Omega, 0.0, unit="rad/s")
        for name, unit in (("mass", "kg"), ("elastic_stiffness", "N/m"), ("eigenvalue", "rad^2/s^2")):
            check_range(name, getattr(self, name), 0.0, lo_open=True, unit=unit)
        check_range("centrifugal_stiffness", self.centrifugal_stiffness, 0.0, unit="kg")
        check_range("gravity_stiffness", self.gravity_stiffness, 0.0, unit="kg/m")
        check_finite("first_moment", self.first_moment)
        check_finite("rotor_moment", self.rotor_moment)
        check_range("hub_radius", self.hub_radius, 0.0, unit="m")
        check_range("tip_radius", self.tip_radius, self.hub_radius, lo_open=True, unit="m")
        check_range("damping_ratio", self.damping_ratio, 0.0, 1.0, hi_open=True, unit="-")
        _check_nodes(self)

    def stiffness_at(self, Omega: float) -> float:
        """Modal stiffness k_E + Ω² k_G (N/m) at spin rate `Omega` (rad/s), with this mode's shape."""
        return self.elastic_stiffness + Omega**2 * self.centrifugal_stiffness

    @property
    def stiffness(self) -> float:
        """Modal stiffness k_E + Ω² k_G (N/m) at the rotor speed the mode was computed at."""
        return self.stiffness_at(self.Omega)

    @property
    def omega(self) -> float:
        """√((k_E + Ω² k_G)/m) (rad/s): the eq. (16) frequency, without the in-plane softening."""
        return math.sqrt(self.stiffness / self.mass)

    @property
    def freq_hz(self) -> float:
        """`omega` / 2π (Hz)."""
        return self.omega / (2 * math.pi)

    @property
    def rotating_freq_hz(self) -> float:
        """Blade-alone frequency in the rotating frame (Hz): edge √(k/m − Ω²)/2π, flap √(k/m)/2π."""
        softening = self.Omega**2 if self.direction == "edge" else 0.0
        return math.sqrt(self.stiffness / self.mass - softening) / (2 * math.pi)

    @property
    def damping(self) -> float:
        """Modal viscous damping 2 ζ √(k m) (N s/m), as c0 = 2 ζ0 m0 ω0 of the 2-DOF model (below eq. 20)."""
        return 2 * self.damping_ratio * math.sqrt(self.stiffness * self.mass)

    def foreshortening(self, x3):
        """w(x3) = ∫_root^x3 Φ'(ξ)² dξ (1/m) at radii `x3` (m): the axial shortening per q² is ½ w (interface §frames).

        Φ' is quadratic on each element, so 3-point Gauss quadrature per element is exact.
        """
        x = _check_points(x3, self.tip_radius)
        r = self.node_r
        gauss_x, gauss_w = np.polynomial.legendre.leggauss(3)

        def from_node(e: np.ndarray, upper: np.ndarray) -> np.ndarray:
            half = 0.5 * (upper - r[e])[..., None]
            points = r[e][..., None] + half * (gauss_x + 1.0)
            slope = _interpolate(r, self.node_phi, self.node_slope, self.hub_radius, self.tip_radius, points, 1)
            return np.sum(half * gauss_w * slope**2, axis=-1)

        elements = np.arange(r.size - 1)
        at_nodes = np.concatenate(([0.0], np.cumsum(from_node(elements, r[1:]))))
        e = np.clip(np.searchsorted(r, x, side="right") - 1, 0, r.size - 2)
        inside = np.clip(x, self.hub_radius, None)
        value = np.where(x < self.hub_radius, 0.0, at_nodes[e] + from_node(e, inside))
        return float(value) if value.ndim == 0 else value

    def phi(self, x3):
        """Mode shape Φ(x3) (-) at radii `x3` from the hub centre (m), in [0, tip_radius]; 0 inside the hub."""
        return _interpolate(self.node_r, self.node_phi, self.node_slope, self.hub_radius, self.tip_radius, x3, 0)

    def phi_slope(self, x3):
        """Mode-shape slope dΦ/dx3 (1/m) at radii `x3` from the hub centre (m); 0 inside the hub."""
        return _interpolate(self.node_r, self.node_phi, self.node_slope, self.hub_radius, self.tip_radius, x3, 1)


# Once per (blade, Ω, direction, mesh, ζ) in a process: a turbine run, its checks and the 2-DOF blade of the same
# turbine ask for the same modes (each an eigenproblem of some 0.2 s); the modes are frozen and never modified.
@functools.lru_cache(maxsize=64)
def blade_mode(
    structure: BladeStructure,
    Omega: float,
    direction: Direction,
    n_elements: int = beam.DEFAULT_N_ELEMENTS,
    damping_ratio: float | None = None,
) -> BladeMode:
    """Compute the first flapwise or edgewise mode of the blade spinning at `Omega` by finite elements.

    The centrifugal stiffening is that of the actual rotor speed: it enters the eigenproblem, so the mode
    shape, and with it every modal integral, belongs to `Omega` (ElastoDyn's theory).

    Parameters
    ----------
    structure : BladeStructure
        Blade stations.
    Omega : float
        Rotor speed (rad/s), >= 0.
    direction : {"flap", "edge"}
        Bending direction: FlpStff or EdgStff.
    n_elements : int
        Number of equal-length Hermite cubic elements over the flexible blade, in [1, `beam.MAX_N_ELEMENTS`].
    damping_ratio : float, optional
        Structural damping ratio (-); by default the blade's edge_damping_ratio for "edge". It is required
        for "flap", since `BladeStructure` carries only the edgewise ratio (ElastoDyn BldFlDmp(1) is read
        into `rollersim.turbine.structure.TurbineStructure`).

    Returns
    -------
    BladeMode
    """
    if direction not in _STIFFNESS_FIELD:
        raise InputError(f"direction = {direction!r}; allowed: 'flap', 'edge'")
    Omega = check_range("Omega", Omega, 0.0, unit="rad/s")
    if damping_ratio is None:
        if direction == "flap":
            raise InputError("damping_ratio is required for the flap mode; allowed range [0, 1)")
        damping_ratio = structure.edge_damping_ratio
    fe = _blade_fe(structure, direction, n_elements)
    u, eigenvalue = _first_clamped_mode(fe.mass, fe.elastic + Omega**2 * fe.geometric)
    phi, slope, curvature = fe.field(u)
    w, mu = fe.w, fe.mu
    return BladeMode(
        direction=direction,
        Omega=Omega,
        mass=float(np.sum(w * mu * phi**2)),
        first_moment=float(np.sum(w * mu * phi)),
        rotor_moment=float(np.sum(w * mu * fe.x * phi)),
        elastic_stiffness=float(np.sum(w * fe.ei * curvature**2)),
        centrifugal_stiffness=float(np.sum(w * fe.axial * slope**2)),
        gravity_stiffness=float(
            np.sum(w * beam.tail_integral(structure.r, structure.mass_density, fe.x, 0) * slope**2)
        ),
        eigenvalue=eigenvalue,
        hub_radius=structure.hub_radius,
        tip_radius=structure.tip_radius,
        damping_ratio=check_range("damping_ratio", damping_ratio, 0.0, 1.0, hi_open=True),
        node_r=fe.nodes,
        node_phi=u[0::2],
        node_slope=u[1::2],
    )


def cross_modal_mass(structure: BladeStructure, a: BladeMode, b: BladeMode) -> float:
    """∫ μ Φ_a Φ_b dr (kg) of two modes computed on the same mesh (e.g. ∫μΦ_fΦ_e of the turbine model).

    The quadrature is that of the modes' own mesh, exact for the piecewise-polynomial integrand.
    """
    if a.node_r.shape != b.node_r.shape or np.any(a.node_r != b.node_r):
        raise InputError("the two modes must share one finite-element mesh (same n_elements)")
    fe = _blade_fe(structure, a.direction, a.node_r.size - 1)
    return float(np.sum(fe.w * fe.mu * a.phi(fe.x) * b.phi(fe.x)))


def twist_at(structure: BladeStructure, x3) -> np.ndarray:
    """Structural twist StrcTwst (rad, positive to feather like the pitch) at `x3` (m from the hub centre).

    Linear between the stations, as every distributed property of the blade file (ElastoDyn interpolates its
    blade input stations linearly); the root value below the hub radius.
    """
    x = _check_points(x3, structure.tip_radius)
    return np.radians(np.interp(x, structure.r, structure.twist_deg))


def twisted_integrals(structure: BladeStructure, flap: BladeMode, edge: BladeMode) -> dict[str, float]:
    """The modes' span integrals weighted by the structural twist, for the pitched, twisted modes of the turbine.

    With tw(r) the twist (`twist_at`): Sf_c, Sf_s = ∫μΦ_f cos tw, ∫μΦ_f sin tw (kg); Se_c, Se_s the same with
    Φ_e; Sf1_c, Sf1_s, Se1_c, Se1_s with an extra factor r (kg m); Cff2, Sff2 = ∫μΦ_f² cos 2tw, ∫μΦ_f² sin 2tw;
    Cee2, See2 with Φ_e²; Cfe2, Sfe2 with Φ_fΦ_e (kg). The names are the parameters of derive/turbine.py
    (flap along the section's flapwise principal axis, edge along its edgewise one, both turned by pitch + tw
    as in ElastoDyn). Quadrature of the modes' own mesh, as the other modal integrals.
    """
    if flap.node_r.shape != edge.node_r.shape or np.any(flap.node_r != edge.node_r):
        raise InputError("the two modes must share one finite-element mesh (same n_elements)")
    fe = _blade_fe(structure, flap.direction, flap.node_r.size - 1)
    wmu, r = fe.w * fe.mu, fe.x
    tw = twist_at(structure, r)
    pf, pe = flap.phi(r), edge.phi(r)
    c, s, c2, s2 = np.cos(tw), np.sin(tw), np.cos(2 * tw), np.sin(2 * tw)
    terms = {
        "Sf_c": pf * c,
        "Sf_s": pf * s,
        "Se_c": pe * c,
        "Se_s": pe * s,
        "Sf1_c": r * pf * c,
        "Sf1_s": r * pf * s,
        "Se1_c": r * pe * c,
        "Se1_s": r * pe * s,
        "Cff2": pf * pf * c2,
        "Sff2": pf * pf * s2,
        "Cee2": pe * pe * c2,
        "See2": pe * pe * s2,
        "Cfe2": pf * pe * c2,
        "Sfe2": pf * pe * s2,
    }
    return {name: float(np.sum(wmu * g)) for name, g in terms.items()}


@dataclass(frozen=True)
class BladeMassIntegrals:
    """Rigid-body mass integrals of one blade, r from the hub centre (m_b, S_b1, J_b of derive/turbine.py).

    Attributes
    ----------
    mass : float
        m_b = ∫ μ dr (kg).
    first_moment : float
        S_b1 = ∫ μ r dr (kg m).
    second_moment : float
        J_b = ∫ μ r² dr (kg m²): the blade's inertia about the rotor axis (no precone).
    hub_radius : float
        Blade root radius (m), for the moments about the root.
    """

    mass: float
    first_moment: float
    second_moment: float
    hub_radius: float

    @property
    def root_first_moment(self) -> float:
        """∫ μ (r − r_h) dr (kg m): the first moment about the blade root."""
        return self.first_moment - self.hub_radius * self.mass

    @property
    def root_second_moment(self) -> float:
        """∫ μ (r − r_h)² dr (kg m²): the second moment about the blade root."""
        h = self.hub_radius
        return self.second_moment - 2 * h * self.first_moment + h**2 * self.mass


def blade_mass_integrals(structure: BladeStructure) -> BladeMassIntegrals:
    """∫μ, ∫μr, ∫μr² over the flexible blade, exact for piecewise-linear μ (ElastoDyn's theory)."""
    start = np.array(structure.hub_radius)
    m, s1, j = (float(beam.tail_integral(structure.r, structure.mass_density, start, p)) for p in (0, 1, 2))
    return BladeMassIntegrals(mass=m, first_moment=s1, second_moment=j, hub_radius=structure.hub_radius)
