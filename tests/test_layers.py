"""The runtime's rooms import one way: no import circle, no import from a lower room into a higher one.

`LAYERS` is the one place where the order is written (README's layout section follows it). A module may import
modules of its own room and of the rooms before it. The top level (`rollersim/__init__.py`, `__main__.py`, the
deprecated forwarders of `rollersim._moved`) is the public face above every room, and no room imports it. The
imports are read with `ast`, function-level (lazy) imports included, so a deferred import cannot hide a climb.
"""

import ast
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: The rooms of `rollersim`, lowest first: the data flow from infrastructure to the commands.
LAYERS = (
    "core",  # validation, manifests, verified artefacts and the compile cache, the one writer, progress
    "kernel",  # fixed-step RK4: the SX step, the compiled batched kernel, the C emitter and templates
    "loads",  # the load record, its file format and readers, the synthetic generator
    "blade",  # the 2-DOF blade-roller model: parameters, structure data, modes, simulate, analysis, plots
    "wind",  # turbulent wind fields, rotational sampling, TurbSim files
    "turbine",  # the coupled turbine: structure, decks, BEM, control, the coupled run, its loads
    "optimize",  # sweeps, the resumable store, IPOPT
    "export",  # the standalone C package
    "studies",  # the paper's studies and report
    "bench",  # benchmarks
    "cli",  # the command line, one module per command
)
#: Modules that may import the derivation (`derive/`, the only place that imports SymPy), and why.
DERIVE_USERS = {
    "rollersim.cli.derive": "the `rollersim derive` command runs the derivation",
    "rollersim.bench.sim2dof": "the benchmark's baseline is solve_ivp on the lambdified SymPy equations",
}


def _modules(package_dir: Path) -> dict[str, Path]:
    """Module name → file, for every .py file of the package at `package_dir`."""
    out = {}
    for path in sorted(package_dir.rglob("*.py")):
        parts = list(path.relative_to(package_dir.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The modules (of `modules`, or any top-level name outside them) that the module `name` imports."""
    is_package = path.name == "__init__.py"
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")[: len(name.split(".")) - node.level + is_package]
                source = ".".join([*base, *([node.module] if node.module else [])])
            else:
                source = node.module or ""
            # `from pkg import sub` imports the submodule; `from mod import obj` imports mod.
            subs = [f"{source}.{alias.name}" for alias in node.names if f"{source}.{alias.name}" in modules]
            found.update(subs or [source])
    return {m for m in found if m != name}


def _forwarders(package_dir: Path) -> set[str]:
    """The deprecated old module paths (`rollersim._moved.MOVED`): top-level forwarders wherever they lie."""
    tree = ast.parse((package_dir / "_moved.py").read_text(encoding="utf-8"))
    moved = next(n for n in tree.body if isinstance(n, ast.AnnAssign | ast.Assign) and "MOVED" in ast.unparse(n))
    return set(ast.literal_eval(moved.value))


def _room(module: str, forwarders: set[str]) -> str | None:
    """The room of a `rollersim` module, or None for the top level (the package itself, its forwarders)."""
    parts = module.split(".")
    if module in forwarders:
        return None
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in LAYERS) else None


def violations(package_dir: Path) -> list[str]:
    """Every import circle and every import against `LAYERS` in the package at `package_dir`."""
    modules = _modules(package_dir)
    forwarders = _forwarders(package_dir)
    graph = {m: {d for d in _imports(m, p, modules) if d.split(".")[0] == "rollersim"} for m, p in modules.items()}
    problems = []
    for module, deps in sorted(graph.items()):
        room = _room(module, forwarders)
        for dep in sorted(deps):
            if dep not in modules:
                problems.append(f"{module} imports {dep}, which does not exist")
                continue
            if room is None:
                continue
            target = _room(dep, forwarders)
            if target is None:
                problems.append(f"{module} (room {room}) imports the top level {dep}")
            elif room not in LAYERS:
                problems.append(f"{module} is in {room}, which is no room of LAYERS")
            elif target in LAYERS and LAYERS.index(target) > LAYERS.index(room):
                problems.append(f"{module} (room {room}) imports {dep} of the higher room {target}")
        for dep in _imports(module, modules[module], modules):
            if dep.split(".")[0] == "sympy":
                problems.append(f"{module} imports SymPy, which only derive/ may")
            if dep.split(".")[0] == "derive" and module not in DERIVE_USERS:
                problems.append(f"{module} imports the derivation ({dep}); only {', '.join(DERIVE_USERS)} may")
    # Circles: a depth-first search over the module graph, the package's own __init__ chain left out (importing
    # rollersim.a.b runs rollersim/__init__.py first, which is not an edge of the data flow).
    state: dict[str, int] = {}

    def visit(module: str, stack: list[str]) -> None:
        state[module] = 1
        stack.append(module)
        for dep in sorted(graph.get(module, ())):
            if state.get(dep) == 1:
                # Told from its smallest module on, so that the text does not depend on where the walk entered.
                circle = stack[stack.index(dep) :]
                k = circle.index(min(circle))
                circle = circle[k:] + circle[:k]
                problems.append("import circle: " + " -> ".join([*circle, circle[0]]))
            elif dep in graph and dep not in state:
                visit(dep, stack)
        stack.pop()
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [])
    return problems


def test_rollersim_imports_one_way():
    assert violations(ROOT / "rollersim") == []


def test_every_room_is_a_package_of_layers():
    rooms = {p.name for p in (ROOT / "rollersim").iterdir() if (p / "__init__.py").is_file()}
    # data/ and the kernel's c_templates/ are data folders that setuptools ships as packages (pyproject.toml).
    assert rooms == set(LAYERS)


@pytest.fixture
def package_copy(tmp_path):
    shutil.copytree(ROOT / "rollersim", tmp_path / "rollersim", ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path / "rollersim"


def _append(path: Path, line: str) -> None:
    path.write_text(path.read_text(encoding="utf-8") + f"\n\ndef _probe():\n    {line}\n", encoding="utf-8")


def test_a_back_import_is_caught(package_copy):
    _append(package_copy / "core" / "validation.py", "from rollersim.cli import app")
    # The entry point imports validation (to report an error), so the climb closes a circle too.
    assert violations(package_copy) == [
        "rollersim.core.validation (room core) imports rollersim.cli.app of the higher room cli",
        "import circle: rollersim.cli.app -> rollersim.core.validation -> rollersim.cli.app",
    ]


def test_an_import_of_the_top_level_is_caught(package_copy):
    _append(package_copy / "blade" / "analysis.py", "import rollersim")
    # No circle: the top level imports its public names on first use (PEP 562), not at its own import.
    assert violations(package_copy) == ["rollersim.blade.analysis (room blade) imports the top level rollersim"]


def test_a_circle_within_a_room_is_caught(package_copy):
    _append(package_copy / "kernel" / "rk4.py", "from rollersim.kernel.run import run_rk4")
    # run imports rk4 directly and through batched: two circles, nothing else.
    assert violations(package_copy) == [
        "import circle: rollersim.kernel.batched -> rollersim.kernel.rk4 -> rollersim.kernel.run"
        " -> rollersim.kernel.batched",
        "import circle: rollersim.kernel.rk4 -> rollersim.kernel.run -> rollersim.kernel.rk4",
    ]


def test_sympy_outside_derive_is_caught(package_copy):
    _append(package_copy / "turbine" / "bem.py", "import sympy")
    assert violations(package_copy) == ["rollersim.turbine.bem imports SymPy, which only derive/ may"]
