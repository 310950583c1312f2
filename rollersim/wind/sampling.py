"""Rotational sampling: the wind seen by points moving in the rotor plane, by interpolation in the grid.

Bilinear interpolation in (y, z) and linear in time between the two bracketing planes (InflowWind's full-field
interpolation). Taylor's
hypothesis makes the plane at time t the field at the rotor; the small downwind motion of a blade point
(tower top, flap) is not turned into a time shift (0.5 m at 15 m/s is 0.03 s, a hundredth of the
correlation time L/V0 ≈ 10 s).

Three forms, for the three ways a time loop can use them:

* `FieldStream`: plane by plane, bounded memory, for a loop that asks for the wind at arbitrary points at
  non-decreasing times (`FieldStream.at`), or for the two bracketing planes (`FieldStream.casadi_args`).
* `rotor_wind`: the wind at every blade station for a prescribed azimuth history, precomputed as an array
  (n_steps × n_blades × n_stations), e.g. at constant rotor speed.
* `casadi_wind` / `casadi_rotor_wind`: CasADi Functions that interpolate at positions computed from the
  state (the azimuth follows the rotor speed, which varies), given the two bracketing planes as inputs;
  `casadi_plane_wind` in one plane (the coupled turbine's step start). Linear CasADi interpolants with the
  grid values as a parameter; they code-generate to C.

Blade j (j = 0, 1, 2) of a rotor at azimuth ψ (ψ = 0 blade 1 up, rotation about +X1, the downwind axis) is at
ψ_j = ψ + 2π j / n_blades, and its point at radius r at y = y_hub − r sin ψ_j, z = z_hub + r cos ψ_j
(the frames of the turbine model, derive/turbine.py: X2 lateral, left looking downwind).
"""

from __future__ import annotations

import math
from typing import Protocol

import casadi as ca
import numpy as np
from scipy.ndimage import map_coordinates

from rollersim.core.validation import InputError, check_finite
from rollersim.wind.turbulence import PAGE, Grid


class FieldSource(Protocol):
    """What the samplers need from a wind record: a `Turbulence` or a `BtsField` (`rollersim.wind.turbsim`)."""

    grid: Grid
    dt: float

    @property
    def n_planes(self) -> int:
        """Number of planes, at t = 0, dt, and so on."""

    def blocks(self, block: int = PAGE):
        """Yield (start index, u (n, ny, nz) in m/s) in time order."""


