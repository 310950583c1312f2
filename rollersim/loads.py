"""Edgewise modal loads f0(t) on the blade (paper eq. 20).

A validated record, a seeded synthetic stand-in for the 13-DOF turbine model, and CSV / NetCDF I/O.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
import os
from pathlib import Path

import numpy as np
from scipy import signal

from rollersim.io import atomic_output, atomic_write_text
from rollersim.params import OMEGA_RATED, PAPER_TABLE1
from rollersim.validation import InputError, check_finite, check_range

# Relative tolerance on the time step. Times written in decimal (e.g. "599.99") carry a rounding error of
# about 1.1e-16·|t| each, so a step between two of them is off by up to ~2.2e-16·|t|: 1e-9·dt accepts
# every record with |t|/dt below ~4.5e6 samples (12.5 h at dt = 0.01 s), while a dropped, repeated or
# jittered sample (a deviation of order dt, or >= 1e-6·dt for any real logger) is still caught.
_DT_RTOL = 1e-9

# The paper's blade (Table 1), on which the synthetic load's default amplitudes are calibrated.
_PAPER_M0 = PAPER_TABLE1["m0"]  # kg
_PAPER_K0 = PAPER_TABLE1["k0"]  # N/m
_PAPER_OMEGA = OMEGA_RATED  # rad/s (12.1 rpm)
# Static stiffness of the rotating-frame SDOF m0 q'' + c0 q' + (k0 − Ω² m0) q = f0.
_PAPER_K_EFF = _PAPER_K0 - _PAPER_OMEGA**2 * _PAPER_M0  # N/m

DEFAULT_MEAN = 0.225 * _PAPER_K_EFF
"""Default mean load (N): gives the paper's mean tip displacement 0.225 m (Fig. 11) on its blade."""
DEFAULT_HARMONIC_1P = 0.04 * _PAPER_K_EFF
"""Default 1P amplitude (N): 0.04 m quasi-static (0.0416 m dynamically amplified) on the paper's blade."""
DEFAULT_NOISE_STD = 0.0106 * _PAPER_K_EFF
"""Default expected standard deviation (N) of the noise: calibrated for σ_q = 0.168 m on the paper's blade."""
DEFAULT_BAND = (0.7, 1.3)
"""Default pass band of the noise, as multiples of ω0."""

# Butterworth band-pass of order 2·N: with N = 4 about 90 % of the noise variance lies inside the band.
_FILTER_N = 4
# The filter's warm-up is the number of samples over which its slowest pole decays by this factor.
_WARMUP_DECAY = 1e-9


def _time_problem(t: np.ndarray) -> tuple[int, str] | None:
    """Return (first bad index, what is wrong) if `t` is not strictly increasing and uniform, else None."""
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        return k, f"must be strictly increasing; t[{k}] = {t[k]!r} s follows t[{k - 1}] = {t[k - 1]!r} s"
    # The median step is the reference: a single gap or repeat then gets flagged where it is,
    # whereas the mean step would be pulled off and flag the first step instead.
    dt = float(np.median(step))
    bad = np.flatnonzero(np.abs(step - dt) > _DT_RTOL * dt)
    if bad.size:
        k = int(bad[0]) + 1
        return k, (
            f"must be uniformly spaced; t[{k}] − t[{k - 1}] = {step[k - 1]!r} s but the median step is "
            f"{dt!r} s (allowed deviation {_DT_RTOL:g}·dt)"
        )
    return None


