"""``rollersim export-stc``: a linear TMD as an OpenFAST ServoDyn blade StC input file (`rollersim.export.stc`)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from rollersim.cli import options


def register(subparsers) -> None:
    """Add the command to `subparsers`."""
    s = subparsers.add_parser(
        "export-stc",
        help="linear TMD in each blade as an OpenFAST ServoDyn StC input file",
        description="Write a linear tuned mass damper (Den Hartog's tuning unless --freq-ratio and "
        "--damping-ratio are given) as an OpenFAST 4 ServoDyn structural-control input file for blade mounting, "
        "with the ServoDyn lines that switch it on. The stiffness tunes it in operation at the rotor speed.",
    )
    options.add(s, "stc_preset", "mass_ratio", "x0", "x0_origin", "rpm", "tmd_freq_ratio", "damping_ratio")
    options.add(s, "stc_file", "out", out="rollersim-stc")
    s.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Check every option, build the blade and the TMD, write the set; returns the exit status."""
    from dataclasses import replace  # noqa: PLC0415

    from rollersim.blade import params  # noqa: PLC0415
    from rollersim.cli.simulate import check_x0  # noqa: PLC0415
    from rollersim.core.validation import InputError, check_range  # noqa: PLC0415
    from rollersim.export.stc import SERVODYN_LINES, tuned_frequency, write_blade_stc  # noqa: PLC0415

    check_range("--mass-ratio", args.mass_ratio, 0, 1, lo_open=True)
    check_x0(args.x0, args.x0_origin)
    check_range("--rpm", args.rpm, 0, 30, lo_open=True, unit="rpm")
    if (args.freq_ratio is None) != (args.damping_ratio is None):
        raise InputError("--freq-ratio and --damping-ratio go together (neither: Den Hartog's tuning)")
    if args.freq_ratio is not None:
        check_range("--freq-ratio", args.freq_ratio, 0, 2, lo_open=True)
        check_range("--damping-ratio", args.damping_ratio, 0, 1)
    stc_file = args.stc_file
    if Path(stc_file).name != stc_file or not stc_file.endswith(".dat") or stc_file == SERVODYN_LINES:
        raise InputError(f"--stc-file = {stc_file!r}: a plain file name ending in .dat (no folder)")
    Omega = args.rpm * 2 * math.pi / 60
    if args.preset == "nrel5mw":
        blade = params.nrel5mw(x0=args.x0, x0_origin=args.x0_origin, Omega=Omega)
    else:
        blade = replace(params.preset(args.preset, x0=args.x0, x0_origin=args.x0_origin), Omega=Omega)
    if args.freq_ratio is None:
        tmd = params.LinearTMD.from_den_hartog(blade, args.mass_ratio)
    else:
        tmd = params.LinearTMD.from_tuning(blade, args.mass_ratio, args.freq_ratio, args.damping_ratio)
    out = write_blade_stc(args.out, blade, tmd, stc_file=args.stc_file)
    omega_t = tuned_frequency(blade, tmd)
    print(
        f"TMD: m = {tmd.m:.4g} kg, k = {tmd.k:.6g} N/m, c = {tmd.c:.5g} N s/m at x0 = {blade.x0_hub:g} m; "
        f"omega_t = {omega_t:.5g} rad/s ({omega_t / (2 * math.pi):.4g} Hz) at {args.rpm:g} rpm, "
        f"omega_t/omega0 = {omega_t / blade.omega0:.4g}, zeta_t = {tmd.damping_ratio(blade.Omega):.4g}"
    )
    print(f"wrote {out / args.stc_file} and {out / SERVODYN_LINES} (the ServoDyn lines that switch it on)")
    return 0
