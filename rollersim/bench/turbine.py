"""``rollersim bench turbine``: 600 s of turbine16 (and turbine13) + BEM + control in steady wind.

Figures, each measured in this one run: the wall and CPU time of the compiled time loop alone (the fastest
of `REPEATS` timings, interleaved between the models) and of the whole run (initialisation, loop, output
channels), the real-time factor (simulated over wall seconds; the CPU figure is what one unshared core
gives), the C compile time of the loop and the output function in a fresh cache (with the structure's own
library, and then for a second set of aerodynamic switches, which reuses it) and their reuse from the cache,
the loading of the generated artefacts (the cached derivation), and, unless `quick`, the cold derivation of
turbine16 by `derive.emit` in a subprocess (SymPy stays out of this process), and the cost of each
aerodynamic switch (`rollersim.turbine.unsteady.AeroOptions`): turbine16's loop CPU time with that switch
alone on, and with the default set, as a ratio to the loop with every switch off, timed interleaved in this run.
"""

from __future__ import annotations

import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import numpy as np

#: Simulated time of the benchmark (s), issue 7; the quick variant for smoke tests.
T_BENCH = 600.0
T_QUICK = 20.0
#: The issue's target real-time factor on one core.
TARGET_RTF = 300.0
#: Timings of each loop, interleaved between the models; the fastest counts (a shared machine only slows down).
REPEATS = 3

_DERIVE_SNIPPET = """
import sys, time
from pathlib import Path
t0 = time.perf_counter()
from derive.emit import emit
import derive.turbine as T
for spec in T.models():
    if spec.name == sys.argv[2]:
        emit(spec, Path(sys.argv[1]), Path(sys.argv[3]))
print(time.perf_counter() - t0)
"""


def _loop_time(c, z0: np.ndarray, n_steps: int, dt: float) -> tuple[float, float]:
    """Wall and CPU time (s) of `n_steps` compiled steps from z0 (the time loop alone)."""
    from rollersim.turbine.run import _compiled  # noqa: PLC0415  (CasADi only when the benchmark runs)
    from rollersim.turbine.step import CHUNK  # noqa: PLC0415

    chunk = _compiled(c, "chunk", "compiled")
    Z = np.empty((CHUNK + 1, c.nz))
    Z[0] = z0
    D = np.ascontiguousarray(c.wind.data(np.zeros(CHUNK)).T)
    p, dt_arr = np.ascontiguousarray(c.p), np.array([dt])
    n_chunks = math.ceil(n_steps / CHUNK)
    wall, cpu = time.perf_counter(), time.process_time()
    for k in range(n_chunks):
        T = np.ascontiguousarray((k * CHUNK + np.arange(CHUNK)) * dt)
        if chunk.cfn is not None:
            chunk.cfn([Z[0], D, T, dt_arr, p], [Z.ctypes.data + Z.strides[0]])
        else:
            Z[1:] = np.asarray(chunk.fn(Z[0], D.T, T[None, :], dt, p)).T
        Z[0] = Z[-1]
    return time.perf_counter() - wall, time.process_time() - cpu


def _prepare(damper, aero_options=None) -> tuple:
    """A coupled run at 15 m/s, its initial state, and the time to compile (or load) its loop and outputs (s)."""
    from rollersim.turbine.coupled import build  # noqa: PLC0415  (CasADi only when the benchmark runs)
    from rollersim.turbine.initial import initial_state  # noqa: PLC0415
    from rollersim.turbine.run import _compiled  # noqa: PLC0415

    c = build(15.0, damper=damper, aero_options=aero_options)
    z0 = initial_state(c, 0.01)
    wall0 = time.perf_counter()
    _compiled(c, "chunk", "compiled")
    _compiled(c, "observe", "compiled")
    return c, z0, time.perf_counter() - wall0


