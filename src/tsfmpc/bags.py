"""ROS 2 bags: paths and odometry in, commands and odometry out (``rosbags``).

A ROS 2 robot speaks ``nav_msgs/Path`` (the plan), ``nav_msgs/Odometry`` (where
it is) and ``geometry_msgs/Twist`` on ``/cmd_vel`` (what to do). This module
reads and writes them in bags (ROS 2 sqlite3 or MCAP) through the pure-Python
``rosbags`` package (the optional extra ``tsfmpc[ros]``), so that a recorded
run can be evaluated with the metrics and plots of a simulation, and a
controller can be run offline on a bag's path into a bag that ``ros2 bag
play`` publishes.

Frames follow REP 103: ``x`` forward, ``z`` up, the heading is the yaw of the
orientation quaternion, a command is ``Twist.linear.x`` (m/s) and
``Twist.angular.z`` (rad/s). Stamps are kept as integer nanoseconds; times
handed to a reference are seconds since the time origin (the path's first
stamp, or the first odometry stamp for a path without usable stamps).
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._optional import import_optional
from ._outputs import BAG_MARK, check_target, replacing_folder
from ._typing import FloatArray
from ._validation import check_positive, check_positive_int
from .paths import feasible_path
from .protocols import Controller, Reference
from .references import from_timed_points
from .simulation import ActuatorLimits, SimulationResult, simulate
from .simulation.result import describe

__all__ = [
    "BagRun",
    "StampedCommands",
    "StampedPoses",
    "evaluate_bag",
    "path_reference",
    "read_bag",
    "recorded_result",
    "track_bag",
    "write_bag",
]

PATH, ODOMETRY, TWIST = (
    "nav_msgs/msg/Path",
    "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/Twist",
)
_NS = 1_000_000_000


@dataclass(frozen=True)
class StampedPoses:
    """Planar poses with their stamps (a path's poses, or odometry).

    Parameters
    ----------
    stamps : ndarray of int64, shape (n,)
        Header stamps in ns.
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
    """Velocity commands with the bag time at which each was sent.

    Parameters
    ----------
    stamps : ndarray of int64, shape (n,)
        Bag times in ns (``Twist`` carries no header).
    commands : ndarray, shape (n, 2)
        ``(v, omega)``: ``linear.x`` in m/s and ``angular.z`` in rad/s.
    """

    stamps: Any
    commands: FloatArray


@dataclass(frozen=True)
class BagRun:
    """What a bag holds of one run: its path, and odometry and commands if any."""

    path: StampedPoses
    odometry: StampedPoses | None
    commands: StampedCommands | None


def _rosbags() -> Any:
    rosbag2 = import_optional(
        "rosbags.rosbag2", "ros", "reading and writing ROS 2 bags"
    )
    typesys = import_optional(
        "rosbags.typesys", "ros", "reading and writing ROS 2 bags"
    )
    return rosbag2, typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)


