"""Wind climates (rollersim.wind.climate): IEC classes, Weibull, a site's bin table."""

import math

import numpy as np
import pytest

from rollersim.core.validation import InputError
from rollersim.wind import climate


def test_iec_class_i_is_rayleigh_with_mean_ten_metres_per_second():
    # IEC 61400-1 Ed. 3, Table 1 and eq. (8): V_ave = 0.2 * 50 m/s; P(V < v) = 1 - exp(-π (v / 2 V_ave)²).
    c = climate.iec("I", "B")
    assert c.mean == pytest.approx(10.0, rel=1e-12)
    assert c.cdf(25.0) == pytest.approx(1 - math.exp(-math.pi * (25 / 20) ** 2), rel=1e-12)
    edges, centres = climate.design_bins(3.0, 25.0, 2.0)
    assert centres[0] == 4.0
    assert centres[-1] == 24.0
    assert edges.size == 12
    p = c.bin_probabilities(edges)
    assert p.sum() == pytest.approx(c.cdf(25.0) - c.cdf(3.0), rel=1e-12)


def test_ntm_intensity_is_eq_11():
    # σ1 = I_ref (0.75 V + 5.6): class B (0.14) at 10 m/s gives 0.14 * 13.1 / 10 = 0.1834.
    assert climate.ntm_intensity(10.0, "B") == pytest.approx(0.1834, rel=1e-12)


def test_a_bin_table_must_cover_every_design_bin(tmp_path):
    good = tmp_path / "site.csv"
    good.write_text("V,probability\n" + "".join(f"{v},{1 / 12}\n" for v in range(3, 27, 2)))
    edges, _ = climate.design_bins(3.0, 25.0, 2.0)
    p = climate.bin_table(good).bin_probabilities(edges)
    assert np.all(p > 0)
    short = tmp_path / "short.csv"
    short.write_text("".join(f"{v},{1 / 6}\n" for v in range(5, 17, 2)))
    with pytest.raises(InputError, match=r"no row in the wind bin \[3, 5\] m/s"):
        climate.bin_table(short).bin_probabilities(edges)
    bad = tmp_path / "bad.csv"
    bad.write_text("5,0.5\n7,0.2\n")
    with pytest.raises(InputError, match=r"sum to 0\.7"):
        climate.bin_table(bad)
