"""One vocabulary: every option of every command comes from `rollersim.cli.options`, and agrees across commands."""

from __future__ import annotations

import argparse
from collections import defaultdict

import pytest

from rollersim.cli import app, export_c, options
from rollersim.cli.simulate import check_load_options, turbine_load_spec


def _commands() -> dict[str, argparse.ArgumentParser]:
    """Every command's parser: the registered subcommands and those that parse their own options."""
    parser = app._parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    commands = {name: p for name, p in sub.choices.items() if name not in app.RAW_COMMANDS}
    commands["export-c"] = export_c.parser()
    return commands


def _actions():
    """(command, action) for every option and positional argument but -h."""
    for name, p in _commands().items():
        for a in p._actions:
            if not isinstance(a, argparse._HelpAction):
                yield name, a


def test_every_option_is_declared_in_options():
    undeclared = [(c, a.option_strings or a.dest) for c, a in _actions() if not hasattr(a, "rollersim_option")]
    assert undeclared == [], "add these through rollersim.cli.options.add"


def test_the_same_dest_has_one_name_default_help_and_type_in_every_command():
    seen: dict[str, dict[str, tuple]] = defaultdict(dict)
    for command, a in _actions():
        if a.help == argparse.SUPPRESS:
            continue  # a deprecated spelling: checked below
        key = a.rollersim_option
        o = options.OPTIONS[key]
        # A per-command default (what --out writes) shows in the help; the flag and type are still one.
        what = (tuple(a.option_strings), a.type, None if o.per_command else (a.default, a.help))
        seen[a.dest].setdefault(key, what)
        assert seen[a.dest][key] == what, f"{command}: {a.dest} differs from another command's"
    for dest, keys in seen.items():
        if len(keys) > 1:
            # Two definitions of one dest: all but one must be declared variants of it, with a reason.
            bases = {k for k in keys if options.OPTIONS[k].variant_of is None}
            assert len(bases) <= 1, f"{dest}: {sorted(keys)} are defined twice"
            for k in set(keys) - bases:
                assert options.OPTIONS[k].why, f"{k}: a variant of {options.OPTIONS[k].variant_of} says why"


def test_out_is_an_output_folder_in_every_command():
    """`--out` was a folder (simulate, sweep, ...) in some commands and a file (loads, turbine) in others."""
    outs = {c: a for c, a in _actions() if "--out" in a.option_strings}
    assert {"simulate", "sweep", "loads", "turbine", "paper", "validate", "design", "export-c"} <= set(outs)
    for command, a in outs.items():
        # One definition (no variant may give --out another meaning), one dest, a folder named in its help.
        assert a.rollersim_option == "out", f"{command}: --out is {a.rollersim_option!r}, not the output folder"
        assert a.dest == "out"
        assert a.help.startswith(options.OPTIONS["out"].help), f"{command}: {a.help}"
    assert [k for k, o in options.OPTIONS.items() if o.flag == "--out"] == ["out"]


@pytest.mark.parametrize(("out", "old"), [("run.nc", True), ("run.OUT", True), ("loads.csv", True), ("dir", False)])
def test_the_old_single_file_out_is_recognised_with_one_warning(tmp_path, out, old):
    target = tmp_path / out
    if old:
        with pytest.warns(FutureWarning, match=rf"--out {target} \(a file\) is deprecated: give a folder, --out DIR"):
            assert options.old_out_file(target, "loads.nc")
    else:
        assert not options.old_out_file(target, "loads.nc")
    # An existing folder is a folder, whatever its name ends in.
    (tmp_path / "set.nc").mkdir()
    assert not options.old_out_file(tmp_path / "set.nc", "loads.nc")


