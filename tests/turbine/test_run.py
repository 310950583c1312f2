"""rollersim.turbine.run (coupled, step, initial, wind_input): the compiled coupled loop, channels, f0, inputs, CLI."""

import argparse
import math

import casadi as ca
import numpy as np
import pytest
import xarray as xr

import rollersim
from rollersim.blade import beam
from rollersim.blade.modal import twist_at
from rollersim.cli import turbine as cli
from rollersim.core.outputs import OutputError
from rollersim.core.validation import InputError
from rollersim.turbine import initial, run, section_loads, step, wind_input
from rollersim.turbine.coupled import build
from rollersim.turbine.unsteady import AeroOptions

V0 = 15.0


@pytest.fixture(scope="module")
def coupled():
    return build(V0)


@pytest.fixture(scope="module")
def steady(coupled):
    return run.run(coupled, 10.0, t_settle=5.0)


def test_region3_run_holds_rated_speed_and_power(steady):
    # From the trimmed start the PI loop holds the reference speed; 0.2 % and 0.5 % cover its start-up
    # transient over the first 15 s (the long-run means are checked in test_validate).
    assert abs(np.mean(steady["RotSpeed"]) / 12.1 - 1) < 2e-3
    assert abs(np.mean(steady["GenPwr"]) / 5000 - 1) < 5e-3
    assert 8 < np.mean(steady["BldPitch1"]) < 12  # notes §10: 10.26° at 15 m/s (OpenFAST)


def test_channels_are_the_states_as_openfast_defines_them(steady):
    np.testing.assert_array_equal(steady["TTDspFA"], steady["q7"])
    np.testing.assert_array_equal(steady["TTDspSS"], steady["q8"])
    # From the tip's position (section_loads): the tip section's axes turned by θ = pitch (the NREL 5 MW's tip
    # twist is 0), Φ(tip) = 1; to rounding of differences of ~100-m inertial positions (1e-11 m, about 700 ulp
    # of 100 m; measured 1.6e-12 m).
    theta = np.radians(steady["BldPitch1"])
    c, s = np.cos(theta), np.sin(theta)
    np.testing.assert_allclose(steady["OoPDefl1"], c * steady["qf1"] - s * steady["qe1"], rtol=0, atol=1e-11)
    np.testing.assert_allclose(steady["IPDefl1"], -(s * steady["qf1"] + c * steady["qe1"]), rtol=0, atol=1e-11)
    assert steady.units["RotThrust"] == "kN"
    assert steady.units["GenTq"] == "kN m"


def test_rotor_thrust_holds_the_weight_along_the_tilted_shaft(coupled, steady):
    p = dict(zip(coupled.model.param_names, coupled.p, strict=False))
    # The shaft tilts by ShftTilt and by the tower-top pitch q10 (R_N R2(tilt) e1 = R2(q10 + tilt) e1).
    shaft_tilt = p["tilt"] + np.mean(steady["q10"])
    weight = (3 * p["mb0"] + p["m_hub"]) * p["g"] * math.sin(shaft_tilt) / 1e3
    diff = np.mean(steady["RotThrust"] - steady["RtAeroFxh"] / 1e3)
    # The rotor's mean axial acceleration is nil in steady operation: the mean difference is the weight
    # (99 kN), to the 1 % a small tower motion leaves in 10 s.
    assert abs(diff / weight - 1) < 0.01


def test_f0_drives_the_2dof_blade_to_the_same_edgewise_motion(coupled, steady):
    # channels.F0_DEFINITION: f0_1 is the load under which the 2-DOF blade model reproduces q_e,1.
    p = coupled.blade2
    zeta = p["c0"] / (2 * math.sqrt(p["k0"] * p["m0"]))
    blade = rollersim.BladeModal(
        m0=p["m0"], k0=p["k0"], zeta0=zeta, L=61.5, Omega=p["Omega"], g=p["g"], x0=45.0, a=0.5, b=0.02
    )
    load = steady.f0(1)
    out = rollersim.simulate(blade, None, load, initial=np.array([steady["qe1"][0], steady["qe1_dot"][0]]))
    amplitude = np.ptp(steady["qe1"])
    # RK4 on a load linear between samples (dt = 0.01 s) against the coupled RK4: O(dt²) load interpolation
    # error at 1P/edge frequencies, ~1e-4 of the motion; 1e-3 leaves margin.
    assert np.max(np.abs(out.q - steady["qe1"])) < 1e-3 * amplitude


