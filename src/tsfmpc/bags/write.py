"""Write a run into a ROS 2 bag as a robot writes it: plan, odometry, TF, commands."""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._outputs import BAG_MARK, replacing_folder
from .._typing import FloatArray
from ._messages import ODOMETRY, PATH, TF, TWIST, TWIST_STAMPED, load_rosbags
from .records import StampedCommands, StampedPoses, StampedTransforms, check_stamped

__all__ = ["write_bag"]

_COMMAND_TYPES = {"Twist": TWIST, "TwistStamped": TWIST_STAMPED}


def write_bag(
    out: str | os.PathLike[str],
    *,
    path: StampedPoses | None = None,
    odometry: StampedPoses | None = None,
    commands: StampedCommands | None = None,
    twists: FloatArray | None = None,
    transforms: Sequence[StampedTransforms] = (),
    path_topic: str = "/plan",
    odom_topic: str = "/odom",
    cmd_topic: str = "/cmd_vel",
    tf_topic: str | None = "/tf",
    cmd_type: str = "Twist",
    child_frame_id: str = "base_link",
    storage: str = "sqlite3",
    overwrite: bool = False,
) -> Path:
    """Write a path, odometry, TF and commands into a new ROS 2 bag, all or nothing.

    Every message is logged at its stamp (the receive clock equals the
    header clock). With `odometry` and a `tf_topic`, the odometry's
    transform ``frame_id -> child_frame_id`` is published on `tf_topic` at
    every pose, as a robot's driver does; `transforms` adds more (a
    localizer's ``map -> odom``). The bag is written into a hidden folder
    beside `out` and moved into place when complete, so that `out` is never
    a half-written bag.

    Parameters
    ----------
    out : path
        The bag's folder.
    path : StampedPoses, optional
        One ``nav_msgs/Path`` (logged at its first stamp).
    odometry : StampedPoses, optional
        ``nav_msgs/Odometry``, one per pose (logged at its stamp).
    commands : StampedCommands, optional
        One command per row (logged at its stamp), as `cmd_type`.
    twists : ndarray, shape (n - 1, 2) or (n, 2), optional
        The velocity each odometry message reports (``twist.twist``); the last
        row is repeated when one short. Default zero.
    transforms : sequence of StampedTransforms, optional
        More TF edges: a static one on ``/tf_static`` once, a dynamic one on
        `tf_topic` at each stamp (the transforms of one stamp in one message).
    path_topic, odom_topic, cmd_topic : str, optional
        Topic names.
    tf_topic : str or None, optional
        The TF topic; None writes no TF (and takes no dynamic `transforms`).
    cmd_type : {'Twist', 'TwistStamped'}, optional
        ``geometry_msgs/Twist`` (Nav2 Humble's ``/cmd_vel``) or
        ``geometry_msgs/TwistStamped`` (Jazzy's, stamped, in
        `child_frame_id`).
    child_frame_id : str, optional
        The robot's body frame.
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

    Raises
    ------
    ValueError
        A non-finite pose, command or transform, stamps that are not integer
        ns of a ROS time, or an option out of its choices.
    """
    rosbag2, store = load_rosbags()
    plugins = {
        "sqlite3": rosbag2.StoragePlugin.SQLITE3,
        "mcap": rosbag2.StoragePlugin.MCAP,
    }
    if storage not in plugins:
        raise ValueError(f"`storage` must be 'sqlite3' or 'mcap', got {storage!r}")
    if cmd_type not in _COMMAND_TYPES:
        raise ValueError(
            f"`cmd_type` must be 'Twist' or 'TwistStamped', got {cmd_type!r}"
        )
    if tf_topic is None and any(not e.static for e in transforms):
        raise ValueError("`transforms` must be static when `tf_topic` is None")
    messages = _messages(
        store.types,
        path,
        odometry,
        commands,
        twists,
        transforms,
        (path_topic, odom_topic, cmd_topic, tf_topic),
        _COMMAND_TYPES[cmd_type],
        child_frame_id,
    )
    types: dict[str, str] = {}
    for _, topic, msgtype, _ in messages:
        if types.setdefault(topic, msgtype) != msgtype:
            raise ValueError(
                f"topic {topic!r} must carry one type, got {types[topic]} and "
                f"{msgtype}: give each its own topic"
            )
    # every message is built and checked before anything is written; the one
    # call below decides whether `out` may be replaced and swaps it in
    with (
        _staged_bag(Path(out), overwrite) as staging,
        rosbag2.Writer(staging, version=9, storage_plugin=plugins[storage]) as writer,
    ):
        conns: dict[str, Any] = {}
        for stamp, topic, msgtype, msg in messages:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(conns[topic], stamp, store.serialize_cdr(msg, msgtype))
        writer.set_custom_data(*BAG_MARK)  # how --overwrite knows the bag as ours
    return Path(out)


