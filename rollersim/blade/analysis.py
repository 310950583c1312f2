"""Response statistics as the paper reports them: Fourier amplitude spectra, moments, reduction ratio."""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from rollersim.core.validation import InputError, check_finite, check_range


def _series(name: str, x) -> np.ndarray:
    """Return `x` as a finite 1-D float array of >= 2 samples; raise an `InputError` naming `name`."""
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be an array of numbers ({exc})") from exc
    if a.ndim != 1:
        raise InputError(f"{name} must be 1-D; got shape {a.shape}")
    if a.size < 2:
        raise InputError(f"{name} has {a.size} sample(s); at least 2 are needed")
    check_finite(name, a)
    return a


def fourier_amplitude(x, dt: float, *, detrend: str | None = "mean") -> tuple[np.ndarray, np.ndarray]:
    """One-sided Fourier amplitude spectrum of a uniformly sampled signal, against ω in rad/s.

    With X_k = ``numpy.fft.rfft(x)`` of N samples, the amplitude is 2|X_k|/N for 0 < k < N/2 and |X_k|/N
    at ω = 0 and (N even) at the Nyquist frequency. So a sinusoid A sin(ω t + φ) whose frequency is a bin
    ω_k = 2πk/(N dt) gives a peak of exactly A, and a constant c gives c at ω = 0. No window is applied
    (as for the paper's Fig. 11): a sinusoid between two bins gives a peak between 2/π ≈ 0.64 A (half
    way) and A, with its energy leaking into the neighbouring bins.

    Parameters
    ----------
    x : array_like
        Signal, 1-D, finite, at least 2 samples (any unit; the amplitude has the same unit).
    dt : float
        Sampling interval (s).
    detrend : {"mean", "linear", None}
        Removed before the transform: the mean (so the ω = 0 bin is 0 and the plot is not dominated by
        the static part), a least-squares line, or nothing.

    Returns
    -------
    omega : numpy.ndarray
        Angular frequencies 2πk/(N dt), k = 0 … N//2 (rad/s).
    amplitude : numpy.ndarray
        Amplitude at each `omega`, in the unit of `x`.
    """
    a = _series("x", x)
    dt = check_range("dt", dt, 0.0, math.inf, lo_open=True, unit="s")
    if detrend == "mean":
        a = a - a.mean()
    elif detrend == "linear":
        a = signal.detrend(a, type="linear")
    elif detrend is not None:
        raise InputError(f"detrend must be 'mean', 'linear' or None; got {detrend!r}")
    n = a.size
    amplitude = np.abs(np.fft.rfft(a)) * (2.0 / n)
    # The ω = 0 bin and the Nyquist bin (even n) have no negative-frequency twin to fold in.
    amplitude[0] /= 2.0
    if n % 2 == 0:
        amplitude[-1] /= 2.0
    omega = 2.0 * math.pi * np.fft.rfftfreq(n, dt)
    return omega, amplitude


def response_stats(x) -> dict[str, float]:
    """Summary statistics of a response time series.

    Parameters
    ----------
    x : array_like
        Response, 1-D, finite, at least 2 samples (e.g. q in m or θ in rad).

    Returns
    -------
    dict of str to float
        ``mean``, ``std``, ``max``, ``max_abs`` and ``rms``, in the unit of `x`. ``std`` is the population
        standard deviation (ddof = 0): the record is the realisation being described, not a sample drawn
        to estimate a parent variance, and with it rms² = mean² + std² holds exactly. For the paper's
        records of 60 001 samples the choice changes σ by less than 1e-5 relative.
    """
    a = _series("x", x)
    return {
        "mean": float(a.mean()),
        "std": float(a.std(ddof=0)),
        "max": float(a.max()),
        "max_abs": float(np.abs(a).max()),
        "rms": float(np.sqrt(np.mean(a * a))),
    }


def _q_of(name: str, value) -> np.ndarray:
    """Return the edgewise displacement q of a result object (its ``.q``) or of an array given directly."""
    if hasattr(value, "q"):
        return _series(f"{name}.q", value.q)
    return _series(name, value)


