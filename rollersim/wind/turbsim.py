"""TurbSim binary full-field files (.bts): stream them in and out, so fields from TurbSim or pyconturb drive the model.

Format (TurbSim User's Guide, Annex D; the same layout as openfast-io's `TurbSimFile`): a
little-endian header ``<h4l12fl`` (70 bytes: int16 ID 7 or 8 (periodic); int32 nz, ny, n_tower, nt; float32
dz, dy, dt, u_hub, z_hub, z_bottom; float32 (slope, offset) for u, v, w; int32 n_char), the description
(n_char bytes), then per time step int16 values with the component fastest, then y, then z, followed by the
n_tower tower points. A value is (int − offset) / slope. y is centred on 0; z starts at z_bottom.

openfast-io 5.0's `TurbSimFile` reads and writes this format, and the tests check that it and this module
agree both ways. It is not used here because, measured on 5.0.0:

* its writer truncates toward zero (``astype(np.int16)``) instead of rounding, so the round-trip error
  reaches one quantisation step (range / 65535) rather than half of one;
* its writer puts the wall-clock time in the description, so the same field gives different bytes;
* reader and writer hold the whole record as float64 (3 · nt · ny · nz · 8 bytes: 1.45 GB for one hour at
  0.05 s on a 29 × 29 grid), where this module streams (`numpy.memmap` in, two passes out);
* a truncated or malformed file fails with a bare `struct.error` or a reshape error, not a message naming
  the file and the field.
"""

from __future__ import annotations

import math
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rollersim.core.outputs import output_file
from rollersim.core.validation import InputError
from rollersim.wind.turbulence import PAGE, Grid

#: The header up to and including n_char (TurbSim User's Guide, Annex D).
HEADER = struct.Struct("<h4l12fl")
INT_MIN = -32768
INT_RANGE = 65535
#: Description prefix of the files this module writes: `write_bts` replaces only such files.
SIGNATURE = "rollersim"


def _float32_decimal(x: float) -> float:
    """The shortest decimal that rounds to the float32 `x` (0.05, not 0.0500000007 for a stored 0.05)."""
    return float(np.format_float_positional(np.float32(x), unique=True, trim="-"))


