"""``rollersim validate turbine``: the system-level validation of the coupled NREL 5 MW model, a report section.

`section` writes ``campbell.png``, ``operating_curve.png``, ``frequencies.csv``, ``operating_curve.csv`` and
``operating_curve_comparison.csv``
into the report's folder (staged by ``rollersim validate`` as one `rollersim.core.outputs.OutputSet`) and returns
the Markdown, which holds:

* the natural frequencies of the linearised 13-DOF model, parked and at 12.1 rpm, against Jonkman et al.
  (2009, Table 9-1), and the Campbell diagram (`rollersim.turbine.linear`: multiblade coordinates,
  azimuth-averaged);
* the steady operating curve 3–25 m/s from **time simulations of the coupled model** (structure, BEM,
  baseline controller) in steady wind: each run starts at the rigid rotor's steady operating point, settles
  for `T_SETTLE_CURVE` seconds and is averaged over the following `T_MEAN_CURVE` seconds; the channels are
  OpenFAST's (`rollersim.turbine.channels`). The region-3 points are checked against rated power 5 MW ± 2 %
  and 12.1 rpm ± 1 % (Jonkman et al. 2009, Table 1-1), and every point is compared, with its difference, with
  the published curves of ``rollersim/data/nrel5mw_operating_curve.csv`` (`reference_curve`: the report's
  Fig. 9-1 data as NREL/turbine-models publishes them, and two public OpenFAST steady curves of welib), the
  controller region with the region the reference's generator speed and pitch put DISCON's torque law in;
* the rotor-only BEM Cp, Ct against ``Cp_Ct_Cq.NREL5MW.txt`` when that reference file is at hand.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from rollersim.core.outputs import output_file, write_csv_rows
from rollersim.turbine import linear, validate_aeroelastic

#: Wind speeds of the operating curve (m/s), and of the quick variant.
WIND_SPEEDS = tuple(float(v) for v in range(3, 26))
WIND_SPEEDS_QUICK = (5.0, 9.0, 11.0, 15.0, 20.0, 25.0)
#: Settling time before averaging (s): the PI pitch loop (0.6 rad/s natural frequency, ζ 0.7) and the
#: rotor-speed lag in region 2 (J Ω/(∂Q/∂Ω) ≈ 10 s) settle in it from the trimmed start.
T_SETTLE_CURVE = 60.0
T_MEAN_CURVE = 30.0
T_SETTLE_QUICK, T_MEAN_QUICK = 30.0, 10.0
#: Rated power and speed with their tolerances (issue 7).
RATED_POWER_KW, RATED_POWER_TOL = 5000.0, 0.02
RATED_RPM, RATED_RPM_TOL = 12.1, 0.01
#: The published steady curves (module docstring; sources in the file's header).
REFERENCE_CSV = "nrel5mw_operating_curve.csv"
CURVE_CHANNELS = (
    "RotSpeed",
    "GenSpeed",
    "BldPitch1",
    "GenPwr",
    "GenTq",
    "RotThrust",
    "RtAeroFxh",
    "RtAeroMxh",
    "OoPDefl1",
    "IPDefl1",
    "TTDspFA",
    "TTDspSS",
)
_REFERENCE_FILE = "Cp_Ct_Cq.NREL5MW.txt"


def operating_curve(
    wind_speeds=WIND_SPEEDS,
    *,
    t_settle: float = T_SETTLE_CURVE,
    t_mean: float = T_MEAN_CURVE,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict]:
    """Mean channels of steady-wind time simulations of the coupled turbine13, one row per wind speed.

    Rows hold ``V0`` and the mean of each `CURVE_CHANNELS` channel over [t_settle, t_settle + t_mean], with
    ``region`` and the steady-BEM trim (``trim_rpm``, ``trim_pitch_deg``), and ``control_region``, the region of
    the torque law at the mean generator speed and pitch (`discon_region`); a wind speed the controller does
    not operate at (below cut-in) gets ``region = "-"`` and NaN channels. `progress` ``(done, total)`` counts
    the wind speeds.
    """
    from rollersim.core.validation import InputError  # noqa: PLC0415
    from rollersim.turbine.coupled import build  # noqa: PLC0415  (the time loop only for the operating curve)
    from rollersim.turbine.run import run  # noqa: PLC0415

    rows = []
    if progress is not None:
        progress(0, len(wind_speeds))
    for k, V in enumerate(wind_speeds):
        try:
            c = build(V)
        except InputError:
            rows.append({"V0": V, "region": "-", **dict.fromkeys(CURVE_CHANNELS, math.nan)})
        else:
            res = run(c, t_mean, t_settle=t_settle)
            row = {"V0": V, "region": c.op.region, "trim_rpm": c.op.rotor_speed * 30 / math.pi}
            row["trim_pitch_deg"] = math.degrees(c.op.pitch)
            row |= {n: float(np.mean(res[n])) for n in CURVE_CHANNELS}
            row["control_region"] = discon_region(row["GenSpeed"], row["BldPitch1"], c.controller)
            rows.append(row)
        if progress is not None:  # a skipped speed counts too: the report reaches 100 %
            progress(k + 1, len(wind_speeds))
    return rows


def rated_check(rows: list[dict]) -> list[str]:
    """Region-3 rows outside 5 MW ± 2 % or 12.1 rpm ± 1 %, as messages (empty: all pass)."""
    bad = []
    for r in rows:
        if r.get("region") != "3":
            continue
        if abs(r["GenPwr"] / RATED_POWER_KW - 1) > RATED_POWER_TOL:
            bad.append(f"V0 = {r['V0']:g} m/s: GenPwr = {r['GenPwr']:.1f} kW outside 5000 kW ± 2 %")
        if abs(r["RotSpeed"] / RATED_RPM - 1) > RATED_RPM_TOL:
            bad.append(f"V0 = {r['V0']:g} m/s: RotSpeed = {r['RotSpeed']:.3f} rpm outside 12.1 rpm ± 1 %")
    return bad


def reference_curve() -> dict[float, dict[str, float]]:
    """The published steady curves of `REFERENCE_CSV`, V0 (m/s) → column → value (NaN where not published)."""
    from importlib import resources  # noqa: PLC0415

    text = (resources.files("rollersim") / "data" / REFERENCE_CSV).read_text(encoding="utf-8")
    lines = [line for line in text.splitlines() if line and not line.startswith("#")]
    out = {}
    for row in csv.DictReader(lines):
        values = {k: float(v) if v != "" else math.nan for k, v in row.items()}
        out[values.pop("V0")] = values
    return out


def discon_region(gen_rpm: float, pitch_deg: float, controller=None) -> str:
    """The region of DISCON's torque law at a steady generator speed (rpm) and pitch (deg): 1, 1½, 2, 2½ or 3.

    The boundaries are the controller's (`rollersim.turbine.control.Baseline`: VS_CtInSp, VS_Rgn2Sp, the region
    2 → 2½ transition speed, VS_RtGnSp, and VS_Rgn3MP for the pitch), as DISCON.f90 tests them.
    """
    from rollersim.turbine.control import Baseline  # noqa: PLC0415

    c = controller or Baseline()
    w = gen_rpm * math.pi / 30
    if w >= c.rated_gen_speed or math.radians(pitch_deg) >= c.region3_min_pitch:
        return "3"
    if w <= c.cut_in_speed:
        return "1"
    if w < c.region2_start:
        return "1½"
    return "2" if w < c.transition_speed else "2½"


def _rel(ours: float, ref: float) -> str:
    if not (math.isfinite(ours) and math.isfinite(ref)) or ref == 0:
        return "-"
    return f"{100 * (ours / ref - 1):+.1f} %"


def curve_comparison(rows: list[dict], reference: dict | None = None) -> list[dict]:
    """Each simulated row against the published curves: our value, the reference's and the difference.

    Returns one dict per wind speed of `rows` that the reference lists: ``V0``, ``region`` and ``region_of23``
    (DISCON's region at the OpenFAST curve's generator speed and pitch), and for each quantity ``q`` the keys
    ``q`` (ours), ``q_ref`` and the difference ``d_q`` (relative for power, speed and thrust, in degrees for
    pitch): ``power_report`` (GenPwr against the report's Fig. 9-1 data), ``power_of23``, ``rpm_of23``,
    ``rpm_of20``, ``pitch_of23``, ``pitch_of20``, ``thrust_report`` (RotThrust).
    """
    reference = reference_curve() if reference is None else reference
    out = []
    for r in rows:
        ref = reference.get(r["V0"])
        if ref is None or r.get("region") == "-":
            continue
        row = {"V0": r["V0"], "region": r.get("control_region", r["region"])}
        row["region_of23"] = discon_region(ref["of23_gen_rpm"], ref["of23_pitch_deg"])
        pairs = {
            "power_report": ("GenPwr", "report_power_kW"),
            "power_of23": ("GenPwr", "of23_power_kW"),
            "power_of20": ("GenPwr", "of20_power_kW"),
            "rpm_of23": ("RotSpeed", "of23_rpm"),
            "rpm_of20": ("RotSpeed", "of20_rpm"),
            "pitch_of23": ("BldPitch1", "of23_pitch_deg"),
            "pitch_of20": ("BldPitch1", "of20_pitch_deg"),
            "thrust_report": ("RotThrust", "report_thrust_kN"),
        }
        for key, (ours_name, ref_name) in pairs.items():
            ours, value = r[ours_name], ref[ref_name]
            row[key], row[key + "_ref"] = ours, value
            if key.startswith("pitch"):
                row["d_" + key] = ours - value
            else:
                row["d_" + key] = ours / value - 1 if value else math.nan
        out.append(row)
    return out


def _comparison_lines(cmp: list[dict]) -> list[str]:
    lines = [
        "| V0 (m/s) | region (ours / OpenFAST 23) | GenPwr kW (ours / report / Δ) | GenPwr (OpenFAST 23 / Δ; 20 / Δ) "
        "| RotSpeed rpm (ours / OF 23 / Δ; OF 20 / Δ) | pitch deg (ours / OF 23 / Δ; OF 20 / Δ) "
        "| RotThrust kN (ours / report / Δ) |",
        "|---|---|---|---|---|---|---|",
    ]

    def cell(c: dict, key: str, fmt: str) -> str:
        ours, ref = c[key], c[key + "_ref"]
        diff = f"{c['d_' + key]:+.2f}" if key.startswith("pitch") else _rel(ours, ref)
        return f"{ref:{fmt}} / {diff}"

    lines += [
        f"| {c['V0']:g} | {c['region']} / {c['region_of23']} "
        f"| {c['power_report']:.1f} / {cell(c, 'power_report', '.1f')} "
        f"| {cell(c, 'power_of23', '.1f')}; {cell(c, 'power_of20', '.1f')} "
        f"| {c['rpm_of23']:.3f} / {cell(c, 'rpm_of23', '.3f')}; {cell(c, 'rpm_of20', '.3f')} "
        f"| {c['pitch_of23']:.2f} / {cell(c, 'pitch_of23', '.2f')}; {cell(c, 'pitch_of20', '.2f')} "
        f"| {c['thrust_report']:.0f} / {cell(c, 'thrust_report', '.0f')} |"
        for c in cmp
    ]
    return lines


#: Wind speeds of the pitch-sensitivity table (m/s), region 3, and of the quick variant.
SENSITIVITY_SPEEDS = tuple(float(v) for v in range(12, 26))
SENSITIVITY_SPEEDS_QUICK = (12.0, 15.0, 20.0, 25.0)
#: Jonkman et al. (2009), Sec. 7.4: the pitch sensitivity of aerodynamic power at zero pitch (W/rad), from
#: which DISCON's PC_KP and PC_KI follow (KP = 2 I Ω0 ζ ωn/(N (−dP/dθ(0))), ζ = 0.7, ωn = 0.6 rad/s).
REPORT_DPDTHETA0 = -25.52e6
#: Pitch step of the central differences (rad, 0.01°): the torque is smooth in pitch on that scale (linear
#: polars between table points a degree or more apart), and the rounding of 1e-16 relative torque stays 1e-9.
_DTHETA = math.radians(0.01)


def pitch_sensitivity(speeds=SENSITIVITY_SPEEDS) -> dict:
    """∂P/∂θ of the rigid rotor (deck's precone and tilt) at the region-3 trim, frozen wake and steady.

    At each wind speed: rated rotor speed and torque (`Baseline`), the trim pitch of the steady BEM, then the
    aerodynamic power's derivative in collective pitch (central differences of ±`_DTHETA`) with the induction
    a, a' frozen at the trim (the in-loop loads of `BEM.loads_function`: how a pitch step acts before the wake
    responds, as the report's FAST linearisation with frozen wake) and with the induction re-solved (steady).
    The frozen-wake values are fitted by a line in pitch, ∂P/∂θ = s0 (1 + θ/θ_K) (the report's Sec. 7.4 form;
    NaN for fewer than two speeds).

    Returns
    -------
    dict
        ``rows`` (``V0``, ``pitch_deg``, ``frozen``, ``steady``: W/rad), ``fit_dpdtheta0`` (W/rad) and
        ``fit_theta_k_deg``, with the report's `REPORT_DPDTHETA0` and DISCON's PC_KK (``theta_k_deg``).
    """
    from rollersim.turbine.airfoils import nrel5mw_aero  # noqa: PLC0415
    from rollersim.turbine.bem import BEM  # noqa: PLC0415
    from rollersim.turbine.control import Baseline  # noqa: PLC0415
    from rollersim.turbine.structure import nrel5mw_turbine  # noqa: PLC0415

    deck, c = nrel5mw_turbine(), Baseline()
    cone, tilt = math.radians(deck.cone_deg), math.radians(deck.tilt_deg)
    bem = BEM(nrel5mw_aero())
    loads = bem.loads_function(1)
    Om, torque = c.ref_speed / c.gear_ratio, c.gear_ratio * c.rated_torque
    cc = math.cos(cone)
    vy = Om * bem.r * cc  # BEM.steady's azimuth-averaged precone and tilt
    rows = []
    for V in speeds:
        theta = bem.trim_pitch(V, Om, torque, cone=cone, tilt=tilt)
        trim = bem.steady(V, Om, theta, cone=cone, tilt=tilt)
        vx = np.full(bem.n, V * math.cos(tilt) * cc)

        def frozen(th: float, trim=trim, vx=vx) -> float:
            _, p_t, _ = loads(trim.a, trim.ap, vx, vy, vx, vy, th)
            return bem.blade.n_blades * cc * float(np.sum(bem.weights * bem.r * np.asarray(p_t).ravel())) * Om

        def steady(th: float, V=V) -> float:
            return float(bem.steady(V, Om, th, cone=cone, tilt=tilt).power)

        d = _DTHETA
        rows.append(
            {
                "V0": V,
                "pitch_deg": math.degrees(theta),
                "frozen": (frozen(theta + d) - frozen(theta - d)) / (2 * d),
                "steady": (steady(theta + d) - steady(theta - d)) / (2 * d),
            }
        )
    th = np.array([math.radians(r["pitch_deg"]) for r in rows])
    slope, s0 = np.polyfit(th, [r["frozen"] for r in rows], 1) if len(rows) > 1 else (math.nan, math.nan)
    return {
        "rows": rows,
        "fit_dpdtheta0": float(s0),
        "fit_theta_k_deg": math.degrees(s0 / slope),
        "report_dpdtheta0": REPORT_DPDTHETA0,
        "theta_k_deg": math.degrees(c.theta_k),
    }


def _sensitivity_lines(sens: dict) -> list[str]:
    lines = [
        "### Pitch sensitivity of aerodynamic power in region 3",
        "",
        "Rigid rotor with the deck's precone and tilt at 12.1 rpm and rated torque, steady BEM trim. ∂P/∂θ with "
        "the wake frozen (the induction held at the trim: what the speed loop meets in its first seconds, and "
        "what the report's gain schedule was fitted to) and steady (induction re-solved). The model's time loop "
        "re-solves the induction within a few steps (`rollersim.turbine.bem`), so the speed loop meets the "
        "steady value, about 30 % below the frozen one at 15 m/s: the PI loop runs slower and less damped than "
        "Jonkman's 0.6 rad/s, ζ = 0.7 design until dynamic inflow is modelled.",
        "",
        "| V0 (m/s) | trim pitch (deg) | ∂P/∂θ frozen wake (MW/rad) | ∂P/∂θ steady (MW/rad) |",
        "|---|---|---|---|",
    ]
    lines += [
        f"| {r['V0']:g} | {r['pitch_deg']:.2f} | {r['frozen'] / 1e6:.2f} | {r['steady'] / 1e6:.2f} |"
        for r in sens["rows"]
    ]
    lines += [
        "",
        f"Line through the frozen-wake values, ∂P/∂θ = s0 (1 + θ/θ_K): s0 = {sens['fit_dpdtheta0'] / 1e6:.2f} MW/rad, "
        f"θ_K = {sens['fit_theta_k_deg']:.2f}°; the report's (Jonkman et al. 2009, Sec. 7.4) "
        f"{sens['report_dpdtheta0'] / 1e6:.2f} MW/rad and DISCON's PC_KK {sens['theta_k_deg']:.3f}°.",
        "",
    ]
    return lines


def _fmt(v, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, str):
        return v
    return f"{v:.{digits}g}"



def _plot_campbell(path: Path, rpm: np.ndarray, curves: dict) -> None:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, ax = plt.subplots(figsize=(8, 6))
    # One colour per coordinate group, points only: near crossings (flap and edge whirl at 12 rpm) the
    # energy-based labels of two strongly coupled modes can swap, which lines would turn into jumps.
    groups: dict[str, list] = {}
    for label, f in curves.items():
        base = label.rstrip("0123456789 ")
        groups.setdefault(base, []).append(f)
    for base, fs in groups.items():
        pts = [(r, v) for f in fs for r, v in zip(rpm, f, strict=True) if np.isfinite(v) and v < 3.0]
        if pts:
            ax.plot(*zip(*pts, strict=True), "o", ms=4, label=base)
    for k in (1, 3, 6):
        ax.plot(rpm, k * rpm / 60, "k--", lw=0.7)
        ax.annotate(f"{k}P", (rpm[-1], k * rpm[-1] / 60), fontsize=8)
    ax.set_xlabel("rotor speed (rpm)")
    ax.set_ylabel("frequency (Hz)")
    ax.set_ylim(0, 3)
    ax.set_title("Campbell diagram, linearised turbine13 (MBC, azimuth-averaged)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    with output_file(path, replaceable=True) as staged:
        fig.savefig(staged, dpi=120)
    plt.close(fig)


def _plot_curve(path: Path, rows: list[dict]) -> None:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    V = np.array([r["V0"] for r in rows])
    fig, axes = plt.subplots(3, 2, figsize=(10, 9), sharex=True)
    panels = [
        ("RotSpeed", "rotor speed (rpm)"),
        ("BldPitch1", "pitch (deg)"),
        ("GenPwr", "electrical power (kW)"),
        # Like for like: the aerodynamic thrust against OpenFAST's RtAeroFxh. The shaft force RotThrust also
        # carries about 94 kN of rotor weight along the tilted shaft; the table compares it with the report's.
        ("RtAeroFxh", "aerodynamic thrust RtAeroFxh (kN)"),
        ("OoPDefl1", "blade 1 out-of-plane tip (m)"),
        ("TTDspFA", "tower-top fore-aft (m)"),
    ]
    scale = {"RtAeroFxh": 1e-3}  # N to kN, the reference's unit
    for ax, (name, label) in zip(axes.flat, panels, strict=True):
        ax.plot(V, [scale.get(name, 1.0) * r[name] for r in rows], "o-", ms=3, label="coupled time simulation")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    ref = reference_curve()
    ref_V = np.array(sorted(ref))
    for ax, col, label in (
        (axes[0, 0], "of23_rpm", "OpenFAST, welib 2023"),
        (axes[0, 0], "of20_rpm", "OpenFAST, welib 2020"),
        (axes[0, 1], "of23_pitch_deg", "OpenFAST, welib 2023"),
        (axes[0, 1], "of20_pitch_deg", "OpenFAST, welib 2020"),
        (axes[1, 0], "report_power_kW", "Jonkman et al. 2009 (NREL/turbine-models)"),
        (axes[1, 0], "of23_power_kW", "OpenFAST, welib 2023"),
        (axes[1, 1], "of23_aero_thrust_kN", "OpenFAST, welib 2023"),
        (axes[1, 1], "of20_aero_thrust_kN", "OpenFAST, welib 2020"),
    ):
        values = [ref[v].get(col, math.nan) for v in ref_V]
        ax.plot(ref_V, values, "s" if "23" in col else "x", ms=4, label=label)
    for ax in axes.flat[:4]:
        ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("wind speed (m/s)")
    fig.tight_layout()
    with output_file(path, replaceable=True) as staged:
        fig.savefig(staged, dpi=120)
    plt.close(fig)


def _bem_section(reference: Path | None) -> list[str]:
    from rollersim.turbine.airfoils import nrel5mw_aero  # noqa: PLC0415
    from rollersim.turbine.bem import BEM, compare_with_table, read_performance_table  # noqa: PLC0415
    from rollersim.turbine.structure import nrel5mw_turbine  # noqa: PLC0415

    candidates = [reference / _REFERENCE_FILE] if reference is not None else []
    candidates.append(Path(__file__).resolve().parents[3] / "shared" / "data" / "nrel5mw" / _REFERENCE_FILE)
    path = next((p for p in candidates if p.is_file()), None)
    lines = ["### Rotor-only BEM against Cp_Ct_Cq.NREL5MW.txt", ""]
    if path is None:
        return [*lines, f"Reference file {_REFERENCE_FILE} not found (give `--reference DIR`); section skipped.", ""]
    # ROSCO's table comes from CCBlade with the deck's precone and tilt: compare with them.
    deck = nrel5mw_turbine()
    cmp = compare_with_table(
        BEM(nrel5mw_aero()),
        read_performance_table(path),
        cone=math.radians(deck.cone_deg),
        tilt=math.radians(deck.tilt_deg),
    )
    d_cp, tsr_cp, pitch_cp = cmp["max_d_cp"]
    d_ct, tsr_ct, pitch_ct = cmp["max_d_ct"]
    return [
        *lines,
        f"Over λ 4–12 and pitch 0–10° (table {path.name}; precone {deck.cone_deg:g}°, tilt {deck.tilt_deg:g}°): "
        f"largest |ΔCp| = {abs(d_cp):.4f} at λ = {tsr_cp:g}, "
        f"β = {pitch_cp:g}°; largest |ΔCt| = {abs(d_ct):.4f} at λ = {tsr_ct:g}, β = {pitch_ct:g}°. "
        f"Cp max {cmp['cp_max'][0]:.4f} (table {cmp['table_cp_max'][0]:.4f}).",
        "",
    ]


def section(
    out_dir,
    *,
    quick: bool = False,
    progress: Callable[[int, int], None] | None = None,
    reference: Path | None = None,
) -> str:
    """Write the section's plots and tables into the folder `out_dir`; return its Markdown (module docstring)."""
    out_dir = Path(out_dir)
    freq = linear.frequency_table()
    rpm, curves = linear.campbell(rpm=np.arange(0.0, 14.01, 2.0 if quick else 1.0))
    speeds = WIND_SPEEDS_QUICK if quick else WIND_SPEEDS
    t_settle, t_mean = (T_SETTLE_QUICK, T_MEAN_QUICK) if quick else (T_SETTLE_CURVE, T_MEAN_CURVE)
    rows = operating_curve(speeds, t_settle=t_settle, t_mean=t_mean, progress=progress)
    failures = rated_check(rows)
    lines = ["## The coupled NREL 5 MW turbine (turbine13)", ""]
    lines += [
        "### Natural frequencies of the linearised 13-DOF model",
        "",
        linear.__doc__.split("\n\n")[1].replace("\n", " "),
        "",
    ]
    lines += ["| mode | parked (Hz) | 12.1 rpm (Hz) | ζ at 12.1 rpm | published (Hz) | parked vs published | source |"]
    lines += ["|---|---|---|---|---|---|---|"]
    for r in freq:
        if (r["f_0"] or 0) > 3 and (r["f_1"] or 0) > 3:
            continue
        diff = "-" if r["difference"] is None else f"{100 * r['difference']:+.1f} %"
        lines.append(
            f"| {r['mode']} | {_fmt(r['f_0'])} | {_fmt(r['f_1'])} | {_fmt(r['zeta_1'], 3)} "
            f"| {_fmt(r['reference'])} | {diff} | {r['source']} |"
        )
    lines += ["", "![Campbell diagram](campbell.png)", ""]
    lines += ["### Steady operating curve (coupled time simulations in steady wind)", ""]
    lines += [
        f"Each wind speed: start at the steady operating point of the rigid rotor, {t_settle:g} s of settling, "
        f"then the mean over {t_mean:g} s (dt = 0.01 s). Channels as OpenFAST defines them.",
        "",
        "| V0 (m/s) | region | " + " | ".join(CURVE_CHANNELS) + " |",
        "|---" * (len(CURVE_CHANNELS) + 2) + "|",
    ]
    for r in rows:
        lines.append(f"| {r['V0']:g} | {r['region']} | " + " | ".join(_fmt(r[n]) for n in CURVE_CHANNELS) + " |")
    lines += [
        "",
        "Against the published curves (`rollersim/data/nrel5mw_operating_curve.csv`, sources in its header): the "
        "report's Fig. 9-1 data (Jonkman et al. 2009, NREL/TP-500-38060, as NREL/turbine-models publishes them: "
        "electrical power and RotThrust) and two OpenFAST steady curves with the baseline DISCON controller "
        "(ebranlard/welib: OF 23, flexible onshore turbine with AeroDyn 15's unsteady airfoils, dynamic inflow "
        "and tower potential flow; OF 20, inputs unpublished). Region: DISCON's torque-law region at the mean "
        "generator speed and pitch (VS_CtInSp, VS_Rgn2Sp, the 2 → 2½ transition, VS_RtGnSp, VS_Rgn3MP). Δ is "
        "ours minus the reference.",
        "",
    ]
    lines += _comparison_lines(curve_comparison(rows))
    verdict = "all region-3 points within 5 MW ± 2 % and 12.1 rpm ± 1 %" if not failures else "; ".join(failures)
    lines += ["", f"Rated check: {verdict}.", "", "![Operating curve](operating_curve.png)", ""]
    lines += _sensitivity_lines(pitch_sensitivity(SENSITIVITY_SPEEDS_QUICK if quick else SENSITIVITY_SPEEDS))
    lines += validate_aeroelastic.section(out_dir, quick=quick)
    lines += _bem_section(reference)
    _plot_campbell(out_dir / "campbell.png", rpm, curves)
    _plot_curve(out_dir / "operating_curve.png", rows)
    write_csv_rows(out_dir / "frequencies.csv", freq)
    write_csv_rows(out_dir / "operating_curve.csv", rows)
    write_csv_rows(out_dir / "operating_curve_comparison.csv", curve_comparison(rows))
    return "\n".join(lines) + "\n"
