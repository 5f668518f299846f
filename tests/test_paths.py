"""Feasible paths: the speed profile within a robot's limits, and its reference."""

from __future__ import annotations

import numpy as np
import pytest

import tsfmpc
from tsfmpc import TURTLEBOT3_BURGER, ActuatorLimits, feasible_path

#: Ten waypoints: 1.5 m out, a hairpin of 0.3 m across, and back.
U_TURN = np.array(
    [
        [0.0, 0.0],
        [0.5, 0.0],
        [1.0, 0.0],
        [1.5, 0.0],
        [1.7, 0.05],
        [1.75, 0.15],
        [1.7, 0.25],
        [1.5, 0.3],
        [1.0, 0.3],
        [0.5, 0.3],
    ]
)


def _wheels(sample: tsfmpc.ReferenceSample, limits: ActuatorLimits) -> np.ndarray:
    half = 0.5 * limits.track
    return np.stack((sample.v + half * sample.omega, sample.v - half * sample.omega))


@pytest.mark.parametrize("headroom", [0.0, 0.1])
def test_u_turn_reference_keeps_every_limit(headroom: float) -> None:
    ref = feasible_path(U_TURN, TURTLEBOT3_BURGER, accel_max=0.5, headroom=headroom)
    t = np.linspace(0.0, ref.t_max, 100_001)  # 300x denser than the grid
    s = ref(t)
    lim = TURTLEBOT3_BURGER
    scale = 1.0 - headroom
    wheel = np.abs(_wheels(s, lim)).max() / lim.wheel_radius
    # the curvature is sampled at 7 points per 2 cm grid interval; between
    # them it can exceed the sampled maximum by O(h^2 kappa''): 1e-6 relative
    assert wheel <= scale * lim.wheel_speed_max * (1 + 1e-6)
    assert np.abs(s.omega).max() <= scale * lim.omega_max * (1 + 1e-6)
    assert s.v.max() <= scale * lim.v_max * (1 + 1e-9)
    assert s.v.min() >= 0.0
    dv = np.diff(s.v) / np.diff(t)
    assert np.abs(dv).max() <= 0.5 * (1 + 1e-6)
    # at rest at both ends, as asked, and the wheel limit is reached somewhere
    assert ref.evaluate_one(0.0).v == 0.0
    assert ref.evaluate_one(ref.t_max).v == pytest.approx(0.0, abs=1e-12)
    assert wheel >= 0.99 * scale * lim.wheel_speed_max


def test_nominal_speed_spline_of_the_same_waypoints_is_infeasible() -> None:
    # the reason for the profile: from_waypoints at a speed the robot has
    ref = tsfmpc.from_waypoints(U_TURN, speed=0.2)
    s = ref(np.linspace(0.0, ref.t_max, 20_001))
    lim = TURTLEBOT3_BURGER
    wheel = np.abs(_wheels(s, lim)).max() / lim.wheel_radius
    assert wheel > 1.5 * lim.wheel_speed_max


def test_reference_is_exactly_unicycle_consistent() -> None:
    ref = feasible_path(U_TURN, TURTLEBOT3_BURGER, accel_max=0.5)
    t = np.linspace(0.05, ref.t_max - 0.05, 2001)
    h = 1e-5
    s = ref(t)
    dq = (ref(t + h).q - ref(t - h).q) / (2 * h)
    # central differences: O(h^2) = 1e-10 truncation plus ~1e-11 round-off;
    # the heading rate kinks where the profile's acceleration switches, so a
    # difference straddling a grid node errs by O(h * jump) ~ 1e-6
    np.testing.assert_allclose(dq[:, 0], s.v * np.cos(s.q[:, 2]), atol=1e-9)
    np.testing.assert_allclose(dq[:, 1], s.v * np.sin(s.q[:, 2]), atol=1e-9)
    np.testing.assert_allclose(dq[:, 2], s.omega, atol=5e-6)


