"""The compile cache of `rollersim.core.artefacts`: a first compile says so, once, with a measured estimate."""

from __future__ import annotations

import json
import shutil

import pytest

from rollersim.core import artefacts

#: A C source of known size: a function and padding comments (the compiler skips them; the estimate counts bytes).
SOURCE = "double rollersim_test_twice(double x) { return 2.0 * x; }\n" + "/* padding */\n" * 60


@pytest.fixture
def empty_cache(tmp_path, monkeypatch):
    if shutil.which("cc") is None:
        pytest.fail("the compile tests need the C compiler that every rollersim machine has (cc)")
    monkeypatch.setenv("ROLLERSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("CC", raising=False)
    return tmp_path / "cache"


def test_a_first_compile_prints_one_line_and_a_cached_one_nothing(empty_cache, capsys):
    assert artefacts.compile_source("twice", SOURCE, artefacts.CFLAGS, what="test model") is not None
    assert capsys.readouterr().err.splitlines() == ["rollersim: compiling the test model once (about 1 s)"]
    assert artefacts.compile_source("twice", SOURCE, artefacts.CFLAGS, what="test model") is not None
    assert capsys.readouterr().err == ""


def test_the_estimate_is_the_size_over_this_machines_measured_rate(empty_cache, capsys):
    n = len(SOURCE.encode())
    assert artefacts.compile_estimate(n) == pytest.approx(n / artefacts.COMPILE_RATE_DEFAULT)
    empty_cache.mkdir()
    (empty_cache / "compile-rate.json").write_text(json.dumps({"bytes_per_s": n / 42.0}))
    assert artefacts.compile_estimate(n) == pytest.approx(42.0)
    assert artefacts.compile_source("twice", SOURCE, artefacts.CFLAGS, what="test model") is not None
    assert capsys.readouterr().err == "rollersim: compiling the test model once (about 42 s)\n"


def test_a_long_compile_updates_the_rate_and_a_short_one_does_not(empty_cache):
    artefacts._record_rate(1_000, 0.5, artefacts.CFLAGS)  # the compiler's start, not its rate
    assert artefacts.compile_rate() == artefacts.COMPILE_RATE_DEFAULT
    artefacts._record_rate(1_000_000, 10.0, artefacts.CFLAGS)  # the first measurement replaces the default
    assert artefacts.compile_rate() == pytest.approx(1e5)
    artefacts._record_rate(1_000_000, 5.0, artefacts.CFLAGS)  # later ones are averaged with it
    assert artefacts.compile_rate() == pytest.approx(1.5e5)
    # An -O1 compile is measured as the -O3 one it stands for, and estimated at its own cost.
    artefacts._record_rate(1_000_000, 5.0 * artefacts._O1_COST, artefacts.CFLAGS_ONCE_PER_SAMPLE)
    assert artefacts.compile_rate() == pytest.approx(1.75e5)
    once = artefacts.compile_estimate(1_000_000, artefacts.CFLAGS_ONCE_PER_SAMPLE)
    assert once == pytest.approx(artefacts._O1_COST * artefacts.compile_estimate(1_000_000))


def test_a_damaged_rate_file_falls_back_to_the_default(empty_cache):
    empty_cache.mkdir()
    for text in ("{", '{"bytes_per_s": -3}', '{"bytes_per_s": "fast"}', "[]"):
        (empty_cache / "compile-rate.json").write_text(text)
        assert artefacts.compile_rate() == artefacts.COMPILE_RATE_DEFAULT, text
