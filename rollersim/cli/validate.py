"""``rollersim validate [SECTION ...]``: the validation report (Markdown and plots) against models and references."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rollersim.cli import options

#: Sections of `rollersim validate`: name → "module:function", the function taking (out_dir, quick, progress)
#: and returning its Markdown, having written its plots into out_dir; progress counts its runs.
_VALIDATION_SECTIONS = {
    "turbine": "rollersim.turbine.validate:section",
    "wind": "rollersim.wind.validation:section",
    "loads": "rollersim.turbine.loads_validation:section",
}


def run(args: argparse.Namespace) -> int:
    """Write the report of the sections asked for (all by default)."""
    import importlib  # noqa: PLC0415

    from rollersim.core.outputs import OutputSet  # noqa: PLC0415
    from rollersim.core.progress import Progress  # noqa: PLC0415
    from rollersim.core.validation import InputError  # noqa: PLC0415

    names = args.sections or list(_VALIDATION_SECTIONS)
    unknown = [n for n in names if n not in _VALIDATION_SECTIONS]
    if unknown:
        raise InputError(
            f"validate: unknown section(s) {', '.join(unknown)}; allowed: {', '.join(_VALIDATION_SECTIONS)}"
        )
    with OutputSet(args.out, command="validate") as out:
        parts = ["# rollersim validation report", ""]
        for name in names:
            module, func = _VALIDATION_SECTIONS[name].split(":")
            print(f"validating {name} ...", file=sys.stderr, flush=True)
            section = getattr(importlib.import_module(module), func)
            with Progress(f"validate {name}", unit="run") as report:
                parts.append(section(out.folder, quick=args.quick, progress=report))
        out.path("report.md").write_text("\n".join(parts) + "\n", encoding="utf-8")
    print(f"wrote {Path(args.out) / 'report.md'} and its plots")
    return 0


def register(subparsers) -> None:
    """Add the command to `subparsers`."""
    v = subparsers.add_parser("validate", help="validation report (Markdown and plots) against models and references")
    options.add(v, "sections", "out", "quick", out="rollersim-validate")
    v.set_defaults(run=run)