@dataclasses.dataclass(frozen=True, eq=False)
class LoadRecord:
    """An edgewise modal load time series f0(t) on a uniform time grid.

    Parameters
    ----------
    t : array_like
        Sample times (s): 1-D, strictly increasing, uniformly spaced (relative tolerance 1e-9 on the
        step), starting at any t0. Stored as a read-only float copy.
    f0 : array_like
        Edgewise modal load (N) at `t`, the f0 of the paper's eq. (20); same length as `t`, finite.
    label : str
        Human-readable description; synthetic loads carry the word "synthetic".
    synthetic : bool
        True when the load is a generated stand-in, not the output of a turbine model or a measurement.
    meta : dict of str to str or float
        Provenance, e.g. the seed and the generator's parameters. Stored as a copy.

    Raises
    ------
    InputError
        If any of the conditions above is violated; the message names the field (``load.t``,
        ``load.f0``, ...) and, for array values, the first offending index.
    """

    t: np.ndarray
    f0: np.ndarray
    label: str
    synthetic: bool
    meta: dict[str, str | float] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("t", "f0"):
            try:
                # A copy, so that the record cannot be changed through the caller's array.
                a = np.array(getattr(self, name), dtype=float)
            except (TypeError, ValueError) as exc:
                raise InputError(f"load.{name} must be an array of numbers ({exc})") from exc
            if a.ndim != 1:
                raise InputError(f"load.{name} must be 1-D; got shape {a.shape}")
            arrays[name] = a
        t, f0 = arrays["t"], arrays["f0"]
        if t.size != f0.size:
            raise InputError(f"load.t has {t.size} samples but load.f0 has {f0.size}; they must be equal")
        if t.size < 2:
            raise InputError(f"load has {t.size} sample(s); at least 2 are needed to define the time step")
        check_finite("load.t", t)
        check_finite("load.f0", f0)
        problem = _time_problem(t)
        if problem is not None:
            k, what = problem
            raise InputError(f"load.t {what} (first at index {k})")
        if not isinstance(self.label, str):
            raise InputError(f"load.label must be a str; got {type(self.label).__name__}")
        if not isinstance(self.synthetic, bool | np.bool_):
            raise InputError(f"load.synthetic must be a bool; got {type(self.synthetic).__name__}")
        meta = dict(self.meta)
        for key, value in meta.items():
            if not isinstance(key, str):
                raise InputError(f"load.meta keys must be str; got {key!r}")
            if not isinstance(value, str | numbers.Real):
                raise InputError(f"load.meta[{key!r}] must be a str or a number; got {type(value).__name__}")
            # numpy scalars (e.g. from NetCDF attributes) as Python numbers, so that they print and
            # serialise like the numbers they are.
            if isinstance(value, np.generic):
                meta[key] = value.item()
        t.flags.writeable = False
        f0.flags.writeable = False
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "f0", f0)
        object.__setattr__(self, "synthetic", bool(self.synthetic))
        object.__setattr__(self, "meta", meta)

    @property
    def dt(self) -> float:
        """Time step (s), from the first and last sample (more accurate than any single difference)."""
        return float((self.t[-1] - self.t[0]) / (self.t.size - 1))

    @property
    def t_end(self) -> float:
        """Time of the last sample (s)."""
        return float(self.t[-1])

    def check_matches(self, dt: float, n_steps: int) -> None:
        """Raise `InputError` unless this load can drive a run of `n_steps` steps of `dt`.

        Parameters
        ----------
        dt : float
            The simulation's time step (s); must equal the record's within a relative 1e-9.
        n_steps : int
            Number of steps of the run, which needs ``n_steps + 1`` load samples (t = 0, dt, …, t_end).
        """
        dt = check_range("dt", dt, 0.0, math.inf, lo_open=True, unit="s")
        if isinstance(n_steps, bool) or not isinstance(n_steps, numbers.Integral) or n_steps < 1:
            raise InputError(f"n_steps must be an integer in [1, inf); got {n_steps!r}")
        if abs(self.dt - dt) > _DT_RTOL * dt:
            raise InputError(
                f"load.dt = {self.dt!r} s differs from the simulation's dt = {dt!r} s "
                f"(allowed relative difference {_DT_RTOL:g}); resample the load or change dt"
            )
        need = int(n_steps) + 1
        if self.t.size != need:
            raise InputError(
                f"load has {self.t.size} samples; a run of t_end={n_steps * dt:g} s at dt={dt:g} s "
                f"needs {need} (t = 0, dt, …, t_end)"
            )


def _check_band(band, omega0: float, dt: float) -> tuple[float, float]:
    """Validate the relative pass band against ω0 and the Nyquist frequency; return it as floats."""
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError) as exc:
        raise InputError(f"band must be a pair (lo, hi) of multiples of omega0; got {band!r}") from exc
    lo = check_range("band[0]", lo, 0.0, math.inf, lo_open=True)
    hi = check_range("band[1]", hi, lo, math.inf, lo_open=True)
    nyquist = math.pi / dt
    if hi * omega0 >= nyquist:
        raise InputError(
            f"band[1]·omega0 = {hi * omega0:g} rad/s must be below the Nyquist frequency π/dt = "
            f"{nyquist:g} rad/s; allowed band[1] is ({lo:g}, {nyquist / omega0:g})"
        )
    return lo, hi


