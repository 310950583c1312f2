"""Frozen homogeneous isotropic turbulence on a rotor-plane grid, streamed in time by a separable AR(1).

The model (Zhang et al. 2014, Section 4: "a first-order AR model" filtering white noise on
a grid in the rotor plane, Taylor frozen turbulence convected at V0, intensity I = σu/V0):

    u_{n+1} = a u_n + √(1 − a²) L0 ε_n,   a = exp(−V0 Δt / L),   L0 L0ᵀ = G,   u = V0 + σu · u_unit

at every grid point, where G is the lateral (zero time lag) correlation matrix of the longitudinal component
between the grid points and ε_n ~ N(0, I). The space–time correlation is separable,

    ρ(Δy, Δz, τ) = g(√(Δy² + Δz²)) · exp(−V0 |τ| / L),

with g the lateral correlation function of the chosen isotropic covariance. With the **exponential**
isotropic covariance (the default), exp(−V0 |τ| / L) is exactly its longitudinal correlation f(V0 τ) under
Taylor's hypothesis, so the model is exact along the wind and at zero lag across it. This is why it is the
default: it is the only family for which "first-order AR" is literally the covariance model. The von Kármán
option changes G only; the temporal part stays exponential. The full-matrix AR(1) is not
offered: with an isotropic covariance the smooth spatial modes get eigenvalues of A near 1, which gives
spurious long memory.

Reproducibility: the innovations are drawn from ``numpy.random.Generator(PCG64(seed))`` in fixed pages of
`PAGE` time steps, and every page is computed with the same array shapes. A record is therefore the same bit
for bit whatever block size it is streamed in, and a shorter record is a prefix of a longer one (same
machine and BLAS; another BLAS may round differently).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from typing import Literal

import numpy as np
import scipy.linalg
import scipy.linalg.blas
import scipy.signal
import scipy.spatial.distance
import scipy.special

from rollersim.core.validation import InputError, as_written, check_memory, check_range

Covariance = Literal["exponential", "von_karman"]
COVARIANCES: tuple[str, ...] = ("exponential", "von_karman")

#: Time steps per page of innovations: the unit of the random stream and of the arithmetic (see the module doc).
PAGE = 256
#: Default integral length scale (m): 3.5 Λ1 with Λ1 = 42 m above 60 m hub height, the IEC 61400-1 scale of its
#: von Kármán isotropic model. The paper does not state L.
L_DEFAULT = 147.0
#: Integral scale of the von Kármán f(r) per unit of its scale parameter: ∫₀^∞ f dr = (Γ(5/6) √π / Γ(1/3)) L_p
#: (the Mellin integral of ξ^{1/3} K_{1/3}).
VON_KARMAN_INTEGRAL = scipy.special.gamma(5 / 6) * math.sqrt(math.pi) / scipy.special.gamma(1 / 3)


def _check_int(name: str, value, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise InputError(f"{name} = {as_written(value)} must be an integer in the allowed range [{lo}, inf)")
    if value < lo:
        raise InputError(f"{name} = {value} is outside the allowed range [{lo}, inf)")
    return int(value)


@dataclass(frozen=True)
class Grid:
    """A uniform grid in the rotor plane (inertial X2 lateral = y, X3 vertical = z), centred on the hub.

    Attributes
    ----------
    ny, nz : int
        Number of points across (y) and up (z), each ≥ 2.
    width, height : float
        Extent in y and z (m); the points run from −width/2 to width/2 and from z_hub − height/2 to
        z_hub + height/2.
    z_hub : float
        Height of the grid centre (the hub) above the ground (m); the grid must stay above the ground.

    Notes
    -----
    The default (29 × 29 points over 140 m × 140 m, 5 m spacing, z_hub = 90 m) covers the NREL 5 MW rotor
    (R = 63 m) with 7 m to spare for the tower-top motion. The spacing matters because
    bilinear interpolation in a coarser grid smooths the field (≈ 7 % σ loss at 12.6 m spacing).
    """

    ny: int = 29
    nz: int = 29
    width: float = 140.0
    height: float = 140.0
    z_hub: float = 90.0

    def __post_init__(self) -> None:
        _check_int("grid.ny", self.ny, 2)
        _check_int("grid.nz", self.nz, 2)
        check_range("grid.width", self.width, 0, lo_open=True, hi_open=True, unit="m")
        check_range("grid.height", self.height, 0, lo_open=True, hi_open=True, unit="m")
        # TurbSim's rule too: the grid bottom z_hub − height/2 must not be below the ground.
        check_range("grid.z_hub", self.z_hub, self.height / 2, hi_open=True, unit="m")

    @classmethod
    def rotor(cls, radius: float = 63.0, hub_height: float = 90.0, spacing: float = 5.0, margin: float = 7.0) -> Grid:
        """The square grid covering a rotor of `radius` (m) plus `margin` (m), at most `spacing` (m) apart."""
        check_range("grid.radius", radius, 0, lo_open=True, hi_open=True, unit="m")
        check_range("grid.spacing", spacing, 0, lo_open=True, hi_open=True, unit="m")
        check_range("grid.margin", margin, 0, hi_open=True, unit="m")
        extent = 2 * (radius + margin)
        n = math.ceil(extent / spacing - 1e-9) + 1
        return cls(ny=n, nz=n, width=extent, height=extent, z_hub=hub_height)

    @property
    def y(self) -> np.ndarray:
        """Lateral coordinates (m), increasing."""
        return np.linspace(-self.width / 2, self.width / 2, self.ny)

    @property
    def z(self) -> np.ndarray:
        """Heights above the ground (m), increasing."""
        return np.linspace(self.z_hub - self.height / 2, self.z_hub + self.height / 2, self.nz)

    @property
    def dy(self) -> float:
        """Lateral spacing (m)."""
        return self.width / (self.ny - 1)

    @property
    def dz(self) -> float:
        """Vertical spacing (m)."""
        return self.height / (self.nz - 1)

    @property
    def n_points(self) -> int:
        """Number of grid points, ny · nz."""
        return self.ny * self.nz

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """(y, z) of every grid point (m), flattened in the order of a (ny, nz) plane's C-order ravel."""
        yy, zz = np.meshgrid(self.y, self.z, indexing="ij")
        return yy.ravel(), zz.ravel()

    def check_inside(self, y, z, what: str = "point") -> None:
        """Raise `InputError` if any (y, z) (m) lies outside the grid, naming the first one and the extents."""
        y = np.asarray(y, dtype=float)
        z = np.asarray(z, dtype=float)
        tol = 1e-9 * max(self.width, self.height)
        out = (np.abs(y) > self.width / 2 + tol) | (np.abs(z - self.z_hub) > self.height / 2 + tol)
        if np.any(out):
            i = np.unravel_index(int(np.flatnonzero(out.ravel())[0]), out.shape) if out.ndim else ()
            yb, zb = np.broadcast_to(y, out.shape)[i], np.broadcast_to(z, out.shape)[i]
            raise InputError(
                f"{what} at y = {yb:.3f} m, z = {zb:.3f} m is outside the wind grid "
                f"y in [{-self.width / 2:g}, {self.width / 2:g}] m, z in [{self.z[0]:g}, {self.z[-1]:g}] m: "
                "widen the grid (grid.width, grid.height) or check the positions"
            )