def reduction_ratio(controlled, uncontrolled) -> float:
    """Reduction ratio of the edgewise response's standard deviation (paper eq. 25).

    η = (σ_q,0 − σ_q) / σ_q,0, with σ_q,0 and σ_q the population standard deviations of q without and
    with the damper. η = 0.3184 in the paper's Fig. 11; η < 0 means the damper made things worse.

    Parameters
    ----------
    controlled, uncontrolled : array_like or object with a ``q`` attribute
        Edgewise tip displacement q (m) of the blade with and without damper, 1-D, finite, same length
        (the same load and time grid).

    Returns
    -------
    float
        η (dimensionless).

    Raises
    ------
    InputError
        If the lengths differ or σ_q,0 = 0 (η is undefined).
    """
    q = _q_of("controlled", controlled)
    q0 = _q_of("uncontrolled", uncontrolled)
    if q.size != q0.size:
        raise InputError(
            f"controlled q has {q.size} samples but uncontrolled q has {q0.size}; "
            "η compares responses to the same load, so they must be equal"
        )
    sigma0 = float(q0.std())
    if sigma0 == 0.0:
        raise InputError("uncontrolled q has standard deviation 0; η = (σ_q,0 − σ_q)/σ_q,0 needs σ_q,0 > 0")
    return (sigma0 - float(q.std())) / sigma0


#: What `roller_rotations` counts, for outputs.
ROTATIONS_DESCRIPTION = (
    "full roller rotations: passages of theta through an odd multiple of pi, over the top of the track "
    "(theta = 0 at its bottom, radially outward), as the sweep's kernel counts them"
)


def roller_rotations(theta) -> int:
    """The number of times the roller passes over the top of its track: θ through an odd multiple of π.

    θ = 0 is the bottom of the track (radially outward), so a full turn relative to the blade passes the top
    once and counts one; a roller that goes over the top and comes back counts two. The definition of the
    sweep's kernel (`rollersim.optimize.sweep.trajectory_stats` and the compiled kernel): the changes of the
    nearest whole number of turns, round(θ/2π), summed; as there, a passage over the top and back between two
    samples goes uncounted.

    Parameters
    ----------
    theta : array_like
        Roller angle (rad), 1-D, finite, at least 2 samples.
    """
    turns = np.round(_series("theta", theta) / (2 * math.pi))
    return int(np.sum(np.abs(np.diff(turns))))


def comparison_attrs(blade, damper, controlled, uncontrolled) -> dict[str, float | str]:
    """What a controlled/uncontrolled pair concludes, as NetCDF attributes: the design, σ_q of both runs and η.

    Parameters
    ----------
    blade : rollersim.blade.params.BladeModal
    damper : rollersim.blade.params.RollerDamper
    controlled, uncontrolled : rollersim.blade.simulate.SimulationResult
        The runs with and without the damper, on the same load.

    Returns
    -------
    dict
        ``mass_ratio`` m/m0, ``freq_ratio`` ωd/ω0 (eq. 24), ``mu``, ``Re`` (m), ``x0`` (m from the hub centre),
        ``m`` and ``me`` (kg, eq. 8) and ``layout``, each prefixed ``design_``; ``sigma_q0`` and ``sigma_q`` (m)
        and ``eta`` (eq. 25). Each number has a ``…_units`` and a ``…_description`` attribute beside it (NetCDF
        attributes have no attributes of their own; ``1`` is the unit of a ratio, as in CF).
    """
    values = {
        "mass_ratio": (damper.m / blade.m0, "1", "roller mass over the blade's modal mass, m/m0"),
        # Against the frequency the tuning names (omega0, or the coupled mode's of a consistent reduced model).
        "freq_ratio": (
            damper.omega_d(blade) / blade.tuning_frequency, "1", f"omega_d over {blade.tuning_reference}"
        ),
        "mu": (damper.mu, "1", "rolling-friction coefficient"),
        "Re": (damper.Re, "m", "equivalent pendulum length R - r (eq. 8)"),
        "x0": (blade.x0_hub, "m", "damper position from the hub centre"),
        "m": (damper.m, "kg", "roller mass"),
        "me": (damper.me, "kg", "equivalent pendulum mass (eq. 8)"),
        "sigma_q0": (response_stats(uncontrolled.q)["std"], "m", "standard deviation of q without the damper"),
        "sigma_q": (response_stats(controlled.q)["std"], "m", "standard deviation of q with the damper"),
        "eta": (
            reduction_ratio(controlled, uncontrolled),
            "1", "reduction ratio (sigma_q0 - sigma_q)/sigma_q0 (eq. 25)",
        ),
    }
    attrs: dict[str, float | str] = {"design_layout": damper.layout}
    for name, (value, unit, what) in values.items():
        key = name if name in ("sigma_q0", "sigma_q", "eta") else f"design_{name}"
        attrs |= {key: float(value), f"{key}_units": unit, f"{key}_description": what}
    return attrs
