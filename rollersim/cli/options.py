"""The command line's one vocabulary: every option of every ``rollersim`` command, declared once.

Each command adds its options with `add` (``options.add(parser, "preset", "x0", "tmax")``), so the same thing
has the same spelling, unit, default and help in every command (``tests/cli/test_options.py`` fails otherwise).
The names follow OpenFAST and IEC 61400-1 where a wind engineer knows them: ``--tmax`` (OpenFAST's TMax, the
record length), ``--dt`` (DT), ``--ti`` (IEC's turbulence intensity σ_u / V_hub), ``--V0`` (the mean hub-height
wind). Old spellings (`Option.old`) keep working for this release, with one ``rollersim: warning:`` line.

Only the standard library here: ``rollersim --help`` imports this module.
"""

from __future__ import annotations

import argparse
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

#: The record length every command without a deck defaults to (s): the paper's 600-s records (Section 4.2).
TMAX = 600.0
#: The time step and sample interval (s).
DT = 0.01
#: The turbulence seed of every generated load and field.
SEED = 1
#: The mean hub-height wind (m/s) and turbulence intensity (-) of the paper's Fig. 11 case (Section 4.2).
V0 = 15.0
TI = 0.1
#: The start-up simulated and discarded before a turbine record (s), `rollersim.turbine.run.T_SETTLE`.
T_SETTLE = 30.0


@dataclass(frozen=True)
class Option:
    """One option (or positional argument) of the command line.

    Attributes
    ----------
    flag : str
        Its one spelling, ``--kebab-case`` (or a bare name for a positional argument).
    help : str
        What it is, with its unit; the default is appended by `add` ("(default: X)"), never written here.
    dest, type, default, choices, metavar, action, nargs
        As `argparse.ArgumentParser.add_argument`'s (dest derived from `flag` when None).
    default_text : str or None
        The default in words, when `default` is None because it depends on other options (``"15"``).
    old : tuple of str
        Deprecated spellings, accepted for this release with a one-line warning.
    variant_of : str or None
        The key of the option whose dest this one shares with another meaning in another command (sweep's
        ``--mass-ratio`` takes a list of values); `why` says why.
    per_command : bool
        True when each command gives its own default (`add`'s keyword), e.g. the name of what ``--out`` writes.
    """

    flag: str
    help: str
    dest: str | None = None
    type: Any = None
    default: Any = None
    choices: tuple | None = None
    metavar: str | None = None
    action: Any = None
    nargs: Any = None
    default_text: str | None = None
    old: tuple[str, ...] = ()
    variant_of: str | None = None
    why: str = ""
    per_command: bool = False

    @property
    def name(self) -> str:
        """The dest: `dest`, or `flag` without its dashes, in snake case."""
        return self.dest or self.flag.lstrip("-").replace("-", "_")


class _Deprecated(argparse.Action):
    """An old spelling: stores into the new option's dest and warns once, one line, naming the new spelling."""

    def __init__(self, option_strings, dest, new: str = "", **kwargs):
        self.new = new
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        warnings.warn(
            f"{option_string} is deprecated: use {self.new} (the old spelling is removed in the next release)",
            FutureWarning,
            stacklevel=2,
        )
        setattr(namespace, self.dest, values)


_FIELD = "'iec' (IEC 61400-1 Ed. 3 Kaimal u, v, w with exponential coherence and shear) or 'paper' (its AR(1) field)"
_GRID = "START:STOP:N or a comma-separated list"

