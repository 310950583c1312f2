"""README's promises: its two opening commands, and that CI runs the test command it states."""

import os
import re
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


def _cli_commands() -> list[list[str]]:
    """The ``rollersim ...`` lines of README's Command line block, continuations joined, comments and the
    brackets of optional options dropped (the options kept)."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Command line") : text.index("## Documentation")]
    block = re.search(r"```bash\n(.*?)```", section, flags=re.S).group(1).replace("\\\n", " ")
    lines = [re.sub(r"\s+#.*$", "", line).replace("[", "").replace("]", "") for line in block.splitlines()]
    return [line.split()[1:] for line in lines if line.startswith("rollersim ")]


#: The README commands CI runs as written, each in seconds; the others (turbine runs of 200-600 s, the paper's
#: studies, benchmarks) are parsed by the real parser below, so that no option they show can be stale.
CHEAP = (
    "simulate --preset paper --mass-ratio 0.02 --freq-ratio 0.952 --mu 0.031 --x0 45 --load synthetic",
    "simulate --load synthetic --write-params --out design/",
    "derive --check",
    "export-c --model blade_roller --out blade_roller_c --float",
    "export-c --check blade_roller_c",
)


def test_readme_cheap_commands_run_as_written(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    commands = [" ".join(c) for c in _cli_commands()]
    for command in CHEAP:
        assert command in commands, f"{command!r} is no longer a README command: update CHEAP"
        argv = command.split()
        if argv[0] == "derive":  # it checks the project's generated/, not a copy in the working folder
            monkeypatch.chdir(ROOT)
        assert main(argv) == 0, f"rollersim {command}: {capsys.readouterr().err}"
        monkeypatch.chdir(tmp_path)
    assert (tmp_path / "rollersim-out" / "controlled.nc").is_file()
    assert (tmp_path / "design" / "PARAMS.csv").is_file()


def test_readme_commands_parse():
    parser = _parser()
    commands = _cli_commands()
    assert len(commands) > 20
    for argv in commands:
        if argv[0] in RAW_COMMANDS:
            continue  # derive and export-c: run by test_readme_cheap_commands_run_as_written
        if argv == ["--version"]:  # prints the version and exits 0 from the parser
            with pytest.raises(SystemExit, match="0"):
                parser.parse_args(argv)
            continue
        args = parser.parse_args(argv)
        assert callable(args.run), argv
