"""Aerodynamics that follow the motion: the run's aerodynamic switches and their models (issue 16, point 2).

`AeroOptions` holds the switches of a coupled run (defaults after the shipped NREL 5 MW AeroDyn 15 deck);
`rollersim.turbine.step` builds them into the compiled step. The models, each a small CasADi Function:

* **Induction** (``induction``): ``"quasi-steady"`` re-solves the BEM induction with the relative inflow
  *including the blade's structural velocity* at the step start, as AeroDyn 15's quasi-steady BEMT does
  (AeroDyn theory manual, BEMT: the element inflow V_x, V_y holds the wind minus the structural motion);
  ``"frozen"`` takes the wind and the rigid rotation only (the earlier baseline, notes-free form:
  vx0 = V·e_n, vy0 = Ω r cos(cone)). Either way φ0 takes one safeguarded Newton step per time step
  (`rollersim.turbine.bem.BEM.induction_function`).
* **Dynamic inflow** (``dbemt``): Øye's model as AeroDyn's DBEMT (S. Øye, "Tjæreborg wind turbine: 4th
  dynamic inflow measurement", DTU AFM-Notat VK-204, 1991; M. Hansen, *Aerodynamics of Wind Turbines*, 2nd ed.,
  2008, §12; AeroDyn's DBEMT_Mod 1 and 2). Two first-order filters on the quasi-steady induced velocity
  v_qs = (a V_x, a' V_y) of each station: v_int + τ1 v̇_int = v_qs + k τ1 v̇_qs, v + τ2 v̇ = v_int, k = 0.6;
  τ1 = tau1_const (``"constant"``, DBEMT_Mod 1) or τ1 = 1.1/(1 − 1.3 min(ā, 0.5)) R/Ū (``"time-dependent"``,
  DBEMT_Mod 2; ā the rotor-mean axial induction, Ū the rotor-mean axial inflow); τ2 = (0.39 − 0.26 (r/R)²) τ1.
  With y = v_int − k v_qs the first filter needs no derivative of v_qs: τ1 ẏ = (1 − k) v_qs − y (exact for
  constant τ1). Four states per station (y and v, axial and tangential), advanced once per time step
  (`dbemt_update_function`: exact exponential for v_qs held over the step, the second filter driven by the
  mid-step v_int).
* **Dynamic stall** (``dynamic_stall``): Øye's one-state model, AeroDyn's UA_Mod = 6 (Øye 1991; AeroDyn
  theory manual, "Unsteady aerodynamics", Oye model). The separation state f_s relaxes to the static
  separation function, ḟ_s = (f_s^st(α) − f_s)/T_f, T_f = T_f0 T_u, T_u = c/(2 U) ∈ [0.001, 50] s, and the
  lift is C_l = f_s C_l,inv(α) + (1 − f_s) C_l,fs(α), C_l,inv = C_lα (α − α0), written about the static polar
  as C_l^st + (f_s − f_s^st)(C_l,inv − C_l,fs) (`oye_lift`: the same where f_s^st < 1, and the static polar
  exactly at f_s = f_s^st where f_s^st is clipped to 1); f_s^st and C_l,fs from the
  static polar (Hansen, Gaunaa, Madsen, Risø-R-1354, 2004): f_s^st = min{[2 √(C_l/(C_lα(α − α0))) − 1]², 1}
  near α0 and 0 beyond where it first reaches 0 on either side, C_l,fs = (C_l − C_lα(α − α0) f_s^st)/(1 − f_s^st)
  (C_l/2 where f_s^st = 1). Drag and moment stay static. α0, C_lα (the file's C_nalpha) and T_f0 come from
  the airfoil files' UA data (`read_ua_parameters`, shipped as ``rollersim/data/nrel5mw_ua.csv``). One state
  per station, advanced once per time step by the exact exponential for α and U held (`dynamic_stall_update_function`);
  the loads at each step start use f_s with that instant's α, so attached-flow aerodynamic damping is
  unchanged. **Not** AeroDyn's UA_Mod 3 (Beddoes–Leishman, Minnema/Pierce), which the deck names: that
  model works on C_n and C_c with compressible indicial functions (circulatory lag states A1, b1, A2, b2,
  impulsive terms with T_p), a lagged separation point through T_f0 and the Kirchhoff f', leading-edge
  vortex lift with T_V0, T_VL and the critical Cn1/Cn2, and drag and moment hysteresis. Øye's model keeps only
  the trailing-edge separation lag: it has no attached-flow (Theodorsen/Wagner) lag, no vortex shedding and
  no C_d/C_m dynamics, and the 3/4-chord angle has no pitch-rate term (the model has no torsion). AeroDyn's
  UACutout blending is not needed: beyond stall f_s^st = 0 and the lift is the static one.
* **Tower potential flow** (``tower_influence``): AeroDyn's TwrPotent = 1 (AeroDyn theory manual, tower
  influence; Bak et al., 2001) on the wind at each blade station, in the tower's frame (x downwind, y lateral
  from the tower centre line at the station's height): u = U [1 − (D/2)² (x² − y²)/(x² + y²)²],
  v = U 2 (D/2)² x y/(x² + y²)², with D interpolated in the AeroDyn tower table (TwrElev, TwrDiam, shipped as
  ``rollersim/data/nrel5mw_aero_tower.csv``) and zero above the table's top. The centre line is displaced
  with the tower top (q7, q8) by the static cantilever shape ζ²(3 − ζ)/2, ζ = z/h_top; a point closer to it
  than D/2 is taken radially out to the surface (the formula is singular on the axis).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from rollersim.core.outputs import atomic_write_text
from rollersim.core.validation import InputError, check_range
from rollersim.turbine.aerodyn import _text_lines, parse_aerodyn_main
from rollersim.turbine.airfoils import NREL5MW_AERODYN_FILE, Polar

#: Induction modes and DBEMT modes `AeroOptions` accepts (DBEMT: off, DBEMT_Mod 1, DBEMT_Mod 2).
INDUCTION_MODES = ("quasi-steady", "frozen")
DBEMT_MODES = ("off", "constant", "time-dependent")
#: Øye's k of the first dynamic-inflow filter (Hansen 2008, §12; AeroDyn DBEMT).
DBEMT_K = 0.6
#: Plateau of T_u = c/(2U) (s), as AeroDyn's UA (theory manual, time constants).
TU_MIN, TU_MAX = 0.001, 50.0
#: Within this of α0 (rad) f_s^st = 1: there C_l/C_l,inv of a tabulated polar is 0/0 noise (the NREL 5 MW
#: files' α0 lies up to 0.6° off their tables' zero-lift angle, which gave f_s^st = 0 at one row beside α0).
ALPHA0_BAND = math.radians(2.0)
#: f_s^st counts as 1 (attached) above this, where C_l,fs takes its limit C_l/2 (-).
_F_ATTACHED = 1.0 - 1e-9
#: What the tower diameter may lose to dropped kinks of its table (m): the AeroDyn table gives it to the mm,
#: and the NREL 5 MW's near-equal slopes (its elevations are rounded) differ by 0.3 mm over the tower.
TOWER_DIAMETER_TOL = 1e-3
#: Shipped data files.
UA_CSV = "nrel5mw_ua.csv"
TOWER_CSV = "nrel5mw_aero_tower.csv"
#: The UA keywords shipped (AirfoilInfo v1 names), angles in deg in the files.
UA_COLUMNS = ("alpha0", "alpha1", "alpha2", "C_nalpha", "T_f0", "T_V0", "T_p", "Cn1", "Cn2", "Cd0", "Cm0")
#: AirfoilInfo v1 defaults of the shipped keywords that a file may give as "default" (AeroDyn input manual).
UA_DEFAULTS = {"T_f0": 3.0, "T_V0": 6.0, "T_p": 1.7}
_UA_HEADER = """\
# rollersim unsteady-aerodynamics parameters, one row per airfoil (AeroDyn AFNames order).
# Written by rollersim.turbine.unsteady.write_ua_csv; read by load_ua_csv. Values as in the AirfoilInfo v1
# files' first table: alpha0, alpha1, alpha2 (deg), C_nalpha (1/rad), T_f0, T_V0, T_p (-), Cn1, Cn2, Cd0, Cm0 (-).
"""
_TOWER_HEADER = """\
# rollersim tower aerodynamic table (AeroDyn 15 TwrElev, TwrDiam) for the tower potential-flow influence.
# Written by rollersim.turbine.unsteady.write_tower_csv; read by load_tower_csv. elevation (m above the
# ground, onshore), diameter (m).
"""
NREL5MW_UNSTEADY_SOURCE = (
    "NREL 5 MW reference turbine (Jonkman et al. 2009, NREL/TP-500-38060), OpenFAST r-test deck: AeroDyn 15 main "
    "file NRELOffshrBsline5MW_Onshore_AeroDyn15.dat and its airfoil files Airfoils/*.dat. Parsed by "
    "rollersim.turbine.unsteady"
)


@dataclass(frozen=True)
class AeroOptions:
    """The aerodynamic switches of a coupled run (defaults: the shipped NREL 5 MW AeroDyn 15 deck).

    Attributes
    ----------
    induction : {"quasi-steady", "frozen"}
        Induction from the motion-inclusive inflow (AeroDyn's BEMT, default) or from wind and rigid rotation.
    dbemt : {"off", "constant", "time-dependent"}
        Øye's dynamic inflow: off (deck Wake_Mod = 1, default), DBEMT_Mod 1 or 2.
    tau1_const : float
        τ1 of DBEMT_Mod 1 (s), the deck's tau1_const = 4.
    dynamic_stall : bool
        Øye's dynamic stall (UA_Mod 6 in place of the deck's UA_Mod = 3, see the module docstring); default on.
    tower_influence : bool
        Tower potential flow (deck TwrPotent = 1); default on.
    """

    induction: str = "quasi-steady"
    dbemt: str = "off"
    tau1_const: float = 4.0
    dynamic_stall: bool = True
    tower_influence: bool = True

    def __post_init__(self) -> None:
        if self.induction not in INDUCTION_MODES:
            raise InputError(f"induction = {self.induction!r}; allowed: {', '.join(map(repr, INDUCTION_MODES))}")
        if self.dbemt not in DBEMT_MODES:
            raise InputError(f"dbemt = {self.dbemt!r}; allowed: {', '.join(map(repr, DBEMT_MODES))}")
        # τ1 below 0.01 s would be faster than a time step; above 100 s it is no wake a rotor has (R/V ≈ 3-20 s).
        object.__setattr__(self, "tau1_const", check_range("tau1_const", self.tau1_const, 0.01, 100.0, unit="s"))
        for name in ("dynamic_stall", "tower_influence"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"{name} = {getattr(self, name)!r}; allowed: True, False")

    @property
    def tag(self) -> str:
        """A short name of the option set, part of the compiled Functions' names."""
        parts = ["qs" if self.induction == "quasi-steady" else "fz"]
        if self.dbemt != "off":
            parts.append("dbemt1" if self.dbemt == "constant" else "dbemt2")
            if self.dbemt == "constant":
                parts.append(f"t{self.tau1_const:g}".replace(".", "p"))
        parts += ["ds"] * self.dynamic_stall + ["tw"] * self.tower_influence
        return "_".join(parts)

    def attrs(self) -> dict:
        """The options as output attributes (``aero_*``)."""
        return {
            "aero_induction": self.induction,
            "aero_dbemt": self.dbemt,
            "aero_tau1_const": self.tau1_const,
            "aero_dynamic_stall": "oye (UA_Mod 6)" if self.dynamic_stall else "off",
            "aero_tower_influence": "potential flow (TwrPotent 1)" if self.tower_influence else "off",
        }


