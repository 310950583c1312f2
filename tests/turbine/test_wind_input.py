"""The coupled turbine's winds: power-law shear, the 3-component field, TurbSim files through the turbine."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import rollersim
from rollersim.core.validation import InputError
from rollersim.turbine import coupled
from rollersim.turbine import run as run_module
from rollersim.turbine.deck import read_inflowwind
from rollersim.turbine.wind_input import FieldWind, ShearWind, as_wind
from rollersim.wind.iec import IECTurbulence
from rollersim.wind.turbsim import read_bts, write_bts
from rollersim.wind.turbulence import Grid

#: The coarsest grid that holds the NREL 5 MW rotor (63 m + the 1 m margin): 5 × 5 points over 130 m.
COARSE = Grid(5, 5, 130.0, 130.0, 90.0)


def test_shear_wind_at_known_heights():
    # IEC 61400-1 Ed. 3 eq. 4: V(z) = V_ref (z / z_ref)^α, along X1 only; the trim speed is the hub's.
    w = ShearWind(12.0, 0.2, 90.0, z_hub=100.0)
    z = np.array([30.0, 90.0, 153.0])
    V = np.asarray(w.function(3)(np.vstack([np.zeros(3), np.zeros(3), z]), 12.0))
    np.testing.assert_allclose(V[0], 12.0 * (z / 90.0) ** 0.2, rtol=1e-14)
    np.testing.assert_array_equal(V[1:], 0.0)
    assert w.mean == pytest.approx(12.0 * (100 / 90) ** 0.2, rel=1e-14)
    assert as_wind(w) is w
    with pytest.raises(InputError, match=r"shear = 1.5 is outside the allowed range \[0, 1\)"):
        ShearWind(12.0, 1.5, 90.0)


def test_three_component_field_is_interpolated_at_the_stations():
    fld = IECTurbulence(V_hub=15.0, grid=COARSE, duration=4.0, dt=0.5, seed=2)
    x = fld.generate().astype(float)
    wind = FieldWind(fld)
    assert wind.n_data == 3 * 25
    # The last point lies on grid lines (y = −32.5 m, z = 90 m): the interpolant's index lookup (uniform grid)
    # may take either neighbouring cell there, which give the same value.
    t = 1.2
    pts = np.array([[0.0, 0.0, 0.0], [0.0, -20.0, 50.0], [0.0, 47.0, 140.0], [0.0, -32.5, 90.0]]).T
    d = wind.data(np.array([t]))  # the plane at t, linear in time between the field's planes
    V = np.asarray(wind.function(4)(pts, d[:, 0]))
    # Trilinear (bilinear in y, z; linear in t) in the planes of u, v, w, by hand.
    iy = (pts[1] + 65.0) / 32.5
    iz = (pts[2] - 25.0) / 32.5
    for j in range(4):
        y0, z0 = int(iy[j]), int(iz[j])
        ay, az = iy[j] - y0, iz[j] - z0
        plane = x[2] + (t - 1.0) / 0.5 * (x[3] - x[2])  # planes at 1.0 and 1.5 s
        corner = plane[:, y0 : y0 + 2, z0 : z0 + 2]
        expect = (
            corner[:, 0, 0] * (1 - ay) * (1 - az)
            + corner[:, 1, 0] * ay * (1 - az)
            + corner[:, 0, 1] * (1 - ay) * az
            + corner[:, 1, 1] * ay * az
        )
        np.testing.assert_allclose(V[:, j], expect, rtol=1e-12, atol=1e-12)


def _bts(tmp_path: Path, grid: Grid = COARSE, duration: float = 8.0) -> Path:
    path = tmp_path / "wind.bts"
    write_bts(path, IECTurbulence(V_hub=15.0, grid=grid, duration=duration, dt=0.05, seed=4))
    return path


def test_bts_round_trip_through_the_coupled_turbine(tmp_path):
    fld = IECTurbulence(V_hub=15.0, grid=COARSE, duration=8.0, dt=0.05, seed=4)
    bts = read_bts(_bts(tmp_path))
    run = rollersim.turbine(bts, t=0.5, t_settle=0.2, dt_out=0.05, backend="vm")
    assert run.attrs["wind"].startswith("TurbSim file wind.bts")
    # InflowWind reads a non-periodic file half a grid width ahead: the hub sees the plane of t + 65 m / 15 m/s.
    shift = 65.0 / 15.0
    assert bts.time_offset == pytest.approx(shift, rel=1e-6)
    hub = fld.generate()[:, 0, 2, 2].astype(float)
    expect = np.interp(run.t + shift, fld.t, hub)
    # The file's quantisation (range / 65535 ≈ 2e-4 m/s), and the hub's motion off (0, 90 m) with the tower top
    # (up to ~0.15 m sideways) across u's gradients in the 32.5-m cells (≲ 0.05 m/s per m): 1e-2 m/s. A wrong
    # time shift would be off by the field's changes over 4.3 s, of order σu = 2.4 m/s.
    np.testing.assert_allclose(run["Wind1VelX"], expect, atol=1e-2)


def test_a_bts_that_misses_the_rotor_or_the_run_is_refused_before_any_computation(tmp_path, monkeypatch):
    def no_build(*args, **kwargs):
        raise AssertionError("the run was built")

    monkeypatch.setattr(coupled, "build", no_build)
    monkeypatch.setattr(run_module, "build", no_build)
    narrow = read_bts(_bts(tmp_path, Grid(5, 5, 120.0, 130.0, 90.0)))
    with pytest.raises(InputError, match=r"^wind field grid y in \[-60, 60\] m, z in \[25, 155\] m does not cover "
                       r"the rotor \(radius 63 m \+ 1 m around the hub at 90 m"):  # fmt: skip
        rollersim.turbine(narrow, t=1.0)
    short = read_bts(_bts(tmp_path, duration=5.0))
    covered = (short.n_planes - 1) * short.dt - short.time_offset
    need = 30.0 + 1.0 + 0.01  # the default start-up, the record and one step
    with pytest.raises(InputError, match=rf"covers {covered:g} s of the run .* needs {need:g} s"):
        rollersim.turbine(short, t=1.0)


def _inflow(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "inflow.dat"
    path.write_text(
        "------- InflowWind INPUT FILE ----\nTest\n---\nFalse         Echo           - Echo\n" + body, encoding="ascii"
    )
    return path


STEADY = """          1   WindType       - switch for wind file type (1=steady; 3=binary TurbSim FF)
          0   PropagationDir - Direction of wind propagation (deg)
          0   VFlowAng       - Upflow angle (deg)
       11.4   HWindSpeed     - Horizontal wind speed (m/s)
         90   RefHt          - Reference height (m)
       0.14   PLExp          - Power law exponent (-)
