"""Artefact integrity end to end: tampered manifests, damaged cached libraries, unusable compilers and caches."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import threading
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import rollersim
import rollersim.kernel.run as integrate
from rollersim.core import artefacts, manifest
from rollersim.core.artefacts import StaleArtefactError

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def generated_copy(tmp_path):
    dst = tmp_path / "generated"
    shutil.copytree(artefacts.generated_dir(), dst)
    return dst


def _swap_parameter_names(path: Path, a: str, b: str) -> None:
    """Exchange two parameter names in a manifest as a text editor would (the seal is left as it was)."""
    data = json.loads(path.read_text())
    for q in data["parameters"]:
        q["name"] = {a: b, b: a}.get(q["name"], q["name"])
    path.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")


def test_swapped_parameter_names_are_refused_by_the_runtime_and_by_derive_check(generated_copy):
    _swap_parameter_names(generated_copy / "blade_roller.json", "a", "mu")
    with pytest.raises(StaleArtefactError, match="edited after generation"):
        artefacts.verify("blade_roller", generated_copy)
    proc = subprocess.run(
        [sys.executable, "-m", "derive", "--check", "--out", str(generated_copy)],
        capture_output=True,
        text=True,
        check=False,
        cwd=REPO,
    )
    assert proc.returncode == 1
    assert "blade_roller.json: the manifest was edited after generation" in proc.stdout


@pytest.mark.parametrize(
    "edit",
    [
        lambda d: d["states"].reverse(),
        lambda d: d["parameters"][0].update(unit="g"),
        lambda d: d["derivation"]["options"].update(eps_default=1.0),
    ],
    ids=["state-order", "unit", "option"],
)
def test_every_trusted_field_is_sealed(generated_copy, edit):
    path = generated_copy / "blade_roller.json"
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    with pytest.raises(StaleArtefactError, match="edited after generation"):
        artefacts.verify("blade_roller", generated_copy)


def test_resealed_but_inconsistent_manifest_is_caught_by_the_signature_check(generated_copy):
    # A deliberate re-seal defeats the seal; the Functions themselves still disagree with the manifest.
    path = generated_copy / "blade_roller.json"
    data = json.loads(path.read_text())
    data["parameters"].pop()
    data.pop(manifest.SEAL)
    path.write_text(manifest.dumps(data))
    artefacts._load.cache_clear()
    with pytest.raises(StaleArtefactError, match="does not match its manifest's signature"):
        artefacts.load_model("blade_roller", generated_copy)


# --- the compile cache -------------------------------------------------------------------------------


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ROLLERSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(artefacts._Fallback, "warned", False)
    return tmp_path / "cache"


def _square() -> ca.Function:
    x = ca.SX.sym("x")
    return ca.Function("rollersim_test_square", [x], [x * x])


def test_truncated_library_is_rebuilt_not_loaded(cache):
    lib = artefacts.compile_library(_square())
    good = lib.read_bytes()
    lib.write_bytes(good[: len(good) // 3])  # a crash or a full disk mid-copy
    again = artefacts.compile_library(_square())
    assert again == lib
    assert lib.read_bytes() == good  # rebuilt (deterministically) before anything loaded it
    # Loading it works, in a fresh process (a damaged library would crash one, not fail politely).
    code = (
        "import sys, numpy as np; from pathlib import Path; from rollersim.core.artefacts import CFunction; "
        "f = CFunction(Path(sys.argv[1]), 'rollersim_test_square'); x = np.array([3.0]); y = np.zeros(1); "
        "f([x], [y]); print(y[0])"
    )
    out = subprocess.run([sys.executable, "-c", code, str(lib)], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "9.0"


def test_linked_library_calls_its_dependency_and_is_keyed_by_it(cache):
    # The turbine loop calls the structure's own library as a casadi.external (rollersim.turbine.run): the
    # dependent library links against it, loads it by its run path, and changes key when it changes.
    inner = artefacts.compile_library(_square())
    x = ca.MX.sym("x")
    outer = ca.Function("rollersim_test_outer", [x], [ca.external("rollersim_test_square", str(inner))(x) + 1])
    lib = artefacts.compile_library(outer, links=(inner,))
    assert lib is not None
    assert lib != artefacts.compile_library(outer)  # the link flags are part of the key
    y = np.zeros(1)
    artefacts.CFunction(lib, "rollersim_test_outer")([np.array([3.0])], [y])
    assert y[0] == 10.0  # 3² + 1, exactly


def test_library_without_its_digest_is_rebuilt(cache):
    lib = artefacts.compile_library(_square())
    artefacts._sidecar(lib).unlink()
    mtime = lib.stat().st_mtime_ns
    assert artefacts.compile_library(_square()) == lib
    assert lib.stat().st_mtime_ns != mtime
    assert artefacts._verified(lib)


@pytest.mark.parametrize(
    ("cc", "why"),
    [("", "CC is set but empty"), ("/no/such/cc", "is not found"), ("false", "failed"), ("'unbalanced", "parsed")],
)
def test_unusable_compiler_falls_back_to_the_vm_with_one_warning(cache, monkeypatch, cc, why):
    monkeypatch.setenv("CC", cc)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert artefacts.compile_library(_square()) is None
        assert artefacts.compile_library(_square()) is None
    assert len(caught) == 1, [str(w.message) for w in caught]
    assert why in str(caught[0].message)
    assert "CasADi's VM" in str(caught[0].message)


def test_unwritable_cache_falls_back_to_the_vm_with_one_warning(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv("ROLLERSIM_CACHE", str(blocker / "cache"))  # below a file: cannot be created
    monkeypatch.setattr(artefacts._Fallback, "warned", False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert artefacts.compile_library(_square()) is None
        assert artefacts.compile_library(_square()) is None
    assert len(caught) == 1
    assert "compile cache" in str(caught[0].message)


def test_simulation_falls_back_to_the_vm_and_agrees(cache, monkeypatch):
    blade = rollersim.paper()
    damper = rollersim.RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031)
    load = rollersim.synthetic_load(20, 0.01, omega0=blade.omega0, Omega=blade.Omega, seed=1)
    compiled = rollersim.simulate(blade, damper, load)
    monkeypatch.setenv("CC", "")
    integrate._chunk_function.cache_clear()
    with pytest.warns(RuntimeWarning, match="CC is set but empty"):
        vm = rollersim.simulate(blade, damper, load)
    integrate._chunk_function.cache_clear()
    assert (compiled.backend, vm.backend) == ("compiled", "vm")
    # The compiled kernel takes sin/cos from glibc's vector library (so that a batched lane equals a single
    # run bit for bit), the VM from libm: they differ by a few ulp per step, 2.5e-13 of q over this record.
    np.testing.assert_allclose(vm.q, compiled.q, rtol=0, atol=1e-12 * np.max(np.abs(compiled.q)))


def test_one_compiled_function_called_from_two_threads_gives_each_its_own_result():
    # ctypes releases the GIL, so two threads run the C entry point at once; shared work vectors made
    # 2969 of 3000 results wrong (and rollersim.turbine in two threads segfault) before they became per thread.
    x = ca.MX.sym("x", 200)
    y = x
    for _ in range(30):  # a deep expression: a work vector of hundreds of entries, live across the call
        y = ca.sin(y) * 1.01 + ca.cos(y[::-1])
    fn = ca.Function("thread_probe", [x], [y])
    library = artefacts.compile_library(fn)
    assert library is not None, "a C compiler is needed"
    compiled = artefacts.CFunction(library, fn.name())
    inputs = [np.random.default_rng(seed).normal(size=200) for seed in range(2)]
    want = [np.asarray(fn(a)).ravel() for a in inputs]
    wrong = [0, 0]

    def call(i: int) -> None:
        out = np.zeros(200)
        for _ in range(1000):
            compiled([inputs[i]], [out])
            wrong[i] += not np.array_equal(out, want[i])

    threads = [threading.Thread(target=call, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert wrong == [0, 0]
