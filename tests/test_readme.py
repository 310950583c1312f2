"""README's promises: its two opening commands, and that CI runs the test command it states."""

import os
import re
import shutil
from pathlib import Path

import pytest

from rollersim._moved import MOVED
from rollersim.cli.app import RAW_COMMANDS, _parser, main
from rollersim.loads.format import write_load
from rollersim.loads.synthetic import synthetic_load
from rollersim.wind.iec import IECTurbulence
from rollersim.wind.turbsim import write_bts

ROOT = Path(__file__).resolve().parents[1]


def _commands() -> list[str]:
    blocks = re.findall(r"```bash\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)
    return [b.strip() for b in blocks[:2]]


def test_readme_opens_with_install_run_and_install_test():
    text = (ROOT / "README.md").read_text()
    first_block = text.index("```bash")
    assert text[:first_block].strip() == "# rollersim", "README must open with the two commands"
    run, test = _commands()
    for cmd, runs in ((run, "rollersim simulate"), (test, "pytest")):
        assert "pip install" in cmd
        assert runs in cmd
        assert "\n" not in cmd


def test_ci_runs_the_readme_test_command():
    _, test = _commands()
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert test in ci, f"{test!r} is not a line of .ci/run"


def test_layout_section_lists_every_folder():
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Layout and data flow") : text.index("### Old module paths")]
    listed = set(re.findall(r"^\| `([^`]+/)` \|", section, flags=re.M))
    # Every folder of the project that holds tracked files, one level into the runtime package; tests/ is one row.
    folders = {"derive/", "generated/", "rollersim/", "tests/", "tools/", ".ci/", "docs/"}
    folders |= {
        f"rollersim/{p.name}/" for p in (ROOT / "rollersim").iterdir() if p.is_dir() and p.name != "__pycache__"
    }
    folders |= {"rollersim/kernel/c_templates/"}
    assert listed == folders
    rooms = [p.name for p in (ROOT / "rollersim").iterdir() if (p / "__init__.py").is_file() and p.name != "data"]
    for room in rooms:
        # Each module of a room is named in its row.
        row = next(line for line in section.splitlines() if line.startswith(f"| `rollersim/{room}/` |"))
        modules = {p.stem for p in (ROOT / "rollersim" / room).glob("*.py") if p.stem != "__init__"}
        named = set(re.findall(r"`(\w+)`", row))
        missing = {m for m in modules if m not in named and f"rollersim.{room}.{m}" not in MOVED}
        assert not missing, f"rollersim/{room}/: {sorted(missing)} not in the README layout row"


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)


def test_ci_builds_the_readme_docs_command():
    docs = next(b.strip() for b in _blocks("bash") if "sphinx" in b)
    assert "-W" in docs.split(), "the documentation is built with warnings as errors"
    assert docs in (ROOT / ".ci" / "run").read_text().splitlines(), f"{docs!r} is not a line of .ci/run"


#: The record lengths of README's Python snippets, shortened in CI so that each snippet runs in seconds:
#: (as written, as run). ROLLERSIM_FULL=1 runs the snippets exactly as written. Nothing else is changed.
RESIZE = (
    ("synthetic_load(600, ", "synthetic_load(60, "),
    ("rollersim.turbine(15.0, t=200)", "rollersim.turbine(15.0, t=10)"),
    ("duration=631.0", "duration=41.0"),  # both fields: the 30-s start-up + 10 s + one step
    ("t=600)", "t=10)"),
    ('load="synthetic", method="ipopt")', 'load="synthetic", method="ipopt", t_end=60.0)'),
    # The coupled optimisation: 5 s of record, a 2 x 2 grid, the search from a given start (no 2-DOF optimum).
    (
        'cp.CoupledProblem(V0=15.0, seed=1, t=600.0), objective="del")',
        'cp.CoupledProblem(V0=15.0, seed=1, t=5.0), objective="del", freq_ratio=(0.95, 1.0), mu=(0.02, 0.04), '
        "start=(0.95, 0.02))",
    ),
)


def _resized(code: str) -> str:
    if os.environ.get("ROLLERSIM_FULL") == "1":
        return code
    for written, run in RESIZE:
        code = code.replace(written, run)
    return code


