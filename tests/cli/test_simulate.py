"""``rollersim simulate``: outputs, formats, load files, presets, progress, and no SymPy at run time."""

from __future__ import annotations

import contextlib
import io
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from rollersim.blade import params
from rollersim.cli.app import main
from rollersim.loads.format import read_load, write_load
from rollersim.loads.synthetic import synthetic_load

REPO = Path(__file__).resolve().parents[2]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
UNITS = {"q": "m", "theta": "rad", "q_dot": "m/s", "theta_dot": "rad/s", "f0": "N", "t": "s"}


def _run(capsys, *argv):
    rc = main(["simulate", *argv])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    return cap


def _eta(out: str) -> float:
    m = re.search(r"reduction ratio eta \(eq\. 25\) = (-?[\d.]+) %", out)
    assert m, out
    return float(m.group(1)) / 100


def _open(path: Path) -> xr.Dataset:
    with xr.open_dataset(path, engine="scipy", decode_timedelta=False) as ds:
        return ds.load()


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """One 60-s run of the Fig. 11 case on the synthetic load with --csv and --write-params, shared below."""
    out = tmp_path_factory.mktemp("default")
    # capsys is function-scoped: capture by hand for a module-scoped run.
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        rc = main(["simulate", "--load", "synthetic", "--tmax", "60", "--out", str(out), "--csv", "--write-params"])
    return {"rc": rc, "out": out, "stdout": stdout.getvalue(), "stderr": stderr.getvalue()}


def test_default_run_writes_netcdf_with_units(default_run):
    assert default_run["rc"] == 0, default_run["stderr"]
    out = default_run["out"]
    ctl, unc = _open(out / "controlled.nc"), _open(out / "uncontrolled.nc")
    assert set(ctl.data_vars) == {"q", "theta", "q_dot", "theta_dot", "f0"}
    assert set(unc.data_vars) == {"q", "q_dot", "f0"}
    for ds in (ctl, unc):
        assert ds.sizes["t"] == 6001  # 60 s at dt = 0.01 s, both ends
        assert ds["t"].values[-1] == pytest.approx(60.0, abs=1e-9)
        for name, var in ds.variables.items():
            assert var.attrs.get("units") == UNITS[name], name
        assert int(ds.attrs["load_synthetic"]) == 1
        assert "synthetic" in ds.attrs["load_label"]
        assert ds.attrs["backend"] in ("compiled", "vm")
        np.testing.assert_array_equal(ds["f0"].values, ctl["f0"].values)  # the same load drove both
    assert (ctl.attrs["model"], ctl.attrs["label"]) == ("blade_roller", "controlled")
    assert (unc.attrs["model"], unc.attrs["label"]) == ("blade", "uncontrolled")
    blade = params.paper()
    damper = params.RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031)
    assert float(ctl.attrs["p_Re"]) == pytest.approx(damper.Re, rel=1e-15)
    assert float(ctl.attrs["p_mu"]) == 0.031
    # The load is the documented synthetic one for the defaults (seed 1 as in every command, dt 0.01, paper's ω0, Ω).
    load = synthetic_load(60.0, 0.01, omega0=blade.omega0, Omega=blade.Omega, seed=1)
    np.testing.assert_array_equal(ctl["f0"].values, load.f0)


