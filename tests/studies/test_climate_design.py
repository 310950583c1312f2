"""`rollersim design` (rollersim.studies.climate_design): `--quick` end to end, its reduced model, roller vs TMD."""

import ctypes
import hashlib
import json
import math

import numpy as np
import pytest
import scipy.linalg  # noqa: F401  (scipy's own OpenBLAS loaded, for the BLAS test)
import xarray as xr
from distributed import LocalCluster
from scipy.signal import csd, welch

import rollersim
from rollersim.blade.params import LinearTMD
from rollersim.blade.simulate import simulate
from rollersim.cli import app as cli
from rollersim.core.artefacts import cache_dir
from rollersim.loads.record import LoadRecord
from rollersim.studies import climate_design as cd
from rollersim.turbine import run
from rollersim.turbine.loads import LoadSpec, cached_loads
from rollersim.turbine.reduced import reduced_inputs


@pytest.fixture(scope="module")
def quick():
    """The `--quick` design's context with its records and coupled modes (cached loads and linearisations)."""
    spec = cd.DesignSpec.quick()
    ctx = cd.check(spec)
    ctx.records = cd._modes_and_loads(ctx, scheduler=None, workers=None)
    assert [e.wind_speed for e in ctx.modes] == list(ctx.centres)
    for r in ctx.records:
        cd._reduce(ctx, r)
        r["weight_unit"] = cd.weight_direction(r["RootMxc1"], r["Azimuth"])
    ctx.ref_bin = cd._ref_bin(ctx)
    return ctx


