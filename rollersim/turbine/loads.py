"""Turbine loads: the 13-DOF turbine in a turbulent field, its edgewise modal loads f0_1..3, and their cache.

`turbine_loads` runs `rollersim.turbine.run.turbine` in a turbulent field (the IEC 61400-1 field by default,
`rollersim.wind.IECTurbulence`; the paper's AR(1) field `rollersim.wind.Turbulence`; or a TurbSim file) and
returns the channels as an `xarray.Dataset` (f0_1..f0_3, ``f0`` = f0_1, the states and the turbine channels of
`rollersim.turbine.channels`) with the run's description as attributes: V0, I, seed, the turbulence model and
its parameters, the grid, the model's manifest seal and the cache key. ``rollersim loads`` writes it;
`rollersim.loads.format.read_load` reads its ``f0`` (N) on ``t`` (s), so ``rollersim simulate --load loads.nc``
takes it as it is.

`cached_loads` is the on-the-fly source of ``rollersim simulate --V0 … --I … --seed …`` and ``rollersim
optimize``: the file lives in ``rollersim.core.artefacts.cache_dir() / "loads"`` under the sha256 of everything
that determines it (`LoadSpec.key`): the arguments, the turbulence parameters, the turbine model's manifest
seal, the shipped data files (rollersim/data), the source of the turbine and wind packages and the CasADi
version. A second call with the same inputs reads the file; any change regenerates it. It is written by
`rollersim.core.outputs.output_file` (staged beside the target, renamed in one step, under a lock), so concurrent
or killed runs leave no half file, and a second process waiting on the lock reuses the first one's result.
A cached file is verified before it is used, as the artefacts are: it carries its key (``cache_key``) and
the sha256 of its data and attributes (``data_sha256``, `data_sha256`); one that fails (truncated,
edited, another load's) is generated again with one warning, never used, and never in the way.

The record starts after `t_settle` s of discarded start-up (`rollersim.turbine.run.T_SETTLE`): its time axis
is the turbine's clock, t_settle … t_settle + t.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
from filelock import lock_descriptor

from rollersim.core.validation import InputError, check_range, check_seed

#: The paper's Fig. 11 case (Zhang et al. 2014, Section 4.2: V0 = 15 m/s, I = 0.1); the seed is ours.
DEFAULT_V0 = 15.0
DEFAULT_I = 0.1
DEFAULT_SEED = 1
#: The turbulence models of a load (`LoadSpec.turbulence`) and the default: the IEC field everywhere but the
#: paper's studies, which take the paper's AR(1) field (`rollersim.studies.common`).
TURBULENCES = ("iec", "paper")
DEFAULT_TURBULENCE = "iec"
#: Record length (s) and RK4 step (s) of the turbine run: the paper's 600-s records at the 2-DOF model's dt.
DEFAULT_T = 600.0
DEFAULT_DT = 0.01
#: Planes of field beyond the run's last step (s): the stream needs the plane after the last instant.
_FIELD_MARGIN = 1.0
#: Global NetCDF attribute naming the command that wrote a loads file (so that it may replace its own).
COMMAND_ATTR = "rollersim_command"
#: Bump when the file's layout changes: old cache entries are then not reused.
FORMAT_VERSION = 1
#: Bytes per stored sample of a loads file: ~120 float64 channels (states, turbine channels, f0).
_BYTES_PER_SAMPLE = 8 * 120
#: Global attribute holding `data_sha256` of the file.
CHECKSUM_ATTR = "data_sha256"


@dataclass(frozen=True)
class LoadSpec:
    """Everything a turbine load depends on that the user chooses.

    Attributes
    ----------
    V0 : float
        Mean hub-height wind speed (m/s), within the turbine's [cut-in, cut-out] = [3, 25] m/s.
    I : float
        Turbulence intensity σu/V0 (-), in [0, 1].
    seed : int
        Seed of the turbulence, in [0, 2**31 − 1] (`rollersim.core.validation.SEED_MAX`).
    t : float
        Length of the record (s), > 0, after `t_settle`.
    dt : float
        RK4 time step of the turbine and the sample interval of the record (s), > 0.
    t_settle : float
        Start-up simulated first and discarded (s), in [0, `rollersim.turbine.run.T_SETTLE_MAX`].
    L : float, optional
        Integral length scale of the paper's field (m); default `rollersim.wind.L_DEFAULT` (``paper`` only).
    covariance : {"exponential", "von_karman"}
        Isotropic covariance family of the paper's field (``paper`` only).
    turbulence : {"iec", "paper"}
        The field: ``"iec"`` (default) the IEC 61400-1 Ed. 3 Kaimal field of u, v, w with shear
        (`rollersim.wind.IECTurbulence`, σ1 = I V0), ``"paper"`` the paper's separable AR(1) field of u
        (`rollersim.wind.Turbulence`), which the paper's studies take.
    shear : float, optional
        Power-law exponent of the IEC field's mean profile (-), in [0, 1); default 0.2 (``iec`` only).
    wind_file : str, optional
        A TurbSim .bts file instead of a generated field: V0 is then its u_hub, I and seed are not used, and
        turbulence, shear, L and covariance must stay at their defaults. Its sha256 enters the key.
    deck : str, optional
        An OpenFAST .fst deck (`rollersim.turbine.deck.load_deck`) whose structure and AeroDyn blade the
        turbine runs instead of the shipped NREL 5 MW; the sha256 of what it reads (structure and blade) enters
        the key.
    """

    V0: float = DEFAULT_V0
    I: float = DEFAULT_I  # noqa: E741  (the paper's and the CLI's name of the intensity)
    seed: int = DEFAULT_SEED
    t: float = DEFAULT_T
    dt: float = DEFAULT_DT
    t_settle: float | None = None
    L: float | None = None
    covariance: str = "exponential"
    turbulence: str = DEFAULT_TURBULENCE
    shear: float | None = None
    wind_file: str | None = None
    deck: str | None = None

    def __post_init__(self) -> None:
        from rollersim.turbine.run import T_SETTLE, T_SETTLE_MAX, check_wind_speed  # noqa: PLC0415  (CasADi)
        from rollersim.wind.iec import SHEAR_IEC  # noqa: PLC0415
        from rollersim.wind.turbulence import L_DEFAULT  # noqa: PLC0415

        if self.turbulence not in TURBULENCES:
            raise InputError(f"--turbulence = {self.turbulence!r}; allowed: {', '.join(TURBULENCES)}")
        if self.turbulence == "iec" and (self.L is not None or self.covariance != "exponential"):
            raise InputError("--L and --covariance apply only to --turbulence paper (the AR(1) field)")
        if self.turbulence == "paper" and self.shear is not None:
            raise InputError("--shear applies only to --turbulence iec (the paper's field has no shear)")
        if self.wind_file is not None:
            from rollersim.wind.turbsim import read_bts  # noqa: PLC0415

            if self.turbulence != DEFAULT_TURBULENCE or self.shear is not None or self.L is not None:
                raise InputError("--turbulence, --shear and --L do not apply to --wind FILE.bts (the file is the wind)")
            object.__setattr__(self, "wind_file", str(Path(self.wind_file).resolve()))
            object.__setattr__(self, "V0", read_bts(self.wind_file).u_hub)
        if self.deck is not None:
            object.__setattr__(self, "deck", str(Path(self.deck).resolve()))
            deck_of(self.deck)  # validated before any run
        check_wind_speed("--V0", self.V0)
        check_range("--ti", self.I, 0, 1)
        object.__setattr__(self, "seed", check_seed("--seed", self.seed))
        check_range("--tmax", self.t, 0, lo_open=True, hi_open=True, unit="s")
        check_range("--dt", self.dt, 0, lo_open=True, hi_open=True, unit="s")
        if self.t_settle is None:
            object.__setattr__(self, "t_settle", T_SETTLE)
        check_range("--t-settle", self.t_settle, 0, T_SETTLE_MAX, unit="s")
        if self.turbulence == "paper":
            if self.L is None:
                object.__setattr__(self, "L", L_DEFAULT)
            check_range("--L", self.L, 0, lo_open=True, hi_open=True, unit="m")
            object.__setattr__(self, "L", float(self.L))
        else:
            if self.shear is None:
                object.__setattr__(self, "shear", SHEAR_IEC)
            object.__setattr__(self, "shear", float(check_range("--shear", self.shear, 0, 1, hi_open=True)))
        for name in ("V0", "I", "t", "dt", "t_settle"):
            object.__setattr__(self, name, float(getattr(self, name)))

    def field(self):
        """The wind of this load, spanning the start-up and the record: a generated field or the .bts file."""
        if self.wind_file is not None:
            from rollersim.wind.turbsim import read_bts  # noqa: PLC0415

            return read_bts(self.wind_file)
        duration = self.t_settle + self.t + _FIELD_MARGIN
        if self.turbulence == "iec":
            from rollersim.wind.iec import IECTurbulence  # noqa: PLC0415

            return IECTurbulence(V_hub=self.V0, TI=self.I, shear=self.shear, duration=duration, seed=self.seed)
        from rollersim.wind.turbulence import Turbulence  # noqa: PLC0415

        return Turbulence(V0=self.V0, I=self.I, L=self.L, covariance=self.covariance, duration=duration, seed=self.seed)

    def key(self) -> str:
        """sha256 (hex) of everything the load depends on (module docstring)."""
        h = hashlib.sha256()
        record = {
            "format": FORMAT_VERSION,
            "spec": {k: v for k, v in asdict(self).items() if k != "deck" or v is not None},
            "field": self.field().attrs() if self.wind_file is None else _file_sha256(self.wind_file),
        }
        if self.deck is not None:
            record["deck_sha256"] = deck_sha256(self.deck)
        h.update(json.dumps(record, sort_keys=True, default=str).encode())
        h.update(source_digest().encode())
        return h.hexdigest()


def source_digest() -> str:
    """sha256 (hex) of what every turbine result depends on besides its inputs (module docstring).

    The turbine model's manifest seal, the CasADi version, the shipped data files and the source of the
    turbine model and its inputs: the structure (blade modes), the wind, the load format, the kernel.
    """
    import casadi as ca  # noqa: PLC0415

    from rollersim.core.artefacts import load_model  # noqa: PLC0415

    pkg = Path(__file__).resolve().parents[1]
    files = sorted((pkg / "data").glob("*.csv"))
    for room in ("turbine", "wind", "blade", "loads", "kernel"):
        files += sorted((pkg / room).glob("*.py"))
    files += [pkg / "core" / "artefacts.py"]
    h = hashlib.sha256()
    record = {"model_seal": load_model("turbine13").manifest["manifest_sha256"], "casadi": ca.__version__}
    h.update(json.dumps(record, sort_keys=True).encode())
    for f in files:
        h.update(f"\0{f.relative_to(pkg)}\0".encode())
        h.update(f.read_bytes())
    return h.hexdigest()


#: The decks read in this process, by path: (stamp, deck); a deck is read again when its stamp changes.
_DECKS: dict = {}


def _deck_stamp(path: Path, files) -> tuple:
    """(name, mtime, size) of every file of the deck's folder tree and of the files its .fst names."""
    found = {f for f in path.parent.rglob("*") if f.is_file()}
    found |= {f for f in files if isinstance(f, Path) and f.is_file()}
    return tuple(sorted((str(f), f.stat().st_mtime_ns, f.stat().st_size) for f in found))


