"""``rollersim export-stc``: the written set, the tuning it prints, and one-line refusals before any work."""

from __future__ import annotations

import re

import pytest

from rollersim.cli.app import main
from rollersim.export import stc


def test_writes_the_stc_file_and_servodyn_lines(tmp_path, capsys):
    out = tmp_path / "stc"
    rc = main(["export-stc", "--preset", "paper", "--mass-ratio", "0.02", "--x0", "45", "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert sorted(p.name for p in out.iterdir()) == sorted([".rollersim-output.json", stc.STC_FILE, stc.SERVODYN_LINES])
    read = stc.read_stc(out / stc.STC_FILE)
    k = float(re.search(r"k = ([\d.e+]+) N/m", cap.out).group(1))
    assert read["StC_Y_K"] == pytest.approx(k, rel=1e-5)  # the printed figure, 6 digits
    assert read["StC_Y_M"] == pytest.approx(0.02 * 1.3e3)  # m/m0 of Table 1's m0
    # A second run on its own output replaces it (a set rollersim wrote).
    assert (
        main(["export-stc", "--preset", "paper", "--out", str(out), "--freq-ratio", "0.95", "--damping-ratio", "0.05"])
        == 0
    )


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--mass-ratio", "0"], "--mass-ratio"),
        (["--x0", "80"], "--x0"),
        (["--rpm", "-1"], "--rpm"),
        (["--freq-ratio", "0.95"], "--freq-ratio and --damping-ratio"),
        (["--freq-ratio", "3", "--damping-ratio", "0.05"], "--freq-ratio"),
        (["--stc-file", "a/b.dat"], "--stc-file"),
    ],
)
def test_bad_options_one_line_exit_2(tmp_path, capsys, argv, field):
    out = tmp_path / "stc"
    assert main(["export-stc", "--preset", "paper", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("rollersim: error:")
    assert field in err[0]
    assert not out.exists()