# ------------------------------------------------------------------------------------------- data: UA, tower
@dataclass(frozen=True)
class UAParameters:
    """Unsteady-aerodynamics parameters of one airfoil (AirfoilInfo v1, first table).

    Attributes
    ----------
    name : str
        Airfoil name (file stem).
    values : dict
        `UA_COLUMNS` → value; alpha0/1/2 in deg as in the file, C_nalpha 1/rad, the rest dimensionless.
    """

    name: str
    values: dict

    @property
    def alpha0(self) -> float:
        """Zero-lift angle of attack (rad)."""
        return math.radians(self.values["alpha0"])

    @property
    def lift_slope(self) -> float:
        """C_lα about α0 (1/rad): the file's C_nalpha."""
        return self.values["C_nalpha"]

    @property
    def t_f0(self) -> float:
        """Øye's dimensionless separation time constant T_f0 (-)."""
        return self.values["T_f0"]


def read_ua_parameters(paths) -> tuple[UAParameters, ...]:
    """The `UA_COLUMNS` of each AirfoilInfo v1 file's first table (``<value> <keyword>`` lines; own reader).

    Raises
    ------
    InputError
        A missing file, a table without UA data (InclUAdata false), a missing keyword or a value that is
        not a number (``"default"`` is allowed where AeroDyn has a default, `UA_DEFAULTS`), naming the line.
    """
    out = []
    for path in map(Path, paths):
        if not path.is_file():
            raise InputError(f"{path}: no such airfoil file")
        lines = _text_lines(path)
        found: dict[str, float] = {}
        for number, line in enumerate(lines, start=1):
            tokens = line.split()
            if len(tokens) < 2:
                continue
            if tokens[1] == "InclUAdata" and tokens[0].strip('"').lower() not in ("true", "t"):
                raise InputError(f"{path}, line {number}: InclUAdata = {tokens[0]}; dynamic stall needs the UA data")
            if tokens[1] == "NumAlf":  # the end of the first table's header
                break
            if tokens[1] in UA_COLUMNS and tokens[1] not in found:
                if "default" in tokens[0].lower() and tokens[1] in UA_DEFAULTS:
                    found[tokens[1]] = UA_DEFAULTS[tokens[1]]
                    continue
                try:
                    found[tokens[1]] = float(tokens[0])
                except ValueError:
                    raise InputError(f"{path}, line {number}: {tokens[1]} = {tokens[0]!r} is not a number") from None
        missing = [k for k in UA_COLUMNS if k not in found]
        if missing:
            raise InputError(f"{path}: the first table lacks the UA keyword(s) {', '.join(missing)}")
        out.append(UAParameters(path.stem, {k: found[k] for k in UA_COLUMNS}))
    return tuple(out)


