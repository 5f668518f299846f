"""Workloads refused before any work, and the end of a time domain under round-off."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tsfmpc
from tsfmpc._workload import END_ROUNDOFF, check_count, past_end, record_stride
from tsfmpc.controllers.base import MAX_PASSES
from tsfmpc.montecarlo import monte_carlo


@pytest.mark.parametrize(
    "kwargs", [{"dt": 1e-300, "t_final": 1.0}, {"dt": 0.01, "t_final": 1e300}]
)
def test_monte_carlo_refuses_a_grid_no_run_finishes(kwargs) -> None:
    # the red team's hang: a divisor search over 1e300 steps before simulate's
    # own refusal (this test would time out without the front-door check)
    with pytest.raises(ValueError, match=r"`t_final` / `dt` = 1e\+30\d steps"):
        monte_carlo(
            tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle(), np.zeros((2, 3)), **kwargs
        )


@pytest.mark.parametrize("passes", [10**7, 10**400, MAX_PASSES + 1, -1])
def test_max_stable_ratio_refuses_passes_beyond_taylor_mpc(passes) -> None:
    with pytest.raises(ValueError, match=r"`passes` must be an int in \[0, 100\]"):
        tsfmpc.max_stable_ratio(3.5, passes=passes)
    with pytest.raises(TypeError, match="`passes`"):
        tsfmpc.max_stable_ratio(3.5, passes=1.0)


def test_the_stability_bound_and_the_controller_share_the_passes_bound() -> None:
    assert MAX_PASSES == 100  # the literal in controllers/stability.py
    with pytest.raises(ValueError, match="passes"):
        tsfmpc.TaylorMPC(h=0.1, period=0.05, passes=MAX_PASSES + 1)


def test_record_stride_is_the_largest_divisor_without_a_walk() -> None:
    rng = np.random.default_rng(0)
    for n in [
        1,
        2,
        199,
        200,
        201,
        400,
        12345,
        99991,
        510510,
        *rng.integers(1, 10**6, 200),
    ]:
        wanted = max(1, int(n) // 200)
        brute = next(d for d in range(wanted, 0, -1) if n % d == 0)
        assert record_stride(int(n), 200) == brute
    assert record_stride(10**10 + 19, 200) >= 1  # a large n is O(sqrt n)


def test_check_count_names_the_argument() -> None:
    assert check_count(np.int64(3), "n", 0, 5, "why") == 3
    with pytest.raises(TypeError, match="`n`"):
        check_count(True, "n", 0, 5, "why")
    with pytest.raises(
        ValueError, match=r"`n` must be an int in \[0, 5\] \(why\), got 6"
    ):
        check_count(6, "n", 0, 5, "why")


def test_end_of_a_time_domain_allows_round_off_only() -> None:
    assert not past_end(190 * 0.02, 3.8)  # 3.8000000000000003
    assert past_end(3.8 + 1e-9, 3.8)
    assert not past_end(1.0 + END_ROUNDOFF, 1.0)
    assert past_end(math.nextafter(1.0 + END_ROUNDOFF, 2.0), 1.0)


def test_a_path_run_to_its_end_on_a_rounded_grid() -> None:
    # `tsfmpc track` on a valid 3.8 s path at 50 Hz: 190 periods of 0.02 s end
    # at 3.8000000000000003, which the reference used to refuse
    timed = tsfmpc.from_timed_points(
        [0.0, 1.9, 3.8], [[0.0, 0.0], [1.0, 0.0], [2.0, 0.1]], name="bag_path"
    )
    period = 0.02
    n = math.floor(timed.t_max / period + 1e-9)
    assert n * period > timed.t_max  # the round-off of the reproducer
    res = tsfmpc.simulate(
        tsfmpc.TaylorMPC(h=0.2, period=period),
        timed,
        timed(0.0).q,
        t_final=n * period,
        dt=period / 10,
        control_period=period,
    )
    assert res.success
    with pytest.raises(ValueError, match="t_max"):
        timed(timed.t_max + 1e-9)
    path = tsfmpc.feasible_path(
        [[0, 0], [1, 0], [1, 1]], tsfmpc.TURTLEBOT3_BURGER, accel_max=0.5
    )
    late = path.t_max * (1 + 4e-16)
    assert path(late).v == path(path.t_max).v
    assert path.evaluate_one(late) == path.evaluate_one(path.t_max)
    with pytest.raises(ValueError, match="t_max"):
        path.evaluate_one(path.t_max + 1e-9)


def test_track_bag_runs_a_3_8_s_path_to_its_end(tmp_path) -> None:
    # the red team's `tsfmpc track BAG` case, end to end through the bags
    pytest.importorskip("rosbags")
    from tsfmpc.bags import StampedPoses, track_bag, write_bag

    t = np.linspace(0.0, 3.8, 20)
    poses = np.stack((0.2 * t, 0.05 * np.sin(t), np.zeros_like(t)), -1)
    poses[:, 2] = np.arctan2(np.gradient(poses[:, 1]), np.gradient(poses[:, 0]))
    stamps = np.round(t * 1e9).astype(np.int64)
    write_bag(tmp_path / "in", path=StampedPoses(stamps, poses, "odom"))
    with pytest.warns(UserWarning, match="/odom"):  # a path alone, no odometry
        result = track_bag(tmp_path / "in", tmp_path / "out", tsfmpc.TaylorMPC(h=0.2))
    assert result.t[-1] == 190 * 0.02  # 3.8000000000000003: the path's end
    assert result.success
