"""Read a run from a ROS 2 bag: its plan, the robot's poses, commands and TF.

Each topic is read by a reader chosen by its message type (the table
``READERS``), so a bag recorded by Nav2 on Humble (``/cmd_vel`` a ``Twist``)
or Jazzy (a ``TwistStamped``), with the robot's pose as ``Odometry``,
``PoseWithCovarianceStamped`` (``/amcl_pose``) or ``PoseStamped``, is read
the same way. All the stamps of a run are on one clock (see
:mod:`tsfmpc.bags.clock`); every ``tf2_msgs/TFMessage`` topic is read into a
:class:`~tsfmpc.bags.tf.Transforms` (static when its name ends in
``_static``).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._messages import (
    CLOCK,
    ODOMETRY,
    PATH,
    POSE_STAMPED,
    POSE_WITH_COVARIANCE,
    TF,
    TWIST,
    TWIST_STAMPED,
    frame_name,
    load_rosbags,
    planar,
    stamp_ns,
)
from .clock import ClockMap, check_clock
from .records import StampedCommands, StampedPoses, StampedTransforms
from .tf import Transforms

__all__ = ["READERS", "BagRun", "read_bag"]


@dataclass(frozen=True)
class BagRun:
    """What a bag holds of one run.

    Parameters
    ----------
    path : StampedPoses
        The plan.
    odometry : StampedPoses or None
        The robot's poses (``Odometry``, ``PoseWithCovarianceStamped`` or
        ``PoseStamped``), None when none were read.
    commands : StampedCommands or None
        The velocity commands, None when none were read.
    transforms : Transforms, optional
        The bag's TF tree (``/tf`` and ``/tf_static``).
    clock : {'header', 'receive'}, optional
        The clock every stamp is on.
    """

    path: StampedPoses
    odometry: StampedPoses | None
    commands: StampedCommands | None
    transforms: Transforms = field(default_factory=lambda: Transforms({}))
    clock: str = "header"


@dataclass(frozen=True)
class TypeReader:
    """How one message type is read.

    Parameters
    ----------
    role : {'path', 'poses', 'commands', 'tf', 'clock'}
        What the topic is to a run.
    stamped : bool
        Whether the message carries a header.
    part : callable
        The message's ``Pose`` (poses), ``Twist`` (commands), transforms
        (tf), time (clock), or the message (path).
    """

    role: str
    stamped: bool
    part: Callable[[Any], Any]


#: the reader of each message type, by type name
READERS: dict[str, TypeReader] = {
    PATH: TypeReader("path", True, lambda m: m),
    ODOMETRY: TypeReader("poses", True, lambda m: m.pose.pose),
    POSE_WITH_COVARIANCE: TypeReader("poses", True, lambda m: m.pose.pose),
    POSE_STAMPED: TypeReader("poses", True, lambda m: m.pose),
    TWIST: TypeReader("commands", False, lambda m: m),
    TWIST_STAMPED: TypeReader("commands", True, lambda m: m.twist),
    TF: TypeReader("tf", False, lambda m: m.transforms),
    CLOCK: TypeReader("clock", False, lambda m: m.clock),
}

_KIND = {"path": "path", "poses": "pose", "commands": "command"}
_OPTION = {"path": "path_topic", "poses": "odom_topic", "commands": "cmd_topic"}


def _types(role: str) -> list[str]:
    return [name for name, r in READERS.items() if r.role == role]


def read_bag(
    bag: str | os.PathLike[str],
    *,
    path_topic: str = "/plan",
    odom_topic: str | None = "/odom",
    cmd_topic: str | None = "/cmd_vel",
    path_index: int = -1,
    clock: str = "header",
) -> BagRun:
    """Read a run from a ROS 2 bag (sqlite3 or MCAP).

    Parameters
    ----------
    bag : path
        The bag's folder (or an MCAP file).
    path_topic : str, optional
        A ``nav_msgs/Path`` topic (required).
    odom_topic : str or None, optional
        The robot's poses: ``nav_msgs/Odometry``,
        ``geometry_msgs/PoseWithCovarianceStamped`` (``/amcl_pose``) or
        ``geometry_msgs/PoseStamped``; None to skip. A bag without it gets a
        warning naming it.
    cmd_topic : str or None, optional
        The commands: ``geometry_msgs/Twist`` or ``geometry_msgs/TwistStamped``;
        None to skip. A bag without it gets a warning naming it.
    path_index : int, optional
        Which of the path messages (a planner may publish several): the last
        by default.
    clock : {'header', 'receive'}, optional
        The clock of every stamp (see :mod:`tsfmpc.bags.clock`): header
        stamps, a ``Twist``'s receive time mapped onto them by a topic's two
        clocks (``/clock``, else the poses, else ``/tf``); or the time the
        recorder received each message.

    Returns
    -------
    BagRun
        The path, and the poses, commands and transforms found.

    Raises
    ------
    ValueError
        A missing path topic (the bag's path topics listed), a topic of a type
        that does not fit, an empty path or one of fewer than two poses,
        poses whose stamps do not increase or that change frame, a NaN pose
        or quaternion, a ``Twist`` that cannot be put on the header clock.
    """
    check_clock(clock)
    rosbag2, store = load_rosbags()
    folder = _checked_bag(Path(bag))
    try:
        reader = rosbag2.Reader(folder)
        reader.open()
    except Exception as error:  # rosbags raises its own error types
        raise ValueError(
            f"`bag` {str(folder)!r} is not a readable ROS 2 bag: {error}"
        ) from None
    try:
        topics = _topics(reader.connections, folder)
        chosen = {
            "path": _topic(topics, path_topic, "path", folder, required=True),
            "poses": _topic(topics, odom_topic, "poses", folder),
            "commands": _topic(topics, cmd_topic, "commands", folder),
        }
        role = {topic: r for r, topic in chosen.items() if topic is not None}
        role.update({t: "tf" for t, kind in topics.items() if kind == TF})
        if clock == "header" and "/clock" in topics and topics["/clock"] == CLOCK:
            role["/clock"] = "clock"
        read: dict[str, list[tuple[int, Any]]] = {t: [] for t in role}
        connections = [c for c in reader.connections if c.topic in role]
        where = "its storage file"
        try:  # a damaged bag: rosbags and sqlite raise many kinds of errors
            for conn, timestamp, raw in reader.messages(connections=connections):
                where = f"the {conn.msgtype} on {conn.topic} at {timestamp} ns"
                read[conn.topic].append(
                    (int(timestamp), store.deserialize_cdr(raw, conn.msgtype))
                )
                where = "its storage file"
        except Exception as exc:  # named, never let through raw
            raise ValueError(
                f"`bag` {str(folder)!r} is damaged: {where} cannot be read "
                f"({type(exc).__name__}: {exc})"
            ) from None
    finally:
        reader.close()
    path = _path(read[path_topic], path_topic, path_index, clock)
    odometry = None
    pairs: tuple[str, Any, Any] | None = None
    if chosen["poses"] is not None and read[chosen["poses"]]:
        odometry, pairs = _poses(
            read[chosen["poses"]], chosen["poses"], topics[chosen["poses"]], clock
        )
    edges: list[StampedTransforms] = []
    for topic in (t for t, r in role.items() if r == "tf"):
        more, tf_pairs = _transforms(read[topic], topic, clock)
        edges += more
        if pairs is None and tf_pairs is not None:
            pairs = tf_pairs
    if read.get("/clock"):  # the simulator's clock itself: the best pairs
        pairs = (
            "/clock",
            [r for r, _ in read["/clock"]],
            [stamp_ns(m.clock) for _, m in read["/clock"]],
        )
    commands = None
    if chosen["commands"] is not None and read[chosen["commands"]]:
        topic = chosen["commands"]
        commands = _commands(read[topic], topic, topics[topic], clock, pairs)
    return BagRun(path, odometry, commands, Transforms.from_edges(edges), clock)


def _checked_bag(folder: Path) -> Path:
    if not folder.exists():
        raise FileNotFoundError(f"`bag` {str(folder)!r} does not exist")
    if folder.is_dir() and not (folder / "metadata.yaml").exists():
        storage = sorted(p.name for p in folder.iterdir() if p.suffix == ".mcap")
        storage += sorted(p.name for p in folder.iterdir() if p.suffix == ".db3")
        if not storage:
            raise ValueError(
                f"`bag` {str(folder)!r} is not a ROS 2 bag: it has no metadata.yaml "
                "and no .mcap or .db3 storage file"
            )
        mcap = [name for name in storage if name.endswith(".mcap")]
        hint = (
            f", or give the MCAP file {str(folder / mcap[0])!r} itself" if mcap else ""
        )
        raise ValueError(
            f"`bag` {str(folder)!r} holds {', '.join(storage)} but no metadata.yaml, "
            f"which a ROS 2 bag is read by: `ros2 bag reindex {folder}` writes "
            f"it{hint}"
        )
    return folder


def _topics(connections: Any, folder: Path) -> dict[str, str]:
    topics: dict[str, str] = {}
    for conn in connections:
        if topics.setdefault(conn.topic, conn.msgtype) != conn.msgtype:
            raise ValueError(
                f"topic {conn.topic!r} of bag {str(folder)!r} carries two types, "
                f"{topics[conn.topic]} and {conn.msgtype}"
            )
    return topics


def _topic(
    topics: dict[str, str],
    topic: str | None,
    role: str,
    folder: Path,
    *,
    required: bool = False,
) -> str | None:
    """Return `topic` if the bag has it with a type of `role`; warn or raise."""
    if topic is None:
        return None
    types = _types(role)
    if topic not in topics:
        fitting = [f"{t!r} ({topics[t]})" for t in sorted(topics) if topics[t] in types]
        found = (
            f"its {_KIND[role]} topics: {', '.join(fitting)}"
            if fitting
            else f"it has no topic of type {' or '.join(types)}"
        )
        message = (
            f"bag {str(folder)!r} has no topic {topic!r} ({found}; all its topics: "
            f"{', '.join(sorted(topics)) or 'none'})"
        )
        if required:
            raise ValueError(f"{message}; choose the path topic with `{_OPTION[role]}`")
        warnings.warn(
            f"{message}: no {role} read"
            + (f" (choose one with `{_OPTION[role]}`)" if fitting else ""),
            UserWarning,
            stacklevel=3,
        )
        return None
    if topics[topic] not in types:
        raise ValueError(
            f"topic {topic!r} of bag {str(folder)!r} carries {topics[topic]}, "
            f"expected {' or '.join(types)}"
        )
    return topic


def _path(
    messages: list[tuple[int, Any]], topic: str, path_index: int, clock: str
) -> StampedPoses:
    if not messages:
        raise ValueError(f"topic {topic!r} of the bag has no message")
    try:
        receive, chosen = messages[path_index]
    except IndexError:
        raise ValueError(
            f"`path_index` must be in [-{len(messages)}, {len(messages) - 1}] for "
            f"the {len(messages)} path messages, got {path_index}"
        ) from None
    if len(chosen.poses) < 2:
        raise ValueError(
            f"the path on {topic!r} must have at least 2 poses, got {len(chosen.poses)}"
        )
    stamps = np.array([stamp_ns(p.header.stamp) for p in chosen.poses], np.int64)
    if clock == "receive":  # the path's own timing, from when it was received
        stamps = receive + (stamps - stamp_ns(chosen.header.stamp))
    poses = np.array(
        [
            planar(p.pose.position, p.pose.orientation, f"pose {k} of the path")
            for k, p in enumerate(chosen.poses)
        ]
    )
    return StampedPoses(stamps, poses, frame_name(chosen.header.frame_id))


def _poses(
    messages: list[tuple[int, Any]], topic: str, msgtype: str, clock: str
) -> tuple[StampedPoses, tuple[str, Any, Any]]:
    part = READERS[msgtype].part
    receive = np.array([r for r, _ in messages], dtype=np.int64)
    header = np.array([stamp_ns(m.header.stamp) for _, m in messages], np.int64)
    poses = np.array(
        [
            planar(part(m).position, part(m).orientation, f"message {k} on {topic!r}")
            for k, (_, m) in enumerate(messages)
        ]
    )
    frames = {frame_name(m.header.frame_id) for _, m in messages}
    if len(frames) > 1:
        raise ValueError(
            f"the poses on {topic!r} must all be in one frame, got "
            f"{', '.join(map(repr, sorted(frames)))}"
        )
    stamps = header if clock == "header" else receive
    steps = np.diff(stamps)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        raise ValueError(
            f"the {clock} stamps of the poses on {topic!r} must increase, got "
            f"{stamps[k]} ns then {stamps[k + 1]} ns (message {k + 1})"
        )
    return StampedPoses(stamps, poses, frames.pop()), (topic, receive, header)


def _transforms(
    messages: list[tuple[int, Any]], topic: str, clock: str
) -> tuple[list[StampedTransforms], tuple[str, Any, Any] | None]:
    static = topic.endswith("_static")
    rows: dict[tuple[str, str], list[tuple[int, float, float, float]]] = {}
    receive, header = [], []
    for k, (r, msg) in enumerate(messages):
        for transform in msg.transforms:
            s = stamp_ns(transform.header.stamp)
            key = (
                frame_name(transform.header.frame_id),
                frame_name(transform.child_frame_id),
            )
            pose = planar(
                transform.transform.translation,
                transform.transform.rotation,
                f"the transform {key[0]} -> {key[1]} in message {k} on {topic!r}",
            )
            rows.setdefault(key, []).append((s if clock == "header" else r, *pose))
            receive.append(r)
            header.append(s)
    edges = [
        StampedTransforms(
            parent,
            child,
            np.array([row[0] for row in part], dtype=np.int64),
            np.array([row[1:] for row in part]),
            static,
        )
        for (parent, child), part in rows.items()
    ]
    pairs = None if static or not receive else (topic, receive, header)
    return edges, pairs


def _commands(
    messages: list[tuple[int, Any]],
    topic: str,
    msgtype: str,
    clock: str,
    pairs: tuple[str, Any, Any] | None,
) -> StampedCommands:
    reader = READERS[msgtype]
    twists = [reader.part(m) for _, m in messages]
    commands = np.array([(t.linear.x, t.angular.z) for t in twists], dtype=np.float64)
    if not np.isfinite(commands).all():
        k = int(np.argmax(~np.isfinite(commands).all(axis=1)))
        raise ValueError(
            f"the commands on {topic!r} must be finite, got (v, omega) = "
            f"{tuple(commands[k].tolist())} in message {k}"
        )
    receive = np.array([r for r, _ in messages], dtype=np.int64)
    if clock == "receive":
        stamps = receive
    elif reader.stamped:
        stamps = np.array([stamp_ns(m.header.stamp) for _, m in messages], np.int64)
    elif pairs is None:
        raise ValueError(
            f"the commands on {topic!r} are {msgtype}, which has no header: they are "
            "on the bag's receive clock, and no topic read carries both the receive "
            "clock and the header clock to map them (read the robot's poses with "
            "`odom_topic`, or choose `clock` 'receive' to time every topic by the "
            "time the recorder received it)"
        )
    else:
        stamps = ClockMap.estimate(*pairs)(receive)
    order = np.argsort(stamps, kind="stable")
    return StampedCommands(stamps[order], commands[order])
