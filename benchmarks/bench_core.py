"""Speed of the closed-form law, the references and the simulator.

Run: ``python benchmarks/bench_core.py`` (``--quick`` for fewer repeats).
Every figure is printed beside an *anchor*: the same computation written
plainly, as one would without the library (Python floats with :mod:`math` for
one robot, a numpy loop for a batch; the law of Eqs. 18-19 and a classical RK4
with its four evaluations of the unicycle, the divergence check), measured in
the same run, and the ratio library / anchor. On a loaded machine the
absolute times move, the ratio much less. Times are the best of several
repeats (the machine's capability rather than its noise), a figure's repeats
alternating with its anchor's (both see the same moments of a machine whose
speed drifts). A call's repeats are short (a few ms) and spread over the
whole section (see best_spread). The references' anchor is their own float path
``evaluate_one``.
"""

from __future__ import annotations

import gc
import math
import os
import sys
import time
import timeit

import numpy as np

import tsfmpc as T
from tsfmpc.executors import process_pool

U_TURN = [
    [0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.5, 0.0], [1.7, 0.05],
    [1.75, 0.15], [1.7, 0.25], [1.5, 0.3], [1.0, 0.3], [0.5, 0.3],
]  # fmt: skip


#: Calls in one repeat of a per-call figure (a few ms of calls of a few us).
CALLS = 2000


def best_spread(calls, rounds: int) -> dict[str, tuple[float, float]]:
    """Return each figure's best time per call in s, and its anchor's.

    `calls` maps a name to ``(figure, anchor, number, ...)``. Each round
    times every figure and its anchor once (`number` calls each), so that
    a figure's repeats are short and spread over the whole section: on a
    shared host whose speed changes from one second to the next, some of
    them fall in its quiet moments, and each figure's beside its anchor's.
    """
    times = {name: ([], []) for name in calls}
    for _ in range(rounds):
        for name, (figure, anchor, number, *_) in calls.items():
            for f, kept in zip((figure, anchor), times[name], strict=True):
                # the garbage collector on, as in a program (timeit turns it off)
                timer = timeit.Timer(f, setup="gc.enable()", globals={"gc": gc})
                kept.append(timer.timeit(number=number) / number)
    return {name: (min(a), min(b)) for name, (a, b) in times.items()}


def best_runs(runs, repeat: int) -> list[float]:
    """Return the best wall time in seconds of each of `runs`, alternated."""
    times: list[list[float]] = [[] for _ in runs]
    for _ in range(repeat):
        for run, kept in zip(runs, times, strict=True):
            start = time.perf_counter()
            run()
            kept.append(time.perf_counter() - start)
    return [min(kept) for kept in times]


def law_on_floats(e, v_ref, w_ref, h):
    """Anchor tsmpc_input: Eqs. (18)-(19) on floats, unchecked."""
    ex, ey, eth = e
    s = 1.0 if w_ref > 0.0 else (-1.0 if w_ref < 0.0 else 0.0)
    w = w_ref + eth / h
    v = (
        (ex - s * ey) / h
        + (ey + s * ex) * w
        + v_ref * (math.cos(eth) - s * math.sin(eth))
    )
    return v, w


def call_on_floats(q, q_ref, v_ref, w_ref, h):
    """Anchor a controller call: the error (Eq. 3) and the law."""
    x, y, th = q.tolist()
    x_r, y_r, th_r = q_ref.tolist()
    dx, dy = x_r - x, y_r - y
    c, s = math.cos(th), math.sin(th)
    eth = math.remainder(th_r - th, 2 * math.pi)
    return np.array(law_on_floats((c * dx + s * dy, c * dy - s * dx, eth),
                                  float(v_ref), float(w_ref), h))  # fmt: skip


def rk4_unicycle(x, y, th, v, w, dt, cos, sin):
    """Advance the unicycle by one classical RK4 step, four evaluations."""

    def f(th_k):
        return v * cos(th_k), v * sin(th_k), w

    k1 = f(th)
    k2 = f(th + 0.5 * dt * k1[2])
    k3 = f(th + 0.5 * dt * k2[2])
    k4 = f(th + dt * k3[2])
    x = x + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
    y = y + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    return x, y, th + dt / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])