def read_tower_table(aerodyn_main) -> tuple[np.ndarray, np.ndarray]:
    """TwrElev and TwrDiam (m) of an AeroDyn 15 main file's tower table (NumTwrNds rows after two header lines).

    Raises
    ------
    InputError
        No NumTwrNds, fewer rows than it says, a non-number, elevations not increasing or a diameter ≤ 0.
    """
    path = Path(aerodyn_main)
    parse_aerodyn_main(path)  # the file's own checks first
    lines = _text_lines(path)
    hits = [i for i, line in enumerate(lines) if line.split()[1:2] == ["NumTwrNds"]]
    if len(hits) != 1:
        raise InputError(f"{path}: keyword NumTwrNds must be given once")
    i = hits[0]
    try:
        n = int(lines[i].split()[0])
        rows = [[float(v) for v in lines[i + 3 + k].split()[:2]] for k in range(n)]
    except (ValueError, IndexError):
        raise InputError(f"{path}, line {i + 1}: NumTwrNds must be followed by its table of numbers") from None
    table = np.array(rows).reshape(-1, 2)
    if n < 2 or np.any(np.diff(table[:, 0]) <= 0) or np.any(table[:, 1] <= 0):
        raise InputError(f"{path}, line {i + 1}: the tower table needs ≥ 2 rows, TwrElev increasing and TwrDiam > 0")
    return table[:, 0], table[:, 1]


