"""Load generated models, refusing stale ones, and compile CasADi Functions into a hash-keyed cache.

The runtime only ever loads artefacts from ``generated/`` (never SymPy). Before use, each model's
manifest is checked (`rollersim.core.manifest.problems`): artefact hashes, derivation sources when the
checkout holds them, and CasADi's version. Compiled shared libraries never go into git: they live in
``$ROLLERSIM_CACHE`` (default ``$XDG_CACHE_HOME/rollersim`` or ``~/.cache/rollersim``) under the sha256 of
the serialized Function and the compiler command, are installed by atomic rename, and the runtime falls
back to CasADi's virtual machine (with a warning) when no C compiler works.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import hashlib
import json
import math
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from rollersim.core import interrupt, manifest
from rollersim.core.validation import InputError, UserError

REPO_ROOT = Path(__file__).resolve().parents[2]

def cpu_flags() -> set[str]:
    """x86 feature flags of this CPU (Linux's /proc/cpuinfo), empty elsewhere."""
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="ascii", errors="replace")
    except OSError:
        return set()
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def _native_isa() -> tuple[str, ...]:
    """-mavx2 -mfma where this x86-64 CPU has both, else nothing (see `CFLAGS`)."""
    x86 = platform.machine() in ("x86_64", "AMD64")
    return ("-mavx2", "-mfma") if x86 and {"avx2", "fma"} <= cpu_flags() else ()


#: -O3: the RK4 loop is the hot path; -ffp-contract=off keeps results bit-identical to the CasADi VM
#: (fused multiply-adds would change the last bits). Hidden visibility lets GCC inline CasADi's helpers
#: (casadi_sq, casadi_sign), which a default-visibility -fPIC library calls through the PLT: 15 % faster;
#: GCC_HASCLASSVISIBILITY makes CasADi's entry points (CASADI_SYMBOL_EXPORT) stay visible. AVX2 where the CPU
#: has it: GCC packs the straight-line model code into vector instructions, turbine16's loop 15 % faster (58.6
#: against 49.6 us a step, the same state bits after 6144 steps, measured); -ffp-contract=off keeps FMA out.
#: The flags enter the cache key, so a cache shared between machines never hands AVX2 code to a CPU without it.
CFLAGS = (
    "-O3", "-fPIC", "-shared", "-ffp-contract=off", "-fvisibility=hidden", "-DGCC_HASCLASSVISIBILITY", *_native_isa()
)  # fmt: skip
#: For Functions evaluated once per stored sample, not per RK4 stage (a turbine run's outputs): -O1 compiles
#: turbine13's outputs in 6.2 s of CPU instead of 11.2 s at -O3 and ran them as fast (0.45-0.65 s a 1024-sample
#: chunk either way, measured); IEEE semantics hold at every level without -ffast-math, so the values are the same.
CFLAGS_ONCE_PER_SAMPLE = ("-O1", *CFLAGS[1:])
#: gcc's CPU at -O1 against -O3 on this project's generated C (turbine13's outputs and loop: 6.2/11.2, 5.6/8.6).
_O1_COST = 0.6
#: A compile taking longer is stopped and the run goes on in CasADi's VM (s; ``$ROLLERSIM_CC_TIMEOUT`` overrides
#: it). The biggest compile here, turbine16's chunk, takes ~20 s on an idle core and took 69 s and 79 s cold
#: on this project's shared 2-core VM at load 5; 600 s is 7.5 times the loaded figure and 30 times the idle
#: one, so that only a compiler that hangs reaches it, on a slow machine too.
CC_TIMEOUT_S = 600.0
#: C source bytes per second that a compile of this project's generated code gets through with `CFLAGS` on one
#: core, before this machine has measured its own (`compile_estimate`): turbine13's loop and outputs (about
#: 1.9 MB of C together) took about 85 s of CPU (gcc, -O3; `rollersim bench first-run`), 22 kB/s. On a loaded
#: machine the wall time is longer; the rate measured here by the first long compile (wall time) replaces it.
COMPILE_RATE_DEFAULT = 20_000.0
#: The file in the cache that keeps this machine's measured compile rate (bytes/s).
_RATE_FILE = "compile-rate.json"
#: Compiles shorter than this (s) are dominated by the compiler's start and do not update the rate.
_RATE_MIN_S = 1.0


