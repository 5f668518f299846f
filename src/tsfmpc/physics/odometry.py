"""Wheel odometry from encoder ticks, as a robot's base driver integrates it."""

from __future__ import annotations

import numpy as np

from .._typing import FloatArray
from .robot import Robot

__all__ = ["encoder_ticks", "integrate_odometry"]


def encoder_ticks(angle: FloatArray, robot: Robot) -> FloatArray:
    """Return the encoder counts of wheel angles (rad), whole pulses.

    Parameters
    ----------
    angle : ndarray, shape (..., n_wheels)
        Wheel angles in rad, the robot's wheel order (left side first).
    robot : Robot
        Gives the resolution and the wheels of each side.

    Returns
    -------
    ndarray, shape (..., 2)
        Mean count of the left and of the right side's wheels.
    """
    ticks = np.floor(angle / robot.tick)
    n = len(robot.left_wheels)
    if n == 1:  # a differential drive: one wheel a side
        return ticks
    sides = np.empty((*ticks.shape[:-1], 2))
    sides[..., 0] = ticks[..., :n].mean(axis=-1)
    sides[..., 1] = ticks[..., n:].mean(axis=-1)
    return sides


def integrate_odometry(q: FloatArray, d_ticks: FloatArray, robot: Robot) -> FloatArray:
    """Advance an odometry pose by one control period's encoder increments.

    The distance ``ds = r (dphi_R + dphi_L) / 2`` and turn ``dtheta = r
    (dphi_R - dphi_L) / l`` are applied at the mid-period heading, ``x += ds
    cos(theta + dtheta / 2)``: the second-order Runge-Kutta step of ROS's
    ``diff_drive_controller`` odometry.

    Parameters
    ----------
    q : ndarray, shape (..., 3)
        Odometry pose (x, y, theta) at the start of the period, m, m, rad.
    d_ticks : ndarray, shape (..., 2)
        Encoder increments (left, right) over the period, in pulses.
    robot : Robot
        The driver's wheel radius, separation and resolution.

    Returns
    -------
    ndarray, shape (..., 3)
        The odometry pose at the end of the period.
    """
    ds, dtheta = robot.unicycle_from_ticks(d_ticks[..., 0], d_ticks[..., 1])
    mid = q[..., 2] + 0.5 * dtheta
    out = np.empty(np.broadcast_shapes(q.shape, (*np.shape(ds), 3)))
    out[..., 0] = q[..., 0] + ds * np.cos(mid)
    out[..., 1] = q[..., 1] + ds * np.sin(mid)
    out[..., 2] = q[..., 2] + dtheta
    return out