def write_ua_csv(params, path) -> Path:
    """Write UA parameters (`read_ua_parameters`) in the project's format, atomically."""
    text = _UA_HEADER + f"# source = {NREL5MW_UNSTEADY_SOURCE}\n" + "airfoil," + ",".join(UA_COLUMNS) + "\n"
    text += "".join(p.name + "," + ",".join(repr(p.values[k]) for k in UA_COLUMNS) + "\n" for p in params)
    return atomic_write_text(Path(path), text)


def write_tower_csv(elevation, diameter, path) -> Path:
    """Write the tower table (`read_tower_table`) in the project's format, atomically."""
    text = _TOWER_HEADER + f"# source = {NREL5MW_UNSTEADY_SOURCE}\nelevation,diameter\n"
    text += "".join(f"{float(z)!r},{float(d)!r}\n" for z, d in zip(elevation, diameter, strict=True))
    return atomic_write_text(Path(path), text)


def _csv_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    rows = [line.split(",") for line in path.read_text().splitlines() if line.strip() and not line.startswith("#")]
    return rows[0], rows[1:]


def load_ua_csv(path) -> tuple[UAParameters, ...]:
    """Read a file written by `write_ua_csv`."""
    header, rows = _csv_rows(Path(path))
    if header != ["airfoil", *UA_COLUMNS]:
        raise InputError(f"{path}: header must be airfoil,{','.join(UA_COLUMNS)}")
    return tuple(UAParameters(r[0], {k: float(v) for k, v in zip(UA_COLUMNS, r[1:], strict=True)}) for r in rows)


