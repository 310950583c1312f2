"""``rollersim loads``: the 13-DOF turbine in turbulence, its edgewise modal loads f0_1..3 and channels to NetCDF.

``--out DIR`` is a folder, as every command's, written as one set: ``DIR/loads.nc`` (`FILE`). The 0.1 form
``--out FILE.nc`` still writes that one file, with a deprecation line (`rollersim.cli.options.old_out_file`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rollersim.cli import options

#: The file the ``--out`` folder holds: the loads (`rollersim.turbine.loads`), which ``simulate --load`` reads.
FILE = "loads.nc"


def run(args: argparse.Namespace) -> int:
    """Run the turbine, write its loads and print their statistics."""
    from rollersim.cli.simulate import check_wind_file  # noqa: PLC0415
    from rollersim.core.progress import Progress  # noqa: PLC0415
    from rollersim.turbine.loads import DEFAULT_I, DEFAULT_SEED, DEFAULT_V0, LoadSpec, write_loads  # noqa: PLC0415

    if args.wind is not None:
        given = (("--V0", args.V0), ("--ti", args.ti), ("--seed", args.seed), ("--shear", args.shear))
        check_wind_file(args.wind, given=[o for o, v in given if v is not None])
    spec = LoadSpec(
        V0=DEFAULT_V0 if args.V0 is None else args.V0,
        I=DEFAULT_I if args.ti is None else args.ti,
        seed=DEFAULT_SEED if args.seed is None else args.seed,
        t=options.TMAX if args.tmax is None else args.tmax,
        dt=options.DT if args.dt is None else args.dt,
        t_settle=args.t_settle,
        L=args.L,
        covariance=args.covariance,
        turbulence=args.turbulence or "iec",
        shear=args.shear,
        wind_file=args.wind,
    )
    if options.old_out_file(args.out, FILE):
        with Progress("turbine") as report:
            path = write_loads(spec, args.out, progress=report, backend=args.backend)
    else:
        path = _write_folder(spec, args)
    import xarray as xr  # noqa: PLC0415

    with xr.open_dataset(path, engine="scipy", decode_times=False) as ds:
        print(f"{ds.attrs['label']}: {ds.attrs['wind']}, region {ds.attrs['region']}  [{ds.attrs['backend']}]")
        for name in ("RotSpeed", "BldPitch1", "qe1", "f0_1", "f0_2", "f0_3"):
            v = ds[name].values
            print(f"  {name:>9} [{ds[name].attrs['units']}]: mean {v.mean():.5g}, std {v.std():.4g}, max {v.max():.5g}")
        print(
            "  f0 part: variable f0 = f0_1 is the whole f0 (the default of every path; f0aero_1..3 the aerodynamic "
            "part, --f0-part aero); simulate/sweep/optimize --load on this file default to the consistent "
            "reduced model (--reduced-model consistent)"
        )
        print(f"wrote {path} ({ds.sizes['t']} samples, t = {float(ds.t[0]):g} … {float(ds.t[-1]):g} s)")
    return 0


def _write_folder(spec, args: argparse.Namespace) -> Path:
    """Run the turbine of `spec` into the folder ``--out`` (`FILE`), one transaction entered before the run."""
    from rollersim.core.outputs import OutputSet  # noqa: PLC0415
    from rollersim.core.progress import Progress  # noqa: PLC0415
    from rollersim.turbine.loads import _BYTES_PER_SAMPLE, turbine_loads  # noqa: PLC0415  (write_loads' estimate)

    n_samples = spec.t / spec.dt + 1
    with OutputSet(args.out, command="loads", expected_bytes=int(_BYTES_PER_SAMPLE * n_samples)) as out:
        with Progress("turbine") as report:
            ds = turbine_loads(spec, progress=report, backend=args.backend)
        ds.to_netcdf(out.path(FILE), engine="scipy")
    return Path(args.out) / FILE


def register(subparsers) -> None:
    """Add the command to `subparsers`."""
    ld = subparsers.add_parser("loads", help="the 13-DOF turbine in turbulence: edgewise modal loads f0_1..3 to NetCDF")
    options.add(ld, "V0", "ti", "seed", "turbulence", "shear", "wind_file", "tmax", "dt", "t_settle", "L")
    options.add(ld, "covariance", "backend", "out", out="rollersim-loads", out_holds=FILE)
    ld.set_defaults(run=run)
