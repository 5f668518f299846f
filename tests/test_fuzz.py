"""Fuzz the public API: every call raises a named error or returns finite numbers.

Each target draws hostile arguments (NaN, inf, huge and tiny values, ints, bools,
strings, complex numbers, None, ragged lists, arrays of wrong shapes; and the red
team's classes: objects of the wrong type where a controller, a reference, a
sample or limits belong, Python ints beyond float range, batches of mismatched
sizes, float32 values and arrays, 0-d arrays) and calls one public entry point.
An outcome is acceptable when the call

* returns, and every number it returns is finite; or
* raises ``ValueError``, ``TypeError`` or ``MemoryError`` whose message names
  what was wrong (a backquoted argument name, or the reference/input it is
  about).

Anything else is a finding: a silent non-finite output, another exception
(``IndexError``, ``ZeroDivisionError``, a numpy ``RuntimeWarning`` turned into
an error), a message that names nothing, or a call over 10 s (a hang). The
findings that are exceptions are the obscure crashes, counted by class.

In the suite each target gets 500 examples (derandomized; fewer for the
targets that run studies, see ``SUITE_EXAMPLES``). As a script it runs a longer
campaign and prints the counts::

    python tests/test_fuzz.py --examples 30000
"""

from __future__ import annotations

import argparse
import math
import re
import time
import warnings
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import seed as hypothesis_seed
from hypothesis import strategies as st

import tsfmpc as T
import tsfmpc.fuzzy
import tsfmpc.montecarlo
from tsfmpc.montecarlo import wilson_interval

# -- hostile values ----------------------------------------------------------------

SPECIAL = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    math.nan,
    math.inf,
    -math.inf,
    1e308,
    -1e308,
    1e-308,
    5e-324,
    1e160,
    2.0**53,
    0.1,
    3.0,
]
#: the red team's classes: ints beyond float range, float32, 0-d arrays
EXOTIC = [
    10**400,
    -(10**400),
    2**1024,
    np.float32(1.5),
    np.float32("nan"),
    np.array(0.5),
    np.array(np.inf),
    np.array(3),
    np.float16(2.0),
]
scalars = st.one_of(
    st.sampled_from(SPECIAL),
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(-(10**6), 10**6),
    st.booleans(),
    st.sampled_from(["1", "", "nan", None, 1 + 2j, b"x"]),
    st.sampled_from(EXOTIC),
)
finite_floats = st.floats(-1e3, 1e3, allow_nan=False)


def vectors(size: int) -> st.SearchStrategy[Any]:
    """Draw a pose-like argument: mostly right-sized, sometimes hostile."""
    return st.one_of(
        st.lists(finite_floats, min_size=size, max_size=size),
        st.lists(scalars, min_size=size, max_size=size),
        st.lists(scalars, min_size=0, max_size=size + 2),
        st.builds(
            lambda n, fill: np.full((n, size), fill),
            st.integers(0, 4),
            st.sampled_from(SPECIAL),
        ),
        st.builds(lambda: np.zeros((size, 1))),
        st.builds(lambda: [[0.0] * size, [0.0] * (size - 1)]),  # ragged
        st.builds(  # float32 batches
            lambda n, fill: np.full((n, size), fill, dtype=np.float32),
            st.integers(1, 4),
            st.sampled_from([0.0, 1.0, 3e38, np.inf]),
        ),
        st.builds(lambda: np.array(1.0)),  # 0-d
        st.lists(st.sampled_from(EXOTIC), min_size=size, max_size=size),
        scalars,
    )


# -- the targets ---------------------------------------------------------------------

REF = T.figure_eight()
CONTROLLERS = ["taylor", "tsfmpc", "lookahead", "kanayama", "lqr"]
REFERENCES = ["figure_eight", "limacon", "circle", "line", "spin"]


def _not_long(x: Any) -> bool:
    real = isinstance(x, (int, float)) and not isinstance(x, bool)
    return not (real and 50.0 < abs(x) < math.inf)


def ref_sample(t: Any) -> Any:
    return REF(t)


#: objects of the wrong type, where a controller, a reference, a sample belong
OBJECTS = [
    T.TaylorMPC(h=0.1),
    T.figure_eight(),
    REF(0.0),
    REF(np.zeros(5)),  # a batch of 5 reference samples
    T.TURTLEBOT3_BURGER,
    "taylor",
    None,
    3.0,
    np.zeros(3),
    object(),
    len,
]
objects = st.sampled_from(OBJECTS)
#: batches of mismatched sizes: poses of n robots, reference samples of m
batch_poses = st.builds(lambda n: np.zeros((n, 3)), st.integers(1, 5))
batch_samples = st.builds(lambda m: REF(np.zeros(m)), st.integers(1, 5))


