"""``rollersim loads``: the 13-DOF turbine in turbulence, its edgewise modal loads f0_1..3 and channels to NetCDF."""

from __future__ import annotations

import argparse

from rollersim.core.progress import Progress


def run(args: argparse.Namespace) -> int:
    """Run the turbine, write its loads and print their statistics."""
    from rollersim.cli.simulate import check_wind_file  # noqa: PLC0415
    from rollersim.turbine.loads import DEFAULT_I, DEFAULT_SEED, DEFAULT_V0, LoadSpec, write_loads  # noqa: PLC0415

    if args.wind is not None:
        given = (("--V0", args.V0), ("--I", args.I), ("--seed", args.seed), ("--shear", args.shear))
        check_wind_file(args.wind, given=[o for o, v in given if v is not None])
    spec = LoadSpec(
        V0=DEFAULT_V0 if args.V0 is None else args.V0,
        I=DEFAULT_I if args.I is None else args.I,
        seed=DEFAULT_SEED if args.seed is None else args.seed,
        t=args.t,
        dt=args.dt,
        t_settle=args.t_settle,
        L=args.L,
        covariance=args.covariance,
        turbulence=args.turbulence,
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
    ld.add_argument("--V0", type=float, default=None, help="mean hub-height wind speed (m/s; default 15)")
    ld.add_argument("--I", type=float, default=None, help="turbulence intensity sigma_u/V0 (-; default 0.1)")
    ld.add_argument("--seed", type=int, default=None, help="turbulence seed (default 1)")
    ld.add_argument(
        "--turbulence",
        choices=("iec", "paper"),
        default="iec",
        help="'iec' (default: IEC 61400-1 Ed. 3 Kaimal field of u, v, w with shear) or 'paper' (the paper's "
        "AR(1) field)",
    )
    ld.add_argument(
        "--shear", type=float, default=None, help="power-law shear exponent, --turbulence iec (default 0.2)"
    )
    ld.add_argument("--wind", default=None, help="a TurbSim .bts file instead of a generated field (sets V0)")
    ld.add_argument("--t", type=float, default=600.0, help="length of the record (s), after the start-up")
    ld.add_argument("--dt", type=float, default=0.01, help="RK4 time step and sample interval (s)")
    ld.add_argument("--t-settle", type=float, default=None, help="start-up simulated and discarded (s; default 30)")
    ld.add_argument("--L", type=float, default=None, help="integral length scale (m; default 147), --turbulence paper")
    ld.add_argument(
        "--covariance", choices=("exponential", "von_karman"), default="exponential", help="--turbulence paper"
    )
    ld.add_argument("--backend", choices=("compiled", "vm"), default="compiled")
    ld.add_argument("--out", default="loads.nc", help="NetCDF file to write")
    ld.set_defaults(run=run)
