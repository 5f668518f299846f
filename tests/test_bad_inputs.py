"""Every public function refuses bad input with a message naming the argument."""

import numpy as np
import pytest

import tsfmpc as T

REF = T.figure_eight()
SAMPLE = REF(0.0)
CTRL = T.TaylorMPC(h=0.1)
GOOD_Q0 = [0.0, 2.0, 0.7]


def MC(**overrides):
    import tsfmpc.montecarlo

    kwargs = {"t_final": 1.0, "dt": 0.1}
    kwargs.update(overrides)
    return tsfmpc.montecarlo.monte_carlo(CTRL, REF, np.zeros((2, 3)), **kwargs)


def sim(**overrides):
    kwargs = {"t_final": 1.0, "dt": 0.01}
    kwargs.update(overrides)
    q0 = kwargs.pop("q0", GOOD_Q0)
    return T.simulate(CTRL, REF, q0, **kwargs)


CASES = [
    # (id, thunk, exception, match)
    ("wrap-nan", lambda: T.wrap_angle(np.nan), ValueError, "`a` must be finite"),
    ("wrap-str", lambda: T.wrap_angle("1"), TypeError, "`a`"),
    (
        "unicycle-q-shape",
        lambda: T.unicycle(0, [1, 2], [1, 0]),
        ValueError,
        r"`q` must have shape \(\.\.\., 3\)",
    ),
    (
        "unicycle-q-column",
        lambda: T.unicycle(0, np.zeros((3, 1)), [1, 0]),
        ValueError,
        r"got shape \(3, 1\)",
    ),
    (
        "unicycle-u-shape",
        lambda: T.unicycle(0, [0, 0, 0], [1, 0, 0]),
        ValueError,
        "`u` must have shape",
    ),
    (
        "unicycle-ragged",
        lambda: T.unicycle(0, [[0, 0, 0], [1, 2]], [1, 0]),
        ValueError,
        "ragged",
    ),
    (
        "unicycle-inf",
        lambda: T.unicycle(0, [0, np.inf, 0], [1, 0]),
        ValueError,
        r"`q` must be finite, got inf at index \(1,\)",
    ),
    (
        "error-q_ref-nan",
        lambda: T.tracking_error([0, 0, 0], [0, 0, np.nan]),
        ValueError,
        "`q_ref` must be finite",
    ),
    (
        "error-scalar",
        lambda: T.tracking_error(1.0, [0, 0, 0]),
        ValueError,
        "`q` must have shape",
    ),
    (
        "dyn-v_ref-nan",
        lambda: T.error_dynamics([0, 0, 0], [1, 0], np.nan, 0),
        ValueError,
        "`v_ref`",
    ),
    (
        "dyn-omega_ref-inf",
        lambda: T.error_dynamics([0, 0, 0], [1, 0], 1, -np.inf),
        ValueError,
        "`omega_ref`",
    ),
    (
        "law-h-zero",
        lambda: T.tsmpc_input([0, 0, 0], 1, 0, h=0.0),
        ValueError,
        "`h` must be positive and finite, got 0.0",
    ),
    (
        "law-h-negative",
        lambda: T.tsmpc_input([0, 0, 0], 1, 0, h=-0.1),
        ValueError,
        "`h` must be positive",
    ),
    ("law-h-nan", lambda: T.tsmpc_input([0, 0, 0], 1, 0, h=np.nan), ValueError, "`h`"),
    ("law-h-inf", lambda: T.tsmpc_input([0, 0, 0], 1, 0, h=np.inf), ValueError, "`h`"),
    (
        "law-h-str",
        lambda: T.tsmpc_input([0, 0, 0], 1, 0, h="0.1"),
        TypeError,
        "`h` must be a positive real number, got '0.1'",
    ),
    (
        "law-e-shape",
        lambda: T.tsmpc_input([0, 0], 1, 0, h=0.1),
        ValueError,
        "`e` must have shape",
    ),
    (
        "law-e-nan",
        lambda: T.tsmpc_input([0, np.nan, 0], 1, 0, h=0.1),
        ValueError,
        "`e` must be finite",
    ),
    (
        "law-sign-range",
        lambda: T.tsmpc_input([0, 0, 0], 1, 0, h=0.1, sign_at_zero=2),
        ValueError,
        "`sign_at_zero` must be in",
    ),
    (
        "law-deadband",
        lambda: T.tsmpc_input([0, 0, 0], 1, 0, h=0.1, omega_deadband=-1),
        ValueError,
        "`omega_deadband`",
    ),
    (
        "law-unknown-kw",
        lambda: T.tsmpc_input([0, 0, 0], 1, 0, h=0.1, hh=1),
        TypeError,
        "hh",
    ),
    (
        "law-positional-h",
        lambda: T.tsmpc_input([0, 0, 0], 1, 0, 0.1),
        TypeError,
        "positional",
    ),
    ("mpc-h", lambda: T.TaylorMPC(h=-1), ValueError, "`h`"),
    (
        "mpc-q-nan",
        lambda: CTRL(0.0, [np.nan, 0, 0], SAMPLE),
        ValueError,
        "`q` must be finite",
    ),
    (
        "mpc-q-shape",
        lambda: CTRL(0.0, [0, 0, 0, 0], SAMPLE),
        ValueError,
        "`q` must have shape",
    ),
    ("sim-dt-zero", lambda: sim(dt=0.0), ValueError, "`dt` must be positive"),
    ("sim-dt-negative", lambda: sim(dt=-0.01), ValueError, "`dt`"),
    (
        "sim-t_final-zero",
        lambda: sim(t_final=0.0),
        ValueError,
        "`t_final` must be positive",
    ),
    (
        "sim-t_final-not-multiple",
        lambda: sim(t_final=1.005, dt=0.01),
        ValueError,
        "`t_final` must be a positive multiple of `dt`",
    ),
    (
        "sim-period-not-multiple",
        lambda: sim(control_period=0.015),
        ValueError,
        "`control_period` must be a positive multiple",
    ),
    (
        "sim-period-negative",
        lambda: sim(control_period=-0.01),
        ValueError,
        "`control_period`",
    ),
    ("sim-q0-shape", lambda: sim(q0=[0, 0]), ValueError, "`q0` must have shape"),
    (
        "sim-q0-3d",
        lambda: sim(q0=np.zeros((2, 2, 3))),
        ValueError,
        r"`q0` must have shape \(3,\) or \(N, 3\)",
    ),
    ("sim-q0-nan", lambda: sim(q0=[0, np.nan, 0]), ValueError, "`q0` must be finite"),
    (
        "sim-noise-negative",
        lambda: sim(measurement_noise=-1, rng=0),
        ValueError,
        "`measurement_noise`",
    ),
    (
        "sim-noise-shape",
        lambda: sim(measurement_noise=[1, 2], rng=0),
        ValueError,
        "`measurement_noise`",
    ),
    (
        "sim-noise-no-rng",
        lambda: sim(measurement_noise=0.1),
        ValueError,
        "`rng` must be given",
    ),
    ("sim-record-every", lambda: sim(record_every=0), ValueError, "`record_every`"),
    (
        "sim-record-every-divides",
        lambda: sim(record_every=7),
        ValueError,
        "`record_every` must divide",
    ),
    (
        "sim-plant-type",
        lambda: sim(plant=(1, 1)),
        TypeError,
        "`plant` must be a PlantMismatch",
    ),
    ("sim-unknown-kw", lambda: sim(horizon=3), TypeError, "horizon"),
    (
        "sim-controller-not-callable",
        lambda: T.simulate(3, REF, GOOD_Q0, t_final=1, dt=0.1),
        TypeError,
        "`controller` must be callable",
    ),
    (
        "sim-controller-bad-shape",
        lambda: T.simulate(
            lambda t, q, r: np.zeros(3), REF, GOOD_Q0, t_final=1, dt=0.1
        ),
        ValueError,
        "controller must return u of shape",
    ),
    (
        "sim-controller-nan",
        lambda: T.simulate(
            lambda t, q, r: np.full(2, np.nan), REF, GOOD_Q0, t_final=1, dt=0.1
        ),
        RuntimeError,
        "non-finite input",
    ),
    (
        "mismatch-nan",
        lambda: T.PlantMismatch(k_v=np.nan),
        ValueError,
        "`k_v` must be finite",
    ),
    ("ref-amplitude", lambda: T.figure_eight(amplitude=0), ValueError, "`amplitude`"),
    ("ref-period", lambda: T.figure_eight(period=-1), ValueError, "`period`"),
    (
        "ref-limacon-mod",
        lambda: T.limacon(modulation=30),
        ValueError,
        "`modulation` must be in",
    ),
    ("ref-circle-radius", lambda: T.circle(radius=0), ValueError, "`radius`"),
    ("ref-line-speed", lambda: T.line(speed=0), ValueError, "`speed`"),
    ("ref-t-nan", lambda: REF(np.nan), ValueError, "`t` must be finite"),
    (
        "ref-curve-not-callable",
        lambda: T.from_curve(lambda t: t, velocity=3),
        TypeError,
        "`velocity` must be callable",
    ),
    (
        "ref-waypoints-few",
        lambda: T.from_waypoints([[0, 0], [1, 1]], speed=1),
        ValueError,
        "n >= 3",
    ),
    (
        "ref-waypoints-repeat",
        lambda: T.from_waypoints([[0, 0], [0, 0], [1, 1]], speed=1),
        ValueError,
        "repeat",
    ),
    (
        "ref-waypoints-bc",
        lambda: T.from_waypoints([[0, 0], [1, 0], [2, 1]], speed=1, bc_type="x"),
        ValueError,
        "`bc_type` must be one of",
    ),
    (
        "metrics-rmse-nan",
        lambda: T.rmse([1.0, np.nan]),
        ValueError,
        "`e` must be finite",
    ),
    (
        "metrics-iae-shape",
        lambda: T.iae([0, 1, 2], [1, 2]),
        ValueError,
        "`e` must have shape",
    ),
    (
        "wheels-radius",
        lambda: T.wheel_speeds_from_unicycle([1, 0], wheel_radius=0, track_width=1),
        ValueError,
        "`wheel_radius`",
    ),
    # -- nothing silent (strings, complex, overflow, degenerate counts) --
    (
        "q0-strings",
        lambda: sim(q0=["1", "0", "1.5"]),
        TypeError,
        "`q0` must hold real numbers",
    ),
    (
        "q0-complex",
        lambda: sim(q0=[1 + 2j, 0, 0]),
        TypeError,
        "`q0` must hold real numbers",
    ),
    (
        "e-complex-array",
        lambda: T.tsmpc_input(np.array([1j, 0, 0]), 1.0, 0.0, h=0.1),
        TypeError,
        "`e` must hold real",
    ),
    (
        "h-denormal",
        lambda: T.tsmpc_input([0, 0, 1], 1, 0, h=5e-324),
        ValueError,
        "`h` must be at least 1e-06",
    ),
    (
        "tsmpc-overflow",
        lambda: T.tsmpc_input(np.full((2, 3), 1e303), 1.0, 0.0, h=1e-6),
        ValueError,
        "overflows",
    ),
    (
        "figure-eight-overflow",
        lambda: T.figure_eight(amplitude=1e160)(1.0),
        ValueError,
        "not finite at t = 1.0",
    ),
    (
        "spin-overflow",
        lambda: T.spin(rate=1e308)(2.0),
        ValueError,
        "not finite at t = 2.0",
    ),
    (
        "universe-infinite-width",
        lambda: T.fuzzy.Variable(
            "x",
            (-1e308, 1e308),
            {"a": T.fuzzy.MembershipFunction("triangular", (-1.0, 0.0, 1.0))},
        ),
        ValueError,
        "finite width",
    ),
    ("q0-empty-batch", lambda: sim(q0=np.zeros((0, 3))), ValueError, "N >= 1"),
    ("mc-tolerance-nan", lambda: MC(tolerance=np.nan), ValueError, "`tolerance`"),
    ("mc-tolerance-zero", lambda: MC(tolerance=0.0), ValueError, "`tolerance`"),
    ("mc-dt-zero", lambda: MC(dt=0.0), ValueError, "`dt`"),
    (
        "mc-labels-clash",
        lambda: MC(labels={"robot": 5}),
        ValueError,
        "must not name the table's own columns",
    ),
    (
        "mc-no-robots",
        lambda: T.montecarlo.monte_carlo(
            CTRL, REF, np.zeros((0, 3)), t_final=1.0, dt=0.1
        ),
        ValueError,
        "at least one robot",
    ),
    (
        "wilson-z-nan",
        lambda: T.montecarlo.wilson_interval(3, 10, z=np.nan),
        ValueError,
        "`z`",
    ),
    (
        "wilson-z-negative",
        lambda: T.montecarlo.wilson_interval(3, 10, z=-2.0),
        ValueError,
        "`z`",
    ),
    (
        "wilson-successes-float",
        lambda: T.montecarlo.wilson_interval(3.5, 10),
        TypeError,
        "`successes`",
    ),
    (
        "iae-decreasing-t",
        lambda: T.iae([1.0, 0.0], [1.0, 1.0]),
        ValueError,
        "`t` must be increasing",
    ),
    ("rmse-empty", lambda: T.rmse(np.zeros((0, 3))), ValueError, "at least one sample"),
    (
        "passes-unbounded",
        lambda: T.TaylorMPC(h=0.1, period=0.01, passes=10**9),
        ValueError,
        "`passes`",
    ),
    (
        "memory-refused",
        lambda: sim(q0=np.zeros((10**6, 3)), t_final=2.0, dt=1e-3),
        MemoryError,
        "record_every",
    ),
    (
        "memory-limit-negative",
        lambda: sim(memory_limit=-1.0),
        ValueError,
        "`memory_limit`",
    ),
    (
        "lqr-weights-scalar",
        lambda: T.LQRTracker(q_weights=100.0),
        TypeError,
        "`q_weights`",
    ),
]


@pytest.mark.parametrize(
    ("thunk", "exc", "match"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_bad_input_raises_clearly(thunk, exc, match):
    with pytest.raises(exc, match=match):
        thunk()


def test_table_is_large_enough():
    assert len(CASES) >= 30
