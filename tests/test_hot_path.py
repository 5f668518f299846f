"""The hot path: fast paths equal the checked ones, workers equal one thread."""

import glob
import os
import signal
import time

import numpy as np
import pytest

from tsfmpc import (
    TURTLEBOT3_BURGER,
    ActuatorLimits,
    PlantMismatch,
    SimulationResult,
    TaylorMPC,
    circle,
    feasible_path,
    figure_eight,
    from_waypoints,
    limacon,
    line,
    simulate,
    spin,
    tsmpc_input,
)

REFERENCES = {
    "figure_eight": figure_eight(),
    "limacon": limacon(),
    "circle": circle(),
    "line": line(),
    "spin": spin(),
    "from_waypoints": from_waypoints([[0, 0], [1, 0], [1.5, 0.2], [1.6, 1]], speed=0.3),
    "feasible_path": feasible_path(
        [[0, 0], [1, 0], [1.5, 0.2], [1.6, 1]], TURTLEBOT3_BURGER, accel_max=0.5
    ),
}


@pytest.mark.parametrize("name", REFERENCES)
def test_a_reference_at_one_time_is_its_array_path_bit_for_bit(name):
    """ref(t) for a float t takes the float path: same fields, types, numbers."""
    ref = REFERENCES[name]
    t_end = getattr(ref, "t_max", None) or 10.0
    times = np.linspace(-1.0, t_end, 302)  # before the start too (a path waits)
    for t in times.tolist():
        one, array = ref(t), ref(np.array(t))
        for field in ("t", "q", "v", "omega"):
            a, b = getattr(one, field), getattr(array, field)
            assert type(a) is type(b), (name, field)
            assert np.shape(a) == np.shape(b), (name, field)
            np.testing.assert_array_equal(a, b, err_msg=f"{name}.{field} at {t}")
    np.testing.assert_array_equal(ref(3).q, ref(3.0).q)  # an int is a time too


def test_the_float_path_of_a_reference_keeps_the_checks():
    ref = REFERENCES["from_waypoints"]
    with pytest.raises(ValueError, match="`t` must be <= t_max"):
        ref(ref.t_max + 1.0)
    with pytest.raises(ValueError, match="`t` must be finite"):
        figure_eight()(float("nan"))
    with pytest.raises(TypeError, match="`t` must be a number"):
        figure_eight()(True)
    with pytest.raises(ValueError, match="not finite"):
        spin(rate=1e308)(1e10)


def test_the_law_on_one_state_is_the_checked_law_bit_for_bit(rng):
    """tsmpc_input's float fast path against its validating path (lists in)."""
    for _ in range(200):
        e = rng.normal(size=3)
        v_ref, w_ref = float(rng.normal()), float(rng.choice([0.0, rng.normal()]))
        kw = {"h": 0.2, "sign_at_zero": 0.5, "omega_deadband": 1e-3}
        fast = tsmpc_input(e, v_ref, w_ref, **kw)
        checked = tsmpc_input(e.tolist(), [v_ref][0:1][0], np.float64(w_ref), **kw)
        np.testing.assert_array_equal(fast, checked)


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"sign_at_zero": 0.5, "omega_deadband": 0.3},
        {"sign_smoothing": 0.2},
    ],
)
def test_the_one_robot_law_is_the_component_kernel_bit_for_bit(rng, options):
    """TaylorMPC's float law written out against its kernel on SCALAR ops.

    Poses and headings far outside (-pi, pi] (the wrap), turn rates on and
    inside the deadband and exactly zero; the same floats, not merely close.
    """
    from tsfmpc import ReferencePoint
    from tsfmpc._ops import SCALAR

    law = TaylorMPC(h=0.15, **options)
    for _ in range(2000):
        q = tuple((rng.normal(size=3) * [2.0, 2.0, 8.0]).tolist())
        q_r = tuple((rng.normal(size=3) * [2.0, 2.0, 8.0]).tolist())
        v_r = float(rng.normal())
        w_r = float(rng.choice([0.0, 0.3, -0.3, rng.normal()]))
        fast = law.evaluate_one(0.0, q, ReferencePoint(*q_r, v_r, w_r))
        assert fast == law.kernel(q, q_r, v_r, w_r, SCALAR)


def test_the_one_robot_law_refuses_an_overflow_by_the_controllers_message():
    """e_theta overflows to -inf, which math's wrap refuses (a domain error)."""
    from tsfmpc import ReferenceSample

    law = TaylorMPC(h=0.1)
    sample = ReferenceSample(0.0, [0.0, 0.0, -1e308], 1.0, 0.0)
    with pytest.raises(ValueError, match="gives a non-finite input"):
        law(0.0, np.array([0.0, 0.0, 1e308]), sample)


