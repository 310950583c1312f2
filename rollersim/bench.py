"""Benchmarks: figures measured side by side in one run (``rollersim bench …``), never timed tests."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from rollersim import export_c as ec
from rollersim import params
from rollersim.artefacts import load_model
from rollersim.integrate import run_rk4
from rollersim.loads import LoadRecord, synthetic_load
from rollersim.simulate import simulate

#: Target of issue 2: one 600-s run at dt = 0.01 by the compiled path, on one core.
TARGET_SIM2DOF_S = 15e-3


def _fig11_case(t_end: float, dt: float) -> tuple[params.BladeModal, params.RollerDamper, LoadRecord]:
    """The paper's Fig. 11 case: Table 1 blade, m/m0 = 0.02, ωd/ω0 = 0.952, μ = 0.031, synthetic load seed 0."""
    blade = params.paper()
    damper = params.RollerDamper.from_tuning(blade, 0.02, 0.952, 0.031)
    return blade, damper, synthetic_load(t_end, dt, omega0=blade.omega0, Omega=blade.Omega, seed=0)


def best_of(fn, repeat: int) -> float:
    """The shortest wall time (s) of `repeat` calls of `fn`: the least disturbed by other jobs."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def sim2dof(t_end: float = 600.0, dt: float = 0.01, repeat: int = 5, out=print) -> dict[str, float]:
    """Time the Fig. 11 case by the compiled path, CasADi's VM and scipy `solve_ivp` on lambdified SymPy.

    The compiled and VM paths are best-of-`repeat` wall times of `simulate` (after a warm-up run that
    compiles or loads the cache) with the paper's exact sign(θ̇) friction. `solve_ivp` (RK45, rtol 1e-6,
    atol 1e-9, max_step = dt so that it sees every load sample) runs once on the same equations
    lambdified from `derive/`, with the smooth friction tanh(θ̇/ε), ε = 0.01 rad/s: on the exact sign an
    adaptive step size collapses at every stick of the roller (20 s of the Fig. 11 case took > 300 s).
    The compiled path is also timed on that smooth variant, to compare like with like. Returns times (s).
    """
    from scipy.integrate import solve_ivp  # noqa: PLC0415

    from derive import blade_roller  # noqa: PLC0415  (the SymPy baseline needs the derivation)
    from derive.lambdified import xdot  # noqa: PLC0415

    blade, damper, load = _fig11_case(t_end, dt)
    n = round(t_end / dt)
    res = {}
    eps = 1e-2
    runs = {
        "compiled": {"backend": "compiled"},
        "vm": {"backend": "vm"},
        "compiled_smooth": {"backend": "compiled", "friction": "smooth", "eps": eps},
    }
    for key, kw in runs.items():
        ref = simulate(blade, damper, load, **kw)
        if ref.backend != kw["backend"]:
            out(f"warning: {kw['backend']} path unavailable, ran {ref.backend}")
        res[key] = best_of(lambda kw=kw: simulate(blade, damper, load, **kw), repeat)

    spec = next(s for s in blade_roller.models() if s.name == "blade_roller")
    rhs = xdot(spec, "smooth")
    values = params.parameter_values(blade, damper, eps)
    p = np.array([values[s.name] for s in spec.params])
    t0 = time.perf_counter()
    sol = solve_ivp(
        lambda t, x: rhs(x, [np.interp(t, load.t, load.f0)], t, p),
        (0.0, t_end),
        np.zeros(4),
        method="RK45",
        rtol=1e-6,
        atol=1e-9,
        max_step=dt,
        t_eval=load.t,
    )
    res["solve_ivp"] = time.perf_counter() - t0
    q_ivp = sol.y[0]
    q_c = simulate(blade, damper, load, friction="smooth", eps=eps).q

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    out(f"sim2dof: blade_roller, {t_end:g} s at dt = {dt:g} ({n} RK4 steps), machine cores: {cores}")
    out(f"{'path':<40}{'wall time':>12}{'per step':>12}{'vs compiled':>14}")
    names = {
        "compiled": "RK4 compiled C, sign",
        "vm": "RK4 CasADi VM, sign",
        "compiled_smooth": f"RK4 compiled C, tanh eps={eps:g}",
        "solve_ivp": f"solve_ivp RK45 lambdify, tanh ({sol.nfev} RHS)",
    }
    for k, v in res.items():
        out(f"{names[k]:<40}{1e3 * v:>10.2f} ms{1e6 * v / n:>9.3f} us{v / res['compiled']:>13.1f}x")
    verdict = "met" if res["compiled"] <= TARGET_SIM2DOF_S else "NOT met"
    out(f"target: compiled <= {1e3 * TARGET_SIM2DOF_S:g} ms per run: {verdict}")
    out(
        f"smooth variant: max |q_RK4 - q_solve_ivp| = {np.max(np.abs(q_c - q_ivp)):.3e} m "
        f"(std q = {np.std(q_c):.4f} m; RK45's tolerance and its load interpolation differ from RK4's)"
    )
    return res


def _compile_bench(export_dir: Path, build: Path) -> Path:
    """Compile the project's bench driver against an export with `export_c.CFLAGS`."""
    record = json.loads((export_dir / ec.EXPORT_MANIFEST).read_text(encoding="utf-8"))
    name = record["model"]
    src = build / "bench.c"
    src.write_text(ec.render_template("bench.c.in", {"model": name, "upper": name.upper()}), encoding="utf-8")
    exe = build / "bench"
    cc = shlex.split(os.environ.get("CC", "cc"))
    sources = [src, export_dir / f"{name}_model.c", export_dir / f"{name}.c"]
    subprocess.run(
        [*cc, *ec.CFLAGS, "-I", str(export_dir), "-o", str(exe), *map(str, sources), "-lm"],
        check=True,
        capture_output=True,
        text=True,
    )
    return exe