"""


def test_inflowwind_steady_and_turbsim_and_the_unsupported_types(tmp_path):
    got = read_inflowwind(_inflow(tmp_path, STEADY))
    assert (got["WindType"], got["HWindSpeed"], got["RefHt"], got["PLExp"], got["ignored"]) == (1, 11.4, 90, 0.14, [])
    turned = read_inflowwind(_inflow(tmp_path, STEADY.replace("     0   VFlowAng", "     8   VFlowAng")))
    assert turned["ignored"] == ["VFlowAng = 8 deg"]
    supported = r"supported: 1 = steady wind \(HWindSpeed, RefHt, PLExp\); 3 = a TurbSim .bts file \(FileName_BTS\)$"
    with pytest.raises(InputError, match=r"inflow.dat, line 5: WindType = 2 is not supported; " + supported):
        read_inflowwind(_inflow(tmp_path, STEADY.replace("1   WindType", "2   WindType")))
    turbsim = STEADY.replace("1   WindType", "3   WindType") + '"wind.bts"    FileName_BTS   - Name of the file\n'
    with pytest.raises(InputError, match=r"FileName_BTS names .*wind.bts, which is not a file"):
        read_inflowwind(_inflow(tmp_path, turbsim))
    _bts(tmp_path)
    got = read_inflowwind(_inflow(tmp_path, turbsim))
    assert (got["WindType"], got["FileName_BTS"], got["PLExp"]) == (3, tmp_path / "wind.bts", 0.14)
    assert math.isclose(read_bts(got["FileName_BTS"]).u_hub, 15.0)


def test_a_load_on_a_bts_file_takes_its_speed_and_is_keyed_by_its_contents(tmp_path):
    from rollersim.turbine.loads import LoadSpec  # noqa: PLC0415

    path = _bts(tmp_path)
    spec = LoadSpec(t=2.0, t_settle=1.0, wind_file=str(path))
    assert (spec.V0, spec.field().path) == (15.0, path)
    key = spec.key()
    write_bts(path, IECTurbulence(V_hub=15.0, grid=COARSE, duration=8.0, dt=0.05, seed=5))  # same name, new wind
    assert LoadSpec(t=2.0, t_settle=1.0, wind_file=str(path)).key() != key
    with pytest.raises(InputError, match=r"--turbulence, --shear and --L do not apply to --wind FILE.bts"):
        LoadSpec(wind_file=str(path), turbulence="paper")
