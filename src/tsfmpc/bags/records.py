"""Stamped poses, commands and transforms: what a bag's messages become."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._typing import FloatArray

__all__ = ["StampedCommands", "StampedPoses", "StampedTransforms"]

#: the largest stamp a ``builtin_interfaces/Time`` holds (``sec`` is an int32)
MAX_STAMP_NS = (2**31 - 1) * 1_000_000_000


@dataclass(frozen=True)
class StampedPoses:
    """Planar poses with their stamps (a path's poses, or odometry).

    Parameters
    ----------
    stamps : ndarray of int64, shape (n,)
        Stamps in ns, on the bag's clock (see :func:`~tsfmpc.bags.read_bag`).
    poses : ndarray, shape (n, 3)
        ``(x, y, yaw)`` in m, m, rad.
    frame_id : str
        The frame they are given in.
    """

    stamps: Any
    poses: FloatArray
    frame_id: str = "odom"


@dataclass(frozen=True)
class StampedCommands:
    """Velocity commands with the time at which each was sent.

    Parameters
    ----------
    stamps : ndarray of int64, shape (n,)
        Times in ns on the bag's clock: a ``TwistStamped``'s header stamp, or
        a ``Twist``'s receive time mapped onto the header clock.
    commands : ndarray, shape (n, 2)
        ``(v, omega)``: ``linear.x`` in m/s and ``angular.z`` in rad/s.
    """

    stamps: Any
    commands: FloatArray


@dataclass(frozen=True)
class StampedTransforms:
    """One TF edge over time: the pose of `child` in `parent` at each stamp.

    Parameters
    ----------
    parent, child : str
        The frames (``header.frame_id`` and ``child_frame_id``).
    stamps : ndarray of int64, shape (n,)
        Stamps in ns.
    poses : ndarray, shape (n, 3)
        ``(x, y, yaw)`` of `child` in `parent`, m, m, rad.
    static : bool, optional
        A ``/tf_static`` transform (the same at every time).
    """

    parent: str
    child: str
    stamps: Any
    poses: FloatArray
    static: bool = False


def check_stamped(
    stamps: Any, values: Any, width: int, name: str
) -> tuple[Any, FloatArray]:
    """Return `stamps` (int64, ns) and `values` (n, width), finite, or raise."""
    s = np.asarray(stamps)
    if s.ndim != 1 or not np.issubdtype(s.dtype, np.integer):
        raise ValueError(
            f"`{name}.stamps` must be a 1-D array of integer ns, got dtype {s.dtype} "
            f"and shape {s.shape}"
        )
    s = s.astype(np.int64)
    v = np.asarray(values, dtype=np.float64)
    if v.shape != (len(s), width):
        raise ValueError(
            f"`{name}` must have {width} columns and one row per stamp "
            f"({len(s)},), got shape {v.shape}"
        )
    if not np.isfinite(v).all():
        k = int(np.argmax(~np.isfinite(v).all(axis=1)))
        raise ValueError(f"`{name}` must be finite, got {v[k].tolist()} at row {k}")
    if len(s) and (s.min() < 0 or s.max() > MAX_STAMP_NS):
        raise ValueError(
            f"`{name}.stamps` must be in [0, {MAX_STAMP_NS}] ns (a ROS time), got "
            f"[{s.min()}, {s.max()}]"
        )
    return s, v
