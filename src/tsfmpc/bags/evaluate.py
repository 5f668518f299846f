"""How a recorded run tracked its path: one clock, one frame, the path's.

The plan is evaluated in its own frame (``header.frame_id`` of the
``nav_msgs/Path``, ``map`` for Nav2's planner) against the robot's poses
expressed in that frame through the bag's TF (``map -> odom`` from the
localizer); a comparison the bag's TF cannot connect is refused with both
frames named, never differenced across frames.
"""

from __future__ import annotations

import math
import os
import warnings

import numpy as np

from .._typing import FloatArray
from ..paths import feasible_path
from ..protocols import Reference
from ..references import from_timed_points
from ..simulation import ActuatorLimits, SimulationResult
from ..simulation.result import describe
from ._messages import NS
from .read import read_bag
from .records import StampedCommands, StampedPoses

__all__ = ["evaluate_bag", "path_reference", "recorded_result"]


def path_reference(
    path: StampedPoses,
    *,
    limits: ActuatorLimits | None = None,
    accel_max: float | None = None,
) -> tuple[Reference, int | None]:
    """Return the reference of a path, and its time origin in ns.

    A path whose stamps increase strictly is a trajectory: the cubic spline
    in time through its poses (:func:`~tsfmpc.from_timed_points`), time 0 at
    its first stamp. A path whose stamps are all equal (a planner's, often
    all zero) has no timing: the speed profile of
    :func:`~tsfmpc.feasible_path` within `limits` times it, and its time
    origin is left to the caller (None).

    Parameters
    ----------
    path : StampedPoses
        The path.
    limits : ActuatorLimits, optional
        Times a path without stamps.
    accel_max : float, optional
        Acceleration bound for that timing, m/s^2.

    Returns
    -------
    reference : Reference
        The path's reference.
    t0 : int or None
        Its time origin, ns (None for a path without stamps).

    Raises
    ------
    ValueError
        Stamps that neither increase nor are all equal; no `limits` for a
        path without stamps; fewer than 3 timed poses.
    """
    stamps = np.asarray(path.stamps, dtype=np.int64)
    steps = np.diff(stamps)
    if np.all(steps > 0):
        if len(stamps) < 3:
            raise ValueError(
                f"a path with time stamps must have at least 3 poses (a spline in "
                f"time through them), got {len(stamps)}"
            )
        times = (stamps - stamps[0]) / NS
        ref = from_timed_points(times, path.poses[:, :2], name="bag_path")
        _warn_if_driven_backwards(ref(times).q[:, 2], path.poses[:, 2])
        return ref, int(stamps[0])
    if np.all(steps == 0):
        if limits is None:
            raise ValueError(
                "the path's poses carry no usable stamps (all equal): pass `limits` "
                "(and `accel_max`) to time it with a feasible speed profile"
            )
        return feasible_path(path.poses[:, :2], limits, accel_max=accel_max), None
    k = int(np.argmax(steps <= 0))
    raise ValueError(
        f"the path's stamps must increase strictly (a trajectory) or be all equal "
        f"(a path to be timed), got {stamps[k]} ns then {stamps[k + 1]} ns at "
        f"pose {k + 1}"
    )


def _warn_if_driven_backwards(tangent: FloatArray, yaw: FloatArray) -> None:
    """Warn when most poses face against their direction of travel."""
    against = np.abs(np.angle(np.exp(1j * (yaw - tangent)))) > 0.5 * np.pi
    if np.count_nonzero(yaw) and np.mean(against) > 0.5:
        warnings.warn(
            f"{np.mean(against):.0%} of the path's poses face against their "
            "direction of travel (a path driven backwards?): the reference drives "
            "it forwards, its heading the path's tangent",
            UserWarning,
            stacklevel=3,
        )


