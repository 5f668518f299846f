"""What every subcommand shares: the parser, number types, checks, exit codes."""

from __future__ import annotations

import argparse
import contextlib
import math
import multiprocessing
import os
import signal
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "USAGE",
    "Command",
    "HelpFormatter",
    "Parser",
    "UsageError",
    "check_file",
    "check_folder",
    "check_writable",
    "cores",
    "draw_into_files",
    "finite",
    "integer",
    "nonnegative",
    "nonnegative_int",
    "nonzero",
    "one_line_warning",
    "positive",
    "positive_int",
    "with_flags",
    "worker_pool",
]


@dataclass(frozen=True)
class Command:
    """A subcommand: its name, one-line help, arguments and what it runs.

    Parameters
    ----------
    name : str
        ``tsfmpc NAME``.
    help : str
        The line ``tsfmpc --help`` lists.
    add_arguments : callable
        ``add_arguments(parser)`` declares the subcommand's arguments.
    run : callable
        ``run(args) -> int``, the exit code.
    epilog : callable, optional
        ``epilog()``: text after the subcommand's help (a list of choices).
    resumes : bool, optional
        Whether an interrupted run resumes from what it finished.
    """

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    epilog: Callable[[], str] | None = None
    resumes: bool = False


class UsageError(Exception):
    """A flag combination or output path refused before any work (exit 2)."""


#: The library's exceptions that mean a value or file the user gave was refused.
USAGE = (
    ValueError,
    TypeError,
    FileNotFoundError,
    FileExistsError,
    IsADirectoryError,
    NotADirectoryError,
)


class Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors (exit 2) and the help's defaults."""

    def error(self, message: str) -> Any:
        """Exit 2 with one line that points to this command's help."""
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class HelpFormatter(
    argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter
):
    """Help with the examples as written and every option's default, once.

    argparse's "(default: ...)" is added only where the help does not state
    the default itself and there is one to state (not None, not a switch's
    False).
    """

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if "default" in text or action.default is None or action.default is False:
            return text
        return super()._get_help_string(action)


#: The library's parameter names as the command line spells them, so that a
#: message from the library names the flag to change.
FLAGS = {
    "`t_final`": "`--t-final`",
    "`rate`": "`--rate`",
    "`accel_max`": "`--accel-max`",
    "`path_index`": "`--path-index`",
    "`path_topic`": "`--path-topic`",
    "`odom_topic`": "`--odom-topic`",
    "`cmd_topic`": "`--cmd-topic`",
    "`storage`": "`--storage`",
    "`limits`": "`--limits`",
    "`overwrite`": "`--overwrite`",
    "`bag`": "BAG",
    "`out`": "`--out`",
    "LookaheadTaylorMPC": "LookaheadTaylorMPC (`--controller lookahead`)",
    "`dt`": "`--dt`",
    "`control_period`": "`--control-period`",
    "`h`": "`--h`",
    "`measurement_noise`": "`--noise`",
    "`q0`": "`--q0`",
    "`k_v`": "`--kv`",
    "`k_omega`": "`--komega`",
    "`t_start`": "`--t-start`",
    "`seed`": "`--seed`",
    "`n`": "`--n`",
    "`clock`": "`--clock`",
    "`cmd_type`": "`--cmd-type`",
    "overwrite=True (--overwrite)": "--overwrite",
}


def with_flags(message: str) -> str:
    """Return `message` with the library's parameter names spelled as flags."""
    for name, flag in FLAGS.items():
        message = message.replace(name, flag)
    return message


def one_line_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: Any = None,
    line: str | None = None,
) -> None:
    """Print a warning as one line (replaces :func:`warnings.showwarning`)."""
    print(f"tsfmpc: warning: {with_flags(str(message))}", file=sys.stderr)