def export_c(n_steps: int = 60000, repeat: int = 5, out: Callable[[str], None] = print) -> dict[str, float]:
    """Measure steps/s of the exported C (double, float) against the Python runtime's compiled path.

    blade_roller on the paper's blade (Table 1) with the Fig. 11 roller (m/m0 = 0.02, ωd/ω0 = 0.952,
    μ = 0.031), a seeded synthetic load of `n_steps` steps at dt = 0.01 s. Both sides take the best of
    `repeat` runs over the whole record: the C inside C (clock_gettime around `{model}_simulate`, built
    with `export_c.CFLAGS`, i.e. -O2), Python around `run_rk4(..., backend="compiled")` (the one-lane kernel of
    `rollersim.optimize.kernel` at -O3, after a warm-up that compiles or loads the cache).

    Returns
    -------
    dict
        ``steps_per_s_python``, ``steps_per_s_c_double``, ``steps_per_s_c_float``, and
        ``rel_diff_double`` (C double vs Python) and ``rel_err_float`` (C float vs C double), both by
        `max_relative_difference`.
    """
    name, dt = "blade_roller", 0.01
    blade, damper, load = _fig11_case(n_steps * dt, dt)
    values = params.parameter_values(blade, damper, eps=1e-3)
    model = load_model(name)
    p = np.array([values[n] for n in model.param_names])
    f0 = load.f0
    x0 = np.zeros(len(model.state_names))

    X_py, used = run_rk4(model, "", x0, f0, 0.0, dt, p, backend="compiled")
    seconds = {f"Python runtime, {used}": best_of(lambda: run_rk4(model, "", x0, f0, 0.0, dt, p), repeat)}
    trajectories = {}
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        np.append(p, dt).astype(np.float64).tofile(tmp / "params.bin")
        np.asarray(f0, dtype=np.float64).tofile(tmp / "load.bin")
        for precision in ec.PRECISIONS:
            build = tmp / f"build-{precision}"
            build.mkdir()
            exe = _compile_bench(ec.export(name, tmp / precision, precision=precision), build)
            run = subprocess.run(
                [
                    str(exe),
                    str(tmp / "params.bin"),
                    str(tmp / "load.bin"),
                    str(n_steps),
                    str(repeat),
                    str(build / "traj.bin"),
                ],
                check=True,
                capture_output=True,
                text=True,
            )
            seconds[f"exported C, {precision}"] = float(run.stdout)
            trajectories[precision] = np.fromfile(build / "traj.bin").reshape(n_steps + 1, -1).T
    rel_double = ec.max_relative_difference(trajectories["double"], X_py)
    rel_float = ec.max_relative_difference(trajectories["float"], trajectories["double"])

    ref = next(iter(seconds.values()))
    out(
        f"bench export-c: {name}, {n_steps} RK4 steps at dt = {dt:g} s, best of {repeat}; "
        f"C: cc {' '.join(ec.CFLAGS)}, timed inside C (clock_gettime over the whole record)"
    )
    out(f"{'path':<28}{'per run':>12}{'steps/s':>14}{'speed-up':>12}")
    for label, s in seconds.items():
        out(f"{label:<28}{1e3 * s:>9.2f} ms{n_steps / s:>14.4g}{ref / s:>11.2f}x")
    out(
        f"max relative difference (per state, to its max |value|): C double vs Python {rel_double:.2e}, "
        f"C float vs C double {rel_float:.2e}"
    )
    sps = [n_steps / s for s in seconds.values()]
    return {
        "steps_per_s_python": sps[0],
        "steps_per_s_c_double": sps[1],
        "steps_per_s_c_float": sps[2],
        "rel_diff_double": rel_double,
        "rel_err_float": rel_float,
    }