def lateral_correlation(
    rho, L: float, covariance: Covariance = "exponential", *, overwrite_rho: bool = False
) -> np.ndarray:
    """Correlation g(ρ) of the longitudinal component between two points a distance ρ apart across the wind.

    Parameters
    ----------
    rho : array_like
        Separation in the rotor plane (m), ≥ 0.
    L : float
        Integral length scale (m): ∫₀^∞ f(r) dr = L for both families.
    covariance : {"exponential", "von_karman"}
        ``"exponential"``: f = e^{−r/L}, g = (1 − r/(2L)) e^{−r/L}. ``"von_karman"``:
        g = (2^{2/3}/Γ(1/3)) ξ^{1/3} [K_{1/3}(ξ) − (ξ/2) K_{2/3}(ξ)], ξ = r/L_p, L_p = L / 0.7468.
    overwrite_rho : bool
        Reuse the float64 array `rho` as scratch (the exponential family then needs one more array of its
        size instead of three: the grid's n² matrices dominate the memory).

    Returns
    -------
    numpy.ndarray
        g(ρ) (-), 1 at ρ = 0.

    Notes
    -----
    Isotropy gives g = f + (r/2) f′ for the component normal to the separation (von Kármán & Howarth 1938). Across the
    rotor plane the separation is normal to u, so g is the whole lateral correlation.
    """
    rho = np.asarray(rho, dtype=float)
    if covariance == "exponential":
        x = rho if overwrite_rho else rho.copy()
        x /= L
        g = np.negative(x, out=np.empty_like(x))
        np.exp(g, out=g)
        x *= -0.5
        x += 1
        g *= x
        return g
    if covariance == "von_karman":
        xi = rho / (L / VON_KARMAN_INTEGRAL)
        safe = np.where(xi > 0, xi, 1.0)
        c = 2 ** (2 / 3) / scipy.special.gamma(1 / 3)
        g = c * safe ** (1 / 3) * (scipy.special.kv(1 / 3, safe) - safe / 2 * scipy.special.kv(2 / 3, safe))
        return np.where(xi > 0, g, 1.0)
    raise InputError(f"turbulence.covariance = {covariance!r}; allowed: {', '.join(map(repr, COVARIANCES))}")