def _number(kind: Callable[[str], Any], test: Callable[[Any], bool], what: str) -> Any:
    """Return an argparse type: `kind` of the text, refused unless `test`."""

    def convert(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not test(value):
            raise argparse.ArgumentTypeError(f"must be {what}, got {text}")
        return value

    return convert


integer = _number(int, lambda v: True, "an integer")
positive_int = _number(int, lambda v: v >= 1, "a positive integer")
nonnegative_int = _number(int, lambda v: v >= 0, "an integer >= 0")
positive = _number(float, lambda v: math.isfinite(v) and v > 0, "a number > 0 (finite)")
nonnegative = _number(
    float, lambda v: math.isfinite(v) and v >= 0, "a number >= 0 and finite"
)
finite = _number(float, math.isfinite, "a finite number")
nonzero = _number(
    float,
    lambda v: math.isfinite(v) and v != 0,
    "a finite nonzero number (negative: a wiring fault)",
)


def check_folder(path: Path, flag: str) -> None:
    """Refuse up front an output folder that cannot be created or written."""
    if path.exists() and not path.is_dir():
        raise UsageError(f"`{flag}` {path} exists and is not a folder")
    check_writable(path, flag)


def check_file(path: Path, flag: str, suffixes: tuple[str, ...]) -> None:
    """Refuse up front an output file of the wrong kind or in an unwritable place."""
    if path.suffix.lower() not in suffixes:
        raise UsageError(
            f"`{flag}` must end in {' or '.join(suffixes)}, got {path.name!r}"
        )
    if path.is_dir():
        raise UsageError(f"`{flag}` {path} is a folder, not a file")
    check_writable(path.parent, flag)


def check_writable(folder: Path, flag: str) -> None:
    """Create and remove a file in the nearest existing folder of `folder`."""
    existing = folder.absolute()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise UsageError(f"`{flag}` {folder}: {existing} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".tsfmpc-probe.", dir=existing)
    except OSError as exc:
        raise UsageError(
            f"`{flag}` {folder}: cannot write in {existing} ({exc.strerror})"
        ) from None
    os.close(fd)
    os.unlink(probe)


def draw_into_files() -> None:
    """Choose matplotlib's non-interactive backend: the command line only saves.

    Called before pyplot is imported, by the commands that save figures; the
    library itself never chooses a backend.
    """
    import matplotlib

    matplotlib.use("Agg")


def cores() -> int:
    """Return the cores this process may run on (affinity), not all the machine's."""
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 0
    return n or os.cpu_count() or 1


@contextlib.contextmanager
def worker_pool(
    workers: int, *, quiet_warnings: bool = False
) -> Iterator[ProcessPoolExecutor]:
    """Yield a process pool whose workers leave Ctrl-C to this process.

    Its workers end with this process, SIGKILL included
    (:func:`tsfmpc.executors.process_pool`).

    A worker ignores SIGINT (Ctrl-C reaches the whole process group, and a
    worker's KeyboardInterrupt would print its traceback); when the block
    ends by an exception (Ctrl-C here), the queued chunks are dropped and the
    running ones stopped, so the command ends at once in one line.

    Parameters
    ----------
    workers : int
        Worker processes.
    quiet_warnings : bool, optional
        The workers ignore ``UserWarning`` (a study's runs: each study ignores
        its runs' warnings where it starts them, but the workers are forked
        when the pool opens, before that, and keep the filters of then).

    Yields
    ------
    concurrent.futures.ProcessPoolExecutor
    """
    from ..executors import process_pool

    init = ignore_interrupts_and_warnings if quiet_warnings else ignore_interrupts
    pool = process_pool(workers, initializer=init)
    try:
        _start_workers(pool)
        yield pool
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        # the pool's workers are this process's only multiprocessing children
        for child in multiprocessing.active_children():
            child.terminate()
        raise
    finally:
        pool.shutdown(wait=True)


def _start_workers(pool: ProcessPoolExecutor) -> None:
    """Start the pool's workers now, with Ctrl-C held back while they fork.

    A SIGINT that lands in a fork's bookkeeping (the parent's at-fork hooks)
    is printed and dropped by Python, and a worker forked before its
    initializer ran would take it: held back, it is raised right after.
    """
    mask = getattr(signal, "pthread_sigmask", None)
    if mask is None:  # no signal masks (Windows): start the workers anyway
        pool.submit(int).result()
        return
    held = mask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        pool.submit(int).result()  # a fork pool starts every worker at once
    finally:
        mask(signal.SIG_SETMASK, held)


def ignore_interrupts() -> None:
    """Ignore SIGINT in this process (a worker's initializer)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def ignore_interrupts_and_warnings() -> None:
    """Ignore SIGINT and ``UserWarning`` in this process (a study's worker)."""
    ignore_interrupts()
    warnings.simplefilter("ignore", UserWarning)