def numpy_loop(ref, q0, h, dt, n_steps):
    """Anchor a batch: the law and the RK4 of a held input in numpy."""
    t = np.arange(n_steps + 1) * dt
    r = ref(t)
    x, y, th = (q0[:, i].copy() for i in range(3))
    for k in range(n_steps):
        x_r, y_r, th_r = r.q[k]
        v_r, w_r = r.v[k], r.omega[k]
        c, s = np.cos(th), np.sin(th)
        dx, dy = x_r - x, y_r - y
        ex, ey = c * dx + s * dy, c * dy - s * dx
        eth = np.mod(th_r - th + np.pi, 2 * np.pi) - np.pi
        sg = np.sign(w_r)
        w = w_r + eth / h
        v = (ex - sg * ey) / h + (ey + sg * ex) * w
        v = v + v_r * (np.cos(eth) - sg * np.sin(eth))
        worst = np.maximum(np.abs(dx), np.abs(dy))  # the divergence check
        if not (worst <= 1e3).all() or not np.isfinite(v).all():
            raise RuntimeError("diverged")
        x, y, th = rk4_unicycle(x, y, th, v, w, dt, np.cos, np.sin)
    return x, y, th


def float_loop(ref, q0, h, dt, n_steps):
    """Anchor one robot: the law and the held-input RK4 on floats."""
    t = np.arange(n_steps + 1) * dt
    r = ref(t)
    ref_q, ref_v, ref_w = r.q.tolist(), r.v.tolist(), r.omega.tolist()
    x, y, th = q0
    c, s = math.cos(th), math.sin(th)
    q_rec = np.empty((n_steps + 1, 3))
    u_rec = np.empty((n_steps, 2))
    q_rec[0] = q0
    for k in range(n_steps):
        x_r, y_r, th_r = ref_q[k]
        dx, dy = x_r - x, y_r - y
        if not max(abs(dx), abs(dy)) <= 1e3:  # the divergence check
            raise RuntimeError("diverged")
        eth = math.remainder(th_r - th, 2 * math.pi)
        v, w = law_on_floats((c * dx + s * dy, c * dy - s * dx, eth),
                             ref_v[k], ref_w[k], h)  # fmt: skip
        u_rec[k] = v, w
        x, y, th = rk4_unicycle(x, y, th, v, w, dt, math.cos, math.sin)
        c, s = math.cos(th), math.sin(th)
        q_rec[k + 1] = x, y, th
    return q_rec, u_rec


def anchors_on_cpus(cpus, ref, halves, h, dt, n_steps) -> list[float]:
    """Return the wall time of the anchor's halves run at once, each pinned to a CPU.

    Forked children, one per CPU, started together (so both CPUs are busy,
    as with two workers); each reports its time through a pipe.
    """
    children = []
    for cpu, q0 in zip(cpus, halves, strict=True):
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: pin, time, report, leave
            try:
                os.sched_setaffinity(0, {cpu})
                start = time.perf_counter()
                numpy_loop(ref, q0, h, dt, n_steps)
                os.write(write, repr(time.perf_counter() - start).encode())
            finally:
                os._exit(0)
        os.close(write)
        children.append((pid, read))
    times = []
    for pid, read in children:
        with os.fdopen(read, "rb") as f:
            report = f.read()
        os.waitpid(pid, 0)
        if not report:
            raise RuntimeError(f"the anchor pinned to a CPU (pid {pid}) failed")
        times.append(float(report))
    return times


class Called:
    """A controller seen only through its call (as a function wrapping it)."""

    def __init__(self, controller):
        self.controller = controller

    def __call__(self, t, q, ref):
        """Return the controller's input."""
        return self.controller(t, q, ref)


