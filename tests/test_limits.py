"""Actuator limits: every sample in bounds, curvature kept, counted honestly (C11)."""

import dataclasses

import numpy as np
import pytest

from tsfmpc import (
    TURTLEBOT3_BURGER,
    ActuatorLimits,
    TaylorMPC,
    figure_eight,
    simulate,
)

UNIT = ActuatorLimits(v_max=2.0, omega_max=1.5)
# above the figure-eight's feed-forward (6.7 m/s, 2 rad/s): active in the approach
LIMITS = ActuatorLimits(v_max=8.0, omega_max=6.0)


def run(limits, **kwargs):
    ctrl = TaylorMPC(h=0.1)
    res = simulate(
        ctrl,
        figure_eight(),
        [0.0, 2.0, np.pi / 4],
        t_final=6.0,
        dt=1e-2,
        limits=limits,
        **kwargs,
    )
    return ctrl, res


@pytest.mark.parametrize("mode", ["scale", "clip"])
def test_every_sample_is_within_the_bounds(mode):
    limits = dataclasses.replace(TURTLEBOT3_BURGER, mode=mode)
    with pytest.warns(UserWarning, match="actuator limits acted"):
        _, res = run(limits)  # 6.7 m/s asked of a 0.22 m/s robot
    v, w = res.u[:, 0], res.u[:, 1]
    assert np.all(np.abs(v) <= 0.22 + 1e-12)
    assert np.all(np.abs(w) <= 2.84 + 1e-12)
    wheels = (np.abs(v) + 0.08 * np.abs(w)) / 0.033
    assert np.all(wheels <= 0.22 / 0.033 + 1e-9)


def test_scale_mode_keeps_the_curvature_and_clip_mode_clips_each_axis(rng):
    u = rng.normal(size=(1000, 2)) * [3.0, 3.0]
    scaled, hit = UNIT.apply(u)
    ratio_before, ratio_after = u[:, 1] / u[:, 0], scaled[:, 1] / scaled[:, 0]
    np.testing.assert_allclose(ratio_after, ratio_before, rtol=1e-12)
    inside = (np.abs(u[:, 0]) <= 2.0) & (np.abs(u[:, 1]) <= 1.5)
    np.testing.assert_array_equal(hit, ~inside)
    np.testing.assert_array_equal(scaled[inside], u[inside])
    clipped, _ = dataclasses.replace(UNIT, mode="clip").apply(u)
    np.testing.assert_array_equal(clipped[:, 0], np.clip(u[:, 0], -2.0, 2.0))
    np.testing.assert_array_equal(clipped[:, 1], np.clip(u[:, 1], -1.5, 1.5))


def test_saturated_fraction_matches_an_independent_count():
    """Replay the static law on what it saw; count where the limits changed it."""
    ctrl, res = run(LIMITS)
    sample = res.reference[:-1]  # the reference at the control samples
    wanted = ctrl(0.0, res.q_measured, sample)
    count = np.any(np.abs(wanted - res.u) > 1e-12, axis=-1).sum()
    assert 0 < count < len(res.u)
    assert res.saturated_fraction == pytest.approx(count / len(res.u))
    assert res.metadata["limits"]["v_max"] == 8.0


def test_acceleration_limit_bounds_every_change():
    limits = ActuatorLimits(accel_max=(5.0, 20.0))
    with pytest.warns(UserWarning, match="actuator limits acted"):
        _, res = run(limits, control_period=0.02)
    du = np.abs(np.diff(res.u[::2], axis=0))  # one row per control sample
    assert du[:, 0].max() <= 5.0 * 0.02 + 1e-12
    assert du[:, 1].max() <= 20.0 * 0.02 + 1e-12


def test_no_limits_no_change():
    _, free = run(None)
    _, loose = run(ActuatorLimits(v_max=1e3, omega_max=1e3))
    np.testing.assert_array_equal(free.u, loose.u)
    assert loose.saturated_fraction == 0.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"v_max": -1.0}, "v_max"),
        ({"mode": "soft"}, "mode"),
        ({"wheel_speed_max": 5.0}, "wheel_radius"),
        ({"accel_max": (1.0,)}, "accel_max"),
        ({"accel_max": (1.0, 0.0)}, "accel_max"),
    ],
)
def test_bad_limits_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ActuatorLimits(**kwargs)


def test_simulate_refuses_other_limit_objects():
    with pytest.raises(TypeError, match="limits"):
        run({"v_max": 1.0})
