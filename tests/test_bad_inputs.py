"""Every public function refuses bad input with a message naming the argument."""

import numpy as np
import pytest

import tsfmpc as T

REF = T.figure_eight()
SAMPLE = REF(0.0)
CTRL = T.TaylorMPC(h=0.1)
GOOD_Q0 = [0.0, 2.0, 0.7]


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
]


@pytest.mark.parametrize(
    ("thunk", "exc", "match"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_bad_input_raises_clearly(thunk, exc, match):
    with pytest.raises(exc, match=match):
        thunk()


def test_table_is_large_enough():
    assert len(CASES) >= 30