def test_a_subclass_with_its_own_kernel_runs_it_on_one_robot():
    class Halved(TaylorMPC):
        def kernel(self, q, q_r, v_r, w_r, ops):
            v, w = super().kernel(q, q_r, v_r, w_r, ops)
            return 0.5 * v, 0.5 * w

    sample = figure_eight()(1.0)
    q = sample.q + np.array([0.1, -0.2, 0.3])
    full = TaylorMPC(h=0.1)(0.0, q, sample)
    np.testing.assert_array_equal(Halved(h=0.1)(0.0, q, sample), 0.5 * full)


def test_a_change_of_a_samples_arrays_is_what_the_controller_sees():
    """The one-robot path reads the sample's arrays at every call, nothing kept."""
    from tsfmpc import ReferenceSample

    q = np.array([0.0, 0.0, 0.0])
    mine = ReferenceSample(0.0, q, 1.0, 0.0)
    law = TaylorMPC(h=0.1)
    before = law(0.0, np.zeros(3), mine)
    q[0] = 1.0
    after = law(0.0, np.zeros(3), mine)
    assert after[0] != before[0]
    fresh = ReferenceSample(0.0, q.copy(), 1.0, 0.0)
    np.testing.assert_array_equal(after, law(0.0, np.zeros(3), fresh))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"e": np.array([0.0, np.nan, 0.0])}, "`e` must be finite"),
        ({"v_ref": float("inf")}, "`v_ref` must be finite"),
        ({"omega_ref": float("nan")}, "`omega_ref` must be finite"),
        ({"h": float("nan")}, "`h` must be positive"),
        ({"h": 1e-9}, "`h` must be at least"),
        ({"sign_at_zero": 2.0}, "`sign_at_zero` must be in"),
        ({"omega_deadband": -1.0}, "`omega_deadband` must be >= 0"),
        ({"sign_smoothing": float("inf")}, "`sign_smoothing` must be finite"),
        ({"e": np.array([1e303, 0.0, 0.0]), "h": 1e-6}, "overflows"),
    ],
)
def test_the_fast_path_of_the_law_refuses_what_the_checks_refuse(kwargs, match):
    args = {"e": np.array([0.1, 0.2, 0.3]), "v_ref": 1.0, "omega_ref": 0.5, "h": 0.1}
    args.update(kwargs)
    e, v, w = args.pop("e"), args.pop("v_ref"), args.pop("omega_ref")
    with pytest.raises(ValueError, match=match):
        tsmpc_input(e, v, w, **args)


def test_a_controller_call_on_a_bad_pose_still_refuses_it():
    ref = figure_eight()(1.0)
    with pytest.raises(ValueError, match="`q` must be finite"):
        TaylorMPC(h=0.1)(0.0, np.array([0.0, np.inf, 0.0]), ref)


def first_beyond(res, bound, hold):
    """Return per robot the first sample whose position error exceeds `bound`.

    The design that checks every robot at every sample, written out on the
    record (kept at every step): the robot's pose against the reference's.
    """
    far = np.maximum(
        np.abs(res.q[..., 0] - res.q_ref[:, None, 0]),
        np.abs(res.q[..., 1] - res.q_ref[:, None, 1]),
    )
    samples = np.arange(len(res.t)) % hold == 0
    samples[-1] = True  # the state at t_final counts too
    beyond = ~(far <= bound) & samples[:, None]  # NaN (after a stop) counts
    return [
        float(res.t[np.argmax(beyond[:, i])]) if beyond[:, i].any() else None
        for i in range(res.q.shape[1])
    ]


@pytest.mark.parametrize("hold", [1, 5])
def test_the_same_robots_fail_at_the_same_sample_as_checking_every_one(hold):
    """Divergence found by reductions stops exactly the every-sample check's robots."""
    ref = circle(radius=2.0, speed=1.0)
    n = 40
    k_v = np.linspace(-3.0, 1.0, n)  # robots whose drive is reversed diverge
    q0 = np.repeat(ref(0.0).q[None], n, axis=0) + [0.05, 0.0, 0.1]
    bound, dt = 0.8, 0.01
    res = simulate(
        TaylorMPC(h=0.5), ref, q0, t_final=4.0, dt=dt, control_period=hold * dt,
        plant=PlantMismatch(k_v=k_v), divergence_bound=bound, ignore_errors=True,
    )  # fmt: skip
    stopped = {f.robot: f.t for f in res.failures}
    assert 5 < len(stopped) < n  # some fail, at different times, some do not
    assert len(set(stopped.values())) > 3
    expected = first_beyond(res, bound, hold)
    for i in range(n):
        if expected[i] is None:
            assert i not in stopped, i
        else:
            assert stopped[i] == pytest.approx(expected[i], abs=1e-12), i


