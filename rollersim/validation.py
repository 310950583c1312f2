"""One place for input checks: every error names the field and its allowed range."""

from __future__ import annotations

import math

import numpy as np


class InputError(ValueError):
    """A user-supplied value is outside its allowed range; the message names the field and the range."""


def check_finite(name: str, value) -> None:
    """Raise `InputError` if `value` (scalar or array) holds NaN or infinity."""
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr.ravel()))[0])
        where = f" (first at index {bad})" if arr.ndim else ""
        raise InputError(f"{name} must be finite; got NaN or inf{where}")


def check_range(
    name: str,
    value: float,
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> float:
    """Check lo <= value <= hi (a bound is excluded when `*_open`); return the value as float.

    Parameters
    ----------
    name : str
        Field name as the user knows it (e.g. ``"damper.Re"``).
    value : float
        The value to check.
    lo, hi : float
        Bounds of the allowed range.
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    unit : str
        Unit shown in the message.
    """
    check_finite(name, value)
    v = float(value)
    below = v <= lo if lo_open else v < lo
    above = v >= hi if hi_open else v > hi
    if below or above:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        u = f" {unit}" if unit else ""
        raise InputError(f"{name} = {v:g}{u} is outside the allowed range {left}{lo:g}, {hi:g}{right}{u}")
    return v