def load_tower_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a file written by `write_tower_csv`: elevation and diameter (m)."""
    header, rows = _csv_rows(Path(path))
    if header != ["elevation", "diameter"]:
        raise InputError(f"{path}: header must be elevation,diameter")
    table = np.array(rows, dtype=float)
    return table[:, 0], table[:, 1]


@functools.cache
def nrel5mw_ua() -> tuple[UAParameters, ...]:
    """The NREL 5 MW airfoils' UA parameters shipped with rollersim (AFNames order)."""
    with resources.as_file(resources.files("rollersim") / "data" / UA_CSV) as path:
        return load_ua_csv(path)


@functools.cache
def nrel5mw_tower_aero() -> tuple[np.ndarray, np.ndarray]:
    """The NREL 5 MW AeroDyn tower table shipped with rollersim: elevation, diameter (m)."""
    with resources.as_file(resources.files("rollersim") / "data" / TOWER_CSV) as path:
        return load_tower_csv(path)


def nrel5mw_unsteady_from_openfast(folder):
    """UA parameters and tower table from the public deck in `folder` (how the shipped CSVs were made)."""
    main = Path(folder) / NREL5MW_AERODYN_FILE
    return read_ua_parameters(parse_aerodyn_main(main)["airfoil_files"]), read_tower_table(main)