def synthetic_load(
    t_end: float,
    dt: float,
    *,
    omega0: float,
    Omega: float,
    seed: int = 0,
    mean: float = DEFAULT_MEAN,
    harmonic_1p: float = DEFAULT_HARMONIC_1P,
    noise_std: float = DEFAULT_NOISE_STD,
    band: tuple[float, float] = DEFAULT_BAND,
) -> LoadRecord:
    """Generate a seeded synthetic edgewise modal load, a stand-in for the 13-DOF turbine model.

    This is **not physics**: it imitates the character of the paper's turbulence-induced load until the
    turbine model exists. On t = 0, dt, …, t_end,

        f0(t) = mean + harmonic_1p · sin(Ω t) + n(t),

    - ``mean``: the mean aerodynamic edgewise load;
    - ``harmonic_1p · sin(Ω t)``: a 1P harmonic, the blade's self-weight seen in the rotating frame, in
      phase with the gravity terms of eq. (21) (blade 1 at azimuth Ψ = Ωt);
    - n(t): zero-mean Gaussian noise concentrated around the blade's edgewise frequency. White noise from
      ``numpy.random.Generator(PCG64(seed))`` is filtered by a Butterworth band-pass of order 8 (SOS form)
      with -3 dB edges at ``band[0]·ω0`` and ``band[1]·ω0``; about 90 % of the variance of n lies in that
      band. The filter is causal (``scipy.signal.sosfilt``) and the first ``warmup_samples`` outputs
      are discarded (the filter's slowest pole has decayed by 1e-9 over them), so n is stationary from
      t = 0. Causal filtering also makes a shorter record, for the same seed, dt and band, an exact
      prefix of a longer one (``sosfiltfilt`` would not). The noise is divided by the filter's noise
      gain (the root of the sum of its squared impulse response over the warm-up), so that the
      *expected* standard deviation of n is ``noise_std``; a realisation scatters around it.

    Parameters
    ----------
    t_end : float
        Duration (s); a whole number of steps `dt` (within 1e-9·dt).
    dt : float
        Time step (s).
    omega0 : float
        The blade's edgewise angular frequency ω0 (rad/s), centre of the noise band.
    Omega : float
        Rotor speed Ω (rad/s), frequency of the 1P harmonic.
    seed : int
        Seed of the PCG64 generator; the same seed gives an identical load.
    mean : float
        Mean load (N). Default ``0.225 m × k_eff`` = 12 580 N, with the paper's
        k_eff = k0 − Ω² m0 = 55 913 N/m.
    harmonic_1p : float
        Amplitude of the 1P harmonic (N). Default ``0.04 m × k_eff`` = 2 237 N (paper's blade).
    noise_std : float
        Expected standard deviation of n(t) (N). Default ``0.0106 m × k_eff`` = 593 N (paper's blade).
    band : tuple of float
        Pass band of the noise as multiples (lo, hi) of `omega0`; ``hi·omega0`` must be below π/dt.

    Returns
    -------
    LoadRecord
        With ``synthetic=True``, a label containing "synthetic" and a `meta` recording the generator,
        the seed and every parameter (including the derived ``warmup_samples``).

    Notes
    -----
    The defaults are calibrated on the paper's blade (Table 1: m0 = 1300 kg, k0 = 5.8e4 N/m, ζ0 = 0.005,
    Ω = 1.26711 rad/s, ω0 = √(k0/m0) = 6.679 rad/s) without damper, modelled as the linear
    rotating-frame SDOF m0 q̈ + c0 q̇ + (k0 − Ω² m0) q = f0 with c0 = 2 ζ0 m0 ω0, against Fig. 11's
    uncontrolled response (mean 0.225 m, standard deviation 0.1684 m, maximum 0.770 m over 600 s):

    - mean q = mean / k_eff = 0.225 m exactly (the SDOF is linear);
    - ``noise_std`` makes the *expected* σ_q, noise and 1P together, 0.168 m (computed from the filter's
      and the SDOF's frequency responses). One 600 s record scatters by about ±11 % (1σ) in σ_q,
      because the lightly damped response has a correlation time 1/(ζ ω) ≈ 30 s;
    - achieved, seed 0, t_end = 600 s, dt = 0.01 s, SDOF from rest (``scipy.signal.lsim``): mean
      0.2250 m, std 0.1355 m, max 0.6167 m. This realisation lies 19 % below the expected σ_q (1.7 times
      the realisation scatter); over seeds 0–39 the std averages 0.163 m (sd 0.019 m) and the maximum
      0.772 m (sd 0.078 m), the paper's peak factor (max − mean)/σ ≈ 3.2.
    """
    t_end = check_range("t_end", t_end, 0.0, math.inf, lo_open=True, unit="s")
    dt = check_range("dt", dt, 0.0, math.inf, lo_open=True, unit="s")
    n_steps = round(t_end / dt)
    if n_steps < 1 or abs(n_steps * dt - t_end) > _DT_RTOL * dt:
        raise InputError(f"t_end = {t_end:g} s must be a whole number (>= 1) of steps dt = {dt:g} s")
    omega0 = check_range("omega0", omega0, 0.0, math.inf, lo_open=True, unit="rad/s")
    Omega = check_range("Omega", Omega, 0.0, math.pi / dt, hi_open=True, unit="rad/s")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise InputError(f"seed must be an integer in [0, inf); got {seed!r}")
    mean = check_range("mean", mean, unit="N")
    harmonic_1p = check_range("harmonic_1p", harmonic_1p, unit="N")
    noise_std = check_range("noise_std", noise_std, 0.0, math.inf, unit="N")
    lo, hi = _check_band(band, omega0, dt)

    sos = signal.butter(_FILTER_N, [lo * omega0, hi * omega0], btype="bandpass", fs=2 * math.pi / dt, output="sos")
    _, poles, _ = signal.sos2zpk(sos)
    n_warm = math.ceil(math.log(_WARMUP_DECAY) / math.log(float(np.max(np.abs(poles)))))
    impulse = np.zeros(n_warm)
    impulse[0] = 1.0
    noise_gain = math.sqrt(float(np.sum(signal.sosfilt(sos, impulse) ** 2)))

    rng = np.random.Generator(np.random.PCG64(int(seed)))
    white = rng.standard_normal(n_warm + n_steps + 1)
    noise = signal.sosfilt(sos, white)[n_warm:] * (noise_std / noise_gain)
    t = np.arange(n_steps + 1) * dt
    f0 = mean + harmonic_1p * np.sin(Omega * t) + noise
    meta: dict[str, str | float] = {
        "generator": "rollersim.loads.synthetic_load",
        "bit_generator": "PCG64",
        "seed": int(seed),
        "t_end": t_end,
        "dt": dt,
        "omega0": omega0,
        "Omega": Omega,
        "mean": mean,
        "harmonic_1p": harmonic_1p,
        "noise_std": noise_std,
        "band_lo": lo,
        "band_hi": hi,
        "filter": f"Butterworth band-pass, order {2 * _FILTER_N}, SOS, causal sosfilt",
        "warmup_samples": n_warm,
    }
    return LoadRecord(t=t, f0=f0, label=f"synthetic edgewise load (seed {seed})", synthetic=True, meta=meta)


