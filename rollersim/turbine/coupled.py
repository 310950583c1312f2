"""What a coupled turbine run fixes: its operating point, the generated model, its parameter vector (`build`).

`build` assembles a `Coupled` run from the wind (`rollersim.turbine.wind_input`), the structure, the
aerodynamic blade, the controller and an optional roller damper:

* the steady operating point of the rigid rotor in the wind's initial speed (`operating_point`):
  region 2 from the torque law's balance with the steady BEM torque at zero pitch, region 3 at the
  reference speed with constant power and the BEM trim pitch; the blade modes are computed at that speed;
* the generated model, ``turbine13``, with a roller in each blade ``turbine16``, with a linear tuned mass damper
  (`rollersim.blade.params.LinearTMD`) in each blade ``turbine16_tmd`` (`model_for`);
* the run vector p: the model's parameters, the station values s̃ (`N_BASIS` per BEM station) and the
  operating rotor speed Ω last. Everything that varies between operating points is in p, so that one compiled
  loop (`rollersim.turbine.step`) serves them all.

The CasADi Functions of the time loop are built from a `Coupled` in `rollersim.turbine.step`, its initial state
in `rollersim.turbine.initial`; this module imports neither.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from rollersim.blade.params import LinearTMD
from rollersim.core.artefacts import Model, load_model
from rollersim.core.validation import InputError, check_range
from rollersim.turbine.airfoils import AeroBlade, nrel5mw_aero
from rollersim.turbine.bem import BEM
from rollersim.turbine.control import Baseline, steady_operating_point
from rollersim.turbine.structure import (
    TurbineStructure,
    model_parameters,
    nrel5mw_turbine,
    roller_parameters,
    tmd_parameters,
)
from rollersim.turbine.unsteady import AeroOptions, nrel5mw_tower_aero, nrel5mw_ua
from rollersim.turbine.wind_input import FieldWind, UniformWind, as_wind


# ----------------------------------------------------------------------------------------- operating point
@dataclass(frozen=True)
class OperatingPoint:
    """The steady operating point of the rigid rotor in uniform wind (BEM + the controller's steady laws).

    Attributes
    ----------
    wind_speed : float
        V0 (m/s).
    rotor_speed : float
        Ω (rad/s).
    pitch : float
        Collective pitch (rad).
    generator_torque : float
        T_g (N m, HSS).
    region : str
        ``"2"`` (torque law balances the aerodynamic torque at zero pitch) or ``"3"`` (pitch-regulated).
    aero_torque, thrust, power : float
        Steady BEM rotor torque (N m), thrust (N) and mechanical power (W).
    """

    wind_speed: float
    rotor_speed: float
    pitch: float
    generator_torque: float
    region: str
    aero_torque: float
    thrust: float
    power: float


def operating_point(
    wind_speed: float, bem: BEM, controller: Baseline, *, cone: float = 0.0, tilt: float = 0.0
) -> OperatingPoint:
    """Steady operating point at `wind_speed` (m/s): `rollersim.turbine.control.steady_operating_point`.

    Region 2 (and 1½, 2½) by the balance of the steady BEM torque at zero pitch with the torque law; region 3
    at the reference speed with the trim pitch. Rigid rotor with the structure's precone and shaft tilt
    `cone`, `tilt` (rad; `build` passes the turbine's), which the coupled model has too: without them the
    NREL 5 MW's trim sits 0.5 % fast in region 2 and 0.15° of pitch high in region 3, a start-up
    transient the run had to settle.

    Raises
    ------
    InputError
        The wind is below cut-in (no torque balance) or beyond what pitching can regulate.
    rollersim.turbine.bem.ConvergenceError
        The steady BEM or a trim solve failed, naming the station and the wind speed.
    """
    V = check_range("V0", wind_speed, 0, lo_open=True, unit="m/s")
    return _operating_point(V, bem.blade, bem.options, controller, float(cone), float(tilt))


@functools.lru_cache(maxsize=64)
def _operating_point(V: float, blade, options, controller: Baseline, cone: float, tilt: float) -> OperatingPoint:
    """`operating_point` once per (V, blade, BEM options, controller, cone, tilt) in a process.

    A command builds the same operating point several times (its checks, the linearisation, the loads' compile
    and run); each trim is some 80 steady BEM solves. A blade is its own key (a deck read again is a new blade).
    """
    op = steady_operating_point(BEM(blade, options), V, controller, cone=cone, tilt=tilt)
    region = "3" if op["pitch"] > 0 else "2"
    return OperatingPoint(
        V, op["rotor_speed"], op["pitch"], op["gen_torque"], region, op["aero_torque"], op["thrust"], op["power_mech"]
    )


# ---------------------------------------------------------------------------------------- the coupled model
@functools.cache
def generator_rate_coefficient(model: Model) -> float:
    """α/N in ω_gen = α q̇12 + q̇13 (the ``{model}_rotor`` output).

    0 when q13 is the generator's angle relative to the nacelle, 1 when it is that angle minus N q12 (−N × the
    drivetrain twist). The generator angle is then φ_gen = α q12 + q13 and the twist q12 − φ_gen/N, whichever
    convention the artefacts use (the interface changed between versions).
    """
    nx = len(model.state_names)
    x = ca.SX.sym("x", nx)
    p = ca.SX.sym("p", len(model.param_names))
    _, _, omega_gen, _, _ = model.function("rotor")(x, 0, p)
    k = nx // 2 + model.state_names.index("q12")
    grad = ca.Function("d", [x, p], [ca.jacobian(omega_gen, x)[k]])
    gear = np.ones(len(model.param_names))
    gear[model.param_names.index("N_gear")] = 97.0
    return float(grad(np.zeros(nx), gear)) / 97.0


@functools.cache
def loaded_dofs(model: Model) -> tuple[int, ...]:
    """The DOFs some blade station's velocity depends on: the nonzero columns of ``{model}_basis``'s J_n, J_t.

    The loads' virtual work acts on these alone (`rollersim.turbine.step`), so the step's load history carries
    them alone. The basis is called on symbols, its blade index too, so the columns are every blade's.
    """
    basis = model.function("basis")
    args = [ca.SX.sym(basis.name_in(i), basis.sparsity_in(i)) for i in range(basis.n_in())]
    Jn, Jt = basis(*args)[:2]
    return tuple(sorted({*ca.sparsify(Jn).sparsity().get_col(), *ca.sparsify(Jt).sparsity().get_col()}))


@dataclass(frozen=True, eq=False)
class Coupled:
    """Everything a run fixes: the generated model, its parameters, the BEM, the controller, the wind.

    Build with `build`; `step`, `chunk` and `observe` are the CasADi Functions of the time loop.
    """

    model: Model
    variant: str
    p: np.ndarray
    bem: BEM
    controller: Baseline
    wind: UniformWind | FieldWind
    stations: np.ndarray
    op: OperatingPoint
    turbine: TurbineStructure
    blade2: dict
    damper: object = None
    names: dict = field(default_factory=dict)
    aero_options: AeroOptions = field(default_factory=AeroOptions)
    ua: tuple = ()
    tower_table: tuple = ()

    @property
    def tmd(self) -> bool:
        """Whether the blades carry linear TMDs (``turbine16_tmd``, coordinates z1..z3) rather than rollers."""
        return isinstance(self.damper, LinearTMD)

    @property
    def nq(self) -> int:
        """Number of DOFs."""
        return len(self.model.state_names) // 2

    @property
    def nx(self) -> int:
        """Number of structural states."""
        return len(self.model.state_names)

    @property
    def m(self) -> int:
        """Number of BEM stations (all blades)."""
        return self.stations.shape[1]

    @property
    def n_dbemt(self) -> int:
        """Number of dynamic-inflow states: y and v, axial and tangential, per station (0 when off)."""
        return 0 if self.aero_options.dbemt == "off" else 4 * self.m

    @property
    def n_stall(self) -> int:
        """Number of dynamic-stall states: f_s per station (0 when off)."""
        return self.m if self.aero_options.dynamic_stall else 0

    @property
    def loaded(self) -> tuple[int, ...]:
        """The DOFs that the aerodynamic loads act on (`loaded_dofs`): turbine16's all but q13 and the rollers."""
        return loaded_dofs(self.model)

    @property
    def n_history(self) -> int:
        """Number of carried load states: the generalised aerodynamic forces of the two previous steps."""
        return 2 * len(self.loaded)

    @property
    def nz(self) -> int:
        """Size of the augmented state: structure, φ0, controller (4), pitch (3), DBEMT, dynamic stall, loads."""
        return self.nx + self.m + 4 + 3 + self.n_dbemt + self.n_stall + self.n_history

    def split_loads(self, z):
        """The generalised aerodynamic forces on `loaded` at the previous step's start and the one before."""
        n = len(self.loaded)
        k = self.nz - self.n_history
        return z[k : k + n], z[k + n : k + 2 * n]

    def split(self, z):
        """x, φ0, controller state, pitch of an augmented state (the aerodynamic states: `split_aero`)."""
        nx, m = self.nx, self.m
        return z[:nx], z[nx : nx + m], z[nx + m : nx + m + 4], z[nx + m + 4 : nx + m + 7]

    def split_aero(self, z):
        """The aerodynamic states: DBEMT y, v (2m each), f_s (m); each empty when off.

        v holds the axial then the tangential induced velocity (m/s).
        """
        k = self.nx + self.m + 7
        nd = self.n_dbemt // 2
        return z[k : k + nd], z[k + nd : k + 2 * nd], z[k + 2 * nd : k + 2 * nd + self.n_stall]

    def pidx(self, name: str) -> int:
        """Position of a model parameter in p."""
        return self.model.param_names.index(name)

    @property
    def n_model(self) -> int:
        """Number of model parameters (p holds them first, then the station values)."""
        return len(self.model.param_names)

    def unpack(self, p):
        """The model's parameters and the station values s̃ (`N_BASIS` × m, `_stations`) of a run vector p."""
        k = self.n_model
        return p[:k], ca.reshape(p[k : k + N_BASIS * self.m], N_BASIS, self.m)

    def operating_speed(self, p):
        """The operating rotor speed Ω (rad/s) of a run vector p: its last entry (the 2-DOF model's Ω for f0)."""
        return p[self.n_model + N_BASIS * self.m]


#: Basis points of the affine station kinematics per blade: s̃ = (1, r, Φf cos tw, Φe cos tw, wf, we, Φf sin tw,
#: Φe sin tw), tw the structural twist (derive/turbine.py: the modes act along the twisted principal axes).
N_BASIS = 8


# ------------------------------------------------------------------------------------------ building a run
def _stations(turbine: TurbineStructure, bem: BEM, Omega: float) -> np.ndarray:
    """The ``{model}_station`` input s (8 × 3n) at the BEM stations, blade-major.

    s = (blade, r, Φf cos tw, Φe cos tw, wf, we, Φf sin tw, Φe sin tw) with tw the structural twist at r.
    """
    shapes = turbine.station_shapes(bem.r, Omega)
    pf, pe, c, s = shapes["phi_f"], shapes["phi_e"], np.cos(shapes["twist"]), np.sin(shapes["twist"])
    rows = [bem.r, pf * c, pe * c, shapes["w_f"], shapes["w_e"], pf * s, pe * s]
    return np.hstack([np.vstack([np.full(bem.n, float(j)), *rows]) for j in range(3)])


def blade2_parameters(values: dict, Omega: float, damper, eps: float) -> dict:
    """The 2-DOF model's parameters from the turbine's own (channels.F0_DEFINITION).

    Those of ``blade``, ``blade_roller`` or, with a `LinearTMD`, ``blade_tmd`` (its spring kt and dashpot ct).
    """
    out = {
        "m0": values["mee"],
        "k0": values["ke"] + Omega**2 * values["Ge1"],
        "c0": values["ce"],
        "Omega": Omega,
        "g": values["g"],
    }
    if isinstance(damper, LinearTMD):
        out |= {k: values[k] for k in ("m", "kt", "ct", "a", "b", "x0")}
    elif damper is not None:
        out |= {k: values[k] for k in ("me", "m", "Re", "a", "b", "x0", "mu")} | {"eps": eps}
    return out


def model_for(damper) -> str:
    """The generated model of a run with `damper` in each blade: turbine13 (None), turbine16_tmd, turbine16."""
    if damper is None:
        return "turbine13"
    return "turbine16_tmd" if isinstance(damper, LinearTMD) else "turbine16"


def damper_parameters(turbine: TurbineStructure, damper, x0: float, Omega: float) -> dict[str, float]:
    """The damper's entries of the model's parameters: `tmd_parameters` or `roller_parameters`."""
    make = tmd_parameters if isinstance(damper, LinearTMD) else roller_parameters
    return make(turbine, damper, x0, Omega)


def build(
    wind,
    *,
    turbine: TurbineStructure | None = None,
    aero: AeroBlade | None = None,
    controller: Baseline | None = None,
    damper=None,
    x0: float = 45.0,
    friction: str = "sign",
    eps: float | None = None,
    aero_options: AeroOptions | None = None,
) -> Coupled:
    """Assemble a coupled run: operating point at the wind's initial speed, parameters, stations.

    Parameters
    ----------
    wind : float, callable, WindRecord or field
        See `as_wind`.
    turbine, aero, controller : optional
        Structure (default `nrel5mw_turbine`), aerodynamic blade (default `nrel5mw_aero`), controller
        (default the NREL 5 MW `Baseline`).
    damper : rollersim.RollerDamper or rollersim.LinearTMD, optional
        A roller in each blade at `x0` (m from the rotor apex): the model becomes ``turbine16``; a linear TMD in
        each blade there: ``turbine16_tmd``.
    friction : {"sign", "smooth"}
        Roller friction sign(θ̇) or tanh(θ̇/ε) (turbine16 only: a TMD refuses "smooth").
    eps : float, optional
        ε of the smooth friction (rad/s); default the model's (turbine16 only).
    aero_options : rollersim.turbine.unsteady.AeroOptions, optional
        The aerodynamic switches (default: the reference deck's, `AeroOptions()`). Dynamic stall takes the
        shipped NREL 5 MW UA parameters and the tower influence its AeroDyn tower table.
    """
    wind = as_wind(wind)
    aero_options = aero_options or AeroOptions()
    if not isinstance(aero_options, AeroOptions):
        raise InputError(f"aero_options = {aero_options!r}; it must be a rollersim.turbine.unsteady.AeroOptions")
    turbine = turbine or nrel5mw_turbine()
    aero = aero or nrel5mw_aero()
    controller = controller or Baseline(gear_ratio=turbine.gear_ratio)
    if friction not in ("sign", "smooth"):
        raise InputError(f"friction = {friction!r}; allowed: 'sign', 'smooth'")
    if isinstance(damper, LinearTMD) and (friction != "sign" or eps is not None):
        raise InputError("friction and eps are the roller's friction: a LinearTMD has a linear dashpot, no friction")
    turbine.check_static_stability()  # before any computation: a structure that buckles has no modes
    bem = BEM(aero)
    op = operating_point(
        wind.mean, bem, controller, cone=math.radians(turbine.cone_deg), tilt=math.radians(turbine.tilt_deg)
    )
    values = model_parameters(turbine, op.rotor_speed)
    model, variant = load_model(model_for(damper)), ""
    if damper is not None:
        check_range("x0", x0, aero.hub_radius, aero.tip_radius, unit="m")
        values |= damper_parameters(turbine, damper, x0, op.rotor_speed)
    if damper is not None and not isinstance(damper, LinearTMD):
        variant = "smooth" if friction == "smooth" else ""
        eps_default = model.manifest["derivation"]["options"].get("eps_default", 1e-3)
        values["eps"] = check_range("eps", eps, 0, lo_open=True, unit="rad/s") if eps is not None else eps_default
    missing = [n for n in model.param_names if n not in values]
    if missing:
        raise InputError(f"the structure gives no value for {', '.join(missing)} (model {model.name})")
    stations = _stations(turbine, bem, op.rotor_speed)
    s_tilde = np.vstack([np.ones(stations.shape[1]), stations[1:]])
    p = np.concatenate([[values[n] for n in model.param_names], s_tilde.ravel(order="F"), [op.rotor_speed]])
    names = {n: i for i, n in enumerate(model.state_names[: len(model.state_names) // 2])}
    return Coupled(
        model=model,
        variant=variant,
        p=p,
        bem=bem,
        controller=controller,
        wind=wind,
        stations=stations,
        op=op,
        turbine=turbine,
        blade2=blade2_parameters(values, op.rotor_speed, damper, values.get("eps", 1e-3)),
        damper=damper,
        names=names,
        aero_options=aero_options,
        ua=nrel5mw_ua() if aero_options.dynamic_stall else (),
        tower_table=nrel5mw_tower_aero() if aero_options.tower_influence else (),
    )


def with_damper(c: Coupled, damper) -> Coupled:
    """`c` with another damper in each blade at the same x0: a lane of a batch (`rollersim.turbine.run.run_lanes`).

    Only the damper's entries of p change (`damper_parameters` at the run's x0 and operating speed), so the
    lane shares `c`'s operating point, structure, wind and compiled loop; built as `build` would build it with
    `damper`, to the last bit of p, without the operating point's trim and the blade's modal analysis again.

    Raises
    ------
    InputError
        `c` has no damper (a turbine13 run has no roller parameters to change), or `damper` is of the other
        kind (a roller's run is a turbine16 one, a TMD's a turbine16_tmd one).
    """
    if c.damper is None:
        raise InputError("with_damper needs a turbine16 run (built with a damper); this one has none")
    if model_for(damper) != c.model.name:
        kind = type(damper).__name__
        raise InputError(f"damper = {kind}: this run is a {c.model.name} one; build a run with this damper instead")
    p = c.p.copy()
    x0 = float(c.p[c.pidx("x0")])
    values = damper_parameters(c.turbine, damper, x0, c.op.rotor_speed)
    for name, v in values.items():
        p[c.pidx(name)] = v
    full = dict(zip(c.model.param_names, p[: c.n_model], strict=True))
    blade2 = blade2_parameters(full, c.op.rotor_speed, damper, full.get("eps", 1e-3))
    return replace(c, p=p, damper=damper, blade2=blade2)
