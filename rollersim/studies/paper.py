"""``rollersim paper``: every study of Sections 4.1–4.3 in one run, and the report beside the paper's numbers.

`run` calls the studies in `STUDIES` order on one `Context` (the Fig. 7 optimum, computed first, feeds the
later ones), then writes ``report.md`` (a table per study: the paper's value, rollersim's per preset, the
difference and a note), ``results.json`` (the same numbers) and the figures, as one `OutputSet`. The sweeps
keep their stores in ``cache_dir()/paper`` and the turbine loads theirs in ``cache_dir()/loads``, so a
killed run resumes where it stopped.
"""

from __future__ import annotations

import importlib
import json
import time
from collections.abc import Callable
from pathlib import Path

from rollersim.studies import STUDIES
from rollersim.studies.common import (
    FULL,
    LOAD_PART,
    LOAD_PART_WHY,
    PRESETS,
    QUICK,
    Comparison,
    Context,
    Size,
    StudyResult,
)

#: Estimated size of the output set (bytes): about 20 figures of a few hundred kB and the report.
_EXPECTED_BYTES = 8_000_000


def study_function(key: str) -> Callable[[Context], StudyResult]:
    """The function of the study `key` (`STUDIES`)."""
    module, name = dict(STUDIES)[key].split(":")
    return getattr(importlib.import_module(module), name)


def _fmt(value: float | None, unit: str) -> str:
    if value is None:
        return "—"
    if unit == "%":
        return f"{value:.2f}"
    return f"{value:.4g}"


def comparison_table(comparisons: list[Comparison]) -> str:
    """A Markdown table: quantity, unit, paper, then rollersim's value and its difference per key, note."""
    keys: list[str] = []
    for c in comparisons:
        keys += [k for k in c.ours if k not in keys]
    head = ["quantity", "unit", "paper"]
    for k in keys:
        head += [f"rollersim ({k})", "Δ"]
    lines = ["| " + " | ".join([*head, "source", "note"]) + " |", "|" + "---|" * (len(head) + 2)]
    for c in comparisons:
        cells = [c.quantity, c.unit, _fmt(c.paper, c.unit)]
        for k in keys:
            value = _fmt(c.ours.get(k), c.unit)
            if k in c.mean:
                value += f" (seeds {_fmt(c.mean[k], c.unit)} ± {_fmt(c.spread.get(k), c.unit)})"
            elif k in c.spread:
                value += f" ± {_fmt(c.spread[k], c.unit)}"
            cells += [value, _fmt(c.difference(k), c.unit)]
        lines.append("| " + " | ".join([*cells, c.source, c.note or scatter_note(c)]) + " |")
    return "\n".join(lines)


def scatter_note(c: Comparison) -> str:
    """Where a row has no note of its own: its difference from the paper in standard deviations of the seeds."""
    ratios = {}
    for k, sd in c.spread.items():
        diff = c.difference(k)
        if diff is not None and sd > 0:
            ratios[k] = abs(diff) / sd
    if not ratios:
        return ""
    text = "; ".join(f"{k}: Δ = {r:.1f} s.d." for k, r in ratios.items()) + " of the seed scatter"
    return text + (" (within 2 s.d.: the realisation explains it)" if max(ratios.values()) <= 2 else "")


def report(results: list[StudyResult], ctx: Context, wall_s: float) -> str:
    """The Markdown report of a run."""
    size = ctx.size
    parts = [
        "# rollersim: the studies of Zhang et al. (2014), Sections 4.1–4.3, beside the paper's numbers",
        "",
        f"Size **{size.name}**: records of {size.t:g} s, Fig. 7 grid {size.grid} × {size.grid}, Figs. 9–10 grid "
        f"{size.position_grid} × {size.position_grid} at {size.n_x0} + 3 positions, Section 4.3's grid on turbine16 "
        f"{size.coupled_grid} × {size.coupled_grid} and up to {size.coupled_search} compass-search steps, seeds "
        f"{', '.join(map(str, size.seeds))} for the realisation scatter. Presets: {', '.join(ctx.presets)} "
        "(`paper`: Table 1; `nrel5mw`: rollersim's own modal analysis of the NREL 5 MW blade). "
        f"Wall time {wall_s:.0f} s.",
        "",
        "rollersim's value is that of seed 1; where the realisation scatter was run, '(seeds m ± s)' gives the "
        "mean and standard deviation over the seeds. Δ is rollersim's seed-1 value minus the paper's. The paper's "
        "numbers come from one turbulence realisation: read a difference against that spread.",
        "",
        f"**Loads.** Every study runs on blade 1's edgewise modal load from the 13-DOF turbine in turbulence "
        f"(`rollersim.turbine.loads`), part `{LOAD_PART}`. {LOAD_PART_WHY}",
        "",
        "| study | wall time (s) |",
        "|---|---|",
        *(f"| {r.title} | {r.seconds:.1f} |" for r in results),
        "",
    ]
    for r in results:
        parts += [f"## {r.title}", "", comparison_table(r.comparisons), ""]
        parts += [f"![{name}]({name})" for name in r.figures]
        parts += ["", r.text, ""] if r.text else [""]
    return "\n".join(parts)


