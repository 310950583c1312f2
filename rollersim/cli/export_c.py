"""``rollersim export-c``: a generated model as a standalone C99 package (`rollersim.export.c_package`)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rollersim.cli import options


def register(subparsers) -> None:
    """Add the command to `subparsers`, for ``rollersim --help``; it parses its own options (`main`)."""
    subparsers.add_parser("export-c", help="standalone C99 package of a model", add_help=False)


def _reexport_command(directory: Path) -> str:
    """Spell the command that remakes the export in `directory`, as far as its export.json tells."""
    from rollersim.export.c_package import EXPORT_MANIFEST  # noqa: PLC0415

    try:
        record = json.loads((directory / EXPORT_MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        record = None
    if isinstance(record, dict) and all(isinstance(record.get(k), str) for k in ("model", "precision", "variant")):
        options = [f"--model {record['model']}"]
        options += ["--float"] if record["precision"] == "float" else []
        options += [f"--variant {record['variant']}"] if record["variant"] else []
    else:  # no record, or one edited into another shape: the user fills in the model
        options = ["--model MODEL"]
    return " ".join(["rollersim export-c", *options, f"--out {directory}"])


def parser() -> argparse.ArgumentParser:
    """The command's own parser (it parses its options itself, `rollersim.cli.app.RAW_COMMANDS`)."""
    ap = argparse.ArgumentParser(
        prog="rollersim export-c", description="Export a generated model as a standalone C99 package."
    )
    options.add(ap, "model", "out", "float", "variant", "check", out_default_text="out/export-c/MODEL[-float]")
    return ap


def main(argv: list[str] | None = None) -> int:
    """``rollersim export-c --model M [--out DIR] [--float] [--variant V]`` or ``--check DIR``."""
    from rollersim.core.validation import UserError  # noqa: PLC0415
    from rollersim.export.c_package import check_export, export  # noqa: PLC0415

    ap = parser()
    args = ap.parse_args(argv)
    if args.check is not None:
        args.check = Path(args.check)
        if args.model or args.out or args.float or args.variant:
            ap.error("--check DIR takes no other option")
        problems = check_export(args.check)
        for p in problems:
            print(f"{args.check}: {p}")
        if problems:
            print(f"{args.check}: stale; re-export with `{_reexport_command(args.check)}`")
            return 1
        print(f"{args.check}: up to date")
        return 0
    if not args.model:
        ap.error("--model is required (or --check DIR)")
    precision = "float" if args.float else "double"
    try:
        out = export(args.model, args.out, precision=precision, variant=args.variant, report=print)
    except UserError as exc:
        print(f"rollersim export-c: error: {exc}", file=sys.stderr)
        return 2
    print(f"exported {args.model} ({precision}) to {out}: build with `make -C {out}`; see its README.md")
    return 0
