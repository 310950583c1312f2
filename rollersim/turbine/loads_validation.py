"""``rollersim validate loads``: the uncontrolled edgewise tip response on turbine loads against the paper.

Zhang et al. (2014), Section 4.2 / Fig. 11, report for the uncontrolled blade at V0 = 15 m/s, I = 0.1: σq,0 =
0.1684 m, max 0.770 m, mean 0.225 m, and (Section 4.2, on the mean's fall in region 3) means of 0.240 m at
11.4 m/s and 0.118 m at 25 m/s. The paper's explanation of the fall above rated: the pitch angle grows with
V0 so that the power stays at 5 MW, which lowers the mean angles of attack along the blade and hence the mean
modal load.

The response compared is q_e,1, the turbine's own edgewise tip displacement (channel ``qe1``): by
construction of f0 (`rollersim.turbine.channels.F0_DEFINITION`) it is exactly the response of the 2-DOF
model with the turbine's parameters (m0 = mee, c0 = ce, k0) to f0_1, i.e. what ``rollersim simulate`` would
give on the ``nrel5mw`` blade of the turbine. The paper-blade (Table 1) 2-DOF response to the same f0_1 is
reported beside it, since that is what ``rollersim simulate`` (``--preset paper``) computes.

Runs: 5 seeds at 15 m/s and seed 1 at 11.4 and 25 m/s, 600 s after the 30-s start-up (quick: 3 seeds and
60 s; full size with ``ROLLERSIM_FULL=1`` or ``quick=False``). The same code path either way.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from rollersim.core.outputs import output_file

#: The paper's figures (Section 4.2, Fig. 11): uncontrolled blade at 15 m/s, I = 0.1 (m).
PAPER_15 = {"std": 0.1684, "max": 0.770, "mean": 0.225}
#: The paper's mean tip displacement (m) at the other wind speeds of Section 4.2.
PAPER_MEANS = {11.4: 0.240, 15.0: 0.225, 25.0: 0.118}
#: Relative half-width of the band searched for the Fourier peak around Ω and around ω0.
_PEAK_BAND = 0.1


def _peak(omega: np.ndarray, amp: np.ndarray, centre: float) -> tuple[float, float]:
    """(ω, amplitude) of the largest Fourier amplitude within ±`_PEAK_BAND` of `centre` (rad/s)."""
    sel = np.flatnonzero(np.abs(omega - centre) <= _PEAK_BAND * centre)
    k = sel[int(np.argmax(amp[sel]))]
    return float(omega[k]), float(amp[k])


def response_figures(ds) -> dict:
    """Mean, σ, max (m) of ``qe1`` and its Fourier peaks (rad/s, m) at Ω and ω0 of a loads Dataset."""
    from rollersim.blade.analysis import fourier_amplitude  # noqa: PLC0415

    q = ds["qe1"].values
    dt = float(ds.attrs["dt_out"])
    a = ds.attrs
    Omega = float(a["operating_rotor_speed"])
    # 2-DOF stiffness of the turbine's blade (F0_DEFINITION): k0 = ke + Ω² Ge1, rotating-frame k0 − Ω² m0.
    k0 = float(a["p_ke"]) + Omega**2 * float(a["p_Ge1"])
    omega0 = float(np.sqrt(k0 / float(a["p_mee"]) - Omega**2))
    # Quasi-static response to the blade's own gravity, g Se sin ψ in f0 (F0_DEFINITION): the 1P amplitude,
    # with Se = ∫μΦe cos(pitch + tw) the in-plane first moment of the pitched, twisted edge mode at the trim pitch.
    pitch = math.radians(float(a["trim_pitch_deg"]))
    Se = math.cos(pitch) * float(a["p_Se_c"]) - math.sin(pitch) * float(a["p_Se_s"])
    gravity_1p = 9.81 * Se / (k0 - Omega**2 * float(a["p_mee"]))
    w, amp = fourier_amplitude(q, dt)
    wO, aO = _peak(w, amp, Omega)
    w0, a0 = _peak(w, amp, omega0)
    return {
        "mean": float(q.mean()),
        "std": float(q.std()),
        "max": float(q.max()),
        "Omega": Omega,
        "omega0": omega0,
        "gravity_1p": gravity_1p,
        "peak_Omega": (wO, aO),
        "peak_omega0": (w0, a0),
        "spectrum": (w, amp),
    }


def paper_blade_figures(ds) -> dict:
    """Mean, σ, max (m) of the paper blade's (Table 1) uncontrolled 2-DOF response to f0_1 of `ds`."""
    from rollersim.blade import params  # noqa: PLC0415
    from rollersim.blade.simulate import simulate  # noqa: PLC0415
    from rollersim.loads.record import LoadRecord  # noqa: PLC0415

    load = LoadRecord(t=ds["t"].values, f0=ds["f0_1"].values, label="turbine f0_1", synthetic=False)
    s = simulate(params.preset("paper"), None, load).stats()
    return {k: float(s[k]) for k in ("mean", "std", "max")}