def test_readme_python_snippets_are_resized_only_where_declared():
    # Every resize matches README text, so that a README edit cannot leave a snippet silently full size.
    code = "\n".join(_blocks("python"))
    for written, _ in RESIZE:
        assert written in code, f"{written!r} no longer in README's snippets: update RESIZE"


@pytest.fixture
def readme_inputs(tmp_path, monkeypatch):
    """The files README's snippets name, written in a fresh working folder: a load and a TurbSim file."""
    monkeypatch.chdir(tmp_path)
    write_load(synthetic_load(20.0, 0.01, omega0=6.67, Omega=1.27, seed=3), "f0.csv")
    write_bts("90m_15mps.bts", IECTurbulence(V_hub=15.0, turb_class="B", seed=2, duration=60.0))
    return tmp_path


@pytest.mark.parametrize("index", range(len(_blocks("python"))))
def test_readme_python_snippet_runs(index, readme_inputs, capsys):
    code = _resized(_blocks("python")[index])
    exec(compile(code, f"README.md python block {index + 1}", "exec"), {"__name__": "__readme__"})
    assert capsys.readouterr().out.strip(), "every snippet prints its results"


# --- every shell command of README ------------------------------------------------------------------------


def _shell_lines() -> list[str]:
    """Every command of README's ``bash`` blocks, in order: continuations joined, comments dropped, a line
    ``a && b`` split in two, and the brackets of a rollersim command's optional options dropped (kept)."""
    lines = []
    for block in _blocks("bash"):
        for raw in block.replace("\\\n", " ").splitlines():
            line = re.sub(r"(^|\s+)#.*$", "", raw).strip()
            for part in filter(None, (p.strip() for p in line.split(" && "))):
                optional = part.replace("[", "").replace("]", "") if part.startswith("rollersim ") else part
                lines.append(" ".join(optional.split()))
    return lines


def _cli_commands() -> list[list[str]]:
    """The ``rollersim ...`` commands of README, as argv without the program's name."""
    return [line.split()[1:] for line in _shell_lines() if line.startswith("rollersim ")]


#: README's install and test lines: CI's ``.ci/run`` runs them itself, verbatim (checked below); README's bare
#: ``pip install -e .`` is the first half of CI's ``.[test]`` install (the extras add the test tools only).
RUN_BY_CI = {
    'python3 -m pip install -e ".[test]"',
    "python3 -m pytest -n auto --dist loadfile",
    'python3 -m pip install -e ".[docs]"',
    "python3 -m sphinx -W --keep-going -q -b html docs docs/_build",
}
INSTALLED = "python3 -m pip install -e ."

