"""``rollersim loads``: the 13-DOF turbine in turbulence, its edgewise modal loads f0_1..3 and channels to NetCDF."""

from __future__ import annotations

import argparse

from rollersim.cli import options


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
    with Progress("turbine") as report:
        write_loads(spec, args.out, progress=report, backend=args.backend)
    import xarray as xr  # noqa: PLC0415

    with xr.open_dataset(args.out, engine="scipy", decode_times=False) as ds:
        print(f"{ds.attrs['label']}: {ds.attrs['wind']}, region {ds.attrs['region']}  [{ds.attrs['backend']}]")
        for name in ("RotSpeed", "BldPitch1", "qe1", "f0_1", "f0_2", "f0_3"):
            v = ds[name].values
            print(f"  {name:>9} [{ds[name].attrs['units']}]: mean {v.mean():.5g}, std {v.std():.4g}, max {v.max():.5g}")
        print(
            "  f0 part: variable f0 = f0_1 is the whole f0 (the default of every path; f0aero_1..3 the aerodynamic "
            "part, --f0-part aero); simulate/sweep/optimize --load on this file default to the consistent "
            "reduced model (--reduced-model consistent)"
        )
        print(f"wrote {args.out} ({ds.sizes['t']} samples, t = {float(ds.t[0]):g} … {float(ds.t[-1]):g} s)")
    return 0


def register(subparsers) -> None:
    """Add the command to `subparsers`."""
    ld = subparsers.add_parser("loads", help="the 13-DOF turbine in turbulence: edgewise modal loads f0_1..3 to NetCDF")
    options.add(ld, "V0", "ti", "seed", "turbulence", "shear", "wind_file", "tmax", "dt", "t_settle", "L")
    options.add(ld, "covariance", "backend", "out_file", out_file="loads.nc")
    ld.set_defaults(run=run)
