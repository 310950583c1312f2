"""The blade StC export (`rollersim.export.stc`): the file round trip through openfast-io, the stiffness that
tunes the damper in operation, the ServoDyn lines, and the refusals before anything is written."""

from __future__ import annotations

import math

import pytest

from rollersim.blade import params
from rollersim.core.validation import InputError
from rollersim.export import stc


@pytest.fixture(scope="module")
def design():
    blade = params.paper()  # rated Ω, x0 = 45 m from the hub centre, NREL 5 MW planform
    return blade, params.LinearTMD.from_den_hartog(blade, 0.02)


def test_round_trip_through_openfast_io(tmp_path, design):
    blade, tmd = design
    out = stc.write_blade_stc(tmp_path / "stc", blade, tmd)
    read = stc.read_stc(out / stc.STC_FILE)
    want = stc.stc_values(blade, tmd)
    # openfast-io 5.0's reader misnames two entries: the coordinate switch and the quoted strings it keeps raw.
    renamed = {"PrescribedForcesCoordSys": "PrescribedForcesCoord"}
    for name, value in want.items():
        got = read[renamed.get(name, name)]
        if name == "PrescribedForcesFile":
            assert got.endswith("unused")
        elif isinstance(value, str):
            assert got == value.strip('"') or got == value
        elif isinstance(value, float):
            # 10 significant digits in the file.
            assert got == pytest.approx(value, rel=1e-9, abs=1e-12), name
        else:
            assert got == value, name
    assert set(read) - {renamed.get(n, n) for n in want} <= {"SpringForceTable"}
    assert read["SpringForceTable"]["Y"] == []


def test_file_order_is_openfasts(tmp_path, design):
    # OpenFAST's StC_ReadInputFile reads by position and checks each line's name (ParseVar): the names in the
    # order of StrucCtrl.f90, three header lines, one line per section, the spring table's two header lines.
    blade, tmd = design
    lines = stc.stc_text(blade, tmd).splitlines()
    assert lines[0].startswith("------- STRUCTURAL CONTROL (StC) INPUT FILE")
    table_header = {"X", "(m)"}  # the spring table's column names and units
    names = [ln.split()[1] for ln in lines[3:] if not ln.startswith("-") and ln.split()[0] not in table_header]
    order = [name for name, _ in stc._LAYOUT if not name.startswith("#")]
    assert names == order
    assert lines[-1].startswith("-" * 20)


def test_stiffness_tunes_in_operation(design):
    blade, tmd = design
    values = stc.stc_values(blade, tmd)
    omega_t = stc.tuned_frequency(blade, tmd)
    # OpenFAST's Y DOF: ÿ = (Ω² − K/M) y + … (StrucCtrl.f90), so it vibrates at √(K/M − Ω²): the model's ωt.
    assert math.sqrt(values["StC_Y_K"] / values["StC_Y_M"] - blade.Omega**2) == pytest.approx(omega_t, rel=1e-12)
    assert omega_t == pytest.approx(tmd.omega_t(blade.Omega), rel=1e-12)
    # At rest the spring alone would be stiffer by m Ω²: 3.6 % of k for the NREL 5 MW at rated speed.
    assert values["StC_Y_K"] - tmd.m * omega_t**2 == pytest.approx(tmd.m * blade.Omega**2, rel=1e-9)
    assert values["StC_P_Z"] == pytest.approx(blade.x0_hub - blade.hub_radius)
    assert values["StC_DOF_MODE"] == 1
    assert values["StC_Y_DOF"]
    assert not values["StC_X_DOF"]
    text = stc.stc_text(blade, tmd)
    assert "pitched, untwisted blade axes" in text
    assert f"{omega_t:.6g} rad/s" in text


def test_servodyn_lines(tmp_path, design):
    blade, tmd = design
    out = stc.write_blade_stc(tmp_path / "stc", blade, tmd, stc_file="My_BStC.dat")
    lines = (out / stc.SERVODYN_LINES).read_text().splitlines()
    values = {ln.split()[1]: ln.split()[0] for ln in lines if not ln.startswith(("!", "-"))}
    assert values == {"NumBStC": "1", "BStCfiles": '"My_BStC.dat"'}


def test_refusals_write_nothing(tmp_path, design):
    blade, tmd = design
    with pytest.raises(InputError, match="stc_file"):
        stc.write_blade_stc(tmp_path / "bad", blade, tmd, stc_file="sub/x.dat")
    soft = params.LinearTMD(m=tmd.m, k=0.5 * tmd.m * blade.Omega**2, c=tmd.c)
    with pytest.raises(InputError, match="kt"):
        stc.write_blade_stc(tmp_path / "soft", blade, soft)
    assert not (tmp_path / "bad").exists()
    assert not (tmp_path / "soft").exists()
