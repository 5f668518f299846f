"""What the bag modules share: message type names, stamps, yaw, rosbags.

The message definitions of every type named here are the same in the Humble
and Jazzy typestores of ``rosbags`` (``generate_msgdef`` gives equal text),
so one typestore reads and writes the bags of either distribution.
"""

from __future__ import annotations

import math
from typing import Any

from .._optional import import_optional

PATH = "nav_msgs/msg/Path"
ODOMETRY = "nav_msgs/msg/Odometry"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POSE_WITH_COVARIANCE = "geometry_msgs/msg/PoseWithCovarianceStamped"
TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
TF = "tf2_msgs/msg/TFMessage"
CLOCK = "rosgraph_msgs/msg/Clock"
NS = 1_000_000_000


def load_rosbags() -> tuple[Any, Any]:
    """Return ``rosbags.rosbag2`` and the Humble typestore (the `ros` extra)."""
    rosbag2 = import_optional(
        "rosbags.rosbag2", "ros", "reading and writing ROS 2 bags"
    )
    typesys = import_optional(
        "rosbags.typesys", "ros", "reading and writing ROS 2 bags"
    )
    return rosbag2, typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)


def stamp_ns(stamp: Any) -> int:
    """Return a ``builtin_interfaces/Time`` in integer ns."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def planar(position: Any, q: Any, what: str) -> tuple[float, float, float]:
    """Return ``(x, y, yaw)`` of a position and an orientation quaternion.

    The yaw (REP 103: about z) is ``atan2(2 (w z + x y), w^2 + x^2 - y^2 -
    z^2)``, which holds for a quaternion of any norm; a quaternion of zero
    norm or with a non-finite part, and a non-finite position, are refused
    with `what` (the topic and the message) named.
    """
    x, y = float(position.x), float(position.y)
    qx, qy, qz, qw = float(q.x), float(q.y), float(q.z), float(q.w)
    parts = (x, y, qx, qy, qz, qw)
    if not all(math.isfinite(p) for p in parts):
        raise ValueError(
            f"{what} must have a finite position and orientation, got position "
            f"({x}, {y}) and quaternion (x, y, z, w) = ({qx}, {qy}, {qz}, {qw})"
        )
    if qx * qx + qy * qy + qz * qz + qw * qw < 1e-12:
        raise ValueError(
            f"{what} must have an orientation quaternion of non-zero norm, got "
            f"(x, y, z, w) = ({qx}, {qy}, {qz}, {qw})"
        )
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), qw * qw + qx * qx - qy * qy - qz * qz)
    return x, y, yaw


def frame_name(frame_id: str) -> str:
    """Return a TF frame id without the leading ``/`` that ROS 1 allowed."""
    return str(frame_id).lstrip("/")
