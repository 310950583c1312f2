"""Load generated models, refusing stale ones, and compile CasADi Functions into a hash-keyed cache.

The runtime only ever loads artefacts from ``generated/`` (never SymPy). Before use, each model's
manifest is checked (`rollersim.manifest.problems`): artefact hashes, derivation sources when the
checkout holds them, and CasADi's version. Compiled shared libraries never go into git: they live in
``$ROLLERSIM_CACHE`` (default ``$XDG_CACHE_HOME/rollersim`` or ``~/.cache/rollersim``) under the sha256 of
the serialized Function and the compiler command, are installed by atomic rename, and the runtime falls
back to CasADi's virtual machine (with a warning) when no C compiler works.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shlex
import shutil
import subprocess
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from rollersim import manifest

REPO_ROOT = Path(__file__).resolve().parents[1]

#: -O3: the RK4 loop is the hot path; -ffp-contract=off keeps results bit-identical to the CasADi VM
#: (fused multiply-adds would change the last bits). Hidden visibility lets GCC inline CasADi's helpers
#: (casadi_sq, casadi_sign), which a default-visibility -fPIC library calls through the PLT: 15 % faster;
#: GCC_HASCLASSVISIBILITY makes CasADi's entry points (CASADI_SYMBOL_EXPORT) stay visible.
CFLAGS = ("-O3", "-fPIC", "-shared", "-ffp-contract=off", "-fvisibility=hidden", "-DGCC_HASCLASSVISIBILITY")


class StaleArtefactError(RuntimeError):
    """A generated artefact is missing, edited, stale or from another CasADi version."""


def generated_dir() -> Path:
    """The artefact folder: ``$ROLLERSIM_GENERATED``, ``generated/`` of the checkout, or the wheel's copy."""
    if "ROLLERSIM_GENERATED" in os.environ:
        return Path(os.environ["ROLLERSIM_GENERATED"])
    checkout = REPO_ROOT / "generated"
    return checkout if checkout.is_dir() else Path(__file__).resolve().parent / "generated"


def _derive_root() -> Path | None:
    """The repository root when the derivation sources are at hand (a checkout or editable install)."""
    return REPO_ROOT if (REPO_ROOT / "derive").is_dir() else None


@dataclass(frozen=True, eq=False)  # identity hash: one loaded model, one compiled chunk
class Model:
    """A generated model: its manifest and its CasADi Functions by name."""

    name: str
    manifest: dict
    functions: dict[str, ca.Function]

    @property
    def state_names(self) -> list[str]:
        """State vector order."""
        return [s["name"] for s in self.manifest["states"]]

    @property
    def param_names(self) -> list[str]:
        """Parameter vector order."""
        return [s["name"] for s in self.manifest["parameters"]]

    def units(self) -> dict[str, str]:
        """Unit of every state, input and parameter by name."""
        groups = ("states", "inputs", "parameters")
        return {q["name"]: q["unit"] for g in groups for q in self.manifest[g]}

    def function(self, what: str, variant: str = "") -> ca.Function:
        """The Function ``{model}_{what}`` or ``{model}_{what}_{variant}``."""
        key = f"{self.name}_{what}" + (f"_{variant}" if variant else "")
        try:
            return self.functions[key]
        except KeyError:
            raise KeyError(f"{self.name} has no function {key}; it has {', '.join(self.functions)}") from None


def verify(name: str, directory: Path | None = None) -> dict:
    """Read and check a model's manifest; raise `StaleArtefactError` saying how to regenerate."""
    directory = Path(directory) if directory is not None else generated_dir()
    path = directory / f"{name}.json"
    if not path.exists():
        raise StaleArtefactError(f"no generated model {name!r} in {directory}: run `rollersim derive`")
    try:
        data = manifest.read(path)
    except ValueError as exc:
        raise StaleArtefactError(str(exc)) from exc
    problems = manifest.problems(data, directory, _derive_root(), ca.__version__)
    if problems:
        raise StaleArtefactError(
            "; ".join(problems) + ". Regenerate with `rollersim derive` (or `python -m derive`) and commit generated/."
        )
    return data


