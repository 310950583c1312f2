"""``rollersim bench cli``: the CPU time of ``python -m rollersim --help``, against a bare interpreter's start.

The command line imports only the standard library and its own parsers before it parses (`rollersim.cli.app`,
`rollersim.cli.options`, the lazy `rollersim` package); this benchmark keeps that promise measured.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable

#: Target of issue 19: ``rollersim --help`` within 0.3 s of CPU (user + system, interpreter start included).
TARGET_HELP_CPU_S = 0.3
#: Modules whose import at ``rollersim --help`` would break the target (each costs 0.1–1 s of CPU).
HEAVY_MODULES = ("numpy", "scipy", "casadi", "xarray", "pandas", "matplotlib", "tqdm")


def child_cpu(argv: list[str]) -> float:
    """CPU time (s, user + system) of one run of `argv` in a subprocess, its output discarded.

    `os.times` counts the waited-for children's time; on Windows it does not (it reports 0 there).
    """
    before = os.times()
    subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    after = os.times()
    return (after.children_user - before.children_user) + (after.children_system - before.children_system)


def imported_heavy(argv: list[str]) -> list[str]:
    """The `HEAVY_MODULES` that ``python ARGV`` has imported by the time it exits (``-X importtime``)."""
    proc = subprocess.run([sys.executable, "-X", "importtime", *argv], capture_output=True, text=True, check=False)
    names = {line.rsplit("|", 1)[-1].strip() for line in proc.stderr.splitlines() if line.startswith("import time")}
    return sorted(m for m in HEAVY_MODULES if m in names)


def cli(repeat: int = 5, out: Callable[[str], None] = print) -> dict[str, float]:
    """Time ``python -m rollersim --help`` (best of `repeat` runs) and a bare ``python -c pass``; figures (s)."""
    help_argv = [sys.executable, "-m", "rollersim", "--help"]
    res = {
        "help_cpu_s": min(child_cpu(help_argv) for _ in range(repeat)),
        "python_cpu_s": min(child_cpu([sys.executable, "-c", "pass"]) for _ in range(repeat)),
    }
    heavy = imported_heavy(["-m", "rollersim", "--help"])
    out(f"rollersim --help: {res['help_cpu_s']:.3f} s CPU (best of {repeat}; target <= {TARGET_HELP_CPU_S} s)")
    out(f"python -c pass:   {res['python_cpu_s']:.3f} s CPU (the interpreter's own start, site included)")
    out(f"heavy modules imported by --help: {', '.join(heavy) if heavy else 'none'}")
    verdict = "met" if res["help_cpu_s"] <= TARGET_HELP_CPU_S and not heavy else "NOT met"
    out(f"target {verdict}")
    return res
