"""Staleness checks: `python -m derive --check` (derive.__main__) and the runtime's refusal to load stale
artefacts (rollersim.core.artefacts)."""

import importlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import casadi as ca
import pytest

from derive import __main__ as derive_main
from rollersim.core import artefacts, manifest

ROOT = Path(__file__).resolve().parents[2]
GENERATED = ROOT / "generated"


def env_with(path):
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(path), os.environ.get("PYTHONPATH", "")])}


@pytest.fixture
def tmp_repo(tmp_path):
    """A minimal repository layout: derive/, generated/ and rollersim/manifest.py (all --check needs)."""
    root = tmp_path / "repo"
    shutil.copytree(ROOT / "derive", root / "derive", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(GENERATED, root / "generated")
    (root / "rollersim").mkdir()
    (root / "rollersim" / "__init__.py").write_text("")
    shutil.copy2(ROOT / "rollersim" / "manifest.py", root / "rollersim" / "manifest.py")
    return root


def run_check(root):
    """`python -m derive --check` with `root` first on the path, so ROOT and the sources are the copy's."""
    return subprocess.run(
        [sys.executable, "-m", "derive", "--check"],
        cwd=root,
        env=env_with(root),
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )


def test_committed_artefacts_are_current():
    assert derive_main.check(GENERATED) == []


def test_cli_check_exits_zero():
    proc = subprocess.run(
        [sys.executable, "-m", "derive", "--check"],
        cwd=ROOT,
        env=env_with(ROOT),
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "are current" in proc.stdout


def test_main_check_returns_zero(capsys):
    assert derive_main.main(["--check", "--out", str(GENERATED)]) == 0
    assert "are current" in capsys.readouterr().out


def test_rollersim_derive_check_returns_zero(capsys):
    from rollersim.cli import app as cli  # noqa: PLC0415

    assert cli.main(["derive", "--check"]) == 0
    assert "are current" in capsys.readouterr().out


def test_copy_is_current(tmp_repo):
    assert derive_main.check(tmp_repo / "generated", root=tmp_repo) == []


def test_copy_cli_is_current(tmp_repo):
    proc = run_check(tmp_repo)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert str(tmp_repo / "generated") in proc.stdout  # the copy's own derive/ and generated/ were used


MODEL_SOURCES = {
    "derive/blade_roller.py": ("blade_roller", "blade", "blade_tmd"),
    "derive/turbine.py": ("turbine13", "turbine16", "turbine16_tmd"),
}


@pytest.mark.parametrize(
    "source", ["derive/blade_roller.py", "derive/turbine.py", "derive/lagrange.py", "derive/emit.py", "derive/spec.py"]
)
def test_edited_source_is_stale(tmp_repo, source):
    path = tmp_repo / source
    path.write_text(path.read_text() + "\n# an edit\n")
    issues = derive_main.check(tmp_repo / "generated", root=tmp_repo)
    # Every model is derived through the engine; a model module makes only its own models stale.
    stale = MODEL_SOURCES.get(source, derive_main.MODEL_NAMES)
    assert issues == [f"{name}: stale, {source} changed since generation" for name in stale]


def test_edited_source_makes_cli_exit_one(tmp_repo):
    path = tmp_repo / "derive" / "blade_roller.py"
    path.write_text(path.read_text().replace("EPS_DEFAULT = 1e-3", "EPS_DEFAULT = 2e-3"))
    proc = run_check(tmp_repo)
    assert proc.returncode == 1
    assert "blade_roller: stale, derive/blade_roller.py changed since generation" in proc.stdout
    assert "run `rollersim derive`" in proc.stderr


def test_missing_source_is_reported(tmp_repo):
    (tmp_repo / "derive" / "spec.py").unlink()
    issues = derive_main.check(tmp_repo / "generated", root=tmp_repo)
    assert "blade_roller: derivation source(s) derive/spec.py not found" in issues


def flip_byte(path, offset):
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x01
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("artefact", ["blade_roller.c", "blade_roller.h", "blade_roller.casadi", "blade.casadi"])
def test_edited_artefact_byte_is_reported(tmp_repo, artefact, capsys):
    gen = tmp_repo / "generated"
    path = gen / artefact
    flip_byte(path, path.stat().st_size // 2)
    model = artefact.split(".")[0]
    assert derive_main.check(gen, root=tmp_repo) == [
        f"{model}: {artefact} does not match its manifest (edited or half-written)"
    ]
    assert derive_main.main(["--check", "--out", str(gen)]) == 1
    captured = capsys.readouterr()
    assert artefact in captured.out
    assert "run `rollersim derive`" in captured.err


def test_deleted_artefact_is_reported(tmp_repo):
    gen = tmp_repo / "generated"
    (gen / "blade.c").unlink()
    assert derive_main.check(gen, root=tmp_repo) == ["blade: blade.c is missing"]


def test_deleted_manifest_is_reported(tmp_repo, capsys):
    gen = tmp_repo / "generated"
    (gen / "blade.json").unlink()
    assert derive_main.check(gen, root=tmp_repo) == ["blade: blade.json is missing"]
    assert derive_main.main(["--check", "--out", str(gen)]) == 1
    assert "blade.json is missing" in capsys.readouterr().out


def test_malformed_manifest_is_reported(tmp_repo):
    gen = tmp_repo / "generated"
    (gen / "blade_roller.json").write_text("{not json")
    (issue,) = derive_main.check(gen, root=tmp_repo)
    assert "blade_roller.json: not a readable manifest" in issue


def rewrite_manifest(path, **changes):
    data = manifest.read(path)
    for key, value in changes.items():
        section, field = key.split("__")
        data[section][field] = value
    path.write_text(manifest.dumps(data))


def other_minor(version):
    major, minor_, *_ = version.split(".")
    return f"{major}.{int(minor_) + 1}.0"


def test_other_casadi_minor_is_reported(tmp_repo):
    gen = tmp_repo / "generated"
    made_with = other_minor(ca.__version__)
    rewrite_manifest(gen / "blade_roller.json", versions__casadi=made_with)
    assert derive_main.check(gen, root=tmp_repo) == [
        f"blade_roller: generated with CasADi {made_with}, this is CasADi {ca.__version__} "
        "(.casadi files are tied to CasADi's version)"
    ]


def test_other_casadi_patch_is_accepted(tmp_repo):
    gen = tmp_repo / "generated"
    rewrite_manifest(gen / "blade.json", versions__casadi=manifest.minor(ca.__version__) + ".999")
    assert derive_main.check(gen, root=tmp_repo) == []


def test_changed_options_are_stale(tmp_repo):
    gen = tmp_repo / "generated"
    rewrite_manifest(gen / "blade_roller.json", derivation__options={"eps_default": 0.5})
    assert derive_main.check(gen, root=tmp_repo) == ["blade_roller: stale, derivation options changed since generation"]


def test_model_names_match_model_modules():
    names = [spec.name for mod in derive_main.MODEL_MODULES for spec in importlib.import_module(mod).models()]
    assert len(names) == len(set(names))
    assert tuple(names) == derive_main.MODEL_NAMES
    for name in names:
        assert (GENERATED / f"{name}.json").exists()
    # and nothing generated that no model claims
    assert {p.stem for p in GENERATED.glob("*.json") if not p.name.startswith(".")} == set(names)


# ---------------------------------------------------------------- runtime refusal


@pytest.fixture
def fresh_load_cache():
    artefacts._load.cache_clear()
    yield
    artefacts._load.cache_clear()


def test_verify_accepts_a_faithful_copy(tmp_repo):
    data = artefacts.verify("blade_roller", tmp_repo / "generated")
    assert data["model"] == "blade_roller"


def test_runtime_refuses_tampered_artefact(tmp_repo, monkeypatch, fresh_load_cache):
    gen = tmp_repo / "generated"
    flip_byte(gen / "blade_roller.casadi", 100)
    monkeypatch.setenv("ROLLERSIM_GENERATED", str(gen))
    assert artefacts.generated_dir() == gen
    with pytest.raises(artefacts.StaleArtefactError, match="rollersim derive") as exc:
        artefacts.verify("blade_roller", gen)
    assert "blade_roller.casadi does not match its manifest" in str(exc.value)
    assert "rollersim derive" in str(exc.value)
    with pytest.raises(artefacts.StaleArtefactError, match="rollersim derive"):
        artefacts.verify("blade_roller")  # the env variable's folder
    with pytest.raises(artefacts.StaleArtefactError, match="rollersim derive"):
        artefacts.load_model("blade_roller")
    artefacts.load_model("blade")  # untouched model of the same folder still loads


def test_runtime_refuses_other_casadi_minor(tmp_repo, monkeypatch, fresh_load_cache):
    gen = tmp_repo / "generated"
    rewrite_manifest(gen / "blade.json", versions__casadi=other_minor(ca.__version__))
    monkeypatch.setenv("ROLLERSIM_GENERATED", str(gen))
    with pytest.raises(artefacts.StaleArtefactError, match=r"generated with CasADi .*rollersim derive"):
        artefacts.load_model("blade")


def test_runtime_refuses_missing_or_malformed(tmp_repo, fresh_load_cache):
    gen = tmp_repo / "generated"
    (gen / "blade.json").unlink()
    with pytest.raises(artefacts.StaleArtefactError, match=r"no generated model 'blade'.*run `rollersim derive`"):
        artefacts.verify("blade", gen)
    (gen / "blade_roller.json").write_text(json.dumps({"schema": 0}))
    with pytest.raises(artefacts.StaleArtefactError, match=r"schema 0.*run `rollersim derive`"):
        artefacts.load_model("blade_roller", gen)