def deck_of(path):
    """The validated deck at `path` (`rollersim.turbine.deck.load_deck`), read once per process while unchanged.

    Unchanged: no file of the deck's folder tree (nor a file its .fst names elsewhere) changed its time or size.
    """
    from rollersim.turbine.deck import load_deck  # noqa: PLC0415

    path = Path(path).resolve()
    hit = _DECKS.get(str(path))
    if hit is not None and hit[0] == _deck_stamp(path, hit[1].files.values()):
        return hit[1]
    deck = load_deck(path)
    _DECKS[str(path)] = (_deck_stamp(path, deck.files.values()), deck)
    return deck


def deck_sha256(path) -> str:
    """sha256 of what a run takes from the deck at `path`: its structure and its AeroDyn blade, as read."""
    import pickle  # noqa: PLC0415  (the dataclasses of numpy arrays pickle deterministically)

    deck = deck_of(path)
    return hashlib.sha256(pickle.dumps((deck.structure, deck.aero), protocol=4)).hexdigest()


def _file_sha256(path) -> str:
    """sha256 (hex) of a file's contents, streamed."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def deck_inputs(spec: LoadSpec) -> dict:
    """The `turbine` and `aero` keywords of a run of `spec`: its deck's, or none (the shipped NREL 5 MW)."""
    return {} if spec.deck is None else {"turbine": deck_of(spec.deck).structure, "aero": deck_of(spec.deck).aero}