def _meta_value(text: str):
    """Decode a header value written by `write_load` (JSON); hand-written plain text is taken as is."""
    try:
        value = json.loads(text)
    except ValueError:
        return text
    return value if isinstance(value, str | numbers.Real) else text


def _read_csv(path: Path) -> LoadRecord:
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not UTF-8 text ({exc})") from exc
    label, synthetic, meta = path.name, False, {}
    header_line = None
    rows: list[tuple[float, float]] = []
    row_lines: list[int] = []
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        where = f"{path}, line {number}"
        if header_line is None:
            if line.startswith("#"):
                key, sep, value = line[1:].partition(":")
                key, value = key.strip(), value.strip()
                if sep and key == "label":
                    label = str(_meta_value(value))
                elif sep and key == "synthetic":
                    if value not in ("true", "false"):
                        raise InputError(f"{where}: synthetic must be 'true' or 'false'; got {value!r}")
                    synthetic = value == "true"
                elif sep and key.startswith("meta."):
                    meta[key[len("meta.") :]] = _meta_value(value)
                continue
            if line != "t,f0":
                raise InputError(
                    f"{where}: the header must be exactly 't,f0' (t in s, f0 in N), after optional '#' "
                    f"comment lines; got {raw!r}"
                )
            header_line = number
            continue
        if line.startswith("#"):
            raise InputError(f"{where}: comment lines are allowed only before the header 't,f0'")
        cells = line.split(",")
        if len(cells) != 2:
            raise InputError(f"{where}: {len(cells)} cells; every row needs 2 (t,f0)")
        values = []
        for column, (name, cell) in enumerate(zip(("t", "f0"), cells, strict=True), start=1):
            try:
                value = float(cell)
            except ValueError:
                raise InputError(f"{where}, column {column} ({name}): {cell.strip()!r} is not a number") from None
            if not math.isfinite(value):
                raise InputError(f"{where}, column {column} ({name}): {cell.strip()!r} must be finite")
            values.append(value)
        rows.append((values[0], values[1]))
        row_lines.append(number)
    if header_line is None:
        what = "the file is empty" if not any(s.strip() for s in lines) else "only comments and blank lines"
        raise InputError(f"{path}: no header line 't,f0' ({what})")
    if len(rows) < 2:
        raise InputError(
            f"{path}: {len(rows)} data row(s) after the header on line {header_line}; a load needs at least 2"
        )
    data = np.array(rows)
    problem = _time_problem(data[:, 0])
    if problem is not None:
        k, what = problem
        raise InputError(f"{path}, line {row_lines[k]}, column 1 (t): t {what}")
    return LoadRecord(t=data[:, 0], f0=data[:, 1], label=label, synthetic=synthetic, meta=meta)


