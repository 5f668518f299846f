"""A planar TF buffer: the transform chain of a bag's ``/tf`` and ``/tf_static``.

ROS 2 keeps the frames of a robot in a tree (REP 105: ``map -> odom ->
base_link``, sensors below ``base_link``): each ``TransformStamped`` gives the
pose of ``child_frame_id`` in ``header.frame_id`` at its stamp. This module
holds those edges in SE(2) (``x``, ``y`` and the yaw of the quaternion) and
looks up the transform between any two frames of the tree at given times, as
``tf2`` does: along the chain through their common ancestor, each dynamic
edge interpolated linearly in time (the yaw along the shorter way), a static
edge the same at every time. A time outside the stamps of a dynamic edge on
the chain is not covered (``tf2`` refuses to extrapolate; so does this).

An SE(2) pose ``(x, y, yaw)`` is also the transform that maps coordinates in
its own frame into its parent's: ``compose(a, b)`` is ``a`` then ``b``, the
pose of ``b``'s frame in ``a``'s parent.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .._typing import FloatArray
from ..angles import wrap_angle
from .records import StampedPoses, StampedTransforms

__all__ = ["Transforms", "compose", "invert"]


def compose(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """Return the SE(2) product ``a * b`` (the pose of ``b`` seen from ``a``'s parent).

    Parameters
    ----------
    a, b : array_like, shape (..., 3)
        Poses ``(x, y, yaw)`` in m, m, rad; they broadcast.

    Returns
    -------
    ndarray, shape (..., 3)
        ``(a_x + cos(a_yaw) b_x - sin(a_yaw) b_y, a_y + sin(a_yaw) b_x +
        cos(a_yaw) b_y, a_yaw + b_yaw)``; the yaw is not wrapped.
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack(
        (
            a[..., 0] + c * b[..., 0] - s * b[..., 1],
            a[..., 1] + s * b[..., 0] + c * b[..., 1],
            a[..., 2] + b[..., 2],
        ),
        axis=-1,
    )


def invert(a: npt.ArrayLike) -> FloatArray:
    """Return the SE(2) inverse: ``compose(invert(a), a)`` is the identity.

    Parameters
    ----------
    a : array_like, shape (..., 3)
        Poses ``(x, y, yaw)`` in m, m, rad.

    Returns
    -------
    ndarray, shape (..., 3)
        The pose of the parent frame in `a`'s frame.
    """
    a = np.asarray(a, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack(
        (
            -(c * a[..., 0] + s * a[..., 1]),
            s * a[..., 0] - c * a[..., 1],
            -a[..., 2],
        ),
        axis=-1,
    )


@dataclass(frozen=True)
class _Edge:
    """One edge of the tree: `child`'s pose in `parent`, sorted by stamp."""

    parent: str
    stamps: Any  # int64 (n,)
    poses: FloatArray  # (n, 3), yaw unwrapped along the stamps
    static: bool

    def at(self, stamps: Any) -> tuple[FloatArray, Any]:
        """Return the pose at `stamps` (n,) and where it is covered."""
        n = len(stamps)
        if self.static or len(self.stamps) == 1:
            pose = np.broadcast_to(self.poses[-1], (n, 3))
            covered = (
                np.ones(n, dtype=bool)
                if self.static
                else np.asarray(stamps) == self.stamps[0]
            )
            return np.array(pose), covered
        # ns since the first stamp: exact in float64 for 104 days
        x = (self.stamps - self.stamps[0]).astype(np.float64)
        t = (np.asarray(stamps, dtype=np.int64) - self.stamps[0]).astype(np.float64)
        pose = np.stack([np.interp(t, x, self.poses[:, k]) for k in range(3)], -1)
        covered = (t >= 0.0) & (t <= x[-1])
        return pose, covered


@dataclass(frozen=True)
class Transforms:
    """The TF tree of a bag, in SE(2).

    Build it with :meth:`from_edges`; the empty tree (``Transforms({})``)
    connects no two frames.

    Parameters
    ----------
    edges : mapping of str to edge
        Each child frame's edge to its parent.
    """

    edges: Mapping[str, _Edge]

    @classmethod
    def from_edges(cls, edges: Iterable[StampedTransforms]) -> Transforms:
        """Return the tree of `edges` (several for one child are merged).

        Parameters
        ----------
        edges : iterable of StampedTransforms
            Transforms, as read from ``/tf`` and ``/tf_static``.

        Returns
        -------
        Transforms
            The tree.

        Raises
        ------
        ValueError
            A frame with two parents, or both static and dynamic (TF is a
            tree; ``tf2`` would flip between them), or one that is its own
            ancestor.
        """
        grouped: dict[str, list[StampedTransforms]] = {}
        for edge in edges:
            grouped.setdefault(edge.child, []).append(edge)
        tree: dict[str, _Edge] = {}
        for child, parts in grouped.items():
            parents = sorted({p.parent for p in parts})
            if len(parents) > 1:
                raise ValueError(
                    f"frame {child!r} has several parents in the bag's TF "
                    f"({', '.join(map(repr, parents))}): TF must be a tree"
                )
            if len({p.static for p in parts}) > 1:
                raise ValueError(
                    f"the transform {parents[0]!r} -> {child!r} is both on /tf_static "
                    "and on /tf: a frame is either static or dynamic"
                )
            stamps = np.concatenate([np.asarray(p.stamps, np.int64) for p in parts])
            poses = np.concatenate([np.asarray(p.poses, np.float64) for p in parts])
            order = np.argsort(stamps, kind="stable")
            stamps, poses = stamps[order], poses[order]
            # one pose per stamp (the last one given), yaw continuous in time
            last = np.append(stamps[1:] != stamps[:-1], True)
            stamps, poses = stamps[last], poses[last]
            poses[:, 2] = np.unwrap(poses[:, 2])
            tree[child] = _Edge(parents[0], stamps, poses, parts[0].static)
        result = cls(tree)
        for child in tree:
            result._ancestors(child)  # refuses a cycle
        return result

    @property
    def frames(self) -> list[str]:
        """Every frame of the tree, sorted."""
        return sorted({*self.edges, *(e.parent for e in self.edges.values())})

    def describe(self) -> str:
        """Return the tree's edges as text, e.g. ``map -> odom, odom -> base_link``."""
        if not self.edges:
            return "no transforms"
        return ", ".join(
            f"{e.parent} -> {child}{' (static)' if e.static else ''}"
            for child, e in sorted(self.edges.items())
        )

    def _ancestors(self, frame: str) -> list[str]:
        chain = [frame]
        while chain[-1] in self.edges:
            parent = self.edges[chain[-1]].parent
            if parent in chain:
                raise ValueError(
                    f"the bag's TF has a cycle through {parent!r}: TF must be a tree"
                )
            chain.append(parent)
        return chain

    def connects(self, target: str, source: str) -> bool:
        """Return whether the tree has a chain between the two frames.

        Parameters
        ----------
        target, source : str
            Frame ids.

        Returns
        -------
        bool
            True for one frame, or two frames with a common ancestor.
        """
        return bool(set(self._ancestors(target)) & set(self._ancestors(source)))

    def lookup(self, target: str, source: str, stamps: Any) -> tuple[FloatArray, Any]:
        """Return the pose of `source` in `target` at `stamps`, and where covered.

        Parameters
        ----------
        target, source : str
            Frame ids (``tf2``'s ``lookupTransform(target, source, t)``).
        stamps : ndarray of int64, shape (n,)
            Times in ns.

        Returns
        -------
        poses : ndarray, shape (n, 3)
            ``(x, y, yaw)`` of `source` in `target`; maps coordinates in
            `source` into `target` (see :func:`compose`).
        covered : ndarray of bool, shape (n,)
            Whether every dynamic edge on the chain has stamps around the time
            (elsewhere the pose is held at the nearest end, and not to be used).

        Raises
        ------
        ValueError
            If no chain connects the frames (both named).
        """
        if not self.connects(target, source):
            raise ValueError(
                f"the bag's TF does not connect frame {target!r} to frame "
                f"{source!r} (its transforms: {self.describe()})"
            )
        up_source, up_target = self._ancestors(source), self._ancestors(target)
        common = next(f for f in up_source if f in up_target)
        n = len(stamps)
        covered = np.ones(n, dtype=bool)

        def pose_in_common(chain: list[str]) -> FloatArray:
            nonlocal covered
            pose = np.zeros((n, 3))
            for child in reversed(chain[: chain.index(common)]):
                edge, ok = self.edges[child].at(stamps)
                pose = compose(pose, edge)
                covered &= ok
            return pose

        pose = compose(invert(pose_in_common(up_target)), pose_in_common(up_source))
        return pose, covered

    def express(
        self, poses: StampedPoses, frame: str, *, what: str = "the poses"
    ) -> StampedPoses:
        """Return `poses` in `frame`, at the stamps the TF chain covers.

        Poses already in `frame` are returned as they are. Poses at stamps
        outside the TF's cover are left out with a warning that says how
        many.

        Parameters
        ----------
        poses : StampedPoses
            Poses in ``poses.frame_id``.
        frame : str
            The frame wanted: the path's (the messages call it so).
        what : str, optional
            What the poses are, for the messages (e.g. ``"the odometry on
            '/odom'"``).

        Returns
        -------
        StampedPoses
            The poses in `frame`, yaw wrapped to (-pi, pi].

        Raises
        ------
        ValueError
            If no chain connects the two frames (both named), or the chain
            covers none of the stamps.
        """
        if poses.frame_id == frame:
            return poses
        if not self.connects(frame, poses.frame_id):
            raise ValueError(
                f"the path is in frame {frame!r} and {what} in frame "
                f"{poses.frame_id!r}, and the bag's TF does not connect them "
                f"({self.describe()}): record /tf with the transform from "
                f"{frame!r} to {poses.frame_id!r} (a localizer's map -> odom), or "
                "give the path and the poses in one frame"
            )
        stamps = np.asarray(poses.stamps, dtype=np.int64)
        transform, covered = self.lookup(frame, poses.frame_id, stamps)
        if not covered.any():
            raise ValueError(
                f"the bag's TF from {frame!r} to {poses.frame_id!r} covers none of "
                f"the {len(stamps)} stamps of {what} ({self.describe()})"
            )
        if not covered.all():
            warnings.warn(
                f"{np.count_nonzero(~covered)} of the {len(stamps)} poses of {what} "
                f"fall outside the time the bag's TF from {frame!r} to "
                f"{poses.frame_id!r} covers: they are left out",
                UserWarning,
                stacklevel=2,
            )
        q = compose(transform[covered], poses.poses[covered])
        q[:, 2] = wrap_angle(q[:, 2])
        return StampedPoses(stamps[covered], q, frame)