def turbine_loads(spec: LoadSpec, *, progress: Callable[[int, int], None] | None = None, backend: str = "compiled"):
    """Run the 13-DOF turbine in the field of `spec`; the channels as an `xarray.Dataset` (module docstring).

    Parameters
    ----------
    spec : LoadSpec
        Wind, seed and record.
    progress : callable, optional
        ``progress(done_chunks, n_chunks)`` of the turbine's time loop.
    backend : {"compiled", "vm"}
        See `rollersim.turbine.run.turbine`.

    Returns
    -------
    xarray.Dataset
        ``f0`` and ``f0_1..3`` (N), every turbine channel, on ``t`` (s); attributes of the run and of `spec`.
    """
    from rollersim.core.artefacts import load_model  # noqa: PLC0415
    from rollersim.turbine.run import turbine  # noqa: PLC0415

    pending = _PREFETCHED.pop(spec, None)
    turb = spec.field() if pending is None else pending.result()
    deck = deck_inputs(spec)
    result = turbine(turb, spec.t, dt=spec.dt, t_settle=spec.t_settle, backend=backend, progress=progress, **deck)
    ds = result.to_xarray()
    g = turb.grid
    if spec.wind_file is not None:
        label = f"turbine f0 of blade 1 ({Path(spec.wind_file).name})"
        described = {"wind_file": spec.wind_file, "wind_file_sha256": _file_sha256(spec.wind_file)}
    else:
        field_name = "IEC 61400-1 field" if spec.turbulence == "iec" else "the paper's AR(1) field"
        label = f"turbine f0 of blade 1 (V0 = {spec.V0:g} m/s, I = {spec.I:g}, seed {spec.seed}) in {field_name}"
        described = {f"turbulence_{k}": v for k, v in turb.attrs().items() if isinstance(v, int | float | str)}
    ds.attrs |= {
        COMMAND_ATTR: "loads",
        "label": label,
        "V0": spec.V0,
        "I": spec.I,
        "seed": spec.seed,
        "turbulence": spec.turbulence if spec.wind_file is None else "file",
        "covariance": spec.covariance if spec.turbulence == "paper" else "",
        "length_scale": spec.L if spec.turbulence == "paper" else "",
        "shear": spec.shear if spec.turbulence == "iec" and spec.wind_file is None else "",
        "grid": f"{g.ny} x {g.nz} points over {g.width:g} m x {g.height:g} m, hub at {g.z_hub:g} m",
        **described,
        "model_hash": load_model("turbine13").manifest["manifest_sha256"],
        **({} if spec.deck is None else {"deck": spec.deck, "deck_sha256": deck_sha256(spec.deck)}),
        "cache_key": spec.key(),
        **{f"meta.{k}": v for k, v in (("V0", spec.V0), ("I", spec.I), ("seed", spec.seed))},
    }
    ds.attrs[CHECKSUM_ATTR] = data_sha256(ds)
    return ds