def _yaw(q: Any) -> float:
    """Return the yaw of a quaternion (REP 103: about z)."""
    return math.atan2(
        2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z)
    )


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def read_bag(
    bag: str | os.PathLike[str],
    *,
    path_topic: str = "/plan",
    odom_topic: str | None = "/odom",
    cmd_topic: str | None = "/cmd_vel",
    path_index: int = -1,
) -> BagRun:
    """Read a run from a ROS 2 bag (sqlite3 or MCAP).

    Parameters
    ----------
    bag : path
        The bag's folder (or its single storage file).
    path_topic : str, optional
        A ``nav_msgs/Path`` topic (required).
    odom_topic, cmd_topic : str or None, optional
        ``nav_msgs/Odometry`` and ``geometry_msgs/Twist`` topics; read when
        the bag has them, None to skip.
    path_index : int, optional
        Which of the path messages (a planner may publish several): the last
        by default.

    Returns
    -------
    BagRun
        The path, and the odometry and commands found.

    Raises
    ------
    ValueError
        A missing path topic, a topic of another type, an empty path or one
        of fewer than two poses, odometry whose stamps do not increase.
    """
    rosbag2, store = _rosbags()
    folder = Path(bag)
    if not folder.exists():
        raise FileNotFoundError(f"`bag` {str(folder)!r} does not exist")
    try:
        reader = rosbag2.Reader(folder)
        reader.open()
    except Exception as error:  # rosbags raises its own error types
        raise ValueError(
            f"`bag` {str(folder)!r} is not a readable ROS 2 bag: {error}"
        ) from None
    try:
        topics = {c.topic: c for c in reader.connections}

        def connection(topic: str | None, msgtype: str, required: bool) -> Any:
            if topic is None:
                return None
            if topic not in topics:
                if required:
                    raise ValueError(
                        f"bag {str(folder)!r} has no topic {topic!r} (it has "
                        f"{sorted(topics)}); choose the path topic with path_topic="
                    )
                return None
            conn = topics[topic]
            if conn.msgtype != msgtype:
                raise ValueError(
                    f"topic {topic!r} of bag {str(folder)!r} carries {conn.msgtype}, "
                    f"expected {msgtype}"
                )
            return conn

        conns = {
            "path": connection(path_topic, PATH, True),
            "odom": connection(odom_topic, ODOMETRY, False),
            "cmd": connection(cmd_topic, TWIST, False),
        }
        by_id = {id(c): name for name, c in conns.items() if c is not None}
        paths: list[Any] = []
        odom: list[tuple[int, float, float, float]] = []
        cmd: list[tuple[int, float, float]] = []
        odom_frame = "odom"
        for conn, timestamp, raw in reader.messages(
            connections=[c for c in conns.values() if c is not None]
        ):
            name = by_id[id(conn)]
            msg = store.deserialize_cdr(raw, conn.msgtype)
            if name == "path":
                paths.append(msg)
            elif name == "odom":
                p = msg.pose.pose
                odom.append(
                    (
                        _ns(msg.header.stamp),
                        p.position.x,
                        p.position.y,
                        _yaw(p.orientation),
                    )
                )
                odom_frame = msg.header.frame_id or odom_frame
            else:
                cmd.append((int(timestamp), msg.linear.x, msg.angular.z))
    finally:
        reader.close()
    if not paths:
        raise ValueError(f"topic {path_topic!r} of bag {str(folder)!r} has no message")
    try:
        chosen = paths[path_index]
    except IndexError:
        raise ValueError(
            f"`path_index` must be in [-{len(paths)}, {len(paths) - 1}] for the "
            f"{len(paths)} path messages, got {path_index}"
        ) from None
    if len(chosen.poses) < 2:
        raise ValueError(
            f"the path on {path_topic!r} must have at least 2 poses, got "
            f"{len(chosen.poses)}"
        )
    path = StampedPoses(
        np.array([_ns(p.header.stamp) for p in chosen.poses], dtype=np.int64),
        np.array(
            [
                (p.pose.position.x, p.pose.position.y, _yaw(p.pose.orientation))
                for p in chosen.poses
            ]
        ),
        chosen.header.frame_id,
    )
    odometry = None
    if odom:
        table = np.array(odom, dtype=object)
        stamps = np.array(table[:, 0], dtype=np.int64)
        if np.any(np.diff(stamps) <= 0):
            k = int(np.argmax(np.diff(stamps) <= 0))
            raise ValueError(
                f"the odometry stamps on {odom_topic!r} must increase, got "
                f"{stamps[k]} ns then {stamps[k + 1]} ns (message {k + 1})"
            )
        odometry = StampedPoses(
            stamps, np.array(table[:, 1:], dtype=np.float64), odom_frame
        )
    commands = None
    if cmd:
        table = np.array(cmd, dtype=object)
        commands = StampedCommands(
            np.array(table[:, 0], dtype=np.int64),
            np.array(table[:, 1:], dtype=np.float64),
        )
    return BagRun(path, odometry, commands)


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
        times = (stamps - stamps[0]) / _NS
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
) -> SimulationResult:
    """Return a recorded run as a record for the metrics and plots of a simulation.

    ``t`` are the odometry stamps (s since `t0`) within the reference's time
    domain, ``q`` and ``q_measured`` the odometry poses, ``u[k]`` the last
    command sent at or before ``t[k]`` (zero before the first; zeros when the
    bag has none), the reference and the error at those times.

    Parameters
    ----------
    reference : Reference
        The path's reference.
    t0 : int
        Its time origin, ns.
    odometry : StampedPoses
        The recorded poses.
    commands : StampedCommands, optional
        The recorded commands.

    Raises
    ------
    ValueError
        If fewer than two odometry poses fall within the reference's time.
    """
    t = (np.asarray(odometry.stamps, dtype=np.int64) - t0) / _NS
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
        sent = (np.asarray(commands.stamps, dtype=np.int64) - t0) / _NS
        index = np.searchsorted(sent, t, side="right") - 1
        u = np.where(index[:, None] >= 0, commands.commands[np.maximum(index, 0)], 0.0)
    return SimulationResult.from_poses(
        t,
        q,
        u[:-1],
        reference,
        message="a recorded run",
        metadata={"source": "bag", "t0_ns": int(t0), "reference": describe(reference)},
    )