_SECONDS = ("s", "second", "seconds")


def _read_netcdf(path: Path) -> LoadRecord:
    import xarray as xr  # noqa: PLC0415  (only NetCDF loads need xarray; CSV users do not pay its import)

    try:
        # Raw numbers in seconds: decoding would turn "seconds" into timedelta64 and drop sub-ns detail.
        ds = xr.open_dataset(path, decode_times=False, decode_timedelta=False)
    except (OSError, ValueError, TypeError) as exc:
        raise InputError(f"{path}: cannot be read as NetCDF ({exc})") from exc
    with ds:
        if "f0" not in ds.variables:
            raise InputError(f"{path}: no variable 'f0' (edgewise modal load, N); found {sorted(ds.variables)}")
        time_name = next((n for n in ("t", "time") if n in ds.variables), None)
        if time_name is None:
            raise InputError(f"{path}: no time variable 't' or coordinate 'time' (s); found {sorted(ds.variables)}")
        arrays = {}
        for name, unit_ok, unit in ((time_name, _SECONDS, "s"), ("f0", ("N", "newton", "newtons"), "N")):
            var = ds[name]
            if var.ndim != 1:
                raise InputError(f"{path}: variable {name} must be 1-D; got dimensions {var.dims}")
            units = str(var.attrs.get("units", unit)).strip()
            if units not in unit_ok and not (name == time_name and units.split(" since ")[0] in _SECONDS):
                raise InputError(f"{path}: variable {name} has units {units!r}; expected {unit}")
            if var.dtype.kind not in "iuf":
                raise InputError(f"{path}: variable {name} must be numeric; got dtype {var.dtype}")
            values = np.asarray(var.values, dtype=float)
            bad = np.flatnonzero(~np.isfinite(values))
            if bad.size:
                raise InputError(f"{path}: variable {name}, index {bad[0]}: must be finite; got {values[bad[0]]}")
            arrays[name] = values
        t, f0 = arrays[time_name], arrays["f0"]
        if t.size != f0.size:
            raise InputError(f"{path}: variable {time_name} has {t.size} values but f0 has {f0.size}")
        if t.size < 2:
            raise InputError(f"{path}: {t.size} sample(s); a load needs at least 2")
        problem = _time_problem(t)
        if problem is not None:
            k, what = problem
            raise InputError(f"{path}: variable {time_name}, index {k}: t {what}")
        attrs = dict(ds.attrs)
    synthetic = attrs.pop("synthetic", 0)
    if str(synthetic).lower() not in ("0", "1", "true", "false"):
        raise InputError(f"{path}: attribute synthetic must be 0 or 1 (or true/false); got {synthetic!r}")
    meta = {}
    for key, value in attrs.items():
        if key.startswith("meta."):
            if not isinstance(value, str) and np.ndim(value) != 0:
                raise InputError(f"{path}: attribute {key} must be one number or a text; got {value!r}")
            meta[key[len("meta.") :]] = value
    return LoadRecord(
        t=t,
        f0=f0,
        label=str(attrs.get("label", path.name)),
        synthetic=str(synthetic).lower() in ("1", "true"),
        meta=meta,
    )


