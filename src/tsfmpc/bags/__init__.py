"""ROS 2 bags as Nav2 records them: plan, poses, commands and TF (``rosbags``).

A ROS 2 robot speaks ``nav_msgs/Path`` (the plan), ``nav_msgs/Odometry`` or
``geometry_msgs/PoseWithCovarianceStamped`` (where it is), a
``geometry_msgs/Twist`` or ``TwistStamped`` on ``/cmd_vel`` (what to do), and
``tf2_msgs/TFMessage`` on ``/tf`` and ``/tf_static`` (how its frames relate).
This package reads and writes them in bags (ROS 2 sqlite3 or MCAP) through
the pure-Python ``rosbags`` package (the optional extra ``tsfmpc[ros]``), so
that a recorded run can be evaluated with the metrics and plots of a
simulation, and a controller can be run offline on a bag's path into a bag
that ``ros2 bag play`` publishes.

Frames follow REP 103 and REP 105: ``x`` forward, ``z`` up, the heading is
the yaw of the orientation quaternion, a command is ``linear.x`` (m/s) and
``angular.z`` (rad/s); ``map -> odom -> base_link`` through TF
(:mod:`tsfmpc.bags.tf`). A run is read on one clock, header stamps by
default (:mod:`tsfmpc.bags.clock`). Stamps are kept as integer nanoseconds;
times handed to a reference are seconds since the time origin (the path's
first stamp, or the first pose's stamp for a path without usable stamps).

Modules: :mod:`~tsfmpc.bags.read` (the reader of each message type),
:mod:`~tsfmpc.bags.write`, :mod:`~tsfmpc.bags.tf`,
:mod:`~tsfmpc.bags.clock`, :mod:`~tsfmpc.bags.evaluate` (a recorded run
against its plan), :mod:`~tsfmpc.bags.track` (a controller on a bag's path).
"""

from ._messages import (
    ODOMETRY,
    PATH,
    POSE_STAMPED,
    POSE_WITH_COVARIANCE,
    TF,
    TWIST,
    TWIST_STAMPED,
)
from .clock import CLOCKS, ClockMap
from .evaluate import evaluate_bag, path_reference, recorded_result
from .read import BagRun, read_bag
from .records import StampedCommands, StampedPoses, StampedTransforms
from .tf import Transforms
from .track import track_bag
from .write import write_bag

__all__ = [
    "CLOCKS",
    "ODOMETRY",
    "PATH",
    "POSE_STAMPED",
    "POSE_WITH_COVARIANCE",
    "TF",
    "TWIST",
    "TWIST_STAMPED",
    "BagRun",
    "ClockMap",
    "StampedCommands",
    "StampedPoses",
    "StampedTransforms",
    "Transforms",
    "evaluate_bag",
    "path_reference",
    "read_bag",
    "recorded_result",
    "track_bag",
    "write_bag",
]