def _canonical(value) -> bytes:
    """An attribute's value as it reads back from NetCDF 3 whatever its type there (float64, int32, str)."""
    if isinstance(value, str | bytes):
        return b"s" + (value.encode() if isinstance(value, str) else value)
    arr = np.asarray(value)
    if arr.dtype.kind in "biuf":
        return b"n" + ",".join(float(v).hex() for v in arr.ravel()).encode()
    return b"s" + str(value).encode()


def data_sha256(ds) -> str:
    """sha256 of a loads dataset as it reads back from its NetCDF file: every variable and attribute.

    Each variable (coordinates included) by name, shape and values as float64 (a NaN as one NaN), with
    its attributes; then the global attributes but `CHECKSUM_ATTR`. Types that NetCDF 3 changes (an int
    stored as int32, a bool as a byte) hash alike on both sides.
    """
    h = hashlib.sha256()
    for name in sorted(ds.variables):
        var = ds.variables[name]
        values = np.asarray(var.values, dtype="<f8")
        values = np.where(np.isnan(values), math.nan, values)
        h.update(f"\0var\0{name}\0{values.shape}\0".encode())
        h.update(values.tobytes())
        for k in sorted(var.attrs):
            h.update(f"\0{k}\0".encode() + _canonical(var.attrs[k]))
    for k in sorted(ds.attrs):
        if k != CHECKSUM_ATTR:
            h.update(f"\0attr\0{k}\0".encode() + _canonical(ds.attrs[k]))
    return h.hexdigest()


