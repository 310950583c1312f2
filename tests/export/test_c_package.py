import json
import math
import shutil
import subprocess

import numpy as np
import pytest

import rollersim.export.c_package as export_c
from rollersim.blade import params
from rollersim.cli import export_c as export_cli
from rollersim.core import manifest
from rollersim.core.artefacts import generated_dir, load_model
from rollersim.core.outputs import OutputError
from rollersim.core.validation import InputError, check_range
from rollersim.kernel.run import run_rk4

NAME = "blade_roller"
DT, N_STEPS = 0.01, 2000

pytestmark = pytest.mark.skipif(
    shutil.which("gcc") is None or shutil.which("make") is None, reason="needs gcc and make"
)


def paper_values():
    """The Fig. 11 case: the paper's blade with the tuned roller (m/m0 = 0.02, ωd/ω0 = 0.952, μ = 0.031)."""
    blade = params.paper()
    damper = params.RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031)
    return params.parameter_values(blade, damper, eps=1e-3)


def write_params(path, values, dt=DT):
    lines = [f"{k},{float(v)!r}" for k, v in values.items()] + [f"dt,{float(dt)!r}"]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_load(path, f0, dt=DT, header="t,f0"):
    rows = [f"{k * dt!r},{float(f)!r}" for k, f in enumerate(f0)]
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def run(exe, params_csv, load_csv):
    return subprocess.run([str(exe), str(params_csv), str(load_csv)], capture_output=True, text=True, check=False)


def read_traj(stdout):
    lines = stdout.splitlines()
    return lines[0], np.loadtxt(lines[1:], delimiter=",", ndmin=2)


def make(directory, name=NAME):
    """Build with the export's own Makefile."""
    subprocess.run(["make", "-C", str(directory), "CC=gcc"], check=True, capture_output=True, text=True)
    return directory / f"{name}_sim"


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    """Double and float exports built with the shipped Makefile, a seeded load and the Python reference."""
    tmp = tmp_path_factory.mktemp("export_c")
    values = paper_values()
    model = load_model(NAME)
    ordered = {k: values[k] for k in model.param_names}
    f0 = 1e4 * np.random.default_rng(42).standard_normal(N_STEPS + 1)
    p = np.array(list(ordered.values()))
    X, used = run_rk4(model, "", np.zeros(4), f0, 0.0, DT, p, backend="compiled")
    assert used == "compiled"
    exes = {prec: make(export_c.export(NAME, tmp / prec, precision=prec)) for prec in export_c.PRECISIONS}
    return {
        "tmp": tmp,
        "values": ordered,
        "params_csv": write_params(tmp / "PARAMS.csv", ordered),
        "load_csv": write_load(tmp / "LOAD.csv", f0),
        "X": X,
        "exe": exes,
    }


@pytest.fixture(scope="module")
def trajectories(case):
    out = {}
    for prec, exe in case["exe"].items():
        proc = run(exe, case["params_csv"], case["load_csv"])
        assert proc.returncode == 0, proc.stderr
        out[prec] = read_traj(proc.stdout)
    return out


def test_double_export_matches_python_runtime(case, trajectories):
    header, Y = trajectories["double"]
    assert header == "t,q,theta,q_dot,theta_dot"
    assert Y.shape == (N_STEPS + 1, 5)
    np.testing.assert_array_equal(Y[0], 0.0)  # at rest at t = 0
    np.testing.assert_allclose(Y[:, 0], DT * np.arange(N_STEPS + 1), rtol=0, atol=1e-12)
    assert np.max(np.abs(case["X"][1])) > 0.1  # the roller moves: the comparison exercises the friction
    rel = export_c.max_relative_difference(Y[:, 1:].T, case["X"])
    print(f"max relative difference, C double vs Python runtime: {rel:.3e}")
    assert rel <= 1e-10


def test_float_export_runs_and_its_error_is_reported(trajectories, record_property):
    header, Yf = trajectories["float"]
    _, Yd = trajectories["double"]
    assert header == "t,q,theta,q_dot,theta_dot"
    assert Yf.shape == Yd.shape
    rel = export_c.max_relative_difference(Yf[:, 1:].T, Yd[:, 1:].T)
    record_property("float_vs_double_max_rel_error", rel)
    print(f"max relative error, C float vs C double over {N_STEPS} steps: {rel:.3e}")
    assert 0 < rel < 1e-3  # single precision, not a broken build