@dataclass(frozen=True)
class BtsField:
    """A .bts file opened for streaming: header parsed and checked, data memory-mapped.

    Attributes
    ----------
    path : pathlib.Path
        The file.
    grid : Grid
        Its grid (centre at z_bottom + (nz − 1) dz / 2).
    dt : float
        Time step (s).
    n_planes : int
        Number of time steps nt.
    u_hub, z_hub : float
        The header's reference wind speed (m/s) and height (m).
    periodic : bool
        ID 8 (a periodic field).
    n_tower : int
        Number of tower points below the grid (read past, not used).
    description : str
        The header's description.
    slope, offset : numpy.ndarray
        Quantisation (1/(m/s), -) of u, v, w.
    """

    path: Path
    grid: Grid
    dt: float
    n_planes: int
    u_hub: float
    z_hub: float
    periodic: bool
    n_tower: int
    description: str
    slope: np.ndarray
    offset: np.ndarray
    _data_offset: int

    @property
    def resolution(self) -> np.ndarray:
        """Quantisation step 1/slope of u, v, w (m/s): the round-trip error is at most half of it."""
        return 1.0 / self.slope

    def _memmap(self) -> np.ndarray:
        per_step = 3 * (self.grid.ny * self.grid.nz + self.n_tower)
        return np.memmap(self.path, dtype="<i2", mode="r", offset=self._data_offset, shape=(self.n_planes, per_step))

    def read(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Planes [start, stop) of all three components, (n, 3, ny, nz) (m/s)."""
        stop = self.n_planes if stop is None else stop
        raw = self._memmap()[start:stop, : 3 * self.grid.n_points]
        # Component fastest, then y, then z (Annex D).
        ints = raw.reshape(-1, self.grid.nz, self.grid.ny, 3).transpose(0, 3, 2, 1)
        return (ints.astype(np.float64) - self.offset[:, None, None]) / self.slope[:, None, None]

    def blocks(self, block: int = PAGE, component: int = 0) -> Iterator[tuple[int, np.ndarray]]:
        """Stream one component (0 = u, the default; 1 = v; 2 = w) as (start, (n, ny, nz) in m/s) blocks."""
        for start in range(0, self.n_planes, block):
            yield start, self.read(start, min(start + block, self.n_planes))[:, component]

    def vector_blocks(self, block: int = PAGE) -> Iterator[tuple[int, np.ndarray]]:
        """Stream u, v, w as (start, (n, 3, ny, nz) in m/s) blocks (the coupled turbine's wind)."""
        for start in range(0, self.n_planes, block):
            yield start, self.read(start, min(start + block, self.n_planes))

    @property
    def time_offset(self) -> float:
        """Time (s) by which InflowWind reads the file ahead of the run's clock: (width/2) / u_hub if not periodic.

        InflowWind convects a non-periodic TurbSim grid so that its data start half a grid width upwind of
        the rotor (IfW_FFWind_Base: "data in the X direction actually starts at −FFYHWid"); a periodic file
        wraps around and is not shifted.
        """
        return 0.0 if self.periodic else self.grid.width / 2 / self.u_hub

    @property
    def label(self) -> str:
        """What the turbine run records as its wind."""
        return f"TurbSim file {self.path.name} (u_hub {self.u_hub:g} m/s)"


def read_bts(path: str | os.PathLike) -> BtsField:
    """Open a TurbSim .bts file; raise `InputError` naming the file and field if it is malformed.

    Parameters
    ----------
    path : path
        The file.

    Returns
    -------
    BtsField
        The header and a streaming view of the data; nothing is loaded until asked for.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            head = f.read(HEADER.size)
            if len(head) < HEADER.size:
                raise InputError(f"{path}: {size} bytes is too short for a .bts header ({HEADER.size} bytes)")
            fields = HEADER.unpack(head)
            n_char = fields[-1]
            if not 0 <= n_char <= size - HEADER.size:
                raise InputError(f"{path}: header n_char = {n_char} is outside the allowed range [0, {size - 70}]")
            description = f.read(n_char).decode("ascii", errors="replace")
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    file_id, nz, ny, n_tower, nt = fields[:5]
    dz, dy, dt, u_hub, z_hub, z_bottom = fields[5:11]
    scl = np.array(fields[11:17:2], dtype=np.float64)
    off = np.array(fields[12:17:2], dtype=np.float64)

    def bad(name, value, allowed):
        return InputError(f"{path}: header {name} = {value} is outside the allowed range {allowed}")

    if file_id not in (7, 8):
        raise bad("ID", file_id, "{7, 8}")
    for name, value in (("nz", nz), ("ny", ny)):
        if value < 2:
            raise bad(name, value, "[2, inf)")
    if n_tower < 0:
        raise bad("n_tower", n_tower, "[0, inf)")
    if nt < 2:
        raise bad("nt", nt, "[2, inf)")
    for name, value in (("dz", dz), ("dy", dy), ("dt", dt)):
        if not (math.isfinite(value) and value > 0):
            raise bad(name, value, "(0, inf)")
    if not all(math.isfinite(v) for v in (u_hub, z_hub, z_bottom)):
        raise InputError(f"{path}: header u_hub, z_hub, z_bottom = {u_hub}, {z_hub}, {z_bottom} must be finite")
    if u_hub <= 0:
        raise bad("u_hub", u_hub, "(0, inf) m/s")
    for k, name in enumerate("uvw"):
        if not (np.isfinite(scl[k]) and scl[k] > 0 and np.isfinite(off[k])):
            raise InputError(f"{path}: header slope and offset of {name} = {scl[k]}, {off[k]}: need slope > 0, finite")
    expected = HEADER.size + n_char + 2 * nt * 3 * (ny * nz + n_tower)
    if size != expected:
        raise InputError(
            f"{path}: {size} bytes, but the header (nt = {nt}, ny = {ny}, nz = {nz}, n_tower = {n_tower}) "
            f"implies {expected}: the file is truncated or not a .bts file"
        )
    dy, dz = _float32_decimal(dy), _float32_decimal(dz)
    height = (nz - 1) * dz
    try:
        grid = Grid(ny=ny, nz=nz, width=(ny - 1) * dy, height=height, z_hub=float(z_bottom) + height / 2)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from exc
    return BtsField(
        path=path,
        grid=grid,
        dt=_float32_decimal(dt),
        n_planes=nt,
        u_hub=float(u_hub),
        z_hub=float(z_hub),
        periodic=file_id == 8,
        n_tower=n_tower,
        description=description,
        slope=scl,
        offset=off,
        _data_offset=HEADER.size + n_char,
    )


def _is_rollersim_bts(path: Path) -> bool:
    try:
        return read_bts(path).description.startswith(SIGNATURE)
    except InputError:
        return False


def write_bts(
    path: str | os.PathLike,
    source,
    *,
    description: str | None = None,
    u_hub: float | None = None,
    block: int = PAGE,
) -> Path:
    """Write a wind record as a TurbSim .bts file (u, v, w from the source; v = w = 0 for a u-only one), streaming.

    Parameters
    ----------
    path : path
        The file. An existing file is replaced only if this module wrote it (see `SIGNATURE`).
    source : Turbulence, IECTurbulence, BtsField or FieldSource
        Anything with ``grid``, ``dt``, ``n_planes`` and ``blocks(block)`` (u), or ``vector_blocks(block)``
        (u, v, w). It is streamed twice: first for the range of each component (the quantisation scale of the
        whole record), then to write. The generators give the same values both times (they are seeded).
    description : str, optional
        Text for the header (ASCII); prefixed with `SIGNATURE`. By default the source's parameters.
    u_hub : float, optional
        Reference wind speed of the header (m/s); default the source's V0, or the mean of u.
    block : int
        Planes per block.

    Returns
    -------
    pathlib.Path
        `path`.

    Notes
    -----
    Quantisation with the slope and offset of TurbSim's format, slope = 65535 / (max − min) and offset =
    −32768 − slope · min per component (openfast-io computes them the same way); values are rounded to the
    nearest integer, so a value read back is within 0.5 / slope of the original.
    """
    grid = source.grid
    vector = hasattr(source, "vector_blocks")

    def planes():
        """(n, 3, ny, nz) blocks; a u-only source's v and w are zero."""
        if vector:
            yield from (v for _, v in source.vector_blocks(block))
            return
        for _, u in source.blocks(block):
            v = np.zeros((len(u), 3, *u.shape[1:]))
            v[:, 0] = u
            yield v

    lo, hi = np.full(3, math.inf), np.full(3, -math.inf)
    total, count = 0.0, 0
    for v in planes():
        lo, hi = np.minimum(lo, v.min(axis=(0, 2, 3))), np.maximum(hi, v.max(axis=(0, 2, 3)))
        total += float(v[:, 0, grid.ny // 2, grid.nz // 2].sum())
        count += len(v)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise InputError("the wind record holds NaN or infinity; it cannot be written as .bts")
    # A constant component (v and w of a u-only source): slope 1 and offset −32768 put it at INT_MIN
    # (openfast-io's convention for a constant).
    scl = np.where(hi > lo, INT_RANGE / np.where(hi > lo, hi - lo, 1.0), 1.0).astype(np.float32)
    off = np.where(hi > lo, INT_MIN - scl.astype(float) * lo, INT_MIN).astype(np.float32)
    if description is None:
        attrs = getattr(source, "attrs", None)
        description = ", ".join(f"{k}={v}" for k, v in attrs().items()) if attrs else ""
    text = f"{SIGNATURE}: {description}".encode("ascii", errors="replace")
    if u_hub is None:
        u_hub = float(getattr(source, "V0", total / count))
    header = HEADER.pack(
        7,
        grid.nz,
        grid.ny,
        0,
        source.n_planes,
        grid.dz,
        grid.dy,
        source.dt,
        u_hub,
        grid.z_hub,
        grid.z[0],
        *(float(x) for pair in zip(scl, off, strict=True) for x in pair),
        len(text),
    )
    n_bytes = len(header) + len(text) + 2 * 3 * grid.n_points * source.n_planes
    with output_file(path, expected_bytes=n_bytes, replaceable=_is_rollersim_bts) as stage, open(stage, "wb") as f:
        f.write(header)
        f.write(text)
        for v in planes():
            # Round to nearest (half the error of truncation); the clip only guards float32 rounding of slope/offset.
            q = np.rint(v * scl[None, :, None, None].astype(float) + off[None, :, None, None].astype(float))
            # Component fastest, then y, then z (Annex D): (n, 3, ny, nz) → (n, nz, ny, 3).
            q = np.clip(q, INT_MIN, INT_MIN + INT_RANGE).astype("<i2").transpose(0, 3, 2, 1)
            f.write(np.ascontiguousarray(q).tobytes())
    return Path(path)


@dataclass(frozen=True)
class ArrayField:
    """An in-memory record as a field source (for `write_bts`, `rotor_wind`, `FieldStream`).

    Attributes
    ----------
    u : numpy.ndarray
        Longitudinal wind speed (m/s), shape (n_planes, ny, nz).
    grid : Grid
        Its grid.
    dt : float
        Time step (s).
    """

    u: np.ndarray
    grid: Grid
    dt: float

    def __post_init__(self) -> None:
        if self.u.ndim != 3 or self.u.shape[1:] != (self.grid.ny, self.grid.nz):
            raise InputError(f"u has shape {self.u.shape}; expected (n_planes, {self.grid.ny}, {self.grid.nz})")

    @property
    def n_planes(self) -> int:
        """Number of planes."""
        return self.u.shape[0]

    def blocks(self, block: int = PAGE) -> Iterator[tuple[int, np.ndarray]]:
        """(start, u[start:start + block]) in time order."""
        for start in range(0, self.n_planes, block):
            yield start, self.u[start : start + block]
