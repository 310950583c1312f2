"""`rollersim.turbine.coupled.build` with a linear TMD in each blade: the turbine16_tmd run and its parameters.

No compile: the run vector p, the 2-DOF blade of f0 and the refusals are checked at build time.
"""

from __future__ import annotations

import numpy as np
import pytest

import rollersim
from rollersim.blade.params import LinearTMD
from rollersim.core.validation import InputError
from rollersim.turbine.coupled import build, model_for, with_damper
from rollersim.turbine.structure import tmd_parameters

V0 = 15.0
X0 = 45.0


def _tmd(mass_ratio=0.02, freq_ratio=0.98, damping_ratio=0.05):
    return LinearTMD.from_tuning(rollersim.nrel5mw(x0=X0), mass_ratio, freq_ratio, damping_ratio)


@pytest.fixture(scope="module")
def tmd_run():
    return build(V0, damper=_tmd(), x0=X0)


def test_a_tmd_run_is_turbine16_tmd_with_its_parameters_by_manifest_name(tmd_run):
    c, tmd = tmd_run, _tmd()
    assert model_for(tmd) == c.model.name == "turbine16_tmd"
    assert c.tmd
    assert c.variant == ""
    assert c.nq == 16
    assert [c.model.state_names[c.names[f"z{j}"]] for j in (1, 2, 3)] == ["z1", "z2", "z3"]
    want = tmd_parameters(c.turbine, tmd, X0, c.op.rotor_speed)
    assert set(want) == {"m", "kt", "ct", "a", "b", "af", "x0", "tw0"}
    for name, value in want.items():
        assert c.p[c.pidx(name)] == value, name
    # The spring is LinearTMD.k itself (the model softens it by m Ω²), the dashpot its c.
    assert (c.p[c.pidx("m")], c.p[c.pidx("kt")], c.p[c.pidx("ct")]) == (tmd.m, tmd.k, tmd.c)
    # No roller parameter in the model: the manifest's names are all filled, none of the roller's is there.
    assert not {"me", "Re", "mu", "eps"} & set(c.model.param_names)
    # f0's 2-DOF model is blade_tmd (channels.F0_DEFINITION) with the TMD's own values.
    assert {k: c.blade2[k] for k in ("m", "kt", "ct", "x0")} == {"m": tmd.m, "kt": tmd.k, "ct": tmd.c, "x0": X0}


def test_another_tmd_is_a_lane_equal_to_its_own_build_and_a_roller_is_refused(tmd_run):
    other = _tmd(0.03, 1.0, 0.08)
    lane = with_damper(tmd_run, other)
    alone = build(V0, damper=other, x0=X0)
    assert np.array_equal(lane.p, alone.p)  # only the TMD's entries change, to the last bit of `build`'s
    roller = rollersim.RollerDamper.from_tuning(rollersim.nrel5mw(x0=X0), 0.02, 0.952, 0.031)
    with pytest.raises(InputError, match="damper = RollerDamper: this run is a turbine16_tmd one"):
        with_damper(tmd_run, roller)


@pytest.mark.parametrize("kwargs", [{"friction": "smooth"}, {"eps": 1e-3}])
def test_the_rollers_friction_is_refused_for_a_tmd(kwargs):
    with pytest.raises(InputError, match="friction and eps are the roller's friction: a LinearTMD has") as err:
        build(V0, damper=_tmd(), x0=X0, **kwargs)
    assert "\n" not in str(err.value)