def line(name: str, value: str, anchor: str, ratio: float, target: str) -> None:
    print(
        f"{name:38s} {value:>12s}  anchor {anchor:>10s}  ratio {ratio:5.2f}  {target}"
    )


def main(quick: bool = False) -> None:
    repeat = 3 if quick else 7
    rounds = 9 if quick else 41  # of the per-call figures (best_spread)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    print(f"load average {os.getloadavg()[0]:.2f} on {cores} cores; ratio = "
          "library / anchor (below 1: faster than the anchor)")  # fmt: skip
    ref = T.figure_eight()
    sample = ref(1.0)
    ctrl = T.TaylorMPC(h=0.1)
    e = np.array([0.1, -0.2, 0.3])
    q = sample.q + e

    anchor_call = lambda: call_on_floats(q, sample.q, sample.v, sample.omega, 0.1)  # noqa: E731
    kanayama, lqr = T.Kanayama(), T.LQRTracker()
    fresh = iter(T.figure_eight()(np.arange(200 * (rounds + 1)) * 1e-3))
    references = {
        "figure_eight": T.figure_eight(),
        "limacon": T.limacon(),
        "circle": T.circle(),
        "line": T.line(),
        "spin": T.spin(),
        "from_waypoints": T.from_waypoints(U_TURN, speed=0.2),
        "feasible_path": T.feasible_path(U_TURN, T.TURTLEBOT3_BURGER, accel_max=0.5),
    }
    slow = T.figure_eight(amplitude=1.0, period=80.0)
    law = T.TaylorMPC(h=0.2)
    loop = T.ControlLoop(law, slow, limits=T.TURTLEBOT3_BURGER, t0=0.0, log_size=10**6)
    pose = tuple((slow(0.5).q + [0.01, -0.01, 0.02]).tolist())
    # a new stamp a step, 1 us apart, as a driver gives them: Python floats
    # (a message's sec + nanosec * 1e-9); numpy floats cost about 0.4 us more
    clock = iter((np.arange(CALLS * (rounds + 1)) * 1e-6 + 0.5).tolist())
    limits = T.TURTLEBOT3_BURGER

    def pieces():
        point = slow.evaluate_one(0.5)
        v, w = law.evaluate_one(0.5, pose, point)
        return limits.apply_one(v, w, (0.1, 0.2), 0.02)

    q0 = [0.0, 2.0, np.pi / 4]
    dt, steps = 1e-3, 20000
    # name -> (figure, its anchor, calls a repeat, what the line says)
    calls = {
        "tsmpc_input, one state": (
            lambda: T.tsmpc_input(e, 1.5, 0.3, h=0.1),
            lambda: np.array(law_on_floats(e.tolist(), 1.5, 0.3, 0.1)),
            CALLS,
            "(target <= 2 us)",
        ),
        "TaylorMPC call, one robot": (
            lambda: ctrl(0.0, q, sample),
            anchor_call,
            CALLS,
            "(target <= 2.5 us)",
        ),
        "Kanayama call, one robot": (
            lambda: kanayama(0.0, q, sample),
            anchor_call,
            CALLS,
            "(baseline)",
        ),
        "LQRTracker call, one robot": (  # the same sample each call: gain memoized
            lambda: lqr(0.0, q, sample),
            anchor_call,
            CALLS,
            "(baseline; gain memoized)",
        ),
        "LQRTracker call, new v_r, omega_r": (
            lambda: lqr(0.0, q, next(fresh)),
            anchor_call,
            200,
            "(baseline; a Riccati solve a call)",
        ),
        **{
            f"{name}(t), one time": (
                lambda r=reference: r(1.234),
                lambda r=reference: r.evaluate_one(1.234),
                CALLS,
                "(target <= 5 us; anchor: evaluate_one)",
            )
            for name, reference in references.items()
        },
        "ControlLoop.step, TaylorMPC": (
            lambda: loop.step(next(clock), pose),
            pieces,
            CALLS,
            "(target <= 5 us; anchor: the calls it makes)",
        ),
        "simulate, 1 robot, 20 s @ 1 ms": (
            lambda: T.simulate(ctrl, ref, q0, t_final=20.0, dt=dt),
            lambda: float_loop(ref, q0, 0.1, dt, steps),
            1,
            "(target <= 0.15 s)",
        ),
    }
    for name, (per_call, per_anchor) in best_spread(calls, rounds).items():
        if calls[name][2] == 1:  # a run, in s
            value, anchor = f"{per_call:.3f} s", f"{per_anchor:.3f} s"
        else:
            value, anchor = f"{per_call * 1e6:.2f} us", f"{per_anchor * 1e6:.2f} us"
        line(name, value, anchor, per_call / per_anchor, calls[name][3])

    n_robots, t_final = 10_000, 2.0
    rng = np.random.default_rng(0)
    q0s = ref(0.0).q + rng.uniform(-1, 1, size=(n_robots, 3))
    steps = n_robots * round(t_final / dt)
    kw = {"t_final": t_final, "dt": dt, "record_every": 100}
    # what two cores give the anchor itself: its two halves in two processes
    halves = np.array_split(q0s, 2)
    args = (0.1, dt, round(t_final / dt))
    with process_pool(2) as pool:

        def two_anchors():
            jobs = pool.map(numpy_loop, [ref] * 2, halves, *([a] * 2 for a in args))
            list(jobs)

        two_anchors()  # the workers started
        t_batch, t_call, t_two, a_batch, a_two = best_runs(
            [
                lambda: T.simulate(ctrl, ref, q0s, **kw),
                lambda: T.simulate(Called(ctrl), ref, q0s, **kw),
                lambda: T.simulate(ctrl, ref, q0s, workers=2, **kw),
                lambda: numpy_loop(ref, q0s, 0.1, dt, round(t_final / dt)),
                two_anchors,
            ],
            repeat,  # (the batch figures swing most on a shared host)
        )
    # each CPU's own speed, both busy at once (what two workers get); forked
    # here, with no pool's threads alive
    per_cpu = None
    if hasattr(os, "sched_setaffinity") and hasattr(os, "fork") and cores >= 2:
        cpus = sorted(os.sched_getaffinity(0))[:2]
        times = [
            anchors_on_cpus(cpus, ref, halves, *args)
            for _ in range(max(1, repeat // 2))
        ]
        per_cpu = (cpus, [steps / 2 / t for t in np.min(times, axis=0)])
    line(f"simulate, {n_robots} robots @ 1 ms", f"{steps / t_batch:.3g} /s",
         f"{steps / a_batch:.3g} /s", t_batch / a_batch,
         "robot-steps/s (target: ratio <= 1/1.3 = 0.77)")  # fmt: skip
    line("  the same, the controller through its call", f"{steps / t_call:.3g} /s",
         f"{steps / a_batch:.3g} /s", t_call / a_batch,
         "robot-steps/s (wrapped: not run on the plant's arrays)")  # fmt: skip
    line(f"simulate, {n_robots} robots, workers=2", f"{steps / t_two:.3g} /s",
         f"{steps / a_batch:.3g} /s", t_two / a_batch,
         "robot-steps/s (target >= 2e7 on 2 idle cores)")  # fmt: skip
    line("anchor, two halves in 2 processes", f"{steps / a_two:.3g} /s",
         f"{steps / a_batch:.3g} /s", a_two / a_batch,
         "robot-steps/s (what the 2 cores give the anchor)")  # fmt: skip
    line("  the same, against the 2-process anchor", f"{steps / t_two:.3g} /s",
         f"{steps / a_two:.3g} /s", t_two / a_two,
         "robot-steps/s (ratio below 1: faster)")  # fmt: skip
    if per_cpu:
        print(f"the anchor's halves pinned to CPUs {per_cpu[0]} at once: "
              f"{per_cpu[1][0]:.3g} and {per_cpu[1][1]:.3g} robot-steps/s "
              f"(ratio {max(per_cpu[1]) / min(per_cpu[1]):.2f}; a shared host's "
              "CPUs need not be equal)")  # fmt: skip


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])
