"""Lifetime fatigue over a wind climate: Miner's sum of the rainflow cycles of each wind bin, weighted by its time.

For a Wöhler curve N(S) = K S^−m (K the material's constant), the Miner damage of a record is
Σ_i n_i / N(S_i) = Σ_i n_i S_i^m / K. Over a life of T_life seconds a wind bin b of probability p_b, whose
records (all its seeds together) last T_b seconds and count cycles of Σ_i n_i S_i^m = S_b, contributes
p_b (T_life / T_b) S_b / K (IEC 61400-1 Ed. 3, clause 7.6.3: the damage of each load case scaled by its
expected number of occurrences). K is the material's and cancels from every comparison, so this module gives
the sum D = Σ_b p_b (T_life / T_b) S_b in (load unit)^m and the lifetime damage-equivalent load

    DEL_life = (D / N_eq)^(1/m),   N_eq = f_eq T_life,

the constant range that does the same damage in N_eq cycles (`rollersim.turbine.fatigue`'s 1-Hz DEL, over the
life). Two designs compare by D_with / D_without = (DEL_with / DEL_without)^m. Cycles are counted by the
`rainflow` package (ASTM E1049; `rollersim.turbine.fatigue.cycles`).
"""

from __future__ import annotations

import numpy as np

from rollersim.core.validation import InputError, check_range
from rollersim.turbine.fatigue import F_EQ_DEFAULT, cycles

#: Design life (years; IEC 61400-1 Ed. 3, clause 6.2: at least 20 years for classes I–III).
LIFE_YEARS = 20.0
#: Seconds of a year (365.25 days).
YEAR_S = 365.25 * 86400.0


def cycle_sum(signal, m: float) -> float:
    """Σ_i n_i S_i^m of the rainflow cycles of `signal` (ASTM E1049, half cycles 0.5): Miner's sum times K."""
    check_range("m", m, 0, lo_open=True, hi_open=True)
    counted = cycles(turning_points(signal))
    if not counted:
        return 0.0
    ranges, counts = np.array(counted).T
    return float(np.sum(counts * ranges**m))


def turning_points(signal) -> np.ndarray:
    """The reversals of `signal` (its first and last samples and every local extremum), in order.

    Rainflow counting sees only the reversals (ASTM E1049, clause 5.4.1), so counting them gives the same
    cycles as counting the whole record, at a fraction of the cost on a finely sampled one.
    """
    x = np.asarray(signal, float).ravel()
    if x.size < 3:
        return x
    d = np.diff(x)
    keep = d != 0
    x = np.concatenate([x[:1], x[1:][keep]])  # plateaus: one sample
    if x.size < 3:
        return x
    d = np.diff(x)
    turn = np.flatnonzero(d[:-1] * d[1:] < 0) + 1
    return x[np.concatenate([[0], turn, [x.size - 1]])]


def lifetime_sum(sums, durations, probabilities, years: float = LIFE_YEARS) -> float:
    """D = Σ_b p_b (T_life / T_b) S_b over the wind bins (module docstring).

    Parameters
    ----------
    sums : array_like
        S_b = Σ n_i S_i^m of each bin's records, all seeds together ((load unit)^m).
    durations : array_like
        T_b, the total length of each bin's records (s), > 0.
    probabilities : array_like
        p_b, each bin's share of the time (-), in [0, 1], together at most 1.
    years : float
        The life (years).
    """
    S, T, p = (np.asarray(a, float).ravel() for a in (sums, durations, probabilities))
    if not (S.size == T.size == p.size):
        raise InputError(f"sums, durations and probabilities need one value per bin; got {S.size}, {T.size}, {p.size}")
    if np.any(T <= 0) or np.any(p < 0) or p.sum() > 1 + 1e-9:
        raise InputError("durations must be > 0 s and probabilities in [0, 1], together at most 1")
    check_range("years", years, 0, lo_open=True, hi_open=True)
    return float(np.sum(p * (years * YEAR_S / T) * S))


def lifetime_del(D: float, m: float, years: float = LIFE_YEARS, f_eq: float = F_EQ_DEFAULT) -> float:
    """DEL_life = (D / N_eq)^(1/m), N_eq = f_eq T_life: the range that does D's damage in N_eq cycles."""
    return float((D / (f_eq * years * YEAR_S)) ** (1 / m))