def batch_kwargs():
    ref = circle(radius=2.0, speed=0.4)
    rng = np.random.default_rng(7)
    q0 = ref(0.0).q + rng.normal(scale=0.3, size=(9, 3))
    k_v = np.ones(9)
    k_v[[2, 7]] = -2.0  # two robots diverge, in different workers' shares
    return {
        "controller": TaylorMPC(h=0.5),
        "reference": ref,
        "q0": q0,
        "t_final": 2.0,
        "dt": 0.01,
        "plant": PlantMismatch(k_v=k_v),
        "limits": ActuatorLimits(v_max=1.5, omega_max=4.0),
        "divergence_bound": 3.0,
        "record_every": 2,
        "ignore_errors": True,
    }


@pytest.mark.parametrize("noise", ["none", "one generator", "one seed per robot"])
@pytest.mark.parametrize("workers", [2, 4])
def test_workers_give_the_one_thread_result_bit_for_bit(noise, workers):
    kw = batch_kwargs()
    if noise == "one generator":
        kw.update(measurement_noise=1e-3, rng=5)
    elif noise == "one seed per robot":
        kw.update(measurement_noise=1e-3, rng=list(range(9)))
    one = simulate(**kw)
    many = simulate(**kw, workers=workers)
    for name in SimulationResult._ARRAYS:
        np.testing.assert_array_equal(getattr(many, name), getattr(one, name), name)
    np.testing.assert_array_equal(many.success, one.success)
    assert list(many.status) == list(one.status)
    assert many.failures == one.failures
    assert many.message == one.message
    assert not one.success[[2, 7]].any()
    assert many.metadata == one.metadata


def test_workers_leave_the_callers_generator_where_one_thread_does():
    kw = {**batch_kwargs(), "measurement_noise": 1e-3}
    a, b = np.random.default_rng(3), np.random.default_rng(3)
    simulate(**kw, rng=a)
    simulate(**kw, rng=b, workers=3)
    assert a.random() == b.random()


def test_workers_must_be_a_positive_int():
    with pytest.raises(ValueError, match="`workers` must be a positive integer"):
        simulate(TaylorMPC(h=0.2), circle(), [1.0, 0.0, 1.6], t_final=1, dt=0.1,
                 workers=0)  # fmt: skip


class FailsInAShare:
    """TaylorMPC, except for the robots past x = 100 m: a fault injected there."""

    def __init__(self, fault):
        self.law, self.fault = TaylorMPC(h=0.5), fault

    def __call__(self, t, q, ref):
        far = (np.asarray(q)[..., 0] > 100.0).any()
        if t > 0.5 and far:
            if self.fault == "raise":
                raise ValueError("the injected fault of share 1")
            if self.fault == "kill":
                os.kill(os.getpid(), signal.SIGKILL)  # dies, as if OOM-killed
            time.sleep(60)  # "interrupt": share 1 is still running when ...
        if t > 0.5 and not far and self.fault == "interrupt":
            raise KeyboardInterrupt  # ... share 0, in the caller, is interrupted
        return self.law(t, q, ref)


def far_share_kwargs(fault):
    kw = batch_kwargs()
    kw.pop("plant")
    kw["q0"][5:, 0] += 200.0  # the last robots: the second worker's share
    kw.update(controller=FailsInAShare(fault), divergence_bound=1e3)
    return kw


@pytest.mark.skipif(not hasattr(os, "fork"), reason="workers fork only on POSIX")
def test_a_workers_exception_reaches_the_caller():
    with pytest.raises(ValueError, match="the injected fault of share 1"):
        simulate(**far_share_kwargs("raise"), workers=2)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="workers fork only on POSIX")
def test_a_killed_worker_is_an_error_naming_its_signal():
    before = children_of(os.getpid(), zombies=True)  # (other tests' leftovers)
    with pytest.raises(RuntimeError, match="killed by SIGKILL"):
        simulate(**far_share_kwargs("kill"), workers=2)
    assert children_of(os.getpid(), zombies=True) <= before  # it was reaped


@pytest.mark.skipif(not hasattr(os, "fork"), reason="workers fork only on POSIX")
def test_an_interrupted_caller_leaves_no_worker_running():
    before = children_of(os.getpid())  # (other tests' processes)
    with pytest.raises(KeyboardInterrupt):
        simulate(**far_share_kwargs("interrupt"), workers=2)
    assert children_of(os.getpid()) <= before  # the sleeping worker: killed, reaped


