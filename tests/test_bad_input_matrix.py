"""The bad-input outcome matrix (docs/robustness.md, Bad inputs): nothing fails silently.

Every case is classified as
* ``raised``: a documented exception whose message names the argument;
* ``warned``: a ``UserWarning`` and a documented fallback, whose result is checked;
* ``limitation``: a documented limitation, flagged (warning or result field) and
  pinned by a check of the outcome.
A case that returns without any of these would be a silent wrong output; every
loop is bounded and the suite runs under pytest-timeout (no hangs).

``python tests/test_bad_input_matrix.py`` prints the counts quoted in
docs/robustness.md.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import tsfmpc as T
import tsfmpc.fuzzy
import tsfmpc.montecarlo
import tsfmpc.paper
from tsfmpc.fuzzy import Mamdani, MembershipFunction, Rule, Variable

REF = T.figure_eight()
SAMPLE = REF(1.0)
LAW = T.TaylorMPC(h=0.1)
Q = SAMPLE.q + [0.1, -0.1, 0.1]


def sim(ctrl=LAW, ref=REF, q0=(0.0, 2.0, 0.7), **kwargs):
    kwargs = {"t_final": 1.0, "dt": 0.01, **kwargs}
    return T.simulate(ctrl, ref, q0, **kwargs)


def law(e=(0.1, 0.2, 0.3), v=1.0, w=0.5, h=0.1, **kwargs):
    return T.tsmpc_input(e, v, w, h=h, **kwargs)


def sample(q=None, v=1.0, w=0.5):
    return T.ReferenceSample(0.0, SAMPLE.q if q is None else q, v, w)


def gapped_system(check):
    inp = Variable(
        "x",
        (0, 1),
        {
            "lo": MembershipFunction("triangular", (0, 0, 0.3)),
            "hi": MembershipFunction("triangular", (0.7, 1, 1)),
        },
    )
    out = Variable(
        "u",
        (-1, 1),
        {
            "N": MembershipFunction("triangular", (-1, -1, 0)),
            "P": MembershipFunction("triangular", (0, 1, 1)),
        },
    )
    rules = [Rule((("x", "lo"),), ("u", "N")), Rule((("x", "hi"),), ("u", "P"))]
    return Mamdani([inp], [out], rules, check_coverage=check)


NAN, INF = float("nan"), float("inf")
RAISED = [
    # (id, thunk, exception, match)
    *[
        (
            f"state-{c}-{v}",
            lambda i=i, v=v: LAW(0.0, np.where(np.arange(3) == i, v, Q), SAMPLE),
            ValueError,
            "finite",
        )
        for i, c in enumerate("xyt")
        for v in (NAN, INF, -INF)
    ],
    *[
        (
            f"ref-{c}-{v}",
            lambda i=i, v=v: sample(np.where(np.arange(3) == i, v, SAMPLE.q)),
            ValueError,
            "finite",
        )
        for i, c in enumerate("xyt")
        for v in (NAN, INF)
    ],
    ("v_r-nan", lambda: law(v=NAN), ValueError, "v_ref"),
    ("v_r-inf", lambda: law(v=INF), ValueError, "v_ref"),
    ("omega_r-nan", lambda: law(w=NAN), ValueError, "omega_ref"),
    ("omega_r-inf", lambda: law(w=-INF), ValueError, "omega_ref"),
    ("h-nan", lambda: law(h=NAN), ValueError, "h"),
    ("h-inf", lambda: law(h=INF), ValueError, "h"),
    ("h-zero", lambda: T.TaylorMPC(h=0.0), ValueError, "h"),
    ("h-negative", lambda: T.TaylorMPC(h=-1.0), ValueError, "h"),
    ("h-string", lambda: T.TaylorMPC(h="0.1"), TypeError, "h"),
    ("Ts-zero", lambda: sim(control_period=0.0), ValueError, "control_period"),
    ("Ts-negative", lambda: sim(control_period=-1.0), ValueError, "control_period"),
    ("Ts-beyond-T", lambda: sim(control_period=2.0), ValueError, "control_period"),
    ("T_final-zero", lambda: sim(t_final=0.0), ValueError, "t_final"),
    ("dt-negative", lambda: sim(dt=-0.01), ValueError, "dt"),
    ("q0-shape-2", lambda: sim(q0=(0.0, 1.0)), ValueError, "shape"),
    ("q0-column", lambda: sim(q0=np.zeros((3, 1))), ValueError, "shape"),
    ("q0-ragged", lambda: sim(q0=[[0, 0, 0], [1, 2]]), (ValueError, TypeError), "q0"),
    ("e-shape-4", lambda: law(e=(0, 0, 0, 0)), ValueError, "shape"),
    ("stationary-reference", lambda: T.line(speed=0.0)(1.0), ValueError, "speed"),
    ("gapped-rule-base", lambda: gapped_system(True), ValueError, "no rule fires"),
    (
        "degenerate-triangle",
        lambda: MembershipFunction("triangular", (1, 0, 2)),
        ValueError,
        "a <= b <= c",
    ),
    ("fuzzy-input-nan", lambda: T.FuzzyCompensator()([NAN, 0.0]), ValueError, "finite"),
    (
        "fuzzy-strict-outside",
        lambda: Mamdani(*_compensator_parts(), clip=False).evaluate([1.5]),
        ValueError,
        "outside universe",
    ),
    (
        "k_omega-reversed",
        lambda: sim(
            ctrl=T.TaylorMPC(h=0.1), t_final=5.0, plant=T.PlantMismatch(-1.0, 1.0)
        ),
        RuntimeError,
        "diverged",
    ),
    (
        "unknown-keyword",
        lambda: T.simulate(LAW, REF, (0, 0, 0), t_final=1.0, dt=0.1, step=0.1),
        TypeError,
        "step",
    ),
    ("limits-not-object", lambda: sim(limits={"v_max": 1.0}), TypeError, "limits"),
    (
        "delay-negative",
        lambda: sim(measurement_delay=-1),
        ValueError,
        "measurement_delay",
    ),
]


# -- the argument checks of every public function (one row each) ------------------

SAMPLE0 = REF(0.0)
Q0 = [0.0, 2.0, 0.7]


def sim_(**overrides):
    kwargs = {"t_final": 1.0, "dt": 0.01}
    kwargs.update(overrides)
    q0 = kwargs.pop("q0", Q0)
    return T.simulate(LAW, REF, q0, **kwargs)


def MC(**overrides):
    import tsfmpc.montecarlo

    kwargs = {"t_final": 1.0, "dt": 0.1}
    kwargs.update(overrides)
    return tsfmpc.montecarlo.monte_carlo(LAW, REF, np.zeros((2, 3)), **kwargs)


ARGUMENT_CHECKS = [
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
        lambda: LAW(0.0, [np.nan, 0, 0], SAMPLE0),
        ValueError,
        "`q` must be finite",
    ),
    (
        "mpc-q-shape",
        lambda: LAW(0.0, [0, 0, 0, 0], SAMPLE0),
        ValueError,
        "`q` must have shape",
    ),
    ("sim-dt-zero", lambda: sim_(dt=0.0), ValueError, "`dt` must be positive"),
    ("sim-dt-negative", lambda: sim_(dt=-0.01), ValueError, "`dt`"),
    (
        "sim-t_final-zero",
        lambda: sim_(t_final=0.0),
        ValueError,
        "`t_final` must be positive",
    ),
    (
        "sim-t_final-not-multiple",
        lambda: sim_(t_final=1.005, dt=0.01),
        ValueError,
        "`t_final` must be a positive multiple of `dt`",
    ),
    (
        "sim-period-not-multiple",
        lambda: sim_(control_period=0.015),
        ValueError,
        "`control_period` must be a positive multiple",
    ),
    (
        "sim-period-negative",
        lambda: sim_(control_period=-0.01),
        ValueError,
        "`control_period`",
    ),
    ("sim-q0-shape", lambda: sim_(q0=[0, 0]), ValueError, "`q0` must have shape"),
    (
        "sim-q0-3d",
        lambda: sim_(q0=np.zeros((2, 2, 3))),
        ValueError,
        r"`q0` must have shape \(3,\) or \(N, 3\)",
    ),
    ("sim-q0-nan", lambda: sim_(q0=[0, np.nan, 0]), ValueError, "`q0` must be finite"),
    (
        "sim-noise-negative",
        lambda: sim_(measurement_noise=-1, rng=0),
        ValueError,
        "`measurement_noise`",
    ),
    (
        "sim-noise-shape",
        lambda: sim_(measurement_noise=[1, 2], rng=0),
        ValueError,
        "`measurement_noise`",
    ),
    (
        "sim-noise-no-rng",
        lambda: sim_(measurement_noise=0.1),
        ValueError,
        "`rng` must be given",
    ),
    ("sim-record-every", lambda: sim_(record_every=0), ValueError, "`record_every`"),
    (
        "sim-record-every-divides",
        lambda: sim_(record_every=7),
        ValueError,
        "`record_every` must divide",
    ),
    (
        "sim-plant-type",
        lambda: sim_(plant=(1, 1)),
        TypeError,
        "`plant` must be a PlantMismatch",
    ),
    ("sim-unknown-kw", lambda: sim_(horizon=3), TypeError, "horizon"),
    (
        "sim-controller-not-callable",
        lambda: T.simulate(3, REF, Q0, t_final=1, dt=0.1),
        TypeError,
        "`controller` must be callable",
    ),
    (
        "sim-controller-bad-shape",
        lambda: T.simulate(lambda t, q, r: np.zeros(3), REF, Q0, t_final=1, dt=0.1),
        ValueError,
        "controller must return u of shape",
    ),
    (
        "sim-controller-nan",
        lambda: T.simulate(
            lambda t, q, r: np.full(2, np.nan), REF, Q0, t_final=1, dt=0.1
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
    ("ref-call-t-nan", lambda: REF(np.nan), ValueError, "`t` must be finite"),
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
        lambda: T.wheel_speeds_from_unicycle([1, 0], wheel_radius=0, track=1),
        ValueError,
        "`wheel_radius`",
    ),
    # -- nothing silent (strings, complex, overflow, degenerate counts) --
    (
        "q0-strings",
        lambda: sim_(q0=["1", "0", "1.5"]),
        TypeError,
        "`q0` must hold real numbers",
    ),
    (
        "q0-complex",
        lambda: sim_(q0=[1 + 2j, 0, 0]),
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
    ("q0-empty-batch", lambda: sim_(q0=np.zeros((0, 3))), ValueError, "N >= 1"),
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
            LAW, REF, np.zeros((0, 3)), t_final=1.0, dt=0.1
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
        lambda: sim_(q0=np.zeros((10**6, 3)), t_final=2.0, dt=1e-3),
        MemoryError,
        "record_every",
    ),
    (
        "memory-limit-negative",
        lambda: sim_(memory_limit=-1.0),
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
RAISED += ARGUMENT_CHECKS


# -- files: what is read is checked, what is written is whole ---------------------


def in_tmp(action):
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as folder:
        return action(Path(folder))


def _saved(folder, **info):
    import json

    res = sim_(t_final=0.1, dt=0.01)
    path = res.save(folder / "r.npz")
    with np.load(path) as data:
        stored = {k: data[k] for k in data.files}
    stored["info"] = np.array(json.dumps({**json.loads(str(stored["info"])), **info}))
    np.savez(folder / "bad.npz", **stored)
    return T.SimulationResult.load(folder / "bad.npz")


def _table():
    return T.montecarlo.StudyTable({"x": np.array([1.0])}, {"ok": 1})


FILES = [
    (
        "load-newer-format",
        lambda: in_tmp(lambda d: _saved(d, format="tsfmpc.SimulationResult/9")),
        ValueError,
        "newer tsfmpc",
    ),
    (
        "load-success-not-bool",
        lambda: in_tmp(lambda d: _saved(d, success="no")),
        ValueError,
        "`success`",
    ),
    (
        "load-a-text-file",
        lambda: in_tmp(
            lambda d: (
                (d / "x.npz").write_text("hi") and T.SimulationResult.load(d / "x.npz")
            )
        ),
        ValueError,
        "not a saved SimulationResult",
    ),
    (
        "save-onto-a-folder",
        lambda: in_tmp(
            lambda d: ((d / "f.npz").mkdir(), sim_(t_final=0.1).save(d / "f.npz"))
        ),
        IsADirectoryError,
        "must be a file",
    ),
    (
        "to_csv-json-suffix",
        lambda: in_tmp(lambda d: _table().to_csv(d / "t.json")),
        ValueError,
        r"must end in \.csv",
    ),
    (
        "to_csv-metadata-not-json",
        lambda: in_tmp(
            lambda d: T.montecarlo.StudyTable(
                {"x": np.ones(1)}, {"f": object()}
            ).to_csv(d / "t.csv")
        ),
        ValueError,
        "JSON-serializable",
    ),
    (
        "staged-folder-not-ours",
        lambda: in_tmp(
            lambda d: (
                (d / "mine.txt").write_text("x"),
                T.paper.reproduce(d, quick=True),
            )
        ),
        FileExistsError,
        "not empty",
    ),
]
RAISED += FILES
#: the reliability round's reproducers (tests/test_control_loop.py, test_paths.py,
#: test_workload.py and test_result_io.py hold the full tests)
RELIABILITY = [
    (
        "limits-apply-one-inf",
        lambda: T.ActuatorLimits(v_max=1, omega_max=1).apply_one(np.inf, 0.0),
        ValueError,
        "`v` must be finite",
    ),
    (
        "speed-bound-none",
        lambda: T.TURTLEBOT3_BURGER.speed_bound(None),
        TypeError,
        "`curvature`",
    ),
    (
        "feasible-path-near-cusp",
        lambda: T.feasible_path(
            [[0, 0], [1, 0], [2, 0.001], [1, 0]], T.TURTLEBOT3_BURGER, accel_max=0.5
        ),
        ValueError,
        "cusp",
    ),
    (
        "feasible-path-spacing-1e-7",
        lambda: T.feasible_path(
            [[0, 0], [1, 0], [1, 1]], T.TURTLEBOT3_BURGER, accel_max=0.5, spacing=1e-7
        ),
        ValueError,
        "`spacing`",
    ),
    ("mc-dt-1e-300", lambda: MC(dt=1e-300), ValueError, "steps is beyond"),
    ("mc-t-final-1e300", lambda: MC(t_final=1e300), ValueError, "steps is beyond"),
    (
        "max-stable-ratio-passes-1e7",
        lambda: T.max_stable_ratio(3.5, passes=10**7),
        ValueError,
        "`passes`",
    ),
    (
        "huge-int-h",
        lambda: T.TaylorMPC(h=10**400),
        ValueError,
        "`h` must be finite",
    ),
    (
        "reference-as-controller",
        lambda: T.simulate(REF, REF, (0.0, 2.0, 0.7), t_final=0.1, dt=0.01),
        TypeError,
        "`controller` must be callable as controller",
    ),
    (
        "trajectory-as-sample",
        lambda: LAW(0.0, np.zeros((4, 3)), REF),
        TypeError,
        "`ref` must be a ReferenceSample",
    ),
    (
        "batch-4-poses-5-samples",
        lambda: LAW(0.0, np.zeros((4, 3)), REF(np.zeros(5))),
        ValueError,
        "one per robot",
    ),
    (
        "wilson-trials-1e400",
        lambda: T.montecarlo.wilson_interval(3, 10**400),
        ValueError,
        "`trials` must be an int in",
    ),
    (
        "membership-nan",
        lambda: tsfmpc.fuzzy.triangular(np.nan, 0.0, 1.0, 2.0),
        ValueError,
        "`x` must be finite",
    ),
]
RAISED += RELIABILITY


def _compensator_parts():
    system = T.FuzzyCompensator().system
    return system.inputs, system.outputs, system.rules


def _warn_ts_over_h():
    with pytest.warns(UserWarning, match="exceeds the largest stable period"):
        res = sim(control_period=0.3, t_final=6.0, dt=0.01, ignore_errors=True)
    return not res.success and res.status == T.Status.DIVERGED


def _warn_fallback():
    with pytest.warns(UserWarning, match="no rule fired"):
        out = gapped_system(False).evaluate([[0.5]])
    return out.value[0, 0] == 0.0 and out.n_fallback == 1


def _warn_saturation():
    with pytest.warns(UserWarning, match="actuator limits acted"):
        res = sim(limits=T.ActuatorLimits(v_max=0.1))
    return res.saturated_fraction > 0.25 and np.all(np.abs(res.u[:, 0]) <= 0.1 + 1e-12)


def _warn_chatter():
    ref = T.from_curve(
        lambda t: np.stack([0.7 * t * np.cos(0.3), 0.7 * t * np.sin(0.3)], -1)
    )
    with pytest.warns(UserWarning, match="changes sign"):
        res = sim(ref=ref, q0=ref(0.0).q + [0, 0.3, 0], t_final=5.0)
    return np.ptp(np.diff(res.u[:, 0])) > 1.0  # the chatter it warns about


def _limit_straight():
    ref = T.line(speed=1.0)
    with pytest.warns(UserWarning, match="straight"):
        res = sim(ref=ref, q0=ref(0.0).q + [0.0, 0.3, 0.0], t_final=10.0)
    return abs(abs(res.e[-1, 1]) - 0.3) < 1e-9  # e_y frozen (C1)


def _limit_clipped_fuzzy_input():
    out = T.FuzzyCompensator().system.evaluate([[5.0], [-5.0]])
    return out.n_clipped == 2 and np.allclose(
        out.value[:, 0], [0.8333, -0.8333], atol=1e-3
    )


def _limit_huge_theta():
    a = LAW(0.0, Q + [0, 0, 1e6 * 2 * np.pi], SAMPLE)
    return np.allclose(a, LAW(0.0, Q, SAMPLE), rtol=1e-6)


def _limit_read_only():
    q = Q.copy()
    q.setflags(write=False)
    return np.array_equal(LAW(0.0, q, SAMPLE), LAW(0.0, Q.copy(), SAMPLE))


def _limit_lists_and_ints():
    return np.allclose(
        LAW(0, [1, 2, 0], SAMPLE), LAW(0.0, np.array([1.0, 2.0, 0.0]), SAMPLE)
    )


def _limit_sign_at_zero():
    # omega_r = 0 exactly: s = sgn(0) = 0 (documented); v ignores e_y
    return np.allclose(law(e=(0.0, 0.3, 0.0), w=0.0), [1.0, 0.0])


WARNED = [
    ("Ts/h-3", _warn_ts_over_h),
    ("fuzzy-empty-aggregate", _warn_fallback),
    ("saturation-most-samples", _warn_saturation),
    ("omega_r-round-off-chatter", _warn_chatter),
]


def _limit_one_robot_diverges():
    # a reversed speed gain on robot 1: it is stopped and named, robot 0 finishes
    ref = T.circle()
    q0 = np.repeat(ref(0.0).q[None], 2, axis=0)
    plant = T.PlantMismatch(k_v=np.array([1.0, -1.0]))
    res = T.simulate(
        LAW, ref, q0, t_final=4.0, dt=0.01, plant=plant, divergence_bound=2.0,
        ignore_errors=True,
    )  # fmt: skip
    return res.success.tolist() == [True, False] and res.failed_robots == [1]


LIMITATION = [
    ("batch-one-robot-diverges", _limit_one_robot_diverges),
    ("straight-line-e_y", _limit_straight),
    ("fuzzy-input-out-of-universe", _limit_clipped_fuzzy_input),
    ("theta-1e6-turns", _limit_huge_theta),
    ("read-only-arrays", _limit_read_only),
    ("ints-and-lists", _limit_lists_and_ints),
    ("omega_r-exactly-zero", _limit_sign_at_zero),
]


@pytest.mark.parametrize(
    ("thunk", "exc", "match"), [c[1:] for c in RAISED], ids=[c[0] for c in RAISED]
)
def test_raised(thunk, exc, match):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # only the exception counts here
        with pytest.raises(exc, match=match):
            thunk()


@pytest.mark.parametrize(
    "check",
    [c[1] for c in WARNED + LIMITATION],
    ids=[c[0] for c in WARNED + LIMITATION],
)
def test_warned_or_flagged_with_a_checked_outcome(check):
    assert check()


def test_the_matrix_is_large_enough():
    assert len(RAISED) + len(WARNED) + len(LIMITATION) >= 120
    ids = [c[0] for c in RAISED + WARNED + LIMITATION]
    assert len(ids) == len(set(ids)), "case ids must be unique"


if __name__ == "__main__":
    total = len(RAISED) + len(WARNED) + len(LIMITATION)
    print(
        f"{total} cases: raised {len(RAISED)}, warned with fallback {len(WARNED)}, "
        f"flagged limitation or accepted input {len(LIMITATION)}, silent 0, hang 0 "
        "(run the tests to check the last two)"
    )