def test_embedded_flavour_is_not_the_host_flavour(case):
    d, f = case["tmp"] / "double", case["tmp"] / "float"
    for folder, real in ((d, "double"), (f, "float")):
        h = (folder / f"{NAME}_model.h").read_text()
        assert f"typedef {real} {NAME}_real;" in h
    assert "long long int" in (generated_dir() / f"{NAME}.h").read_text()  # generated/ stays host flavour
    record = json.loads((f / export_c.EXPORT_MANIFEST).read_text())
    assert record["precision"] == "float"


def test_exact_flags_no_heap_and_only_libm(case, tmp_path):
    folder = case["tmp"] / "double"
    assert f"CFLAGS = {' '.join(export_c.CFLAGS)}" in (folder / "Makefile").read_text()
    assert export_c.CFLAGS == ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion", "-O2")
    objs = []
    for src in (f"{NAME}_model.c", f"{NAME}.c"):
        obj = tmp_path / (src + ".o")
        subprocess.run(["gcc", *export_c.CFLAGS, "-c", str(folder / src), "-o", str(obj)], check=True)
        objs.append(str(obj))
    if shutil.which("nm"):
        undefined = subprocess.run(["nm", "-u", *objs], capture_output=True, text=True, check=True).stdout
        assert not {"malloc", "calloc", "realloc", "free"} & set(undefined.split())
    if shutil.which("readelf"):
        dyn = subprocess.run(
            ["readelf", "-d", str(case["exe"]["double"])], capture_output=True, text=True, check=True
        ).stdout
        needed = {line.split("[")[1].split(".so")[0] for line in dyn.splitlines() if "(NEEDED)" in line}
        assert needed <= {"libm", "libc"}


def test_generic_export_of_the_one_dof_blade(tmp_path):
    model = load_model("blade")
    values = {k: paper_values()[k] for k in model.param_names}
    f0 = 1e4 * np.random.default_rng(1).standard_normal(301)
    exe = make(export_c.export("blade", tmp_path / "blade"), "blade")
    proc = run(exe, write_params(tmp_path / "P.csv", values), write_load(tmp_path / "L.csv", f0))
    assert proc.returncode == 0, proc.stderr
    header, Y = read_traj(proc.stdout)
    assert header == "t,q,q_dot"
    X, _ = run_rk4(model, "", np.zeros(2), f0, 0.0, DT, np.array(list(values.values())))
    assert export_c.max_relative_difference(Y[:, 1:].T, X) <= 1e-10
    text = (tmp_path / "blade" / "blade.h").read_text()
    assert "blade_real k0; /**< modal stiffness" in text


@pytest.mark.skipif(shutil.which("cmake") is None, reason="needs cmake")
def test_cmake_build(case, tmp_path):
    src = tmp_path / "src"
    shutil.copytree(case["tmp"] / "double", src, ignore=shutil.ignore_patterns(f"{NAME}_sim"))
    build = tmp_path / "build"
    subprocess.run(
        ["cmake", "-S", str(src), "-B", str(build), "-DCMAKE_C_COMPILER=gcc"], check=True, capture_output=True
    )
    subprocess.run(["cmake", "--build", str(build)], check=True, capture_output=True)
    proc = run(build / f"{NAME}_sim", case["params_csv"], case["load_csv"])
    assert proc.returncode == 0, proc.stderr
    assert export_c.max_relative_difference(read_traj(proc.stdout)[1][:, 1:].T, case["X"]) <= 1e-10


def one_sample_load(tmp_path):
    # The shortest valid load: two samples, one RK4 step (both readers refuse a one-row record).
    return write_load(tmp_path / "L0.csv", [0.0, 0.0])


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("m0", -1300.0),
        ("me", 20.0),
        ("Re", 45.0),
        ("Re", 60.0),
        ("mu", -0.1),
        ("dt", 0.0),
        ("dt", -0.01),
        ("dt", math.nan),
        ("g", math.inf),
    ],
)
def test_invalid_parameter_names_the_field(case, tmp_path, field, value):
    values = dict(case["values"])
    dt = DT
    if field == "dt":
        dt = value
    else:
        values[field] = value
    proc = run(case["exe"]["double"], write_params(tmp_path / "P.csv", values, dt), one_sample_load(tmp_path))
    assert proc.returncode == 3
    assert f"invalid {field} = " in proc.stderr
    assert proc.stdout == ""
    # ... and Python refuses the same value.
    with pytest.raises(InputError, match=field):
        python_check(values, dt)


def python_check(values, dt):
    """The Python side's checks of a parameter vector and of dt (`rollersim.loads`, `rollersim.blade.simulate`)."""
    check_range("dt", dt, 0.0, math.inf, lo_open=True, unit="s")
    params.check_parameters(values)