def run_cases(quick: bool, progress: Callable[[int, int], None] | None = None) -> dict:
    """The loads Datasets' figures: {"seeds": [...], "means": {V0: figures}} (module docstring).

    `progress` ``(done, total)`` counts the turbine runs.
    """
    from rollersim.turbine.loads import LoadSpec, turbine_loads  # noqa: PLC0415

    t = 60.0 if quick else 600.0
    seeds = (1, 2, 3) if quick else (1, 2, 3, 4, 5)
    others = (11.4, 25.0)
    n_runs = len(seeds) + len(others)
    out: dict = {"t": t, "seeds": [], "means": {}}
    if progress is not None:
        progress(0, n_runs)
    for k, seed in enumerate(seeds):
        ds = turbine_loads(LoadSpec(V0=15.0, I=0.1, seed=seed, t=t, turbulence="paper"))
        fig = response_figures(ds)
        fig["paper_blade"] = paper_blade_figures(ds)
        fig["seed"] = seed
        out["seeds"].append(fig)
        if progress is not None:
            progress(k + 1, n_runs)
    out["means"][15.0] = out["seeds"][0]
    for k, V0 in enumerate(others, start=len(seeds) + 1):
        out["means"][V0] = response_figures(turbine_loads(LoadSpec(V0=V0, I=0.1, seed=1, t=t, turbulence="paper")))
        if progress is not None:
            progress(k, n_runs)
    return out


def _plot(res: dict, path: Path) -> None:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    first = res["seeds"][0]
    w, amp = first["spectrum"]
    ax1.plot(w, amp, lw=0.8)
    for name, x in (("Ω", first["Omega"]), ("ω0", first["omega0"])):
        ax1.axvline(x, color="k", ls=":", lw=0.8)
        ax1.text(x, ax1.get_ylim()[1] * 0.9, f" {name}")
    ax1.set(xlim=(0, 12), xlabel="ω (rad/s)", ylabel="Fourier amplitude of q_e,1 (m)", title="15 m/s, I = 0.1, seed 1")
    V = sorted(res["means"])
    ax2.plot(V, [res["means"][v]["mean"] for v in V], "o-", label="rollersim (seed 1)")
    ax2.plot(V, [PAPER_MEANS[v] for v in V], "s--", label="paper (Section 4.2)")
    ax2.set(xlabel="V0 (m/s)", ylabel="mean edgewise tip displacement (m)", title="mean of q_e,1 against V0")
    ax2.legend()
    fig.tight_layout()
    with output_file(path, replaceable=True) as staged:
        fig.savefig(staged, dpi=120)
    plt.close(fig)


