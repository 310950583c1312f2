"""`rollersim bench first-run`: each case runs on an empty cache of its own (its timings are not asserted)."""

import os

from rollersim.bench import first_run as bench


def test_a_cold_run_uses_an_empty_cache_of_its_own_and_reports_its_compiles(monkeypatch, tmp_path):
    user_cache = tmp_path / "users-cache"
    user_cache.mkdir()
    monkeypatch.setenv("ROLLERSIM_CACHE", str(user_cache))
    # The VM needs no compile: a short, cheap stand-in for the real cases (which compile for minutes).
    monkeypatch.setattr(bench, "CASES", {"vm": ["--load", "synthetic", "--tmax", "1", "--backend", "vm"]})
    lines = []
    res = bench.first_run(out=lines.append)["vm"]
    assert res["rc"] == 0, res["stderr"]
    assert res["compiles"] == []  # nothing compiled under --backend vm
    assert res["wall_s"] > 0
    assert os.listdir(user_cache) == []  # the user's cache is neither read nor written
    assert lines[1].startswith("  vm: "), lines
    assert "s wall" in lines[1], lines