def test_affine_station_kinematics_equal_the_mapped_station_function(coupled):
    z = initial.initial_state(coupled, 0.01)
    x = z[: coupled.nx]
    pm = coupled.p[: coupled.n_model]
    # Pitched and pitching blades, each differently (the affine form carries the pitch-rate partials too).
    a = np.array([0.05, 0.2, 1.5, 0.1, -0.05, 0.02])
    station = coupled.model.function("station").map(coupled.m, [True, True, True, True, False], [False] * 5)
    vn, vt, Jn, Jt, pos = (np.asarray(v) for v in station(x, 0.37, pm, a, coupled.stations))
    kin = [np.asarray(v) for v in step._kinematics_function(coupled)(x, 0.37, coupled.p, a)]
    scale = np.max(np.abs(vt))
    assert np.max(np.abs(kin[0].ravel() - vn.ravel())) < 1e-12 * scale
    assert np.max(np.abs(kin[1].ravel() - vt.ravel())) < 1e-12 * scale
    assert np.max(np.abs(kin[2] - pos)) < 1e-12 * np.max(np.abs(pos))
    # The generalised force through the basis moments equals BEM.generalized_forces on the mapped J.
    rng = np.random.default_rng(0)
    pn, pt = rng.normal(size=coupled.m) * 1e3, rng.normal(size=coupled.m) * 1e2
    Jn_m, Jt_m = Jn.reshape(coupled.m, coupled.nq), Jt.reshape(coupled.m, coupled.nq)
    Q_ref = coupled.bem.generalized_forces(pn, pt, Jn_m, Jt_m)
    S = ca.DM(coupled.unpack(ca.DM(coupled.p))[1])
    Q = np.asarray(
        ca.mtimes(kin[5], step._basis_moments(coupled, S, pn)) + ca.mtimes(kin[6], step._basis_moments(coupled, S, pt))
    ).ravel()
    assert np.max(np.abs(Q - Q_ref)) < 1e-9 * np.max(np.abs(Q_ref))


def test_vm_equals_compiled(coupled):
    a = run.run(coupled, 0.5, t_settle=0.0, backend="vm")
    b = run.run(coupled, 0.5, t_settle=0.0)
    assert a.attrs["backend"] == "vm"
    assert b.attrs["backend"] == "compiled"
    for name in ("RotSpeed", "qe1", "f0_1", "RotThrust", "RootMxc1", "TwrBsMyt"):
        # -ffp-contract=off keeps C and the VM to the same operations; 1e-12 relative allows libm differences.
        scale = max(np.max(np.abs(b[name])), 1.0)
        assert np.max(np.abs(a[name] - b[name])) < 1e-12 * scale, name


def test_wind_callable_and_record_agree(coupled):
    rec = wind_input.WindRecord(t=np.array([0.0, 100.0]), V=np.array([V0, V0]))
    a = run.turbine(lambda t: np.full_like(t, V0), 0.2, t_settle=0.0)
    b = run.turbine(rec, 0.2, t_settle=0.0)
    np.testing.assert_allclose(a["RotSpeed"], b["RotSpeed"], rtol=1e-13)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"wind": 0.0}, "V0"),
        ({"wind": -3.0}, "V0"),
        ({"t": 0.0}, "t"),
        ({"t": -1.0}, "t"),
        ({"dt": 0.05}, "dt"),
        ({"wind": lambda t: -np.ones_like(t)}, "wind"),
        ({"wind": 1.0}, "cut-in"),
    ],
)
def test_bad_input_is_refused_naming_the_field(kwargs, field):
    args = {"wind": V0, "t": 1.0} | kwargs
    with pytest.raises(InputError, match=field):
        run.turbine(args.pop("wind"), args.pop("t"), t_settle=0.0, **args)


def _cli(argv):
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="command", required=True)
    cli.register(sub)
    args = ap.parse_args(argv)
    return args.run(args)