def control_loop(controller: Any, reference: Any, stamps: Any, poses: Any) -> Any:
    """Build a ControlLoop and step it; `step` must never raise."""
    loop = T.ControlLoop(controller, reference)
    out = []
    for stamp, pose in zip(stamps, poses, strict=False):
        try:
            out.append(loop.step(stamp, pose))
        except Exception as exc:  # a finding of its own kind
            raise AssertionError(f"ControlLoop.step raised {exc!r}") from None
    return [(c.v, c.omega) for c in out]


TARGETS: dict[str, tuple[Callable[..., Any], dict[str, st.SearchStrategy[Any]]]] = {
    "wrap_angle": (T.wrap_angle, {"a": st.one_of(scalars, vectors(3))}),
    "unicycle": (
        lambda q, u: T.unicycle(0.0, q, u),
        {"q": vectors(3), "u": vectors(2)},
    ),
    "tracking_error": (T.tracking_error, {"q": vectors(3), "q_ref": vectors(3)}),
    "error_dynamics": (
        lambda e, u, v_ref, omega_ref: T.error_dynamics(e, u, v_ref, omega_ref),
        {"e": vectors(3), "u": vectors(2), "v_ref": scalars, "omega_ref": scalars},
    ),
    "wheel_speeds": (
        lambda u, r, b: T.wheel_speeds_from_unicycle(u, wheel_radius=r, track=b),
        {"u": vectors(2), "r": scalars, "b": scalars},
    ),
    "tsmpc_input": (
        lambda e, v_ref, omega_ref, h, db: T.tsmpc_input(
            e, v_ref, omega_ref, h=h, omega_deadband=db
        ),
        {
            "e": vectors(3),
            "v_ref": scalars,
            "omega_ref": scalars,
            "h": scalars,
            "db": scalars,
        },
    ),
    "controllers": (
        lambda kind, h, q, t, period: {
            "taylor": lambda: T.TaylorMPC(h=h, period=period),
            "tsfmpc": lambda: T.TSFMPC(h=h, period=period),
            "lookahead": lambda: T.LookaheadTaylorMPC(h=h, period=period),
            "kanayama": lambda: T.Kanayama(k_x=h, period=period),
            "lqr": lambda: T.LQRTracker(min_speed=h, period=period),
        }[kind]()(0.0, q, ref_sample(t)),
        {
            "kind": st.sampled_from(
                ["taylor", "tsfmpc", "lookahead", "kanayama", "lqr"]
            ),
            "h": scalars,
            "q": vectors(3),
            "t": st.one_of(finite_floats, scalars),
            "period": st.one_of(st.none(), scalars),
        },
    ),
    "references": (
        lambda kind, p, t: {
            "figure_eight": lambda: T.figure_eight(amplitude=p),
            "limacon": lambda: T.limacon(radius=p),
            "circle": lambda: T.circle(radius=p),
            "line": lambda: T.line(speed=p),
            "spin": lambda: T.spin(rate=p),
        }[kind]()(t),
        {
            "kind": st.sampled_from(
                ["figure_eight", "limacon", "circle", "line", "spin"]
            ),
            "p": scalars,
            "t": st.one_of(scalars, vectors(4)),
        },
    ),
    "metrics": (
        lambda kind, t, e: {
            "rmse": lambda: T.rmse(e),
            "iae": lambda: T.iae(t, e),
            "ise": lambda: T.ise(t, e),
        }[kind](),
        {
            "kind": st.sampled_from(["rmse", "iae", "ise"]),
            "t": vectors(3),
            "e": vectors(3),
        },
    ),
    "lqr_gain": (T.lqr_gain, {"v_ref": scalars, "omega_ref": scalars}),
    "max_stable_ratio": (
        lambda omega_h, k_v, k_omega: T.max_stable_ratio(
            omega_h, k_v=k_v, k_omega=k_omega
        ),
        {"omega_h": scalars, "k_v": scalars, "k_omega": scalars},
    ),
    "wilson_interval": (
        wilson_interval,
        {"successes": scalars, "trials": scalars, "z": scalars},
    ),
    "compensator": (
        lambda y, e_y, v_ref: T.FuzzyCompensator()(y, e_y, v_ref),
        {"y": vectors(2), "e_y": scalars, "v_ref": scalars},
    ),
    "simulate": (
        lambda q0, h, t_final, dt, noise, every: T.simulate(
            T.TaylorMPC(h=h),
            REF,
            q0,
            t_final=t_final,
            dt=dt,
            measurement_noise=noise,
            rng=0,
            record_every=every,
            ignore_errors=True,
        ),
        {
            "q0": vectors(3),
            "h": st.one_of(st.just(0.1), scalars),
            # a legitimately long run is not a hang: durations up to 50 s
            "t_final": st.one_of(st.just(0.2), scalars.filter(_not_long)),
            "dt": st.one_of(st.just(0.01), scalars),
            "noise": st.one_of(st.just(0.0), scalars),
            "every": st.one_of(st.just(1), scalars),
        },
    ),
    # -- the red team's classes, on the entry points they named --------------
    "controller_objects": (
        lambda kind, q, ref: {
            "taylor": T.TaylorMPC(h=0.1),
            "tsfmpc": T.TSFMPC(h=0.1),
            "kanayama": T.Kanayama(),
            "lqr": T.LQRTracker(),
            "midsample": T.MidSample(T.Kanayama(), period=0.1),
        }[kind](0.0, q, ref),
        {
            "kind": st.sampled_from(
                ["taylor", "tsfmpc", "kanayama", "lqr", "midsample"]
            ),
            "q": st.one_of(batch_poses, vectors(3)),
            "ref": st.one_of(batch_samples, objects),
        },
    ),
    "simulate_objects": (
        lambda controller, reference, q0, limits: T.simulate(
            controller,
            reference,
            q0,
            t_final=0.1,
            dt=0.01,
            limits=limits,
            ignore_errors=True,
        ),
        {
            "controller": st.one_of(st.just(T.TaylorMPC(h=0.1)), objects),
            "reference": st.one_of(st.just(REF), objects),
            "q0": st.one_of(batch_poses, vectors(3)),
            "limits": st.one_of(st.none(), st.just(T.TURTLEBOT3_BURGER), objects),
        },
    ),
    "monte_carlo": (
        lambda e0, t_final, dt, chunk: T.montecarlo.monte_carlo(
            T.TaylorMPC(h=0.1), REF, e0, t_final=t_final, dt=dt, chunk_size=chunk
        ),
        {
            "e0": st.one_of(st.just(np.zeros((2, 3))), vectors(3)),
            "t_final": st.one_of(st.just(0.1), scalars.filter(_not_long)),
            "dt": st.one_of(st.just(0.01), scalars),
            "chunk": st.one_of(st.just(10), scalars),
        },
    ),
    "control_loop": (
        control_loop,
        {
            "controller": st.one_of(st.just(T.TaylorMPC(h=0.1)), objects),
            "reference": st.one_of(st.just(T.circle()), objects),
            "stamps": st.lists(st.one_of(finite_floats, scalars), max_size=6),
            "poses": st.lists(vectors(3), max_size=6),
        },
    ),
    "limits": (
        lambda v_max, omega_max, mode, v, w, kappa: (
            lambda: T.ActuatorLimits(v_max=v_max, omega_max=omega_max).apply_one(v, w),
            lambda: T.TURTLEBOT3_BURGER.speed_bound(kappa),
            lambda: T.TURTLEBOT3_BURGER.apply(v),
        )[mode](),
        {
            "v_max": st.one_of(st.just(1.0), scalars),
            "omega_max": st.one_of(st.just(1.0), scalars),
            "mode": st.integers(0, 2),
            "v": st.one_of(scalars, vectors(2)),
            "w": scalars,
            "kappa": st.one_of(scalars, vectors(3), objects),
        },
    ),
    "feasible_path": (
        lambda points, headroom, spacing, accel: T.feasible_path(
            points,
            T.TURTLEBOT3_BURGER,
            accel_max=accel,
            headroom=headroom,
            spacing=spacing,
        ),
        {
            "points": st.one_of(
                st.just([[0, 0], [1, 0], [1, 1]]),
                st.lists(
                    st.lists(st.floats(-3, 3), min_size=2, max_size=2),
                    min_size=2,
                    max_size=5,
                ),
                vectors(2),
            ),
            "headroom": st.one_of(st.just(0.1), scalars),
            "spacing": st.one_of(st.just(0.05), scalars),
            "accel": st.one_of(st.just(0.5), scalars),
        },
    ),
    "membership": (
        lambda kind, x, a, b, c: {
            "triangular": lambda: T.fuzzy.triangular(x, a, b, c),
            "trapezoidal": lambda: T.fuzzy.trapezoidal(x, a, b, b, c),
            "gaussian": lambda: T.fuzzy.gaussian(x, a, c),
        }[kind](),
        {
            "kind": st.sampled_from(["triangular", "trapezoidal", "gaussian"]),
            "x": st.one_of(scalars, vectors(3)),
            "a": st.one_of(st.just(-1.0), scalars),
            "b": st.one_of(st.just(0.0), scalars),
            "c": st.one_of(st.just(1.0), scalars),
        },
    ),
    "rk4_step": (
        lambda q, u, dt: T.rk4_step(T.unicycle, 0.0, q, u, dt),
        {"q": vectors(3), "u": vectors(2), "dt": st.one_of(st.just(0.1), scalars)},
    ),
    "poses_from_errors": (
        lambda q_ref, errors: T.montecarlo.poses_from_errors(q_ref, errors),
        {"q_ref": vectors(3), "errors": st.one_of(vectors(3), batch_poses)},
    ),
}

