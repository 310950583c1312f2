"""Turbine loads: ``rollersim loads``, the cache of the on-the-fly loads, and the simulate/optimize sources."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import xarray as xr

from rollersim.cli.app import main
from rollersim.core import artefacts
from rollersim.loads.format import read_load
from rollersim.turbine import loads as wl

#: A short record: 1 s of start-up and 2 s kept (the turbine's 0.01-s step): one compiled chunk.
SHORT = {"t": 2.0, "t_settle": 1.0}


def test_loads_command_writes_f0_and_channels_with_attributes_and_simulate_reads_it(tmp_path, capsys):
    out = tmp_path / "loads"
    path = out / "loads.nc"  # the --out folder holds loads.nc (rollersim.cli.loads.FILE)
    # 20 s + 1 s at dt = 0.01 s are 2100 steps, three chunks of 1024: the progress is printed.
    argv = ["loads", "--V0", "15", "--ti", "0.1", "--seed", "1", "--tmax", "20", "--t-settle", "1", "--out", str(out)]
    assert main(argv) == 0
    cap = capsys.readouterr()
    assert "turbine: 100% 3/3 [" in cap.err, cap.err
    assert "warning" not in cap.err
    assert f"wrote {path} (2001 samples" in cap.out
    with xr.open_dataset(path, engine="scipy", decode_times=False) as ds:
        for name in ("f0_1", "f0_2", "f0_3", "f0", "qe1", "RotSpeed", "BldPitch1", "GenPwr"):
            assert name in ds, name
        a = ds.attrs
        assert (a["V0"], a["I"], a["seed"]) == (15.0, 0.1, 1)
        assert (a["turbulence"], a["shear"]) == ("iec", 0.2)  # the IEC field is the default
        assert a["turbulence_model"] == "iec61400-1-ed3-kaimal"
        assert a["grid"].startswith("29 x 29 points")
        assert a["model_hash"] == artefacts.load_model("turbine13").manifest["manifest_sha256"]
        assert a["cache_key"] == wl.LoadSpec(V0=15.0, I=0.1, seed=1, t=20.0, t_settle=1.0).key()
        np.testing.assert_array_equal(ds["f0"].values, ds["f0_1"].values)
        f0 = ds["f0_1"].values
    rec = read_load(path)
    assert not rec.synthetic
    assert "V0 = 15 m/s, I = 0.1, seed 1" in rec.label
    np.testing.assert_array_equal(rec.f0, f0)
    assert rec.t[0] == pytest.approx(1.0, abs=1e-12)  # the turbine's clock: the record starts after t_settle
    assert main(["simulate", "--load", str(path), "--out", str(tmp_path / "o")]) == 0
    assert "load: turbine f0 of blade 1 (V0 = 15 m/s, I = 0.1, seed 1)" in capsys.readouterr().out
    # A second run replaces its own set; a folder holding a file rollersim did not write is refused before work.
    assert main(argv) == 0
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "loads.nc").write_text("not rollersim's")
    assert main([*argv[:-1], str(foreign)]) == 2
    assert (foreign / "loads.nc").read_text() == "not rollersim's"


def test_loads_old_single_file_out_still_writes_that_file_with_one_warning(tmp_path, capsys):
    old = tmp_path / "old.nc"
    assert main(["loads", "--tmax", "1", "--t-settle", "0", "--out", str(old)]) == 0
    err = capsys.readouterr().err
    assert f"rollersim: warning: --out {old} (a file) is deprecated: give a folder, --out DIR writes DIR/loads.nc" in (
        err
    )
    assert read_load(old).f0.size == 101  # the file itself, as 0.1 wrote it
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith(".")) == ["old.nc"]


def test_cache_location_is_the_cache_dir():
    spec = wl.LoadSpec(**SHORT)
    assert wl.cache_path(spec) == artefacts.cache_dir() / "loads" / f"{spec.key()}.nc"


def test_second_call_reuses_the_cached_file_and_a_changed_argument_regenerates(counted_loads):
    spec = wl.LoadSpec(**SHORT)
    first = wl.cached_loads(spec)
    stamp = first.stat().st_mtime_ns
    assert len(counted_loads) == 1
    again = wl.turbine_load(spec, part="total")
    assert len(counted_loads) == 1  # reused, not recomputed
    assert first.stat().st_mtime_ns == stamp
    assert again.label == read_load(first).label
    other = wl.cached_loads(wl.LoadSpec(**SHORT, seed=2))
    assert len(counted_loads) == 2
    assert other != first
    assert not np.array_equal(read_load(other).f0, again.f0)  # another field, another load


def test_the_aero_part_is_f0aero_1_of_the_same_cached_run(counted_loads):
    spec = wl.LoadSpec(**SHORT)
    path = wl.cached_loads(spec)
    aero, total = wl.turbine_load(spec, part="aero"), wl.turbine_load(spec)  # the whole f0 is the default
    assert len(counted_loads) == 1  # both parts come from one run
    with xr.open_dataset(path, engine="scipy", decode_times=False) as ds:
        np.testing.assert_array_equal(aero.f0, ds["f0aero_1"].values)
        np.testing.assert_array_equal(total.f0, ds["f0_1"].values)
    assert aero.label.endswith("aerodynamic part")
    assert aero.meta["part"] == "aero"
    with pytest.raises(wl.InputError, match="part = 'gravity'; allowed: total, aero"):
        wl.turbine_load(spec, part="gravity")


def test_a_changed_model_regenerates(counted_loads, monkeypatch):
    spec = wl.LoadSpec(**SHORT)
    before = wl.cached_loads(spec)
    real = artefacts.load_model

    class Edited:
        """The turbine model as if regenerated: same functions, another manifest seal."""

        def __init__(self, name):
            self._m = real(name)
            self.manifest = {**self._m.manifest, "manifest_sha256": "0" * 64}

    monkeypatch.setattr(artefacts, "load_model", Edited)
    after = wl.cached_loads(spec)
    assert after != before
    assert len(counted_loads) == 2
    with xr.open_dataset(after, engine="scipy", decode_times=False) as ds:
        assert ds.attrs["model_hash"] == "0" * 64


def test_every_argument_and_turbulence_parameter_enters_the_key():
    base = wl.LoadSpec(**SHORT)
    changed = [
        wl.LoadSpec(**SHORT, V0=16.0),
        wl.LoadSpec(**SHORT, I=0.12),
        wl.LoadSpec(**SHORT, seed=7),
        wl.LoadSpec(t=3.0, t_settle=1.0),
        wl.LoadSpec(t=2.0, t_settle=2.0),
        wl.LoadSpec(**SHORT, dt=0.005),
        wl.LoadSpec(**SHORT, shear=0.14),
        wl.LoadSpec(**SHORT, turbulence="paper"),
        wl.LoadSpec(**SHORT, turbulence="paper", L=100.0),
        wl.LoadSpec(**SHORT, turbulence="paper", covariance="von_karman"),
    ]
    keys = {base.key(), *(s.key() for s in changed)}
    assert len(keys) == 1 + len(changed)
    assert wl.LoadSpec(**SHORT).key() == base.key()  # and it is deterministic


def test_a_failed_generation_leaves_no_file(monkeypatch, tmp_path):
    def boom(spec, **kw):
        raise RuntimeError("killed mid-run")

    monkeypatch.setattr(wl, "turbine_loads", boom)
    monkeypatch.setattr(wl, "cache_path", lambda spec: tmp_path / "loads" / "k.nc")
    with pytest.raises(RuntimeError, match="killed mid-run"):
        wl.cached_loads(wl.LoadSpec(**SHORT))
    assert not [p for p in (tmp_path / "loads").iterdir() if p.suffix == ".nc" or "tmp" in p.name]


def test_simulate_default_is_the_turbine_load_and_options_select_it(tmp_path, capsys):
    assert main(["simulate", "--tmax", "3", "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    assert "load: turbine f0 of blade 1 (V0 = 15 m/s, I = 0.1, seed 1)" in out, out
    with xr.open_dataset(tmp_path / "a" / "uncontrolled.nc", engine="scipy") as ds:
        assert int(ds.attrs["load_synthetic"]) == 0
        assert ds.sizes["t"] == 301  # --tmax 3 at --dt 0.01
    assert (
        # The paper's procedure: these are the load's options (the consistent model would linearise at 20 m/s).
        main(["simulate", "--V0", "20", "--ti", "0.15", "--seed", "2", "--tmax", "3", "--reduced-model", "paper",
              "--out", str(tmp_path / "b")])
        == 0
    )
    assert "(V0 = 20 m/s, I = 0.15, seed 2)" in capsys.readouterr().out
    assert main(["simulate", "--load", "synthetic", "--tmax", "3", "--out", str(tmp_path / "c")]) == 0
    assert "synthetic" in capsys.readouterr().out


def test_optimize_on_turbine_loads(capsys):
    argv = ["optimize", "--V0", "15", "--ti", "0.1", "--seed", "1", "--tmax", "20", "--method", "grid"]
    assert main([*argv, "--freq-ratio", "0.9,0.95", "--mu", "0.02,0.03", "--json"]) == 0
    opt = json.loads(capsys.readouterr().out)
    assert "turbine f0 of blade 1 (V0 = 15 m/s, I = 0.1, seed 1)" in opt["load"]["label"]
    assert math.isfinite(opt["eta"])


def test_mean_edgewise_response_falls_with_wind_speed_in_region_3():
    # Paper, Section 4.2: 0.225 m at 15 m/s, 0.118 m at 25 m/s, because the pitch grows with V0 above rated.
    # The paper's edge mode moves in the rotor plane; here, with the modes along the pitched principal axes
    # (derive/turbine.py, as ElastoDyn), that is the in-plane tip deflection along the rotation, −IPDefl1
    # (0.48 m and 0.11 m; qe1, along the pitched chord, takes the thrust's share −sin(pitch) and is < 0).
    # 60 s per speed: the seed-to-seed scatter of a 60-s mean (validation section) is ~0.01 m, the fall ~0.1 m.
    means = {V0: -float(wl.turbine_loads(wl.LoadSpec(V0=V0, t=60.0))["IPDefl1"].mean()) for V0 in (15.0, 25.0)}
    assert means[25.0] < means[15.0] - 0.03, means


@pytest.mark.slow
def test_validate_loads_section_and_the_paper_comparison(tmp_path, capsys):
    assert main(["validate", "loads", "--quick", "--out", str(tmp_path / "v")]) == 0
    md = (tmp_path / "v" / "report.md").read_text()
    assert "## Turbine loads" in md
    assert "| σq,0 (m) | 0.1684 |" in md
    assert "In region 3 the mean falls with V0" in md
    assert (tmp_path / "v" / "loads_response.png").read_bytes().startswith(b"\x89PNG")


@pytest.mark.slow
def test_bench_loads_reports_rates_memory_and_real_time_factor():
    from rollersim.bench.loads import loads  # noqa: PLC0415

    lines = []
    res = loads(out=lines.append, quick=True)
    for key in ("generate_rate", "sample_rate", "loads_s", "loads_peak_traced_bytes", "max_rss_bytes"):
        assert res[key] > 0, key
    assert res["loads_realtime_factor"] == pytest.approx(90.0 / res["loads_s"])  # 60 s + 30 s start-up
    assert any("real time" in ln for ln in lines)


def test_a_deck_enters_the_key_by_what_the_run_reads_from_it(tmp_path):
    import shutil  # noqa: PLC0415
    from pathlib import Path  # noqa: PLC0415

    reference = Path(__file__).resolve().parents[3] / "shared" / "data" / "nrel5mw"
    if not (reference / "NREL-5MW.fst").is_file():
        pytest.skip(f"NREL 5 MW OpenFAST reference deck not found in {reference}")
    deck = tmp_path / "deck"
    shutil.copytree(reference, deck)
    fst = deck / "NREL-5MW.fst"
    shipped, mine = wl.LoadSpec(**SHORT), wl.LoadSpec(**SHORT, deck=str(fst))
    assert mine.deck == str(fst.resolve())
    assert mine.key() != shipped.key()
    # A heavier blade (AdjBlMs 1.04536 -> 1.1) is another turbine: another key; the same deck read again, the same.
    before = mine.key()
    blade = deck / "NRELOffshrBsline5MW_Blade.dat"
    blade.write_text(blade.read_text().replace("1.04536   AdjBlMs", "1.1       AdjBlMs"))
    assert wl.LoadSpec(**SHORT, deck=str(fst)).key() != before
    assert wl.LoadSpec(**SHORT, deck=str(fst)).key() == wl.LoadSpec(**SHORT, deck=str(fst)).key()
