"""Animation cost against the batch size: one collection, not one artist per robot.

Run: ``python benchmarks/bench_animate.py`` (about 1 min). For 1, 100 and 500
robots on the figure-eight (10 s at 20 ms), ``tsfmpc.plotting.animate`` writes a
60-frame GIF of 400 x 400 pixels into a temporary folder; the script prints the
seconds per frame (best of 2) and the file size. Drawing the frames and encoding
the GIF are both in the time.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np

import tsfmpc
from tsfmpc.plotting import animate

FRAMES = 60


def main() -> None:
    ref = tsfmpc.figure_eight()
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as folder:
        for n in (1, 100, 500):
            q0 = ref(0.0).q + rng.normal(scale=0.5, size=(n, 3))
            res = tsfmpc.simulate(tsfmpc.TaylorMPC(h=0.1), ref, q0, t_final=10, dt=0.02)
            path = Path(folder) / f"n{n}.gif"
            best = float("inf")
            for _ in range(2):
                start = time.perf_counter()
                animate(res, path, frames=FRAMES)
                best = min(best, time.perf_counter() - start)
            size = path.stat().st_size / 2**20
            print(
                f"{n:4d} robots: {1e3 * best / FRAMES:6.1f} ms per frame, "
                f"{size:.2f} MiB for {FRAMES} frames"
            )


if __name__ == "__main__":
    main()
