"""Memory follows what is kept: peak memory of long runs, refusal of huge ones.

Run: ``python benchmarks/bench_memory.py`` (about 70 s). Each case runs in a
fresh interpreter and reports its peak resident memory (``ru_maxrss``):

* one robot on the figure-eight, 1e7 steps of 1 ms, keeping only the last
  record (``record_every=1e7``);
* the same interpreter with nothing simulated (the baseline of numpy, scipy
  and tsfmpc imported);
* 1e6 robots for 2 s at 1 ms with ``record_every=1``: refused before any work,
  with the estimate (time to the refusal).
"""

from __future__ import annotations

import subprocess
import sys

CASES = {
    "imports only": "pass",
    "1 robot, 1e7 steps, record_every=1e7": (
        "T.simulate(T.TaylorMPC(h=0.1), T.figure_eight(), [0.0, 2.0, 0.785],"
        " t_final=1e4, dt=1e-3, record_every=10**7)"
    ),
}
TEMPLATE = """
import resource, time
import numpy as np
import tsfmpc as T
start = time.perf_counter()
{body}
elapsed = time.perf_counter() - start
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, elapsed)
"""
REFUSAL = """
import time
import numpy as np
import tsfmpc as T
q0 = np.zeros((10**6, 3))
start = time.perf_counter()
try:
    T.simulate(T.TaylorMPC(h=0.1), T.figure_eight(), q0, t_final=2.0, dt=1e-3)
except MemoryError as exc:
    print(f"{time.perf_counter() - start:.3f} s: {exc}")
"""


def main() -> None:
    print("| case | peak memory [MB] | time [s] |")
    print("|---|---|---|")
    for name, body in CASES.items():
        out = subprocess.run(
            [sys.executable, "-c", TEMPLATE.format(body=body)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()
        print(f"| {name} | {float(out[0]):.0f} | {float(out[1]):.1f} |", flush=True)
    refusal = subprocess.run(
        [sys.executable, "-c", REFUSAL], capture_output=True, text=True, check=True
    ).stdout.strip()
    print(f"\n1e6 robots, 2 s at 1 ms, record_every=1: refused after {refusal}")


if __name__ == "__main__":
    main()