#: Every option, by key. A command adds the ones it takes with `add`.
OPTIONS: dict[str, Option] = {
    # The design.
    "preset": Option(
        "--preset",
        "blade parameters: paper (the paper's Table 1) or nrel5mw (the NREL 5 MW blade's first edgewise mode); "
        "not with the consistent reduced model, whose blade is the turbine's own",
        # None: the consistent reduced model refuses a preset given; others take paper. No argparse choices:
        # `rollersim.blade.params.preset` refuses others in one line.
        default_text="paper",
    ),
    "presets": Option(
        "--preset",
        "blade preset, paper or nrel5mw (repeatable)",
        action="append",
        choices=("paper", "nrel5mw"),
        default_text="both",
        variant_of="preset",
        why="the paper's report runs its studies on several presets",
    ),
    "mass_ratio": Option("--mass-ratio", "damper mass over the blade's modal mass, m/m0 (-)", type=float, default=0.02),
    "mass_ratio_axis": Option(
        "--mass-ratio",
        f"m/m0 values (-), {_GRID}",
        default="0.01,0.02,0.03,0.04",
        variant_of="mass_ratio",
        why="a sweep's grid axis",
    ),
    "freq_ratio": Option(
        "--freq-ratio",
        "roller tuning omega_d over the blade's reference frequency (-, eq. 24): omega0 of a preset, the coupled "
        "rotating-frame edgewise frequency with the consistent reduced model",
        type=float,
        default=0.952,
    ),
    "freq_ratio_axis": Option(
        "--freq-ratio",
        f"omega_d/omega0 values (-), {_GRID}",
        default="0.85:1.05:41",
        variant_of="freq_ratio",
        why="a grid axis (sweep, optimize --method grid)",
    ),
    "mu": Option("--mu", "rolling-friction coefficient (-)", type=float, default=0.031),
    "mu_axis": Option("--mu", f"mu values (-), {_GRID}", default="0:0.08:41", variant_of="mu", why="a grid axis"),
    "freq_ratio_opt_axis": Option(
        "--freq-ratio",
        f"omega_d/omega0 values (-) of optimize's grid, {_GRID}",
        default_text="0.85:1.05:41; --model turbine16 0.85:1.05:9",
        variant_of="freq_ratio",
        why="optimize's grid axis, whose default depends on --model",
    ),
    "mu_opt_axis": Option(
        "--mu",
        f"mu values (-) of optimize's grid, {_GRID}",
        default_text="0:0.08:41; --model turbine16 0:0.08:9",
        variant_of="mu",
        why="optimize's grid axis, whose default depends on --model",
    ),
    "x0": Option(
        "--x0",
        "damper position along the blade (m, from the hub centre = rotor apex; from the root with --x0-origin root)",
        type=float,
        default=45.0,
    ),
    "x0_axis": Option(
        "--x0",
        f"damper positions (m, from --x0-origin), {_GRID}",
        default="45",
        variant_of="x0",
        why="a sweep's grid axis",
    ),
    "x0_origin": Option(
        "--x0-origin",
        "origin of --x0: hub (the hub centre) or root (the blade root)",
        default="hub",
        choices=("hub", "root"),
    ),
    "layout": Option("--layout", "roller layout", default="ball", choices=("ball", "cylinder", "flywheel")),
    "r": Option("--r", "roller radius (m)", type=float, default_text="a steel ball of mass m"),
    "alpha": Option("--alpha", "flywheel: each rail wheel's share of m (-, [0, 0.5])", type=float, default_text="none"),
    "R0": Option("--R0", "flywheel: the flywheel's radius (m)", type=float, default_text="none"),
    "friction": Option(
        "--friction", "friction law: sign(theta_dot) or smooth (tanh)", default="sign", choices=("sign", "smooth")
    ),
    "eps": Option(
        "--eps",
        "tanh smoothing rate of --friction smooth (rad/s)",
        type=float,
        default_text="the model's eps_default",
    ),
    # The load and the wind.
    "load": Option(
        "--load",
        "the edgewise modal load: 'turbine' (the 13-DOF turbine in turbulence, generated and cached), "
        "'synthetic' (the seeded stand-in), or a CSV (t,f0) / NetCDF load file",
        default_text="turbine",
    ),
    "V0": Option("--V0", "mean hub-height wind speed (m/s)", type=float, default_text=f"{V0:g}"),
    "ti": Option(
        "--ti",
        "turbulence intensity sigma_u/V0 (-; IEC 61400-1's I)",
        type=float,
        default_text=f"{TI:g}, the paper's",
        old=("--I",),
    ),
    "turb_class": Option(
        "--class",
        "IEC 61400-1 turbulence class A, B or C: its normal turbulence model's intensity instead of --ti",
        dest="turb_class",
        default_text="none: --ti",
    ),
    "seed": Option("--seed", "seed of the generated load or turbulent field", type=int, default_text=f"{SEED}"),
    "turbulence": Option(
        "--turbulence", f"the turbulent field: {_FIELD}", choices=("iec", "paper"), default_text="iec"
    ),
    "shear": Option(
        "--shear", "power-law shear exponent of the IEC field (-)", type=float, default_text="0.2, IEC 61400-1 NWP"
    ),
    "wind_file": Option(
        "--wind", "a TurbSim .bts file as the turbine's wind (sets V0)", dest="wind", default_text="a generated field"
    ),
    "wind": Option(
        "--wind",
        "'steady' (with power-law shear), 'turbulent', or a TurbSim FILE.bts",
        default_text="steady; with --deck the deck's InflowWind",
        variant_of="wind_file",
        why="a turbine run also takes a steady wind",
    ),
    "L": Option("--L", "integral length scale of --turbulence paper (m)", type=float, default_text="147"),
    "covariance": Option(
        "--covariance",
        "spatial covariance of --turbulence paper",
        default="exponential",
        choices=("exponential", "von_karman"),
    ),
    "f0_part": Option(
        "--f0-part",
        "part of the turbine's f0 (generated, or a turbine run's file): 'total' (every term the 2-DOF model "
        "lacks, the blade's gravity and the inertial coupling included) or 'aero' (the aerodynamic modal load "
        "alone, the paper's reading)",
        choices=("total", "aero"),
        default_text="total",
    ),
    "reduced_model": Option(
        "--reduced-model",
        "turbine loads' reduced model: 'consistent' (the turbine's blade at its coupled edgewise mode, "
        "aerodynamic damping in the loop, asymmetric excitation; --freq-ratio against the coupled rotating-frame "
        "edgewise frequency) or 'paper' (the paper's open loop: --preset on blade 1's recorded f0)",
        choices=("consistent", "paper"),
        default_text="consistent, for turbine loads",
    ),
    # Time.
    "tmax": Option(
        "--tmax",
        "record length (s; OpenFAST's TMax), after the start-up --t-settle of a turbine run",
        type=float,
        default_text=f"{TMAX:g}",
        old=("--t-end", "--t"),
    ),
    "dt": Option("--dt", "time step and sample interval (s; OpenFAST's DT)", type=float, default_text=f"{DT:g}"),
    "t_settle": Option("--t-settle", "start-up simulated first and discarded (s)", type=float, default=T_SETTLE),
    "dt_out": Option("--dt-out", "output interval (s), a multiple of --dt", type=float, default_text="--dt"),
    # How it runs.
    "backend": Option(
        "--backend",
        "compiled: C compiled once into the cache (fast); vm: CasADi's virtual machine (no C compiler, slower)",
        default="compiled",
        choices=("compiled", "vm"),
    ),
    "quick": Option("--quick", "reduced sizes (shorter records, coarser grids), as in CI", action="store_true"),
    "out": Option(
        "--out",
        "output folder, written as one set (nothing half-written)",
        per_command=True,
    ),
    "openfast_out": Option(
        "--openfast-out",
        "also write turbine.out, OpenFAST's text output (OutFileFmt 1: a Time column, OpenFAST's units) that NREL's "
        "readers and post-processors load",
        action="store_true",
    ),
    "csv": Option("--csv", "also write the runs as CSV (a units row below the names)", action="store_true"),
    "write_params": Option(
        "--write-params",
        "also write PARAMS.csv, the design's parameters for the exported C simulator (rollersim export-c)",
        action="store_true",
    ),
    "json": Option("--json", "print one JSON object", action="store_true"),
    "no_progress": Option("--no-progress", "no progress bar", action="store_true"),
    # optimize.
    "method": Option(
        "--method",
        "ipopt (IPOPT with exact gradients on tanh friction, from the best points of a coarse scan) or grid "
        "(the best point of a --freq-ratio x --mu grid); --model 2dof only",
        choices=("ipopt", "grid"),
        default_text="ipopt",
    ),
    "free": Option(
        "--free",
        "IPOPT's free variables among freq_ratio,mu,x0,mass_ratio; --model 2dof only",
        default_text="freq_ratio,mu",
    ),
    "theta_max": Option(
        "--theta-max",
        "2dof: constraint max|theta| <= THETA_MAX (rad); turbine16: the track's half arc, beyond it a design is "
        "flagged",
        type=float,
        default_text="2dof no constraint, turbine16 the arc that fits in the chord",
    ),
    "starts": Option(
        "--starts", "IPOPT starts (local maxima of a coarse scan); --model 2dof only", type=int, default_text="3"
    ),
    "opt_model": Option(
        "--model",
        "2dof: the 2-DOF blade on a load; turbine16: directly on the coupled turbine (grid + compass search)",
        dest="model",
        choices=("2dof", "turbine16"),
        default="2dof",
        variant_of="model",
        why="optimize's model is the optimiser's, export-c's the generated model to export",
    ),
    "objective": Option(
        "--objective",
        "turbine16: what the design minimises: edge_std, total_std, max or del (RootMxc1, m = 10)",
        default_text="edge_std",
    ),
    "start": Option(
        "--start", "turbine16: the compass search's start", metavar="FR,MU", default_text="the 2-DOF optimum"
    ),
    # sweep.
    "store": Option("--store", "the sweep's result store, which a rerun resumes", default_text="OUT.store beside OUT"),
    "scheduler": Option("--scheduler", "run on a Dask cluster", metavar="tcp://HOST:PORT", default_text="local"),
    "workers": Option("--workers", "local threads", type=int, default_text="the CPU count"),
    # design (a damper over a wind climate).
    "iec_class": Option(
        "--iec-class", "IEC 61400-1 wind class I, II or III (Rayleigh, V_ave = 0.2 V_ref)", default_text="I"
    ),
    "design_class": Option(
        "--class",
        "IEC 61400-1 turbulence class A, B or C of the climate's normal turbulence model",
        dest="turb_class",
        default="B",
        variant_of="turb_class",
        why="a climate always has a turbulence class; a single turbine run takes --ti unless --class is given",
    ),
    "weibull": Option("--weibull", "a Weibull climate: shape K, scale A (m/s)", metavar="K,A", default_text="none"),
    "bin_table": Option(
        "--bin-table", "a site's bin table: a CSV of rows V (m/s), probability", metavar="CSV", default_text="none"
    ),
    "family": Option(
        "--family",
        "damper family: ball, cylinder or flywheel roller, or tmd (a linear tuned mass damper)",
        default="ball",
    ),
    "x0_design": Option(
        "--x0",
        f"damper position(s) from the hub centre (m), {_GRID}",
        default="45",
        variant_of="x0",
        why="a design's grid axis",
    ),
    "mass_ratio_design": Option(
        "--mass-ratio",
        f"roller mass(es) m/m0 (-), {_GRID}",
        default="0.02",
        variant_of="mass_ratio",
        why="a design's grid axis",
    ),
    "mass_budget": Option("--mass-budget", "largest roller mass (kg)", type=float, default_text="no limit"),
    "design_objective": Option(
        "--objective",
        "damage (the lifetime RootMxc1 Miner sum, m = 10) or edge-band (the expected edge-band reduction)",
        default="damage",
        variant_of="objective",
        why="a design's objective is over the climate",
    ),
    "arc": Option(
        "--arc",
        "track half-arc the roller must stay within (rad)",
        type=float,
        default_text="the arc that fits in the chord",
    ),
    "bin_width": Option("--bin-width", "wind bin width (m/s)", type=float, default_text="2, --quick 11"),
    "seeds": Option("--seeds", "seeds per wind bin", type=int, default_text="6, --quick 1"),
    "tmax_design": Option(
        "--tmax",
        "record length of each seed (s; OpenFAST's TMax)",
        type=float,
        default_text="600, --quick 60",
        old=("--t",),
        variant_of="tmax",
        why="a design's default depends on --quick",
    ),
    "freq_ratio_design": Option(
        "--freq-ratio",
        f"omega/omega_ref values (-) of the damper at rated rotor speed (omega_ref: the coupled edgewise "
        f"frequency), {_GRID}",
        default_text="0.85:1.15:7",
        variant_of="freq_ratio",
        why="a design's grid axis, at rated speed",
    ),
    "mu_design": Option(
        "--mu", f"mu values (-), {_GRID}", default_text="0:0.09:7", variant_of="mu", why="a design's grid axis"
    ),
    "damping_ratio_design": Option(
        "--damping-ratio",
        f"TMD damping ratios c/(2 m omega_t) (-) at rated rotor speed, {_GRID}",
        default_text="0.02:0.2:7",
        variant_of="damping_ratio",
        why="a design's grid axis (the TMD's), beside Den Hartog's tuning",
    ),
    "refine": Option("--refine", "Nelder-Mead evaluations after the grid", type=int, default_text="12, --quick 6"),
    "verify_seeds": Option(
        "--verify-seeds",
        "seeds per bin verified in the coupled turbine (turbine16, turbine16_tmd)",
        type=int,
        default_text="1, --quick 0",
    ),
    "linearize": Option(
        "--linearize",
        "the aeroelastic edgewise damping with and without the damper (rollersim.turbine.linearize)",
        action=argparse.BooleanOptionalAction,
        default_text="on, --quick off",
    ),
    # turbine.
    "deck": Option("--deck", "OpenFAST .fst deck", type=Path, default_text="the shipped NREL 5 MW"),
    "damper": Option("--damper", "a damper in each blade, of --family (turbine16, turbine16_tmd)", action="store_true"),
    "damper_family": Option(
        "--family",
        "the damper of --damper: roller (turbine16) or tmd, a linear tuned mass damper (turbine16_tmd), tuned by "
        "Den Hartog, or by --freq-ratio (omega_t over the same reference as a roller's omega_d) and --damping-ratio",
        default="roller",
        choices=("roller", "tmd"),
        variant_of="family",
        why="a single turbine run takes a damper kind; a design's family is the roller's body or the TMD",
    ),
    "induction": Option(
        "--induction",
        "BEM induction from the inflow with the blade's motion (AeroDyn's BEMT) or from the wind and the rigid "
        "rotation only",
        default="quasi-steady",
        choices=("quasi-steady", "frozen"),
    ),
    "dbemt": Option(
        "--dbemt",
        "Oye dynamic inflow: off (Wake_Mod 1), DBEMT_Mod 1 (constant tau1) or 2 (tau1 from a, R/U)",
        default="off",
        choices=("off", "constant", "time-dependent"),
    ),
    "tau1": Option("--tau1", "tau1 of --dbemt constant (s; AeroDyn's tau1_const)", type=float, default_text="4"),
    "dynamic_stall": Option(
        "--dynamic-stall",
        "Oye dynamic stall (AeroDyn UA_Mod 6; the deck's UA_Mod 3 is approximated by it)",
        action=argparse.BooleanOptionalAction,
        default=True,
    ),
    "tower_influence": Option(
        "--tower-influence",
        "tower potential flow on the blade stations (TwrPotent 1)",
        action=argparse.BooleanOptionalAction,
        default=True,
    ),
    # export-stc.
    "stc_preset": Option(
        "--preset",
        "blade parameters: nrel5mw (its own modal analysis) or paper",
        default="nrel5mw",
        variant_of="preset",
        why="an OpenFAST StC file goes into the NREL 5 MW deck, whose blade the nrel5mw preset analyses",
    ),
    "rpm": Option("--rpm", "rotor speed the damper is tuned at (rpm)", type=float, default=12.1),
    "tmd_freq_ratio": Option(
        "--freq-ratio",
        "TMD tuning omega_t/omega0 in operation (-), with --damping-ratio",
        type=float,
        default_text="Den Hartog's tuning",
        variant_of="freq_ratio",
        why="a linear TMD's tuning, Den Hartog's unless given",
    ),
    "damping_ratio": Option(
        "--damping-ratio", "TMD damping ratio c/(2 m omega_t) (-)", type=float, default_text="Den Hartog's"
    ),
    "stc_file": Option("--stc-file", "name of the StC input file", default="Blade_StC.dat"),
    # bench, paper, validate.
    "benchmark": Option("which", "the benchmark to run"),
    "repeat": Option("--repeat", "repetitions; the best is reported", type=int, default=5),
    "n_rows": Option("--n-rows", "rows of the read-load benchmark's file", type=int, default=10_000_000),
    "keep": Option("--keep", "keep the report of bench paper's (largest) cold run in this folder", default_text="none"),
    "only": Option("--only", "run only this study (repeatable)", action="append", default_text="every study"),
    "sections": Option("sections", "validation sections, of turbine, wind, loads", nargs="*", default_text="all"),
    # export-c.
    "model": Option("--model", "generated model, e.g. blade_roller", default_text="none: required without --check"),
    "float": Option("--float", "single precision (default: double)", action="store_true"),
    "variant": Option("--variant", "function variant, e.g. smooth", default="", default_text="the base one"),
    "check": Option("--check", "say whether the export in DIR is stale", metavar="DIR", default_text="export"),
}