#: How CI runs README's rollersim commands that take minutes as written: as written → as run, the same
#: command at a reduced size: shorter records (--tmax, and the turbine's start-up --t-settle), coarser grids
#: (--freq-ratio, --mu, --mass-ratio, and a given --start), --quick, fewer repetitions or rows, one study
#: (--only). `test_readme_commands_are_resized_only_in_their_size` checks that nothing else differs.
#: ROLLERSIM_FULL=1 runs every command as written. The reduced records and grids are those other tests use
#: (tests/turbine/test_loads.py's loads of 2 s after 1 s of start-up and its `simulate --tmax 3`,
#: tests/turbine/test_run.py's 1-s turbine runs, the coupled snippet's 5-s 2 x 2 grid), so that their cached
#: loads and compiled models are reused.
RESIZE_COMMANDS = {
    "simulate": "simulate --tmax 3",
    "loads --V0 15 --ti 0.1 --seed 1 --tmax 600 --out loads/": "loads --V0 15 --ti 0.1 --seed 1 --tmax 2 --t-settle 1 "
    "--out loads/",
    "loads --turbulence paper --ti 0.1 --out loads-paper/": "loads --turbulence paper --ti 0.1 --tmax 2 --t-settle 1 "
    "--out loads-paper/",
    "loads --wind 90m_15mps.bts --out loads-bts/": "loads --wind 90m_15mps.bts --tmax 2 --t-settle 1 --out loads-bts/",
    "simulate --V0 20 --ti 0.15 --seed 2": "simulate --V0 20 --ti 0.15 --seed 2 --tmax 3",
    "simulate --reduced-model paper --f0-part aero": "simulate --reduced-model paper --f0-part aero --tmax 3",
    "turbine --wind steady --V0 15 --tmax 200 --out run/": "turbine --wind steady --V0 15 --tmax 1 --t-settle 0 "
    "--out run/",
    "turbine --V0 15 --tmax 200 --openfast-out --out run-of/": "turbine --V0 15 --tmax 1 --t-settle 0 --openfast-out "
    "--out run-of/",
    "turbine --wind turbulent --class A --seed 3 --out run-A/": "turbine --wind turbulent --class A --seed 3 --tmax 1 "
    "--t-settle 0 --out run-A/",
    "turbine --wind 90m_15mps.bts --out run-bts/": "turbine --wind 90m_15mps.bts --tmax 1 --t-settle 0 --out run-bts/",
    "turbine --damper --mass-ratio 0.02 --out damped/": "turbine --damper --mass-ratio 0.02 --tmax 1 --t-settle 0 "
    "--out damped/",
    "turbine --damper --family tmd --out tmd/": "turbine --damper --family tmd --tmax 1 --t-settle 0 --out tmd/",
    "turbine --deck path/NREL-5MW.fst --out mine/": "turbine --deck path/NREL-5MW.fst --tmax 1 --t-settle 0 "
    "--out mine/",
    "sweep --preset paper --mass-ratio 0.01,0.02,0.03,0.04 --x0 45 --freq-ratio 0.85:1.05:41 --mu 0:0.08:41 "
    "--load synthetic --out fig7": "sweep --preset paper --mass-ratio 0.02 --x0 45 --freq-ratio 0.9,1.0 --mu 0,0.04 "
    "--load synthetic --out fig7 --tmax 60",
    "optimize --preset paper --mass-ratio 0.02 --x0 45 --method ipopt --load synthetic --json": "optimize --preset "
    "paper --mass-ratio 0.02 --x0 45 --method ipopt --load synthetic --json --tmax 60",
    "optimize --mass-ratio 0.02 --x0 45 --V0 15 --ti 0.1 --seed 1 --json": "optimize --mass-ratio 0.02 --x0 45 --V0 15 "
    "--ti 0.1 --seed 1 --json --tmax 20",
    "optimize --model turbine16 --V0 15 --seed 1 --objective del --store t16": "optimize --model turbine16 --V0 15 "
    "--seed 1 --objective del --store t16 --tmax 5 --freq-ratio 0.95,1.0 --mu 0.02,0.04 --start 0.95,0.02",
    "design --iec-class I --class B --family ball --x0 45 --mass-ratio 0.02 --out design/": "design --iec-class I "
    "--class B --family ball --x0 45 --mass-ratio 0.02 --out design/ --quick",
    "design --weibull 2,9 --deck path/NREL-5MW.fst --mass-budget 40 --arc 0.8 --objective edge-band": "design "
    "--weibull 2,9 --deck path/NREL-5MW.fst --mass-budget 40 --arc 0.8 --objective edge-band --quick",
    "bench sim2dof": "bench sim2dof --tmax 10 --repeat 1",
    "bench export-c": "bench export-c --repeat 1",
    "bench optimize": "bench optimize --quick",
    "bench turbine": "bench turbine --quick",
    "bench loads": "bench loads --quick",
    "bench read-load": "bench read-load --n-rows 1000",
    "bench cli": "bench cli --repeat 1",
    "bench first-run": "bench first-run --quick",
    "bench paper": "bench paper --quick",
    "bench design": "bench design --quick",
    "optimize --model turbine16 --V0 15 --ti 0.1 --seed 1 --objective edge_std --store t16.store": "optimize --model "
    "turbine16 --V0 15 --ti 0.1 --seed 1 --objective edge_std --store t16.store --tmax 5 --freq-ratio 0.95,1.0 "
    "--mu 0.02,0.04 --start 0.95,0.02",
    "sweep --preset paper --load synthetic --scheduler tcp://HOST:8786 --out fig7-dask": "sweep --preset paper --load "
    "synthetic --scheduler tcp://HOST:8786 --out fig7-dask --mass-ratio 0.02 --freq-ratio 0.9,1.0 --mu 0.03 "
    "--tmax 60",
    "paper --out paper/": "paper --out paper/ --quick --only fig11 --preset paper",
    "design --bin-table site.csv --x0 40:50:3 --scheduler tcp://HOST:8786 --quick": "design --bin-table site.csv "
    "--x0 45 --scheduler tcp://HOST:8786 --quick",
}
#: The dests a resize may change: the sizes named above; and per command, the presets a report repeats its studies
#: on (paper) and the positions of a design's grid.
SIZE_DESTS = {"tmax", "t_settle", "freq_ratio", "mu", "mass_ratio", "start", "quick", "repeat", "n_rows", "only"}
COMMAND_SIZE_DESTS = {"paper": {"preset"}, "design": {"x0"}}

