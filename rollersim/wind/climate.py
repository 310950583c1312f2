"""A site's wind climate: how often each mean wind speed blows, and the turbulence it comes with.

Three sources, each giving the probability that the 10-min mean hub-height wind speed falls in a bin:

* an **IEC class** (IEC 61400-1 Ed. 3, clause 6.2, Table 1): V_ref = 50, 42.5, 37.5 m/s for classes I, II, III,
  the annual mean V_ave = 0.2 V_ref (clause 6.3.1.1) and a Rayleigh distribution of the 10-min means
  (eq. 8): P(V < v) = 1 − exp(−π (v / (2 V_ave))²);
* a **Weibull** distribution (shape k, scale A): P(V < v) = 1 − exp(−(v / A)^k) (the Rayleigh is k = 2,
  A = 2 V_ave / √π);
* a site's **bin table**, a CSV file of rows ``V, probability`` (m/s, -): each design bin takes the
  probabilities of the rows whose speed falls in it.

The turbulence of every source is the normal turbulence model of an IEC turbulence class (clause 6.3.1.3,
eq. 11): σ1 = I_ref (0.75 V_hub + 5.6 m/s), I_ref of Table 1 (A 0.16, B 0.14, C 0.12).

The design bins (`design_bins`) run from cut-in to cut-out in steps of a bin width (2 m/s by default, the
power-production fatigue set of IEC 61400-1 Ed. 3, Table 2, DLC 1.2); their loads are run at the bin centres.
"""

from __future__ import annotations

import csv
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rollersim.core.validation import InputError, as_written, check_range
from rollersim.wind.iec import I_REF, NTM_B, turbulence_class

#: V_ref of the wind turbine classes (m/s; IEC 61400-1 Ed. 3, Table 1).
V_REF = {"I": 50.0, "II": 42.5, "III": 37.5}
#: V_ave / V_ref (IEC 61400-1 Ed. 3, clause 6.3.1.1).
V_AVE_RATIO = 0.2
#: Tolerance on a bin table's total probability: the rows of a complete table sum to 1 (they may be rounded).
TABLE_SUM_TOLERANCE = 0.01
#: The climate kinds.
KINDS = ("iec", "weibull", "table")


def ntm_intensity(V: float, turb_class: str) -> float:
    """Turbulence intensity σ1 / V of the normal turbulence model at hub speed `V` (m/s; clause 6.3.1.3, eq. 11)."""
    return turbulence_class(turb_class) * (0.75 * V + NTM_B) / V


@dataclass(frozen=True)
class Climate:
    """The wind climate of a site (module docstring).

    Attributes
    ----------
    kind : {"iec", "weibull", "table"}
        The source.
    label : str
        One line naming it (``IEC class I B``, ``Weibull k = 2, A = 9 m/s``, the table's file).
    turb_class : str
        IEC turbulence class (A, B or C) of the normal turbulence model.
    k, A : float
        Weibull shape (-) and scale (m/s) (``iec``: the Rayleigh of the class; ``table``: NaN).
    table : tuple of (float, float)
        The rows (V m/s, probability) of a bin table (``table`` only).
    """

    kind: str
    label: str
    turb_class: str = "B"
    k: float = math.nan
    A: float = math.nan
    table: tuple[tuple[float, float], ...] = field(default=(), repr=False)

    def cdf(self, v: float) -> float:
        """P(V < v) of a Weibull or IEC climate."""
        if self.kind == "table":
            raise InputError("a bin table has no continuous distribution; use bin_probabilities")
        return 1.0 - math.exp(-((max(v, 0.0) / self.A) ** self.k)) if v > 0 else 0.0

    @property
    def mean(self) -> float:
        """Mean wind speed (m/s): A Γ(1 + 1/k), or the table's probability-weighted mean."""
        if self.kind == "table":
            v, p = np.array(self.table).T
            return float(np.sum(v * p) / np.sum(p))
        return self.A * math.gamma(1 + 1 / self.k)

    def bin_probabilities(self, edges) -> np.ndarray:
        """The probability of each bin [edges[i], edges[i+1]) (the last bin closed), one per bin.

        A bin table must have a row in every bin: a bin without one is an `InputError` naming it (the climate
        does not cover the operating range).
        """
        edges = np.asarray(edges, float)
        if self.kind != "table":
            return np.array([self.cdf(b) - self.cdf(a) for a, b in itertools.pairwise(edges)])
        v, p = np.array(self.table).T
        out = []
        for i, (a, b) in enumerate(itertools.pairwise(edges)):
            inside = (v >= a) & ((v < b) if i < len(edges) - 2 else (v <= b))
            if not inside.any():
                raise InputError(
                    f"{self.label}: no row in the wind bin [{a:g}, {b:g}] m/s; the table's speeds "
                    f"({v.min():g}–{v.max():g} m/s) must cover the operating range {edges[0]:g}–{edges[-1]:g} m/s "
                    "in every bin"
                )
            out.append(float(p[inside].sum()))
        return np.array(out)

    def attrs(self) -> dict:
        """The climate as flat attributes for outputs."""
        out = {"kind": self.kind, "label": self.label, "turbulence_class": self.turb_class, "mean_m_s": self.mean}
        if self.kind != "table":
            out |= {"weibull_k": self.k, "weibull_A_m_s": self.A}
        return out


