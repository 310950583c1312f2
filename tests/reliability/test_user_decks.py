"""A user's own OpenFAST deck: every broken copy of the reference deck is refused before any computation.

Each case copies the NREL 5 MW reference deck (``shared/data/nrel5mw``) to a temporary folder and changes it in
ONE place. Each must be refused as one `InputError` line (the CLI's ``rollersim: error:``, exit 2) that starts
with the deck file it is about and names the changed file and the field, with no warning before it, nothing
written, and no hang: openfast-io's polar reader loops forever at the end of a file, so a truncated polar used
to hang ``rollersim turbine --deck`` at 100 % CPU, deaf to SIGINT and SIGTERM. The corpus calls the deck
reader in-process (`load_deck`, what the CLI calls before anything else) under a safety alarm; a few cases, the
ones that used to hang or end in an internal error, run the CLI in a subprocess. The solvers' iteration caps
and failures are then exercised directly.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import shutil
import signal
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import rollersim
from rollersim.blade.tables import UnusualValueWarning
from rollersim.cli import app as cli
from rollersim.core.validation import InputError, UserError
from rollersim.turbine import bem as bem_module
from rollersim.turbine import control as control_module
from rollersim.turbine import initial as initial_module
from rollersim.turbine import run as run_module
from rollersim.turbine.aerodyn import read_aerodyn_blade, read_polars
from rollersim.turbine.airfoils import nrel5mw_aero
from rollersim.turbine.bem import BEM, ConvergenceError
from rollersim.turbine.control import Baseline, steady_operating_point
from rollersim.turbine.coupled import build, operating_point
from rollersim.turbine.deck import NREL5MW_FST_FILE, ignored_parts, load_deck
from rollersim.turbine.structure import nrel5mw_turbine

FST = NREL5MW_FST_FILE
ED = "NRELOffshrBsline5MW_Onshore_ElastoDyn.dat"
BLD = "NRELOffshrBsline5MW_Blade.dat"
TWR = "NRELOffshrBsline5MW_Onshore_ElastoDyn_Tower.dat"
AD = "NRELOffshrBsline5MW_Onshore_AeroDyn15.dat"
ADB = "NRELOffshrBsline5MW_AeroDyn_blade.dat"
AF = "Airfoils/DU21_A17.dat"
OUTER = "Airfoils/NACA64_A17.dat"  # the airfoil of the 7 outer stations

#: Safety bound on one in-process deck read (s). A read takes 0.1-2 s; only a hang reaches this.
DEADLINE = 120
#: Safety bound on one CLI subprocess (s): about 3 s of imports and the read.
CLI_TIMEOUT = 300


@pytest.fixture(scope="module")
def reference_dir() -> Path:
    env = os.environ.get("ROLLERSIM_NREL5MW_DIR")
    folder = Path(env) if env else Path(__file__).resolve().parents[3] / "shared" / "data" / "nrel5mw"
    if not (folder / FST).is_file():
        pytest.skip(f"NREL 5 MW OpenFAST reference deck not found in {folder}; set ROLLERSIM_NREL5MW_DIR")
    return folder


class _Hang(BaseException):
    """Raised by the safety alarm; a BaseException, so that no ``except Exception`` of the code swallows it."""


@contextlib.contextmanager
def _deadline(seconds: float):
    """Fail a call that runs longer than `seconds` (a hang), instead of hanging the test run.

    The alarm repeats every second until cleared: a bare ``except:`` in third-party code (openfast-io has
    them) may swallow one delivery, not all of them.
    """

    def alarm(signum, frame):
        raise _Hang(f"no answer within {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds, 1.0)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _copy(reference_dir: Path, tmp_path: Path) -> Path:
    """A writable copy of the reference deck in tmp_path/deck (the reference files are read-only)."""
    deck = tmp_path / "deck"
    shutil.copytree(reference_dir, deck)
    for path in [deck, *deck.rglob("*")]:
        path.chmod(0o644 if path.is_file() else 0o755)
    return deck


def _broken(reference_dir: Path, tmp_path: Path, name: str, edit) -> Path:
    """The .fst of a deck copy whose file `name` went through `edit` (text → text, line ends kept)."""
    deck = _copy(reference_dir, tmp_path)
    target = deck / name
    text = target.read_bytes().decode()
    changed = edit(text)
    assert changed != text, "the edit must change the file"
    target.write_bytes(changed.encode())
    return deck / FST


def _replace(old: str, new: str):
    def edit(text: str) -> str:
        assert text.count(old) >= 1, old
        return text.replace(old, new, 1)

    return edit


def _truncate(n_lines: int):
    return lambda text: "".join(text.splitlines(keepends=True)[:n_lines])


def _drop(needle: str):
    def edit(text: str) -> str:
        lines = text.splitlines(keepends=True)
        i = next(i for i, line in enumerate(lines) if needle in line)
        return "".join(lines[:i] + lines[i + 1 :])

    return edit


def _empty(text: str) -> str:
    return ""


def _table_column(column: int, value: str):
    """Every row of an AirfoilInfo table (4 numbers) with its `column` replaced by `value`."""

    def edit(text: str) -> str:
        out = []
        for line in text.splitlines(keepends=True):
            tokens = line.split()
            numeric = len(tokens) == 4 and all(c in "0123456789.-+eE" for c in "".join(tokens))
            out.append(line.replace(tokens[column], value, 1) if numeric else line)
        return "".join(out)

    return edit


def _listing(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# One change each: (file changed, edit, field the message must name). Behaviour before issue 15 in the comments.
CASES = [
    # --- AirfoilInfo polars: hung for ever (openfast-io loops at the end of the file), or refused without a line
    pytest.param(AF, _truncate(120), "NumAlf", id="polar-truncated-mid-table"),  # hung
    pytest.param(AF, _empty, "empty", id="polar-empty"),  # hung
    pytest.param(AF, _replace("142   NumAlf", "150   NumAlf"), "NumAlf", id="polar-numalf-too-large"),  # hung
    pytest.param(AF, _replace("142   NumAlf", "100   NumAlf"), "NumAlf", id="polar-numalf-too-small"),
    pytest.param(AF, _replace("1   NumTabs", "2   NumTabs"), "NumTabs", id="polar-numtabs-too-large"),  # hung
    pytest.param(AF, _truncate(55), "NumAlf", id="polar-no-table"),  # hung
    pytest.param(AF, _drop("alpha1"), "alpha1", id="polar-missing-ua-line"),
    pytest.param(AF, _replace("-175.00    0.394", "-175.00    O.394"), "O.394", id="polar-non-numeric-cell"),
    pytest.param(AF, _replace("-170.00    0.788", "-176.00    0.788"), "Alpha", id="polar-alpha-decreasing"),
    pytest.param(AF, _replace("-180.00    0.000", "-179.00    0.000"), "Alpha", id="polar-alpha-not-full-circle"),
    pytest.param(AF, _replace("-175.00    0.394", "-175.00    nan  "), "Cl", id="polar-cl-nan"),
    pytest.param(
        AF, _replace("-175.00    0.394   0.0332", "-175.00    0.394  -0.0332"), "Cd", id="polar-cd-negative"
    ),
    pytest.param(AF, _replace("     -2.00    0.270", "     -2.00    1e300"), "Cl", id="polar-cl-absurd"),
    pytest.param(AF, _replace("0.75   Re", "high   Re"), "Re", id="polar-reynolds-text"),
    pytest.param(
        AD, _replace('"Airfoils/DU21_A17.dat"', '"Airfoils/DU21.dat"'), "AFNames", id="polar-file-missing"
    ),
    # --- AeroDyn blade planform: refused without the file or the line, or an openfast-io IndexError
    pytest.param(ADB, _replace("19   NumBlNds", "25   NumBlNds"), "NumBlNds", id="aero-blade-nodes-too-many"),
    pytest.param(
        ADB, _replace("4.5570000E+00        3", "-4.5570000E+00        3"), "BlChord", id="aero-blade-chord-negative"
    ),
    pytest.param(
        ADB,
        _replace("1.4350000E+01 -1.1573354E-01", "1.0000000E+01 -1.1573354E-01"),
        "BlSpn",
        id="aero-blade-span-decreasing",
    ),
    pytest.param(
        ADB, _replace("6.1499900E+01 -3.2815226E-04", "7.0000000E+01 -3.2815226E-04"), "BlSpn", id="aero-blade-too-long"
    ),
    pytest.param(ADB, _replace("1.4190000E+00        8", "1.4190000E+00   9"), "BlAFID", id="aero-blade-airfoil-9"),
    pytest.param(ADB, _replace("3.5420000E+00        1", "3.5420000E+00   0"), "BlAFID", id="aero-blade-airfoil-0"),
    pytest.param(
        ADB, _replace("1.3308000E+01  3.5420000E+00   ", "1.3308000E+01  wide   "), "BlChord", id="aero-blade-text"
    ),
    pytest.param(ADB, _empty, "empty", id="aero-blade-empty"),
    # --- AeroDyn main file: a count of 1e12 looped for ever; a second blade file was silently ignored
    pytest.param(
        AD, _replace("8   NumAFfiles", "1000000000000   NumAFfiles"), "NumAFfiles", id="aerodyn-numaffiles-1e12"
    ),
    pytest.param(AD, _replace("1.225   AirDens", "0   AirDens"), "AirDens", id="aerodyn-air-density-zero"),
    pytest.param(
        AD,
        _replace('"NRELOffshrBsline5MW_AeroDyn_blade.dat"    ADBlFile(2)', '"Airfoils/DU21_A17.dat"    ADBlFile(2)'),
        "ADBlFile(2)",
        id="aerodyn-blades-differ",
    ),
    pytest.param(AD, _replace("8   NumAFfiles", "7   NumAFfiles"), "NumAFfiles", id="aerodyn-too-few-airfoils"),
    # --- ElastoDyn main file: LinAlgError after a sqrt warning, NaN, a misleading dt or cut-in error, or accepted
    pytest.param(ED, _replace("56780   HubMass", "5.678E+12   HubMass"), "HubMass", id="hub-mass-huge"),
    pytest.param(ED, _replace("240000   NacMass", "2.4E+12   NacMass"), "NacMass", id="nacelle-mass-huge"),
    pytest.param(ED, _replace("87.6   TowerHt", "50   TowerHt"), "TowerHt", id="blade-tip-below-ground"),
    pytest.param(ED, _replace("97   GBRatio", " 1   GBRatio"), "GBRatio", id="gear-ratio-supersonic-tip"),
    pytest.param(ED, _replace("534.116   GenIner", "0   GenIner"), "GenIner", id="generator-inertia-zero"),
    pytest.param(ED, _replace("1.5   HubRad", " 63   HubRad"), "HubRad", id="hub-radius-at-tip"),
    pytest.param(ED, _replace("-5   ShftTilt", "-60   ShftTilt"), "ShftTilt", id="shaft-tilt-60"),
    pytest.param(
        ED, _replace('"NRELOffshrBsline5MW_Blade.dat"    BldFile(1)', '"x.dat"    BldFile(1)'), "BldFile(1)",
        id="blade-file-missing",
    ),
    # --- ElastoDyn blade file: LinAlgError, MemoryError, or a run of a blade that cannot stand parked
    pytest.param(BLD, _replace("1.04536   AdjBlMs", "1.04536E+06   AdjBlMs"), "AdjBlMs", id="blade-mass-absurd"),
    pytest.param(BLD, _replace("1.04536   AdjBlMs", "60   AdjBlMs"), "AdjBlMs", id="blade-buckles-parked"),
    pytest.param(BLD, _replace("49   NBlInpSt", "1000000000000   NBlInpSt"), "NBlInpSt", id="blade-stations-1e12"),
    pytest.param(BLD, _replace("0.477465   BldEdDmp(1)", "100   BldEdDmp(1)"), "BldEdDmp(1)", id="blade-damping-100"),
    pytest.param(BLD, _truncate(40), "NBlInpSt", id="blade-truncated"),
    # --- ElastoDyn tower file: MemoryError, LinAlgError
    pytest.param(TWR, _replace("11   NTwInpSt", "1000000000000   NTwInpSt"), "NTwInpSt", id="tower-stations-1e12"),
    pytest.param(TWR, _replace("1   AdjFASt", "1E-04   AdjFASt"), "AdjFASt", id="tower-soft-buckles"),
    pytest.param(TWR, _replace("1   AdjTwMa", "1E+04   AdjTwMa"), "AdjTwMa", id="tower-heavy-buckles"),
    # --- the .fst
    pytest.param(FST, _replace("9.80665   Gravity", "1000   Gravity"), "Gravity", id="gravity-1000"),
    pytest.param(
        FST, _replace('"NRELOffshrBsline5MW_Onshore_ElastoDyn.dat"    EDFile', '"x.dat"    EDFile'), "EDFile",
        id="no-elastodyn",
    ),
    pytest.param(
        FST, _replace('"NRELOffshrBsline5MW_Onshore_AeroDyn15.dat"    AeroFile', '"unused"    AeroFile'), "AeroFile",
        id="no-aerodyn",
    ),
]  # fmt: skip


@pytest.mark.parametrize(("name", "edit", "field"), CASES)
def test_broken_deck_is_refused_in_one_line_naming_file_and_field(reference_dir, tmp_path, name, edit, field):
    fst = _broken(reference_dir, tmp_path, name, edit)
    before = _listing(tmp_path)
    with warnings.catch_warnings(record=True) as caught, _deadline(DEADLINE):
        warnings.simplefilter("always")
        with pytest.raises(InputError) as info:
            load_deck(fst)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(tmp_path / "deck")), message  # it starts with the deck file it is about
    assert Path(name).name in message, message
    assert field in message, message
    assert not caught, [str(w.message) for w in caught]  # a failing deck gives its one line, no warning before
    assert _listing(tmp_path) == before


#: The cases that hung or ended in an internal error before, through the CLI.
CLI_CASES = [
    p
    for p in CASES
    if p.id
    in {"polar-truncated-mid-table", "polar-empty", "aerodyn-numaffiles-1e12", "hub-mass-huge", "blade-stations-1e12"}
]


def _cli(*args: str, timeout: float = CLI_TIMEOUT) -> subprocess.CompletedProcess:
    root = str(Path(rollersim.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    return subprocess.run(
        [sys.executable, "-m", "rollersim", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        check=False,
    )


@pytest.mark.parametrize(("name", "edit", "field"), CLI_CASES)
def test_broken_deck_through_the_cli_exits_2_with_one_line(reference_dir, tmp_path, name, edit, field):
    fst = _broken(reference_dir, tmp_path, name, edit)
    out = tmp_path / "run"
    before = _listing(tmp_path)
    proc = _cli("turbine", "--deck", str(fst), "--tmax", "1", "--out", str(out))
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"rollersim: error: {tmp_path / 'deck'}"), lines[0]
    assert Path(name).name in lines[0]
    assert field in lines[0]
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""
    assert not out.exists()
    assert _listing(tmp_path) == before


# --- the reference deck -----------------------------------------------------------------------------------


def test_reference_deck_loads_without_warnings_and_reports_what_it_does_not_use(reference_dir):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        deck = load_deck(reference_dir / FST)
    assert not caught, [str(w.message) for w in caught]
    assert deck.structure.hub_mass == nrel5mw_turbine().hub_mass
    assert np.array_equal(deck.aero.chord, nrel5mw_aero().chord)
    notes = ignored_parts(deck, duration="--tmax", step="--dt", wind="--wind, --V0")
    assert (
        notes[0]
        == f"{reference_dir / FST}: TMax = 60 s and DT = 0.00625 s are not used (the run takes --tmax and --dt)"
    )
    expected = [
        (FST, "InflowFile = NRELOffshrBsline5MW_InflowWind.dat is not there; the run takes the default wind"),
        (FST, "ServoFile = NRELOffshrBsline5MW_Onshore_ServoDyn.dat is not read"),
        (ED, "the DOF switches, initial conditions"),
        (AD, "UA_Mod = 3, TwrAero = True, Skew_Mod = 1, AIDrag = False, TIDrag = False are not used"),
        (ADB, "BlCrvAC, BlSwpAC and BlCrvAng"),
    ]
    assert len(notes) == 1 + len(expected)
    for note, (name, text) in zip(notes[1:], expected, strict=True):
        assert note.startswith(f"{reference_dir / name}: "), note
        assert text in note, note


def test_cli_warns_once_per_unused_part_after_reading_the_deck(reference_dir, capsys, monkeypatch, tmp_path):
    # The run itself is replaced by an expected error: what is under test is what the CLI says on reading.
    class StopError(UserError):
        pass

    calls = []

    def stop(*args, **kwargs):
        calls.append((args, kwargs))
        raise StopError("the run was stopped by the test")

    monkeypatch.setattr(run_module, "turbine", stop)
    rc = cli.main(["turbine", "--deck", str(reference_dir / FST), "--out", str(tmp_path / "o")])
    lines = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    [(args, kwargs)] = calls  # the run gets the CLI's wind and the deck's structure and blade
    # The deck's InflowWind file is not there: the default wind, steady at 15 m/s with the IEC shear 0.2;
    # TMax and DT are the run's length and step (said on one note line, not a warning).
    assert (args[0].mean, args[0].shear, args[1], kwargs["dt"]) == (15.0, 0.2, 60.0, 0.00625)
    assert kwargs["turbine"].hub_mass == 56780.0
    assert kwargs["aero"].n_blades == 3
    assert lines[-1] == "rollersim: error: the run was stopped by the test"
    assert lines[0] == f"rollersim: note: from {reference_dir / FST}: TMax = 60 s as --tmax, DT = 0.00625 s as --dt"
    warned = lines[1:-1]
    assert len(warned) == 5, lines
    assert all(line.startswith(f"rollersim: warning: {reference_dir}") for line in warned), lines
    assert warned[0].endswith("InflowWind.dat is not there; the run takes the default wind (steady at --V0 with the "
                              "IEC shear 0.2)")  # fmt: skip


def test_an_unusual_value_is_one_warning_after_the_deck_is_valid(reference_dir, tmp_path):
    fst = _broken(reference_dir, tmp_path, BLD, _replace("1.04536   AdjBlMs", "3   AdjBlMs"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_deck(fst)
    assert [w.category for w in caught] == [UnusualValueWarning]
    line = next(i for i, t in enumerate((fst.parent / BLD).read_text().splitlines(), start=1) if "AdjBlMs" in t)
    assert str(caught[0].message).startswith(
        f"{fst.parent / BLD}, line {line}: AdjBlMs = 3 is unusual (usually in [0.5, 2]"
    )
    # With an error elsewhere as well, the error is all that is said.
    polar = fst.parent / AF
    polar.write_bytes(_replace("142   NumAlf", "150   NumAlf")(polar.read_bytes().decode()).encode())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(InputError, match="NumAlf = 150"):
            load_deck(fst)
    assert not caught


# --- no file a reader can hang on ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "reader"), [(AF, read_polars), (ADB, read_aerodyn_blade)], ids=["polar", "aero-blade"]
)
def test_every_truncation_and_every_deleted_line_is_an_input_error_or_read(reference_dir, tmp_path, name, reader):
    lines = (reference_dir / name).read_bytes().decode().splitlines(keepends=True)
    path = tmp_path / Path(name).name
    variants = [lines[:n] for n in range(len(lines))] + [lines[:n] + lines[n + 1 :] for n in range(len(lines))]
    refused, read = [], 0
    for variant in variants:
        path.write_bytes("".join(variant).encode())
        with _deadline(DEADLINE), warnings.catch_warnings():
            warnings.simplefilter("ignore", UnusualValueWarning)
            try:
                reader([path]) if reader is read_polars else reader(path)
                read += 1
            except InputError as err:  # any other exception fails the test: an internal error
                refused.append(str(err))
    assert all("\n" not in m and m.startswith(str(path)) for m in refused), refused
    # Deleting a comment, a blank or a trailing line leaves a readable file; every truncation inside the
    # table and every deleted keyword or row is refused. (Over half of all variants are refused.)
    assert len(refused) > len(lines)
    assert read > 0


# --- the solvers: caps and failures named ---------------------------------------------------------------------


def test_a_polar_near_the_lift_limit_gives_a_clear_answer_not_nan(reference_dir, tmp_path):
    # Cl = -12 (inside 4π, far beyond any airfoil) on the 7 outer stations: a warning, then no driving torque.
    fst = _broken(reference_dir, tmp_path, OUTER, _table_column(1, "-12.0"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        deck = load_deck(fst)
    assert [w.category for w in caught] == [UnusualValueWarning]
    assert "Cl = -12 is unusual" in str(caught[0].message)
    with pytest.raises(InputError, match=r"wind_speed = 11\.4 m/s: the rotor does not start.*-4\.1\d*e\+07 N m"):
        operating_point(11.4, BEM(deck.aero), Baseline())


def test_bem_without_an_inflow_root_names_the_station_and_the_wind(monkeypatch):
    bem = BEM(nrel5mw_aero())
    honest = bem._eval

    def no_root(phi, station, vx, vy, pitch):
        residual, a, ap = honest(phi, station, vx, vy, pitch)
        return np.abs(residual) + 1.0, a, ap  # positive everywhere: no sign change in any bracket

    monkeypatch.setattr(bem, "_eval", no_root)
    with pytest.raises(ConvergenceError, match=r"no inflow angle .* at station 1 of 17 \(r = 2\.867 m, airfoil "
                       r"Cylinder1\), wind speed 11\.4 m/s, rotor speed 1\.2 rad/s, pitch 0 deg"):  # fmt: skip
        bem.steady(11.4, 1.2, 0.0)


def test_bem_iteration_cap_names_the_station(monkeypatch):
    monkeypatch.setattr(bem_module, "STEADY_MAXITER", 1)
    with pytest.raises(
        ConvergenceError, match=r"did not converge in 1 iterations at station \d+ of 17 .* wind speed 8"
    ):
        BEM(nrel5mw_aero()).steady(8.0, 0.9, 0.0)


def test_trim_iteration_caps_name_the_wind_speed(monkeypatch):
    bem = BEM(nrel5mw_aero())
    monkeypatch.setattr(bem_module, "TRIM_MAXITER", 1)
    with pytest.raises(ConvergenceError, match=r"trim: the pitch .* at wind speed 15 m/s .* in 1 iterations"):
        bem.trim_pitch(15.0, 1.2671, 97 * Baseline().rated_torque)
    monkeypatch.setattr(control_module, "TRIM_MAXITER", 1)
    with pytest.raises(ConvergenceError, match=r"trim: the rotor speed .* at wind speed 8 m/s did not converge in 1"):
        steady_operating_point(bem, 8.0)


def test_static_start_that_does_not_converge_names_the_worst_dof(monkeypatch):
    c = build(11.4)
    monkeypatch.setattr(initial_module, "_NEWTON_ITERATIONS", 0)  # the trimmed guess is not static: no step left
    with pytest.raises(
        ConvergenceError,
        match=r"static start: no static equilibrium .* V0 = 11\.4 m/s.* in 0 Newton iterations .* on q\w+\)",
    ):
        initial_module.initial_state(c, 0.01)


def test_a_structure_that_buckles_is_refused_by_build_before_any_computation():
    heavy = dataclasses.replace(nrel5mw_turbine(), hub_mass=5.678e12)
    with pytest.raises(InputError, match=r"the tower buckles fore-aft under the rotor-nacelle assembly"):
        build(11.4, turbine=heavy)