@dataclass(frozen=True)
class Turbulence:
    """A turbulent wind record: the parameters that define it, bit for bit, with the seed.

    Attributes
    ----------
    V0 : float
        Mean wind speed (m/s), > 0; also the Taylor convection speed.
    I : float
        Turbulence intensity σu / V0 (-), in [0, 1].
    L : float
        Integral length scale (m), > 0 (default `L_DEFAULT`).
    covariance : {"exponential", "von_karman"}
        Isotropic covariance family of the lateral correlation (see `lateral_correlation`).
    grid : Grid
        The rotor-plane grid.
    dt : float
        Time step of the field (s), > 0. AR(1) is the exact sampling of the exponential correlation at any
        step; 0.05 s resolves the edgewise frequency (1.1 Hz) with a Nyquist frequency of 10 Hz.
    duration : float
        Length of the record (s), ≥ dt; the planes are at t = 0, dt, …, n_steps·dt ≥ duration.
    seed : int
        Seed of ``numpy.random.PCG64``, ≥ 0.
    """

    V0: float
    I: float  # noqa: E741  (the paper's and the CLI's name of the intensity)
    L: float = L_DEFAULT
    covariance: Covariance = "exponential"
    grid: Grid = field(default_factory=Grid)
    dt: float = 0.05
    duration: float = 600.0
    seed: int = 0

    def __post_init__(self) -> None:
        check_range("turbulence.V0", self.V0, 0, lo_open=True, hi_open=True, unit="m/s")
        check_range("turbulence.I", self.I, 0, 1)
        check_range("turbulence.L", self.L, 0, lo_open=True, hi_open=True, unit="m")
        if self.covariance not in COVARIANCES:
            raise InputError(
                f"turbulence.covariance = {self.covariance!r}; allowed: {', '.join(map(repr, COVARIANCES))}"
            )
        if not isinstance(self.grid, Grid):
            raise InputError(f"turbulence.grid must be a Grid, got {type(self.grid).__name__}")
        check_range("turbulence.dt", self.dt, 0, lo_open=True, hi_open=True, unit="s")
        check_range("turbulence.duration", self.duration, self.dt, hi_open=True, unit="s")
        _check_int("turbulence.seed", self.seed, 0)

    @property
    def sigma(self) -> float:
        """σu = I V0 (m/s)."""
        return self.I * self.V0

    @property
    def a(self) -> float:
        """AR(1) coefficient exp(−V0 dt / L) (-) (Zhang et al. 2014, Section 4)."""
        return math.exp(-self.V0 * self.dt / self.L)

    @property
    def n_planes(self) -> int:
        """Number of planes in the record: t = 0 … ≥ duration."""
        return math.ceil(self.duration / self.dt - 1e-9) + 1

    @property
    def t(self) -> np.ndarray:
        """Times of the planes (s)."""
        return np.arange(self.n_planes) * self.dt

    def attrs(self) -> dict:
        """The parameters as a flat dict (grid fields prefixed ``grid_``), for file attributes and hashes."""
        d = asdict(self)
        grid = d.pop("grid")
        return d | {f"grid_{k}": v for k, v in grid.items()}

    def temporal_correlation(self, tau) -> np.ndarray:
        """Correlation of u at one point over a time lag `tau` (s): exp(−V0 |τ| / L) (-)."""
        return np.exp(-self.V0 * np.abs(np.asarray(tau, dtype=float)) / self.L)

    def correlation_matrix(self) -> np.ndarray:
        """G: the zero-lag correlation between all grid points (n_points × n_points, order of `Grid.points`)."""
        pts = np.column_stack(self.grid.points())
        return lateral_correlation(scipy.spatial.distance.cdist(pts, pts), self.L, self.covariance, overwrite_rho=True)

    def memory_bytes(self, block: int = PAGE) -> float:
        """Estimated peak memory of streaming this record in blocks of `block` planes (bytes)."""
        n = self.grid.n_points
        # Two n × n arrays while G is built (then G is factorised in place); 4 page-sized arrays; the block.
        return 8.0 * (2 * n * n + 4 * PAGE * n + 2 * block * n)

    def factor(self) -> np.ndarray:
        """Lower Cholesky factor L0 of `correlation_matrix` (L0 L0ᵀ = G)."""
        n = self.grid.n_points
        check_memory(
            f"the wind grid of {self.grid.ny} x {self.grid.nz} points",
            self.memory_bytes(),
            "use fewer grid points (grid.ny, grid.nz)",
        )
        try:
            # G is symmetric, so its transpose is the same matrix in Fortran order: LAPACK factorises it in place.
            return scipy.linalg.cholesky(self.correlation_matrix().T, lower=True, overwrite_a=True, check_finite=False)
        except np.linalg.LinAlgError as exc:
            raise InputError(
                f"the lateral correlation matrix of the {n}-point grid is not positive definite to working "
                f"precision ({exc}): use a coarser grid (grid.ny, grid.nz) or a shorter turbulence.L"
            ) from exc

    def _pages(self) -> Iterator[np.ndarray]:
        """Unit-variance fluctuation pages of `PAGE` planes each, (PAGE, n_points), forever."""
        L0 = self.factor()
        rng = np.random.Generator(np.random.PCG64(self.seed))
        a = self.a
        b = math.sqrt(1 - a * a)
        n = self.grid.n_points
        x_prev = None
        while True:
            # η = ε L0ᵀ, computed as (L0 εᵀ)ᵀ by the triangular BLAS product: half the flops of a full one,
            # and εᵀ is already in Fortran order, so nothing is copied.
            eta = scipy.linalg.blas.dtrmm(1.0, L0, rng.standard_normal((PAGE, n)).T, lower=1, overwrite_b=1).T
            # x_n = a x_{n−1} + √(1−a²) η_n; lfilter's state zi is a x_{−1}. On the first page it is chosen so
            # that x_0 = η_0 = L0 ε_0: the stationary distribution from the first plane, no spin-up (Zhang et al.
            # 2014, Section 4).
            zi = ((1 - b) * eta[0] if x_prev is None else a * x_prev)[None, :]
            x, _ = scipy.signal.lfilter([b], [1.0, -a], eta, axis=0, zi=zi)
            x_prev = x[-1]
            yield x

    def blocks(self, block: int = PAGE) -> Iterator[tuple[int, np.ndarray]]:
        """Stream the record in blocks of planes.

        Parameters
        ----------
        block : int
            Planes per block (≥ 1); the last block may be shorter. The values do not depend on it.

        Yields
        ------
        start : int
            Index of the block's first plane (its time is start · dt).
        u : numpy.ndarray
            The longitudinal wind speed V0 + u′ (m/s), shape (n, ny, nz).
        """
        block = _check_int("block", block, 1)
        total = self.n_planes
        check_memory(
            f"blocks of {min(block, total)} planes of {self.grid.ny} x {self.grid.nz} points",
            self.memory_bytes(min(block, total)),
            "use smaller blocks or fewer grid points",
        )
        shape = (self.grid.ny, self.grid.nz)
        buf: list[np.ndarray] = []
        held = 0
        start = 0
        pages = self._pages() if self.sigma > 0 else None
        while start < total:
            want = min(block, total - start)
            while held < want:
                page = next(pages) if pages is not None else np.zeros((PAGE, self.grid.n_points))
                buf.append(page)
                held += PAGE
            joined = np.concatenate(buf) if len(buf) > 1 else buf[0]
            out, rest = joined[:want], joined[want:]
            buf, held = ([rest], len(rest)) if len(rest) else ([], 0)
            yield start, (self.V0 + self.sigma * out).reshape((want, *shape))
            start += want

    def generate(self) -> np.ndarray:
        """The whole record in memory, (n_planes, ny, nz) (m/s); for short records and tests.

        Streaming (`blocks`, `rollersim.wind.sampling.FieldStream`) keeps the memory bounded instead.
        """
        check_memory(
            f"the {self.duration:g}-s wind record on {self.grid.ny} x {self.grid.nz} points",
            8.0 * self.n_planes * self.grid.n_points + self.memory_bytes(),
            "stream it with Turbulence.blocks instead",
        )
        return np.concatenate([u for _, u in self.blocks()])
