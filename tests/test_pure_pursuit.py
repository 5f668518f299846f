"""Regulated Pure Pursuit and the polyline it follows."""

from __future__ import annotations

import numpy as np
import pytest

from tsfmpc import TURTLEBOT3_BURGER, circle, feasible_path, simulate
from tsfmpc.controllers import RegulatedPurePursuit
from tsfmpc.polyline import Polyline, polyline_from_reference
from tsfmpc.studies.nav2 import HeldAtEnd


def _held(ref: object) -> HeldAtEnd:
    # the path's end held after t_max: the follower may arrive late
    return HeldAtEnd(ref)  # type: ignore[arg-type]


def test_projection_is_signed_and_searches_ahead() -> None:
    """Left of the path is positive; the window keeps a U-turn's legs apart."""
    path = Polyline(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 0.6], [0.0, 0.6]]))
    proj = path.project(np.array([[1.0, 0.1], [1.0, -0.2]]))
    np.testing.assert_allclose(proj.lateral, [0.1, -0.2], atol=1e-15)
    np.testing.assert_allclose(proj.s, [1.0, 1.0], atol=1e-15)
    # a robot at y = 0.35 is nearest the return leg, but one that has made
    # 1 m of progress along the way out is still on its first leg
    pt = np.array([[1.0, 0.35]])
    assert path.project(pt).s[0] > 2.6
    ahead = path.project(pt, s_from=[1.0], window=0.5)
    np.testing.assert_allclose(ahead.s, [1.0], atol=1e-15)
    np.testing.assert_allclose(ahead.lateral, [0.35], atol=1e-15)


def test_carrot_curvature_on_a_circle_is_one_over_r() -> None:
    """A robot on a circle, tangent to it: 2y/L^2 through any carrot on it is 1/R.

    The path's points lie on the circle, the carrot between two of them lies
    inside by at most the sagitta R (1 - cos(d / 2R)) = 3e-4 m (d = 0.05 m,
    R = 1 m), which moves 2y/L^2 by about 2 sagitta / L^2 < 1e-2 relative at
    L = 0.3 m.
    """
    ref = circle(radius=1.0, speed=0.2)
    ref_end = type("Ref", (), {"t_max": 20.0, "__call__": lambda s, t: ref(t)})()
    ctrl = RegulatedPurePursuit(
        0.05, max_linear_vel=0.2, regulated_linear_scaling_min_radius=0.5
    )
    ctrl.reset(ref_end)
    q = ref(2.0).q
    u = ctrl(0.0, q, ref(2.0))
    np.testing.assert_allclose(u[1] / u[0], 1.0, rtol=1e-2)


def test_rotates_in_place_when_the_path_is_behind() -> None:
    """A robot facing away from the path turns on the spot, towards it."""
    ref = feasible_path([[0, 0], [1, 0], [2, 0]], TURTLEBOT3_BURGER, accel_max=0.5)
    ctrl = RegulatedPurePursuit(0.05)
    ctrl.reset(ref)
    u = ctrl(0.0, np.array([0.0, 0.0, 2.5]), ref(0.0))  # facing back-left
    assert u[0] == 0.0
    assert u[1] < 0.0  # the carrot is to its right: turn clockwise
    # the first command of a rotation from rest is one acceleration step
    np.testing.assert_allclose(u[1], -3.2 * 0.05, rtol=1e-12)


def test_slows_on_the_approach_and_stops_at_the_goal() -> None:
    """Within 0.6 m of plan the speed scales with the distance; at the goal it stops."""
    ref = feasible_path([[0, 0], [1, 0], [2, 0]], TURTLEBOT3_BURGER, accel_max=0.5)
    ctrl = RegulatedPurePursuit(0.05, use_velocity_scaled_lookahead_dist=False)
    ctrl.reset(ref)
    u = ctrl(
        0.0, np.array([[0.5, 0.0, 0.0], [1.7, 0.0, 0.0], [1.9, 0.0, 0.0]]), ref(0.0)
    )
    np.testing.assert_allclose(u[0], [0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(u[1, 0], 0.5 * 0.3 / 0.6, rtol=1e-12)
    np.testing.assert_array_equal(u[2], [0.0, 0.0])  # within 0.25 m, heading aligned


def test_needs_a_path() -> None:
    """A follower without reset(reference) says what to do."""
    with pytest.raises(ValueError, match=r"reset\(reference\)"):
        RegulatedPurePursuit(0.05)(0.0, np.zeros(3), None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="`min_lookahead_dist` must be <="):
        RegulatedPurePursuit(0.05, min_lookahead_dist=1.0)
    with pytest.raises(TypeError, match="`use_rotate_to_heading` must be a bool"):
        RegulatedPurePursuit(0.05, use_rotate_to_heading=1)  # type: ignore[arg-type]


@pytest.mark.parametrize("offset", [0.3, -0.2])
def test_cross_track_error_converges_on_a_straight(offset: float) -> None:
    """From a lateral offset the cross-track error on a 4 m straight vanishes."""
    ref = feasible_path([[0, 0], [2, 0], [4, 0]], TURTLEBOT3_BURGER, accel_max=0.5)
    ctrl = RegulatedPurePursuit(0.05, max_linear_vel=0.2)
    ctrl.reset(ref)
    res = simulate(ctrl, _held(ref), [0.0, offset, 0.0], t_final=26.0, dt=0.01)  # type: ignore[arg-type]
    path = polyline_from_reference(ref)
    lateral = path.project(res.q[:, :2]).lateral
    assert abs(lateral[res.t > 12.0]).max() < 2e-3
    assert np.hypot(*(res.q[-1, :2] - path.goal)) <= 0.25


def test_batch_equals_single_robots() -> None:
    """A batch of robots gives each robot's own commands."""
    ref = feasible_path([[0, 0], [1, 0.5], [2, 0]], TURTLEBOT3_BURGER, accel_max=0.5)
    q = np.array([[0.1, 0.1, 0.2], [0.5, 0.0, -0.3], [0.0, -0.2, 2.0]])
    batch = RegulatedPurePursuit(0.05)
    batch.reset(ref)
    singles = [RegulatedPurePursuit(0.05) for _ in q]
    for s in singles:
        s.reset(ref)
    for _ in range(3):
        ub = batch(0.0, q, ref(0.0))
        for i, s in enumerate(singles):
            np.testing.assert_allclose(
                ub[i], s(0.0, q[i], ref(0.0)), rtol=0, atol=1e-15
            )
        q = q + 0.05 * np.stack(
            (ub[:, 0] * np.cos(q[:, 2]), ub[:, 0] * np.sin(q[:, 2]), ub[:, 1]), -1
        )


def test_a_lap_is_not_done_at_its_start() -> None:
    """On a path ending where it starts the goal counts only with 1 m of path left."""
    s = np.linspace(0.0, 2.0 * np.pi, 41)
    lap = np.stack((0.8 * np.sin(s), 0.8 * np.sin(s) * np.cos(s)), -1)
    ref = feasible_path(lap, TURTLEBOT3_BURGER, accel_max=0.5)
    ctrl = RegulatedPurePursuit(0.05)
    ctrl.reset(ref)
    u = ctrl(0.0, ref(0.0).q, ref(0.0))
    assert u[0] > 0.0 or u[1] != 0.0  # under way, not stopped at the goal
