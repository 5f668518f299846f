"""Path metrics: cross-track, heading to the tangent, lag, completion, length, jerk."""

from __future__ import annotations

import numpy as np
import pytest

from tsfmpc import TURTLEBOT3_BURGER, feasible_path, simulate
from tsfmpc.metrics import path_distance, path_errors, path_metrics
from tsfmpc.polyline import Polyline, polyline_from_reference


def _straight() -> object:
    return feasible_path([[0, 0], [1, 0], [2, 0]], TURTLEBOT3_BURGER, accel_max=0.5)


def _held(ref: object) -> object:
    def held(t: object) -> object:
        return ref(np.minimum(t, ref.t_max))  # type: ignore[attr-defined,operator]

    return held


def _constant(v: float, w: float = 0.0) -> object:
    def ctrl(t: float, q: np.ndarray, ref: object) -> np.ndarray:
        return np.broadcast_to([v, w], q.shape[:-1] + (2,)).copy()

    return ctrl


def test_a_robot_beside_a_straight() -> None:
    """Driving parallel 0.1 m to the left and 0.2 m to the right at 0.2 m/s for 9 s.

    Exact by construction: the cross-track errors are +0.1 and -0.2, the
    heading error 0, the length driven 1.8 m, the jerk of a constant command
    0. The first robot comes within 0.25 m of the goal (2, 0) at
    x = 2 - sqrt(0.25^2 - 0.1^2), t = 8.854 s; the second would at
    x = 2 - sqrt(0.25^2 - 0.2^2), t = 9.25 s, after the run's end.
    """
    ref = _straight()
    q0 = np.array([[0.0, 0.1, 0.0], [0.0, -0.2, 0.0]])
    res = simulate(_constant(0.2), _held(ref), q0, t_final=9.0, dt=0.01)  # type: ignore[arg-type]
    m = path_metrics(res, ref, t_start=0.0)
    np.testing.assert_allclose(m.rms_cross_track, [0.1, 0.2], atol=1e-12)
    np.testing.assert_allclose(m.max_cross_track, [0.1, 0.2], atol=1e-12)
    err = path_errors(res.q, ref)
    np.testing.assert_allclose(err.cross_track[-1], [0.1, -0.2], atol=1e-12)
    np.testing.assert_allclose(m.rms_heading, 0.0, atol=1e-12)
    np.testing.assert_allclose(m.path_length, 1.8, rtol=1e-12)
    np.testing.assert_allclose(m.rms_linear_jerk, 0.0, atol=1e-12)
    np.testing.assert_allclose(m.rms_angular_jerk, 0.0, atol=1e-12)
    # the first recorded time at or after 8.854 s (a 0.01 s record)
    np.testing.assert_allclose(m.time_to_complete[0], 8.86, atol=1e-9)
    assert np.isinf(m.time_to_complete[1])
    assert list(m.success) == [True, False]


def test_the_search_follows_a_u_turn() -> None:
    """A robot cutting a 0.6 m U-turn is measured against the turn, not the far leg."""
    path = Polyline(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.6], [0.0, 0.6]]))
    # out along the first leg, then straight up through the middle of the turn
    xs = np.linspace(0.0, 0.8, 17)
    ys = np.linspace(0.0, 0.6, 13)
    q = np.concatenate(
        (
            np.stack((xs, np.zeros_like(xs), np.zeros_like(xs)), -1),
            np.stack((np.full_like(ys, 0.8), ys, np.full_like(ys, np.pi / 2)), -1),
        )
    )
    err = path_errors(q, path)
    # at (0.8, 0.3) the turn's side (x = 1) is 0.2 m away: to its right
    k = 17 + 6
    np.testing.assert_allclose(err.cross_track[k, 0], 0.2, atol=1e-12)
    # and the first leg is not mistaken for the return at y = 0.6 (s > 1.6)
    assert err.s[16, 0] == pytest.approx(0.8)


def test_a_robot_that_backs_up_is_measured_beside_itself() -> None:
    """Forward 1 m at 0.1 m to the left of a straight, then back 0.5 m.

    The cross-track error is +0.1 all along and the arc length follows x
    back: a search held at the furthest point reached would give
    ``hypot(0.5, 0.1) = 0.51`` at the end.
    """
    # points every 5 cm, as polyline_from_reference makes them
    path = Polyline(np.stack((np.linspace(0.0, 2.0, 41), np.zeros(41)), -1))
    x = np.concatenate((np.linspace(0.0, 1.0, 21), np.linspace(0.95, 0.5, 10)))
    q = np.stack((x, np.full_like(x, 0.1), np.zeros_like(x)), -1)
    err = path_errors(q, path)
    np.testing.assert_allclose(err.cross_track[:, 0], 0.1, atol=1e-12)
    np.testing.assert_allclose(err.s[:, 0], x, atol=1e-12)