def help_text(option: Option, default: Any = None) -> str:
    """The help line of `option` as shown: its text and its default (`default` given per command)."""
    value = default if default is not None else option.default
    if option.default_text is not None:
        shown = option.default_text
    elif option.action in ("store_true", "append") or value in (None, ""):
        shown = None
    elif option.action is argparse.BooleanOptionalAction:
        shown = "on" if value else "off"
    else:
        shown = f"{value:g}" if isinstance(value, float) else str(value)
    text = option.help if shown is None else f"{option.help} (default: {shown})"
    return text.replace("%", "%%")  # argparse %-formats help texts


def add(parser, *keys: str, **defaults: Any) -> None:
    """Add the options `keys` of `OPTIONS` to `parser` (or an argument group), their defaults in their help.

    Keyword arguments give the default of a `per_command` option (``out="rollersim-out"``, or in words
    ``out_default_text="..."``), the names of the files a command's ``--out`` folder holds
    (``out_holds="loads.nc"``, shown in its help), or an option's ``choices`` (``benchmark_choices=(...)``); any
    other option's default is the one of `OPTIONS`.
    """
    for key in keys:
        o = OPTIONS[key]
        default = defaults.pop(key, None)
        choices = defaults.pop(f"{key}_choices", o.choices)
        if f"{key}_default_text" in defaults:  # a per-command default given in words
            o = replace(o, default_text=defaults.pop(f"{key}_default_text"))
        if f"{key}_holds" in defaults:  # the fixed names of what a per-command --out folder holds
            o = replace(o, help=f"{o.help}, holding {defaults.pop(f'{key}_holds')}")
        if default is not None and not o.per_command:
            raise ValueError(f"{key} has one default in every command ({o.default!r}); it cannot be changed")
        kwargs: dict[str, Any] = {"help": help_text(o, default)}
        if o.flag.startswith("-"):
            kwargs["dest"] = o.name
        for field in ("type", "metavar", "action", "nargs"):
            if getattr(o, field) is not None:
                kwargs[field] = getattr(o, field)
        if choices is not None:
            kwargs["choices"] = choices
        if o.action != "store_true":
            kwargs["default"] = default if default is not None else o.default
        action = parser.add_argument(o.flag, **kwargs)
        action.rollersim_option = key
        for old in o.old:
            alias = parser.add_argument(
                old,
                dest=o.name,
                type=o.type,
                help=argparse.SUPPRESS,
                default=argparse.SUPPRESS,
                action=_Deprecated,
                new=o.flag,
            )
            alias.rollersim_option = key
    if defaults:
        raise TypeError(f"add() got unknown keywords {sorted(defaults)}")


#: Endings of the old single-file ``--out`` of ``loads`` and ``turbine`` (0.1): such a target, unless it is an
#: existing folder, is taken as that file for this release, with one deprecation line.
OLD_OUT_FILE_SUFFIXES = (".nc", ".out", ".csv")


def names_a_file(out: str | Path) -> bool:
    """True when ``--out`` names a single file (`OLD_OUT_FILE_SUFFIXES`, not an existing folder): the 0.1 form."""
    path = Path(out)
    return path.suffix.lower() in OLD_OUT_FILE_SUFFIXES and not path.is_dir()


def old_out_file(out: str | Path, holds: str) -> bool:
    """True when ``--out`` names a single file, the deprecated form of ``loads`` and ``turbine``, with one warning.

    Parameters
    ----------
    out : path
        The ``--out`` given.
    holds : str
        The file the folder form writes in the folder (``"loads.nc"``), named in the warning.
    """
    if not names_a_file(out):
        return False
    warnings.warn(
        f"--out {out} (a file) is deprecated: give a folder, --out DIR writes DIR/{holds} "
        "(the old form is removed in the next release)",
        FutureWarning,
        stacklevel=2,
    )
    return True
