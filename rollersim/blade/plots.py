"""Figures in the layout of the paper's Fig. 11: time series and Fourier amplitude spectra of q and θ."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

# Figure with an explicit Agg canvas rather than pyplot: no display, and no global figure state
# shared with (or leaked to) the rest of the program.
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rollersim.blade.analysis import fourier_amplitude
from rollersim.core.outputs import output_file
from rollersim.core.validation import InputError, check_finite, check_range

_DPI = 130


def _checked(results) -> list:
    """Return the results as a list after checking their attributes, lengths and finiteness."""
    items = list(results)
    if not items:
        raise InputError("results must hold at least one result to plot")
    for i, r in enumerate(items):
        for attr in ("t", "q", "theta", "label", "load_label"):
            if not hasattr(r, attr):
                raise InputError(f"results[{i}] has no attribute {attr!r}")
        n = np.size(r.t)
        if n < 2:
            raise InputError(f"results[{i}].t has {n} sample(s); at least 2 are needed")
        for attr in ("q", "theta"):
            value = getattr(r, attr)
            if value is None:
                continue
            if np.size(value) != n:
                raise InputError(
                    f"results[{i}].{attr} has {np.size(value)} samples but results[{i}].t has {n}; they must be equal"
                )
            check_finite(f"results[{i}].{attr}", value)
    return items


def _title(items: list, title: str | None) -> str:
    """Compose the suptitle: the given title and the load(s) used, flagged when any load is synthetic."""
    loads = list(dict.fromkeys(r.load_label for r in items))
    synthetic = any("synthetic" in label.lower() for label in loads)
    base = title if title is not None else "Edgewise tip displacement q and roller angle θ"
    prefix = "synthetic load (stand-in, not the 13-DOF turbine model)" if synthetic else "load"
    return f"{base}\n{prefix}: {'; '.join(loads)}"


def plot_response(
    results: Sequence,
    path: str | os.PathLike,
    *,
    title: str | None = None,
    omega0: float | None = None,
    Omega: float | None = None,
    eta: float | None = None,
) -> Path:
    """Draw the paper's Fig. 11 panels for one or more responses and save them as a PNG, atomically.

    Panels: (a) q(t) (m), (b) Fourier amplitude of q against ω (rad/s), (c) θ(t) (rad), (d) Fourier
    amplitude of θ. Spectra use `rollersim.blade.analysis.fourier_amplitude` with the mean removed.

    Parameters
    ----------
    results : sequence
        Objects with attributes ``t`` (s, uniform), ``q`` (m), ``theta`` (rad, or None for a blade
        without damper: drawn only in (a) and (b)), ``label`` (legend entry) and ``load_label``. When a
        load label contains "synthetic", the figure's title says "synthetic load".
    path : str or os.PathLike
        The PNG to write (130 dpi); parent directories are created. Nothing is left on failure.
    title : str, optional
        First line of the figure title.
    omega0, Omega : float, optional
        The blade's edgewise frequency and the rotor speed (rad/s); when given, marked on both spectra,
        and the ω axis is cut at twice the larger of them (otherwise at 1.5 times the ω below which
        99 % of the power of every spectrum lies).
    eta : float, optional
        The reduction ratio of eq. (25) of the pair, written on panel (a).

    Time runs from each record's first sample (a turbine load starts after its start-up), so that every
    figure's time axis has the same origin. The lines are drawn half transparent, the first result on top:
    where a controlled response overlaps the uncontrolled one, both stay visible.

    Returns
    -------
    pathlib.Path
        `path`.
    """
    items = _checked(results)
    marks = {}
    if omega0 is not None:
        marks["ω0"] = check_range("omega0", omega0, 0.0, lo_open=True, unit="rad/s")
    if Omega is not None:
        marks["Ω"] = check_range("Omega", Omega, 0.0, lo_open=True, unit="rad/s")

    fig = Figure(figsize=(11.0, 7.5))
    FigureCanvasAgg(fig)
    # Fixed margins for this fixed size: constrained layout would draw the figure twice.
    fig.subplots_adjust(left=0.07, right=0.985, bottom=0.07, top=0.87, wspace=0.22, hspace=0.32)
    ax_q, ax_aq, ax_th, ax_ath = fig.subplots(2, 2).ravel()
    # Upper ω of the spectra when no frequency is marked: where 99 % of any spectrum's power lies.
    omega_top = 0.0
    for i, r in enumerate(items):
        # One colour per result in every panel, so that (a)'s legend identifies the lines of all four.
        color = f"C{i % 10}"
        t = np.asarray(r.t, dtype=float)
        dt = (t[-1] - t[0]) / (t.size - 1)
        t = t - t[0]
        series = [(ax_q, ax_aq, r.q)]
        if r.theta is not None:
            series.append((ax_th, ax_ath, r.theta))
        z = len(items) - i  # the first result on top
        for ax_t, ax_f, x in series:
            ax_t.plot(t, x, lw=0.6, color=color, label=r.label, alpha=0.7, zorder=z)
            omega, amplitude = fourier_amplitude(x, dt)
            ax_f.plot(omega, amplitude, lw=0.8, color=color, alpha=0.8, zorder=z)
            power = np.cumsum(amplitude**2)
            if power[-1] > 0:
                omega_top = max(omega_top, omega[np.searchsorted(power, 0.99 * power[-1])])

    if not any(r.theta is not None for r in items):
        for ax in (ax_th, ax_ath):
            ax.text(0.5, 0.5, "no roller damper", ha="center", va="center", transform=ax.transAxes)
            ax.set_xticks([])
            ax.set_yticks([])
    for ax_f in (ax_aq, ax_ath):
        for name, value in marks.items():
            ax_f.axvline(value, color="0.4", ls="--", lw=0.8)
            ax_f.annotate(
                f"{name} = {value:.3g} rad/s",
                (value, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(3, -12),
                textcoords="offset points",
                fontsize=8,
                color="0.3",
            )
        if marks:
            ax_f.set_xlim(0.0, 2.0 * max(marks.values()))
        elif omega_top > 0:
            ax_f.set_xlim(0.0, 1.5 * omega_top)
        else:
            ax_f.set_xlim(left=0.0)
    for ax, panel, ylabel in (
        (ax_q, "(a)", "q (m)"),
        (ax_aq, "(b)", "Fourier amplitude of q (m)"),
        (ax_th, "(c)", "θ (rad)"),
        (ax_ath, "(d)", "Fourier amplitude of θ (rad)"),
    ):
        ax.set_title(panel, loc="left")
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.3)
    for ax in (ax_q, ax_th):
        ax.set_xlabel("t (s, from the record's start)")
    if eta is not None:
        ax_q.text(
            0.01,
            0.97,
            f"η = {100 * eta:.2f} % (eq. 25)",
            transform=ax_q.transAxes,
            va="top",
            fontsize=9,
            bbox={"facecolor": "white", "edgecolor": "0.6", "alpha": 0.9},
        )
    for ax in (ax_aq, ax_ath):
        ax.set_xlabel("ω (rad/s)")
    ax_q.legend(fontsize=8, loc="upper right")
    fig.suptitle(_title(items, title), fontsize=11)

    with output_file(path, replaceable=True) as staged:
        fig.savefig(staged, format="png", dpi=_DPI)
    return Path(path)
