"""The command line: reproduce, study, simulate, evaluate and track (see --help).

Every error is one line on stderr that names the flag: exit 2 for a usage
error (a bad flag or value, an output path that cannot be written, checked
before any work), 1 for a run that failed. ``--debug`` shows the traceback.

Each subcommand is its own module (its arguments and what it runs, a
:class:`~tsfmpc.cli.common.Command`); the controllers that ``simulate`` and
``track`` build are one registry, :data:`tsfmpc.cli.controllers.CONTROLLERS`.
"""

from __future__ import annotations

import argparse
import errno
import sys
import warnings
from collections.abc import Sequence

from .._version import __version__
from . import evaluate, reproduce, simulate, study, track
from .common import (
    USAGE,
    Command,
    HelpFormatter,
    Parser,
    UsageError,
    one_line_warning,
    with_flags,
)

__all__ = ["main"]

#: The subcommands, in the order ``tsfmpc --help`` lists them.
COMMANDS: dict[str, Command] = {
    c.name: c
    for c in (
        reproduce.COMMAND,
        study.COMMAND,
        simulate.COMMAND,
        evaluate.COMMAND,
        track.COMMAND,
    )
}

EPILOG = """examples:
  tsfmpc reproduce --out tsfmpc-results      # the paper's figures and table
  tsfmpc reproduce --quick --out /tmp/quick  # a short smoke run
  tsfmpc simulate --reference figure_eight --h 0.1 --q0 0 2 0.785 --out run1
  tsfmpc simulate --t-final 10 --animate run1.gif  # robots, trails, a clock
  tsfmpc simulate --reference limacon --controller lqr --q0 -20 -5 1.047 \\
      --t-final 80 --kv 0.8 --komega 0.8
  tsfmpc evaluate run.bag --out run-report     # how a recorded run tracked its path
  tsfmpc track run.bag --out cmd.bag --rate 50 # commands for the bag's path
"""


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success (and for ``--help``, ``--version``), 1 for a run that
        failed, 2 for a usage error, 130 when interrupted.
    """
    try:
        parser, commands = _parser()
        try:
            args, extra = parser.parse_known_args(argv)
            if extra:  # the subcommand's usage, not the top level's
                chosen = commands.get(args.command, parser)
                chosen.error(f"unrecognized arguments: {' '.join(extra)}")
        except SystemExit as stop:  # --help, --version, or a usage error
            return 0 if stop.code is None else int(stop.code)
        if args.command is None:
            parser.print_help(sys.stderr)
            return 2
        with warnings.catch_warnings():
            warnings.showwarning = one_line_warning  # restored on leaving the block
            return _run(COMMANDS[args.command], args)
    except KeyboardInterrupt:  # before or after the command ran
        print("\ntsfmpc: interrupted", file=sys.stderr)
        return 130


def _run(command: Command, args: argparse.Namespace) -> int:
    """Run a command; turn its exceptions into one-line messages and exit codes."""
    try:
        return command.run(args)
    except UsageError as exc:
        print(f"tsfmpc {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            "\ntsfmpc: interrupted"
            + (
                "; what was finished is kept: the same command resumes"
                if command.resumes
                else ""
            ),
            file=sys.stderr,
        )
        return 130
    except Exception as exc:
        if args.debug:
            raise
        if isinstance(exc, OSError) and exc.filename is not None:
            code = errno.errorcode.get(exc.errno or 0)  # ENOSPC for a full disk
            message = f"{exc.filename}: {exc.strerror}" + (f" ({code})" if code else "")
        else:
            message = with_flags(str(exc))
        print(f"tsfmpc {args.command}: error: {message}", file=sys.stderr)
        # ImportError: an optional extra not installed (its message says which)
        expected = (ValueError, TypeError, OSError, RuntimeError, ImportError)
        if not isinstance(exc, expected):
            print("  (an unexpected error: --debug shows where)", file=sys.stderr)
        # a value the library refused, or a missing or misplaced file, is a usage
        # error; anything else (a diverged run, a full disk) a failed run
        return 2 if isinstance(exc, USAGE) else 1


def _parser() -> tuple[argparse.ArgumentParser, dict[str, argparse.ArgumentParser]]:
    """Return the parser and each subcommand's, by name."""
    common = Parser(add_help=False)
    common.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show the traceback of an error",
    )
    parser = Parser(
        formatter_class=HelpFormatter,
        prog="tsfmpc",
        description="Taylor-series fuzzy MPC for wheeled robots.",
        epilog=EPILOG,
    )
    parser.add_argument("--version", action="version", version=f"tsfmpc {__version__}")
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of an error"
    )
    sub = parser.add_subparsers(dest="command", parser_class=Parser)
    commands: dict[str, argparse.ArgumentParser] = {}
    for command in COMMANDS.values():
        commands[command.name] = sub.add_parser(
            command.name,
            help=command.help,
            epilog=None if command.epilog is None else command.epilog(),
            formatter_class=HelpFormatter,
            parents=[common],
        )
        command.add_arguments(commands[command.name])
    return parser, commands