#: The files README says a command writes (relative to the working folder), checked after it ran.
WRITES = {
    "simulate": ("rollersim-out/controlled.nc", "rollersim-out/uncontrolled.nc", "rollersim-out/response.png"),
    "simulate --preset nrel5mw --load my_f0.csv --csv --out results/": ("results/controlled.csv",),
    "simulate --load synthetic --write-params --out design/": ("design/PARAMS.csv",),
    "loads --V0 15 --ti 0.1 --seed 1 --tmax 600 --out loads/": ("loads/loads.nc",),
    "loads --turbulence paper --ti 0.1 --out loads-paper/": ("loads-paper/loads.nc",),
    "loads --wind 90m_15mps.bts --out loads-bts/": ("loads-bts/loads.nc",),
    "paper --out paper/ --quick --only fig11 --preset paper": ("paper/report.md", "paper/results.json"),
    "export-c --model blade_roller --out blade_roller_c --float": ("blade_roller_c/README.md",),
    "export-stc --mass-ratio 0.02 --x0 45 --out stc/": ("stc/Blade_StC.dat",),
    "turbine --wind steady --V0 15 --tmax 200 --out run/": ("run/turbine.nc",),
    "turbine --V0 15 --tmax 200 --openfast-out --out run-of/": ("run-of/turbine.nc", "run-of/turbine.out"),
    "turbine --wind turbulent --class A --seed 3 --out run-A/": ("run-A/turbine.nc",),
    "turbine --wind 90m_15mps.bts --out run-bts/": ("run-bts/turbine.nc",),
    "turbine --damper --mass-ratio 0.02 --out damped/": ("damped/turbine.nc",),
    "turbine --damper --family tmd --out tmd/": ("tmd/turbine.nc",),
    "turbine --deck path/NREL-5MW.fst --out mine/": ("mine/turbine.nc",),
    "sweep --preset paper --mass-ratio 0.01,0.02,0.03,0.04 --x0 45 --freq-ratio 0.85:1.05:41 --mu 0:0.08:41 "
    "--load synthetic --out fig7": ("fig7",),
    "validate turbine wind loads --out report/ --quick": ("report/report.md",),
    "design --iec-class I --class B --family ball --x0 45 --mass-ratio 0.02 --out design/": (
        "design/design.json",
        "design/report.md",
        "design/loads.nc",
        "design/landscape.nc",
    ),
    "design --weibull 2,9 --deck path/NREL-5MW.fst --mass-budget 40 --arc 0.8 --objective edge-band": (
        "rollersim-design/design.json",
    ),
    "sweep --preset paper --load synthetic --scheduler tcp://HOST:8786 --out fig7-dask": ("fig7-dask",),
    "paper --out paper/": ("paper/report.md",),
}


def _full() -> bool:
    return os.environ.get("ROLLERSIM_FULL") == "1"


def _as_run(command: str) -> str:
    return command if _full() else RESIZE_COMMANDS.get(command, command)