def _row(name: str, case: tuple, loops: list, t_sim: float, dt: float, out: Callable[[str], None]) -> dict:
    """The figures of one model from its loop timings (the fastest by CPU time counts) and one whole run."""
    from rollersim.turbine.run import run  # noqa: PLC0415  (CasADi only when the benchmark runs)

    c, _, compile_s = case
    n = round(t_sim / dt)
    loop_wall, loop_cpu = min(loops, key=lambda wc: wc[1])
    wall = time.perf_counter()
    run(c, t_sim, dt=dt, t_settle=0.0)
    run_wall = time.perf_counter() - wall
    row = {
        "model": name,
        "t_sim": t_sim,
        "steps": n,
        "compile_s": compile_s,
        "loop_wall_s": loop_wall,
        "loop_cpu_s": loop_cpu,
        "loop_cpu_all_s": [cpu for _, cpu in loops],
        "run_wall_s": run_wall,
        "rtf_wall": t_sim / loop_wall,
        "rtf_cpu": t_sim / loop_cpu,
        "rtf_run": t_sim / run_wall,
        "us_per_step_cpu": 1e6 * loop_cpu / n,
    }
    spread = f"; best of {len(loops)}, slowest {max(row['loop_cpu_all_s']):.3f} s" if len(loops) > 1 else ""
    out(
        f"{name}: {t_sim:g} s at dt = {dt:g} s ({n} steps): loop {loop_wall:.3f} s wall ({row['rtf_wall']:.0f}x real "
        f"time), {loop_cpu:.3f} s CPU ({row['rtf_cpu']:.0f}x, {row['us_per_step_cpu']:.1f} us/step{spread}); "
        f"whole run {run_wall:.3f} s ({row['rtf_run']:.0f}x); compile or cache load {compile_s:.2f} s"
    )
    return row


def _compile_cold(out: Callable[[str], None]) -> dict:
    """Compile the turbine16 loop and output Functions into an empty cache (s), then those of a second switch set.

    The first compile includes the structure's own library (`rollersim.turbine.run._structure_library`); the
    second set (every aerodynamic switch off) reuses it, as every further loop of a session does.
    """
    from rollersim.blade import params  # noqa: PLC0415
    from rollersim.turbine.coupled import build  # noqa: PLC0415
    from rollersim.turbine.run import _compiled, _structure_library  # noqa: PLC0415
    from rollersim.turbine.unsteady import AeroOptions  # noqa: PLC0415

    old = os.environ.get("ROLLERSIM_CACHE")
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["ROLLERSIM_CACHE"] = tmp
        try:
            blade = params.preset("nrel5mw", x0=45.0, x0_origin="hub")
            damper = params.RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031)
            for what, options in (("defaults", None), ("all off", AeroOptions("frozen", "off", 4.0, False, False))):
                c = build(15.0, damper=damper, aero_options=options)
                wall, cpu = time.perf_counter(), _compiler_cpu()
                if not figures:
                    _structure_library(c)
                    figures["structure_s"] = time.perf_counter() - wall
                    figures["structure_cpu_s"] = _compiler_cpu() - cpu
                _compiled(c, "chunk", "compiled")
                _compiled(c, "observe", "compiled")
                figures[what] = time.perf_counter() - wall
                figures[f"{what} cpu"] = _compiler_cpu() - cpu
        finally:
            if old is None:
                os.environ.pop("ROLLERSIM_CACHE", None)
            else:
                os.environ["ROLLERSIM_CACHE"] = old
    out(
        f"C compile of the turbine16 loop and output functions, empty cache: {figures['defaults']:.1f} s wall, "
        f"{figures['defaults cpu']:.1f} s compiler CPU (of which the structure's library {figures['structure_s']:.1f}"
        f" s, {figures['structure_cpu_s']:.1f} s CPU); a second switch set (all off) then {figures['all off']:.1f} "
        f"s wall, {figures['all off cpu']:.1f} s CPU"
    )
    return {
        "compile_cold_s": figures["defaults"],
        "compile_cold_cpu_s": figures["defaults cpu"],
        "compile_structure_s": figures["structure_s"],
        "compile_structure_cpu_s": figures["structure_cpu_s"],
        "compile_second_set_s": figures["all off"],
        "compile_second_set_cpu_s": figures["all off cpu"],
    }


