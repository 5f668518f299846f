"""How long ``import tsfmpc`` takes, and a first simulation after it.

Run: ``python benchmarks/bench_import.py`` (about 10 s). Each measurement is a
fresh interpreter (``python -c``), timed from its start to its end, best of 7;
the bare interpreter's own start (``python -c pass``) is subtracted, so the
figure is the import alone. ``import numpy`` is printed beside it as the anchor
(a load on the machine scales both), and the first use of ``tsfmpc.simulate``
shows where the deferred cost goes. The machine's load average is printed with
the figures.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

REPEATS = 7

CASES = {
    "python -c pass (subtracted)": "pass",
    "import numpy (anchor)": "import numpy",
    "import tsfmpc": "import tsfmpc",
    "import tsfmpc; tsfmpc.simulate (first use)": "import tsfmpc; tsfmpc.simulate",
    "import scipy.interpolate (what tsfmpc used to pay)": "import scipy.interpolate",
}


def best(code: str) -> float:
    """Return the best wall time in s of a fresh interpreter running `code`."""
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load average (1 min) {load:.2f} on {os.cpu_count()} cores")
    bare = best(CASES["python -c pass (subtracted)"])
    print(f"{'python -c pass':52s} {bare * 1e3:7.1f} ms (interpreter start)")
    for name, code in list(CASES.items())[1:]:
        seconds = best(code) - bare
        print(f"{name:52s} {seconds * 1e3:7.1f} ms")


if __name__ == "__main__":
    main()
