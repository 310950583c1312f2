"""``rollersim bench first-run``: the first ``rollersim simulate`` on a machine, its C compiles included.

Each case runs the command in a subprocess on an empty compile cache (``$ROLLERSIM_CACHE`` a new temporary
folder, so nothing of the user's cache is touched or reused) and reports its wall and CPU time and the
compile lines it printed (`rollersim.core.artefacts.compile_source`: "compiling the … once (about N s)").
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

#: Target of issue 19: the cold first ``rollersim simulate`` within 30 s on an idle 2-core machine.
TARGET_FIRST_RUN_S = 30.0
#: The cases: name → the options of ``rollersim simulate`` (the default runs on turbine loads).
CASES = {"default (turbine loads)": [], "--load synthetic": ["--load", "synthetic"]}
#: --quick: a 60-s record (the compiles are the same; the turbine run is a tenth).
QUICK = ["--tmax", "60"]


def cold_run(options: list[str]) -> dict:
    """One ``rollersim simulate OPTIONS`` on an empty cache: wall and CPU time (s), the compile lines, status."""
    with tempfile.TemporaryDirectory(prefix="rollersim-first-run-") as tmp:
        env = {**os.environ, "ROLLERSIM_CACHE": str(Path(tmp) / "cache")}
        argv = [sys.executable, "-m", "rollersim", "simulate", *options, "--out", str(Path(tmp) / "out")]
        before, start = os.times(), time.perf_counter()
        proc = subprocess.run(argv, env=env, capture_output=True, text=True, check=False)
        wall, after = time.perf_counter() - start, os.times()
        rate = Path(tmp) / "cache" / "compile-rate.json"  # what the run measured (`rollersim.core.artefacts`)
        measured = json.loads(rate.read_text(encoding="utf-8"))["bytes_per_s"] if rate.is_file() else None
    cpu = (after.children_user - before.children_user) + (after.children_system - before.children_system)
    compiles = [line for line in proc.stderr.splitlines() if line.startswith("rollersim: compiling")]
    return {"wall_s": wall, "cpu_s": cpu, "compiles": compiles, "rc": proc.returncode, "stderr": proc.stderr,
            "compile_rate": measured}  # fmt: skip


def first_run(quick: bool = False, out: Callable[[str], None] = print) -> dict[str, dict]:
    """Time each of `CASES` cold (with `QUICK` under `quick`) and print the figures beside the target."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    out(f"cold first `rollersim simulate` (empty compile cache), {os.cpu_count()} CPUs, load average {load:.1f}")
    results = {}
    for name, options in CASES.items():
        res = cold_run([*options, *(QUICK if quick else [])])
        results[name] = res
        if res["rc"] != 0:
            out(f"  {name}: FAILED (exit {res['rc']}): {res['stderr'].strip().splitlines()[-1:]}")
            continue
        verdict = "met" if res["wall_s"] <= TARGET_FIRST_RUN_S else "NOT met"
        out(f"  {name}: {res['wall_s']:.1f} s wall, {res['cpu_s']:.1f} s CPU (target <= {TARGET_FIRST_RUN_S:g} s "
            f"on an idle 2-core machine: {verdict} here)")  # fmt: skip
        for line in res["compiles"]:
            out(f"    {line}")
        if res["compile_rate"] is not None:
            out(f"    measured compile rate: {res['compile_rate'] / 1e3:.1f} kB of C per second of wall time")
    return results