def test_arc_length_and_time_law() -> None:
    # a straight two-point path: length exact; trapezoid of 0.5 m/s^2 to 0.2 m/s
    lim = ActuatorLimits(v_max=0.2)
    ref = feasible_path([[0.0, 0.0], [2.0, 0.0]], lim, accel_max=0.5, headroom=0.0)
    assert ref.length == pytest.approx(2.0, rel=1e-12)
    ramp = 0.2 / 0.5  # s to reach v_max, over 0.04 m
    assert ref.t_max == pytest.approx(2 * ramp + (2.0 - 2 * 0.04) / 0.2, rel=1e-12)
    assert ref.evaluate_one(ramp / 2).x == pytest.approx(0.5 * 0.5 * (ramp / 2) ** 2)
    assert ref.evaluate_one(1.0).v == pytest.approx(0.2, rel=1e-12)


def test_float_path_equals_array_path() -> None:
    ref = feasible_path(U_TURN, TURTLEBOT3_BURGER, accel_max=0.5)
    t = np.linspace(-1.0, ref.t_max, 777)
    s = ref(t)
    points = np.array([ref.evaluate_one(x) for x in t])
    np.testing.assert_allclose(points[:, :2], s.q[:, :2], atol=1e-14)
    np.testing.assert_allclose(points[:, 2], s.q[:, 2], atol=1e-14)
    np.testing.assert_allclose(points[:, 3], s.v, atol=1e-15)
    np.testing.assert_allclose(points[:, 4], s.omega, atol=1e-13)


def test_tracked_within_limits_at_50_hz() -> None:
    ref = feasible_path(U_TURN, TURTLEBOT3_BURGER, accel_max=0.5)
    ts = 0.02
    t_final = round(np.floor(ref.t_max / ts) * ts, 6)
    res = tsfmpc.simulate(
        tsfmpc.TaylorMPC(h=0.2, period=ts),
        ref,
        ref(0.0).q,
        t_final=t_final,
        dt=0.002,
        control_period=ts,
        limits=TURTLEBOT3_BURGER,
    )
    # the limits never had to act, and the path was followed to 1e-4 m
    assert res.saturated_fraction == 0.0
    assert float(tsfmpc.summarize(res).max_position_error) < 1e-4


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"points": [[0, 0]]}, "n >= 2"),
        ({"points": [[0, 0], [0, 0], [1, 0]]}, "repeat consecutive"),
        ({"points": [[0, 0], [1, 0], [0, 0]]}, "reverses on itself"),
        ({"limits": ActuatorLimits(omega_max=1.0)}, "must bound the speed"),
        ({"accel_max": None}, "accel_max"),
        ({"accel_max": -1.0}, "accel_max"),
        ({"headroom": 1.0}, "headroom"),
        ({"v_start": 1.0}, "v_start"),
        ({"v_end": -0.1}, "v_end"),
        ({"limits": "turtlebot"}, "ActuatorLimits"),
    ],
)
def test_bad_arguments_are_named(kwargs: dict, match: str) -> None:
    args = {"points": U_TURN, "limits": TURTLEBOT3_BURGER, "accel_max": 0.5, **kwargs}
    with pytest.raises((ValueError, TypeError), match=match):
        feasible_path(**args)


def test_speed_bound_of_the_limits() -> None:
    lim = TURTLEBOT3_BURGER
    kappa = np.array([0.0, 1.0, 10.0, 1e3])
    wheel = lim.wheel_speed_max * lim.wheel_radius / (1 + 0.5 * lim.track * kappa)
    expected = np.minimum(
        np.minimum(0.22, lim.omega_max / np.maximum(kappa, 1e-300)), wheel
    )
    np.testing.assert_allclose(lim.speed_bound(kappa), expected, rtol=1e-15)
    assert np.isinf(ActuatorLimits(omega_max=1.0).speed_bound(0.0))


def test_end_of_path_is_enforced() -> None:
    ref = feasible_path(U_TURN, TURTLEBOT3_BURGER, accel_max=0.5)
    with pytest.raises(ValueError, match="t_max"):
        ref(ref.t_max + 1.0)
    with pytest.raises(ValueError, match="t_max"):
        ref.evaluate_one(ref.t_max + 1.0)