def read_load(path: str | os.PathLike) -> LoadRecord:
    """Read an edgewise modal load from CSV (``.csv``) or NetCDF (``.nc``).

    CSV: optional ``#`` comment lines, then the header line exactly ``t,f0``, then one row per sample,
    t in s and f0 in N. Comment lines ``# label: …``, ``# synthetic: true|false`` and ``# meta.KEY: …``
    (as written by `write_load`; values in JSON, or plain text) restore the record's label, flag and meta.
    Blank lines are ignored.

    NetCDF: a 1-D variable ``f0`` (N) and a time variable ``t`` or coordinate ``time`` (s, or
    "seconds since …"); global attributes ``label``, ``synthetic`` (0/1) and ``meta.KEY`` as written by
    `write_load`.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    LoadRecord
        ``synthetic`` is False unless the file says otherwise; the label defaults to the file name.

    Raises
    ------
    InputError
        If the file is missing, empty or malformed (wrong or missing header, ragged row, non-numeric or
        non-finite cell, non-uniform time); the message names the file, the line (or index) and the column.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".csv", ".nc"):
        raise InputError(f"{p}: unsupported load file type {p.suffix!r}; expected .csv or .nc")
    if not p.is_file():
        raise InputError(f"{p}: load file does not exist")
    return _read_csv(p) if suffix == ".csv" else _read_netcdf(p)


def write_load(record: LoadRecord, path: str | os.PathLike) -> Path:
    """Write `record` atomically to CSV, or to NetCDF (netCDF3, scipy engine) when `path` ends in ``.nc``.

    The CSV holds ``#`` header comments with the label, the synthetic flag and every meta entry (JSON
    values), then ``t,f0`` and one row per sample with shortest round-trip float text, so that
    `read_load` gives back an identical record.

    Parameters
    ----------
    record : LoadRecord
        The load.
    path : str or os.PathLike
        Destination; parent directories are created.

    Returns
    -------
    pathlib.Path
        `path`.
    """
    p = Path(path)
    for key in record.meta:
        if any(c in key for c in ":\r\n") or not key:
            raise InputError(f"load.meta key {key!r} cannot be written: it must be non-empty, without ':' or newlines")
    if p.suffix.lower() == ".nc":
        import xarray as xr  # noqa: PLC0415  (see _read_netcdf)

        attrs = {"label": record.label, "synthetic": int(record.synthetic)}
        attrs.update({f"meta.{k}": v for k, v in record.meta.items()})
        ds = xr.Dataset(
            {"f0": ("t", record.f0, {"units": "N", "long_name": "edgewise modal load"})},
            coords={"t": ("t", record.t, {"units": "s"})},
            attrs=attrs,
        )
        with atomic_output(p) as tmp:
            ds.to_netcdf(tmp, engine="scipy")
        return p
    header = [
        "# rollersim edgewise modal load: t in s, f0 in N",
        f"# label: {json.dumps(record.label, ensure_ascii=False)}",
        f"# synthetic: {json.dumps(record.synthetic)}",
        *(f"# meta.{k}: {json.dumps(v, ensure_ascii=False)}" for k, v in record.meta.items()),
        "t,f0",
    ]
    rows = (f"{a!r},{b!r}" for a, b in zip(record.t.tolist(), record.f0.tolist(), strict=True))
    return atomic_write_text(p, "\n".join([*header, *rows]) + "\n")