def _written_by_loads(path: Path) -> bool:
    """True when `path` is a NetCDF file that `write_loads` wrote (its global attribute says so)."""
    import xarray as xr  # noqa: PLC0415

    try:
        with xr.open_dataset(path, engine="scipy", decode_times=False) as ds:
            return ds.attrs.get(COMMAND_ATTR) == "loads"
    except (OSError, ValueError, TypeError):
        return False


def write_loads(
    spec: LoadSpec,
    path,
    *,
    progress: Callable[[int, int], None] | None = None,
    backend: str = "compiled",
) -> Path:
    """Run `turbine_loads` and write it to the NetCDF file `path` as one transaction (`output_file`).

    The target is checked (writable, free space, not a foreign file) before the run; an existing file is
    replaced only when a loads run wrote it.
    """
    return _write(spec, path, _written_by_loads, progress=progress, backend=backend)


def _write(spec: LoadSpec, path, replaceable, *, progress=None, backend: str = "compiled") -> Path:
    from rollersim.core.outputs import output_file  # noqa: PLC0415

    n = spec.t / spec.dt + 1
    with output_file(path, expected_bytes=int(_BYTES_PER_SAMPLE * n), replaceable=replaceable) as staged:
        turbine_loads(spec, progress=progress, backend=backend).to_netcdf(staged, engine="scipy")
    return Path(path)


def cache_path(spec: LoadSpec) -> Path:
    """Where the cached load of `spec` lives: ``cache_dir()/loads/<key>.nc``."""
    from rollersim.core.artefacts import cache_dir  # noqa: PLC0415

    return cache_dir() / "loads" / f"{spec.key()}.nc"


_SHA256 = re.compile(r"^[0-9a-f]{64}$")


def unusable(path: Path, key: str) -> str | None:
    """Why the cached file `path` cannot be used as the load of `key` (None: it can; module docstring)."""
    import xarray as xr  # noqa: PLC0415

    if not os.path.lexists(path):
        return "is missing"
    try:
        with xr.open_dataset(path, engine="scipy", decode_times=False) as ds:
            ds.load()
    # Whatever a truncated or foreign file makes the NetCDF reader raise: the file is unusable either way.
    except Exception:
        return "is unreadable (truncated, or not a NetCDF file)"
    if ds.attrs.get(COMMAND_ATTR) != "loads":
        return "was not written by rollersim loads"
    if CHECKSUM_ATTR not in ds.attrs:
        return "has no checksum (an older rollersim wrote it)"
    if data_sha256(ds) != ds.attrs[CHECKSUM_ATTR]:
        return "is damaged (its data do not match their checksum)"
    if ds.attrs.get("cache_key") != key:
        return "holds another load (its key is not this one's)"
    return None


#: spec → the Future of its wind field, generated by `prefetch`'s thread and taken by `turbine_loads`.
_PREFETCHED: dict = {}


def _generated(field):
    """`field` with its record generated (an IEC field's `generate`; a TurbSim file is read already)."""
    if hasattr(field, "generate"):
        field.generate()  # cached in the field: its run reads it from memory
    return field


