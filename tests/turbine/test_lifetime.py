"""Lifetime fatigue over a wind climate (rollersim.turbine.lifetime): Miner's sum against a hand count."""

import numpy as np
import pytest
import rainflow

from rollersim.core.validation import InputError
from rollersim.turbine.lifetime import YEAR_S, cycle_sum, lifetime_del, lifetime_sum, turning_points


def test_lifetime_damage_of_a_two_bin_toy_climate_is_the_hand_computed_miner_sum():
    # Bin 1, 10 s of 0 3 1 3 0: the inner 3-1-3 closes one cycle of range 2; the residue 0-3-0 is two half
    # cycles of range 3 (ASTM E1049). Σ n S^m with m = 10: 1 * 2^10 + 2 * 0.5 * 3^10 = 1024 + 59049 = 60073.
    # Bin 2, 20 s of 0 4 0: two half cycles of range 4: 4^10 = 1048576.
    m = 10.0
    s1, s2 = cycle_sum([0, 3, 1, 3, 0], m), cycle_sum([0, 4, 0], m)
    assert s1 == 60073.0
    assert s2 == 1048576.0
    # Probabilities 0.6 and 0.3 over one year (31 557 600 s): each bin's sum times its occurrences in the life,
    # 0.6 * 31557600 / 10 * 60073 + 0.3 * 31557600 / 20 * 1048576 = 1893456 * 60073 + 473364 * 1048576
    # = 113745582288 + 496358129664 = 610103711952 (integers: exact in float64).
    D = lifetime_sum([s1, s2], [10.0, 20.0], [0.6, 0.3], years=1.0)
    assert YEAR_S == 31_557_600.0
    assert pytest.approx(610103711952.0, rel=1e-15) == D  # a sum of 2 products: round-off only
    # The lifetime DEL: (D / (1 Hz * 1 year))^(1/10) = 19333.02^(0.1) = 2.68306 (hand value to 6 digits).
    assert lifetime_del(D, m, years=1.0) == pytest.approx(2.68306, rel=2e-6)


def test_counting_the_reversals_gives_the_record_s_cycles():
    rng = np.random.default_rng(3)
    # A finely sampled record: a 1P swing, an edgewise ripple, noise, plateaus.
    t = np.arange(0, 60, 0.01)
    x = 3 * np.sin(1.27 * t) + 0.4 * np.sin(6.9 * t) + 0.05 * rng.standard_normal(t.size)
    x[100:140] = x[100]
    full = sum(n * r**10 for r, _, n, _, _ in rainflow.extract_cycles(x))
    assert cycle_sum(x, 10.0) == pytest.approx(full, rel=1e-12)
    assert turning_points(x).size < x.size


def test_lifetime_inputs_are_checked():
    with pytest.raises(InputError, match="one value per bin"):
        lifetime_sum([1.0], [1.0, 2.0], [0.5, 0.5])
    with pytest.raises(InputError, match="at most 1"):
        lifetime_sum([1.0, 1.0], [1.0, 1.0], [0.6, 0.6])