def _grid_index(grid: Grid, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fractional grid indices of positions (y, z) (m)."""
    return (y + grid.width / 2) / grid.dy, (z - (grid.z_hub - grid.height / 2)) / grid.dz


def _trilinear(values: np.ndarray, coords: np.ndarray) -> np.ndarray:
    """Linear interpolation along each axis of `values` at fractional indices `coords` (3, n)."""
    # order=1 is multilinear, with no spline prefilter; mode="nearest" only clamps rounding just past an
    # edge, positions outside the grid having been refused before.
    return map_coordinates(values, coords, order=1, mode="nearest")


def blade_positions(psi, r, z_hub: float, n_blades: int = 3, hub_y=0.0, hub_z=0.0) -> tuple[np.ndarray, np.ndarray]:
    """Positions (y, z) (m) of blade stations in the rotor plane.

    Parameters
    ----------
    psi : array_like
        Azimuth of blade 1 (rad), shape (n,).
    r : array_like
        Station radii from the hub centre (m), shape (n_r,).
    z_hub : float
        Hub height (m).
    n_blades : int
        Number of blades, equally spaced.
    hub_y, hub_z : float or array_like
        Lateral and vertical displacement of the hub (m), scalar or shape (n,), e.g. the tower-top motion.

    Returns
    -------
    y, z : numpy.ndarray
        Shape (n, n_blades, n_r) (m).
    """
    psi = np.atleast_1d(np.asarray(psi, dtype=float))
    r = np.atleast_1d(np.asarray(r, dtype=float))
    psi_j = psi[:, None, None] + 2 * math.pi * np.arange(n_blades)[None, :, None] / n_blades
    hy = np.broadcast_to(np.asarray(hub_y, dtype=float), psi.shape)[:, None, None]
    hz = np.broadcast_to(np.asarray(hub_z, dtype=float), psi.shape)[:, None, None]
    # InflowWind's full-field interpolation: y = −r sin ψ_j, z = z_hub + r cos ψ_j.
    return hy - r * np.sin(psi_j), z_hub + hz + r * np.cos(psi_j)


class FieldStream:
    """The wind at arbitrary points and non-decreasing times, holding one block of planes at a time.

    Parameters
    ----------
    source : FieldSource
        The record (`Turbulence`, `BtsField`).
    block : int
        Planes read at a time. Memory is about (block + 1) · ny · nz · 8 bytes besides the source's own.

    Notes
    -----
    Times may go back within the planes currently held (at least one plane interval, e.g. the stages of a
    Runge–Kutta step), never further: the record is streamed once.
    """

    def __init__(self, source: FieldSource, block: int = PAGE) -> None:
        self.grid = source.grid
        self.dt = float(source.dt)
        self.n_planes = int(source.n_planes)
        if self.n_planes < 2:
            raise InputError(f"the wind record has {self.n_planes} plane(s); at least 2 are needed to interpolate")
        self._blocks = source.blocks(block)
        self._start = 0
        self._win = None
        self._flat = None

    @property
    def t_end(self) -> float:
        """Time of the last plane (s)."""
        return (self.n_planes - 1) * self.dt

    def _bracket(self, t: float) -> tuple[int, float]:
        if not 0.0 <= t <= self.t_end * (1 + 1e-12):
            raise InputError(f"wind time t = {t:g} s is outside the record [0, {self.t_end:g}] s")
        s = t / self.dt
        n = min(math.floor(s), self.n_planes - 2)
        return n, s - n

    def _window(self, n: int) -> None:
        """Hold planes n and n + 1."""
        if n < self._start:
            raise ValueError(
                f"wind plane {n} was already released (held from plane {self._start}): times must not go back "
                "by more than one block"
            )
        while self._win is None or self._start + len(self._win) < n + 2:
            start, u = next(self._blocks)
            keep = u[:0] if self._win is None else self._win[-1:]
            self._start = start - len(keep)
            self._win = np.concatenate([keep, u])
            self._flat = None

    def _flat_window(self) -> np.ndarray:
        """The window's planes flattened column-major (components fastest, then y, then z), one row a plane."""
        if self._flat is None:
            axes = tuple(range(self._win.ndim - 1, 0, -1))
            self._flat = np.ascontiguousarray(self._win.transpose(0, *axes).reshape(len(self._win), -1))
        return self._flat

    def planes(self, t: float) -> tuple[float, np.ndarray, np.ndarray]:
        """(α, P0, P1): the planes (ny, nz) (m/s) bracketing `t` (s) and the weight α ∈ [0, 1] of P1.

        A source of three components (`rollersim.turbine.wind_input.FieldWind`'s stream) gives (3, ny, nz).
        """
        n, alpha = self._bracket(t)
        self._window(n)
        i = n - self._start
        return alpha, self._win[i], self._win[i + 1]

    def casadi_args(self, t: float) -> tuple[float, np.ndarray, np.ndarray]:
        """(α, P0, P1) flattened for `casadi_wind`: each plane column-major (components fastest, then y, then z)."""
        alpha, p0, p1 = self.planes(t)
        return alpha, p0.ravel(order="F"), p1.ravel(order="F")

    def blended(self, t) -> np.ndarray:
        """The planes at non-decreasing times `t` (s), linear in time, flattened as `casadi_args`: (len(t), n).

        The same numbers as ``(1 − α) P0 + α P1`` of `casadi_args` at each time, for a whole array at once.
        """
        t = np.asarray(t, dtype=float)
        if t.size:
            self._bracket(float(t.min()))  # the range check, which names the time outside the record
            self._bracket(float(t.max()))
        out = None
        done = 0
        while done < t.size:
            n, _ = self._bracket(float(t[done]))
            self._window(n)
            flat = self._flat_window()  # flattened once per window, not per call
            if out is None:
                out = np.empty((t.size, flat.shape[1]))
            s = t[done:] / self.dt
            idx = np.minimum(np.floor(s), self.n_planes - 2).astype(int)
            # The times whose bracketing planes the window holds (t is sorted, so a prefix of them).
            stop = done + int(np.searchsorted(idx, self._start + len(self._win) - 2, side="right"))
            i = idx[: stop - done] - self._start
            a = (s[: stop - done] - idx[: stop - done])[:, None]
            # (1 − α) P0 + α P1, in place: the same operations in the same order, without four temporaries.
            part = out[done:stop]
            np.multiply(flat[i], 1 - a, out=part)
            part += a * flat[i + 1]
            done = stop
        return np.empty((0, 0)) if out is None else out

    def at(self, t: float, y, z) -> np.ndarray:
        """Wind speed u (m/s) at points (y, z) (m, broadcast together) at time `t` (s)."""
        y, z = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(z, dtype=float))
        check_finite("wind point y", y)
        check_finite("wind point z", z)
        self.grid.check_inside(y, z)
        n, alpha = self._bracket(t)
        self._window(n)
        i = n - self._start
        coords = np.stack([np.full(y.size, i + alpha), *_grid_index(self.grid, y.ravel(), z.ravel())])
        return _trilinear(self._win, coords).reshape(y.shape)