def probe_values(rule, values):
    """Values at, just inside and just outside each finite bound of a rule, and non-finite ones."""
    out = [math.nan, math.inf, -math.inf]
    lo, hi, _, _ = rule
    for bound in (lo, hi):
        b = math.prod(values[n] for n in bound.split("*")) if isinstance(bound, str) else bound  # "m0*Omega*Omega"
        if math.isfinite(b):
            out += [b, math.nextafter(b, -math.inf), math.nextafter(b, math.inf)]
    return out


def test_c_ranges_are_python_ranges(case, tmp_path):
    """Every bound of PARAMETER_RULES, probed on both sides: the C accepts exactly what Python accepts."""
    load = one_sample_load(tmp_path)
    base = case["values"]
    n = 0
    for name, rule in params.PARAMETER_RULES.items():
        if name not in base:
            continue  # another model's parameter (blade_tmd's kt, ct): test_every_model_has_its_rules
        for v in probe_values(rule, base):
            values = base | {name: v}
            try:
                params.check_parameters(values)
                python_ok = True
            except InputError:
                python_ok = False
            proc = run(case["exe"]["double"], write_params(tmp_path / "P.csv", values), load)
            # Exit 4: the one step diverged, possible for extreme valid values (Re = 5e-324); 3: refused.
            assert proc.returncode in (0, 3, 4), (name, v, proc.stderr)
            assert (proc.returncode != 3) == python_ok, (name, v, proc.stderr)
            n += 1
    assert n > 40


def test_every_model_has_its_rules():
    # The one rule table covers every 2-DOF model's parameters, its bounds naming only that model's parameters.
    for name in ("blade", "blade_roller", "blade_tmd"):
        model = load_model(name)
        rules = export_c._rules(model)
        assert set(rules) == set(model.param_names)
        assert all(rule is not None for rule in rules.values()), name


@pytest.mark.parametrize(
    ("params_edit", "load_edit", "message"),
    [
        (lambda s: s.replace("mu,", "mu,x"), None, "PARAMS.csv:10: mu = 'x0.031' is not a number"),
        (lambda s: s.replace("g,", "gravity,"), None, "unknown parameter 'gravity'"),
        (
            lambda s: "\n".join(line for line in s.splitlines() if not line.startswith("x0,")),
            None,
            "missing parameter x0",
        ),
        (lambda s: s + "m0,1\n", None, "parameter 'm0' given twice"),
        (lambda s: s.replace("Re,", "Re "), None, "PARAMS.csv:6: expected 'name,value'"),
        (None, lambda s: s.replace("t,f0", "time,f0"), "LOAD.csv:1: header must be 't,f0'"),
        (None, lambda s: s.replace("\n0.01,", "\n0.01;"), "LOAD.csv:3: expected 2 comma-separated values"),
        (None, lambda s: s.replace("\n0.02,", "\n0.025,"), "LOAD.csv:4: t = 0.025"),
        (None, lambda s: s.replace("\n0.03,", "\n0.03,nan"), "LOAD.csv:5: 'nan"),
        (None, lambda s: "", "empty file"),
        (None, lambda s: "t,f0\n", "no load samples"),
    ],
)
def test_malformed_csv_gives_a_clear_error(case, tmp_path, params_edit, load_edit, message):
    p = tmp_path / "PARAMS.csv"
    load = tmp_path / "LOAD.csv"
    p.write_text((params_edit or str)(case["params_csv"].read_text()))
    load.write_text((load_edit or str)("\n".join(case["load_csv"].read_text().splitlines()[:6]) + "\n"))
    proc = run(case["exe"]["double"], p, load)
    assert proc.returncode == 2
    assert message in proc.stderr


def test_usage_and_missing_file(case, tmp_path):
    exe = case["exe"]["double"]
    proc = subprocess.run([str(exe)], capture_output=True, text=True, check=False)
    assert proc.returncode == 1
    assert "usage" in proc.stderr
    proc = run(exe, case["params_csv"], tmp_path / "nope.csv")
    assert proc.returncode == 2
    assert "cannot open" in proc.stderr


