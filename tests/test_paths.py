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
    # the curvature is bounded above on every interval; the Hermite map's
    # speed ratio is sampled at 17 points per interval: between them it can
    # exceed the sampled maximum by O(h^2 rho''), 1e-6 relative is ample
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


def _worst_ratio(ref, limits: ActuatorLimits, headroom: float) -> float:
    """Return max |v|, |omega|, |wheel| over their bounds (64 points an interval)."""
    fractions = np.linspace(0.0, 1.0, 64)
    t = (ref.grid_t[:-1, None] + np.diff(ref.grid_t)[:, None] * fractions).ravel()
    s = ref(np.minimum(t, ref.t_max))
    scale = 1.0 - headroom
    wheel = np.abs(_wheels(s, limits)).max() / limits.wheel_radius
    return max(
        np.abs(s.v).max() / (scale * limits.v_max),
        np.abs(s.omega).max() / (scale * limits.omega_max),
        wheel / (scale * limits.wheel_speed_max),
    )


def _feasible_or_cusp(points, **kwargs):
    """Return the path, or None where it is refused as a cusp."""
    try:
        return feasible_path(points, TURTLEBOT3_BURGER, accel_max=0.5, **kwargs)
    except ValueError as exc:
        if "cusp" not in str(exc):
            raise
        return None


@pytest.mark.parametrize(
    ("points", "kwargs"),
    [
        # the red team's: |omega| up to 152 rad/s against 2.84 (a near-cusp)
        ([[0, 0], [1, 0], [2, 0.001], [1, 0]], {}),
        # the exact cusp: v = 0.239 against 0.147 at this spacing
        ([[0, 0], [1, 0], [2, 0], [1, 0]], {"headroom": 0.33, "spacing": 0.0756}),
        # tight turns that are drivable, a coarse and a fine grid
        ([[0, 0], [1, 0], [2, 0.05], [1, 0.1]], {}),
        ([[0, 0], [1, 0], [1.1, 0.3], [0, 0.3]], {"headroom": 0.0}),
        ([[0, 0], [1, 0], [2, 0.2], [1, 0.05]], {"spacing": 0.3}),
    ],
)
def test_every_limit_holds_densely_or_the_path_is_refused(points, kwargs) -> None:
    ref = _feasible_or_cusp(points, **kwargs)
    if ref is None:
        return
    # 64 points per interval (about 9x denser than the bound's samples);
    # the 1e-6 of test_u_turn_reference_keeps_every_limit
    worst = _worst_ratio(ref, TURTLEBOT3_BURGER, kwargs.get("headroom", 0.1))
    assert worst <= 1.0 + 1e-6


def test_random_waypoints_keep_every_limit_densely() -> None:
    rng = np.random.default_rng(1)
    for _ in range(10):
        points = np.cumsum(rng.normal(size=(int(rng.integers(3, 8)), 2)), axis=0)
        headroom = float(rng.uniform(0.0, 0.5))
        spacing = float(rng.choice([0.01, 0.05, 0.5]))
        ref = _feasible_or_cusp(points, headroom=headroom, spacing=spacing)
        if ref is not None:
            assert _worst_ratio(ref, TURTLEBOT3_BURGER, headroom) <= 1.0 + 1e-6


def test_exact_cusps_are_refused() -> None:
    for points in (
        [[0, 0], [1, 0], [2, 0], [1, 0]],
        [[0, 0], [1, 0], [2, 0.001], [1, 0]],
    ):
        with pytest.raises(ValueError, match="cusp"):
            feasible_path(points, TURTLEBOT3_BURGER, accel_max=0.5)


def test_a_spacing_that_would_exhaust_memory_is_refused_up_front() -> None:
    with pytest.raises(ValueError, match=r"`spacing` = 1e-07 m makes 3\.14e\+07"):
        feasible_path(U_TURN, TURTLEBOT3_BURGER, accel_max=0.5, spacing=1e-7)
    many = np.stack((np.arange(30_000.0), np.zeros(30_000)), -1)
    with pytest.raises(ValueError, match="waypoints"):
        feasible_path(many, TURTLEBOT3_BURGER, accel_max=0.5)
