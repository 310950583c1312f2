"""The wind of a coupled turbine run: a steady speed, a callable, a record or a turbulent field, for CasADi.

`UniformWind` (along X1, uniform over the rotor: a steady V0, ``V(t)`` from a callable, or a `WindRecord`)
and `FieldWind` (a rotor-plane field, `rollersim.wind.Turbulence` or a TurbSim record) are the adapters;
`as_wind` makes one from whatever a caller passes as ``wind``.

The hook is the pair ``data(t) -> (n_data, n)`` (the wind's description at the step instants, e.g. the speed,
or a rotor-plane grid plane) and ``function(n) -> (pos[3×n], d) -> V[3×n]`` (the wind velocity at n
inertial points at an instant whose sample is d): the compiled step (`rollersim.turbine.step`) evaluates it
at the stations' actual positions at each step start, and the run loop
(`rollersim.turbine.run`) takes ``data`` once per chunk on the simulation's own clock (t_settle … t_settle +
t), which a wind callable or record sees too.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from rollersim.core.validation import InputError, check_finite, check_range


@dataclass(frozen=True)
class WindRecord:
    """A recorded hub-height wind speed, uniform over the rotor, linear between samples.

    Attributes
    ----------
    t : numpy.ndarray
        Times (s), strictly increasing.
    V : numpy.ndarray
        Wind speed along X1 (m/s), > 0.
    """

    t: np.ndarray
    V: np.ndarray

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float)
        V = np.array(self.V, dtype=float)
        if t.ndim != 1 or t.shape != V.shape or t.size < 2:
            raise InputError(f"wind record: t and V must be 1-D of one length ≥ 2; got shapes {t.shape}, {V.shape}")
        check_finite("wind.t", t)
        check_finite("wind.V", V)
        if np.any(np.diff(t) <= 0):
            raise InputError(
                f"wind.t must be strictly increasing (first failure at index {int(np.argmax(np.diff(t) <= 0)) + 1})"
            )
        if np.any(V <= 0):
            k = int(np.argmax(V <= 0))
            raise InputError(f"wind.V[{k}] = {V[k]:g} m/s is outside the allowed range (0, inf) m/s")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "V", V)


class UniformWind:
    """Wind along X1, uniform over the rotor: a speed (steady), a callable of time, or a `WindRecord`.

    Parameters
    ----------
    speed : float, callable or WindRecord
        V0 (m/s, > 0), or ``speed(t) -> V`` (t an array in s, V m/s), or a record (linear between samples).
    """

    n_data = 1
    #: The wind does not depend on the position: the station positions need not be computed in the loop.
    spatial = False
    #: What its `function` depends on besides the data: nothing (the run's compiled loops are keyed by it).
    compile_key = ()

    def __init__(self, speed):
        if isinstance(speed, WindRecord):
            self._record = speed
            self.label = f"uniform wind record ({speed.t.size} samples)"
            self.mean = float(speed.V[0])
        elif callable(speed):
            self._call = speed
            self.label = "uniform wind V(t) from a callable"
            self.mean = float(self.data(np.zeros(1))[0, 0])
        else:
            V0 = check_range("V0", speed, 0, lo_open=True, unit="m/s")
            self._steady = V0
            self.label = f"steady wind V0 = {V0:g} m/s"
            self.mean = V0

    def data(self, t: np.ndarray) -> np.ndarray:
        """Wind speed (m/s) at the times `t` (s), shape (1, len(t)); `InputError` if not finite and positive."""
        t = np.asarray(t, dtype=float)
        if hasattr(self, "_steady"):
            return np.full((1, t.size), self._steady)
        if hasattr(self, "_record"):
            rec = self._record
            if t.size and (t[0] < rec.t[0] - 1e-9 or t[-1] > rec.t[-1] + 1e-9):
                raise InputError(
                    f"wind record spans [{rec.t[0]:g}, {rec.t[-1]:g}] s; the run needs [{t[0]:g}, {t[-1]:g}] s"
                )
            return np.interp(t, rec.t, rec.V)[None, :]
        V = np.broadcast_to(np.asarray(self._call(t), dtype=float), t.shape)
        bad = np.flatnonzero(~np.isfinite(V) | (V <= 0))
        if bad.size:
            k = int(bad[0])
            raise InputError(f"wind(t = {t[k]:g} s) = {V[k]:g} m/s is outside the allowed range (0, inf) m/s")
        return V[None, :].copy()

    def function(self, n: int) -> ca.Function:
        """``wind(pos[3×n], d) -> V[3×n]``: the speed d along X1 at every point."""
        pos, d = ca.SX.sym("pos", 3, n), ca.SX.sym("d")
        V = ca.vertcat(ca.repmat(d, 1, n), ca.SX.zeros(2, n))
        return ca.Function("wind_uniform", [pos, d], [V], ["pos", "d"], ["V"])


class ShearWind:
    """A steady wind along X1 with the power-law profile V(z) = V0 (z / z_hub)^α (IEC 61400-1 Ed. 3, eq. 4).

    InflowWind's steady wind (WindType 1, HWindSpeed, RefHt, PLExp) without direction or veer. Spatial: the
    stations take it at their actual heights.

    Parameters
    ----------
    V0 : float
        Wind speed at the reference height (m/s), > 0.
    shear : float
        Power-law exponent α (-), in [0, 1); the IEC normal wind profile's is 0.2 (clause 6.3.1.2).
    z_ref : float
        Reference height (m), > 0 (InflowWind's RefHt).
    z_hub : float, optional
        Hub height (m), where the operating point is trimmed (`mean`); default `z_ref`.
    """

    n_data = 1
    spatial = True

    def __init__(self, V0: float, shear: float, z_ref: float, z_hub: float | None = None):
        self.V_ref = check_range("V0", V0, 0, lo_open=True, hi_open=True, unit="m/s")
        self.shear = check_range("shear", shear, 0, 1, hi_open=True)
        self.z_ref = check_range("z_ref", z_ref, 0, lo_open=True, hi_open=True, unit="m")
        z_hub = self.z_ref if z_hub is None else check_range("z_hub", z_hub, 0, lo_open=True, hi_open=True, unit="m")
        #: The hub-height speed (m/s): the speed the operating point is trimmed at.
        self.mean = self.V_ref * (z_hub / self.z_ref) ** self.shear
        self.label = f"steady wind {V0:g} m/s at {z_ref:g} m, power-law shear {shear:g}"
        #: The constants of its `function` (the run's compiled loops are keyed by them).
        self.compile_key = (self.shear, self.z_ref)

    def data(self, t: np.ndarray) -> np.ndarray:
        """The reference speed (m/s) at the times `t` (s), shape (1, len(t))."""
        return np.full((1, np.asarray(t).size), self.V_ref)

    def function(self, n: int) -> ca.Function:
        """``wind(pos[3×n], d) -> V[3×n]``: d (z / z_ref)^α along X1 (eq. 4), d the reference speed."""
        pos, d = ca.SX.sym("pos", 3, n), ca.SX.sym("d")
        V = ca.vertcat(d * (pos[2, :] / self.z_ref) ** self.shear, ca.SX.zeros(2, n))
        return ca.Function("wind_shear", [pos, d], [V], ["pos", "d"], ["V"])


#: Room the blade stations' motion needs beyond the rotor radius in a wind grid (m): the in-plane tip
#: deflection and the tower top's side-side motion stay well below 1 m in operation (IPDefl1 std ≈ 0.3–0.4 m).
GRID_MARGIN = 1.0


class _Vector:
    """The three components of a field source as one stream: ``blocks`` yields (start, (n, 3, ny, nz))."""

    def __init__(self, source):
        self._source = source
        self.grid, self.dt, self.n_planes = source.grid, source.dt, source.n_planes

    def blocks(self, block: int):
        return self._source.vector_blocks(block)


class FieldWind:
    """A turbulent rotor-plane field at the moving stations, u alone or u, v, w.

    The sources: `rollersim.wind.Turbulence` (u only), `rollersim.wind.IECTurbulence` or a TurbSim record
    (`rollersim.wind.turbsim.read_bts`: u, v, w). The step's wind data are the grid planes at the step
    instants (linear in time between the field's planes, `rollersim.wind.FieldStream`); the stations take
    bilinear values at their actual positions (`rollersim.wind.casadi_plane_wind`) in the step start's plane.
    A source with ``vector_blocks`` gives u, v, w (along X1, X2, X3: TurbSim's x downwind, y lateral, z up);
    otherwise v and w are zero. A source with ``time_offset`` (s) is read that much later than the run's
    clock: InflowWind's shift of a non-periodic TurbSim file by half its grid width over the mean speed (the
    rotor at x = 0 sees the plane of time t + (width/2)/u_hub; InflowWind, IfW_FFWind_Base: the data start at
    x = −FFYHWid).
    """

    spatial = True

    def __init__(self, source):
        from rollersim.wind.sampling import FieldStream  # noqa: PLC0415 (turbulence only)

        self._origin = source
        self._source = _Vector(source) if hasattr(source, "vector_blocks") else source
        self.components = 3 if hasattr(source, "vector_blocks") else 1
        self._stream = FieldStream(self._source)
        self._t_last = 0.0
        self.offset = float(getattr(source, "time_offset", 0.0))
        self.grid = source.grid
        self.n_data = int(self.grid.n_points) * self.components
        #: What its `function` depends on (the run's compiled loops are keyed by it).
        self.compile_key = (self.grid, self.components)
        what = getattr(source, "label", None) or f"turbulent field ({'u, v, w' if self.components == 3 else 'u'})"
        self.label = f"{what} on a {self.grid.ny} x {self.grid.nz} grid"
        self.mean = float(getattr(source, "V0", getattr(source, "u_hub", np.nan)))

    @property
    def t_end(self) -> float:
        """The last instant of the run's clock the field covers (s): its last plane less the offset."""
        return self._stream.t_end - self.offset

    def check_covers(self, radius: float, hub_height: float, t_end: float) -> None:
        """Refuse a field whose grid does not hold the rotor or whose record is shorter than the run.

        Parameters
        ----------
        radius : float
            Rotor (tip) radius (m); the grid must hold it plus `GRID_MARGIN` around the hub.
        hub_height : float
            Height of the rotor apex above the ground (m).
        t_end : float
            Last instant of the run (s), start-up included.
        """
        g, need = self.grid, radius + GRID_MARGIN
        lo, hi = g.z[0], g.z[-1]
        if g.width / 2 < need or hub_height - need < lo - 1e-9 or hub_height + need > hi + 1e-9:
            n_tower = getattr(self._origin, "n_tower", 0)
            tower = f"; its {n_tower} tower points serve the tower, not the blades" if n_tower else ""
            raise InputError(
                f"wind field grid y in [{-g.width / 2:g}, {g.width / 2:g}] m, z in [{lo:g}, {hi:g}] m does not "
                f"cover the rotor (radius {radius:g} m + {GRID_MARGIN:g} m around the hub at {hub_height:g} m: "
                f"y in [{-need:g}, {need:g}] m, z in [{hub_height - need:g}, {hub_height + need:g}] m){tower}"
            )
        if t_end > self.t_end + 1e-9:
            shift = f" ({self.offset:g} s of it taken by the half-grid shift of InflowWind)" if self.offset else ""
            raise InputError(
                f"wind field record covers {self.t_end:g} s of the run{shift}; the run needs {t_end:g} s "
                "(start-up + record): use a longer field or a shorter run"
            )

    def data(self, t: np.ndarray) -> np.ndarray:
        """The planes at times `t` (s), (n_data, len(t)): components fastest, then y, then z."""
        from rollersim.wind.sampling import FieldStream  # noqa: PLC0415

        t = np.asarray(t, dtype=float)
        if t.size and t[0] < self._t_last:
            self._stream = FieldStream(self._source)
        self._t_last = float(t[0]) if t.size else self._t_last
        return self._stream.blended(t + self.offset).T.reshape(self.n_data, t.size)

    def function(self, n: int) -> ca.Function:
        """``wind(pos[3×n], d) -> V[3×n]`` by bilinear interpolation in the plane d."""
        from rollersim.wind.sampling import casadi_plane_wind  # noqa: PLC0415

        point = casadi_plane_wind(self.grid, components=self.components).map(n, [False, True], [False])
        pos, d = ca.MX.sym("pos", 3, n), ca.MX.sym("d", self.n_data)
        u = point(pos, d)
        V = u if self.components == 3 else ca.vertcat(u, ca.MX.zeros(2, n))
        return ca.Function("wind_field", [pos, d], [V], ["pos", "d"], ["V"])


def as_wind(wind) -> UniformWind | ShearWind | FieldWind:
    """A wind description from a number, a callable, a `WindRecord`, a wind object, or a field source.

    A number is a uniform steady wind (no shear): `ShearWind` is the steady wind with the power-law profile.
    """
    if isinstance(wind, UniformWind | ShearWind | FieldWind):
        return wind
    if hasattr(wind, "grid") and hasattr(wind, "blocks"):
        return FieldWind(wind)
    return UniformWind(wind)
