"""Speed of a robot's loop: one ControlLoop step, and the references' float path.

Run: ``python benchmarks/bench_control_loop.py``. Prints the best of several
repeats (the machine's capability rather than its noise). A step is the whole
work of one odometry message: the checks on the pose, the reference at the
stamp (plus the controller's lead), the law, the TurtleBot3 Burger's limits
and the log entry.
"""

from __future__ import annotations

import timeit

import numpy as np

import tsfmpc

U_TURN = [
    [0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.5, 0.0], [1.7, 0.05],
    [1.75, 0.15], [1.7, 0.25], [1.5, 0.3], [1.0, 0.3], [0.5, 0.3],
]  # fmt: skip


def best(stmt, number: int, repeat: int = 7) -> float:
    """Return the best time per call in seconds."""
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number


def step_time(controller, reference) -> float:
    """Return the time of one ControlLoop step (a new stamp every call)."""
    loop = tsfmpc.ControlLoop(
        controller, reference, limits=tsfmpc.TURTLEBOT3_BURGER, t0=0.0, log_size=10**6
    )
    pose = tuple((reference(0.5).q + [0.01, -0.01, 0.02]).tolist())
    clock = iter(np.arange(10**7) * 1e-6 + 0.5)  # 1 us apart: inside any t_max
    return best(lambda: loop.step(next(clock), pose), 20000)


def main() -> None:
    print("ControlLoop.step (reference + law + limits + log), one robot:")
    ref = tsfmpc.figure_eight(amplitude=1.0, period=80.0)
    for controller in (
        tsfmpc.TaylorMPC(h=0.2),
        tsfmpc.TaylorMPC(h=0.2, period=0.02),
        tsfmpc.TSFMPC(h=0.2, period=0.02),
        tsfmpc.Kanayama(period=0.02),
        tsfmpc.LookaheadTaylorMPC(h=0.2, period=0.02),
    ):
        target = (
            "  (target <= 10 us)" if repr(controller).startswith("TaylorMPC") else ""
        )
        name = type(controller).__name__ + ("(period)" if controller.period else "")
        print(f"  {name:28s} {step_time(controller, ref) * 1e6:7.2f} us{target}")

    print("reference at one time: evaluate_one (floats) against reference(t):")
    references = {
        "figure_eight": tsfmpc.figure_eight(),
        "limacon": tsfmpc.limacon(),
        "circle": tsfmpc.circle(),
        "line": tsfmpc.line(),
        "spin": tsfmpc.spin(),
        "from_waypoints": tsfmpc.from_waypoints(U_TURN, speed=0.2),
        "feasible_path": tsfmpc.feasible_path(
            U_TURN, tsfmpc.TURTLEBOT3_BURGER, accel_max=0.5
        ),
    }
    for name, reference in references.items():
        one = best(lambda r=reference: r.evaluate_one(1.234), 50000)
        array = best(lambda r=reference: r(1.234), 5000)
        print(
            f"  {name:16s} {one * 1e6:6.2f} us  (target <= 3 us)   "
            f"reference(t): {array * 1e6:6.1f} us"
        )
    limits = tsfmpc.TURTLEBOT3_BURGER
    one = best(lambda: limits.apply_one(0.3, 1.0, (0.1, 0.2), 0.02), 50000)
    u, prev = np.array([0.3, 1.0]), np.array([0.1, 0.2])
    array = best(lambda: limits.apply(u, prev, 0.02), 5000)
    print(
        f"ActuatorLimits.apply_one: {one * 1e6:.2f} us "
        f"(apply on arrays: {array * 1e6:.1f} us)"
    )


if __name__ == "__main__":
    main()
