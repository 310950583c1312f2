"""Every CLI input has a range and every load file is checked, before any work; numbers print as typed (issue 15).

Each refusal is one line naming the option as typed (or the file), exit 2, nothing written. "Before any work" is
tested, not timed: the entry points of the work (the turbine run, the RK4 kernels, the synthetic generator, the
sweep, the optimiser, the benchmarks) are replaced by a function that fails loudly, so a check that came after
them would show up as an internal error instead of the expected line.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

import rollersim.export.c_package as export_c
from rollersim.blade import params
from rollersim.blade.simulate import simulate
from rollersim.cli import app as cli
from rollersim.core.validation import SEED_MAX, InputError, as_written, check_int, check_range, check_seed
from rollersim.loads.format import read_load, write_load
from rollersim.loads.record import LoadRecord
from rollersim.loads.synthetic import DEFAULT_BAND, dt_range, synthetic_load
from rollersim.optimize import api, ipopt
from rollersim.optimize.problem import Problem
from rollersim.turbine import run as turbine_run
from rollersim.turbine.loads import LoadSpec

BEYOND_64_BITS = str(2**70)  # 1180591620717411303424, the seed


class WorkedError(Exception):
    """Raised by the stand-ins of the work: a check came too late."""


def _work(*args, **kwargs):
    raise WorkedError("the work started before the inputs were checked")


@pytest.fixture
def no_work(monkeypatch):
    """Replace every entry point of real work by `_work` (see the module docstring)."""
    import rollersim.bench.read_load as bench_read_load  # noqa: PLC0415
    import rollersim.bench.sim2dof as bench_sim2dof  # noqa: PLC0415
    import rollersim.blade.simulate as blade_simulate  # noqa: PLC0415
    import rollersim.kernel.run as kernel_run  # noqa: PLC0415
    import rollersim.turbine.loads as turbine_loads  # noqa: PLC0415
    from rollersim.kernel import batched  # noqa: PLC0415
    from rollersim.loads import synthetic  # noqa: PLC0415
    from rollersim.optimize import sweep  # noqa: PLC0415

    for module, name in [
        (turbine_run, "build"),
        (turbine_run, "run"),
        (turbine_loads, "turbine_loads"),
        (kernel_run, "run_rk4"),
        (blade_simulate, "run_rk4"),
        (batched, "compiled"),
        (synthetic, "synthetic_load"),
        (api, "synthetic_load"),
        (api, "sweep"),
        (sweep, "sweep"),
        (ipopt, "optimize_problem"),
        (bench_sim2dof, "sim2dof"),
        (bench_read_load, "read_load"),
    ]:
        monkeypatch.setattr(module, name, _work)


def _run(capsys, argv) -> tuple[int, str]:
    rc = cli.main([str(a) for a in argv])
    return rc, capsys.readouterr().err


def _out(argv, tmp_path) -> list:
    """The --out option of a command that writes, into `tmp_path`."""
    return ["--out", tmp_path / "o"] if argv[0] in ("simulate", "sweep", "loads", "turbine") else []


def _refused(capsys, tmp_path, argv, *expected) -> str:
    """Run `argv` (with `_out`) and assert a one-line refusal holding `expected`, with nothing written."""
    out = _out(argv, tmp_path)
    rc, err = _run(capsys, [*argv, *out])
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith("rollersim: error: "), err
    for text in expected:
        assert text in lines[0], err
    assert "np." not in err  # numbers as typed (item 7)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "inputs") == [], "something was written"
    return lines[0]


# --- 1. seeds -------------------------------------------------------------------------------------------

SEED_COMMANDS = [
    ["loads", "--tmax", "2"],
    ["turbine", "--wind", "turbulent", "--tmax", "1"],
    ["simulate", "--tmax", "2"],  # turbine loads, the default
    ["simulate", "--load", "synthetic", "--tmax", "10"],
    ["sweep", "--tmax", "10", "--mass-ratio", "0.02", "--freq-ratio", "0.9,1", "--mu", "0.03"],
    ["optimize", "--tmax", "10", "--method", "grid", "--freq-ratio", "0.9,1", "--mu", "0.03"],
    ["optimize", "--V0", "15", "--tmax", "2", "--method", "grid", "--freq-ratio", "0.9,1", "--mu", "0.03"],
]


@pytest.mark.parametrize("seed", [BEYOND_64_BITS, "-1", str(SEED_MAX + 1)])
@pytest.mark.parametrize("argv", SEED_COMMANDS, ids=[" ".join(a[:3]) for a in SEED_COMMANDS])
def test_every_seed_option_is_checked_before_any_work(capsys, tmp_path, no_work, argv, seed):
    _refused(capsys, tmp_path, [*argv, "--seed", seed], f"--seed = {seed} is outside the allowed range [0, 2147483647]")


@pytest.mark.parametrize("argv", SEED_COMMANDS, ids=[" ".join(a[:3]) for a in SEED_COMMANDS])
def test_the_largest_seed_passes_every_check(capsys, tmp_path, no_work, argv):
    # The checks pass and the work begins (its stand-in raises): SEED_MAX is in every command's range.
    rc, err = _run(capsys, [*argv, "--seed", SEED_MAX, *_out(argv, tmp_path)])
    assert rc == 1, err
    assert "WorkedError" in err, err


def test_the_largest_seed_survives_the_netcdf_files_that_record_it(tmp_path):
    # The reason for the bound: a synthetic load's meta.seed (and a loads file's seed) is a netCDF3 attribute.
    blade = params.paper()
    record = synthetic_load(1.0, 0.01, omega0=blade.omega0, Omega=blade.Omega, seed=SEED_MAX)
    back = read_load(write_load(record, tmp_path / "load.nc"))
    assert back.meta["seed"] == SEED_MAX
    np.testing.assert_array_equal(back.f0, record.f0)
    # One more does not fit the 32-bit NC_INT of netCDF3 (the scipy engine): the bound is the format's.
    with pytest.raises((ValueError, OverflowError)):
        xr.Dataset(attrs={"seed": SEED_MAX + 1}).to_netcdf(tmp_path / "x.nc", engine="scipy")


def test_api_seeds_share_the_range():
    blade = params.paper()
    with pytest.raises(InputError, match=r"seed = 2147483648 is outside the allowed range \[0, 2147483647\]"):
        synthetic_load(1.0, 0.01, omega0=blade.omega0, Omega=blade.Omega, seed=SEED_MAX + 1)
    with pytest.raises(InputError, match=r"--seed = 1180591620717411303424 is outside"):
        LoadSpec(seed=2**70)
    assert LoadSpec(seed=np.int64(SEED_MAX)).seed == SEED_MAX


# --- 2. load files ---------------------------------------------------------------------------------------


def _netcdf_bytes(tmp_path, n: int = 50) -> bytes:
    t = 0.01 * np.arange(n)
    path = write_load(LoadRecord(t=t, f0=np.sin(t), label="x", synthetic=False), tmp_path / "full.nc")
    data = path.read_bytes()
    path.unlink()
    return data


def _empty_variables(path):
    xr.Dataset({"f0": ("t", np.empty(0), {"units": "N"})}, coords={"t": ("t", np.empty(0), {"units": "s"})}).to_netcdf(
        path, engine="scipy"
    )


LOAD_FILES = [
    ("zero-bytes", lambda p, data: p.write_bytes(b""), "the file is empty (0 bytes)"),
    ("magic-only", lambda p, data: p.write_bytes(data[:4]), "truncated or damaged"),
    ("header-cut", lambda p, data: p.write_bytes(data[:120]), "truncated or damaged"),
    ("data-cut", lambda p, data: p.write_bytes(data[: len(data) - 100]), "truncated or damaged"),
    ("empty-variables", lambda p, data: _empty_variables(p), "t and f0 hold 0 sample(s)"),
    ("not-netcdf", lambda p, data: p.write_text("t,f0\n0,1\n"), "does not start with the netCDF3 or netCDF4"),
    ("hdf5", lambda p, data: p.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(64)), "a netCDF4 (HDF5) file"),
]


@pytest.mark.parametrize(("make", "expected"), [c[1:] for c in LOAD_FILES], ids=[c[0] for c in LOAD_FILES])
@pytest.mark.parametrize("command", ["simulate", "sweep", "optimize"])
def test_a_bad_netcdf_load_is_one_line_naming_the_file(capsys, tmp_path, no_work, command, make, expected):
    data = _netcdf_bytes(tmp_path)
    (tmp_path / "inputs").mkdir()
    path = tmp_path / "inputs" / "load.nc"
    make(path, data)
    line = _refused(capsys, tmp_path, [command, "--load", path], str(path), expected)
    assert "Traceback" not in line


def test_every_truncation_of_a_netcdf_load_is_an_input_error(tmp_path):
    # Every prefix of a small file: the header ends early, the data ends early, or the file is whole.
    data = _netcdf_bytes(tmp_path, n=20)
    path = tmp_path / "cut.nc"
    for n in range(len(data)):
        path.write_bytes(data[:n])
        with pytest.raises(InputError, match=r"cut\.nc: ") as err:
            read_load(path)
        assert "\n" not in str(err.value)
    path.write_bytes(data)
    assert read_load(path).f0.size == 20


def test_a_load_folder_is_named_as_a_folder(tmp_path):
    (tmp_path / "d.csv").mkdir()
    with pytest.raises(InputError, match=r"d\.csv: load file is a folder"):
        read_load(tmp_path / "d.csv")


# --- 3. every numeric option -----------------------------------------------------------------------------

SWEEP = ["sweep", "--load", "synthetic", "--tmax", "10", "--mass-ratio", "0.02", "--mu", "0.03"]
GRID = ["--method", "grid", "--freq-ratio", "0.9,1", "--mu", "0.03"]
OPTIONS = [
    # sweep
    ([*SWEEP, "--workers", "-3"], "--workers = -3 is outside the allowed range [1, inf)"),
    ([*SWEEP, "--workers", "0"], "--workers = 0 is outside the allowed range [1, inf)"),
    ([*SWEEP, "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers applies only to the local"),
    ([*SWEEP, "--freq-ratio", "0.9:1:0"], "--freq-ratio = '0.9:1:0': N = 0 is outside the allowed range [1, 10001]"),
    ([*SWEEP, "--freq-ratio", "0.9:1:1000000000"], "N = 1000000000 is outside the allowed range [1, 10001]"),
    ([*SWEEP, "--freq-ratio", "0.9:1:1"], "one point (N = 1) needs STOP = START"),
    ([*SWEEP, "--freq-ratio", "0,0.9"], "--freq-ratio = 0 is outside the allowed range (0, inf)"),
    ([*SWEEP, "--mu", "-1", "--freq-ratio", "0.9"], "--mu = -1 is outside the allowed range [0, 1]"),
    ([*SWEEP, "--mass-ratio", "0.02,0", "--freq-ratio", "0.9"], "--mass-ratio = 0 is outside the allowed range (0, 1]"),
    ([*SWEEP, "--x0", "45,100", "--freq-ratio", "0.9"], "--x0 (from the hub centre) = 100 m is outside the allowed"),
    ([*SWEEP, "--tmax", "-10", "--freq-ratio", "0.9"], "--tmax = -10 s is outside the allowed range [0.01, inf) s"),
    ([*SWEEP, "--dt", "0", "--freq-ratio", "0.9"], "--dt = 0 s is outside the allowed range (0, inf) s"),
    ([*SWEEP, "--dt", "0.5", "--freq-ratio", "0.9"], "--dt = 0.5 s is too coarse for the synthetic load"),
    ([*SWEEP, "--eps", "0", "--freq-ratio", "0.9"], "--eps = 0 rad/s is outside the allowed range (0, inf)"),
    # optimize
    (["optimize", "--starts", "0"], "--starts = 0 is outside the allowed range [1, 81]"),
    (["optimize", "--starts", "82"], "--starts = 82 is outside the allowed range [1, 81]"),
    (["optimize", "--theta-max", "-1"], "--theta-max = -1 rad is outside the allowed range (0, inf) rad"),
    (["optimize", "--free", "freq_ratio,Re"], "--free = 'freq_ratio,Re'; allowed: distinct names among"),
    (["optimize", "--mass-ratio", "2"], "--mass-ratio = 2 is outside the allowed range (0, 1]"),
    (["optimize", "--x0", "-5"], "--x0 (from the hub centre) = -5 m is outside the allowed range [1.5, 63] m"),
    (["optimize", "--ti", "3", *GRID], "--ti = 3 is outside the allowed range [0, 1]"),
    (["optimize", "--V0", "12", "--load", "x.csv"], "--V0 applies only to generated loads"),
    (["optimize", "--method", "grid", "--mu", "0:0.08:0"], "--mu = '0:0.08:0': N = 0 is outside"),
    (["optimize", "--load", "synthetic", "--dt", "1e-12", "--tmax", "1e-10"], "--dt = 1e-12 s is too fine for the"),
    # simulate
    (["simulate", "--load", "synthetic", "--tmax", "-1"], "--tmax = -1 s is outside the allowed range [0.01, inf) s"),
    (["simulate", "--tmax", "0.001"], "--tmax = 0.001 s is outside the allowed range [0.01, inf) s"),
    (["simulate", "--freq-ratio", "0"], "--freq-ratio = 0 is outside the allowed range (0, inf)"),
    (["simulate", "--r", "-1"], "--r = -1 m is outside the allowed range (0, inf) m"),
    (["simulate", "--friction", "smooth", "--eps", "-1"], "--eps = -1 rad/s is outside the allowed range (0, inf)"),
    (["simulate", "--x0", "0", "--x0-origin", "root", "--mu", "2"], "--mu = 2 is outside the allowed range [0, 1]"),
    (["simulate", "--x0", "62", "--x0-origin", "root"], "--x0 (from the blade root) = 62 m is outside the allowed"),
    (["simulate", "--ti", "-0.1"], "--ti = -0.1 is outside the allowed range [0, 1]"),
    # turbine
    (["turbine", "--wind", "turbulent", "--ti", "5"], "--ti = 5 is outside the allowed range [0, 1]"),
    (["turbine", "--ti", "0.1"], "--ti applies only to --wind turbulent"),
    (["turbine", "--tmax", "0"], "--tmax = 0 s is outside the allowed range (0, inf) s"),
    (["turbine", "--dt", "-0.01"], "--dt = -0.01 s is outside the allowed range (0, inf) s"),
    (["turbine", "--t-settle", "-1"], "--t-settle = -1 s is outside the allowed range [0, 600] s"),
    (["turbine", "--t-settle", "1e9"], "--t-settle = 1e+09 s is outside the allowed range [0, 600] s"),
    (["turbine", "--dt-out", "-1"], "--dt-out = -1 s is outside the allowed range [0.01, inf) s"),
    (["turbine", "--dt-out", "0.015"], "--dt-out = 0.015 s must be a whole multiple of --dt = 0.01 s"),
    (["turbine", "--tau1", "3"], "--tau1 applies only to --dbemt constant"),
    (["turbine", "--dbemt", "constant", "--tau1", "0"], "--tau1 = 0 s is outside the allowed range [0.01, 100] s"),
    (["turbine", "--damper", "--mass-ratio", "5"], "--mass-ratio = 5 is outside the allowed range (0, 1]"),
    (["turbine", "--damper", "--x0", "500"], "--x0 (from the hub centre) = 500 m is outside the allowed range"),
    (["turbine", "--damper", "--mu", "-1"], "--mu = -1 is outside the allowed range [0, 1]"),
    # loads
    (["loads", "--turbulence", "paper", "--L", "-1"], "--L = -1 m is outside the allowed range (0, inf) m"),
    (["loads", "--L", "100"], "--L and --covariance apply only to --turbulence paper"),
    (["loads", "--t-settle", "-1"], "--t-settle = -1 s is outside the allowed range [0, 600] s"),
    (["loads", "--t-settle", "601"], "--t-settle = 601 s is outside the allowed range [0, 600] s"),
    (["loads", "--dt", "0"], "--dt = 0 s is outside the allowed range (0, inf) s"),
    (["loads", "--tmax", "-5"], "--tmax = -5 s is outside the allowed range (0, inf) s"),
    (["loads", "--ti", "1.5"], "--ti = 1.5 is outside the allowed range [0, 1]"),
    # bench
    (["bench", "sim2dof", "--repeat", "0"], "--repeat = 0 is outside the allowed range [1, inf)"),
    (["bench", "sim2dof", "--tmax", "-1"], "--tmax = -1 s is outside the allowed range (0, inf) s"),
    (["bench", "read-load", "--n-rows", "1"], "--n-rows = 1 is outside the allowed range [2, inf)"),
    (["bench", "read-load", "--n-rows", str(10**15)], "--n-rows 1000000000000000"),
]


@pytest.mark.parametrize(("argv", "expected"), OPTIONS, ids=[" ".join(a) for a, _ in OPTIONS])
def test_every_numeric_option_is_checked_before_any_work(capsys, tmp_path, no_work, argv, expected):
    _refused(capsys, tmp_path, argv, expected)


def test_grid_axes_take_one_point_and_the_largest_allowed():
    assert api.parse_axis("--mu", "0.03:0.03:1") == (0.03,)
    assert len(api.parse_axis("--mu", f"0:0.08:{api.MAX_AXIS_POINTS}")) == api.MAX_AXIS_POINTS
    with pytest.raises(InputError, match="at most 10001"):
        api.parse_axis("--mu", ",".join(str(k) for k in range(api.MAX_AXIS_POINTS + 1)))


# --- 4. export-c into a folder with a user's file -----------------------------------------------------------

DAMAGED_RECORDS = ["[1, 2]", '"x"', "null", "3", "true", '{"schema": 1}', '{"schema": 1, "files": []}', '{"sch']


@pytest.mark.parametrize("record", DAMAGED_RECORDS)
def test_export_c_refuses_a_damaged_export_and_keeps_the_users_file(capsys, tmp_path, record):
    out = tmp_path / "exp"
    assert cli.main(["export-c", "--model", "blade", "--out", str(out)]) == 0
    (out / "NOTES.txt").write_text("mine")
    (out / export_c.EXPORT_MANIFEST).write_text(record)
    capsys.readouterr()
    # --check says stale (exit 1), one line per problem, no internal error.
    assert cli.main(["export-c", "--check", str(out)]) == 1
    captured = capsys.readouterr()
    assert captured.err == "", captured.err  # no internal error, no traceback
    assert captured.out.splitlines()[-1].endswith(
        f"stale; re-export with `rollersim export-c --model MODEL --out {out}`"
    )
    # A file of the set changed since rollersim wrote it (the output record holds each file's sha256): the
    # export is refused in one line, exit 2, rather than overwriting what may be an edit; nothing is touched.
    assert cli.main(["export-c", "--model", "blade", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "export.json is not the file rollersim wrote there (its content changed since)" in err[0]
    assert (out / "NOTES.txt").read_text() == "mine"
    assert (out / export_c.EXPORT_MANIFEST).read_text() == record


def test_export_c_refuses_a_users_folder_whose_export_json_is_a_list(capsys, tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "NOTES.txt").write_text("mine")
    (mine / export_c.EXPORT_MANIFEST).write_text("[1, 2]")  # no output record: not rollersim's
    assert cli.main(["export-c", "--model", "blade", "--out", str(mine)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "holds files rollersim did not write" in err[0], err
    assert sorted(p.name for p in mine.iterdir()) == ["NOTES.txt", "export.json"]
    assert (mine / "NOTES.txt").read_text() == "mine"


# --- 5. optimize and sweep: simulate's load checks, a reason for no start, V0 within cut-in … cut-out --------


def _scaled_load(tmp_path, scale: float):
    blade = params.paper()
    rec = synthetic_load(20.0, 0.01, omega0=blade.omega0, Omega=blade.Omega, seed=0)
    (tmp_path / "inputs").mkdir()
    path = tmp_path / "inputs" / f"f0x{scale:g}.csv"
    return write_load(LoadRecord(t=rec.t, f0=scale * rec.f0, label="scaled", synthetic=False), path)


@pytest.mark.parametrize("scale", [1e3, 1e12])
@pytest.mark.parametrize(
    "command", [["optimize"], ["optimize", *GRID], ["sweep", "--freq-ratio", "0.9,1"], ["simulate"]]
)
def test_optimize_and_sweep_refuse_the_loads_simulate_refuses(capsys, tmp_path, no_work, command, scale):
    path = _scaled_load(tmp_path, scale)
    _refused(capsys, tmp_path, [*command, "--load", path], f"{path}: load f0: max |f0|", "more than the blade is long")


def test_no_start_says_why(monkeypatch):
    blade = params.paper()
    problem = Problem("paper", synthetic_load(10.0, 0.01, omega0=blade.omega0, Omega=blade.Omega))

    class Diverging:  # a kernel whose every run diverged
        source = type("Source", (), {"nx": 4})()  # the blade-roller state

        def run(self, f0, t0, dt, P, x0=None):
            n = P.shape[1]
            return type("Run", (), {"sigma_q": np.full(n, np.nan), "diverged": np.ones(n, dtype=bool)})()

    monkeypatch.setattr(ipopt.kmod, "compiled", lambda *a, **k: Diverging())
    with pytest.raises(ipopt.OptimizeError, match=r"no start: every design of the 9 × 9 scan .* diverged"):
        ipopt.optimize_problem(problem, 0.02, 45.0, n_starts=1)


V0_COMMANDS = [
    ["simulate", "--tmax", "2"],
    ["optimize", "--tmax", "2", *GRID],
    ["loads", "--tmax", "2"],
    ["turbine", "--tmax", "1"],
    ["turbine", "--tmax", "1", "--wind", "turbulent"],
]


@pytest.mark.parametrize(
    ("V0", "words"),
    [("2", "below the NREL 5 MW's cut-in wind speed 3 m/s"), ("-1", "below"), ("40", "above the NREL 5 MW's cut-out"),
     ("60", "above the NREL 5 MW's cut-out wind speed 25 m/s")],
)  # fmt: skip
@pytest.mark.parametrize("argv", V0_COMMANDS, ids=[" ".join(a[:3]) for a in V0_COMMANDS])
def test_v0_outside_cut_in_cut_out_is_refused_with_the_right_end(capsys, tmp_path, no_work, argv, V0, words):
    _refused(capsys, tmp_path, [*argv, "--V0", V0], f"--V0 = {V0} m/s is outside the allowed range [3, 25] m/s", words)


@pytest.mark.parametrize("V0", [3.0, 25.0])
def test_cut_in_and_cut_out_themselves_are_allowed(no_work, V0):
    assert LoadSpec(V0=V0).V0 == V0
    with pytest.raises(WorkedError):  # past the check, into the run
        turbine_run.turbine(V0, 1.0, t_settle=0.0)


def test_the_api_refuses_v0_beyond_cut_out_before_the_run(no_work):
    with pytest.raises(InputError, match=r"V0 = 60 m/s is outside the allowed range \[3, 25\] m/s: it is above"):
        turbine_run.turbine(60.0, 1.0)
    with pytest.raises(InputError, match="below the NREL 5 MW's cut-in"):
        turbine_run.turbine(lambda t: np.full_like(t, 2.5), 1.0)


# --- 6. the check blames the input that is wrong ------------------------------------------------------------


def test_a_band_edge_near_zero_is_blamed_on_the_band_not_on_dt():
    blade = params.paper()
    with pytest.raises(InputError) as err:
        synthetic_load(10.0, 0.01, omega0=blade.omega0, Omega=blade.Omega, band=(1e-9, 1.3))
    msg = str(err.value)
    assert msg.startswith("band = (1e-09, 1.3) is wider than the synthetic load's band-pass filter resolves at any dt")
    assert "smallest allowed dt" not in msg


def test_a_band_that_some_dt_resolves_offers_both_fixes():
    blade = params.paper()
    with pytest.raises(InputError, match=r"raise dt to at least .* s or band\[0\] to at least"):
        synthetic_load(10.0, 0.01, omega0=blade.omega0, Omega=blade.Omega, band=(1e-5, 1.3))
    with pytest.raises(InputError, match=r"lower dt below 0\.3618 s or band\[1\] below 0\.9407"):
        synthetic_load(10.0, 0.5, omega0=blade.omega0, Omega=blade.Omega)
    _, hi = dt_range(blade.omega0, DEFAULT_BAND)
    assert hi == pytest.approx(math.pi / (1.3 * blade.omega0), rel=1e-15)


def _zeros(n: int = 11) -> np.ndarray:
    return np.zeros(n)


def test_a_huge_freq_ratio_is_blamed_on_the_tuning_not_on_dt():
    blade = params.paper()
    damper = params.RollerDamper.from_tuning(blade, 0.02, 1000.0, 0.031)
    with pytest.raises(InputError) as err:
        simulate(blade, damper, _zeros(), dt=0.01)
    assert str(err.value).startswith("damper.freq_ratio = ωd/ω0 = 1000 ")
    assert "fix that value, not dt" in str(err.value)


def test_a_huge_g_is_blamed_on_g_not_on_dt():
    b = params.paper()
    blade = params.BladeModal(
        m0=b.m0, k0=b.k0, zeta0=b.zeta0, L=b.L, Omega=b.Omega, g=1e6, x0=b.x0, a=b.a, b=b.b, hub_radius=b.hub_radius
    )
    damper = params.RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031)
    with pytest.raises(InputError, match=r"^blade\.g = 1e\+06 m/s\^2 is outside the plausible range \[0, 10\]"):
        simulate(blade, damper, _zeros(), dt=0.01)


def test_a_huge_roller_radius_is_blamed_on_the_roller():
    blade = params.paper()
    damper = params.RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031, r=1e9)
    with pytest.raises(InputError, match=r"^damper\.me = .* outside the plausible range \(0, 10 m0\]"):
        simulate(blade, damper, _zeros(), dt=0.01)


def test_a_plausible_design_at_a_coarse_dt_is_still_blamed_on_dt():
    blade = params.paper()
    damper = params.RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031)
    with pytest.raises(InputError, match=r"^dt = 0\.5 s is outside the allowed range"):
        simulate(blade, damper, _zeros(), dt=0.5)


# --- 7. numbers as a user writes them -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("value", "text"),
    [(np.float64(0.01), "0.01"), (np.float32(0.5), "0.5"), (np.int64(7), "7"), (1e-9, "1e-09"), (600.0, "600"),
     (0.0100000001, "0.0100000001"), (0.1 + 0.2, "0.30000000000000004"), ((np.float64(0.7), 1.3), "(0.7, 1.3)"),
     (math.inf, "inf"), (2**70, BEYOND_64_BITS), (np.bool_(True), "True"), ("x", "'x'")],
)  # fmt: skip
def test_as_written(value, text):
    assert as_written(value) == text


NUMPY_INPUTS = [
    lambda: check_range("x", np.float64(0.0100000001), 0.02),
    lambda: check_range("x", np.float32(np.nan)),
    lambda: check_int("n", np.float64(2.5), 1),
    lambda: check_seed("--seed", np.int64(-1)),
    lambda: check_seed("--seed", np.float64(1.0)),
    lambda: synthetic_load(1.0, 0.01, omega0=6.7, Omega=1.27, seed=np.int64(-1)),
    lambda: synthetic_load(1.0, 0.01, omega0=6.7, Omega=1.27, seed=np.float64(1.0)),
    lambda: synthetic_load(1.0, np.float64(0.01), omega0=6.7, Omega=1.27, band=(np.float64(0.7),)),
    lambda: synthetic_load(1.0, np.float64(0.4), omega0=np.float64(6.7), Omega=1.27),
    lambda: LoadSpec(seed=np.float64(1.0)),
    lambda: LoadSpec(V0=np.float64(40.0)),
    lambda: turbine_run.check_wind_speed("--V0", np.float64(2.5)),
    lambda: params.RollerDamper.from_tuning(params.paper(), np.float64(2.0), 0.952, 0.031),
    lambda: params.paper(x0=np.float64(70.0)),
    lambda: LoadRecord(t=np.arange(3.0), f0=np.zeros(3), label="x", synthetic=False).check_matches(
        np.float64(1.0), np.float64(2.5)
    ),
    lambda: LoadRecord(t=np.arange(3.0), f0=np.zeros(3), label="x", synthetic=False).check_matches(np.float64(0.5), 2),
    lambda: LoadRecord(t=np.array([0.0, 1.0, 1.5]), f0=np.zeros(3), label="x", synthetic=False),
    lambda: api.parse_axis("--mu", "0:0.08:0"),
    lambda: ipopt.check_options(("freq_ratio",), np.int64(0), None, None),
    lambda: ipopt.check_options(("freq_ratio",), 1, None, np.float64(-1.0)),
]


@pytest.mark.parametrize("call", NUMPY_INPUTS, ids=range(len(NUMPY_INPUTS)))
def test_numpy_scalars_print_as_numbers_in_messages(call):
    with pytest.raises(InputError) as err:
        call()
    assert "np." not in str(err.value), str(err.value)
    assert "\n" not in str(err.value)


def test_integer_checks_of_other_rooms_print_numpy_numbers_as_numbers():
    # The checks of the turbulence field and the beam take numpy integers and non-integers alike.
    from rollersim.blade.beam import check_n_elements  # noqa: PLC0415
    from rollersim.wind.turbulence import Turbulence  # noqa: PLC0415

    for call, name in [
        (lambda: check_n_elements(np.float64(2.5)), "n_elements"),
        (lambda: Turbulence(V0=15.0, I=0.1, seed=np.float64(1.5)), "seed"),
    ]:
        with pytest.raises(InputError, match=rf"{name} = 2\.5|{name} = 1\.5") as err:
            call()
        assert "np." not in str(err.value)