def test_readme_commands_are_resized_only_in_their_size():
    parser = _parser()
    commands = [" ".join(c) for c in _cli_commands()]
    for written, run in RESIZE_COMMANDS.items():
        assert written in commands, f"{written!r} is no longer a README command: update RESIZE_COMMANDS"
        a, b = vars(parser.parse_args(written.split())), vars(parser.parse_args(run.split()))
        changed = {k for k in a.keys() | b.keys() if a.get(k) != b.get(k)}
        sizes = SIZE_DESTS | COMMAND_SIZE_DESTS.get(written.split()[0], set())
        assert changed <= sizes, f"{written!r}: {sorted(changed - sizes)} are not sizes"
    for written in WRITES:
        assert written in commands, f"{written!r} is no longer a README command: update WRITES"


def test_readme_install_and_test_lines_are_ci_s():
    ci = {p.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines() for p in line.split(" && ")}
    others = [line for line in _shell_lines() if not line.startswith(("rollersim ", "dask "))]
    assert others, "README's install lines"
    for line in others:
        assert line in RUN_BY_CI | {INSTALLED}, f"{line!r}: not a command this test or CI runs"
        assert line in ci or (line == INSTALLED and 'python3 -m pip install -e ".[test]"' in ci), line


@pytest.fixture(scope="module")
def readme_folder(tmp_path_factory):
    """One working folder for README's commands, which read what the ones before them wrote, and the inputs
    README names: a load (my_f0.csv), a TurbSim file, a site's bin table."""
    folder = tmp_path_factory.mktemp("readme")
    write_load(synthetic_load(20.0, 0.01, omega0=6.67, Omega=1.27, seed=3), folder / "my_f0.csv")
    # 12 s cover the reduced runs' start-up and record; at full size the file must cover 30 s + 600 s.
    duration = 640.0 if _full() else 12.0
    write_bts(folder / "90m_15mps.bts", IECTurbulence(V_hub=15.0, turb_class="B", seed=2, duration=duration))
    (folder / "site.csv").write_text("V,probability\n8,0.6\n14,0.4\n")
    return folder


@pytest.fixture(scope="module")
def dask_cluster(readme_folder):
    """README's ``dask scheduler`` and ``dask worker`` lines run, on 127.0.0.1 and a free port for HOST:8786."""
    import socket  # noqa: PLC0415
    import subprocess  # noqa: PLC0415
    import sys  # noqa: PLC0415
    import time  # noqa: PLC0415

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    procs = []
    for written in (line for line in _shell_lines() if line.startswith("dask ")):
        # The scheduler listens on 127.0.0.1 only; CI runs one worker process (README: one per core).
        run = written.replace("tcp://HOST:8786", f"tcp://127.0.0.1:{port}").replace("--port 8786", f"--port {port}")
        scheduler = run.startswith("dask scheduler")
        run += " --host 127.0.0.1" if scheduler else ""
        run = run if _full() else run.replace("--nworkers 2", "--nworkers 1")
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
        # `dask` as this interpreter's module: the dask of this environment, whatever the PATH holds.
        procs.append(subprocess.Popen([sys.executable, "-m", *run.split()], cwd=readme_folder, **quiet))
        deadline = time.monotonic() + 60
        while scheduler:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert time.monotonic() < deadline, "the dask scheduler did not start within 60 s"
                time.sleep(0.2)
    assert len(procs) == 2, "README's scheduler and worker lines"
    yield f"tcp://127.0.0.1:{port}"
    for proc in reversed(procs):
        proc.terminate()
        proc.wait(timeout=30)


def _reference_deck() -> Path:
    """The NREL 5 MW OpenFAST deck README's ``path/NREL-5MW.fst`` stands for (as tests/turbine/test_run.py)."""
    env = os.environ.get("ROLLERSIM_NREL5MW_DIR")
    return Path(env) if env else ROOT.parent / "shared" / "data" / "nrel5mw"


def _derived_elsewhere() -> None:
    """``rollersim derive`` in CI: the full SymPy derivation (minutes of CPU at any size) runs twice, as written
    into a fresh folder, in tests/derive/test_emit.py (``python -m derive --out``, the module `rollersim derive`
    runs); this checks that it still does. ROLLERSIM_FULL=1 runs it here too."""
    from rollersim.cli import derive as cli_derive  # noqa: PLC0415

    assert "from derive.__main__ import main" in Path(cli_derive.__file__).read_text()
    emit = (ROOT / "tests" / "derive" / "test_emit.py").read_text()
    assert '[sys.executable, "-m", "derive", "--out", str(out_dir)]' in emit
    assert "def test_derivation_is_deterministic_and_reproduces_committed" in emit