def _compiler_cpu() -> float:
    """CPU time (s) of this process's finished child processes: the C compiler's, not shared with other load."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _derive_cold(model: str, out: Callable[[str], None]) -> float | None:
    """Cold derivation of `model` (SymPy → CasADi, C, manifest) in a subprocess, into a temporary folder (s)."""
    from rollersim.core.artefacts import REPO_ROOT  # noqa: PLC0415

    if not (REPO_ROOT / "derive").is_dir():
        out("derivation: not timed (no derive/ sources: not a checkout)")
        return None
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.run(
            [sys.executable, "-c", _DERIVE_SNIPPET, str(REPO_ROOT), model, tmp],
            capture_output=True, text=True, check=False, cwd=REPO_ROOT,
        )  # fmt: skip
    if proc.returncode != 0:
        out(f"derivation of {model} failed: {proc.stderr.strip().splitlines()[-1:]}")
        return None
    seconds = float(proc.stdout.strip().splitlines()[-1])
    out(f"derivation of {model}, cold (SymPy, subprocess): {seconds:.1f} s")
    return seconds


def _switch_costs(damper, n: int, out: Callable[[str], None]) -> dict:
    """turbine16's loop CPU time with each aerodynamic switch alone, and with the defaults, over all off."""
    from rollersim.turbine.unsteady import AeroOptions  # noqa: PLC0415

    off = AeroOptions("frozen", "off", 4.0, False, False)
    sets = {
        "all switches off": off,
        "induction quasi-steady": AeroOptions("quasi-steady", "off", 4.0, False, False),
        "dbemt time-dependent": AeroOptions("frozen", "time-dependent", 4.0, False, False),
        "dynamic stall": AeroOptions("frozen", "off", 4.0, True, False),
        "tower influence": AeroOptions("frozen", "off", 4.0, False, True),
        "defaults": AeroOptions(),
    }
    cases = {name: _prepare(damper, options) for name, options in sets.items()}
    cpu: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(REPEATS):  # interleaved, so that every set sees the same machine load
        for name, (c, z0, _) in cases.items():
            cpu[name].append(_loop_time(c, z0, n, 0.01)[1])
    base = min(cpu["all switches off"])
    costs = {}
    for name, times in cpu.items():
        costs[name] = {"loop_cpu_s": min(times), "ratio": min(times) / base, "rtf_cpu": n * 0.01 / min(times)}
        out(
            f"  aero switch {name:>24}: loop {min(times):.3f} s CPU, {costs[name]['ratio']:.3f}x the all-off loop "
            f"({costs[name]['rtf_cpu']:.0f}x real time)"
        )
    return costs


def turbine(out: Callable[[str], None] = print, quick: bool = False) -> dict:
    """Run the turbine benchmark (module docstring); print with `out`, return the figures.

    Parameters
    ----------
    out : callable
        Receives one line per figure.
    quick : bool
        20 s instead of 600 s, one loop timing, no cold derivation or cold compile (for tests).
    """
    from rollersim.blade import params  # noqa: PLC0415
    from rollersim.core.artefacts import load_model  # noqa: PLC0415

    t_sim = T_QUICK if quick else T_BENCH
    result: dict = {}
    wall = time.perf_counter()
    for name in ("turbine13", "turbine16"):
        load_model(name)
    result["artefact_load_s"] = time.perf_counter() - wall
    out(f"generated artefacts loaded and verified (the cached derivation): {result['artefact_load_s']:.2f} s")
    if not quick:
        result |= _compile_cold(out)
    blade = params.preset("nrel5mw", x0=45.0, x0_origin="hub")
    damper = params.RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031)
    cases = {"turbine16": _prepare(damper), "turbine13": _prepare(None)}
    loops: dict[str, list] = {name: [] for name in cases}
    n = round(t_sim / 0.01)
    for _ in range(1 if quick else REPEATS):  # interleaved, so that both models see the same load
        for name, (c, z0, _) in cases.items():
            loops[name].append(_loop_time(c, z0, n, 0.01))
    for name, case in cases.items():
        result[name] = _row(name, case, loops[name], t_sim, 0.01, out)
    if not quick:
        result["switches"] = _switch_costs(damper, n, out)
        result["derive_cold_s"] = _derive_cold("turbine16", out)
    rtf = result["turbine16"]["rtf_cpu"]
    verdict = "meets" if rtf >= TARGET_RTF else "misses"
    out(
        f"turbine16 + BEM + control: {rtf:.0f}x real time on one core (CPU time): "
        f"{verdict} the {TARGET_RTF:.0f}x target"
    )
    return result


def main(argv: list[str] | None = None) -> int:
    """``python -m rollersim.bench.turbine [--quick]``."""
    argv = sys.argv[1:] if argv is None else argv
    turbine(quick="--quick" in argv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