def test_each_file_carries_the_design_its_statistics_and_eta(default_run):
    out = default_run["out"]
    ctl, unc = _open(out / "controlled.nc"), _open(out / "uncontrolled.nc")
    blade = params.paper()
    damper = params.RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031)
    sigma, sigma0 = ctl["q"].values.std(), unc["q"].values.std()
    for ds in (ctl, unc):
        a = ds.attrs
        # The design as given (m/m0, omega_d/omega0 to rounding) and what follows from it (eq. 8, eq. 24).
        for key, value, unit in (
            ("design_mass_ratio", 0.02, "1"),
            ("design_freq_ratio", 0.952, "1"),
            ("design_mu", 0.031, "1"),
            ("design_x0", 45.0, "m"),
            ("design_Re", damper.Re, "m"),
            ("design_me", damper.me, "kg"),
        ):
            assert float(a[key]) == pytest.approx(value, rel=1e-12), key
            assert a[f"{key}_units"] == unit
            assert a[f"{key}_description"]
        assert float(a["sigma_q0"]) == pytest.approx(sigma0, rel=1e-12)
        assert float(a["sigma_q"]) == pytest.approx(sigma, rel=1e-12)
        assert float(a["eta"]) == pytest.approx((sigma0 - sigma) / sigma0, rel=1e-12)
        assert float(a["eta"]) == pytest.approx(_eta(default_run["stdout"]), abs=5.1e-5)  # printed to 0.01 %
        # The load's provenance: its seed and the sha256 of its samples.
        assert int(a["load_seed"]) == 1  # every command's seed (rollersim.cli.options.SEED)
        assert len(a["load_sha256"]) == 64
        assert a["q_std_units"] == "m"
    assert ctl.attrs["load_sha256"] == unc.attrs["load_sha256"]
    units = {k[2:-6]: v for k, v in ctl.attrs.items() if k.startswith("p_") and k.endswith("_units")}
    assert (units["Re"], units["m0"], units["Omega"]) == ("m", "kg", "rad/s")
    assert {k for k in ctl.attrs if k.startswith("p_") and not k.endswith("_units")} == {f"p_{k}" for k in units}


def test_write_params_gives_the_exported_simulators_parameters(default_run):
    lines = [line for line in (default_run["out"] / "PARAMS.csv").read_text().splitlines() if line[:1] != "#"]
    assert lines[0] == "name,value"
    values = dict(line.split(",") for line in lines[1:])
    blade = params.paper()
    expected = params.parameter_values(blade, params.RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031), None)
    for name, value in expected.items():
        assert float(values[name]) == value, name  # written in round-trip form: exact
    assert float(values["dt"]) == 0.01


def test_default_run_prints_reduction_ratio_matching_files(default_run):
    stdout = default_run["stdout"]
    eta = _eta(stdout)
    out = default_run["out"]
    q, q0 = _open(out / "controlled.nc")["q"].values, _open(out / "uncontrolled.nc")["q"].values
    # Printed to 2 decimals in percent: ±5e-5.
    assert eta == pytest.approx((q0.std() - q.std()) / q0.std(), abs=5.1e-5)
    assert 0.0 < eta < 1.0
    assert "blade paper" in stdout
    assert "synthetic" in stdout
    assert str(out / "controlled.nc") in stdout


def test_default_run_writes_png(default_run):
    data = (default_run["out"] / "response.png").read_bytes()
    assert data[:8] == PNG_MAGIC
    assert data[12:16] == b"IHDR"
    assert data[-8:-4] == b"IEND"
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert width > 200
    assert height > 200


def test_csv_output_matches_netcdf(default_run):
    out = default_run["out"]
    for label, cols in (("controlled", "t,q,theta,q_dot,theta_dot,f0"), ("uncontrolled", "t,q,q_dot,f0")):
        text = (out / f"{label}.csv").read_text()
        assert text.splitlines()[0] == cols
        assert text.splitlines()[1] == ",".join(UNITS[c] for c in cols.split(","))  # the units row
        table = np.loadtxt(out / f"{label}.csv", delimiter=",", skiprows=2)
        ds = _open(out / f"{label}.nc")
        assert table.shape == (6001, len(cols.split(",")))
        for j, name in enumerate(cols.split(",")):
            np.testing.assert_allclose(table[:, j], ds[name].values, rtol=1e-15, atol=0)
    assert sorted(p.name for p in out.iterdir()) == [
        ".rollersim-output.json",
        "PARAMS.csv",
        "controlled.csv",
        "controlled.nc",
        "response.png",
        "uncontrolled.csv",
        "uncontrolled.nc",
    ]


def test_progress_on_stderr_for_a_long_run(default_run):
    # 6000 steps are 3 chunks of 2048: progress is printed for each model (stderr is not a terminal here,
    # so one line per chunk passing a quarter, with tqdm's figures), ending at 100 %.
    err = default_run["stderr"]
    for what in ("uncontrolled", "controlled"):
        lines = [line.split(" [")[0] for line in err.splitlines() if line.startswith(f"{what}: ")]
        assert lines == [f"{what}: 33% 1/3", f"{what}: 67% 2/3", f"{what}: 100% 3/3"], err
    assert "\r" not in err
    assert "error" not in err


