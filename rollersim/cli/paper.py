"""``rollersim paper``: the paper's studies and their report (`rollersim.studies.paper.run`).

`register(subparsers)` adds the subcommand with ``set_defaults(run=callable(args) -> int)``, the convention of
`rollersim.cli.app`.
"""

from __future__ import annotations

import argparse
import sys

from rollersim.cli import options


def register(subparsers) -> None:
    """Add ``paper`` to the CLI's subparsers."""
    from rollersim.studies import STUDIES  # noqa: PLC0415  (standard library only at import)

    p = subparsers.add_parser(
        "paper", help="every study of the paper's Sections 4.1-4.3: figures and a report beside the paper's numbers"
    )
    options.add(p, "out", "quick", "presets", "only", out="rollersim-paper", only_choices=[k for k, _ in STUDIES])
    p.set_defaults(run=run_paper)


def run_paper(args: argparse.Namespace) -> int:
    """Run the studies; print where the report is and the headline numbers."""
    from rollersim.studies.common import PRESETS  # noqa: PLC0415
    from rollersim.studies.paper import run  # noqa: PLC0415

    presets = tuple(dict.fromkeys(args.preset)) if args.preset else PRESETS
    only = tuple(dict.fromkeys(args.only)) if args.only else None
    results = run(args.out, quick=args.quick, presets=presets, only=only, progress=True)
    print(f"report: {args.out}/report.md ({sum(len(r.figures) for r in results)} figures)")
    for r in results:
        print(f"  {r.key}: {len(r.comparisons)} numbers beside the paper's, {r.seconds:.1f} s", file=sys.stdout)
    return 0