def _warm_cold_runs(which: str, monkeypatch) -> None:
    """CI's size of the cold-cache benchmarks, whose cold runs compile every model (minutes of CPU at any size):
    ``bench first-run`` runs the no-compile stand-in case of tests/bench/test_first_run.py; ``bench paper`` and
    ``bench design`` run their commands (--quick) in the suite's compile cache, and ``paper`` one study of one
    preset (--only fig11 --preset paper)."""
    import subprocess  # noqa: PLC0415
    from types import SimpleNamespace  # noqa: PLC0415

    from rollersim.bench import design as bench_design  # noqa: PLC0415
    from rollersim.bench import first_run as bench_first_run  # noqa: PLC0415
    from rollersim.bench import paper as bench_paper  # noqa: PLC0415
    from rollersim.core.artefacts import cache_dir  # noqa: PLC0415

    if which == "first-run":
        monkeypatch.setattr(bench_first_run, "CASES", {"vm": ["--load", "synthetic", "--tmax", "1", "--backend", "vm"]})
        return
    extra = ["--only", "fig11", "--preset", "paper"] if which == "paper" else []

    def warm(cmd, *, env, check, **kwargs):
        return subprocess.run([*cmd, *extra], env={**env, "ROLLERSIM_CACHE": str(cache_dir())}, check=check, **kwargs)

    module = bench_paper if which == "paper" else bench_design
    monkeypatch.setattr(module, "subprocess", SimpleNamespace(run=warm, DEVNULL=subprocess.DEVNULL))


@pytest.mark.parametrize("command", [" ".join(c) for c in _cli_commands()])
def test_readme_command_runs(command, readme_folder, request, monkeypatch, capsys):
    """Every ``rollersim`` command of README, in README's order in one folder, as written (or resized)."""
    monkeypatch.chdir(readme_folder)
    run = _as_run(command)
    if "tcp://HOST:8786" in run:
        run = run.replace("tcp://HOST:8786", request.getfixturevalue("dask_cluster"))
    if "path/NREL-5MW.fst" in run and not (readme_folder / "path").exists():
        deck = _reference_deck()
        if not (deck / "NREL-5MW.fst").is_file():  # as every test on the reference deck (tests/turbine/test_run.py)
            pytest.skip(f"NREL 5 MW OpenFAST reference deck not found in {deck}; set ROLLERSIM_NREL5MW_DIR")
        shutil.copytree(deck, readme_folder / "path")
    argv = run.split()
    if argv[0] == "derive":
        monkeypatch.chdir(ROOT)  # it checks the project's derive/ and generated/ ...
        if "--check" not in argv:
            if not _full():
                _derived_elsewhere()
                return
            argv += ["--out", str(readme_folder / "generated")]  # ... and derives afresh beside, not into them
    if argv[:2] in (["bench", "first-run"], ["bench", "paper"], ["bench", "design"]) and not _full():
        _warm_cold_runs(argv[1], monkeypatch)
    if argv == ["--version"]:  # prints the version and exits 0 from the parser
        with pytest.raises(SystemExit, match="0"):
            main(argv)
        return
    assert main(argv) == 0, f"rollersim {run}: {capsys.readouterr().err}"
    for name in WRITES.get(command, ()):
        assert (readme_folder / name).exists(), f"rollersim {run} did not write {name}"


def test_readme_commands_parse():
    parser = _parser()
    commands = _cli_commands()
    assert len(commands) > 20
    for argv in commands:
        if argv[0] in RAW_COMMANDS:
            continue  # derive and export-c parse their own options: run by test_readme_command_runs
        if argv == ["--version"]:  # prints the version and exits 0 from the parser
            with pytest.raises(SystemExit, match="0"):
                parser.parse_args(argv)
            continue
        args = parser.parse_args(argv)
        assert callable(args.run), argv