def iec(wind_class: str = "I", turb_class: str = "B") -> Climate:
    """The Rayleigh climate of IEC wind class `wind_class` (I, II, III) with the NTM of `turb_class` (A, B, C)."""
    key = str(wind_class).strip().upper()
    if key not in V_REF:
        raise InputError(f"IEC wind class = {wind_class!r}; allowed: {', '.join(V_REF)}")
    tc = str(turb_class).strip().upper()
    turbulence_class(tc, "IEC turbulence class")
    v_ave = V_AVE_RATIO * V_REF[key]
    # Rayleigh = Weibull with k = 2, A = 2 V_ave / √π (IEC 61400-1 Ed. 3, eq. 8).
    return Climate(
        "iec", f"IEC class {key} {tc} (Rayleigh, V_ave = {v_ave:g} m/s)", tc, 2.0, 2 * v_ave / math.sqrt(math.pi)
    )


def weibull(k: float, A: float, turb_class: str = "B") -> Climate:
    """A Weibull climate of shape `k` (-) and scale `A` (m/s), with the NTM of `turb_class`."""
    check_range("--weibull k", k, 0, 20, lo_open=True)
    check_range("--weibull A", A, 0, 100, lo_open=True, unit="m/s")
    tc = str(turb_class).strip().upper()
    turbulence_class(tc, "IEC turbulence class")
    return Climate("weibull", f"Weibull k = {as_written(k)}, A = {as_written(A)} m/s", tc, float(k), float(A))


def bin_table(path, turb_class: str = "B") -> Climate:
    """A site's bin table from the CSV file `path`: rows ``V, probability`` (a header line allowed)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such bin table (CSV of V, probability)")
    rows = []
    with open(path, newline="", encoding="utf-8-sig") as f:
        for n, row in enumerate(csv.reader(f), start=1):
            cells = [c.strip() for c in row if c.strip()]
            if not cells or cells[0].startswith("#"):
                continue
            try:
                v, p = (float(c) for c in cells[:2])
            except ValueError:
                if not rows and n == 1:
                    continue  # the header
                raise InputError(f"{path}, line {n}: expected two numbers V, probability; found {row!r}") from None
            if len(cells) != 2:
                raise InputError(f"{path}, line {n}: expected two numbers V, probability; found {len(cells)} values")
            check_range(f"{path}, line {n}: V", v, 0, 100, unit="m/s")
            check_range(f"{path}, line {n}: probability", p, 0, 1)
            rows.append((v, p))
    if not rows:
        raise InputError(f"{path}: the bin table has no rows (CSV of V, probability)")
    total = sum(p for _, p in rows)
    if abs(total - 1) > TABLE_SUM_TOLERANCE:
        raise InputError(
            f"{path}: the probabilities sum to {total:.4g}; allowed 1 ± {TABLE_SUM_TOLERANCE:g} (every 10-min mean "
            "of the year falls in one row)"
        )
    tc = str(turb_class).strip().upper()
    turbulence_class(tc, "IEC turbulence class")
    return Climate("table", f"bin table {path.name}", tc, table=tuple(rows))


def design_bins(cut_in: float, cut_out: float, width: float) -> tuple[np.ndarray, np.ndarray]:
    """Bin edges from `cut_in` to `cut_out` (m/s) every `width` (the last bin may be narrower) and the centres."""
    check_range("--bin-width", width, 0, cut_out - cut_in, lo_open=True, unit="m/s")
    n = math.ceil((cut_out - cut_in) / width - 1e-9)
    edges = np.minimum(cut_in + width * np.arange(n + 1), cut_out)
    return edges, 0.5 * (edges[:-1] + edges[1:])


__all__ = ["I_REF", "Climate", "bin_table", "design_bins", "iec", "ntm_intensity", "weibull"]