def test_export_records_its_sources_and_is_deterministic(case, tmp_path):
    folder = case["tmp"] / "double"
    record = json.loads((folder / export_c.EXPORT_MANIFEST).read_text())
    m = load_model(NAME).manifest
    assert record["source"]["derivation_sha256"] == m["derivation"]["sha256"]
    assert record["source"]["artefacts"] == m["artefacts"]
    assert record["source"]["manifest_sha256"] == manifest.file_sha256(generated_dir() / f"{NAME}.json")
    assert set(record["files"]) == {
        f"{NAME}_model.c",
        f"{NAME}_model.h",
        f"{NAME}.c",
        f"{NAME}.h",
        "main.c",
        "Makefile",
        "CMakeLists.txt",
        "README.md",
    }
    again = export_c.export(NAME, tmp_path / "again")
    assert (again / export_c.EXPORT_MANIFEST).read_text() == (folder / export_c.EXPORT_MANIFEST).read_text()
    readme = (folder / "README.md").read_text()
    for needle in (
        "make",
        f"./{NAME}_sim PARAMS.csv LOAD.csv > TRAJ.csv",
        "| Re | m | (0, x0) |",
        "| q | m |",
        m["derivation"]["sha256"],
        "derive/blade_roller.py",
        f"{NAME}_init",
    ):
        assert needle in readme
    header = (folder / f"{NAME}.h").read_text()
    assert "blade_roller_real Re; /**< equivalent pendulum length R - r (eq. 8) (m); allowed: (0, x0) */" in header
    assert "BLADE_ROLLER_BAD_RE," in header


def test_check_detects_an_edited_export(tmp_path, capsys):
    out = export_c.export("blade", tmp_path / "e")
    assert export_c.check_export(out) == []
    assert export_cli.main(["--check", str(out)]) == 0
    assert "up to date" in capsys.readouterr().out
    with (out / "blade.c").open("a") as f:
        f.write("/* tuned by hand */\n")
    assert export_c.check_export(out) == ["blade.c was edited since the export"]
    assert export_cli.main(["--check", str(out)]) == 1
    assert "stale" in capsys.readouterr().out
    (out / "main.c").unlink()
    assert "main.c is missing" in export_c.check_export(out)
    assert "not a readable rollersim C export" in export_c.check_export(tmp_path)[0]


def test_check_detects_a_changed_model_manifest(tmp_path, monkeypatch):
    gen = tmp_path / "generated"
    shutil.copytree(generated_dir(), gen)
    monkeypatch.setenv("ROLLERSIM_GENERATED", str(gen))
    out = export_c.export("blade", tmp_path / "e")
    assert export_c.check_export(out) == []
    original = manifest.read(gen / "blade.json")

    rederived = json.loads(json.dumps(original))
    rederived["derivation"]["sha256"] = "0" * 64
    (gen / "blade.json").write_text(manifest.dumps(rederived))
    problems = export_c.check_export(out)
    assert any("re-derived since the export" in p for p in problems)
    assert any("generated/ itself is stale" in p for p in problems)
    assert export_cli.main(["--check", str(out)]) == 1

    regenerated = json.loads(json.dumps(original))
    regenerated["artefacts"]["blade.c"] = "f" * 64
    (gen / "blade.json").write_text(manifest.dumps(regenerated))
    assert any("artefact(s) blade.c changed since the export" in p for p in export_c.check_export(out))


def test_cli_export_and_errors(tmp_path, capsys):
    assert export_cli.main(["--model", "blade", "--out", str(tmp_path / "b"), "--float"]) == 0
    assert "exported blade (float)" in capsys.readouterr().out
    assert json.loads((tmp_path / "b" / "export.json").read_text())["precision"] == "float"
    assert export_cli.main(["--model", "nope", "--out", str(tmp_path / "n")]) == 2
    assert "no generated model 'nope'" in capsys.readouterr().err
    assert export_cli.main(["--model", "blade", "--variant", "smooth", "--out", str(tmp_path / "v")]) == 2
    assert "variant = 'smooth'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        export_cli.main([])


def test_export_replaces_an_export_but_nothing_else(tmp_path, monkeypatch):
    out = tmp_path / "e"
    export_c.export("blade", out)
    # A build product and a user's notes are not the export's files: they survive the re-export.
    (out / "blade_sim").write_text("build product")
    (out / "build").mkdir()
    (out / "build" / "main.o").write_text("object")
    (out / "NOTES.txt").write_text("mine")
    export_c.export("blade", out)
    assert (out / "blade_sim").read_text() == "build product"
    assert (out / "build" / "main.o").read_text() == "object"
    assert (out / "NOTES.txt").read_text() == "mine"
    assert export_c.check_export(out) == []
    other = tmp_path / "mine"
    other.mkdir()
    (other / "thesis.tex").write_text("keep")
    (other / "export.json").write_text("{}")  # not a valid export record: the folder is not an export
    with pytest.raises(OutputError, match="rollersim did not write"):
        export_c.export("blade", other)
    assert (other / "thesis.tex").read_text() == "keep"
    # A failure while writing leaves the previous export whole and no temporary folder behind.
    monkeypatch.setattr(export_c, "_package", lambda *a: {"ok.c": "", "no/such/dir.c": ""})
    with pytest.raises(ValueError, match="plain file name"):
        export_c.export("blade", out)
    assert export_c.check_export(out) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e", "mine"]