def rotor_wind(
    source: FieldSource,
    t,
    psi,
    r,
    *,
    n_blades: int = 3,
    hub_y=0.0,
    hub_z=0.0,
    z_hub: float | None = None,
    block: int = PAGE,
) -> np.ndarray:
    """The wind at every blade station for a prescribed azimuth history, precomputed.

    Parameters
    ----------
    source : FieldSource
        The record.
    t : array_like
        Times (s), non-decreasing, within the record, shape (n,).
    psi : array_like
        Azimuth of blade 1 at those times (rad), shape (n,).
    r : array_like
        Station radii from the hub centre (m), shape (n_r,).
    n_blades : int
        Number of blades.
    hub_y, hub_z : float or array_like
        Hub displacement (m), scalar or (n,).
    z_hub : float, optional
        Hub height (m); default the grid centre.
    block : int
        Planes streamed at a time.

    Returns
    -------
    numpy.ndarray
        u (m/s), shape (n, n_blades, n_r): trilinear in (t, y, z), i.e. bilinear in space and linear in time.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    psi = np.atleast_1d(np.asarray(psi, dtype=float))
    if t.shape != psi.shape or t.ndim != 1:
        raise InputError(f"t and psi must be 1-D of the same length; got shapes {t.shape} and {psi.shape}")
    check_finite("t", t)
    check_finite("psi", psi)
    if np.any(np.diff(t) < 0):
        raise InputError("t must be non-decreasing")
    r = np.atleast_1d(np.asarray(r, dtype=float))
    check_finite("r", r)
    if np.any(r < 0):
        raise InputError(f"station radius r = {r.min():g} m is outside the allowed range [0, inf) m")
    grid = source.grid
    z_hub = grid.z_hub if z_hub is None else z_hub
    y, z = blade_positions(psi, r, z_hub, n_blades, hub_y, hub_z)
    grid.check_inside(y, z, "blade station")
    stream = FieldStream(source, block)
    if t.size and (t[0] < 0.0 or t[-1] > stream.t_end * (1 + 1e-12)):
        raise InputError(f"t spans [{t[0]:g}, {t[-1]:g}] s, outside the wind record [0, {stream.t_end:g}] s")
    out = np.empty(y.shape)
    done = 0
    while done < t.size:
        n, _ = stream._bracket(t[done])
        stream._window(n)
        t_last = (stream._start + len(stream._win) - 1) * stream.dt
        stop = done + int(np.searchsorted(t[done:], t_last, side="right"))
        k = slice(done, stop)
        shape = y[k].shape
        it = np.broadcast_to((np.minimum(t[k], t_last) / stream.dt - stream._start)[:, None, None], shape)
        coords = np.stack([it.ravel(), *_grid_index(grid, y[k].ravel(), z[k].ravel())])
        out[k] = _trilinear(stream._win, coords).reshape(shape)
        # The window holds planes n and n + 1, so it covers t[done]: stop > done, every pass makes progress.
        done = stop
    return out


def casadi_wind(grid: Grid, name: str = "wind_u", components: int = 1) -> ca.Function:
    """A CasADi Function (pos, alpha, P0, P1) → u: the wind (m/s) at one point between two planes.

    Parameters
    ----------
    grid : Grid
        The record's grid.
    name : str
        Function name (also the stem of the generated C).
    components : {1, 3}
        Values per grid point: u alone, or u, v, w (the planes then hold components fastest, ``u`` is 3 × 1).

    Returns
    -------
    casadi.Function
        Inputs ``pos`` (3, m; inertial position, [x, y, z] as the turbine's station kinematics give it, x
        unused), ``alpha`` (-, weight of P1), ``P0``, ``P1`` (components·ny·nz each, m/s, column-major, as
        `FieldStream.casadi_args` gives them); output ``u`` (m/s). Map it over stations with ``.map(n)``.
        Outside the grid the interpolant extrapolates linearly: keep the grid larger than the rotor.
    """
    plane = casadi_plane_wind(grid, f"{name}_plane", components)
    pos = ca.MX.sym("pos", 3)
    alpha = ca.MX.sym("alpha")
    p0 = ca.MX.sym("P0", grid.n_points * components)
    p1 = ca.MX.sym("P1", grid.n_points * components)
    # Two lookups rather than one on the blended plane: blending costs ny·nz operations per point.
    u = (1 - alpha) * plane(pos, p0) + alpha * plane(pos, p1)
    return ca.Function(name, [pos, alpha, p0, p1], [u], ["pos", "alpha", "P0", "P1"], ["u"])


def casadi_plane_wind(grid: Grid, name: str = "wind_plane", components: int = 1) -> ca.Function:
    """A CasADi Function (pos, P) → u: the wind (m/s) at one point of the plane P (`casadi_wind` at α = 0).

    The grid is uniform, so the interpolant finds a point's cell by its index, (y − y0)/dy, instead of a
    binary search (CasADi's ``lookup_mode`` "linear"; the same cell, up to rounding on a cell's edge, where
    both neighbours give the same value).
    """
    if components not in (1, 3):
        raise InputError(f"components = {components!r}; allowed: 1, 3")
    # CasADi's layout of several outputs: the output index fastest, then y, then z.
    interp = ca.interpolant(
        f"{name}_grid", "linear", [grid.y, grid.z], components, {"lookup_mode": ["linear", "linear"]}
    )
    pos = ca.MX.sym("pos", 3)
    P = ca.MX.sym("P", grid.n_points * components)
    u = interp(ca.vertcat(pos[1], pos[2]), P)
    return ca.Function(name, [pos, P], [u], ["pos", "P"], ["u"])


def casadi_rotor_wind(
    grid: Grid, r, n_blades: int = 3, z_hub: float | None = None, name: str = "rotor_wind"
) -> ca.Function:
    """A CasADi Function (psi, hub_y, hub_z, alpha, P0, P1) → u (n_blades × n_r): `rotor_wind` at one time.

    ``psi`` is blade 1's azimuth (rad), ``hub_y``, ``hub_z`` the hub displacement (m); the planes as in
    `casadi_wind`. The positions follow `blade_positions`, about the hub height `z_hub` (m; default the grid
    centre).
    """
    z_hub = grid.z_hub if z_hub is None else z_hub
    r = np.atleast_1d(np.asarray(r, dtype=float))
    point = casadi_wind(grid, f"{name}_point")
    psi = ca.MX.sym("psi")
    hub_y = ca.MX.sym("hub_y")
    hub_z = ca.MX.sym("hub_z")
    alpha = ca.MX.sym("alpha")
    p0 = ca.MX.sym("P0", grid.n_points)
    p1 = ca.MX.sym("P1", grid.n_points)
    psi_j = psi + ca.DM(2 * math.pi * np.repeat(np.arange(n_blades), r.size) / n_blades)
    rr = ca.DM(np.tile(r, n_blades))
    y = hub_y - rr * ca.sin(psi_j)
    z = z_hub + hub_z + rr * ca.cos(psi_j)
    n = r.size * n_blades
    pos = ca.vertcat(ca.DM.zeros(1, n), y.T, z.T)
    # reduce_in: alpha and the planes are shared by all stations, not repeated n times.
    u = point.map(n, [False, True, True, True], [False])(pos, alpha, p0, p1)
    # Stations were laid out blade by blade, each blade's radii contiguous: reshape fills column-major.
    u = ca.reshape(u, r.size, n_blades).T
    return ca.Function(
        name, [psi, hub_y, hub_z, alpha, p0, p1], [u], ["psi", "hub_y", "hub_z", "alpha", "P0", "P1"], ["u"]
    )
