"""What Nav2's controllers share here: the path, the robots' progress, the goal.

A path follower is built without its path; ``reset(reference)`` reads it from
the reference (a :class:`~tsfmpc.polyline.Polyline` at the plan's
resolution) and forgets every robot's progress. :class:`Progress` keeps each
robot's arc length along the path and searches for its closest point only in
a window ahead (Nav2's path handler prunes the plan the same way), and the
goal checker is Nav2's ``SimpleGoalChecker`` (stateful: once the position is
within tolerance it stays reached while the robot turns to the goal heading).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._typing import BoolArray, FloatArray
from ..angles import wrap_angle
from ..polyline import Polyline, Projection, polyline_from_reference

__all__ = ["Progress"]


class Progress:
    """Each robot's progress along a path and whether it reached the goal.

    Parameters
    ----------
    spacing : float
        Resolution of the path in m.
    search_distance : float
        Window ahead of the last progress for the closest point, m.
    xy_goal_tolerance, yaw_goal_tolerance : float
        The goal checker's tolerances in m and rad.
    path_length_tolerance : float
        The goal counts only with at most this much path left, m (Nav2's
        ``path_length_tolerance``: a path that passes its goal early, a lap
        ending where it starts, is not done at the start).
    """

    def __init__(
        self,
        spacing: float,
        search_distance: float,
        xy_goal_tolerance: float,
        yaw_goal_tolerance: float,
        path_length_tolerance: float,
    ) -> None:
        self.spacing = spacing
        self.search_distance = search_distance
        self.xy_goal_tolerance = xy_goal_tolerance
        self.yaw_goal_tolerance = yaw_goal_tolerance
        self.path_length_tolerance = path_length_tolerance
        self._path: Polyline | None = None
        self.s: FloatArray = np.zeros(0)
        self.xy_reached: BoolArray = np.zeros(0, dtype=bool)
        self.done: BoolArray = np.zeros(0, dtype=bool)

    @property
    def path(self) -> Polyline:
        """The path read by :meth:`reset`."""
        if self._path is None:
            raise ValueError(
                "a path follower has no path: call `reset(reference)` before "
                "the first command"
            )
        return self._path

    def reset(self, reference: Any) -> None:
        """Read the path from `reference` and forget the robots."""
        self._path = polyline_from_reference(reference, spacing=self.spacing)
        self.s = np.zeros(0)

    def started(self, n: int) -> bool:
        """Return whether `n` robots are known; (re)start them if not."""
        _ = self.path  # refuses a follower without a path
        if len(self.s) == n:
            return True
        self.s = np.zeros(n)
        self.xy_reached = np.zeros(n, dtype=bool)
        self.done = np.zeros(n, dtype=bool)
        return False

    def update(self, q: FloatArray) -> Projection:
        """Project the robots `q` (N, 3) on the path, advancing their progress."""
        proj = self.path.project(q[:, :2], s_from=self.s, window=self.search_distance)
        self.s = proj.s
        return proj

    def check_goal(self, q: FloatArray) -> tuple[BoolArray, BoolArray]:
        """Return (position reached, pose reached) per robot, stateful."""
        d = np.hypot(*(q[:, :2] - self.path.goal).T)
        near_end = self.path.length - self.s <= self.path_length_tolerance
        self.xy_reached = self.xy_reached | ((d <= self.xy_goal_tolerance) & near_end)
        yaw_ok = np.abs(wrap_angle(q[:, 2] - self.path.goal_heading))
        self.done = self.done | (self.xy_reached & (yaw_ok <= self.yaw_goal_tolerance))
        return self.xy_reached, self.done
