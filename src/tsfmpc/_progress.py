"""Progress on stderr for the command line: a bar on a terminal, lines elsewhere.

The library reports progress as messages through a ``progress=`` callable; a
message that holds a count ``k/N`` (``"chunk 3/40 done"``, ``"[2/13] maneuver1:
TS-FMPC"``) moves the bar. On a terminal the bar is redrawn in place with the
rate and the time left; when stderr is not a terminal (a log, CI) every message
is one plain line, as before.
"""

from __future__ import annotations

import re
import sys
import time
from typing import TextIO

__all__ = ["ProgressReporter", "format_bar"]

_COUNT = re.compile(r"(\d+)/(\d+)")


def format_bar(
    label: str, done: int, total: int, elapsed: float, width: int = 24
) -> str:
    """One line of progress: label, bar, count, rate and time left."""
    fraction = min(1.0, done / total) if total else 1.0
    filled = round(width * fraction)
    bar = "#" * filled + "." * (width - filled)
    rate = done / elapsed if elapsed > 0 else 0.0
    if 0 < done < total and rate > 0:
        left = (total - done) / rate
        eta = f", {rate:.3g}/s, {left:.0f} s left"
    elif done >= total:
        eta = f", {elapsed:.1f} s"
    else:
        eta = ""
    return f"[tsfmpc] [{bar}] {done}/{total} {label}{eta}"


class ProgressReporter:
    """A ``progress=`` callable that draws a bar on a terminal.

    Parameters
    ----------
    stream : file, optional
        Where to write (default ``sys.stderr``).
    enabled : bool, optional
        False: say nothing (``--quiet``).
    """

    def __init__(self, stream: TextIO | None = None, *, enabled: bool = True) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._total: int | None = None
        self._start = time.monotonic()
        self._open = False  # a bar line not yet ended

    def __call__(self, message: str) -> None:
        """Report `message`."""
        if not self.enabled:
            return
        if not self.tty:
            print(f"[tsfmpc] {message}", file=self.stream, flush=True)
            return
        match = _COUNT.search(message)
        if match is None:
            self._end_line()
            print(f"[tsfmpc] {message}", file=self.stream, flush=True)
            return
        done, total = int(match[1]), int(match[2])
        if total != self._total or done <= 1:  # a new count: its own clock
            self._end_line()
            self._total, self._start = total, time.monotonic()
        label = " ".join(_COUNT.sub("", message).split()).strip(" []:")
        line = format_bar(label, done, total, time.monotonic() - self._start)
        self.stream.write("\r\x1b[2K" + line)
        self.stream.flush()
        self._open = True
        if done >= total:
            self._end_line()

    def _end_line(self) -> None:
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False