def _entry(spec: LoadSpec) -> tuple[Path, str]:
    """The cache file of `spec` and the key it must hold."""
    path = cache_path(spec)
    # `cache_path` names the entry by its key; a path named otherwise (tests) is checked against spec.key().
    return path, path.stem if _SHA256.match(path.stem) else spec.key()


def prefetch(spec: LoadSpec) -> None:
    """Start the work of `spec`'s loads in the background, unless they are cached already.

    For a caller with other work before the loads (the consistent reduced model's linearisation): the two C
    compiles of a cold cache (`rollersim.turbine.run.prefetch`) and the wind field's generation then run beside
    it, and `turbine_loads` waits for them. Compiles and FFTs release the GIL.
    """
    path, key = _entry(spec)
    if spec in _PREFETCHED or unusable(path, key) is None:
        return
    from rollersim.core import background  # noqa: PLC0415
    from rollersim.turbine import run  # noqa: PLC0415
    from rollersim.turbine.wind_input import as_wind  # noqa: PLC0415

    field = spec.field()
    run.prefetch(run.build(as_wind(field), **deck_inputs(spec)))  # the Coupled `turbine_loads` builds: the same key
    _PREFETCHED[spec] = background.pool("wind").submit(_generated, field)


def cached_loads(spec: LoadSpec, *, progress: Callable[[int, int], None] | None = None) -> Path:
    """The cached loads file of `spec`, verified, or generated first when missing or unusable (module docstring)."""
    path, key = _entry(spec)
    if unusable(path, key) is None:
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    # One generator per entry: a concurrent process blocks on this lock (released by the kernel if the
    # holder dies), then finds the file written instead of computing it again.
    fd = os.open(path.with_name(f".{path.stem}.gen.lock"), os.O_RDWR | os.O_CREAT, 0o644)
    try:
        lock_descriptor(fd)  # portable: flock on POSIX, LockFileEx on Windows
        why = unusable(path, key)
        if why is not None:
            if why != "is missing":
                warnings.warn(f"cached turbine load {path} {why}; generating it again", RuntimeWarning, stacklevel=2)
            # The cache is rollersim's own folder and the entry's name its key: whatever is there is replaced.
            _write(spec, path, True, progress=progress)
    finally:
        os.close(fd)
    return path


#: The parts of blade 1's edgewise modal load a study may take: the whole f0 or its aerodynamic part.
PARTS = {"total": "f0", "aero": "f0aero_1"}
#: The part every path takes unless told otherwise (issue 17): a loads file's ``f0`` variable, `turbine_load`,
#: ``TurbineResult.f0``, ``rollersim simulate``/``sweep``/``optimize`` (with or without ``--load FILE``). The
#: whole f0 with the consistent reduced model (`rollersim.turbine.reduced`) reproduces the turbine's edgewise
#: motion of blade 1; the aerodynamic part alone misses the blade's gravity and the inertial coupling. The
#: paper's studies take the aerodynamic part explicitly (`rollersim.studies.common.LOAD_PART`).
DEFAULT_PART = "total"


def turbine_load(spec: LoadSpec, *, part: str = DEFAULT_PART, progress: Callable[[int, int], None] | None = None):
    """Blade 1's edgewise modal load of `spec` as a `rollersim.LoadRecord`, from the cache (generated once).

    `part` ``"total"`` is f0_1 (every term the 2-DOF model lacks, `rollersim.turbine.channels.F0_DEFINITION`),
    ``"aero"`` its aerodynamic part f0aero_1 alone (the reading of the paper's f0 in
    `rollersim.turbine.channels.F0_DEFINITION`, without gravity
    and the inertial coupling); both come from the same cached run.
    """
    from rollersim.loads.format import read_load  # noqa: PLC0415

    if part not in PARTS:
        raise InputError(f"part = {part!r}; allowed: {', '.join(PARTS)}")
    record = read_load(cached_loads(spec, progress=progress), variable=PARTS[part])
    if part == "total":
        return record
    return replace(record, label=f"{record.label}, aerodynamic part", meta={**record.meta, "part": part})
