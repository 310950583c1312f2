"""`rollersim bench cli`: ``rollersim --help`` imports no heavy module (its CPU time is reported, not asserted)."""

from rollersim.bench import cli as bench


def test_help_imports_no_heavy_module_and_the_bench_reports_its_figures():
    # The check that keeps `rollersim --help` fast: none of NumPy, SciPy, CasADi, xarray, pandas, matplotlib, tqdm.
    assert bench.imported_heavy(["-m", "rollersim", "--help"]) == []
    lines = []
    res = bench.cli(repeat=1, out=lines.append)
    assert res["help_cpu_s"] > 0
    assert res["python_cpu_s"] > 0
    assert any(line.startswith("heavy modules imported by --help: none") for line in lines), lines


def test_imported_heavy_sees_a_heavy_import():
    # Not a test that cannot fail: the same probe finds NumPy where it is imported.
    assert bench.imported_heavy(["-c", "import numpy"]) == ["numpy"]
