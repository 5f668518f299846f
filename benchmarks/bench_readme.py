"""The timings the README quotes: its first example, its two commands.

Run: ``python benchmarks/bench_readme.py`` (a few minutes: it runs the full
``tsfmpc reproduce`` once), or ``python benchmarks/bench_readme.py --suite`` to
time the test suite as well (``python -m pytest``, as CI runs it; about a
quarter of an hour under load). Each command runs in a fresh interpreter, in
a temporary folder, timed on the wall clock and in CPU seconds; the machine's
load average (1 min) and core count are printed before and after each, since
other work on the machine slows the wall time of every figure alike.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def first_example() -> str:
    """Return the README's first example, as printed there."""
    text = (ROOT / "README.md").read_text()
    return (
        text.split("## A first example", 1)[1].split("```python", 1)[1].split("```")[0]
    )


def load() -> str:
    """Return the load average (1 min) and the cores, as text."""
    avg = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"load {avg:.1f} on {os.cpu_count()} cores"


def timed(name: str, argv: list[str], cwd: Path) -> None:
    """Run `argv` in `cwd`; print its wall and CPU time and the load around it.

    The CPU time (user + system, of the command and its worker processes) is
    what the load does not change much: on an idle machine with 2 cores, the
    wall time lies between it and half of it.
    """
    before = load()
    cpu_before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(argv, cwd=cwd, check=True, capture_output=True)
    seconds = time.perf_counter() - start
    cpu_after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (cpu_after.ru_utime - cpu_before.ru_utime) + (
        cpu_after.ru_stime - cpu_before.ru_stime
    )
    print(
        f"{name:40s} wall {seconds:7.1f} s, CPU {cpu:7.1f} s "
        f"({before} before, {load()} after)"
    )


def main() -> None:
    python = sys.executable
    os.environ["MPLBACKEND"] = "Agg"  # the figures go to files
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        timed("the first example", [python, "-c", first_example()], folder)
        timed(
            "tsfmpc reproduce --quick",
            [python, "-m", "tsfmpc", "reproduce", "--quick", "--quiet", "--out", "q"],
            folder,
        )
        timed(
            "tsfmpc reproduce --out tsfmpc-results",
            [python, "-m", "tsfmpc", "reproduce", "--quiet", "--out", "r"],
            folder,
        )
        if "--suite" in sys.argv[1:]:
            timed(
                "python -m pytest (the test suite)",
                [python, "-m", "pytest", "-q"],
                ROOT,
            )


if __name__ == "__main__":
    main()
