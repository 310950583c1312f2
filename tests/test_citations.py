"""Text a user reads (docstrings, reports, messages) cites public sources, never the project's internal notes."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: An internal note's section ("notes §9", "the notes' §4.3") or its tags ([REC], [CALC], [PAPER?]).
INTERNAL = re.compile(r"notes'?\s*§|\[(?:REC|CALC|PAPER\?)\]")


def test_the_package_cites_no_internal_notes():
    hits = [
        f"{path.relative_to(ROOT)}:{n}: {line.strip()}"
        for path in sorted((ROOT / "rollersim").rglob("*.py"))
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1)
        if INTERNAL.search(line)
    ]
    assert not hits, "\n".join(hits)