def run(
    out: str | Path = "rollersim-paper",
    *,
    quick: bool = False,
    presets: tuple[str, ...] = PRESETS,
    only: tuple[str, ...] | None = None,
    progress: bool = False,
    size: Size | None = None,
    store_root: str | Path | None = None,
) -> list[StudyResult]:
    """Run the studies and write figures, ``report.md`` and ``results.json`` into the folder `out`.

    Parameters
    ----------
    out : path
        The output folder (one `OutputSet`: replaced as a whole, nothing half-written on failure).
    quick : bool
        The reduced size of CI (`QUICK`): shorter records, coarser grids, two seeds; the same code.
    presets : tuple of str
        Blade presets.
    only : tuple of str, optional
        Study keys to run (`STUDIES`); default all. The other studies of an earlier report set in `out` of the
        same size, presets and load part are kept, with their figures (`previous_studies`): ``--only`` updates
        its studies inside the set instead of replacing it.
    progress : bool
        Stage lines and progress bars on stderr.
    size : Size, optional
        Overrides `quick` (tests).
    store_root : path, optional
        Where the sweep stores live (default ``cache_dir()/paper``).

    Returns
    -------
    list of StudyResult
    """
    from rollersim.core.outputs import OutputSet  # noqa: PLC0415
    from rollersim.core.validation import InputError  # noqa: PLC0415

    keys = [k for k, _ in STUDIES] if only is None else list(only)
    unknown = [k for k in keys if k not in dict(STUDIES)]
    if unknown or not keys:
        raise InputError(f"studies {unknown or keys!r}; allowed: {', '.join(k for k, _ in STUDIES)}")
    size = size or (QUICK if quick else FULL)
    # `only` updates its studies inside an earlier report set of the same size, presets and load; the others stay.
    kept = {} if only is None else {k: v for k, v in previous_studies(out, size, presets).items() if k not in keys}
    t_start = time.perf_counter()
    with OutputSet(out, command="paper", expected_bytes=_EXPECTED_BYTES) as outset:
        ctx = Context(outset.folder, size, presets=presets, store_root=store_root, progress=progress)
        results = []
        for key in keys:
            ctx.say(f"study {key} ...")
            t0 = time.perf_counter()
            result = study_function(key)(ctx)
            result.seconds = time.perf_counter() - t0
            ctx.say(f"study {key}: {result.seconds:.1f} s")
            results.append(result)
        wall = time.perf_counter() - t_start
        for _, figures in kept.values():  # the earlier set's studies, carried with their figures
            for name, data in figures.items():
                outset.path(name).write_bytes(data)
        order = [k for k, _ in STUDIES]
        merged = sorted([*results, *(r for r, _ in kept.values())], key=lambda r: order.index(r.key))
        if kept:
            ctx.say(f"kept {', '.join(sorted(kept, key=order.index))} from the earlier report in {out}")
        outset.path("report.md").write_text(report(merged, ctx, wall), encoding="utf-8")
        record = {
            "size": size.__dict__,
            "presets": list(presets),
            "load_part": LOAD_PART,
            "wall_s": wall,
            "studies": [
                {
                    "key": r.key,
                    "title": r.title,
                    "seconds": r.seconds,
                    "figures": r.figures,
                    "comparisons": [c.as_dict() for c in r.comparisons],
                    "text": r.text,
                }
                for r in merged
            ],
        }
        outset.path("results.json").write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
        for r in results:
            for name in r.figures:
                outset.path(name)
    return results


def previous_studies(out: str | Path, size: Size, presets: tuple[str, ...]) -> dict[str, tuple[StudyResult, dict]]:
    """The studies of an earlier report set in `out`, with their figures' bytes, if it matches this run.

    A set matches when its ``results.json`` has the same size, presets and load part and each study's record
    and figures are there (sets written before the study texts were recorded do not match). Anything else gives
    no studies: the run then writes a set of its own studies only, as a full run does.
    """
    folder = Path(out)
    try:
        record = json.loads((folder / "results.json").read_text(encoding="utf-8"))
        this = (json.loads(json.dumps(size.__dict__)), list(presets), LOAD_PART)  # as JSON holds it: lists
        if (record["size"], record["presets"], record["load_part"]) != this:
            return {}
        kept = {}
        for study in record["studies"]:
            comparisons = [Comparison(**c) for c in study["comparisons"]]
            result = StudyResult(study["key"], study["title"], comparisons, list(study["figures"]), study["text"])
            result.seconds = float(study["seconds"])
            kept[study["key"]] = (result, {name: (folder / name).read_bytes() for name in result.figures})
    except (OSError, ValueError, KeyError, TypeError):
        return {}
    return kept