def children_of(pid, zombies=False):
    """Return the child processes of `pid` (zombies only with `zombies`).

    Read from /proc (none where it is absent).
    """
    found = set()
    for stat in glob.glob("/proc/[0-9]*/stat"):
        try:
            with open(stat) as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:  # the process ended meanwhile
            continue
        if int(fields[1]) == pid and (fields[0] == "Z" or not zombies):
            found.add(stat)
    return found


def test_a_float64_array_of_other_byte_order_takes_the_checked_path_to_the_same_input():
    e = np.array([0.1, -0.2, 0.3])
    swapped = e.astype(">f8")  # float64, but not numpy's native dtype object
    np.testing.assert_array_equal(
        tsmpc_input(swapped, 1.5, 0.3, h=0.1), tsmpc_input(e, 1.5, 0.3, h=0.1)
    )
    ref = figure_eight()(1.0)
    q = ref.q + e
    ctrl = TaylorMPC(h=0.1)
    np.testing.assert_array_equal(ctrl(0.0, q.astype(">f8"), ref), ctrl(0.0, q, ref))


@pytest.mark.parametrize("name", REFERENCES)
def test_an_int_time_beyond_float_range_is_refused_naming_t(name):
    with pytest.raises(ValueError, match="`t`"):
        REFERENCES[name](10**400)


def _needs_bundled_openblas():
    from tsfmpc._blas import bundled_openblas

    if not bundled_openblas():  # pragma: no cover - the wheels bundle it
        pytest.skip("numpy and scipy are not the wheels that bundle OpenBLAS")


@pytest.fixture
def two_blas_threads():
    """Two threads in this process (a forked worker inherits them), restored after."""
    from tsfmpc._blas import blas_threads, set_blas_threads

    _needs_bundled_openblas()
    before = blas_threads()
    set_blas_threads(2)
    assert set(blas_threads()) == {2}
    yield
    set_blas_threads(before)


def test_a_pool_worker_runs_one_blas_thread(two_blas_threads):
    """A study's worker shares the cores: its BLAS must not start a thread per core."""
    from tsfmpc._blas import blas_threads
    from tsfmpc.executors import process_pool

    with process_pool(2) as pool:
        counts = [pool.submit(blas_threads).result() for _ in range(4)]
    assert all(c and set(c) == {1} for c in counts), counts
    assert set(blas_threads()) == {2}  # the caller's own are its own


def test_every_share_of_a_forked_batch_runs_one_blas_thread(two_blas_threads):
    """The command records the BLAS threads where the share ran; the caller's after."""
    from tsfmpc._blas import blas_threads
    from tsfmpc.simulation.forked import can_fork

    if not can_fork():  # pragma: no cover - Linux forks
        pytest.skip("the platform does not fork")

    def ctrl(t, q, ref):
        u = np.zeros(q.shape[:-1] + (2,))
        u[..., 0] = max(blas_threads())
        return u

    res = simulate(ctrl, circle(), np.zeros((6, 3)), t_final=0.05, dt=0.01, workers=3)
    np.testing.assert_array_equal(res.u[..., 0], 1.0)
    assert set(blas_threads()) == {2}  # restored


def test_a_batch_flags_the_same_robots_at_the_bound_as_one_robot_runs():
    """The batch's divergence check against each robot's own comparisons.

    The batch's reads the extremes of x and y. Robots exactly at the bound
    (kept) and one float beyond it, on either side and on either axis.
    """
    bound, (cx, cy) = 0.75, (0.0, 0.0)  # the differences are exact
    at = [cx + bound, cx - bound, cy + bound, cy - bound]
    out = [
        np.nextafter(a, a + (a - c)) for a, c in zip(at, [cx, cx, cy, cy], strict=True)
    ]
    xs = [at[0], at[1], cx, cx, out[0], out[1], cx, cx, cx + 0.1]
    ys = [cy, cy, at[2], at[3], cy, cy, out[2], out[3], cy + 0.2]
    ref = spin(center=(cx, cy), rate=0.5)  # stands still: the offsets hold
    q0 = np.array([[x, y, 0.0] for x, y in zip(xs, ys, strict=True)])
    kw = {"t_final": 0.01, "dt": 0.01, "divergence_bound": bound, "ignore_errors": True}

    def law(t, q, r):  # stands still too
        return np.zeros((*np.shape(q)[:-1], 2))

    single = [bool(simulate(law, ref, q, **kw).success) for q in q0]
    assert single == [True] * 4 + [False] * 4 + [True]
    assert simulate(law, ref, q0, **kw).success.tolist() == single
    for i, q in enumerate(q0[:-1]):  # each beside a robot well inside
        pair = simulate(law, ref, np.stack([q, q0[-1]]), **kw)
        assert pair.success.tolist() == [single[i], True], i


