"""``rollersim bench WHICH``: a benchmark of `rollersim.bench`, its figures and ratios measured side by side."""

from __future__ import annotations

import argparse
import importlib

from rollersim.cli import options

#: Benchmark name → "module:function" of `rollersim.bench`, the function taking the parsed options it uses.
BENCHMARKS = {
    "sim2dof": "rollersim.bench.sim2dof:sim2dof",
    "export-c": "rollersim.bench.export_c:export_c",
    "read-load": "rollersim.bench.read_load:read_load",
    "loads": "rollersim.bench.loads:loads",
    "optimize": "rollersim.bench.optimize:optimize",
    "turbine": "rollersim.bench.turbine:turbine",
    "paper": "rollersim.bench.paper:paper",
    "cli": "rollersim.bench.cli:cli",
    "first-run": "rollersim.bench.first_run:first_run",
    "design": "rollersim.bench.design:design",
}


def _options(args: argparse.Namespace) -> dict:
    """The keyword arguments of `args.which`'s function."""
    return {
        "sim2dof": {"t_end": options.TMAX if args.tmax is None else args.tmax, "repeat": args.repeat},
        "cli": {"repeat": args.repeat},
        "export-c": {"repeat": args.repeat},
        "read-load": {"n_rows": args.n_rows},
        "paper": {"quick": args.quick, "keep": args.keep},
    }.get(args.which, {"quick": args.quick})


#: Bytes per row of the read-load benchmark: the file (~29, `rollersim.write_load`'s shortest round-trip text) on
#: the temporary folder's disk; in memory t and f0 and the record's copies of them (4 float64).
_READ_LOAD_FILE_BYTES = 29
_READ_LOAD_MEMORY_BYTES = 4 * 8


def _check_numbers(args: argparse.Namespace) -> None:
    """The numbers the benchmark `args.which` takes, named as typed, before it runs."""
    import shutil  # noqa: PLC0415
    import tempfile  # noqa: PLC0415

    from rollersim.core.validation import InputError, check_int, check_memory, check_range  # noqa: PLC0415

    if args.which == "sim2dof" and args.tmax is not None:
        check_range("--tmax", args.tmax, 0, lo_open=True, hi_open=True, unit="s")
    if args.which in ("sim2dof", "export-c", "cli"):
        check_int("--repeat", args.repeat, 1)
    if args.which == "read-load":
        n = check_int("--n-rows", args.n_rows, 2)  # a load needs two samples
        check_memory(f"--n-rows {n}", _READ_LOAD_MEMORY_BYTES * n, "lower --n-rows")
        free = shutil.disk_usage(tempfile.gettempdir()).free
        if _READ_LOAD_FILE_BYTES * n > free:
            raise InputError(
                f"--n-rows {n} writes a file of about {_READ_LOAD_FILE_BYTES * n / 1e9:.3g} GB, and the temporary "
                f"folder {tempfile.gettempdir()} has {free / 1e9:.3g} GB free: lower --n-rows (or set TMPDIR)"
            )


def run(args: argparse.Namespace) -> int:
    """Run the benchmark `args.which`; its figures go to stdout."""
    from rollersim.core.validation import InputError  # noqa: PLC0415

    if args.keep is not None and args.which != "paper":
        raise InputError(f"--keep applies only to `bench paper`, not `bench {args.which}`")
    _check_numbers(args)
    module, func = BENCHMARKS[args.which].split(":")
    getattr(importlib.import_module(module), func)(**_options(args))
    return 0


def register(subparsers) -> None:
    """Add the command to `subparsers`."""
    b = subparsers.add_parser("bench", help="benchmarks, figures and ratios measured side by side in one run")
    options.add(b, "benchmark", benchmark_choices=tuple(BENCHMARKS))
    options.add(b, "tmax", "repeat", "n_rows", "quick", "keep")
    b.set_defaults(run=run)