def evaluate_bag(
    bag: str | os.PathLike[str],
    *,
    path_topic: str = "/plan",
    odom_topic: str = "/odom",
    cmd_topic: str | None = "/cmd_vel",
    path_index: int = -1,
    limits: ActuatorLimits | None = None,
    accel_max: float | None = None,
) -> SimulationResult:
    """Return how a recorded run tracked its path, as a record.

    See :func:`recorded_result` for the record.

    A path without usable stamps is timed by :func:`~tsfmpc.feasible_path`
    within `limits` from the first odometry stamp.

    Raises
    ------
    ValueError
        If the bag has no odometry on `odom_topic`, or as :func:`read_bag`
        and :func:`path_reference`.
    """
    run = read_bag(
        bag,
        path_topic=path_topic,
        odom_topic=odom_topic,
        cmd_topic=cmd_topic,
        path_index=path_index,
    )
    if run.odometry is None:
        raise ValueError(
            f"bag {str(bag)!r} has no odometry on {odom_topic!r} to evaluate"
        )
    reference, t0 = path_reference(run.path, limits=limits, accel_max=accel_max)
    origin = int(run.odometry.stamps[0]) if t0 is None else t0
    return recorded_result(reference, origin, run.odometry, run.commands)


def track_bag(
    bag: str | os.PathLike[str],
    out: str | os.PathLike[str],
    controller: Controller,
    *,
    rate: float = 50.0,
    steps_per_sample: int = 10,
    limits: ActuatorLimits | None = None,
    accel_max: float | None = None,
    path_topic: str = "/plan",
    odom_topic: str = "/odom",
    cmd_topic: str = "/cmd_vel",
    path_index: int = -1,
    storage: str = "sqlite3",
    overwrite: bool = False,
) -> SimulationResult:
    """Run `controller` offline on a bag's path and write what it commanded.

    The robot starts at the bag's first odometry pose (or the path's start);
    :func:`~tsfmpc.simulate` runs the loop at `rate` Hz under `limits`; the
    output bag holds the path as read, ``geometry_msgs/Twist`` on `cmd_topic`
    at every control sample, and the simulated ``nav_msgs/Odometry`` on
    `odom_topic`, stamped from the time origin, for ``ros2 bag play``.

    Parameters
    ----------
    bag, out : path
        The input bag and the output bag's folder (must not exist unless
        `overwrite`).
    controller : Controller
        Any controller (built with ``period=1/rate`` for the mid-sample law).
    rate : float, optional
        Control rate in Hz.
    steps_per_sample : int, optional
        RK4 steps of the plant per control sample.
    limits : ActuatorLimits, optional
        Applied to every command; also times a path without stamps.
    accel_max : float, optional
        For timing a path without stamps (see :func:`path_reference`).
    path_topic, odom_topic, cmd_topic : str, optional
        Topic names, in and out.
    path_index : int, optional
        Which path message of the input.
    storage : {'sqlite3', 'mcap'}, optional
        The output bag's storage.
    overwrite : bool, optional
        Replace an existing output bag that tsfmpc wrote (never the input,
        nor anything else: see :func:`write_bag`).

    Returns
    -------
    SimulationResult
        The simulated run (its ``t`` from the time origin).
    """
    hz = check_positive(rate, "rate")
    steps = check_positive_int(steps_per_sample, "steps_per_sample")
    check_target(out, kind="bag", overwrite=overwrite, inputs=[bag])  # before the run
    run = read_bag(
        bag,
        path_topic=path_topic,
        odom_topic=odom_topic,
        cmd_topic=None,
        path_index=path_index,
    )
    reference, t0 = path_reference(run.path, limits=limits, accel_max=accel_max)
    if t0 is None:
        t0 = int(run.odometry.stamps[0]) if run.odometry is not None else 0
    period = 1.0 / hz
    t_max = float(reference.t_max)  # type: ignore[attr-defined]  # both kinds have one
    n = math.floor(t_max / period + 1e-9)
    if n < 1:
        raise ValueError(f"the path lasts {t_max} s: shorter than one control period")
    frame = "odom"
    q0 = reference(0.0).q
    if run.odometry is not None:
        frame, q0 = run.odometry.frame_id, run.odometry.poses[0]
    result = simulate(
        controller,
        reference,
        q0,
        t_final=n * period,
        dt=period / steps,
        control_period=period,
        limits=limits,
        record_every=steps,
    )
    stamps = t0 + np.round(result.t * _NS).astype(np.int64)
    write_bag(
        out,
        path=run.path,
        odometry=StampedPoses(stamps, result.q, frame),
        twists=result.u,
        commands=StampedCommands(stamps[:-1], result.u),
        path_topic=path_topic,
        odom_topic=odom_topic,
        cmd_topic=cmd_topic,
        storage=storage,
        overwrite=overwrite,
    )
    return result