def test_one_blas_thread_held_by_two_at_once_restores_after_the_last(
    two_blas_threads,
):
    """Entered twice (two threads' runs) and left in the other order.

    One thread until the last holder leaves, then the counts the first found.
    """
    from tsfmpc._blas import blas_threads, one_blas_thread

    first, second = one_blas_thread(), one_blas_thread()
    first.__enter__()
    second.__enter__()
    assert set(blas_threads()) == {1}
    first.__exit__(None, None, None)
    assert set(blas_threads()) == {1}  # the second is still inside
    second.__exit__(None, None, None)
    assert set(blas_threads()) == {2}


def test_derived_state_is_not_pickled_and_is_derived_again():
    """A pickle holds the fields, as before the derived state was kept.

    A loaded or copied object derives it again, and an older pickle (its
    fields only) loads into a working object.
    """
    import copy
    import pickle

    from tsfmpc import TURTLEBOT3_BURGER, ActuatorLimits

    for obj, derived in (
        (TURTLEBOT3_BURGER, "_wheel_model"),
        (TaylorMPC(h=0.1, sign_smoothing=0.2), "_written_out"),
    ):
        data = pickle.dumps(obj)
        assert derived.encode() not in data
        for again in (pickle.loads(data), copy.deepcopy(obj), copy.copy(obj)):
            assert again == obj
            assert getattr(again, derived) == getattr(obj, derived) is not None
        older = object.__new__(type(obj))  # a pickle of the fields only
        older.__setstate__({f: getattr(obj, f) for f in obj.__dataclass_fields__})
        assert getattr(older, derived) == getattr(obj, derived)
    limits = ActuatorLimits(wheel_speed_max=5.0, wheel_radius=0.03, track=0.2)
    assert pickle.loads(pickle.dumps(limits)).apply_one(0.5, 2.0) == limits.apply_one(
        0.5, 2.0
    )


def test_a_paths_pickle_holds_its_given_fields_and_an_older_one_loads():
    """A path pickles what it was built from and derives its tables on loading.

    An older pickle, which held the derived tables in another layout, loads
    into a path that evaluates as the original, bit for bit.
    """
    import copy
    import pickle

    path = REFERENCES["feasible_path"]
    t = np.linspace(-0.5, path.t_max, 301)
    data = pickle.dumps(path)
    for name in ("_map_table", "_accel", "_du_ds", "_times"):  # (its
        assert name.encode() not in data  # geometry's own `_rows` is pickled)
    older = dict(path.__dict__, _rows=[(0.0,) * 9], _du_ds=None)  # stale, and no
    for name in ("_ds", "_map_table"):  # tables of this version
        del older[name]
    loaded = object.__new__(type(path))
    loaded.__setstate__(older)
    for again in (pickle.loads(data), copy.deepcopy(path), loaded):
        assert again.t_max == path.t_max
        a, b = again(t), path(t)
        for field in ("q", "v", "omega"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
        np.testing.assert_array_equal(again(1.234).q, path(1.234).q)
        assert again.evaluate_one(1.234) == path.evaluate_one(1.234)


def test_a_kernel_of_ones_own_returning_ints_keeps_its_dtype_on_one_robot():
    class Stop(TaylorMPC):
        def kernel(self, q, q_r, v_r, w_r, ops):
            return 0, 1  # ints, as a user's law may give

    sample = figure_eight()(1.0)
    q = sample.q + np.array([0.1, -0.2, 0.3])
    fast, checked = Stop(h=0.1)(0.0, q, sample), Stop(h=0.1)(0.0, q.tolist(), sample)
    assert fast.dtype == checked.dtype == np.array((0, 1)).dtype
    np.testing.assert_array_equal(fast, checked)


@pytest.mark.parametrize(
    ("pose", "point"),
    [((0.0, 0.0), (0.0, 0.0, 0.0, 1.0, 0.1)), ((0.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.1))],
)
def test_a_malformed_pose_or_point_is_a_type_error_not_an_overflow(pose, point):
    with pytest.raises(TypeError, match="a pose is 3 floats and a reference point 5"):
        TaylorMPC(h=0.1).evaluate_one(0.0, pose, point)