class StaleArtefactError(UserError, RuntimeError):
    """A generated artefact is missing, edited, stale or from another CasADi version."""


def generated_dir() -> Path:
    """The artefact folder: ``$ROLLERSIM_GENERATED``, ``generated/`` of the checkout, or the wheel's copy."""
    if "ROLLERSIM_GENERATED" in os.environ:
        return Path(os.environ["ROLLERSIM_GENERATED"])
    checkout = REPO_ROOT / "generated"
    return checkout if checkout.is_dir() else Path(__file__).resolve().parents[1] / "generated"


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


def _check_signatures(name: str, data: dict, fns: dict[str, ca.Function]) -> None:
    """The Functions must be those the manifest describes, with its state and parameter counts."""
    sizes = {"x": len(data["states"]), "p": len(data["parameters"])}
    for fname, sig in data["functions"].items():
        fn = fns.get(fname)
        if fn is None:
            raise StaleArtefactError(f"{name}.casadi lacks {fname}, which its manifest lists; run `rollersim derive`")
        names_in = [fn.name_in(i) for i in range(fn.n_in())]
        names_out = [fn.name_out(i) for i in range(fn.n_out())]
        wrong = names_in != sig["inputs"] or names_out != sig["outputs"]
        wrong = wrong or any(fn.size1_in(k) != n for k, n in sizes.items() if k in names_in)
        if wrong:
            raise StaleArtefactError(
                f"{name}: {fname} in {name}.casadi does not match its manifest's signature; run `rollersim derive`"
            )


@functools.cache
def _load(name: str, directory: str) -> Model:
    data = verify(name, Path(directory))
    des = ca.FileDeserializer(str(Path(directory) / f"{name}.casadi"))
    fns = {f.name(): f for f in des.unpack()}
    _check_signatures(name, data, fns)
    return Model(name, data, fns)


def load_model(name: str, directory: Path | None = None) -> Model:
    """Load and verify a generated model (cached per process)."""
    return _load(name, str(Path(directory) if directory is not None else generated_dir()))