def write_bag(
    out: str | os.PathLike[str],
    *,
    path: StampedPoses | None = None,
    odometry: StampedPoses | None = None,
    commands: StampedCommands | None = None,
    twists: FloatArray | None = None,
    path_topic: str = "/plan",
    odom_topic: str = "/odom",
    cmd_topic: str = "/cmd_vel",
    child_frame_id: str = "base_link",
    storage: str = "sqlite3",
    overwrite: bool = False,
) -> Path:
    """Write a path, odometry and commands into a new ROS 2 bag, all or nothing.

    The bag is written into a hidden folder beside `out` and renamed into
    place when complete, so that `out` is never a half-written bag.

    Parameters
    ----------
    out : path
        The bag's folder.
    path : StampedPoses, optional
        One ``nav_msgs/Path`` (logged at its first stamp).
    odometry : StampedPoses, optional
        ``nav_msgs/Odometry``, one per pose (logged at its stamp).
    commands : StampedCommands, optional
        ``geometry_msgs/Twist``, one per command (logged at its stamp).
    twists : ndarray, shape (n - 1, 2) or (n, 2), optional
        The velocity each odometry message reports (``twist.twist``); the last
        row is repeated when one short. Default zero.
    path_topic, odom_topic, cmd_topic : str, optional
        Topic names.
    child_frame_id : str, optional
        The odometry's body frame.
    storage : {'sqlite3', 'mcap'}, optional
        The storage plugin.
    overwrite : bool, optional
        Replace an existing `out` if it is a bag that tsfmpc wrote (known by
        the ``custom_data`` it writes into ``metadata.yaml``); a user's file
        or folder, a link or a special file is never replaced.

    Returns
    -------
    Path
        `out`.
    """
    rosbag2, store = _rosbags()
    plugins = {
        "sqlite3": rosbag2.StoragePlugin.SQLITE3,
        "mcap": rosbag2.StoragePlugin.MCAP,
    }
    if storage not in plugins:
        raise ValueError(f"`storage` must be 'sqlite3' or 'mcap', got {storage!r}")
    target = Path(out)
    if not target.parent.is_dir():
        raise FileNotFoundError(
            f"the folder of `out` {str(target.parent)!r} does not exist"
        )
    t = store.types
    messages: list[tuple[int, str, Any]] = []
    if path is not None:
        poses = [
            t["geometry_msgs/msg/PoseStamped"](
                header=_header(t, int(s), path.frame_id), pose=_pose(t, p)
            )
            for s, p in zip(path.stamps, path.poses, strict=True)
        ]
        msg = t[PATH](
            header=_header(t, int(path.stamps[0]), path.frame_id), poses=poses
        )
        messages.append((int(path.stamps[0]), path_topic, msg))
    if odometry is not None:
        n = len(odometry.stamps)
        vel = (
            np.zeros((n, 2)) if twists is None else np.asarray(twists, dtype=np.float64)
        )
        if len(vel) == n - 1:
            vel = np.concatenate((vel, vel[-1:]), axis=0)
        covariance = np.zeros(36)
        for s, p, (v, w) in zip(odometry.stamps, odometry.poses, vel, strict=True):
            msg = t[ODOMETRY](
                header=_header(t, int(s), odometry.frame_id),
                child_frame_id=child_frame_id,
                pose=t["geometry_msgs/msg/PoseWithCovariance"](
                    pose=_pose(t, p), covariance=covariance
                ),
                twist=t["geometry_msgs/msg/TwistWithCovariance"](
                    twist=_twist(t, v, w), covariance=covariance
                ),
            )
            messages.append((int(s), odom_topic, msg))
    if commands is not None:
        for s, (v, w) in zip(commands.stamps, commands.commands, strict=True):
            messages.append((int(s), cmd_topic, _twist(t, v, w)))
    messages.sort(key=lambda m: m[0])
    types = {path_topic: PATH, odom_topic: ODOMETRY, cmd_topic: TWIST}
    # written under the final name (the storage file is named after its bag
    # folder) in a hidden folder, then swapped into place (tsfmpc._outputs)
    with (
        replacing_folder(target, kind="bag", overwrite=overwrite) as staging,
        rosbag2.Writer(staging, version=9, storage_plugin=plugins[storage]) as writer,
    ):
        writer.set_custom_data(*BAG_MARK)  # how --overwrite knows the bag as ours
        conns: dict[str, Any] = {}
        for stamp, topic, msg in messages:
            if topic not in conns:
                conns[topic] = writer.add_connection(
                    topic, types[topic], typestore=store
                )
            writer.write(conns[topic], stamp, store.serialize_cdr(msg, types[topic]))
    return target


def _header(t: Any, stamp: int, frame_id: str) -> Any:
    sec, nanosec = divmod(stamp, _NS)
    return t["std_msgs/msg/Header"](
        stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
        frame_id=frame_id,
    )


def _pose(t: Any, pose: Any) -> Any:
    x, y, yaw = (float(c) for c in pose)
    return t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=t["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw)
        ),
    )


def _twist(t: Any, v: float, w: float) -> Any:
    vector = t["geometry_msgs/msg/Vector3"]
    return t[TWIST](
        linear=vector(x=float(v), y=0.0, z=0.0),
        angular=vector(x=0.0, y=0.0, z=float(w)),
    )
