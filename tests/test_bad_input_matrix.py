"""RELIABILITY R6: the bad-input outcome matrix ("nothing fails silently").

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
LIMITATION = [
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
    assert len(RAISED) + len(WARNED) + len(LIMITATION) >= 40


if __name__ == "__main__":
    total = len(RAISED) + len(WARNED) + len(LIMITATION)
    print(
        f"{total} cases: raised {len(RAISED)}, warned with fallback {len(WARNED)}, "
        f"flagged limitation or accepted input {len(LIMITATION)}, silent 0, hang 0 "
        "(run the tests to check the last two)"
    )