def test_the_path_is_never_further_than_the_timed_reference() -> None:
    """The distance to the path is at most the distance to its timed point.

    The reference point lies on the path to the polyline's chord sagitta,
    ``0.05^2 / (8 r)`` = 8.3e-4 m at the figure-eight's tightest radius
    (0.375 m, at ``t = pi/4``), so the
    cross-track error of every robot at every sample is bounded by its
    time-indexed distance. TS-FMPC at 20 Hz without its period oscillates
    and backs along the curve; 20 robots from random offsets.
    """
    from tsfmpc import TSFMPC, figure_eight

    ref = figure_eight()
    rng = np.random.default_rng(7)
    q0 = ref(0.0).q + rng.normal(scale=0.1, size=(20, 3))
    with pytest.warns(UserWarning, match="exceeds the largest stable period"):
        res = simulate(
            TSFMPC(h=0.1), ref, q0, t_final=8.0, dt=0.01, control_period=0.05
        )
    path = polyline_from_reference(ref, t_end=8.0)
    err = path_errors(res.q, path)
    distance = np.hypot(res.e[..., 0], res.e[..., 1])
    assert np.max(np.abs(err.cross_track) - distance) <= 1e-3
    # the whole path is never further than the stretch the search keeps to
    nearest = path_distance(res.q, path)
    assert np.all(nearest <= np.abs(err.cross_track) + 1e-12)
    assert np.max(nearest - distance) <= 1e-3


def _dense_u_turn() -> Polyline:
    """Return the 0.6 m U-turn with a point every 5 cm, as from a reference."""
    corners = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.6], [0.0, 0.6]])
    s = np.linspace(0.0, 2.6, 53)
    along = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(corners, axis=0).T))))
    return Polyline(np.stack([np.interp(s, along, corners[:, i]) for i in (0, 1)], -1))


def test_the_distance_to_the_whole_path_credits_the_far_leg() -> None:
    """Up a 0.6 m U-turn's mouth: the far leg is near, the search keeps the first.

    At (0.2, 0.5) the far leg is 0.1 m away but 2.4 m along the path, out of
    the search's reach; the first leg is 0.5 m away.
    """
    path = _dense_u_turn()
    ys = np.linspace(0.0, 0.5, 11)
    q = np.stack((np.full_like(ys, 0.2), ys, np.full_like(ys, np.pi / 2)), -1)
    np.testing.assert_allclose(path_distance(q, path)[-1, 0], 0.1, atol=1e-12)
    # beyond an end, on the line of the end segment: the distance to the end
    past = np.array([[1.5, 0.0, 0.0], [-0.2, 0.0, 0.0]])
    straight = Polyline(np.array([[0.0, 0.0], [1.0, 0.0]]))
    np.testing.assert_allclose(path_distance(past, straight)[:, 0], [0.5, 0.2])
    np.testing.assert_allclose(path_errors(q, path).cross_track[-1, 0], 0.5)


def test_lag_behind_the_timed_reference() -> None:
    """A robot at half the reference's cruise speed falls behind by the difference."""
    ref = _straight()
    res = simulate(_constant(0.05), _held(ref), [0.0, 0.0, 0.0], t_final=4.0, dt=0.01)  # type: ignore[arg-type]
    m = path_metrics(res, ref)
    path = polyline_from_reference(ref)
    s_ref = path_errors(res.q_ref, path).s[:, 0]
    expected = np.sqrt(np.mean((s_ref - 0.05 * res.t) ** 2))
    np.testing.assert_allclose(m.lag, expected, rtol=1e-9)
    assert m.lag[0] > 0.0


def test_stopped_robots_fail() -> None:
    """A robot the simulator stopped has no errors and did not succeed."""
    ref = _straight()

    def bad(t: float, q: np.ndarray, r: object) -> np.ndarray:
        u = np.tile([0.2, 0.0], (len(q), 1))
        if t > 1.0:
            u[1] = np.nan
        return u

    res = simulate(
        bad, _held(ref), np.zeros((2, 3)), t_final=2.0, dt=0.01, ignore_errors=True
    )  # type: ignore[arg-type]
    m = path_metrics(res, ref)
    assert not m.success[1]
    assert np.isnan(m.rms_cross_track[1])
    assert np.isfinite(m.rms_cross_track[0])


def test_refusals() -> None:
    """The path must be one; the window must hold samples."""
    ref = _straight()
    res = simulate(_constant(0.1), _held(ref), np.zeros(3), t_final=1.0, dt=0.01)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="`path` must be a Polyline"):
        path_metrics(res, 3.0)
    with pytest.raises(ValueError, match="`t_start` must leave samples"):
        path_metrics(res, ref, t_start=5.0)
    with pytest.raises(ValueError, match="`q` must have shape"):
        path_errors(np.zeros((4, 2)), ref)
