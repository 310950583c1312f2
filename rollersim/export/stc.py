"""A linear TMD as an OpenFAST ServoDyn structural-control (StC) input file for blade mounting.

`write_blade_stc` writes two files: the StC input file (OpenFAST 4 format, StrucCtrl.f90's `StC_ReadInputFile`
order and names) and ``ServoDyn_StC.txt``, the lines of the ServoDyn input file's STRUCTURAL CONTROL section
that mount it in every blade (``NumBStC = 1``, ``BStCfiles``). `read_stc` reads an StC file back with
NREL's openfast-io.

The frame (OpenFAST docs, ServoDyn StC input, "Blade StC"; ServoDyn.f90 passes the blade root's
orientation, ElastoDyn's pitched blade frame j1, j2, j3 = xb, yb, zb): the StC sits at StC_P_Z from the blade
root along the pitch axis zb, in the pitched, untwisted blade axes, and moves with the blade's deflection at
that station. yb is edgewise (toward the trailing edge at zero twist, in the rotor plane at zero pitch): the
damper is the Y DOF (StC_DOF_MODE = 1, StC_Y_DOF = True). The 2-DOF model moves its mass along the section's
edgewise axis in the rotor plane; at the twist of a blade's outer half (≈ 2° at x0 = 45 m on the NREL 5 MW) the
two directions differ by cos(twist) − 1 ≈ 1e-3.

The stiffness. OpenFAST's StC equation of the Y DOF (StrucCtrl.f90, `StC_CalcContStateDeriv`) is
ÿ = (ω_x² + ω_z² − K/M) y − (C/M) ẏ + …, ω the StC frame's angular velocity in its own axes: the rotor's
spin Ω about the shaft, which for an unpitched blade lies in the xb–zb plane, so ω_x² + ω_z² = Ω² and the
spring is softened by M Ω². rollersim's ``blade_tmd`` model has the same softening from its kinetic energy
(½ m Ω² z², derive/blade_roller.py). So StC_Y_K is the spring k of `rollersim.blade.params.LinearTMD` itself,
k = m (ωt² + Ω²), which tunes the damper to ωt in operation at Ω; at rest it would vibrate at √(k/m). The
file's comments give both, ωt from the generated model linearised at rest with the blade held
(`tuned_frequency`). At pitch β the softening is Ω² (1 − sin²β cos²(precone)), 3 % less of Ω² at 10° pitch:
a shift of ωt under 0.1 % for the NREL 5 MW's edgewise TMD.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rollersim.blade.params import BladeModal, LinearTMD, parameter_values
from rollersim.core.artefacts import load_model
from rollersim.core.outputs import OutputSet
from rollersim.core.validation import InputError

#: Name of the file with the ServoDyn lines.
SERVODYN_LINES = "ServoDyn_StC.txt"
#: Default name of the StC input file.
STC_FILE = "Blade_StC.dat"
_RULE = "-" * 79


def tuned_frequency(blade: BladeModal, tmd: LinearTMD) -> float:
    """The TMD's own frequency in operation (rad/s): ``blade_tmd`` linearised at rest, the blade held (q = 0).

    √(−(∂f_z/∂z) / M_zz) of the generated M q̈ = f at x = 0, zero load, t = 0 and gravity off (gravity only
    forces the mass once a revolution): √(k/m − Ω²), the softening coming out of the model's energies.
    """
    import casadi as ca  # noqa: PLC0415

    model = load_model("blade_tmd")
    values = parameter_values(blade, tmd, None) | {"g": 0.0}
    p = np.array([values[name] for name in model.param_names])
    f, M = model.function("f"), model.function("M")
    x = ca.SX.sym("x", f.size1_in(0))
    jac = ca.Function("stiffness", [x], [ca.jacobian(f(x, 0.0, 0.0, p), x)])
    iz = model.state_names.index("z")
    stiffness = -float(np.asarray(jac(np.zeros(f.size1_in(0))))[iz, iz])
    mass = float(np.asarray(M(np.zeros(f.size1_in(0)), 0.0, p))[iz, iz])
    if stiffness <= 0:
        raise InputError(
            f"damper.k = {tmd.k:.4g} N/m does not outlast the centrifugal softening m Ω² = "
            f"{tmd.m * blade.Omega**2:.4g} N/m at Ω = {blade.Omega:.4g} rad/s"
        )
    return math.sqrt(stiffness / mass)


def stc_values(blade: BladeModal, tmd: LinearTMD) -> dict[str, object]:
    """The StC input file's values by OpenFAST name (SI units) for `tmd` at the blade's x0.

    Stops at ± half the chord at x0 (± 1 m without a planform) but inactive (StC_*_KS = StC_*_CS = 0): the
    linear model has none. The X and Z DOFs are off; their masses repeat StC_Y_M because StrucCtrl.f90 divides
    by every DOF's mass whether it is on or not.
    """
    stroke = 0.5 * blade.chord if blade.chord is not None else 1.0
    z_root = blade.x0_hub - blade.hub_radius
    values: dict[str, object] = {
        "Echo": False,
        "StC_DOF_MODE": 1,
        "StC_X_DOF": False,
        "StC_Y_DOF": True,
        "StC_Z_DOF": False,
        "StC_P_X": 0.0,
        "StC_P_Y": 0.0,
        "StC_P_Z": z_root,
        "StC_X_DSP": 0.0,
        "StC_Y_DSP": 0.0,
        "StC_Z_DSP": 0.0,
        "StC_Z_PreLd": '"none"',
        "StC_X_PSP": 0.0,
        "StC_X_NSP": 0.0,
        "StC_Y_PSP": stroke,
        "StC_Y_NSP": -stroke,
        "StC_Z_PSP": 0.0,
        "StC_Z_NSP": 0.0,
        "StC_X_M": tmd.m,
        "StC_Y_M": tmd.m,
        "StC_Z_M": tmd.m,
        "StC_Omni_M": 0.0,
        "StC_X_K": 0.0,
        "StC_Y_K": tmd.k,
        "StC_Z_K": 0.0,
        "StC_X_C": 0.0,
        "StC_Y_C": tmd.c,
        "StC_Z_C": 0.0,
    }
    values |= dict.fromkeys(("StC_X_KS", "StC_Y_KS", "StC_Z_KS", "StC_X_CS", "StC_Y_CS", "StC_Z_CS"), 0.0)
    values |= {"Use_F_TBL": False, "NKInpSt": 0, "StC_CMODE": 0, "StC_CChan": 0, "StC_SA_MODE": 1}
    values |= dict.fromkeys(
        ("StC_X_C_HIGH", "StC_X_C_LOW", "StC_Y_C_HIGH", "StC_Y_C_LOW", "StC_Z_C_HIGH", "StC_Z_C_LOW"), 0.0
    )
    values |= dict.fromkeys(("StC_X_C_BRAKE", "StC_Y_C_BRAKE", "StC_Z_C_BRAKE"), 0.0)
    # TLCD and prescribed-force entries are read whatever the DOF mode: OpenFAST's example values, unused.
    for axis in ("X", "Y"):
        values |= {
            f"L_{axis}": 7.9325,
            f"B_{axis}": 6.5929,
            f"area_{axis}": 2.0217,
            f"area_ratio_{axis}": 0.913,
            f"headLossCoeff_{axis}": 2.5265,
            f"rho_{axis}": 1000.0,
        }
    values |= {"PrescribedForcesCoordSys": 1, "PrescribedForcesFile": '"unused"'}
    return values


#: Descriptions of the value lines (OpenFAST's, shortened), in file order, with the sections before them.
_LAYOUT: tuple[tuple[str, str], ...] = (
    ("#", "SIMULATION CONTROL"),
    ("Echo", "Echo input data to <RootName>.ech (flag)"),
    ("#", "StC DEGREES OF FREEDOM"),
    ("StC_DOF_MODE", "DOF mode (switch) {0: none; 1: StC_X_DOF, StC_Y_DOF, StC_Z_DOF independent; 2: XY omni; ...}"),
    ("StC_X_DOF", "DOF on or off for StC X (flag): flapwise xb, off"),
    ("StC_Y_DOF", "DOF on or off for StC Y (flag): edgewise yb, the tuned mass damper"),
    ("StC_Z_DOF", "DOF on or off for StC Z (flag): along the pitch axis zb, off"),
    ("#", "StC LOCATION"),
    ("StC_P_X", "At rest X position of StC (m)"),
    ("StC_P_Y", "At rest Y position of StC (m)"),
    ("StC_P_Z", "At rest Z position of StC (m): x0 from the hub centre minus the hub radius"),
    ("#", "StC INITIAL CONDITIONS"),
    ("StC_X_DSP", "StC X initial displacement (m) [relative to at rest position]"),
    ("StC_Y_DSP", "StC Y initial displacement (m) [relative to at rest position]"),
    ("StC_Z_DSP", "StC Z initial displacement (m) [relative to at rest position]"),
    ("StC_Z_PreLd", 'StC Z pre-load (N) {"gravity" to offset for gravity load; "none" or 0 to turn off}'),
    ("#", "StC CONFIGURATION"),
    ("StC_X_PSP", "Positive stop position (maximum X mass displacement) (m)"),
    ("StC_X_NSP", "Negative stop position (minimum X mass displacement) (m)"),
    ("StC_Y_PSP", "Positive stop position (maximum Y mass displacement) (m): half the chord at x0"),
    ("StC_Y_NSP", "Negative stop position (minimum Y mass displacement) (m)"),
    ("StC_Z_PSP", "Positive stop position (maximum Z mass displacement) (m)"),
    ("StC_Z_NSP", "Negative stop position (minimum Z mass displacement) (m)"),
    ("#", "StC MASS, STIFFNESS, & DAMPING"),
    ("StC_X_M", "StC X mass (kg) [X DOF off: repeats StC_Y_M, StrucCtrl divides by it]"),
    ("StC_Y_M", "StC Y mass (kg)"),
    ("StC_Z_M", "StC Z mass (kg) [Z DOF off: repeats StC_Y_M, StrucCtrl divides by it]"),
    ("StC_Omni_M", "StC omni mass (kg) [used only when StC_DOF_MODE=2 or 3]"),
    ("StC_X_K", "StC X stiffness (N/m)"),
    ("StC_Y_K", "StC Y stiffness (N/m): the spring itself; OpenFAST subtracts M Omega^2 (see the section line)"),
    ("StC_Z_K", "StC Z stiffness (N/m)"),
    ("StC_X_C", "StC X damping (N/(m/s))"),
    ("StC_Y_C", "StC Y damping (N/(m/s))"),
    ("StC_Z_C", "StC Z damping (N/(m/s))"),
    ("StC_X_KS", "Stop spring X stiffness (N/m)"),
    ("StC_Y_KS", "Stop spring Y stiffness (N/m): 0, the stops are inactive"),
    ("StC_Z_KS", "Stop spring Z stiffness (N/m)"),
    ("StC_X_CS", "Stop spring X damping (N/(m/s))"),
    ("StC_Y_CS", "Stop spring Y damping (N/(m/s))"),
    ("StC_Z_CS", "Stop spring Z damping (N/(m/s))"),
    ("#", "StC USER-DEFINED SPRING FORCES"),
    ("Use_F_TBL", "Use spring force from user-defined table (flag)"),
    ("NKInpSt", "Number of spring force input stations"),
    ("#TABLE", "StC SPRING FORCES TABLE"),
    ("#", "StructCtrl CONTROL"),
    ("StC_CMODE", "Control mode (switch) {0: none; 1: semi-active; 4: Simulink; 5: Bladed DLL}"),
    ("StC_CChan", "Control channel group (1:10) for stiffness and damping [used only when StC_CMODE=4 or 5]"),
    ("StC_SA_MODE", "Semi-active control mode {1: velocity-based ground hook control; ...} (-)"),
    ("StC_X_C_HIGH", "StC X high damping for ground hook control"),
    ("StC_X_C_LOW", "StC X low damping for ground hook control"),
    ("StC_Y_C_HIGH", "StC Y high damping for ground hook control"),
    ("StC_Y_C_LOW", "StC Y low damping for ground hook control"),
    ("StC_Z_C_HIGH", "StC Z high damping for ground hook control"),
    ("StC_Z_C_LOW", "StC Z low damping for ground hook control"),
    ("StC_X_C_BRAKE", "StC X high damping for braking the StC (should be zero)"),
    ("StC_Y_C_BRAKE", "StC Y high damping for braking the StC (should be zero)"),
    ("StC_Z_C_BRAKE", "StC Z high damping for braking the StC (should be zero)"),
    ("#", "TLCD"),
    *(
        (f"{name}_{axis}", f"{axis} TLCD {what} (unused)")
        for axis in ("X", "Y")
        for name, what in (
            ("L", "total length (m)"),
            ("B", "horizontal length (m)"),
            ("area", "cross-sectional area of vertical column (m^2)"),
            ("area_ratio", "cross-sectional area ratio (-)"),
            ("headLossCoeff", "head loss coeff (-)"),
            ("rho", "liquid density (kg/m^3)"),
        )
    ),
    ("#", "PRESCRIBED TIME SERIES"),
    ("PrescribedForcesCoordSys", "Prescribed forces are in global or local coordinates (switch) {1: global; 2: local}"),
    ("PrescribedForcesFile", "Time series force and moment (7 columns of time, FX, FY, FZ, MX, MY, MZ)"),
)


def _format(value: object) -> str:
    if isinstance(value, bool):
        return "True" if value else "False"
    if isinstance(value, float):
        return f"{value:.10g}"
    return str(value)


def stc_text(blade: BladeModal, tmd: LinearTMD) -> str:
    """The StC input file for `tmd` at the blade's x0 (`stc_values`), with the frame and the tuning in comments.

    The comments sit where both OpenFAST and openfast-io skip text: the title line and the section lines.
    """
    values = stc_values(blade, tmd)
    omega_t = tuned_frequency(blade, tmd)
    Omega = blade.Omega
    hz = 1 / (2 * math.pi)
    notes = {
        "StC DEGREES OF FREEDOM": "[blade StC: pitched, untwisted blade axes xb, yb, zb of the root, moved with "
        "the blade's deflection at StC_P_Z; Y = yb is edgewise, toward the trailing edge]",
        "StC LOCATION": "[relative to the blade root, in the pitched blade axes: on the pitch axis, "
        f"x0 = {blade.x0_hub:g} m from the hub centre]",
        "StC CONFIGURATION": "[stops inactive: StC_*_KS = StC_*_CS = 0]",
        "StC MASS, STIFFNESS, & DAMPING": f"[in operation at Omega = {Omega:.6g} rad/s OpenFAST softens StC_Y_K by "
        f"M Omega^2 = {tmd.m * Omega**2:.6g} N/m (omega_x^2 + omega_z^2 of the StC frame), as the kinetic energy "
        "of rollersim's blade_tmd model does: StC_Y_K = M (omega_t^2 + Omega^2) tunes the damper to omega_t = "
        f"{omega_t:.6g} rad/s = {omega_t * hz:.6g} Hz in operation ({math.sqrt(tmd.k / tmd.m) * hz:.6g} Hz at rest); "
        f"StC_Y_C = 2 zeta_t M omega_t, zeta_t = {tmd.c / (2 * tmd.m * omega_t):.6g}]",
        "TLCD": "[unused: StC_DOF_MODE = 1]",
        "PRESCRIBED TIME SERIES": "[unused: StC_DOF_MODE = 1]",
    }
    tuning = tmd.notes.get("tuning", "given")
    mass_ratio = tmd.m / blade.m0
    title = (
        f"rollersim: linear TMD in each blade, edgewise, m = {tmd.m:.6g} kg (m/m0 = {mass_ratio:.4g}) at x0 = "
        f"{blade.x0_hub:g} m, {tuning} tuning, omega_t = {omega_t:.6g} rad/s in operation at Omega = "
        f"{Omega:.6g} rad/s ({blade.name} blade)"
    )
    lines = ["------- STRUCTURAL CONTROL (StC) INPUT FILE ----------------------------", title]
    for name, description in _LAYOUT:
        if name == "#":
            head = f"---------------------- {description} "
            note = f" {notes[description]}" if description in notes else ""
            lines.append(f"{head}{'-' * max(3, 79 - len(head))}{note}")
        elif name == "#TABLE":
            head = f"---------------------- {description} "
            lines.append(f"{head}{'-' * max(3, 79 - len(head))} [not used: Use_F_TBL = False]")
            lines.append("    X                F_X               Y              F_Y              Z              F_Z")
            lines.append("   (m)               (N)              (m)             (N)             (m)             (N)")
        else:
            lines.append(f"{_format(values[name]):>14}   {name:<13} - {description}")
    lines.append(_RULE)
    return "\n".join(lines) + "\n"


def servodyn_text(stc_file: str) -> str:
    """The ServoDyn input file's STRUCTURAL CONTROL lines that mount `stc_file` in every blade (OpenFAST 4).

    The file name is relative to the ServoDyn input file, as OpenFAST reads it; CompServo = 1 in the .fst.
    """
    return (
        "\n".join(
            [
                "! Replace the NumBStC and BStCfiles lines of the ServoDyn input file's STRUCTURAL CONTROL section",
                "! with these (the StC file's path is relative to the ServoDyn file; CompServo = 1 in the .fst).",
                "---------------------- STRUCTURAL CONTROL --------------------------------------",
                "1             NumBStC      - Number of blade structural controllers (integer)",
                f'"{stc_file}"    BStCfiles    - Name of the files for blade structural controllers (quoted strings) '
                "[unused when NumBStC==0]",
            ]
        )
        + "\n"
    )


def write_blade_stc(out: str | Path, blade: BladeModal, tmd: LinearTMD, *, stc_file: str = STC_FILE) -> Path:
    """Write the StC file and ``ServoDyn_StC.txt`` into the folder `out` (one transaction); returns the folder.

    Parameters
    ----------
    out : path
        Output folder (`rollersim.core.outputs.OutputSet`).
    blade : BladeModal
        The blade at its rotor speed, with the damper position x0.
    tmd : LinearTMD
        The damper.
    stc_file : str
        Name of the StC file, a plain file name ending in ``.dat``.
    """
    if Path(stc_file).name != stc_file or not stc_file.endswith(".dat") or stc_file == SERVODYN_LINES:
        raise InputError(f"stc_file = {stc_file!r}: a plain file name ending in .dat (no folder)")
    text = stc_text(blade, tmd)  # every check before the target is touched
    with OutputSet(out, command="export-stc") as outputs:
        outputs.path(stc_file).write_text(text, encoding="utf-8", newline="\n")
        outputs.path(SERVODYN_LINES).write_text(servodyn_text(stc_file), encoding="utf-8", newline="\n")
    return Path(out)


def read_stc(path: str | Path) -> dict:
    """An StC input file's values by OpenFAST name, read by openfast-io's ServoDyn StC reader."""
    from openfast_io.FAST_reader import InputReader_OpenFAST  # noqa: PLC0415  (heavy import, on demand)

    path = Path(path)
    reader = InputReader_OpenFAST()
    reader.FAST_directory = str(path.parent)
    reader.fst_vt = {"Fst": {"ServoFile": "ServoDyn.dat"}}  # read_StC resolves StC files beside the ServoDyn file
    return reader.read_StC(path.name)