@functools.cache
def _load(name: str, directory: str) -> Model:
    data = verify(name, Path(directory))
    des = ca.FileDeserializer(str(Path(directory) / f"{name}.casadi"))
    fns = des.unpack()
    return Model(name, data, {f.name(): f for f in fns})


def load_model(name: str, directory: Path | None = None) -> Model:
    """Load and verify a generated model (cached per process)."""
    return _load(name, str(Path(directory) if directory is not None else generated_dir()))


def cache_dir() -> Path:
    """Folder of compiled libraries."""
    if "ROLLERSIM_CACHE" in os.environ:
        return Path(os.environ["ROLLERSIM_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "rollersim"


def _compiler() -> list[str] | None:
    cc = shlex.split(os.environ.get("CC", "cc"))
    return cc if shutil.which(cc[0]) else None


def compile_library(fn: ca.Function) -> Path | None:
    """Compile `fn` into a shared library in the cache (once per content hash); None if impossible.

    A missing or failing compiler gives a warning and None, so that callers fall back to the VM.
    """
    cc = _compiler()
    if cc is None:
        warnings.warn("no C compiler (set CC): running in CasADi's VM, ~10x slower", stacklevel=2)
        return None
    key = hashlib.sha256("\0".join([fn.serialize(), *cc, *CFLAGS, ca.__version__]).encode()).hexdigest()
    target = cache_dir() / key[:2] / f"{fn.name()}-{key[:16]}.so"
    if target.exists():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        src = Path(tmp) / f"{fn.name()}.c"
        cg = ca.CodeGenerator(src.name)
        cg.add(fn)
        cg.generate(tmp + os.sep)
        lib = Path(tmp) / "lib.so"
        proc = subprocess.run(
            [*cc, *CFLAGS, str(src), "-o", str(lib), "-lm"], capture_output=True, text=True, check=False
        )
        if proc.returncode != 0:
            warnings.warn(f"compiling {fn.name()} failed, running in CasADi's VM:\n{proc.stderr[-2000:]}", stacklevel=2)
            return None
        os.replace(lib, target)  # atomic: a concurrent reader sees no library or the whole one
    return target


class CFunction:
    """A compiled CasADi Function called through ctypes on numpy buffers.

    Calling through CasADi's Python layer converts every argument to a DM and back (~1 ms for a
    2048-step chunk); here the generated entry point ``int f(arg, res, iw, w, mem)`` reads and writes
    the caller's arrays in place. Arguments are pointers to float64 data in CasADi's column-major layout.
    """

    def __init__(self, path: Path, name: str):
        self._lib = ctypes.CDLL(str(path))
        self._f = getattr(self._lib, name)
        self._f.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
        self._f.restype = ctypes.c_int
        work = getattr(self._lib, f"{name}_work")
        sizes = [ctypes.c_longlong() for _ in range(4)]
        if work(*(ctypes.byref(v) for v in sizes)) != 0:
            raise RuntimeError(f"{name}_work failed")
        n_arg, n_res, n_iw, n_w = (int(v.value) for v in sizes)
        self.name = name
        self._arg = (ctypes.c_void_p * n_arg)()
        self._res = (ctypes.c_void_p * n_res)()
        self._iw = np.zeros(max(n_iw, 1), dtype=np.int64)
        self._w = np.zeros(max(n_w, 1))

    def __call__(self, args: list[np.ndarray | int], results: list[np.ndarray | int]) -> None:
        """Evaluate; each entry is a float64 array (its data pointer is used) or a raw address."""
        for i, a in enumerate(args):
            self._arg[i] = a if isinstance(a, int) else a.ctypes.data
        for i, r in enumerate(results):
            self._res[i] = r if isinstance(r, int) else r.ctypes.data
        if self._f(self._arg, self._res, self._iw.ctypes.data, self._w.ctypes.data, 0) != 0:
            raise RuntimeError(f"{self.name} returned an error")
