"""``rollersim``: derive, simulate, optimise, export C, validate, benchmark.

Each command is a module of this package that registers its subcommand (`register(subparsers)`, setting
``run=callable(args) -> int``); the entry point finds them in `COMMANDS` and imports nothing else at start,
so that ``rollersim --help`` stays instant. Commands that parse their own options (`RAW_COMMANDS`) get the
rest of the command line.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback
import warnings

from rollersim.core import interrupt

#: The registered commands, in the order of ``rollersim --help``: the modules whose `register` adds them.
COMMANDS = (
    "rollersim.cli.simulate",
    "rollersim.cli.derive",
    "rollersim.cli.export_c",
    "rollersim.cli.export_stc",
    "rollersim.cli.bench",
    "rollersim.cli.optimize",
    "rollersim.cli.loads",
    "rollersim.cli.turbine",
    "rollersim.cli.paper",
    "rollersim.cli.validate",
    "rollersim.cli.design",
)
#: Commands that parse their own options: name → module with ``main(argv) -> int``.
RAW_COMMANDS = {"derive": "rollersim.cli.derive", "export-c": "rollersim.cli.export_c"}


def version() -> str:
    """The installed distribution's version (its metadata; the source tree's pyproject when not installed)."""
    from importlib import metadata  # noqa: PLC0415

    try:
        return metadata.version("rollersim")
    except metadata.PackageNotFoundError:
        return "unknown (not installed)"


class _Version(argparse.Action):
    """``--version``: the version is looked up only when asked (importlib.metadata takes 0.1 s of CPU)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"rollersim {version()}")
        parser.exit()


class _Parser(argparse.ArgumentParser):
    """argparse with the one-line errors of every other bad input (README, Reliability); --help has the usage."""

    def error(self, message: str):
        command = self.prog.removeprefix("rollersim").strip()
        self.exit(2, f"rollersim: error: {command + ': ' if command else ''}{message}\n")


def _parser() -> argparse.ArgumentParser:
    ap = _Parser(
        prog="rollersim", description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--version", action=_Version, help="print the installed version and exit")
    # `main` takes --debug out of the command line wherever it is; it is declared here for the help.
    ap.add_argument("--debug", action="store_true", help="on an internal error, print its traceback (any position)")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)
    for module in COMMANDS:
        importlib.import_module(module).register(sub)
    return ap


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"rollersim: warning: {message}", file=sys.stderr)


def _dispatch(argv: list[str]) -> int:
    # derive and export-c own their options; hand them the rest of the line.
    if argv and argv[0] in RAW_COMMANDS:
        return importlib.import_module(RAW_COMMANDS[argv[0]]).main(argv[1:])
    args = _parser().parse_args(argv)
    return args.run(args)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``rollersim`` command.

    Expected errors (`rollersim.core.validation.UserError`: bad input, stale artefacts, unwritable targets,
    divergence) print one line and exit 2; anything else prints one line with a hint and exits 1, the
    traceback only under ``--debug``. SIGINT and SIGTERM exit 130 and 143 within 2 s with nothing half-written,
    and never once the results are written (`rollersim.core.interrupt`). Without `argv` the run is the process
    (the ``rollersim`` command): a signal after the run ends it at once with the run's status.
    """
    program = argv is None
    if program:
        # Before NumPy loads its BLAS: the commands run their own threads beside it (the compiles, the outputs'
        # thread, lanes, sweeps), and a BLAS spinning on every core against them is slower than one thread:
        # 3.9 s against 6.8 s for a turbine's set-up checks, 11 s against 16 s for its linearisation at load 5
        # on 2 cores (measured). An OPENBLAS_NUM_THREADS the user sets wins.
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    interrupt.install(program=program)
    shown = warnings.showwarning
    if not debug:
        warnings.showwarning = _show_warning
    status = 1
    try:
        status = _run(argv, debug)
    except SystemExit as exc:  # argparse: --help, or a malformed command line (its message is printed)
        status = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
        raise
    finally:
        warnings.showwarning = shown
        interrupt.finish(status)
    return status


def _run(argv: list[str], debug: bool) -> int:
    try:
        return _dispatch(argv)
    except KeyboardInterrupt:
        pass
    except Exception as exc:
        if interrupt.received() is None:
            return _report(exc, debug)
    # Interrupted: an error after a signal is the interruption's (the run was stopping), not a finding.
    print(interrupt.message(interrupt.received()), file=sys.stderr)
    return interrupt.status(interrupt.received())


def _report(exc: Exception, debug: bool) -> int:
    """Print the one line of an error and return the exit status: 2 for the user's errors, 1 for internal ones."""
    # Imported here, not at start: NumPy (which validation needs) would double the time of ``rollersim --help``.
    from rollersim.core.validation import UserError  # noqa: PLC0415

    if isinstance(exc, UserError):
        print(f"rollersim: error: {exc}", file=sys.stderr)
        return 2
    if isinstance(exc, OSError):  # a file the user named: missing, unreadable, a full disk
        where = f": {exc.filename}" if exc.filename else ""
        print(f"rollersim: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    if debug:
        traceback.print_exc()
    print(
        f"rollersim: internal error ({type(exc).__name__}: {exc}); "
        "rerun with --debug for the traceback, and please report it",
        file=sys.stderr,
    )
    return 1


if __name__ == "__main__":
    sys.exit(main())
