"""README's promises: its two opening commands, and that CI runs the test command it states."""

import re
from pathlib import Path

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