def read_load(n_rows: int = 10_000_000, out: Callable[[str], None] = print) -> dict[str, float]:
    """Time both readers of the load CSV format on an `n_rows`-sample file and measure their peak memory.

    A record shaped like a turbine load (t = k·0.01 s, f0 normal around 12.6 kN) is written by
    `rollersim.write_load` (shortest round-trip text, ~29 bytes a sample) to a temporary file. Each
    reader then runs in a fresh process, so that its peak resident memory (``ru_maxrss``, from
    ``os.wait4``) is its own:

    - `rollersim.read_load`: wall time of the call, the lazy import of pandas included; the process's
      peak RSS (interpreter, numpy, scipy and pandas included) and its growth during the call;
    - the exported C simulator (model ``blade``, built with its Makefile): ``--check-load`` with its
      samples to /dev/null, wall time of the process, which includes printing every sample (``%a``).

    Targets of issue 6 for the Python reader: 5 s and 0.5 GB for 10 million samples. The machine's load
    average is printed beside the figures: on a shared machine the wall times grow with it.

    Returns
    -------
    dict
        ``python_s``, ``python_peak_bytes``, ``python_growth_bytes``, ``c_s`` and ``c_peak_bytes``
        (``c_*`` NaN when the export does not build), and ``file_bytes``.
    """
    import sys  # noqa: PLC0415  (local: the rest of this module does not need it)

    from rollersim import loads  # noqa: PLC0415  (this function's name shadows loads.read_load here)

    target_s, target_bytes = 5.0, 0.5e9

    def peak_rss(pid: int) -> int:
        """Peak resident memory (VmHWM, bytes) of a running process so far; 0 where /proc is missing.

        Its own peak, unlike ``ru_maxrss``, which starts at the parent's resident size (vfork, exec).
        """
        try:
            with open(f"/proc/{pid}/status", encoding="ascii") as f:
                return next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmHWM:"))
        except (OSError, StopIteration):
            return 0

    def measured(argv: list[str], stdout) -> tuple[float, float, int]:
        """Run `argv`, its output to the file `stdout`; return its wall and CPU times (s) and peak RSS (B)."""
        t0 = time.perf_counter()
        proc = subprocess.Popen(argv, stdout=stdout, stderr=subprocess.DEVNULL)
        peak = 0
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            peak = max(peak, peak_rss(proc.pid))
            time.sleep(0.01)
        proc.returncode = os.waitstatus_to_exitcode(status)
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} failed with status {proc.returncode}")
        return time.perf_counter() - t0, usage.ru_utime + usage.ru_stime, peak

    script = (
        "import json, sys, time\n"
        "def hwm():\n"
        "    with open('/proc/self/status', encoding='ascii') as f:\n"
        "        return next(int(line.split()[1]) * 1024 for line in f if line.startswith('VmHWM:'))\n"
        "from rollersim.loads import read_load\n"
        "before = hwm()\n"
        "t0, c0 = time.perf_counter(), time.process_time()\n"
        "r = read_load(sys.argv[1])\n"
        "s, cpu = time.perf_counter() - t0, time.process_time() - c0\n"
        "print(json.dumps({'n': int(r.t.size), 's': s, 'cpu': cpu, 'before': before, 'peak': hwm()}))\n"
    )
    res: dict[str, float] = {"c_s": float("nan"), "c_cpu_s": float("nan"), "c_peak_bytes": float("nan")}
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        path = tmp / "load.csv"
        t = 0.01 * np.arange(n_rows)
        f0 = np.random.default_rng(0).normal(12580.0, 593.0, n_rows)
        t_write = time.perf_counter()
        loads.write_load(LoadRecord(t=t, f0=f0, label="bench read-load", synthetic=True), path)
        t_write = time.perf_counter() - t_write
        del t, f0
        res["file_bytes"] = path.stat().st_size
        try:
            folder = ec.export("blade", tmp / "c")
            subprocess.run(["make", "-C", str(folder)], check=True, capture_output=True, text=True)
        except (OSError, subprocess.CalledProcessError) as exc:
            out(f"exported C not measured: its build failed ({exc})")
        else:
            with open(os.devnull, "wb") as devnull:
                c_s, c_cpu, c_peak = measured([str(folder / "blade_sim"), "--check-load", str(path)], devnull)
            res |= {"c_s": c_s, "c_cpu_s": c_cpu, "c_peak_bytes": c_peak}
        with open(tmp / "figures.json", "w+", encoding="utf-8") as sink:
            measured([sys.executable, "-c", script, str(path)], sink)
            sink.seek(0)
            figures = json.load(sink)
    if figures["n"] != n_rows:
        raise RuntimeError(f"read_load read {figures['n']} samples of {n_rows}")
    res |= {
        "python_s": figures["s"],
        "python_cpu_s": figures["cpu"],
        "python_peak_bytes": figures["peak"],
        "python_growth_bytes": figures["peak"] - figures["before"],
    }

    def verdict(value: float, target: float) -> str:
        return "met" if value <= target else "NOT met"

    out(
        f"bench read-load: {n_rows} samples, {res['file_bytes'] / 1e6:.1f} MB CSV (written by write_load in "
        f"{t_write:.1f} s); each reader in a fresh process; load average {os.getloadavg()[0]:.2f} on "
        f"{os.cpu_count()} CPUs (wall times grow with it, CPU times much less); targets for 10 million samples"
    )
    out(f"{'reader':<38}{'wall':>9}{'CPU':>9}{'target':>9}{'':>9}{'peak RSS':>11}{'target':>8}")
    out(
        f"{'rollersim.read_load':<38}{res['python_s']:>7.2f} s{res['python_cpu_s']:>7.2f} s{target_s:>7.1f} s"
        f"{verdict(res['python_s'], target_s):>9}{res['python_peak_bytes'] / 1e9:>8.3f} GB"
        f"{target_bytes / 1e9:>5.1f} GB {verdict(res['python_peak_bytes'], target_bytes)}"
    )
    out(f"{'  grown during the call (samples: 16 B each)':<74}{res['python_growth_bytes'] / 1e9:>8.3f} GB")
    out(
        f"{'exported C, --check-load > /dev/null':<38}{res['c_s']:>7.2f} s{res['c_cpu_s']:>7.2f} s{'':>18}"
        f"{res['c_peak_bytes'] / 1e9:>8.4f} GB"
    )
    return res