@contextlib.contextmanager
def _staged_bag(target: Path, overwrite: bool) -> Iterator[Path]:
    """Yield where to write the bag; swap it onto `target` once complete.

    Whether `target` may be replaced, and how, is decided by
    :func:`tsfmpc._outputs.replacing_folder`: only a bag tsfmpc wrote (its
    ``custom_data``), swapped in from ``.NAME.partial`` so that a kill at any
    point leaves the old bag or the new one, and the next write recovers.
    """
    if not target.parent.is_dir():
        raise FileNotFoundError(
            f"the folder of `out` {str(target.parent)!r} does not exist"
        )
    with replacing_folder(target, kind="bag", overwrite=overwrite) as staging:
        yield staging


def _messages(
    t: Any,
    path: StampedPoses | None,
    odometry: StampedPoses | None,
    commands: StampedCommands | None,
    twists: FloatArray | None,
    transforms: Sequence[StampedTransforms],
    topics: tuple[str, str, str, str | None],
    cmd_type: str,
    child_frame_id: str,
) -> list[tuple[int, str, str, Any]]:
    """Return every message as ``(log time, topic, type, message)``, in time order."""
    path_topic, odom_topic, cmd_topic, tf_topic = topics
    messages: list[tuple[int, str, str, Any]] = []
    if path is not None:
        stamps, poses = check_stamped(path.stamps, path.poses, 3, "path")
        if len(stamps) == 0:
            raise ValueError("`path` must have at least one pose, got 0")
        msg = t[PATH](
            header=_header(t, int(stamps[0]), path.frame_id),
            poses=[
                t["geometry_msgs/msg/PoseStamped"](
                    header=_header(t, int(s), path.frame_id), pose=_pose(t, p)
                )
                for s, p in zip(stamps, poses, strict=True)
            ],
        )
        messages.append((int(stamps[0]), path_topic, PATH, msg))
    edges = list(transforms)
    if odometry is not None:
        stamps, poses = check_stamped(odometry.stamps, odometry.poses, 3, "odometry")
        n = len(stamps)
        vel = np.zeros((n, 2)) if twists is None else np.asarray(twists, np.float64)
        if n and len(vel) == n - 1:
            vel = np.concatenate((vel, vel[-1:]), axis=0)
        check_stamped(stamps, vel, 2, "twists")
        covariance = np.zeros(36)
        for s, p, (v, w) in zip(stamps, poses, vel, strict=True):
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
            messages.append((int(s), odom_topic, ODOMETRY, msg))
        if tf_topic is not None:
            edges.append(
                StampedTransforms(odometry.frame_id, child_frame_id, stamps, poses)
            )
    messages += _tf_messages(t, edges, tf_topic)
    if commands is not None:
        stamps, values = check_stamped(
            commands.stamps, commands.commands, 2, "commands"
        )
        for s, (v, w) in zip(stamps, values, strict=True):
            twist = _twist(t, v, w)
            if cmd_type == TWIST_STAMPED:
                twist = t[TWIST_STAMPED](
                    header=_header(t, int(s), child_frame_id), twist=twist
                )
            messages.append((int(s), cmd_topic, cmd_type, twist))
    messages.sort(key=lambda m: m[0])
    return messages


def _tf_messages(
    t: Any, edges: list[StampedTransforms], tf_topic: str | None
) -> list[tuple[int, str, str, Any]]:
    """Return the TF messages of `edges`: one per stamp, statics at once."""
    at: dict[tuple[bool, int], list[Any]] = {}
    for k, edge in enumerate(edges):
        stamps, poses = check_stamped(edge.stamps, edge.poses, 3, f"transforms[{k}]")
        for s, p in zip(stamps, poses, strict=True):
            x, y, yaw = (float(c) for c in p)
            at.setdefault((edge.static, int(s)), []).append(
                t["geometry_msgs/msg/TransformStamped"](
                    header=_header(t, int(s), edge.parent),
                    child_frame_id=edge.child,
                    transform=t["geometry_msgs/msg/Transform"](
                        translation=t["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
                        rotation=_quaternion(t, yaw),
                    ),
                )
            )
    return [
        (s, "/tf_static" if static else str(tf_topic), TF, t[TF](transforms=part))
        for (static, s), part in sorted(at.items(), key=lambda item: item[0][1])
    ]


def _header(t: Any, stamp: int, frame_id: str) -> Any:
    sec, nanosec = divmod(stamp, 1_000_000_000)
    return t["std_msgs/msg/Header"](
        stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
        frame_id=frame_id,
    )


def _quaternion(t: Any, yaw: float) -> Any:
    return t["geometry_msgs/msg/Quaternion"](
        x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw)
    )


def _pose(t: Any, pose: Any) -> Any:
    x, y, yaw = (float(c) for c in pose)
    return t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=_quaternion(t, yaw),
    )


def _twist(t: Any, v: float, w: float) -> Any:
    vector = t["geometry_msgs/msg/Vector3"]
    return t[TWIST](
        linear=vector(x=float(v), y=0.0, z=0.0),
        angular=vector(x=0.0, y=0.0, z=float(w)),
    )