def cache_dir() -> Path:
    """Folder of compiled libraries."""
    if "ROLLERSIM_CACHE" in os.environ:
        return Path(os.environ["ROLLERSIM_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "rollersim"


class _Fallback:
    """Warn once per process that compiled code is unavailable, with the first reason seen."""

    warned = False

    @classmethod
    def warn(cls, reason: str) -> None:
        if not cls.warned:
            cls.warned = True
            warnings.warn(f"{reason}: running in CasADi's VM (about 10x slower)", RuntimeWarning, stacklevel=3)


def _compiler() -> tuple[list[str] | None, str]:
    """The C compiler command from ``$CC`` (default ``cc``), or None and why it is unusable."""
    raw = os.environ.get("CC", "cc")
    try:
        cc = shlex.split(raw)
    except ValueError as exc:
        return None, f"CC = {raw!r} cannot be parsed ({exc})"
    if not cc:
        return None, "CC is set but empty"
    if shutil.which(cc[0]) is None:
        return None, f"no C compiler: CC = {raw!r} is not found"
    return cc, ""


def cc_timeout() -> float:
    """The compile timeout (s): ``$ROLLERSIM_CC_TIMEOUT`` or `CC_TIMEOUT_S`; `InputError` for a bad value."""
    raw = os.environ.get("ROLLERSIM_CC_TIMEOUT")
    if raw is None:
        return CC_TIMEOUT_S
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise InputError(
            f"ROLLERSIM_CC_TIMEOUT = {raw!r} is not a time: give the seconds a compile may take, a number > 0 "
            f"(default {CC_TIMEOUT_S:g})"
        )
    return value


#: Compiler commands that ran out of time in this process: not started again (each would wait as long).
_HUNG: set[tuple[str, ...]] = set()


def _sidecar(lib: Path) -> Path:
    return lib.with_name(lib.name + ".sha256")


def _verified(lib: Path) -> bool:
    """A cached library is used only when its bytes match the digest recorded when it was built."""
    try:
        return _sidecar(lib).read_text(encoding="ascii").strip() == manifest.file_sha256(lib)
    except OSError:
        return False


def compile_library(
    fn: ca.Function, what: str | None = None, *, links: tuple[Path, ...] = (), flags: tuple[str, ...] = CFLAGS
) -> Path | None:
    """Compile `fn` (CasADi's C of it) into a shared library in the cache; None if impossible (`compile_source`).

    `what` names it in the one-line compile notice. `links` are cached libraries that `fn` calls as
    `casadi.external` Functions: the library is linked against them (found again at load time by their folder,
    the run path). Their paths carry their content hash, so they are part of this library's key. `flags`:
    `CFLAGS`, or `CFLAGS_ONCE_PER_SAMPLE` for a Function off the hot path.
    """
    cg = ca.CodeGenerator(f"{fn.name()}.c")
    cg.add(fn)
    linked = tuple(f for lib in links for f in (f"-L{lib.parent}", f"-l:{lib.name}", f"-Wl,-rpath,{lib.parent}"))
    return compile_source(fn.name(), cg.dump(), flags, (*linked, "-lm"), what=what)


def compile_source(
    name: str, text: str, flags: tuple[str, ...], libs: tuple[str, ...] = ("-lm",), *, what: str | None = None
) -> Path | None:
    """Compile C `text` into a shared library in the cache (once per content hash); None if impossible.

    A build (not a cached library) first prints one line on stderr, ``rollersim: compiling the WHAT once
    (about N s)``, `what` naming it for the user (default `name`) and N the `compile_estimate` of its size.

    The library is keyed by the sha256 of the source, the compiler command, the flags and CasADi's version.
    A cached library is verified against the sha256 recorded beside it when it was built, and rebuilt when
    it does not match (truncated, overwritten): loading a damaged library can crash the process. No usable
    compiler, a failing build, a compiler that runs out of time (`cc_timeout`) or an unwritable cache give
    one warning per process and None, so that callers fall back to the VM.
    """
    timeout = cc_timeout()
    cc, why = _compiler()
    if cc is None:
        _Fallback.warn(why)
        return None
    key = hashlib.sha256("\0".join([text, *cc, *flags, *libs, ca.__version__]).encode()).hexdigest()
    target = cache_dir() / key[:2] / f"{name}-{key[:16]}.so"
    if target.exists() and _verified(target):
        return target
    if tuple(cc) in _HUNG:
        return None  # warned when it ran out of time
    try:
        return _build(name, text, cc, (*flags, *libs), target, timeout, what or name)
    except OSError as exc:
        _Fallback.warn(f"the compile cache {cache_dir()} is not usable ({exc.strerror or exc})")
        return None


def compile_rate() -> float:
    """The compile rate of this machine (C source bytes/s), measured by its last long compiles, else the default."""
    try:
        rate = float(json.loads((cache_dir() / _RATE_FILE).read_text(encoding="utf-8"))["bytes_per_s"])
    except (OSError, ValueError, KeyError, TypeError):
        return COMPILE_RATE_DEFAULT
    return rate if math.isfinite(rate) and rate > 0 else COMPILE_RATE_DEFAULT


def compile_estimate(n_bytes: int, flags: tuple[str, ...] = CFLAGS) -> float:
    """The expected wall time (s) of compiling `n_bytes` of C source with `flags`: size over `compile_rate`."""
    return n_bytes / compile_rate() * (_O1_COST if "-O1" in flags else 1.0)


def _record_rate(n_bytes: int, seconds: float, flags: tuple[str, ...]) -> None:
    """Keep the -O3 rate of a compile of `n_bytes` that took `seconds`, averaged with the one before (halves)."""
    if seconds < _RATE_MIN_S:
        return
    seconds /= _O1_COST if "-O1" in flags else 1.0
    from rollersim.core.outputs import atomic_write_text  # noqa: PLC0415  (outputs needs no compile)

    measured = n_bytes / seconds
    previous = compile_rate()
    rate = measured if previous == COMPILE_RATE_DEFAULT else 0.5 * (previous + measured)
    with contextlib.suppress(OSError):  # unwritable: only the next estimate is the worse for it
        atomic_write_text(cache_dir() / _RATE_FILE, json.dumps({"bytes_per_s": rate}) + "\n")


def _build(
    name: str, text: str, cc: list[str], flags: tuple[str, ...], target: Path, timeout: float, what: str
) -> Path | None:
    target.parent.mkdir(parents=True, exist_ok=True)
    # The first run of a model waits for its compile: say so, once, with the time it will take here.
    n_bytes = len(text.encode())
    print(
        f"rollersim: compiling the {what} once (about {max(1, round(compile_estimate(n_bytes, flags)))} s)",
        file=sys.stderr,
        flush=True,
    )
    start = time.monotonic()
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        src = Path(tmp) / f"{name}.c"
        src.write_text(text, encoding="utf-8")
        lib = Path(tmp) / "lib.so"
        # The compiler's output goes to a file: a pipe that nobody reads while the run waits could fill up.
        with open(Path(tmp) / "cc.log", "w+b") as log:
            try:
                rc = interrupt.run_process(
                    [*cc, str(src), "-o", str(lib), *flags], timeout=timeout, stdout=log, stderr=subprocess.STDOUT
                )
            except OSError as exc:
                _Fallback.warn(f"the C compiler {cc[0]} cannot run ({exc.strerror or exc})")
                return None
            except subprocess.TimeoutExpired:
                _HUNG.add(tuple(cc))
                _Fallback.warn(
                    f"the C compiler {cc[0]} did not finish within {timeout:g} s and was stopped "
                    "(ROLLERSIM_CC_TIMEOUT sets the limit)"
                )
                return None
            log.seek(0)
            output = log.read().decode(errors="replace")
        if rc != 0 or not lib.is_file():
            _Fallback.warn(f"compiling {name} with {cc[0]} failed:\n{output[-2000:]}")
            return None
        _record_rate(n_bytes, time.monotonic() - start, flags)
        side = Path(tmp) / "lib.so.sha256"
        side.write_text(manifest.file_sha256(lib) + "\n", encoding="ascii")
        # Digest first, library second: a reader that finds the library finds its digest too. Both are
        # atomic renames, so a concurrent reader sees no library or the whole one.
        os.replace(side, _sidecar(target))
        os.replace(lib, target)
    return target


def warn_fallback(reason: str) -> None:
    """Warn (once per process) that compiled code is unavailable and CasADi's VM runs instead."""
    _Fallback.warn(reason)


def load_library(path: Path, name: str) -> CFunction | None:
    """A verified library's entry point, or None (with the one warning) when the loader rejects it."""
    try:
        return CFunction(path, name)
    except (OSError, AttributeError) as exc:
        _Fallback.warn(f"the compiled library {path} cannot be loaded ({exc})")
        return None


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
        self._sizes = tuple(int(v.value) for v in sizes)
        self.name = name
        # ctypes releases the GIL during the call, so two threads on one instance run the C code at once:
        # each thread gets its own pointer tables and work vectors, or they overwrite each other's.
        self._local = threading.local()

    def _buffers(self) -> tuple:
        """The calling thread's (arg, res, iw, w): pointer tables and CasADi's integer and real work vectors."""
        buffers = getattr(self._local, "buffers", None)
        if buffers is None:
            n_arg, n_res, n_iw, n_w = self._sizes
            buffers = (
                (ctypes.c_void_p * n_arg)(),
                (ctypes.c_void_p * n_res)(),
                np.zeros(max(n_iw, 1), dtype=np.int64),
                np.zeros(max(n_w, 1)),
            )
            self._local.buffers = buffers
        return buffers

    def __call__(self, args: list[np.ndarray | int], results: list[np.ndarray | int]) -> None:
        """Evaluate; each entry is a float64 array (its data pointer is used) or a raw address. Thread-safe."""
        arg, res, iw, w = self._buffers()
        for i, a in enumerate(args):
            arg[i] = a if isinstance(a, int) else a.ctypes.data
        for i, r in enumerate(results):
            res[i] = r if isinstance(r, int) else r.ctypes.data
        if self._f(arg, res, iw.ctypes.data, w.ctypes.data, 0) != 0:
            raise RuntimeError(f"{self.name} returned an error")