# -- classifying an outcome --------------------------------------------------------

NAMED = re.compile(r"`[A-Za-z_][\w.]*`|reference|input|record|rule|universe")
HANG = 10.0


def numbers_in(value: Any) -> list[Any]:
    """Every numeric array or number inside a return value."""
    if isinstance(value, T.SimulationResult):
        ok = np.atleast_1d(value.success)
        parts = [value.t, value.q_ref, value.v_ref, value.omega_ref]
        if ok.all():
            parts += [value.q, value.e, value.u, value.q_measured]
        return parts
    if isinstance(value, T.ReferenceSample):
        return [value.t, value.q, value.v, value.omega]
    if isinstance(value, (tuple, list)):
        return [n for v in value for n in numbers_in(v)]
    if isinstance(value, (int, float, np.ndarray, np.generic)):
        return [value]
    return []


def outcome(call: Callable[[], Any]) -> str:
    """Classify one call: 'finite', 'refused', or a finding."""
    start = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # a numpy warning is a finding, ...
            # ... a documented UserWarning (a bound exceeded, saturation) is not
            warnings.simplefilter("ignore", UserWarning)
            value = call()
    except AssertionError as exc:  # a target's own check (ControlLoop.step raised)
        kind = f"unexpected {exc}".split("(")[0]
    except (ValueError, TypeError, MemoryError) as exc:
        kind = "refused" if NAMED.search(str(exc)) else "error without a message"
    except Exception as exc:
        kind = f"unexpected {type(exc).__name__}"
    else:
        numbers = numbers_in(value)
        finite = all(np.all(np.isfinite(np.asarray(n, dtype=float))) for n in numbers)
        kind = "finite" if finite else "silent non-finite"
    if time.perf_counter() - start > HANG:
        return "hang over 10 s"
    return kind


