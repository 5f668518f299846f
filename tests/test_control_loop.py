"""ControlLoop: a robot's loop around the same controllers as simulate."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tsfmpc
from tsfmpc import ActuatorLimits, ControlLoop, LoopStatus
from tsfmpc.simulation.plant import rk4_step

TS, DT = 0.02, 0.002  # 50 Hz control, plant integrated at 500 Hz
# they act on 2.5-3 % of the commands of test_same_trajectory_as_simulate
LIMITS = ActuatorLimits(v_max=8.0, omega_max=10.0, accel_max=(100.0, 300.0))


def _drive(loop, q0, times, *, rng=None, drop=0.0, jitter=0.0):
    """Drive a simulated robot: poses measured at `times` (+ jitter), some dropped.

    Returns the true poses at `times` and the statuses. The command is held
    until the next step; the plant is RK4 at DT.
    """
    q = tuple(np.asarray(q0, dtype=float).tolist())
    t_now, u = times[0], (0.0, 0.0)
    poses, statuses = [], []
    last_stamp, last_pose = None, None
    for k, t_tick in enumerate(times):
        # integrate from the last tick to this one, with the held command
        while t_now < t_tick - 1e-12:
            step = min(DT, t_tick - t_now)
            q = _rk4_held(q, u, step)
            t_now += step
        poses.append(q)
        stamp = t_tick + (rng.uniform(-jitter, jitter) if jitter else 0.0)
        if k == 0 or rng is None or rng.uniform() >= drop:
            last_stamp, last_pose = stamp, q
        v, w, status = loop.step(last_stamp, last_pose, now=t_tick)
        u = (v, w)
        statuses.append(status)
    return np.array(poses), statuses


def _rk4_held(q, u, dt):
    """One RK4 step of the unicycle under a held input, on floats.

    The heading rate is constant, so the stages sit at ``th``, ``th + w dt/2``
    (twice) and ``th + w dt``: RK4 is ``x + dt v (cos th0 + 4 cos th_mid +
    cos th1) / 6`` (checked against the generic ``rk4_step`` below).
    """
    (x, y, th), (v, w) = q, u
    mid, end = th + 0.5 * dt * w, th + dt * w
    g = dt * v / 6.0
    x += g * (math.cos(th) + 4.0 * math.cos(mid) + math.cos(end))
    y += g * (math.sin(th) + 4.0 * math.sin(mid) + math.sin(end))
    return x, y, end


def test_the_test_plant_is_rk4() -> None:
    q, u = (0.3, -0.2, 2.0), (0.7, -1.3)
    expected = rk4_step(tsfmpc.unicycle, 0.0, np.array(q), np.array(u), DT)
    np.testing.assert_allclose(_rk4_held(q, u, DT), expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    "controller",
    [
        tsfmpc.TaylorMPC(h=0.1, period=TS),
        tsfmpc.TaylorMPC(h=0.1),
        tsfmpc.TSFMPC(h=0.1, period=TS),
        tsfmpc.Kanayama(period=TS),
        tsfmpc.MidSample(tsfmpc.Kanayama(), period=TS),  # no float path: its call
    ],
    ids=repr,
)
def test_same_trajectory_as_simulate(controller) -> None:
    ref = tsfmpc.figure_eight()
    q0 = np.array([0.1, -0.1, 1.0])
    sim = tsfmpc.simulate(
        controller, ref, q0, t_final=4.0, dt=DT, control_period=TS, limits=LIMITS
    )
    loop = ControlLoop(controller, ref, limits=LIMITS, t0=0.0)
    times = np.arange(201) * TS
    poses, statuses = _drive(loop, q0, times)
    assert all(s is LoopStatus.OK for s in statuses)
    hold = round(TS / DT)
    # the same arithmetic but for the reference's float path (equal to it to
    # round-off) and the times k*Ts against (k*hold)*dt: 1e-12 m over 4 s
    np.testing.assert_allclose(poses, sim.q[::hold][: len(poses)], rtol=0, atol=1e-12)
    record = loop.to_result()
    assert record.u.shape == (200, 2)
    # the commands: the poses' round-off times the law's gains (~1/h^2 = 100
    # here) and the command's own size (up to 8 m/s): 1.2e-13 measured
    np.testing.assert_allclose(record.u, sim.u[::hold][:200], rtol=0, atol=1e-11)


def test_dropped_poses_and_jitter_keep_a_bounded_error() -> None:
    # a TurtleBot-scale figure-eight (<= 0.18 m/s) under its limits, 40 s
    ref = tsfmpc.figure_eight(amplitude=1.0, period=80.0)
    controller = tsfmpc.TaylorMPC(h=0.2, period=TS)
    times = np.arange(2001) * TS
    for seed in range(10):
        rng = np.random.default_rng(seed)
        loop = ControlLoop(controller, ref, limits=tsfmpc.TURTLEBOT3_BURGER, t0=0.0)
        poses, statuses = _drive(
            loop, ref(0.0).q, times, rng=rng, drop=0.2, jitter=5e-3
        )
        # the drops were there; five in a row (p = 3e-4 a tick) go stale
        missed = sum(s in (LoopStatus.HELD, LoopStatus.STALE) for s in statuses)
        assert 0.15 < missed / len(statuses) < 0.25
        assert set(statuses) <= {LoopStatus.OK, LoopStatus.HELD, LoopStatus.STALE}
        e = tsfmpc.tracking_error(poses, ref(times).q)
        worst = np.hypot(e[:, 0], e[:, 1]).max()
        if LoopStatus.STALE in statuses:
            # a stop lasts at most timeout + Ts = 0.12 s: at most 0.22 m/s * 0.12 s
            # = 2.6 cm behind (measured: 1.1 cm, seed 3)
            assert worst < 0.03
        else:
            # held commands and jittered stamps alone: measured 0.30-0.46 mm
            # (1e-6 m without them)
            assert worst < 1e-3


def test_zero_command_within_one_step_of_a_stale_pose() -> None:
    ref = tsfmpc.circle()
    loop = ControlLoop(tsfmpc.TaylorMPC(h=0.1), ref, timeout=0.1, t0=0.0)
    pose = ref(0.0).q + [0.05, 0.0, 0.0]
    assert loop.step(0.0, pose).status is LoopStatus.OK
    commands = [loop.step(0.0, pose, now=k * TS) for k in range(1, 10)]
    stale_from = next(k for k, c in enumerate(commands, 1) if k * TS > 0.1 + 1e-12)
    for k, c in enumerate(commands, 1):
        if k < stale_from:
            assert c.status is LoopStatus.HELD
            assert c.v != 0.0
        else:
            assert (c.v, c.omega, c.status) == (0.0, 0.0, LoopStatus.STALE)
    # a fresh pose resumes
    assert loop.step(0.2, ref(0.2).q, now=0.2).status is LoopStatus.OK


def test_refusals_have_a_status_and_never_raise() -> None:
    ref = tsfmpc.circle()
    loop = ControlLoop(tsfmpc.TaylorMPC(h=0.1), ref, max_jump=0.5)
    q = ref(0.0).q
    assert loop.step(10.0, q).status is LoopStatus.OK  # t0 = 10 s: reference time 0
    assert loop.step(9.99, q, now=10.02).status is LoopStatus.OUT_OF_ORDER
    assert loop.step(10.04, q + [1.0, 0, 0]).status is LoopStatus.JUMP
    assert loop.step(10.06, q + [1.0, 0, 0]).status is LoopStatus.OK  # the new start
    for bad in ([np.nan, 0, 0], [0, 0], "pose", None, [0, 0, np.inf]):
        v, w, status = loop.step(10.08, bad)
        assert (v, w, status) == (0.0, 0.0, LoopStatus.INVALID)
    assert loop.step(math.nan, q).status is LoopStatus.INVALID
    assert loop.step(10.1, q + [1.0, 0, 0]).status is LoopStatus.OK
    # the record keeps the steps with a new valid pose: 10, 10.04, 10.06, 10.1
    np.testing.assert_allclose(loop.to_result().t, [0.0, 0.04, 0.06, 0.1], atol=1e-12)
    huge = ControlLoop(tsfmpc.TaylorMPC(h=0.1), ref, max_jump=None)
    assert huge.step(0.0, [1e308, -1e308, 0.0]).status is LoopStatus.FAULT
    assert "non-finite" in huge.last_error


def test_end_of_the_reference_stops_the_robot() -> None:
    ref = tsfmpc.feasible_path(
        [[0, 0], [1, 0], [2, 0.5]], tsfmpc.TURTLEBOT3_BURGER, accel_max=0.5
    )
    loop = ControlLoop(tsfmpc.TaylorMPC(h=0.2, period=TS), ref, t0=0.0)
    # the controller sees the reference a half period ahead, held at t_max
    assert loop.step(ref.t_max - 0.001, ref(ref.t_max).q).status is LoopStatus.OK
    assert loop.step(ref.t_max, ref(ref.t_max).q) == (0.0, 0.0, LoopStatus.FINISHED)


def test_log_is_a_ring_buffer_and_a_record() -> None:
    ref = tsfmpc.circle()
    loop = ControlLoop(tsfmpc.TaylorMPC(h=0.1), ref, log_size=50, t0=0.0)
    times = np.arange(120) * TS
    _drive(loop, ref(0.0).q + [0.1, 0, 0], times)
    log = loop.log
    assert log.now.shape == (50,)
    assert log.pose.shape == (50, 3)
    np.testing.assert_array_equal(log.now, times[-50:])
    record = loop.to_result()
    assert record.t.shape == (50,)
    assert record.u.shape == (49, 2)
    metrics = tsfmpc.summarize(record)
    e = tsfmpc.tracking_error(log.pose, ref(times[-50:]).q)
    assert float(metrics.rmse_position) == pytest.approx(
        np.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2)), rel=1e-12
    )
    with pytest.raises(ValueError, match="at least two"):
        ControlLoop(tsfmpc.TaylorMPC(h=0.1), ref).to_result()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"timeout": 0.0}, "timeout"),
        ({"max_jump": -1.0}, "max_jump"),
        ({"log_size": 0}, "log_size"),
        ({"t0": math.nan}, "t0"),
        ({"limits": (1.0, 2.0)}, "limits"),
    ],
)
def test_bad_construction_is_named(kwargs: dict, match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        ControlLoop(tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle(), **kwargs)


def test_limits_float_path_equals_array_path() -> None:
    rng = np.random.default_rng(7)
    cases = [
        tsfmpc.TURTLEBOT3_BURGER,
        ActuatorLimits(v_max=1, omega_max=2, mode="clip", accel_max=(1, 3)),
        ActuatorLimits(
            v_max=1, wheel_speed_max=10, wheel_radius=0.05, track=0.3, mode="clip"
        ),
        ActuatorLimits(v_max=0.5, omega_max=1.0, accel_max=(0.5, 1.0)),
    ]
    for limits in cases:
        for _ in range(500):
            u, previous = rng.normal(scale=2.0, size=2), rng.normal(size=2)
            array, hit = limits.apply(u, previous, TS)
            v, w, hit_one = limits.apply_one(*u.tolist(), tuple(previous.tolist()), TS)
            np.testing.assert_allclose((v, w), array, rtol=1e-15, atol=1e-15)
            assert hit_one == bool(hit)


@pytest.mark.parametrize(
    "reference",
    [
        tsfmpc.figure_eight(),
        tsfmpc.limacon(),
        tsfmpc.circle(clockwise=True),
        tsfmpc.line(heading=0.3),
        tsfmpc.spin(rate=-0.4),
        tsfmpc.from_waypoints([[0, 0], [1, 0], [2, 1], [1, 2]], speed=0.5),
        tsfmpc.from_curve(lambda t: np.stack((t, np.sin(t)), -1)),
    ],
    ids=lambda r: r.name,
)
def test_reference_float_path_equals_array_path(reference) -> None:
    t = np.linspace(0.0, 2.5, 101)
    s = reference(t)
    points = np.array([reference.evaluate_one(x) for x in t])
    np.testing.assert_allclose(points[:, :3], s.q, rtol=0, atol=1e-13)
    np.testing.assert_allclose(points[:, 3], s.v, rtol=0, atol=1e-13)
    np.testing.assert_allclose(points[:, 4], s.omega, rtol=0, atol=1e-12)
    assert isinstance(reference, tsfmpc.EvaluatesOne)


def test_controller_float_path_equals_its_call() -> None:
    rng = np.random.default_rng(3)
    ref = tsfmpc.figure_eight()
    for controller in (
        tsfmpc.TaylorMPC(h=0.1, period=TS),
        tsfmpc.TSFMPC(h=0.1),
        tsfmpc.LQRTracker(),
        tsfmpc.LookaheadTaylorMPC(h=0.2),
    ):
        for t in rng.uniform(0, 6, 50):
            point = ref.evaluate_one(t)
            pose = (np.array(point[:3]) + rng.normal(scale=0.3, size=3)).tolist()
            u = controller(t, np.array(pose), ref(t))
            np.testing.assert_allclose(
                controller.evaluate_one(t, tuple(pose), point),
                u,
                rtol=1e-14,
                atol=1e-14,
            )


def test_one_bad_stamp_does_not_hide_the_record() -> None:
    ref = tsfmpc.circle()
    loop = ControlLoop(tsfmpc.TaylorMPC(h=0.1), ref, t0=0.0)
    for k in range(3):
        loop.step(k * TS, ref(k * TS).q)
    assert loop.step(math.inf, ref(0.0).q).status is LoopStatus.INVALID
    assert loop.step(10.0, (math.nan, 0.0, 0.0)).status is LoopStatus.INVALID
    for k in range(3, 6):
        loop.step(k * TS, ref(k * TS).q)
    np.testing.assert_allclose(loop.to_result().t, np.arange(6) * TS, atol=1e-15)


def test_a_clock_that_goes_back_holds_the_command() -> None:
    ref = tsfmpc.line(speed=0.5)
    limits = ActuatorLimits(v_max=2.0, accel_max=(1.0, 1.0))
    loop = ControlLoop(tsfmpc.TaylorMPC(h=0.1), ref, limits=limits, t0=0.0)
    first = loop.step(0.02, ref(0.02).q, now=0.10)
    back = loop.step(0.04, ref(0.04).q, now=0.05)  # the clock stepped back
    assert back.status is LoopStatus.OUT_OF_ORDER
    assert (back.v, back.omega) == (first.v, first.omega)
    with pytest.raises(ValueError, match="period"):
        limits.apply_one(1.0, 0.0, (0.0, 0.0), -0.01)


def test_a_failing_controller_is_a_fault_not_a_crash() -> None:
    def broken(t, q, ref):
        raise RuntimeError("solver died")

    loop = ControlLoop(broken, tsfmpc.circle())
    assert loop.step(0.0, (1.0, 0.0, 1.6)) == (0.0, 0.0, LoopStatus.FAULT)
    assert loop.last_error == "RuntimeError: solver died"


def test_time_origin_is_the_first_pose_stamp() -> None:
    ref = tsfmpc.circle()
    loop = ControlLoop(tsfmpc.TaylorMPC(h=0.1), ref)
    loop.step(5.0, ref(0.0).q, now=5.05)  # 50 ms of latency
    assert loop.t0 == 5.0  # not 5.05: the reference is not evaluated at -0.05 s
    loop.step(5.02, ref(0.02).q, now=5.07)
    np.testing.assert_allclose(loop.to_result().t, [0.0, 0.02], atol=1e-12)


def test_a_glitch_stops_once_and_a_relocalisation_is_followed() -> None:
    ref = tsfmpc.line(speed=0.5)
    q = ref(0.0).q
    glitch = ControlLoop(tsfmpc.TaylorMPC(h=0.1), ref, t0=0.0, max_jump=0.5)
    poses = [q, q, q + [3.0, 0, 0], q, q]
    statuses = [glitch.step(k * TS, p).status for k, p in enumerate(poses)]
    assert statuses == ["OK", "OK", "JUMP", "OK", "OK"]
    moved = ControlLoop(tsfmpc.TaylorMPC(h=0.1), ref, t0=0.0, max_jump=0.5)
    poses = [q, q, q + [3.0, 0, 0], q + [3.01, 0, 0], q + [3.02, 0, 0]]
    statuses = [moved.step(k * TS, p).status for k, p in enumerate(poses)]
    assert statuses == ["OK", "OK", "JUMP", "OK", "OK"]
    # a third kind: far from both the last good pose and the first jump
    again = ControlLoop(tsfmpc.TaylorMPC(h=0.1), ref, t0=0.0, max_jump=0.5)
    poses = [q, q + [3.0, 0, 0], q + [6.0, 0, 0], q + [6.01, 0, 0]]
    statuses = [again.step(k * TS, p).status for k, p in enumerate(poses)]
    assert statuses == ["OK", "JUMP", "JUMP", "OK"]


def _fed(loop, steps):
    """Return the statuses of `steps`: (stamp, now or None) at a fixed pose."""
    q = loop.reference(0.0).q
    return [str(loop.step(stamp, q, now=now).status) for stamp, now in steps]


@pytest.mark.parametrize("with_clock", [True, False])
def test_a_pose_stamped_ahead_of_the_clock_is_invalid_and_forgotten(with_clock):
    # the red team's reproducer: stamp 5 s while the clock is at 0.04 s; the
    # loop used to accept it and then hold its command (48 m/s) forever
    loop = ControlLoop(tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle(), t0=0.0)
    clock = (lambda t: t) if with_clock else (lambda t: None)
    steps = [(k * TS, clock(k * TS)) for k in range(3)]
    steps += [(5.0, clock(0.04))]
    steps += [(k * TS, clock(k * TS)) for k in range(3, 8)]
    statuses = _fed(loop, steps)
    assert statuses[:3] == ["OK"] * 3
    assert statuses[3] == "INVALID"
    assert "ahead" in loop.last_error
    assert statuses[4:] == ["OK"] * 5  # tracked again at once
    assert np.all(np.abs(loop.log.command) < 2.0)


def test_a_pose_within_timeout_ahead_of_the_clock_is_clock_skew():
    loop = ControlLoop(tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle(), t0=0.0)
    assert _fed(loop, [(0.0, 0.0), (0.03, 0.02), (0.2, 0.04)]) == [
        "OK",
        "OK",
        "INVALID",
    ]


def test_without_a_clock_a_gap_is_followed_after_one_refusal():
    # no `now`: a jump of the stamps is refused once; a second stamp continuing
    # it (a gap in the poses, a restart) is followed
    loop = ControlLoop(tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle(), t0=0.0)
    steps = [(0.0, None), (0.02, None), (3.0, None), (3.02, None), (3.04, None)]
    assert _fed(loop, steps) == ["OK", "OK", "INVALID", "OK", "OK"]
    # and a time base that went back (a replayed bag): held once, then followed
    back = ControlLoop(tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle(), t0=0.0)
    steps = [(2.0, None), (2.02, None), (0.0, None), (0.02, None), (0.04, None)]
    assert _fed(back, steps) == ["OK", "OK", "OUT_OF_ORDER", "OK", "OK"]


def test_a_clock_glitch_ahead_recovers_within_one_timeout():
    loop = ControlLoop(tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle(), t0=0.0)
    steps = [(0.0, 0.0), (0.02, 0.02), (5.0, 5.0)]  # pose and clock both wrong
    steps += [(k * TS, k * TS) for k in range(2, 9)]
    statuses = _fed(loop, steps)
    assert statuses[2] == "OK"  # the clock said so
    recovered = statuses.index("OK", 3)
    assert (recovered - 3) * TS <= loop.timeout
    assert all(s in ("OK", "OUT_OF_ORDER", "STALE") for s in statuses[3:])
    assert statuses[recovered:] == ["OK"] * (len(statuses) - recovered)


@pytest.mark.parametrize(
    "bad",
    [10**400, -(10**400), "1.0", object(), 1 + 2j, True, [0.0], np.zeros((3, 1))],
    ids=repr,
)
def test_step_never_raises(bad):
    loop = ControlLoop(tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle(), t0=0.0)
    q = loop.reference(0.0).q
    for args in ((bad, q), (0.0, bad), (0.0, [0.0, bad, 0.0]), (0.0, q, bad)):
        assert loop.step(*args).status is LoopStatus.INVALID, args
    assert loop.step(0.02, q).status is LoopStatus.OK


def test_without_limits_a_relocalisation_cannot_command_absurd_speeds():
    # 1e12 m away: the law asks e / h = 1e13 m/s; the default guard bounds it
    loop = ControlLoop(tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle(), t0=0.0)
    q = loop.reference(0.0).q
    far = q + [1e12, 0.0, 0.0]
    statuses = _fed(loop, [(0.0, None)])
    statuses += [str(loop.step(k * TS, far).status) for k in (1, 2, 3)]
    assert statuses == ["OK", "JUMP", "OK", "OK"]
    limits = tsfmpc.control_loop.DEFAULT_LIMITS
    assert loop.limits is limits
    assert np.abs(loop.log.command[:, 0]).max() == pytest.approx(limits.v_max)
    assert np.abs(loop.log.command[:, 1]).max() <= limits.omega_max
    assert loop.log.saturated[-1]
    # ActuatorLimits() (no bound) turns the guard off
    free = ControlLoop(
        tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle(), limits=ActuatorLimits(), t0=0.0
    )
    free.step(0.0, q + [50.0, 0.0, 0.0])
    assert abs(free.log.command[0, 0]) > 100.0


def test_limits_refuse_non_finite_commands():
    limits = ActuatorLimits(v_max=1, omega_max=1)
    for v, w in ((math.inf, 0.0), (0.0, math.nan), (10**400, 0.0)):
        with pytest.raises(ValueError, match=r"`v`|`omega`"):
            limits.apply_one(v, w)
    with pytest.raises(ValueError, match="`u`"):
        limits.apply(np.array([math.inf, 0.0]))
    with pytest.raises(TypeError, match="`curvature`"):
        tsfmpc.TURTLEBOT3_BURGER.speed_bound(None)
    with pytest.raises(ValueError, match="`curvature`"):
        tsfmpc.TURTLEBOT3_BURGER.speed_bound(math.nan)


def _state(loop: ControlLoop) -> str:
    """Return a loop's own state (what the next step reads), NaNs comparable."""
    skip = ("_log", "_one", "_law", "controller", "reference")
    return repr({k: v for k, v in vars(loop).items() if k not in skip})