# ------------------------------------------------------------------------------------------------ dynamic stall
def oye_tables(polar: Polar, ua: UAParameters) -> tuple[np.ndarray, np.ndarray]:
    """f_s^st and C_l,fs on the polar's angles (module docstring; Hansen, Gaunaa, Madsen 2004).

    An airfoil without lift slope (a cylinder, C_lα = 0) is fully separated: f_s^st = 0, C_l,fs = C_l. Within
    `ALPHA0_BAND` of α0 the flow is attached, f_s^st = 1.
    """
    alpha, cl = polar.alpha, polar.cl
    slope, a0 = ua.lift_slope, ua.alpha0
    if slope <= 0:
        return np.zeros(alpha.size), cl.copy()
    lin = slope * (alpha - a0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(np.abs(lin) > 1e-12, cl / lin, 1.0)
    f = np.minimum((2 * np.sqrt(np.maximum(ratio, 0.0)) - 1) ** 2, 1.0)
    f[ratio <= 0.25] = 0.0  # [2√x − 1]² reaches 0 at x = 1/4; beyond, the flow stays separated
    f[np.abs(alpha - a0) < ALPHA0_BAND] = 1.0
    above = np.flatnonzero((alpha > a0) & (f == 0))
    below = np.flatnonzero((alpha < a0) & (f == 0))
    if above.size:
        f[above[0] :] = 0.0  # kept at 0 once it has reached 0 on that side of α0
    if below.size:
        f[: below[-1] + 1] = 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        clfs = np.where(f < _F_ATTACHED, (cl - lin * f) / (1 - f), cl / 2)
    return f, clfs


def dynamic_stall_lookups(polars, ua_params) -> list[ca.Function]:
    """Per airfoil, a linear interpolant α → (C_l, C_d, f_s^st, C_l,inv − C_l,fs) on the polar's angles.

    C_l,inv is linear in α, so the interpolated difference is C_l,inv minus the interpolated C_l,fs exactly.
    """
    if len(ua_params) != len(polars):
        raise InputError(f"UA parameters for {len(ua_params)} airfoils; the blade has {len(polars)}")
    out = []
    for p, ua in zip(polars, ua_params, strict=True):
        f, clfs = oye_tables(p, ua)
        data = np.column_stack([p.cl, p.cd, f, ua.lift_slope * (p.alpha - ua.alpha0) - clfs]).ravel()
        out.append(ca.interpolant(f"polar_ds_{p.name}", "linear", [p.alpha], data))
    return out


def oye_lift(table_row, fs):
    """Øye's lift from a `dynamic_stall_lookups` row at α: C_l^st(α) + (f_s − f_s^st(α)) (C_l,inv(α) − C_l,fs(α)).

    Equal to f_s C_l,inv + (1 − f_s) C_l,fs (Øye; AeroDyn UA_Mod 6) wherever f_s^st < 1, since C_l,fs is defined
    by f_s^st C_l,inv + (1 − f_s^st) C_l,fs = C_l^st; written about the static polar, it returns that polar
    exactly at f_s = f_s^st, also where f_s^st is clipped to 1 (C_l^st above C_lα (α − α0)) and between table
    rows, so that a steady state is the quasi-steady model's.
    """
    return table_row[0] + (fs - table_row[2]) * table_row[3]


def separation_time_constant(chord, speed, t_f0):
    """T_f = T_f0 T_u, T_u = c/(2U) plateaued to [`TU_MIN`, `TU_MAX`] (AeroDyn UA time constants), s."""
    return t_f0 * ca.fmin(ca.fmax(chord / (2 * speed), TU_MIN), TU_MAX)


def dynamic_stall_update_function(chord, t_f0) -> ca.Function:
    """``ds_update(fs[m], fst[m], W[m], dt) -> fs_next[m]``: exact step of ḟ_s = (f_s^st − f_s)/T_f, inputs held.

    Parameters
    ----------
    chord, t_f0 : array_like, shape (m,)
        Chord (m) and T_f0 (-) of each station.
    """
    m = len(chord)
    fs, fst, W, dt = ca.SX.sym("fs", m), ca.SX.sym("fst", m), ca.SX.sym("W", m), ca.SX.sym("dt")
    decay = ca.exp(-dt / separation_time_constant(ca.DM(chord), W, ca.DM(t_f0)))
    nxt = ca.fmin(ca.fmax(fst + (fs - fst) * decay, 0), 1)  # f_s ∈ [0, 1] (AeroDyn: x4 ∈ [0, 1])
    return ca.Function("oye_ds_update", [fs, fst, W, dt], [nxt], ["fs", "fst", "W", "dt"], ["fs_next"])


# ---------------------------------------------------------------------------------------------- dynamic inflow
def dbemt_time_constants(options: AeroOptions, r, tip_radius: float, a_mean, u_mean):
    """(τ1, τ2[m]) of Øye's model (s): DBEMT_Mod 1 τ1 = tau1_const, 2 τ1 = 1.1/(1 − 1.3 min(ā, 0.5)) R/Ū."""
    if options.dbemt == "constant":
        tau1 = options.tau1_const
    else:
        tau1 = 1.1 / (1 - 1.3 * ca.fmin(a_mean, 0.5)) * tip_radius / ca.fmax(u_mean, 0.1)
    tau2 = (0.39 - 0.26 * (np.asarray(r) / tip_radius) ** 2) * tau1  # Øye's radial τ2 (Hansen 2008, §12)
    return tau1, tau2


def dbemt_update_function(options: AeroOptions, r, tip_radius: float) -> ca.Function:
    """``dbemt(y[2m], v[2m], vqs[2m], a[m], vx[m], dt) -> (y_next, v_next)``: one step of Øye's two filters.

    y = v_int − k v_qs and v per station, axial block then tangential; a and vx give ā and Ū of DBEMT_Mod 2.
    τ1 ẏ = (1 − k) v_qs − y exactly over the step with v_qs held; τ2 v̇ = v_int − v exactly with the mid-step
    v_int = k v_qs + (y + y_next)/2 (second order in dt).
    """
    m = len(r)
    y, v, vqs = ca.SX.sym("y", 2 * m), ca.SX.sym("v", 2 * m), ca.SX.sym("vqs", 2 * m)
    a, vx, dt = ca.SX.sym("a", m), ca.SX.sym("vx", m), ca.SX.sym("dt")
    tau1, tau2 = dbemt_time_constants(options, r, tip_radius, ca.sum1(a) / m, ca.sum1(vx) / m)
    tau2 = ca.vertcat(tau2, tau2) if isinstance(tau2, ca.SX) else ca.DM(np.tile(tau2, 2))
    e1 = ca.exp(-dt / tau1)
    y_next = e1 * y + (1 - e1) * (1 - DBEMT_K) * vqs
    e2 = ca.exp(-dt / tau2)
    v_int = DBEMT_K * vqs + (y + y_next) / 2
    v_next = e2 * v + (1 - e2) * v_int
    return ca.Function(
        "dbemt_update",
        [y, v, vqs, a, vx, dt],
        [y_next, v_next],
        ["y", "v", "vqs", "a", "vx", "dt"],
        ["y_next", "v_next"],
    )


# ----------------------------------------------------------------------------------------------- tower influence
def piecewise_linear(z, knots, values, tol: float = 0.0):
    """The linear interpolant of (knots, values) at z inside [knots[0], knots[-1]], as a sum of hinges.

    values[0] + s_0 (z − z_0) + Σ_k (s_k − s_(k−1)) max(z − z_k, 0): straight-line arithmetic instead of a table
    search. Kinks are dropped, smallest first, while the sum of what they change anywhere in the range,
    |s_k − s_(k−1)| (z_end − z_k), stays within `tol` (same unit as `values`).
    """
    knots, values = np.asarray(knots, float), np.asarray(values, float)
    slopes = np.diff(values) / np.diff(knots)
    change = np.diff(slopes)
    effect = np.abs(change) * (knots[-1] - knots[1:-1])
    dropped, keep = 0.0, np.ones(change.size, bool)
    for k in np.argsort(effect):
        if dropped + effect[k] > tol:
            break
        dropped += effect[k]
        keep[k] = False
    out = values[0] + slopes[0] * (z - knots[0])
    for k in np.flatnonzero(keep):
        out = out + change[k] * ca.fmax(z - knots[k + 1], 0)
    return out


def tower_factors(pos, top, elevation, diameter, h_top):
    """The tower's potential flow (TwrPotent 1) at the points pos (3 × m) as factors g (2 × m, SX).

    The disturbed wind is u = U g_u, v = V_y + U g_v for the undisturbed (U, V_y): g_u = 1 − (D/2)² (x² − y²)/r⁴,
    g_v = 2 (D/2)² x y/r⁴ in the tower's frame (module docstring). top = (q7, q8), the tower-top displacement
    (m); the centre line at height z is displaced by top ζ²(3 − ζ)/2, ζ = z/h_top. Points above the table's top
    or below the ground see no tower (g = (1, 0)).
    """
    out_u, out_v = [], []
    top_z = float(elevation[-1])
    for i in range(pos.shape[1]):
        z = pos[2, i]
        zeta = z / h_top
        shape = zeta * zeta * (3 - zeta) / 2
        x = pos[0, i] - top[0] * shape
        y = pos[1, i] - top[1] * shape
        inside = ca.logic_and(z >= float(elevation[0]), z <= top_z)
        D = piecewise_linear(z, elevation, diameter, TOWER_DIAMETER_TOL)
        R2 = ca.if_else(inside, (D / 2) ** 2, 0)
        r2 = ca.fmax(x * x + y * y, 1e-12)
        # (x² − y²)/r⁴ and x y/r⁴ at the point, or at its radial image on the surface when r < D/2.
        den = r2 * ca.fmax(r2, R2)
        out_u.append(1 - R2 * (x * x - y * y) / den)
        out_v.append(2 * R2 * x * y / den)
    return ca.vertcat(ca.horzcat(*out_u), ca.horzcat(*out_v))


def tower_influence(V, pos, top, elevation, diameter, h_top):
    """The wind V (3 × m) at the points pos (3 × m) with the tower's potential flow (`tower_factors`)."""
    g = tower_factors(pos, top, elevation, diameter, h_top)
    return ca.vertcat(V[0, :] * g[0, :], V[1, :] + V[0, :] * g[1, :], V[2, :])


# ------------------------------------------------------------------------------------------------ element loads
def loads_function(bem, ua_params=None, dynamic_stall: bool = False) -> ca.Function:
    """Element loads from given induced velocities, static or with Øye's dynamic stall (SX, compiles).

    ``aero_loads[_ds](un[m], ut[m], wn[m], wt[m], pitch[B], fs[m]) -> (p_n, p_t, alpha, W, fst)``, m = B·n
    elements blade-major: W_n = wn − un, W_t = wt + ut (un = a V_x, ut = a' V_y or the DBEMT state), then
    `rollersim.turbine.bem`'s element loads p_N = ½ ρ c W (c_l W_t + c_d W_n), p_T = ½ ρ c W (c_l W_n − c_d W_t),
    with c_l = `oye_lift` of the state fs when `dynamic_stall` (fs unused otherwise); fst = f_s^st(α)
    (zero without dynamic stall), W the relative speed (m/s).

    Parameters
    ----------
    bem : rollersim.turbine.bem.BEM
        Stations and polars.
    ua_params : sequence of UAParameters, optional
        One per polar; required with `dynamic_stall`.
    dynamic_stall : bool
        Øye's lift (module docstring) instead of the static polar.
    """
    B = bem.blade.n_blades
    _, chord, twist, af, m = bem._stations(B)
    names = ["un", "ut", "wn", "wt"]
    un, ut, wn, wt = (ca.SX.sym(s, m) for s in names)
    pitch, fs = ca.SX.sym("pitch", B), ca.SX.sym("fs", m)
    lookups = dynamic_stall_lookups(bem.blade.polars, ua_params) if dynamic_stall else bem._lookup
    Wn, Wt = wn - un, wt + ut
    W = ca.sqrt(Wn * Wn + Wt * Wt)
    pn, pt, al, fst = [], [], [], []
    for i in range(m):
        k = int(af[i])
        alpha = ca.atan2(Wn[i], Wt[i]) - twist[i] - pitch[i // bem.n]
        alpha = alpha - 2 * math.pi * ca.floor((alpha + math.pi) / (2 * math.pi))  # wrapped to [−π, π)
        row = lookups[k](alpha)
        cl = oye_lift(row, fs[i]) if dynamic_stall else row[0]
        q = 0.5 * bem.blade.air_density * chord[i] * W[i]
        pn.append(q * (cl * Wt[i] + row[1] * Wn[i]))
        pt.append(q * (cl * Wn[i] - row[1] * Wt[i]))
        al.append(alpha)
        fst.append(row[2] if dynamic_stall else 0)
    return ca.Function(
        "aero_loads_ds" if dynamic_stall else "aero_loads",
        [un, ut, wn, wt, pitch, fs],
        [ca.vertcat(*pn), ca.vertcat(*pt), ca.vertcat(*al), W, ca.vertcat(*fst)],
        [*names, "pitch", "fs"],
        ["p_n", "p_t", "alpha", "W", "fst"],
    )
