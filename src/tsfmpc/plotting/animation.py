"""Animations of simulation results: robots as oriented triangles with trails.

:func:`animate` writes a GIF (Pillow, which matplotlib brings) or an MP4 (only
where ffmpeg is installed). A batch of hundreds of robots is drawn as one
collection of triangles and one collection of trails, so a frame costs about
the same for 1 or 500 robots.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter
from matplotlib.collections import LineCollection, PolyCollection

from .._atomic import atomic_path
from .._outputs import MARK, check_target, mark_gif
from .._typing import FloatArray
from ..simulation import SimulationResult

__all__ = ["animate"]

#: A robot in its own frame, heading along +x: nose, left rear, right rear
#: (in units of the triangle's length).
_TRIANGLE = np.array([[0.6, 0.0], [-0.4, 0.35], [-0.4, -0.35]])
#: Points kept of each trail: enough for a smooth curve at any record length.
_TRAIL_POINTS = 60


def animate(
    result: SimulationResult,
    path: str | Path,
    *,
    frames: int = 100,
    fps: int = 20,
    trail: float = 2.0,
    size: float = 5.0,
    dpi: int = 80,
    title: str | None = None,
) -> Path:
    """Write an animation of `result`: robots, their trails, the reference, a clock.

    Each robot is a triangle pointing along its heading, followed by its path
    over the last `trail` seconds; the reference's path is dashed and its
    current pose a hollow black triangle. The clock gives the simulated time.
    The file is written atomically (an interrupted write leaves no partial
    file); an existing one is replaced only if tsfmpc wrote it (the comment
    it writes into the GIF, the tag into the MP4), never a user's file, a
    link or a special file.

    Parameters
    ----------
    result : SimulationResult
        A one-robot or batch record.
    path : str or Path
        Target file: ``.gif`` (Pillow) or ``.mp4`` (needs ffmpeg on ``PATH``).
    frames : int, optional
        Number of frames, spread evenly over the record (fewer if the record
        holds fewer samples).
    fps : int, optional
        Frames per second of the file.
    trail : float, optional
        Length of each robot's trail [s]; 0 draws none.
    size : float, optional
        Width and height of the figure [inch].
    dpi : int, optional
        Resolution: the frames are ``size * dpi`` pixels square.
    title : str, optional
        Title above the axes.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        For an unknown suffix, an MP4 without ffmpeg, or a non-positive
        `frames`, `fps`, `size` or `dpi`, or a negative `trail`.

    Examples
    --------
    >>> import tsfmpc, tempfile, pathlib
    >>> from tsfmpc.plotting import animate
    >>> res = tsfmpc.simulate(tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle(),
    ...                       [5.5, 0.0, 1.6], t_final=2.0, dt=0.05)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     animate(res, pathlib.Path(folder) / "run.gif", frames=5, size=2.0).name
    'run.gif'
    """
    path = Path(path)
    writer = _writer(path, fps)
    for name, value in (("frames", frames), ("fps", fps), ("dpi", dpi)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"`{name}` must be a positive integer, got {value!r}")
    if not (math.isfinite(size) and size > 0):
        raise ValueError(f"`size` must be positive and finite, got {size!r}")
    if not (math.isfinite(trail) and trail >= 0):
        raise ValueError(f"`trail` must be >= 0 and finite [s], got {trail!r}")
    check_target(path, kind="animation", overwrite=True, name="path")

    t = result.t
    q = result.q.reshape(len(t), -1, 3)  # (time, robot, pose)
    ref = result.q_ref
    shown = np.unique(np.linspace(0, len(t) - 1, min(frames, len(t))).round())
    shown = shown.astype(int)

    fig, ax = plt.subplots(figsize=(size, size), dpi=dpi)
    fig.subplots_adjust(left=0.14, right=0.96, bottom=0.11, top=0.9)
    lo, hi = _extent(q[..., :2], ref[:, :2])
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.plot(ref[:, 0], ref[:, 1], color="k", lw=0.8, ls="--", label="reference")
    length = 0.05 * float(np.max(hi - lo))
    n = q.shape[1]
    colors: Any = (
        plt.get_cmap("tab10")(np.arange(n) % 10) if n <= 10 else (0.12, 0.47, 0.71)
    )
    alpha = 1.0 if n <= 10 else max(0.25, 10.0 / n)
    trails = LineCollection([], colors=colors, linewidths=1.0, alpha=alpha)
    robots = PolyCollection([], facecolors=colors, edgecolors="none", alpha=alpha)
    target = PolyCollection([], facecolors="none", edgecolors="k", linewidths=1.2)
    for artist in (trails, robots, target):
        ax.add_collection(artist)
    robots.set_label("robot" if n == 1 else f"{n} robots")
    target.set_label("reference pose")
    ax.legend(loc="upper right", fontsize=8)
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
    ax.set_title(title or "")

    def draw(k: int) -> tuple[Any, ...]:
        robots.set_verts(list(_triangles(q[k], length)))
        target.set_verts(list(_triangles(ref[k][None, :], length)))
        first = int(np.searchsorted(t, t[k] - trail))
        step = max(1, (k - first) // _TRAIL_POINTS)
        segment = q[first : k + 1 : step, :, :2]
        trails.set_segments(list(np.swapaxes(segment, 0, 1)) if k > first else [])
        clock.set_text(f"t = {t[k]:.2f} s")
        return trails, robots, target, clock

    try:
        movie = FuncAnimation(fig, draw, frames=shown, blit=False, repeat=False)
        with atomic_path(path) as tmp:
            movie.save(tmp, writer=writer, dpi=dpi)
            if path.suffix.lower() == ".gif":
                mark_gif(tmp)  # so that --overwrite knows the file as tsfmpc's
    finally:
        plt.close(fig)
    return path


def _writer(path: Path, fps: int) -> Any:
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return PillowWriter(fps=fps)
    if suffix == ".mp4":
        if not FFMpegWriter.isAvailable():
            raise ValueError(
                f"`path` {path}: writing MP4 needs ffmpeg on PATH; use a .gif name"
            )
        return FFMpegWriter(fps=fps, metadata={"comment": MARK})
    raise ValueError(f"`path` must end in .gif or .mp4, got {path.name!r}")


def _triangles(poses: FloatArray, length: float) -> FloatArray:
    """Triangles (robot, 3 corners, xy) at `poses` (robot, 3), pointing along theta."""
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    rotation = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    corners = length * _TRIANGLE @ np.swapaxes(rotation, -1, -2)  # (robot, 3, 2)
    out: FloatArray = corners + poses[:, None, :2]
    return out


def _extent(xy: FloatArray, ref: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Square-ish limits around every finite position, with a 5 % margin."""
    points = np.concatenate([xy.reshape(-1, 2), ref])
    points = points[np.isfinite(points).all(axis=1)]
    lo, hi = points.min(axis=0), points.max(axis=0)
    margin = 0.05 * float(np.max(hi - lo)) + 1e-3
    return lo - margin, hi + margin
