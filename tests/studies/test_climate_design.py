"""`rollersim design` (rollersim.studies.climate_design): `--quick` end to end, the loads on Dask."""

import json

import numpy as np
import pytest
import xarray as xr
from distributed import LocalCluster

from rollersim.cli import app as cli
from rollersim.studies import climate_design as cd
from rollersim.turbine.loads import LoadSpec


def test_design_quick_end_to_end(capsys, tmp_path):
    out = tmp_path / "design"
    assert cli.main(["design", "--quick", "--no-progress", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "phases: loads" in printed
    assert "reduced model" in printed
    d = json.loads((out / "design.json").read_text())
    spec = d["design"]
    # The buildable specification is consistent: R = Re + r, me from eq. (8) for a ball, within the chord.
    assert spec["family"] == "ball"
    assert spec["R_m"] == pytest.approx(spec["Re_m"] + spec["r_m"], rel=1e-12)
    assert spec["me_kg"] == pytest.approx(spec["m_kg"] * (1 + 0.4 * (spec["R_m"] / spec["Re_m"]) ** 2), rel=1e-12)
    assert spec["arc_needed_rad"] > 0
    assert spec["arc_fits_rad"] > 0
    assert 0 <= spec["mu_required"] <= 0.06
    red = d["reduced_model_objectives"]
    assert len(red["per_bin"]) == 2
    assert sum(b["probability"] for b in red["per_bin"]) < 1
    # The lifetime damage ratio is the Miner sums' ratio, and the lifetime DELs' ratio to the power m = 10.
    ratio = red["lifetime_damage_with"] / red["lifetime_damage_without"]
    assert red["lifetime_damage_ratio"] == pytest.approx(ratio, rel=1e-12)
    assert (red["lifetime_DEL_with_kNm"] / red["lifetime_DEL_without_kNm"]) ** 10 == pytest.approx(ratio, rel=1e-9)
    # The damper changes the root moment by a few percent at most: neither nothing nor implausibly much.
    assert 0.5 < ratio < 1.5
    assert ratio != 1.0
    assert d["turbine16_objectives"] is None  # --quick: turbine13 and the reduced model only
    for name in ("report.md", "per_bin.png", "lifetime_damage.png", "landscape.png", "loads.nc", "landscape.nc"):
        assert (out / name).is_file(), name
    with xr.open_dataset(out / "landscape.nc", engine="scipy") as ls:
        assert ls.sizes["cell"] == 9
        assert np.all(np.isfinite(ls["objective"].values))
        # The design is at least as good as the grid's best admissible cell.
        best = float(ls["objective"].where(ls["admissible"] == 1).min())
    assert cd.OBJECTIVE_TEXT["damage"] in (out / "report.md").read_text()
    assert d["objective"] == "damage"
    assert red["lifetime_damage_ratio"] <= best + 1e-12


def test_the_loads_on_a_dask_cluster_are_the_local_ones():
    # The short records of tests/turbine/test_loads.py (same cache entries and compiled loop); two seeds.
    specs = [LoadSpec(t=2.0, t_settle=1.0, seed=s) for s in (1, 2)]
    local = cd._run_all(cd.record_channels, specs, scheduler=None, workers=2)
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        remote = cd._run_all(cd.record_channels, specs, scheduler=cluster.scheduler_address, workers=None)
    for a, b in zip(local, remote, strict=True):
        assert a["key"] == b["key"]
        for name in (*cd.LOAD_CHANNELS, "t"):
            assert np.array_equal(a[name], b[name]), name
    assert local[0]["key"] != local[1]["key"]  # in order: seed 1, then seed 2