@pytest.mark.parametrize(
    ("reference", "t0", "max_jump"),
    [
        (tsfmpc.circle(radius=1.0, speed=0.3), None, 1.0),
        (tsfmpc.circle(radius=1.0, speed=0.3), 0.5, None),
        (tsfmpc.from_waypoints([[1, 0], [1, 1], [0, 1.5]], speed=0.3), None, 0.5),
    ],
    ids=["circle", "t0-no-jump-check", "path-with-an-end"],
)
def test_the_fast_step_is_the_checked_step(reference, t0, max_jump) -> None:
    """A driver's usual call takes a shorter path, with the same results.

    That call is a float stamp, a tuple of floats and no clock. Fed the same
    poses as lists (which always take the full checks), a loop gives the
    same command, status and state at every step, and the same log.

    The stream mixes what the checks look for: new poses, repeats, late
    stamps, stamps far ahead (one outlier, or the stamps moving on), gaps
    past the timeout, jumps and relocalisations, a non-finite pose, a clock
    given now and then, numpy-float stamps, and the reference's end.
    """
    rng = np.random.default_rng(7)
    fast, checked = (
        ControlLoop(tsfmpc.TaylorMPC(h=0.2), reference, limits=LIMITS, timeout=0.1,
                    t0=t0, max_jump=max_jump)
        for _ in range(2)
    )  # fmt: skip
    stamp, pose = 0.0, np.array([1.0, 0.0, 1.6])
    kinds = ["new"] * 12 + ["same", "late", "ahead", "outlier", "gap", "jump",
                            "nan", "skew", "clock", "numpy"]  # fmt: skip
    for _ in range(3000):
        kind = str(rng.choice(kinds))
        step = {"same": 0.0, "late": -0.05, "ahead": 0.5, "gap": 0.15,
                "skew": 0.09}.get(kind, 0.02)  # fmt: skip
        stamp += step
        pose = pose + rng.normal(0.0, 0.005, 3)
        seen = pose + ([3.0, 0.0, 0.0] if kind == "jump" else 0.0)
        values = seen.tolist()
        if kind == "nan":
            values[1] = math.nan
        # a clock given now and then (ahead of the stamp: the clock the
        # following steps without one must not run behind)
        now = stamp + 0.08 if kind == "clock" else None
        at = stamp + 0.5 if kind == "outlier" else stamp  # the next is back
        at = np.float64(at) if kind == "numpy" else at
        a = fast.step(at, tuple(values), now)
        b = checked.step(at, list(values), now)
        assert a == b, kind
        assert type(a) is type(b)
        assert _state(fast) == _state(checked), kind
    for loop in (fast, checked):
        assert len(loop.log.now) == 3000
    for field in ("now", "stamp", "pose", "command", "status", "saturated"):
        np.testing.assert_array_equal(
            getattr(fast.log, field), getattr(checked.log, field)
        )
    statuses = {s.name for s in fast.log.status}
    assert {"OK", "HELD", "OUT_OF_ORDER", "INVALID"} <= statuses, statuses
    if max_jump is not None:
        assert "JUMP" in statuses
    if getattr(reference, "t_max", None) is not None:
        assert "FINISHED" in statuses