def test_short_run_prints_no_progress_and_no_csv_by_default(tmp_path, capsys):
    cap = _run(capsys, "--load", "synthetic", "--tmax", "10", "--out", str(tmp_path / "o"))  # one chunk
    assert cap.err == ""
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [
        ".rollersim-output.json",
        "controlled.nc",
        "response.png",
        "uncontrolled.nc",
    ]


def test_load_file(tmp_path, capsys):
    blade = params.paper()
    rec = synthetic_load(20.0, 0.005, omega0=blade.omega0, Omega=blade.Omega, seed=3)
    path = write_load(rec, tmp_path / "load.csv")
    assert read_load(path).synthetic
    cap = _run(capsys, "--load", str(path), "--out", str(tmp_path / "o"))
    ds = _open(tmp_path / "o" / "controlled.nc")
    # dt and t_end come from the file (0.005 s, 20 s), not from the --dt/--tmax defaults.
    np.testing.assert_allclose(ds["t"].values, rec.t, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(ds["f0"].values, rec.f0)
    assert int(ds.attrs["load_synthetic"]) == 1  # the file's header says synthetic: true
    assert ds.attrs["load_label"] == rec.label
    assert f"load: {rec.label}" in cap.out
    assert np.isfinite(_eta(cap.out))


def test_preset_nrel5mw(tmp_path, capsys):
    cap = _run(capsys, "--preset", "nrel5mw", "--load", "synthetic", "--tmax", "10", "--out", str(tmp_path / "o"))
    assert "blade nrel5mw: omega0 = 7.015" in cap.out, cap.out
    ds = _open(tmp_path / "o" / "controlled.nc")
    m0, k0, Omega = (float(ds.attrs[f"p_{k}"]) for k in ("m0", "k0", "Omega"))
    # The FE mode of the public data (test_params checks it closely), not Table 1's 1300 kg, 5.8e4 N/m.
    assert abs(m0 - 1.42e3) <= 5.0
    assert abs(k0 - 7.0e4) <= 500.0
    assert Omega == params.OMEGA_RATED
    # The roller is tuned to this blade: Re = x0 Ω² / (0.952 ω0)², ω0² = k0/m0.
    Re = 45.0 * Omega**2 / (0.952**2 * k0 / m0)
    assert float(ds.attrs["p_Re"]) == pytest.approx(Re, rel=1e-12)


def test_cli_run_never_imports_sympy(tmp_path):
    script = textwrap.dedent(f"""
        import sys
        from rollersim.cli.app import main
        rc = main(["simulate", "--tmax", "10", "--out", {str(tmp_path / "o")!r}])
        assert rc == 0, rc
        bad = sorted(m for m in sys.modules if m == "sympy" or m.startswith(("sympy.", "derive")))
        assert not bad, bad
        print("NO-SYMPY")
    """)
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])),
    }
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr
    assert "NO-SYMPY" in proc.stdout
    assert (tmp_path / "o" / "controlled.nc").is_file()


def test_flywheel_layout_takes_its_geometry_and_refuses_it_elsewhere(tmp_path, capsys):
    out = tmp_path / "fly"
    argv = ["--layout", "flywheel", "--r", "0.1", "--alpha", "0.25", "--R0", "0.3", "--load", "synthetic"]
    _run(capsys, *argv, "--t-end", "5", "--out", str(out))
    a = _open(out / "controlled.nc").attrs
    blade = params.paper()
    damper = params.RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031, layout="flywheel", r=0.1, alpha=0.25, R0=0.3)
    assert a["design_layout"] == "flywheel"
    assert float(a["design_me"]) == pytest.approx(damper.me, rel=1e-12)  # eq. (8) with the flywheel's J (Fig. 4)
    for bad, message in (
        (["--alpha", "0.2"], "--alpha applies only to --layout flywheel"),
        (["--layout", "flywheel", "--r", "0.1"], "--layout flywheel needs --r"),
        ([*argv[:5], "0.7", *argv[6:8]], r"--alpha = 0.7 is outside the allowed range \[0, 0.5\]"),
    ):
        assert main(["simulate", *bad, "--load", "synthetic", "--t-end", "5", "--out", str(tmp_path / "x")]) == 2
        assert re.search(message, capsys.readouterr().err), bad
    assert not (tmp_path / "x").exists()
