"""A path as a polyline: arc length, projection with progress, points ahead.

What a path follower and the path metrics share. A :class:`Polyline` holds
the points of a path at (nearly) constant spacing along it, as a planner
hands a controller its plan (Nav2's plans are at the costmap's resolution,
0.05 m). :meth:`Polyline.project` finds the closest point of the path to a
robot, searching only a window ahead of the robot's last progress along it,
as Nav2's path handler does (``max_robot_pose_search_dist``): on a U-turn or
a figure-eight's crossing the nearest point of the whole path can belong to
the other leg, and a follower that jumped there would cut the path.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ._typing import FloatArray
from ._validation import as_components, check_positive

__all__ = ["Polyline", "Projection", "polyline_from_reference"]


@dataclass(frozen=True)
class Projection:
    """Where robots are relative to a path (one entry per robot).

    Attributes
    ----------
    s : ndarray, shape (N,)
        Arc length of the closest point along the path, m.
    lateral : ndarray, shape (N,)
        Signed cross-track error, m: positive when the robot is to the left
        of the path (seen along its direction of travel).
    tangent : ndarray, shape (N,)
        Heading of the path's tangent at the closest point, rad.
    point : ndarray, shape (N, 2)
        The closest point, m.
    """

    s: FloatArray
    lateral: FloatArray
    tangent: FloatArray
    point: FloatArray


@dataclass(frozen=True, eq=False)
class Polyline:
    """A path in the plane as points along it.

    Parameters
    ----------
    points : array_like, shape (M, 2)
        At least 2 points ``(x, y)`` in m, consecutive points distinct.

    Attributes
    ----------
    s : ndarray, shape (M,)
        Arc length at each point, m (``s[0] = 0``).
    headings : ndarray, shape (M - 1,)
        Heading of each segment, rad.
    length : float
        Total length, m.

    Raises
    ------
    ValueError
        If there are fewer than 2 points or two consecutive points coincide.
    """

    points: FloatArray
    s: FloatArray = field(init=False, repr=False)
    headings: FloatArray = field(init=False, repr=False)
    length: float = field(init=False)

    def __post_init__(self) -> None:
        pts = as_components(self.points, "points", 2, ("x", "y"))
        if pts.ndim != 2 or pts.shape[0] < 2:
            raise ValueError(
                f"`points` must have shape (M, 2) with M >= 2, got {pts.shape}"
            )
        d = np.diff(pts, axis=0)
        seg = np.hypot(d[:, 0], d[:, 1])
        if float(seg.min()) <= 0.0:
            raise ValueError("`points` must not repeat consecutive points")
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "s", np.concatenate(([0.0], np.cumsum(seg))))
        object.__setattr__(self, "headings", np.arctan2(d[:, 1], d[:, 0]))
        object.__setattr__(self, "length", float(self.s[-1]))

    @property
    def goal(self) -> FloatArray:
        """The last point, shape (2,), m."""
        goal: FloatArray = self.points[-1]
        return goal

    @property
    def goal_heading(self) -> float:
        """The heading of the last segment, rad."""
        return float(self.headings[-1])

    def point_at(self, s: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Return the points and tangent headings at arc lengths `s`.

        Linear interpolation between the points (Nav2's carrot
        interpolation); `s` outside ``[0, length]`` is held at the ends.

        Parameters
        ----------
        s : array_like, shape (...)
            Arc lengths in m.

        Returns
        -------
        points : ndarray, shape (..., 2)
            Points on the path, m.
        headings : ndarray, shape (...)
            Headings of the segments they lie on, rad.
        """
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length)
        j = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2)
        frac = (s - self.s[j]) / (self.s[j + 1] - self.s[j])
        p = self.points[j] + frac[..., None] * (self.points[j + 1] - self.points[j])
        return p, self.headings[j]

    def project(
        self,
        xy: npt.ArrayLike,
        *,
        s_from: npt.ArrayLike | None = None,
        window: float | None = None,
    ) -> Projection:
        """Return the closest points of the path to `xy`, searching ahead.

        Parameters
        ----------
        xy : array_like, shape (N, 2)
            Positions in m.
        s_from : array_like, shape (N,), optional
            Each robot's progress so far (m): the search covers the segments
            that reach past ``s_from`` and start before ``s_from + window``.
            None: the whole path.
        window : float, optional
            Length of the search window in m (with `s_from`); None: the
            whole path ahead.

        Returns
        -------
        Projection
            Arc length, signed lateral error, tangent and point per robot.
        """
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        n_seg = len(self.s) - 1
        if s_from is None:
            lo = np.zeros(len(xy), dtype=np.intp)
            hi = np.full(len(xy), n_seg, dtype=np.intp)
        else:
            start = np.asarray(s_from, dtype=np.float64).reshape(-1)
            lo = np.clip(np.searchsorted(self.s, start, side="right") - 1, 0, n_seg - 1)
            stop = start + (
                np.inf if window is None else check_positive(window, "window")
            )
            hi = np.clip(np.searchsorted(self.s, stop, side="left"), lo + 1, n_seg)
        width = int((hi - lo).max())
        seg = lo[:, None] + np.arange(width)  # (N, W)
        inside = seg < hi[:, None]
        seg = np.minimum(seg, n_seg - 1)
        a = self.points[seg]  # (N, W, 2)
        ab = self.points[seg + 1] - a
        ap = xy[:, None, :] - a
        denom = np.einsum("nwk,nwk->nw", ab, ab)
        frac = np.clip(np.einsum("nwk,nwk->nw", ap, ab) / denom, 0.0, 1.0)
        foot = a + frac[..., None] * ab
        dist2 = np.einsum("nwk,nwk->nw", xy[:, None, :] - foot, xy[:, None, :] - foot)
        dist2 = np.where(inside, dist2, np.inf)
        best = np.argmin(dist2, axis=1)
        rows = np.arange(len(xy))
        j = seg[rows, best]
        f = frac[rows, best]
        point = foot[rows, best]
        cross = (
            ab[rows, best, 0] * ap[rows, best, 1]
            - ab[rows, best, 1] * ap[rows, best, 0]
        )
        lateral = np.sign(cross) * np.sqrt(dist2[rows, best])
        s = self.s[j] + f * (self.s[j + 1] - self.s[j])
        return Projection(s=s, lateral=lateral, tangent=self.headings[j], point=point)