def test_cli_writes_a_netcdf_that_simulate_reads(tmp_path):
    out = tmp_path / "run"
    assert _cli(["turbine", "--wind", "steady", "--V0", "15", "--tmax", "1", "--t-settle", "0", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [".rollersim-output.json", "turbine.nc"]  # no .out unless asked
    with xr.open_dataset(out / "turbine.nc", engine="scipy") as ds:
        assert ds["RotSpeed"].attrs["units"] == "rpm"
        assert ds.attrs[cli.COMMAND_ATTR] == "turbine"
        assert {"f0", "f0_1", "f0_2", "f0_3", "qe1", "GenPwr"} <= set(ds.variables)
    load = rollersim.read_load(out / "turbine.nc")
    assert load.f0.size == 101
    # A second run replaces its own set; a folder holding a file rollersim did not write is refused, as it was.
    assert _cli(["turbine", "--tmax", "1", "--t-settle", "0", "--out", str(out)]) == 0
    foreign = tmp_path / "notes"
    foreign.mkdir()
    (foreign / "turbine.nc").write_bytes(b"mine")
    with pytest.raises(OutputError, match="holds files rollersim did not write"):
        _cli(["turbine", "--tmax", "1", "--t-settle", "0", "--out", str(foreign)])
    assert (foreign / "turbine.nc").read_bytes() == b"mine"


def test_cli_bad_input_writes_nothing(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(InputError, match="V0"):
        _cli(["turbine", "--V0", "-1", "--out", str(out)])
    assert not out.exists()
    assert not list(tmp_path.iterdir())


def test_turbine16_runs_with_rollers():
    blade = rollersim.nrel5mw()
    damper = rollersim.RollerDamper.from_tuning(blade, mass_ratio=0.02, freq_ratio=0.952, mu=0.031)
    res = run.turbine(V0, 0.5, t_settle=0.0, damper=damper, backend="vm")
    assert res.attrs["model"] == "turbine16"
    assert {"theta1", "theta2", "theta3"} <= set(res.channels)
    assert np.all(np.isfinite(res["theta1"]))
    assert abs(np.mean(res["RotSpeed"]) / 12.1 - 1) < 2e-3


def test_turbine16_tmd_runs_with_a_tmd_per_blade_and_servodyn_stc_channels():
    # A LinearTMD in each blade: turbine16_tmd with z1..3, and ServoDyn's blade StC channels BStC1_B<j>_YQ, YQD
    # along yb, which is −z's axis (rollersim.turbine.channels), so exactly −z and −ż.
    tmd = rollersim.LinearTMD.from_den_hartog(rollersim.nrel5mw(x0=45.0), mass_ratio=0.02)
    res = run.turbine(V0, 0.5, t_settle=0.0, damper=tmd, backend="vm")
    assert res.attrs["model"] == "turbine16_tmd"
    for j in (1, 2, 3):
        assert np.all(np.isfinite(res[f"z{j}"]))
        assert np.array_equal(res[f"BStC1_B{j}_YQ"], -res[f"z{j}"])
        assert np.array_equal(res[f"BStC1_B{j}_YQD"], -res[f"z{j}_dot"])
        assert res.units[f"BStC1_B{j}_YQ"] == "m"
    assert abs(np.mean(res["RotSpeed"]) / 12.1 - 1) < 2e-3
    # The start is static (q̇ = 0) and gravity pulls the masses once a revolution: they move.
    assert np.ptp(res["z1"]) > 0


@pytest.fixture(scope="module")
def reference_dir():
    import os  # noqa: PLC0415
    from pathlib import Path  # noqa: PLC0415

    env = os.environ.get("ROLLERSIM_NREL5MW_DIR")
    folder = Path(env) if env else Path(__file__).resolve().parents[3] / "shared" / "data" / "nrel5mw"
    if not (folder / "NREL-5MW.fst").is_file():
        pytest.skip(f"NREL 5 MW OpenFAST reference deck not found in {folder}; set ROLLERSIM_NREL5MW_DIR")
    return folder


def test_cli_runs_an_openfast_deck_and_refuses_one_missing_a_field(reference_dir, tmp_path):
    import shutil  # noqa: PLC0415

    deck = tmp_path / "deck"
    shutil.copytree(reference_dir, deck)
    out = tmp_path / "deck-run"
    # The deck's DT and the default wind's shear are set to those of the API run it is compared with.
    argv = ["turbine", "--tmax", "0.5", "--t-settle", "0", "--dt", "0.01", "--shear", "0"]
    argv += ["--deck", str(deck / "NREL-5MW.fst")]
    assert _cli([*argv, "--out", str(out)]) == 0
    shipped = run.turbine(V0, 0.5, t_settle=0.0)
    with xr.open_dataset(out / "turbine.nc", engine="scipy") as ds:
        # The shipped data are this deck's, parsed (tests/turbine/test_deck.py): the same run to rounding.
        np.testing.assert_allclose(ds["RotThrust"].values, shipped["RotThrust"], rtol=1e-9)
    ed = deck / "NRELOffshrBsline5MW_Onshore_ElastoDyn.dat"
    ed.write_text("".join(line for line in ed.read_text().splitlines(True) if "NacMass" not in line))
    bad = tmp_path / "bad"
    with pytest.raises(InputError, match="NacMass"):
        _cli([*argv, "--out", str(bad)])
    assert not bad.exists()


class _ConstantField:
    """A rotor-plane record whose every plane is V0 (the FieldSource protocol of rollersim.wind)."""

    def __init__(self):
        from rollersim.wind import Grid  # noqa: PLC0415

        self.grid = Grid.rotor()
        self.dt = 0.05
        self.n_planes = 40
        self.V0 = V0

    def blocks(self, block=256):
        for start in range(0, self.n_planes, block):
            n = min(block, self.n_planes - start)
            yield start, np.full((n, self.grid.ny, self.grid.nz), V0)


def test_field_wind_hook_samples_the_stations_where_they_are():
    # A uniform field sampled at the moving stations must give the uniform-wind run: the hook (wind data per
    # step, evaluated at the stations' positions at every RK4 stage) adds nothing of its own. Without the
    # tower, whose factors a uniform wind takes linear over the step (step._extrapolated, 1 cm at the tip;
    # 7.5e-7 of RotSpeed after 0.3 s) and a field at each stage's positions.
    off = AeroOptions(tower_influence=False)
    a = run.turbine(_ConstantField(), 0.3, t_settle=0.0, backend="vm", aero_options=off)
    b = run.turbine(V0, 0.3, t_settle=0.0, backend="vm", aero_options=off)
    for name in ("RotSpeed", "qf1", "f0_1", "Wind1VelX"):
        np.testing.assert_allclose(a[name], b[name], rtol=1e-11, atol=1e-9)


def test_names_moved_out_of_run_still_import_from_it_with_a_deprecation_warning():
    # issue 14: run.py was split; its old names keep working for this release.
    from rollersim.turbine import coupled as coupled_module  # noqa: PLC0415
    from rollersim.turbine.run import (  # noqa: PLC0415
        CHUNK,
        DT_DEFAULT,
        T_SETTLE,
        TurbineResult,
        _compiled,
        build,
        check_time_step,
        initial_state,
        output_channels,
        turbine,
    )

    assert (CHUNK, DT_DEFAULT, T_SETTLE) == (step.CHUNK, 0.01, 30.0)
    assert build is coupled_module.build
    assert (initial_state, check_time_step) == (initial.initial_state, initial.check_time_step)
    assert output_channels is step.output_channels
    assert callable(_compiled)
    assert turbine is rollersim.turbine.run.turbine
    assert TurbineResult is rollersim.turbine.TurbineResult
    moved = [
        ("WindRecord", wind_input),
        ("operating_point", coupled_module),
        ("generator_rate_coefficient", coupled_module),
        ("_kinematics_function", step),
    ]
    for name, module in moved:
        message = rf"rollersim\.turbine\.run\.{name} moved to {module.__name__}"
        with pytest.warns(DeprecationWarning, match=message):
            assert getattr(run, name) is getattr(module, name)
    assert rollersim.turbine.WindRecord is wind_input.WindRecord
    with pytest.raises(AttributeError, match="no_such_name"):
        _ = run.no_such_name


# ------------------------------------------------------------------ loads by force summation (section_loads)
def test_blade_root_moment_at_rest_is_the_weight_times_its_arm(coupled):
    # Rotor locked (no accelerations), no wind, blade 1 horizontal (azimuth 90°), undeflected: the root
    # moment is the blade's weight g mb0 at its CM arm, g ∫μ(r − r_h) dr, about the coned axes. The blade
    # axis zc is horizontal; yc (against the rotation) is the shaft-normal vertical tilted by the shaft tilt,
    # so RootMxc1 = g S cos(tilt), and xc, tilted by tilt and cone, takes RootMyc1 = g S sin(tilt) cos(cone).
    c = coupled
    p = dict(zip(c.model.param_names, c.p, strict=False))
    L = section_loads.load_parameters(c.turbine, c.op.rotor_speed)
    x = np.zeros(c.nx)
    x[c.names["q12"]] = math.pi / 2
    a = np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])  # blade 1 pitched by 0.3 rad, held
    none = np.zeros((3, c.m))
    loads = section_loads.load_function(c)(x, np.zeros(c.nx), 0.0, c.p, a, np.zeros(6), none, none, L)
    root_c, root_b, tower, _, _ = (np.asarray(v) for v in loads)
    S = p["g"] * (p["mb1"] - c.turbine.blade.hub_radius * p["mb0"])
    assert root_c[0, 0] == pytest.approx(S * math.cos(p["tilt"]), rel=1e-12)
    assert root_c[1, 0] == pytest.approx(S * math.sin(p["tilt"]) * math.cos(p["cone"]), rel=1e-12)
    # ElastoDyn's pitched axes: xb = cos θ xc − sin θ yc, yb = sin θ xc + cos θ yc.
    assert root_b[0, 0] == pytest.approx(math.cos(0.3) * root_c[0, 0] - math.sin(0.3) * root_c[1, 0], rel=1e-12)
    assert root_b[1, 0] == pytest.approx(math.sin(0.3) * root_c[0, 0] + math.cos(0.3) * root_c[1, 0], rel=1e-12)
    # The tower base at rest carries the weights at their arms downwind of the tower axis, g Σ m x: the hub
    # and the blades' CMs (coned upwind by cone along the tilted shaft; their in-plane offsets cancel over
    # three blades) and the nacelle's CM; nothing about xt.
    x_hub = -p["overhang"] * math.cos(p["tilt"])
    x_blades = 3 * p["mb0"] * x_hub - 3 * p["mb1"] * math.sin(p["cone"]) * math.cos(p["tilt"])
    expected = p["g"] * (p["m_hub"] * x_hub + x_blades + p["m_nac"] * p["x_nac"])
    assert tower[1, 0] == pytest.approx(expected, rel=1e-12)
    assert abs(tower[0, 0]) < 1e-12 * abs(expected)


def test_blade_mass_moments_are_the_models_modal_integrals(coupled):
    # section_loads integrates μ s̃_k s̃_l, s̃ = (1, r, Φf cos tw, Φe cos tw, wf, we, Φf sin tw, Φe sin tw), with
    # the modal integrals' own quadrature: where the model has the integral as a parameter
    # (derive.turbine.BLADE_INTEGRALS), it is that, or the sum that makes it, to rounding (sums of ~400
    # products, 1e-13; the cos 2tw and sin 2tw integrals are differences, 1e-11 of the modal mass).
    p = dict(zip(coupled.model.param_names, coupled.p, strict=False))
    n = coupled.unpack(coupled.p)[1].shape[0]
    I = section_loads.load_parameters(coupled.turbine, coupled.op.rotor_speed)[: n * n].reshape(n, n)  # noqa: E741
    named = {
        "mb0": I[0, 0], "mb1": I[0, 1], "mb2": I[1, 1], "Gf0": I[0, 4], "Ge0": I[0, 5], "Gf1": I[1, 4],
        "Ge1": I[1, 5], "Sf_c": I[0, 2], "Se_c": I[0, 3], "Sf_s": I[0, 6], "Se_s": I[0, 7], "Sf1_c": I[1, 2],
        "Se1_c": I[1, 3], "Sf1_s": I[1, 6], "Se1_s": I[1, 7], "mff": I[2, 2] + I[6, 6], "mee": I[3, 3] + I[7, 7],
        "mfe": I[2, 3] + I[6, 7],
    }  # fmt: skip
    for name, value in named.items():
        assert value == pytest.approx(p[name], rel=1e-13), name
    doubled = {
        "Cff2": I[2, 2] - I[6, 6], "Sff2": 2 * I[2, 6], "Cee2": I[3, 3] - I[7, 7], "See2": 2 * I[3, 7],
        "Cfe2": I[2, 3] - I[6, 7], "Sfe2": I[2, 7] + I[3, 6],
    }  # fmt: skip
    for name, value in doubled.items():
        assert abs(value - p[name]) < 1e-11 * p["mee"], name


def test_root_moment_by_force_summation_against_the_mode_displacement_estimate(coupled, steady):
    # The mode-displacement estimate M = EI(root) Φ''(root) q: the single mode's root curvature times its
    # tip deflection. It must fall below the force summation: one assumed mode under-represents a load's
    # root curvature. For a uniform cantilever under a uniform load its own first mode gives 0.891 of the
    # exact qL²/2 (q_tip = 0.1267 qL⁴/EI from the modal balance, Φ''(0) = 3.516/L²); the NREL 5 MW blade,
    # stiff at the root, gives 0.85 in flap and edge. The band (0.80, 0.95) holds that, and fails a force
    # summation off by a sign, a frame or a load (the blade's weight alone is ±3.5 MN m, twice RootMxc's mean).
    c = coupled
    flap, _ = c.turbine.blade_modes(c.op.rotor_speed)
    blade = c.turbine.blade

    def root_curvature(mode):
        h = mode.node_r[1] - mode.node_r[0]
        dofs = np.array([mode.node_phi[0], mode.node_slope[0], mode.node_phi[1], mode.node_slope[1]])
        return float(beam.hermite(np.array(0.0), np.array(h), 2) @ dofs)

    k_flap = blade.flap_stiffness[0] * root_curvature(flap) / 1e3  # kN m per m of tip deflection
    for j in (1, 2, 3):
        # The modes bend about the root section's principal axes: the coned frame turned by pitch + tw(root).
        theta = np.radians(steady[f"BldPitch{j}"]) + twist_at(blade, blade.hub_radius)
        mxc, myc = steady[f"RootMxc{j}"], steady[f"RootMyc{j}"]
        m_flap = np.sin(theta) * mxc + np.cos(theta) * myc
        assert 0.80 < k_flap * np.mean(steady[f"qf{j}"]) / np.mean(m_flap) < 0.95
    # Not edgewise: turned by pitch + twist, the mean q_e is 1 % of q_f, and the flap shape's twisted curvature
    # (the twist changes along the span) puts a root edgewise moment of the same size beside k_edge q_e; the
    # in-plane direction is checked at rest (test_blade_root_moment_at_rest_is_the_weight_times_its_arm).


def test_tower_base_moments_are_thrust_times_height_and_torque_plus_the_weights(coupled, steady):
    p = dict(zip(coupled.model.param_names, coupled.p, strict=False))
    names = ("q7", "q8", "q9", "q10", "RtAeroFxh", "RtAeroMxh", "TwrBsMxt", "TwrBsMyt", "BldPitch1")
    names += tuple(f"q{k}{j}" for k in "fe" for j in (1, 2, 3))
    mean = {n: float(np.mean(steady[n])) for n in names}
    ct, st = math.cos(p["tilt"]), math.sin(p["tilt"])
    # The hub in nacelle axes; the thrust acts along the tilted shaft there.
    x_hub, z_hub = -p["overhang"] * ct, p["z_sh"] + p["overhang"] * st
    thrust = mean["RtAeroFxh"] * ((p["h_top"] + z_hub) * ct + (mean["q7"] + x_hub) * st)
    # The blades' CM along the shaft: coned upwind, moved downwind by the mean deflections along e_n, the
    # modes turned by pitch + twist (derive.turbine): ∫μ Φf cos(θ) qf − ∫μ Φe sin(θ) qe.
    qf, qe = (np.mean([mean[f"q{k}{j}"] for j in (1, 2, 3)]) for k in "fe")
    cp, sp = math.cos(math.radians(mean["BldPitch1"])), math.sin(math.radians(mean["BldPitch1"]))
    out_of_plane = (p["Sf_c"] * cp - p["Sf_s"] * sp) * qf - (p["Se_s"] * cp + p["Se_c"] * sp) * qe
    along = (-p["mb1"] * math.sin(p["cone"]) + out_of_plane * math.cos(p["cone"])) / p["mb0"]
    bodies = [
        (p["m_hub"], x_hub, z_hub),
        (3 * p["mb0"], x_hub + along * ct, z_hub - along * st),
        (p["m_nac"], p["x_nac"], p["z_nac"]),
        (p["m_top"], 0.0, 0.0),
    ]
    # Each weight at its arm on the displaced, tilted tower top (q7, q10), and the tower's own (P-delta).
    weights = p["g"] * sum(m * (mean["q7"] + x + z * mean["q10"]) for m, x, z in bodies)
    S0 = coupled.turbine.tower_planes["fore-aft"].mass_moments[0]
    tower = p["g"] * (S0[0] * mean["q7"] + S0[1] * mean["q10"])
    expected = (thrust + weights + tower) / 1e3
    # Not in the estimate: the mean inertia of the tower and the rotor over the 10-s record (the start's tower
    # oscillation, ~0.5 %) and the moment of the in-plane aerodynamic forces; measured 0.24 %.
    assert mean["TwrBsMyt"] == pytest.approx(expected, rel=0.01)
    # Roll: the aerodynamic torque along the tilted shaft, less the weights at their lateral arms (q8, q9 the
    # side-side top displacement and slope). The side-side tower mode, lightly damped (ζ = 1 %, no
    # aerodynamic damping), still swings from the start, and 10 s hold about three of its cycles: 2 %
    # (measured 0.9 %).
    weights = p["g"] * sum(m * (mean["q8"] + z * mean["q9"]) for m, _, z in bodies)
    S0 = coupled.turbine.tower_planes["side-side"].mass_moments[0]
    tower = p["g"] * (S0[0] * mean["q8"] + S0[1] * mean["q9"])
    assert mean["TwrBsMxt"] == pytest.approx((mean["RtAeroMxh"] * ct - weights - tower) / 1e3, rel=0.02)


def test_pitched_frame_channels_are_the_coned_ones_rotated_by_the_pitch(steady):
    # ElastoDyn: xb = cos θ xc − sin θ yc, yb = sin θ xc + cos θ yc, θ = BldPitch.
    th = np.radians(steady["BldPitch2"])
    c, s = np.cos(th), np.sin(th)
    np.testing.assert_allclose(steady["TipDxb2"], c * steady["OoPDefl2"] - s * steady["IPDefl2"], rtol=0, atol=1e-14)
    np.testing.assert_allclose(steady["TipDyb2"], s * steady["OoPDefl2"] + c * steady["IPDefl2"], rtol=0, atol=1e-14)
    scale = np.max(np.abs(steady["RootMyc2"]))
    np.testing.assert_allclose(steady["RootMxb2"], c * steady["RootMxc2"] - s * steady["RootMyc2"], atol=1e-12 * scale)
    np.testing.assert_allclose(steady["RootMyb2"], s * steady["RootMxc2"] + c * steady["RootMyc2"], atol=1e-12 * scale)


def test_openfast_text_output_is_read_back_by_openfast_io(steady, tmp_path):
    from openfast_io.FAST_output_reader import FASTOutputFile  # noqa: PLC0415  (NREL's reader of .out files)

    path = tmp_path / "run.out"
    path.write_text(steady.openfast_text())
    out = FASTOutputFile(str(path))
    names, units = out.info["attribute_names"], out.info["attribute_units"]
    assert names == ["Time", *steady.channels]
    unit = dict(zip(names, units, strict=True))
    # OpenFAST's own spelling of the units (OpenFAST's OutListParameters: kN-m, deg, rpm, kW, kN, m).
    assert (unit["Time"], unit["RootMxc1"], unit["BldPitch1"], unit["RotSpeed"]) == ("s", "kN-m", "deg", "rpm")
    assert (unit["GenPwr"], unit["RotThrust"], unit["OoPDefl1"]) == ("kW", "kN", "m")
    np.testing.assert_allclose(out.data[:, 0], steady.t, rtol=1e-7)
    for j, name in enumerate(steady.channels, start=1):
        # %.7e keeps 8 significant digits: a relative rounding of at most 5e-8 of each value.
        np.testing.assert_allclose(out.data[:, j], steady[name], rtol=6e-8, atol=1e-300, err_msg=name)


def test_cli_writes_an_openfast_out_file_beside_the_netcdf_that_openfast_io_reads(tmp_path):
    from openfast_io.FAST_output_reader import FASTOutputFile  # noqa: PLC0415  (NREL's reader of .out files)

    out = tmp_path / "run"
    assert _cli(["turbine", "--tmax", "1", "--t-settle", "0", "--openfast-out", "--out", str(out)]) == 0
    text = FASTOutputFile(str(out / "turbine.out"))
    names = text.info["attribute_names"]
    assert names[0] == "Time"
    with xr.open_dataset(out / "turbine.nc", engine="scipy") as ds:
        # The same run in both files: %.7e keeps 8 significant digits, a relative rounding of at most 5e-8.
        np.testing.assert_allclose(text.data[:, 0], ds["t"].values, rtol=6e-8)
        for name in ("RotSpeed", "RootMxc1"):
            np.testing.assert_allclose(text.data[:, names.index(name)], ds[name].values, rtol=6e-8, err_msg=name)


def test_cli_old_single_file_out_still_writes_that_file_and_replaces_only_its_own(tmp_path):
    out = tmp_path / "run.out"  # the 0.1 form: a file, OpenFAST's text output by its suffix
    with pytest.warns(FutureWarning, match=r"\(a file\) is deprecated: give a folder, --out DIR writes DIR/turbine.nc"):
        assert _cli(["turbine", "--t", "1", "--t-settle", "0", "--out", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert lines[6].startswith("Time\t")
    assert len(lines) == 8 + 101
    with pytest.warns(FutureWarning):
        assert _cli(["turbine", "--t", "1", "--t-settle", "0", "--out", str(out)]) == 0  # its own file: replaced
    foreign = tmp_path / "openfast.out"
    foreign.write_text("an OpenFAST run of mine\n")
    with pytest.warns(FutureWarning), pytest.raises(OutputError, match="not written by rollersim"):
        _cli(["turbine", "--t", "1", "--t-settle", "0", "--out", str(foreign)])
    assert foreign.read_text() == "an OpenFAST run of mine\n"
    with pytest.raises(InputError, match=r"--openfast-out writes turbine\.out into a folder"):
        _cli(["turbine", "--openfast-out", "--out", str(tmp_path / "x.nc")])


# --- parameter lanes (run_lanes) -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper_field():
    from rollersim.turbine.loads import LoadSpec  # noqa: PLC0415

    # The paper's field: the compiled turbine16 loop that tests/studies/test_turbine16.py uses (same grid).
    return LoadSpec(V0=V0, I=0.1, seed=1, t=3.0, turbulence="paper").field()


def _roller(freq_ratio, mu):
    return rollersim.RollerDamper.from_tuning(rollersim.nrel5mw(x0=45.0), 0.02, freq_ratio, mu)


@pytest.fixture(scope="module")
def reference16(paper_field):
    return build(paper_field, damper=_roller(0.95, 0.03), x0=45.0)


def test_a_lane_of_a_batch_equals_the_single_run_bit_for_bit(paper_field, reference16):
    from rollersim.turbine.coupled import with_damper  # noqa: PLC0415

    designs = [(0.95, 0.03), (1.0, 0.01), (0.9, 0.05)]
    alone = build(paper_field, damper=_roller(*designs[1]), x0=45.0)
    lanes = [with_damper(reference16, _roller(*d)) for d in designs]
    assert np.array_equal(lanes[1].p, alone.p)  # the lane's parameters are those `build` gives
    single = run.run(alone, 2.0, t_settle=1.0)
    batch = run.run_lanes(lanes, 2.0, t_settle=1.0, workers=2)  # on two threads, the lane in the middle
    assert single.channels.keys() == batch[1].channels.keys()
    for name, values in single.channels.items():
        assert np.array_equal(values, batch[1][name]), name
    assert single.attrs == batch[1].attrs
    # The lanes are the designs: the rollers move differently.
    assert not np.array_equal(batch[0]["theta1"], batch[1]["theta1"])


def test_lanes_that_differ_in_more_than_p_are_refused(reference16):
    import dataclasses  # noqa: PLC0415

    from rollersim.turbine.coupled import with_damper  # noqa: PLC0415

    other_wind = dataclasses.replace(reference16, wind=wind_input.FieldWind(reference16.wind._origin))
    with pytest.raises(InputError, match=r"lanes\[1\] differs from lanes\[0\] in more than its parameters"):
        run.run_lanes([reference16, other_wind], 1.0)
    with pytest.raises(InputError, match="with_damper needs a turbine16 run"):
        with_damper(dataclasses.replace(reference16, damper=None), _roller(0.95, 0.03))
    with pytest.raises(InputError, match="workers = 0"):
        run.run_lanes([reference16], 1.0, workers=0)