ACCEPTABLE = {"finite", "refused"}


def run_target(name: str, examples: int, seed: int) -> Counter[str]:
    function, strategies = TARGETS[name]
    counts: Counter[str] = Counter()
    findings: list[str] = []

    @settings(
        max_examples=examples,
        derandomize=seed == 0,
        database=None,
        deadline=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(st.fixed_dictionaries(strategies))
    @hypothesis_seed(seed)
    def probe(kwargs: dict[str, Any]) -> None:
        kind = outcome(lambda: function(**kwargs))
        counts[kind] += 1
        if kind not in ACCEPTABLE and len(findings) < 5:
            findings.append(f"{kind}: {name}({kwargs!r})")

    probe()
    counts["_findings"] = 0
    for line in findings:
        print(line)
    return counts


#: examples in the suite where 500 would cost CI more than a few seconds (the
#: red team's classes: the campaign of the script runs them at length)
SUITE_EXAMPLES = {
    "monte_carlo": 100,
    "simulate_objects": 150,
    "control_loop": 150,
    "controller_objects": 200,
    "feasible_path": 200,
    "limits": 200,
    "membership": 200,
    "rk4_step": 200,
    "poses_from_errors": 200,
}


@pytest.mark.parametrize("name", sorted(TARGETS))
def test_public_api_refuses_clearly_or_returns_finite_numbers(name):
    examples = SUITE_EXAMPLES.get(name, 500)
    counts = run_target(name, examples=examples, seed=0)
    bad = {k: v for k, v in counts.items() if k not in ACCEPTABLE and v}
    assert not bad, bad
    assert counts["finite"] + counts["refused"] >= examples


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=20000, help="in all")
    parser.add_argument(
        "--seed", type=int, default=7, help="the campaign's seed (0: derandomized)"
    )
    args = parser.parse_args()
    per_target = max(1, math.ceil(args.examples / len(TARGETS)))
    total: Counter[str] = Counter()
    print("| target | calls | finite | refused | findings |")
    print("|---|---|---|---|---|")
    for name in sorted(TARGETS):
        counts = run_target(name, per_target, args.seed)
        counts.pop("_findings", None)
        bad = sum(v for k, v in counts.items() if k not in ACCEPTABLE)
        print(
            f"| {name} | {sum(counts.values())} | {counts['finite']} | "
            f"{counts['refused']} | {bad} |",
            flush=True,
        )
        total.update(counts)
    print(f"\nall targets: {sum(total.values())} calls")
    for kind, n in sorted(total.items()):
        print(f"  {kind}: {n}")
    crashes = {k: n for k, n in total.items() if k.startswith("unexpected")}
    crashes["error without a message"] = total["error without a message"]
    print(f"silent non-finite: {total['silent non-finite']}")
    print(f"over 10 s: {total['hang over 10 s']}")
    print(f"obscure crashes: {sum(crashes.values())} {dict(sorted(crashes.items()))}")


if __name__ == "__main__":
    main()
