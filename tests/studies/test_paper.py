"""`rollersim paper`: the runner, the report's tables, one transaction for the output, resuming sweeps."""

from __future__ import annotations

import json
import os

import pytest

from rollersim.cli.app import main
from rollersim.core.validation import InputError
from rollersim.studies import paper
from rollersim.studies.common import Comparison, Size, StudyResult

TINY = Size("test", t=60.0, grid=5, position_grid=5, n_x0=3, seeds=(1,))


def test_table_shows_paper_ours_difference_and_spread():
    rows = [
        Comparison("η", "%", 31.84, {"paper": 27.3456, "nrel5mw": 14.3}, {"paper": 4.26}, "Fig. 7", "seed 1"),
        Comparison("local maximum", "-", None, {"paper": 0.97}),
        Comparison("σ", "m", 0.1684, {"paper": 0.15}, {"paper": 0.012}, mean={"paper": 0.16}),
    ]
    lines = paper.comparison_table(rows).splitlines()
    assert lines[0].startswith("| quantity | unit | paper | rollersim (paper) | Δ | rollersim (nrel5mw) | Δ |")
    assert lines[2] == "| η | % | 31.84 | 27.35 ± 4.26 | -4.49 | 14.30 | -17.54 | Fig. 7 | seed 1 |"
    assert lines[3] == "| local maximum | - | — | 0.97 | — | — | — |  |  |"
    # No note of its own: the difference in seed standard deviations, 0.0184 / 0.012 = 1.5.
    assert lines[4] == (
        "| σ | m | 0.1684 | 0.15 (seeds 0.16 ± 0.012) | -0.0184 | — | — |  | paper: Δ = 1.5 s.d. of the seed "
        "scatter (within 2 s.d.: the realisation explains it) |"
    )


def test_unknown_study_is_refused_before_anything_is_written(tmp_path):
    with pytest.raises(InputError, match="allowed: fig7_fig8"):
        paper.run(tmp_path / "out", only=("fig99",))
    assert not (tmp_path / "out").exists()


def test_a_failing_study_leaves_no_output(tmp_path, monkeypatch):
    def broken(ctx):
        ctx.figure("half.png").write_bytes(b"x")
        raise RuntimeError("boom")

    monkeypatch.setattr(paper, "study_function", lambda key: broken)
    with pytest.raises(RuntimeError, match="boom"):
        paper.run(tmp_path / "out", only=("fig11",), size=TINY, store_root=tmp_path / "store")
    assert not (tmp_path / "out").exists()
    assert list(tmp_path.iterdir()) == []


def test_run_writes_report_json_and_figures_and_resumes_its_sweeps(tmp_path):
    results = paper.run(tmp_path / "out", only=("fig11",), presets=("paper",), size=TINY, store_root=tmp_path / "store")
    assert [r.key for r in results] == ["fig11"]
    out = tmp_path / "out"
    text = (out / "report.md").read_text(encoding="utf-8")
    assert "## Fig. 11" in text
    assert "| σq,0 (std without damper) | m | 0.1684 |" in text
    record = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert record["studies"][0]["comparisons"][0]["paper"] == 0.77
    assert (out / "fig11.png").is_file()
    assert any((tmp_path / "store").iterdir())  # the Fig. 7 optimum's sweep, kept for the next run
    mtimes = {p: p.stat().st_mtime_ns for p in (tmp_path / "store").rglob("*") if p.is_file()}
    again = paper.run(tmp_path / "out", only=("fig11",), presets=("paper",), size=TINY, store_root=tmp_path / "store")
    assert again[0].comparisons[0].ours == results[0].comparisons[0].ours
    assert {p: p.stat().st_mtime_ns for p in mtimes} == mtimes  # every task reused, none recomputed


@pytest.mark.slow
def test_the_paper_command_runs_every_study(tmp_path, capsys):
    # CI: --quick (the reduced size, the same code); ROLLERSIM_FULL=1: the full run of the paper.
    full = os.environ.get("ROLLERSIM_FULL") == "1"
    out = tmp_path / "paper"
    assert main(["paper", "--out", str(out), *([] if full else ["--quick"])]) == 0
    record = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert [s["key"] for s in record["studies"]] == [k for k, _ in paper.STUDIES]
    for study in record["studies"]:
        assert study["comparisons"], study["key"]
        for name in study["figures"]:
            assert (out / name).stat().st_size > 10_000
    assert "report:" in capsys.readouterr().out


def test_only_updates_its_studies_inside_an_earlier_report_set(tmp_path, monkeypatch):
    # Two stand-in studies (no computation): each writes a figure and one number, `value` of the run.
    value = {"v": 1.0}

    def study(key):
        def run(ctx):
            ctx.figure(f"{key}.png").write_bytes(f"{key} {value['v']}".encode())
            return StudyResult(key, f"study {key}", [Comparison("x", "-", 2.0, {"paper": value["v"]})], [f"{key}.png"])

        return run

    monkeypatch.setattr(paper, "study_function", study)
    out, kw = tmp_path / "out", {"presets": ("paper",), "size": TINY, "store_root": tmp_path / "store"}
    paper.run(out, only=("fig11", "table2"), **kw)
    value["v"] = 5.0
    again = paper.run(out, only=("fig11",), **kw)
    assert [r.key for r in again] == ["fig11"]
    record = json.loads((out / "results.json").read_text(encoding="utf-8"))
    by_key = {s["key"]: s for s in record["studies"]}
    assert list(by_key) == [k for k, _ in paper.STUDIES if k in by_key] == ["fig11", "table2"]  # the paper's order
    assert by_key["fig11"]["comparisons"][0]["ours"] == {"paper": 5.0}  # rerun
    assert by_key["table2"]["comparisons"][0]["ours"] == {"paper": 1.0}  # kept, with its figure
    assert (out / "table2.png").read_bytes() == b"table2 1.0"
    assert (out / "fig11.png").read_bytes() == b"fig11 5.0"
    text = (out / "report.md").read_text(encoding="utf-8")
    assert "## study fig11" in text
    assert "## study table2" in text
    # Another size is another report: the set then holds the new run's studies only.
    other = Size("other", t=60.0, grid=5, position_grid=5, n_x0=3, seeds=(1,))
    paper.run(out, only=("fig11",), presets=("paper",), size=other, store_root=kw["store_root"])
    assert [s["key"] for s in json.loads((out / "results.json").read_text(encoding="utf-8"))["studies"]] == ["fig11"]
    assert not (out / "table2.png").exists()