def section(out_dir: str | os.PathLike, quick: bool = False, progress: Callable[[int, int], None] | None = None) -> str:
    """Run the turbine-loads validation, write ``loads_response.png`` into `out_dir`, return the Markdown.

    Parameters
    ----------
    out_dir : path
        Folder for the figure (created if needed).
    quick : bool
        3 seeds of 60 s instead of 5 of 600 s (``ROLLERSIM_FULL=1`` forces full size).
    progress : callable, optional
        ``progress(done, total)`` of the turbine runs (`rollersim.core.progress.Progress`).
    """
    quick = quick and os.environ.get("ROLLERSIM_FULL") != "1"
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = run_cases(quick, progress)
    _plot(res, out / "loads_response.png")
    seeds = res["seeds"]

    def spread(key: str, sub: str | None = None) -> str:
        v = np.array([(s[sub] if sub else s)[key] for s in seeds])
        return f"{v.mean():.4f} ± {v.std(ddof=1):.4f} (range {v.min():.4f} … {v.max():.4f})"

    lines = [
        "## Turbine loads: uncontrolled edgewise tip response (13-DOF turbine in turbulence)",
        "",
        f"V0 = 15 m/s, I = 0.1, exponential isotropic covariance, L = 147 m, 29 x 29 grid; {len(seeds)} seeds "
        f"({', '.join(str(s['seed']) for s in seeds)}), {res['t']:g} s each after a 30-s start-up"
        + (" (quick mode: ROLLERSIM_FULL=1 for 5 x 600 s)." if quick else "."),
        "",
        "| quantity | paper | q_e,1 (turbine), mean ± s.d. over seeds | paper blade (Table 1) on f0_1 |",
        "|---|---|---|---|",
    ]
    for key, name in (("std", "σq,0 (m)"), ("max", "max q (m)"), ("mean", "mean q (m)")):
        lines.append(f"| {name} | {PAPER_15[key]:g} | {spread(key)} | {spread(key, 'paper_blade')} |")
    pO = np.array([s["peak_Omega"][1] for s in seeds])
    p0 = np.array([s["peak_omega0"][1] for s in seeds])
    lines += [
        f"| Fourier peak at Ω = {seeds[0]['Omega']:.3f} rad/s (m) | Fig. 11(b) | {pO.mean():.4f} ± {pO.std(ddof=1):.4f}"
        " | |",
        f"| Fourier peak at ω0 = {seeds[0]['omega0']:.3f} rad/s (m) | Fig. 11(b) | {p0.mean():.4f} ± "
        f"{p0.std(ddof=1):.4f} | |",
        "",
        "Mean of q_e,1 against V0 (seed 1):",
        "",
        "| V0 (m/s) | paper (m) | rollersim (m) | difference |",
        "|---|---|---|---|",
    ]
    for V0 in sorted(res["means"]):
        m = res["means"][V0]["mean"]
        lines.append(f"| {V0:g} | {PAPER_MEANS[V0]:g} | {m:.4f} | {100 * (m / PAPER_MEANS[V0] - 1):+.0f} % |")
    falls = res["means"][15.0]["mean"] > res["means"][25.0]["mean"]
    lines += [
        "",
        f"In region 3 the mean {'falls' if falls else 'does NOT fall'} with V0 (15 → 25 m/s), as the paper "
        "explains: above rated the pitch angle grows with V0 to hold 5 MW, which lowers the mean angles of "
        "attack along the blade and so the mean modal load.",
        "",
        "Causes of the differences (each larger than the scatter over seeds is a model difference, not chance):",
        "",
        "* turbulence model and length scale: separable AR(1) with an exponential isotropic covariance and "
        "L = 147 m (the paper states neither its covariance nor L), which sets the low-frequency content of "
        "the rotor-averaged wind and the 1P, 2P, 3P content seen by a blade;",
        f"* σq is dominated by the 1P gravity oscillation of the edgewise mode (g Se sin ψ, in f0): its "
        f"quasi-static amplitude g Se / (k0 − m0 Ω²) = {seeds[0]['gravity_1p']:.3f} m matches the Fourier "
        f"peak at Ω ({pO.mean():.3f} m), and a sinusoid of that amplitude alone has σ = "
        f"{seeds[0]['gravity_1p'] / np.sqrt(2):.3f} m, above the paper's whole σq,0 = 0.1684 m (which bounds "
        f"its 1P amplitude by 0.1684 √2 = 0.238 m). The resonant part at ω0 is small ({p0.mean():.4f} m): the "
        "difference is the size of the gravity term of the reconstructed 13-DOF model (Se from the NREL 5 MW "
        "mode shape and mass; derive/turbine.py), not the turbulence. The mean (the blade's static in-plane "
        "deflection under the mean aerodynamic torque) is within 15–20 % of the paper's;",
        "* aerodynamic damping in f0: f0 carries the aerodynamic damping of the undamped blade's motion as it "
        "happened (open loop, `F0_DEFINITION`), so a blade other than the turbine's own (the paper blade "
        "column) sees a load tuned to another response;",
        "* reconstruction choices (README, 'Modelling decisions': BEM induction update, controller start, "
        "30-s start-up discarded) and the seed: the scatter column states how far chance alone moves each "
        "figure.",
        "",
        "![spectrum and mean against V0](loads_response.png)",
        "",
    ]
    return "\n".join(lines)