def test_every_option_has_help_and_shows_its_default():
    hidden = []
    for command, a in _actions():
        if a.help == argparse.SUPPRESS or isinstance(a, argparse._VersionAction):
            continue
        assert a.help, f"{command} {a.option_strings}: no help"
        if a.required or (a.nargs == 0 and not isinstance(a, argparse.BooleanOptionalAction)):
            continue  # a required argument, or a flag (off unless given)
        if "(default: " not in a.help:
            hidden.append((command, a.option_strings or a.dest))
    assert hidden == [], "the help hides these defaults"


def test_an_option_cannot_be_given_another_default_by_one_command():
    with pytest.raises(ValueError, match="one default in every command"):
        options.add(argparse.ArgumentParser(), "seed", seed=0)


@pytest.mark.parametrize(
    ("argv", "dest", "value", "old", "new"),
    [
        (["simulate", "--t-end", "20"], "tmax", 20.0, "--t-end", "--tmax"),
        (["sweep", "--t-end", "20"], "tmax", 20.0, "--t-end", "--tmax"),
        (["loads", "--t", "20"], "tmax", 20.0, "--t", "--tmax"),
        (["turbine", "--t", "20"], "tmax", 20.0, "--t", "--tmax"),
        (["bench", "sim2dof", "--t-end", "20"], "tmax", 20.0, "--t-end", "--tmax"),
        (["optimize", "--I", "0.2"], "ti", 0.2, "--I", "--ti"),
        (["loads", "--I", "0.2"], "ti", 0.2, "--I", "--ti"),
    ],
)
def test_an_old_spelling_still_works_with_one_warning_line(capsys, argv, dest, value, old, new):
    app.warnings.showwarning = app._show_warning  # as `main` sets it
    try:
        args = app._parser().parse_args(argv)
    finally:
        app.warnings.showwarning = app.warnings._showwarning_orig
    assert getattr(args, dest) == value
    err = capsys.readouterr().err.splitlines()
    removed = "(the old spelling is removed in the next release)"
    assert err == [f"rollersim: warning: {old} is deprecated: use {new} {removed}"]


def test_the_new_spelling_warns_nothing(capsys):
    args = app._parser().parse_args(["simulate", "--tmax", "20", "--ti", "0.2"])
    assert (args.tmax, args.ti) == (20.0, 0.2)
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("load", ["turbine", "synthetic"])
def test_simulate_sweep_and_optimize_take_one_load_with_one_seed(load):
    """`sweep --load turbine` was accepted without being in its help, and then ran on seed 0, not 1."""
    made = {}
    for command in ("simulate", "sweep", "optimize"):
        args = app._parser().parse_args([command, "--load", load])
        check_load_options(args)
        made[command] = (args.seed, args.tmax, args.dt) + ((turbine_load_spec(args),) if load == "turbine" else ())
    assert made["sweep"] == made["simulate"] == made["optimize"]
    assert made["sweep"][0] == options.SEED
    # The default load is the turbine's in all three.
    for command in ("simulate", "sweep", "optimize"):
        args = app._parser().parse_args([command])
        check_load_options(args)
        assert args.load == "turbine", command


def test_version_and_debug_are_in_the_help(capsys):
    with pytest.raises(SystemExit) as exc:
        app.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "--version" in out
    assert "--debug" in out
    with pytest.raises(SystemExit) as exc:
        app.main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.startswith("rollersim ")


def test_the_api_takes_the_commands_seed_and_record_length():
    """`rollersim.optimize` and its load resolver default as the commands do (a sweep of the API and of the CLI
    on "the turbine load" is one realisation)."""
    import inspect  # noqa: PLC0415

    from rollersim.optimize.api import optimize, resolve_load  # noqa: PLC0415
    from rollersim.turbine.loads import DEFAULT_SEED, DEFAULT_T  # noqa: PLC0415

    for f in (optimize, resolve_load):
        p = inspect.signature(f).parameters
        assert (p["seed"].default, p["t_end"].default, p["dt"].default) == (options.SEED, options.TMAX, options.DT)
    assert (DEFAULT_SEED, DEFAULT_T) == (options.SEED, options.TMAX)
