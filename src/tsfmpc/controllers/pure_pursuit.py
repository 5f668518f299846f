"""Regulated Pure Pursuit, as Nav2 runs it, on the contract ``u = ctrl(t, q, ref)``.

Nav2's ``nav2_regulated_pure_pursuit_controller`` (ros-navigation/navigation2,
``src/regulated_pure_pursuit_controller.cpp``, ``regulation_functions.hpp``,
``src/parameter_handler.cpp``; ``nav2_util/src/controller_utils.cpp`` for the
carrot), step by step at every control period:

1. the robot's closest point on the plan, searched in a window ahead of its
   last one (the path handler's pruning);
2. the look-ahead distance ``L = clamp(|v| lookahead_time, min_lookahead_dist,
   max_lookahead_dist)`` with the robot's speed ``v`` (here: the last command,
   which the kinematic robot follows exactly), or the fixed ``lookahead_dist``;
3. the **carrot**: the point ``L`` further along the plan from the closest
   point, interpolated linearly between the plan's poses (``getLookAheadPoint``;
   past the end, the end itself);
4. the **curvature** ``kappa = 2 y / (x^2 + y^2)`` of the arc through the
   carrot ``(x, y)`` in the robot's frame (0 when the carrot is within 3 cm);
5. **rotate to heading**: if the carrot is more than
   ``rotate_to_heading_min_angle`` off the robot's heading (the path is behind
   or aside), turn in place at ``rotate_to_heading_angular_vel``, the change
   per period bounded by ``max_angular_accel`` and the rate by
   ``sqrt(2 max_angular_accel |angle|)`` so as not to overshoot;
6. otherwise the **regulated speed**: ``max_linear_vel``, scaled by
   ``r / regulated_linear_scaling_min_radius`` where the arc's radius
   ``r = 1/|kappa|`` is below that radius, at least
   ``regulated_linear_scaling_min_speed``; on the **approach to the goal**
   (less than ``approach_velocity_scaling_dist`` of plan left) scaled by the
   distance to the goal over that distance, at least
   ``min_approach_linear_velocity``; at most ``max_linear_vel``; and
   ``omega = v kappa``;
7. the **goal checker** (Nav2's ``SimpleGoalChecker`` of
   ``nav2_bringup/params/nav2_params.yaml``: 0.25 m, 0.25 rad, stateful): once
   the position is within tolerance the robot turns in place to the goal's
   heading, and once that is within tolerance too it stops (``u = 0``).

The costmap terms (cost-regulated speed, collision checking) and the dynamic
window variant are not modelled: there are no obstacles here.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from .._typing import FloatArray
from .._validation import as_components, check_positive
from ..angles import wrap_angle
from ..models import POSE
from ..protocols import Capabilities, ReferenceSample
from ._nav2 import Progress

__all__ = ["RegulatedPurePursuit"]


class RegulatedPurePursuit:
    """Nav2's Regulated Pure Pursuit path follower, ``u = ctrl(t, q, ref)``.

    The defaults are Nav2's (``parameter_handler.cpp``), except the
    velocity-scaled look-ahead, which Nav2 leaves off by default (a fixed
    ``lookahead_dist = 0.6`` m) and most configurations turn on; set
    ``use_velocity_scaled_lookahead_dist=False`` for Nav2's default.

    Parameters
    ----------
    period : float
        Control period in s (Nav2's ``controller_frequency`` is 20 Hz): the
        rotation's acceleration bound acts per period, and the controller
        refuses to run at another rate.
    max_linear_vel : float, optional
        Speed on the path, m/s (Nav2: 0.5).
    lookahead_dist : float, optional
        Fixed look-ahead in m, without velocity scaling (0.6).
    min_lookahead_dist, max_lookahead_dist : float, optional
        Bounds of the velocity-scaled look-ahead in m (0.3, 0.9).
    lookahead_time : float, optional
        Look-ahead time in s: ``L = |v| lookahead_time`` (1.5).
    use_velocity_scaled_lookahead_dist : bool, optional
        Scale the look-ahead with the speed (True here; Nav2: False).
    rotate_to_heading_angular_vel : float, optional
        Turn rate of a rotation in place, rad/s (1.8).
    rotate_to_heading_min_angle : float, optional
        Carrot bearing above which the robot rotates in place, rad (0.785).
    max_angular_accel : float, optional
        Bound on the turn rate's change while rotating, rad/s^2 (3.2).
    use_rotate_to_heading : bool, optional
        Rotate in place to the path and to the goal heading (True).
    use_regulated_linear_velocity_scaling : bool, optional
        Slow down on tight arcs (True).
    regulated_linear_scaling_min_radius : float, optional
        Arc radius below which the speed is scaled down, m (0.9).
    regulated_linear_scaling_min_speed : float, optional
        The scaled speed's floor, m/s (0.25; it exceeds a TurtleBot3's
        0.22 m/s top speed, so there the curvature regulation never acts).
    approach_velocity_scaling_dist : float, optional
        Plan length left below which the approach slow-down acts, m (0.6).
    min_approach_linear_velocity : float, optional
        Floor of the approach speed, m/s (0.05).
    xy_goal_tolerance, yaw_goal_tolerance : float, optional
        The goal checker's tolerances, m and rad (0.25, 0.25).
    path_length_tolerance : float, optional
        The goal checker counts the goal only with at most this much path
        left, m (1.0, ``nav2_bringup/params/nav2_params.yaml``).
    max_robot_pose_search_dist : float, optional
        Window ahead of the robot's last closest point in which the next is
        searched, m (half the 3 m local costmap of Nav2's TurtleBot
        configuration).
    path_resolution : float, optional
        Spacing of the plan's poses, m (the costmap resolution, 0.05).

    Notes
    -----
    The controller keeps state between calls (each robot's progress, its
    last command, the goal checker's flags): :meth:`reset` reads the path
    from the reference and clears it. A call with another number of robots
    starts them afresh. A batch ``q (N, 3)`` is one set of array operations.
    """

    def __init__(
        self,
        period: float,
        *,
        max_linear_vel: float = 0.5,
        lookahead_dist: float = 0.6,
        min_lookahead_dist: float = 0.3,
        max_lookahead_dist: float = 0.9,
        lookahead_time: float = 1.5,
        use_velocity_scaled_lookahead_dist: bool = True,
        rotate_to_heading_angular_vel: float = 1.8,
        rotate_to_heading_min_angle: float = 0.785,
        max_angular_accel: float = 3.2,
        use_rotate_to_heading: bool = True,
        use_regulated_linear_velocity_scaling: bool = True,
        regulated_linear_scaling_min_radius: float = 0.9,
        regulated_linear_scaling_min_speed: float = 0.25,
        approach_velocity_scaling_dist: float = 0.6,
        min_approach_linear_velocity: float = 0.05,
        xy_goal_tolerance: float = 0.25,
        yaw_goal_tolerance: float = 0.25,
        path_length_tolerance: float = 1.0,
        max_robot_pose_search_dist: float = 1.5,
        path_resolution: float = 0.05,
    ) -> None:
        self.period = check_positive(period, "period")
        self.max_linear_vel = check_positive(max_linear_vel, "max_linear_vel")
        self.lookahead_dist = check_positive(lookahead_dist, "lookahead_dist")
        self.min_lookahead_dist = check_positive(
            min_lookahead_dist, "min_lookahead_dist"
        )
        self.max_lookahead_dist = check_positive(
            max_lookahead_dist, "max_lookahead_dist"
        )
        self.lookahead_time = check_positive(lookahead_time, "lookahead_time")
        self.rotate_to_heading_angular_vel = check_positive(
            rotate_to_heading_angular_vel, "rotate_to_heading_angular_vel"
        )
        self.rotate_to_heading_min_angle = check_positive(
            rotate_to_heading_min_angle, "rotate_to_heading_min_angle"
        )
        self.max_angular_accel = check_positive(max_angular_accel, "max_angular_accel")
        self.regulated_linear_scaling_min_radius = check_positive(
            regulated_linear_scaling_min_radius, "regulated_linear_scaling_min_radius"
        )
        self.regulated_linear_scaling_min_speed = check_positive(
            regulated_linear_scaling_min_speed, "regulated_linear_scaling_min_speed"
        )
        self.approach_velocity_scaling_dist = check_positive(
            approach_velocity_scaling_dist, "approach_velocity_scaling_dist"
        )
        self.min_approach_linear_velocity = check_positive(
            min_approach_linear_velocity, "min_approach_linear_velocity"
        )
        self.xy_goal_tolerance = check_positive(xy_goal_tolerance, "xy_goal_tolerance")
        self.yaw_goal_tolerance = check_positive(
            yaw_goal_tolerance, "yaw_goal_tolerance"
        )
        self.max_robot_pose_search_dist = check_positive(
            max_robot_pose_search_dist, "max_robot_pose_search_dist"
        )
        self.path_resolution = check_positive(path_resolution, "path_resolution")
        if self.min_lookahead_dist > self.max_lookahead_dist:
            raise ValueError(
                "`min_lookahead_dist` must be <= `max_lookahead_dist`, got "
                f"{self.min_lookahead_dist} > {self.max_lookahead_dist}"
            )
        self.use_velocity_scaled_lookahead_dist = _check_bool(
            use_velocity_scaled_lookahead_dist, "use_velocity_scaled_lookahead_dist"
        )
        self.use_rotate_to_heading = _check_bool(
            use_rotate_to_heading, "use_rotate_to_heading"
        )
        self.use_regulated_linear_velocity_scaling = _check_bool(
            use_regulated_linear_velocity_scaling,
            "use_regulated_linear_velocity_scaling",
        )
        self._progress = Progress(
            self.path_resolution,
            self.max_robot_pose_search_dist,
            self.xy_goal_tolerance,
            self.yaw_goal_tolerance,
            check_positive(path_length_tolerance, "path_length_tolerance"),
        )
        self._last = np.zeros((0, 2))

    def __repr__(self) -> str:
        """Show the period and the speed."""
        return (
            f"RegulatedPurePursuit(period={self.period!r}, "
            f"max_linear_vel={self.max_linear_vel!r})"
        )

    def capabilities(self) -> Capabilities:
        """Return the declared period; the follower removes lateral errors."""
        return Capabilities(period=self.period)

    def reset(self, reference: Any) -> None:
        """Read the path from `reference` and forget every robot's state.

        Parameters
        ----------
        reference : callable
            The reference whose path (``reference(t)`` over ``[0, t_max]``) is
            followed; its timing is not used.
        """
        self._progress.reset(reference)
        self._last = np.zeros((0, 2))

    def __call__(self, t: float, q: npt.ArrayLike, ref: ReferenceSample) -> FloatArray:
        """Return the input for pose(s) `q` following the path.

        Parameters
        ----------
        t : float
            Time in s (unused: a path follower has no clock).
        q : array_like, shape (3,) or (N, 3)
            Measured pose(s).
        ref : ReferenceSample
            The reference sample (unused: the path was read by :meth:`reset`).

        Returns
        -------
        ndarray, shape (2,) or (N, 2)
            Input ``(v, omega)``.
        """
        q = as_components(q, "q", 3, POSE)
        one = q.ndim == 1
        qs = q.reshape(-1, 3)
        u = self._command(qs)
        return u[0] if one else u

    def _command(self, q: FloatArray) -> FloatArray:
        n = len(q)
        progress = self._progress
        if not progress.started(n):
            self._last = np.zeros((n, 2))
        path = progress.path
        proj = progress.update(q)
        if self.use_velocity_scaled_lookahead_dist:
            lookahead = np.clip(
                np.abs(self._last[:, 0]) * self.lookahead_time,
                self.min_lookahead_dist,
                self.max_lookahead_dist,
            )
        else:
            lookahead = np.full(n, self.lookahead_dist)
        carrot, _ = path.point_at(proj.s + lookahead)
        c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
        dx, dy = carrot[:, 0] - q[:, 0], carrot[:, 1] - q[:, 1]
        xc, yc = c * dx + s * dy, -s * dx + c * dy
        dist2 = xc**2 + yc**2
        kappa = np.where(dist2 > 0.001, 2.0 * yc / np.maximum(dist2, 0.001), 0.0)

        # 6. the regulated speed
        v = np.full(n, self.max_linear_vel)
        if self.use_regulated_linear_velocity_scaling:
            radius = 1.0 / np.maximum(np.abs(kappa), 1e-12)
            r_min = self.regulated_linear_scaling_min_radius
            v = np.where(radius < r_min, v * (1.0 - np.abs(radius - r_min) / r_min), v)
        v = np.maximum(v, self.regulated_linear_scaling_min_speed)
        remaining = path.length - proj.s
        to_goal = np.hypot(*(q[:, :2] - path.goal).T)
        scaling = np.where(
            remaining < self.approach_velocity_scaling_dist,
            to_goal / self.approach_velocity_scaling_dist,
            1.0,
        )
        approach = np.maximum(v * scaling, self.min_approach_linear_velocity)
        v = np.clip(np.minimum(v, approach), 0.0, self.max_linear_vel)
        u = np.stack((v, v * kappa), -1)

        # 5 and 7: rotations in place, and the goal
        xy_reached, done = progress.check_goal(q)
        if self.use_rotate_to_heading:
            to_goal_heading = wrap_angle(path.goal_heading - q[:, 2])
            bearing = np.arctan2(yc, xc)
            angle = np.where(xy_reached, to_goal_heading, bearing)
            rotate = xy_reached | (np.abs(bearing) > self.rotate_to_heading_min_angle)
            u = np.where(rotate[:, None], self._rotation(angle), u)
        u = np.where(done[:, None], 0.0, u)
        self._last = u
        return u

    def _rotation(self, angle: FloatArray) -> FloatArray:
        """Nav2's ``rotateToHeading``: turn in place towards `angle` (rad)."""
        sign = np.where(angle > 0.0, 1.0, -1.0)
        w_last = self._last[:, 1]
        step = self.max_angular_accel * self.period
        w = np.clip(
            sign * self.rotate_to_heading_angular_vel, w_last - step, w_last + step
        )
        w_stop = np.sqrt(2.0 * self.max_angular_accel * np.abs(angle))
        w = np.where(np.abs(w) > w_stop, sign * w_stop, w)
        return np.stack((np.zeros_like(w), w), -1)


def _check_bool(value: Any, name: str) -> bool:
    if not isinstance(value, bool):
        raise TypeError(f"`{name}` must be a bool, got {value!r}")
    return value
