"""An edgewise modal load f0(t) on the blade (paper eq. 20) as a validated record on a uniform time grid.

`LoadRecord` applies item 7 of the load file format (`rollersim.loads.format`) to any record, read or made.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import numbers

import numpy as np

from rollersim.core.validation import InputError, as_written, check_finite, check_range

# Relative tolerance on the time step. Times written in decimal (e.g. "599.99") carry a rounding error of
# about 1.1e-16·|t| each, so a step between two of them is off by up to ~2.2e-16·|t| from the first step:
# 1e-9·dt accepts every record with |t|/dt below ~4.5e6 samples (12.5 h at dt = 0.01 s), while a dropped,
# repeated or jittered sample (a deviation of order dt, or >= 1e-6·dt for any real logger) is still caught.
DT_RTOL = 1e-9

# Samples per block when a record's time grid is checked: bounds the temporaries on any record length.
_TIME_BLOCK = 1 << 20


def _bad_steps(step, first: float):
    """True where a step (s) breaks the grid whose first step is `first` (s): format item 7.

    Works on floats and on arrays alike, with the same IEEE operations as the exported C reader's check
    (``!(s > 0) || fabs(s - s1) > DT_RTOL * s1``), so that all three decide alike to the last bit.
    """
    return ~(np.asarray(step) > 0) | (np.abs(step - first) > DT_RTOL * first)


def _step_problem(k: int, t_prev: float, t_k: float, first: float) -> str:
    """What is wrong with step k, from t[k−1] = `t_prev` to t[k] = `t_k` (s); `first` is t[1] − t[0] (s)."""
    step = t_k - t_prev
    if not step > 0:
        return f"must be strictly increasing; t[{k}] = {t_k!r} s follows t[{k - 1}] = {t_prev!r} s"
    return (
        f"must be uniformly spaced; t[{k}] − t[{k - 1}] = {step!r} s but the first step t[1] − t[0] is "
        f"{first!r} s (allowed deviation {DT_RTOL:g} of it)"
    )


def _time_problem(t: np.ndarray) -> tuple[int, str] | None:
    """Return (first bad index, what is wrong) if `t` (at least 2 samples) breaks format item 7, else None."""
    first = float(t[1] - t[0])
    for start in range(1, t.size, _TIME_BLOCK):
        bad = np.flatnonzero(_bad_steps(np.diff(t[start - 1 : start + _TIME_BLOCK]), first))
        if bad.size:
            k = start + int(bad[0])
            return k, _step_problem(k, float(t[k - 1]), float(t[k]), first)
    return None


@dataclasses.dataclass(frozen=True)
class _Owned:
    """An array made by this module's readers and referenced nowhere else: a record takes it uncopied."""

    array: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class LoadRecord:
    """An edgewise modal load time series f0(t) on a uniform time grid.

    Parameters
    ----------
    t : array_like
        Sample times (s): 1-D, at least 2, strictly increasing, uniformly spaced (every step within
        1e-9 of the first step, as item 7 of the load CSV format), starting at any t0. Stored as a
        read-only float copy.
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
            value = getattr(self, name)
            try:
                # A copy, so that the record cannot be changed through the caller's array (a reader's own
                # arrays need none: at 10 million samples the copy would double the memory of read_load).
                a = value.array if isinstance(value, _Owned) else np.array(value, dtype=float)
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
            raise InputError(f"n_steps must be an integer in [1, inf); got {as_written(n_steps)}")
        if abs(self.dt - dt) > DT_RTOL * dt:
            raise InputError(
                f"load.dt = {self.dt!r} s differs from the simulation's dt = {dt!r} s "
                f"(allowed relative difference {DT_RTOL:g}); resample the load or change dt"
            )
        need = int(n_steps) + 1
        if self.t.size != need:
            raise InputError(
                f"load has {self.t.size} samples; a run of t_end={n_steps * dt:g} s at dt={dt:g} s "
                f"needs {need} (t = 0, dt, …, t_end)"
            )


def load_sha256(load: LoadRecord) -> str:
    """sha256 of a load record's samples (t and f0 as little-endian float64): what a result was computed on."""
    h = hashlib.sha256()
    for a in (load.t, load.f0):
        h.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
    return h.hexdigest()
