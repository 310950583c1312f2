"""The `rollersim validate` section of the turbulence: it runs, writes its figures, and reports the figures."""

from __future__ import annotations

import re

import pytest

from rollersim.wind import validation as wv


@pytest.mark.slow
def test_section_writes_its_plots_and_states_the_measured_figures(tmp_path):
    text = wv.section(tmp_path, quick=True)
    for name in ("wind_sigma_acf.png", "wind_spectra.png"):
        assert (tmp_path / name).read_bytes().startswith(b"\x89PNG")
        assert f"({name})" in text
    assert re.search(r"σu over \d+ s .*\*\*1\.\d{4} m/s\*\* against I·V0 = 1\.5000 m/s", text)
    # One table row per peak, each with a measured and a theoretical height over the fixed point.
    assert len(re.findall(r"^\| [123]P \| .* \| ×[\d.]+ \| ×[\d.]+ \|$", text, flags=re.M)) == 3