def recorded_result(
    reference: Reference,
    t0: int,
    odometry: StampedPoses,
    commands: StampedCommands | None = None,
    *,
    clock: str = "header",
) -> SimulationResult:
    """Return a recorded run as a record for the metrics and plots of a simulation.

    ``t`` are the odometry stamps (s since `t0`) within the reference's time
    domain, ``q`` and ``q_measured`` the odometry poses, ``u[k]`` the last
    command sent at or before ``t[k]`` (zero before the first), the
    reference and the error at those times. Without commands ``u`` is zero
    and ``metadata["commands"]`` is False: nothing was recorded, so its
    control energy means nothing (``tsfmpc evaluate`` reports none and draws
    no input figure).

    Parameters
    ----------
    reference : Reference
        The path's reference.
    t0 : int
        Its time origin, ns.
    odometry : StampedPoses
        The recorded poses, in the path's frame.
    commands : StampedCommands, optional
        The recorded commands, on the clock of the poses.
    clock : {'header', 'receive'}, optional
        The clock of the stamps (recorded in ``metadata["clock"]``, beside
        the frame in ``metadata["frame_id"]``).

    Returns
    -------
    SimulationResult
        The record.

    Raises
    ------
    ValueError
        If fewer than two odometry poses fall within the reference's time.
    """
    t = (np.asarray(odometry.stamps, dtype=np.int64) - t0) / NS
    t_max = getattr(reference, "t_max", None)
    inside = (t >= 0.0) & (t <= (math.inf if t_max is None else t_max))
    if np.count_nonzero(inside) < 2:
        raise ValueError(
            "the odometry must hold at least two poses within the path's time "
            f"[0, {t_max}] s from its origin, got {np.count_nonzero(inside)}"
        )
    t, q = t[inside], odometry.poses[inside]
    u = np.zeros((len(t), 2))
    if commands is not None:
        sent = (np.asarray(commands.stamps, dtype=np.int64) - t0) / NS
        index = np.searchsorted(sent, t, side="right") - 1
        u = np.where(index[:, None] >= 0, commands.commands[np.maximum(index, 0)], 0.0)
        if index[-2] < 0 or sent[-1] < t[0]:
            warnings.warn(
                f"none of the {len(sent)} commands was sent within the run's time "
                f"[{t[0]:.3f}, {t[-1]:.3f}] s (they span [{sent[0]:.3f}, "
                f"{sent[-1]:.3f}] s): are they on another clock?",
                UserWarning,
                stacklevel=2,
            )
    return SimulationResult.from_poses(
        t,
        q,
        u[:-1],
        reference,
        message="a recorded run",
        metadata={
            "source": "bag",
            "t0_ns": int(t0),
            "frame_id": odometry.frame_id,
            "clock": clock,
            "commands": commands is not None,
            "reference": describe(reference),
        },
    )


def evaluate_bag(
    bag: str | os.PathLike[str],
    *,
    path_topic: str = "/plan",
    odom_topic: str = "/odom",
    cmd_topic: str | None = "/cmd_vel",
    path_index: int = -1,
    clock: str = "header",
    limits: ActuatorLimits | None = None,
    accel_max: float | None = None,
) -> SimulationResult:
    """Return how a recorded run tracked its path, as a record.

    The robot's poses are expressed in the path's frame through the bag's
    TF (see :meth:`~tsfmpc.bags.tf.Transforms.express`); see
    :func:`recorded_result` for the record. A path without usable stamps is
    timed by :func:`~tsfmpc.feasible_path` within `limits` from the first
    pose's stamp.

    Parameters
    ----------
    bag : path
        The bag (see :func:`read_bag`).
    path_topic, odom_topic, cmd_topic : str, optional
        The path, the robot's poses and the commands (`cmd_topic` None: none).
    path_index : int, optional
        Which path message.
    clock : {'header', 'receive'}, optional
        The clock of every stamp (see :func:`read_bag`).
    limits : ActuatorLimits, optional
        Times a path without stamps.
    accel_max : float, optional
        For that timing, m/s^2.

    Returns
    -------
    SimulationResult
        The record, in the path's frame.

    Raises
    ------
    ValueError
        If the bag has no poses on `odom_topic`, the path and the poses are in
        frames the bag's TF does not connect (both named), or as
        :func:`read_bag` and :func:`path_reference`.
    """
    run = read_bag(
        bag,
        path_topic=path_topic,
        odom_topic=odom_topic,
        cmd_topic=cmd_topic,
        path_index=path_index,
        clock=clock,
    )
    if run.odometry is None:
        raise ValueError(
            f"bag {str(bag)!r} has no poses on {odom_topic!r} to evaluate; choose "
            "them with `odom_topic`"
        )
    reference, t0 = path_reference(run.path, limits=limits, accel_max=accel_max)
    poses = run.transforms.express(
        run.odometry, run.path.frame_id, what=f"the poses on {odom_topic!r}"
    )
    origin = int(poses.stamps[0]) if t0 is None else t0
    return recorded_result(reference, origin, poses, run.commands, clock=run.clock)
