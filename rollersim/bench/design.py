"""``rollersim bench design``: the wall time of the default ``rollersim design``, cold and warm, by phase.

The default design (the shipped NREL 5 MW, IEC class I B, a ball roller at x0 = 45 m, m/m0 = 0.02; ``--quick``:
its CI size) runs twice in a subprocess on an empty cache of its own (``ROLLERSIM_CACHE``): *cold* (every
library compiled, every turbine load generated, every turbine16 check and linearisation run) and then *warm*
(the same cache reused, as when a killed design resumes). The phases' times come from the run's design.json.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

#: The issue's targets (s): the full design cold and warm, and ``--quick`` cold.
TARGET_COLD_S = 600.0
TARGET_WARM_S = 60.0
TARGET_QUICK_COLD_S = 120.0


def _run(out: Path, cache: Path, quick: bool) -> tuple[float, dict]:
    env = {**os.environ, "ROLLERSIM_CACHE": str(cache)}
    cmd = [sys.executable, "-m", "rollersim", "design", "--out", str(out)]  # progress on stderr: one line a quarter
    t0 = time.perf_counter()
    subprocess.run([*cmd, *(["--quick"] if quick else [])], env=env, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    return wall, json.loads((out / "design.json").read_text(encoding="utf-8"))["phases_s"]


def design(out: Callable[[str], None] = print, quick: bool = False) -> dict:
    """Time the default `rollersim design` (or ``--quick``), cold then warm, each phase's share printed."""
    name = "quick" if quick else "full"
    with tempfile.TemporaryDirectory(prefix="rollersim-bench-design-") as tmp:
        cache = Path(tmp) / "cache"
        runs = {tag: _run(Path(tmp) / tag, cache, quick) for tag in ("cold", "warm")}
    out(f"rollersim bench design ({name}): wall time (s) of the default `rollersim design`, cold then warm")
    out("phase".ljust(26) + "cold".rjust(10) + "share".rjust(8) + "warm".rjust(10) + "share".rjust(8))
    for phase in runs["cold"][1]:
        cells = ""
        for tag in ("cold", "warm"):
            wall, phases = runs[tag]
            cells += f"{phases[phase]:10.1f}{100 * phases[phase] / wall:7.0f}%"
        out(phase.ljust(26) + cells)
    out("whole command".ljust(26) + "".join(f"{runs[t][0]:10.1f}{100:7.0f}%" for t in ("cold", "warm")))
    targets = [("cold", TARGET_QUICK_COLD_S)] if quick else [("cold", TARGET_COLD_S), ("warm", TARGET_WARM_S)]
    for tag, target in targets:
        wall = runs[tag][0]
        verdict = "meets" if wall <= target else "misses"
        out(f"{tag}: {wall:.0f} s, {wall / target:.2f} of the {target:.0f}-s target ({verdict})")
    return runs