def test_design_quick_end_to_end(capsys, tmp_path):
    out = tmp_path / "design"
    assert cli.main(["design", "--quick", "--no-progress", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "phases: coupled modes and loads" in printed
    assert "roller vs TMD" in printed
    d = json.loads((out / "design.json").read_text())
    spec = d["design"]
    # The buildable specification is consistent: R = Re + r, me from eq. (8) for a ball, within the chord.
    assert spec["family"] == "ball"
    assert spec["R_m"] == pytest.approx(spec["Re_m"] + spec["r_m"], rel=1e-12)
    assert spec["me_kg"] == pytest.approx(spec["m_kg"] * (1 + 0.4 * (spec["R_m"] / spec["Re_m"]) ** 2), rel=1e-12)
    assert spec["arc_needed_rad"] > 0
    assert spec["arc_fits_rad"] > 0
    assert 0 <= spec["mu_required"] <= 0.06
    assert d["reduced_model"] == cd.REDUCED_MODEL
    assert "coupled edgewise frequency in the rotating frame" in d["tuning_reference"]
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
    for name in ("report.md", "per_bin.png", "lifetime_damage.png", "landscape.png", "roller_vs_tmd.png"):
        assert (out / name).is_file(), name
    with xr.open_dataset(out / "landscape.nc", engine="scipy") as ls:
        mine = ls.where(ls["optimisation"] == 0, drop=True)
        assert mine.sizes["cell"] == 9
        assert np.all(mine["is_tmd"].values == 0)
        assert np.all(np.isfinite(mine["objective"].values))
        # The design is at least as good as the grid's best admissible cell.
        best = float(mine["objective"].where(mine["admissible"] == 1).min())
        # Beside it: the TMD's 3 x 3 grid and Den Hartog's tuning.
        assert int((ls["optimisation"] == 1).sum()) == 10
    report = (out / "report.md").read_text()
    assert cd.OBJECTIVE_TEXT["damage"] in report
    assert "beside a linear TMD of the same mass and position" in report
    assert d["objective"] == "damage"
    assert red["lifetime_damage_ratio"] <= best + 1e-12


def test_design_quick_tmd_end_to_end_beside_its_roller(capsys, tmp_path):
    out = tmp_path / "design"
    assert cli.main(["design", "--quick", "--family", "tmd", "--no-progress", "--out", str(out)]) == 0
    assert "design of a linear TMD" in capsys.readouterr().out
    d = json.loads((out / "design.json").read_text())
    t = d["design"]
    assert t["family"] == "tmd"
    # A spring that gives the tuned frequency in operation: k = m (ωt² + Ω²) at rated speed.
    assert t["k_N_per_m"] / t["m_kg"] - t["omega_t_rated_rad_s"] ** 2 == pytest.approx((12.1 * math.pi / 30) ** 2)
    assert t["c_N_s_per_m"] == pytest.approx(2 * t["damping_ratio_rated"] * t["m_kg"] * t["omega_t_rated_rad_s"])
    assert t["den_hartog"]["freq_ratio"] < 1  # Den Hartog: ωt/ωp = 1/(1 + μ)
    # --quick verifies nothing in the coupled turbine; its model would be turbine16_tmd.
    assert d["coupled_model"] == "turbine16_tmd"
    assert d["turbine16_objectives"] is None
    comp = d["roller_vs_tmd"]
    # Same mass and position; the roller beside it is the default family's, its own design.
    assert comp["roller"]["design"]["family"] == cd.DEFAULT_ROLLER
    for side in ("roller", "tmd"):
        assert comp[side]["design"]["m_kg"] == pytest.approx(t["m_kg"], rel=1e-12)
        assert comp[side]["design"]["x0_m"] == t["x0_m"]
    # The chosen side is the design's own figures; the roller's are computed, not copied from them.
    for row, mine in zip(comp["per_bin"], d["reduced_model_objectives"]["per_bin"], strict=True):
        assert row["tmd"]["edge_band_reduction"] == pytest.approx(mine["edge_band_reduction"], rel=1e-12)
        assert row["roller"]["edge_band_reduction"] != row["tmd"]["edge_band_reduction"]
        assert row["roller"]["DEL_RootMxc1_with_kNm"] != row["tmd"]["DEL_RootMxc1_with_kNm"]
        assert row["roller"]["DEL_RootMxc1_with_kNm"] > 0
        # Detuning with rotor speed: the roller's frequency follows Ω (eq. 24), the TMD's hardly moves.
        assert row["roller"]["damper_hz"] != pytest.approx(row["tmd"]["damper_hz"], rel=1e-3)
    lo, hi = comp["per_bin"]
    assert lo["rotor_speed_rpm"] < hi["rotor_speed_rpm"]
    ratio_roller = lo["roller"]["damper_hz"] / hi["roller"]["damper_hz"]
    assert ratio_roller == pytest.approx(lo["rotor_speed_rpm"] / hi["rotor_speed_rpm"], rel=1e-12)
    assert lo["tmd"]["damper_hz"] > hi["tmd"]["damper_hz"]  # less centrifugal softening at the lower speed
    report = (out / "report.md").read_text()
    assert "| V (m/s) | Ω (rpm) | DEL change roller | DEL change TMD" in report


def test_the_design_reduced_model_is_the_consistent_model_simulated(quick):
    # One roller and one TMD cell of the grid, on the first record: the design's edge band is what `simulate`
    # gives on the consistent reduced model of the same load (`reduced_inputs`) with the same damper.
    ctx = quick
    cells = [cd._cell(ctx, 45.0, 0.02, 1.0, 0.03), cd._tmd_cell(ctx, 45.0, 0.02, 1.0, 0.06)]
    runs = cd._reduced_runs(ctx, ctx.records, cells)
    spec = cd._load_specs(ctx)[0]
    inputs = reduced_inputs(cached_loads(spec), model="consistent", **ctx.spec.linearization)
    blade = inputs.blade(45.0)
    assert blade.omega_ref == inputs.edge.frequency
    dt = ctx.spec.dt
    # The design cuts each record to its longest 5-smooth length (6000 of the 6001 samples here).
    n = ctx.records[0]["t"].size
    assert n == cd.fast_length(inputs.excitation.t.size) == 6000
    exc = inputs.excitation
    load = LoadRecord(t=exc.t[:n], f0=exc.f0[:n], label=exc.label, synthetic=False)
    q0 = simulate(blade, None, load, initial=inputs.initial_state(False)).q
    assert runs[0][0]["band0"] == pytest.approx(cd.band_std(q0, dt, ctx.edge_band), rel=1e-9)
    for j, cell in enumerate(cells):
        run = simulate(blade, cell.damper, load, initial=inputs.initial_state(True), design_checked=True)
        # The batched kernel and simulate's integrate the same RK4 steps; a roller's sign friction sticks and
        # slips at the same steps unless a rounding difference crosses θ̇ = 0, so 1e-6 relative.
        assert runs[0][j]["band"] == pytest.approx(cd.band_std(run.q, dt, ctx.edge_band), rel=1e-6)
        assert runs[0][j]["band"] != pytest.approx(runs[0][j]["band0"], rel=1e-3)


def test_the_robustness_check_moves_the_blade_frequency_by_ten_percent(quick):
    ctx = quick
    rec = ctx.records[0]
    nominal = cd._record_blade(ctx, rec, 45.0)
    cell = cd._tmd_cell(ctx, 45.0, 0.02, 1.0, 0.06)
    bands = {}
    for s in (0.9, 1.0, 1.1):
        b = cd._record_blade(ctx, rec, 45.0, s)
        rotating = math.sqrt(b.k0 / b.m0 - b.Omega**2)  # eq. (21)
        assert rotating == pytest.approx(s * math.sqrt(nominal.k0 / nominal.m0 - nominal.Omega**2), rel=1e-12)
        assert b.zeta0 == nominal.zeta0
        bands[s] = cd._reduced_runs(ctx, ctx.records[:1], [cell], s)[0][0]
    # Another blade: its undamped edge band and the TMD's effect both change.
    assert len({round(v["band0"], 12) for v in bands.values()}) == 3
    assert len({round(v["band"] / v["band0"], 9) for v in bands.values()}) == 3


def test_a_chosen_tmd_is_verified_in_turbine16_tmd(monkeypatch):
    # The verification's run of one record's wind with a TMD: turbine16_tmd (in CasADi's VM here, as
    # tests/turbine/test_run.py runs it, so that CI compiles no loop of its own for it), its z1 as the stroke.
    calls = []
    real = run.turbine

    def in_the_vm(*args, **kw):
        calls.append(kw["damper"])
        return real(*args, backend="vm", **kw)

    monkeypatch.setattr(run, "turbine", in_the_vm)
    tmd = LinearTMD.from_den_hartog(rollersim.nrel5mw(x0=45.0), 0.02)
    key = hashlib.sha256(b"tests/studies/test_climate_design.py: a TMD's verification").hexdigest()
    path = cache_dir() / "design" / f"verify-{key}.json"
    path.unlink(missing_ok=True)  # computed, not read back
    got = cd._verify_one((LoadSpec(t=0.5, t_settle=0.0), tmd, 45.0, (0.8, 1.4), key, 51))
    path.unlink()
    assert calls == [tmd]
    assert got["rotations"] == 0.0
    assert 0 < got["theta_max"] < 0.5  # the mass's stroke (m) in half a second from the steady state
    assert got["S"] > 0
    assert got["T"] == pytest.approx(0.5)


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
        for name, v in a["turbine"]["variables"].items():
            assert np.array_equal(v, b["turbine"]["variables"][name]), name
    assert local[0]["key"] != local[1]["key"]  # in order: seed 1, then seed 2


def test_blas_runs_on_one_thread_within_the_design_and_is_restored():
    libs = {}
    with open("/proc/self/maps") as f:
        for line in f:
            path = line.split()[-1]
            if "openblas" in path.lower() and path.startswith("/"):
                libs[path] = ctypes.CDLL(path)
    getters = [getattr(lib, n) for lib in libs.values() for n in ("scipy_openblas_get_num_threads64_",
               "scipy_openblas_get_num_threads") if hasattr(lib, n)]  # fmt: skip
    assert getters  # numpy's and scipy's OpenBLAS are found
    before = [g() for g in getters]
    with cd.single_threaded_blas():
        assert [g() for g in getters] == [1] * len(getters)
    assert [g() for g in getters] == before


def test_the_transfer_estimate_is_welchs():
    # damper_transfer's own segments against scipy's Welch and cross spectra (the same estimate, segment for
    # segment): equal to rounding.
    rng = np.random.default_rng(2)
    x = rng.standard_normal(6000).cumsum()
    y = 0.7 * x + rng.standard_normal(6000)
    f, Pxx = welch(x, fs=100, nperseg=1500)
    _, Pxy = csd(x, y, fs=100, nperseg=1500)
    f2, H = cd.damper_transfer(x, y, 0.01)
    assert np.array_equal(f, f2)
    assert np.allclose(H, Pxy / Pxx, rtol=1e-12, atol=0)
    assert cd.fast_length(60001) == 60000
    assert cd.fast_length(6001) == 6000
    assert cd.fast_length(97) == 96


def test_a_tmd_whose_stroke_does_not_fit_the_chord_is_not_admissible():
    from types import SimpleNamespace  # noqa: PLC0415

    from rollersim.blade.params import LinearTMD  # noqa: PLC0415

    ctx = SimpleNamespace(planform=SimpleNamespace(chord_at=lambda x0: 2.0))  # a 2-m chord at x0
    tmd = LinearTMD(m=7.85, k=1e4, c=10.0)  # a 0.1-m steel cube
    cell = SimpleNamespace(is_tmd=True, findings=(), x0=45.0, tmd=tmd)
    fits = SimpleNamespace(theta_max=np.array([0.5, 0.9]))  # 2 x 0.9 + 0.1 = 1.9 m
    assert cd._admissible(ctx, cell, fits) == []
    too_long = SimpleNamespace(theta_max=np.array([0.5, 1.0]))  # 2.1 m
    (why,) = cd._admissible(ctx, cell, too_long)
    assert "stroke ±1 m" in why
    assert "2.1 m of chord" in why
