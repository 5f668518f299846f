"""Speed and accuracy of the MuJoCo physics plant.

Run: ``python benchmarks/bench_physics.py [--quick]``. Prints

1. physics robot-steps per second of a TurtleBot3 batch held over a 20 ms
   control period, for 1 and 1,000 robots, through the plant (1,000 robots:
   ``mujoco.rollout``'s thread pool; one: stepped in this thread, with the
   plant's driver, encoders and checks around it) and through a bare Python
   loop of ``mj_step`` over one ``MjData`` per robot (the alternative);
2. the wall time and the CPU time (all threads; less sensitive than the wall
   time to the machine's other work) of a 1,000-robot, 20 s TurtleBot3 closed
   loop (TaylorMPC at 50 Hz on ``circle(radius=0.5, speed=0.15)``, the robots
   from offsets of
   std 5 cm, 5 cm, 0.05 rad, friction and payload varied by +-20 % and +-30 %);
3. TurtleBot3 on ``circle(radius=0.5, speed=0.15)`` at 50 Hz for 40 s, every
   controller: the steady RMSE on the true pose (second half) with the
   controller fed the true pose, and fed the wheel odometry, and the drift of
   the odometry against the truth at the end.

Timings are of a machine shared with other work unless said otherwise; the
robot-steps ratio of rollout over the loop, measured in the same run, is the
figure that transfers.
"""

from __future__ import annotations

import os
import sys
import time

import mujoco
import numpy as np

import tsfmpc
from tsfmpc import physics
from tsfmpc.physics.plant import ROLLOUT_FROM

PERIOD = 0.02


def plant_rate(n: int, periods: int) -> float:
    """Robot-steps per second of the plant, n robots."""
    plant = physics.turtlebot3_plant()
    run, _ = plant.start(np.zeros((n, 3)), PERIOD)
    u = np.tile([0.15, 0.3], (n, 1))
    steps = plant.steps_per(PERIOD)
    start = time.perf_counter()
    for _ in range(periods):
        run.advance(u, 1)
    return n * periods * steps / (time.perf_counter() - start)


def loop_rate(n: int, periods: int) -> float:
    """Robot-steps per second of a Python loop of mj_step, n robots."""
    models = [physics.load_model(physics.TURTLEBOT3) for _ in range(min(n, 1))] * n
    datas = [mujoco.MjData(m) for m in models]
    ctrl = physics.TURTLEBOT3.wheel_speeds([0.15, 0.3])
    steps = round(PERIOD / models[0].opt.timestep)
    start = time.perf_counter()
    for _ in range(periods):
        for model, data in zip(models, datas, strict=True):
            data.ctrl[:] = ctrl
            mujoco.mj_step(model, data, steps)
    return n * periods * steps / (time.perf_counter() - start)


def closed_loop(plant, controller, reference, q0, t_final, *, feedback="truth"):
    """Simulate at PERIOD on `plant`; the result."""
    return tsfmpc.simulate(
        controller,
        reference,
        q0,
        t_final=t_final,
        dt=PERIOD,
        control_period=PERIOD,
        plant=plant,
        feedback=feedback,
        ignore_errors=True,
    )


def steady_rmse(result, t_final):
    """Per robot: RMSE of the true position over the second half, m."""
    late = result.t >= 0.5 * t_final
    e = result.e[late]
    return np.sqrt(np.mean(e[..., 0] ** 2 + e[..., 1] ** 2, axis=0))


def study_time(n: int, t_final: float) -> tuple[float, float, float]:
    """Wall and CPU time of an n-robot closed loop, its median steady RMSE."""
    rng = np.random.default_rng(2022)
    reference = tsfmpc.circle(radius=0.5, speed=0.15)
    plant = physics.turtlebot3_plant(
        friction=rng.uniform(0.8, 1.2, n), mass_scale=rng.uniform(0.7, 1.3, n)
    )
    q0 = reference(0.0).q + rng.normal(scale=[0.05, 0.05, 0.05], size=(n, 3))
    start, cpu = time.perf_counter(), time.process_time()
    res = closed_loop(plant, tsfmpc.TaylorMPC(h=0.2), reference, q0, t_final)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    return wall, cpu, float(np.median(steady_rmse(res, t_final)[res.success]))


CONTROLLERS = {
    "TaylorMPC(h=0.2)": lambda: tsfmpc.TaylorMPC(h=0.2),
    "TS-FMPC(h=0.2)": lambda: tsfmpc.TSFMPC(h=0.2),
    "Lookahead(h=0.2)": lambda: tsfmpc.LookaheadTaylorMPC(h=0.2),
    "Kanayama": tsfmpc.Kanayama,
    "LQR": tsfmpc.LQRTracker,
}


def circle_accuracy(t_final: float) -> None:
    reference = tsfmpc.circle(radius=0.5, speed=0.15)
    q0 = reference(0.0).q
    print(
        f"TurtleBot3, circle(radius=0.5, speed=0.15), 50 Hz, {t_final:.0f} s, "
        "steady RMSE on the true pose (second half):"
    )
    print(
        f"  {'controller':18s} {'fed truth':>11s} {'fed odometry':>13s} "
        f"{'odometry drift':>15s}"
    )
    for name, make in CONTROLLERS.items():
        plant = physics.turtlebot3_plant()
        truth = closed_loop(plant, make(), reference, q0, t_final)
        odo = closed_loop(plant, make(), reference, q0, t_final, feedback="odometry")
        drift = float(np.hypot(*(odo.q_odometry[-1, :2] - odo.q[-1, :2])))
        print(
            f"  {name:18s} {1e3 * steady_rmse(truth, t_final):8.3f} mm"
            f" {1e3 * steady_rmse(odo, t_final):10.3f} mm"
            f" {1e3 * drift:12.3f} mm"
        )


def load() -> str:
    """Return the 1-minute load average and the cores (how shared the machine was)."""
    avg = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"load average {avg:.2f} on {os.cpu_count()} cores"


def main(quick: bool = False) -> None:
    periods = 5 if quick else 25
    print(f"bench_physics: {load()}")
    print("Physics steps of a TurtleBot3 batch (2 ms steps, 20 ms period):")
    for n in (1, 1000):
        fast = plant_rate(n, periods if n > 1 else 20 * periods)
        slow = loop_rate(n, periods if n > 1 else 20 * periods)
        how = "rollout" if n >= ROLLOUT_FROM else "in turn"
        print(
            f"  {n:5d} robots: the plant ({how}) {fast:9.3g} robot-steps/s, a bare "
            f"Python loop of mj_step {slow:9.3g} ({fast / slow:.2f}x)"
        )
    n, t_final = (100, 2.0) if quick else (1000, 20.0)
    wall, cpu, rmse = study_time(n, t_final)
    print(
        f"{n}-robot TurtleBot3 closed loop, {t_final:.0f} s at 50 Hz: {wall:.1f} s "
        f"wall, {cpu:.1f} s CPU in all threads (median steady RMSE "
        f"{1e3 * rmse:.2f} mm; {load()} at its end)"
    )
    circle_accuracy(10.0 if quick else 40.0)


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