def polyline_from_reference(
    reference: Any, *, spacing: float = 0.05, t_end: float | None = None
) -> Polyline:
    """Return the path a reference drives, as points `spacing` apart.

    The reference is sampled densely in time over ``[0, t_end]`` and the
    samples resampled at constant arc length (the last point is the end
    itself); stretches where it stands still add no point.

    Parameters
    ----------
    reference : callable
        ``reference(t) -> ReferenceSample``, vectorized over `t`.
    spacing : float, optional
        Distance between the points in m (0.05: the resolution of the costmap
        in Nav2's TurtleBot configuration, ``nav2_bringup/params/nav2_params.yaml``).
    t_end : float, optional
        The end of the path in s. Default: ``reference.t_max``.

    Returns
    -------
    Polyline
        The path.

    Raises
    ------
    ValueError
        If no end is given and the reference has none, or the reference does
        not move.
    """
    step = check_positive(spacing, "spacing")
    end = getattr(reference, "t_max", None) if t_end is None else t_end
    if end is None:
        raise ValueError(
            "`reference` must have an end (`t_max`) to be a path, or pass `t_end`"
        )
    end = check_positive(end, "t_end")
    t = np.linspace(0.0, end, max(int(end / 0.005), 200) + 1)
    xy = np.asarray(reference(t).q, dtype=np.float64)[:, :2]
    d = np.hypot(*np.diff(xy, axis=0).T)
    s = np.concatenate(([0.0], np.cumsum(d)))
    if s[-1] <= step:
        raise ValueError(
            f"`reference` must move more than `spacing` = {step} m, got {s[-1]} m"
        )
    keep = np.concatenate(([True], d > 1e-12))
    s, xy = s[keep], xy[keep]
    grid = np.append(np.arange(0.0, s[-1] - 0.5 * step, step), s[-1])
    points = np.stack((np.interp(grid, s, xy[:, 0]), np.interp(grid, s, xy[:, 1])), -1)
    return Polyline(points)
