"""A batch of MuJoCo robots under commands held over a control period.

:class:`PhysicsPlant` is the plant a simulation or a control loop drives: it
starts N robots at their poses, advances all of them by one control period
under held commands ``(v, omega)`` (through each robot's driver: its limits and
wheel mapping, then MuJoCo's motors, contacts and friction), and reports the
true pose, the wheel odometry its encoders give, and a status per robot. A
robot that tips over, leaves the floor, or whose state or command is not finite
is stopped and named in its status; the others carry on.

The batch runs through :func:`mujoco.rollout.rollout` (one model per robot, so
that friction and mass may differ; the rollouts share a thread pool) rather
than a Python loop over ``mj_step``: ``benchmarks/bench_physics.py`` measures
both.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .._optional import import_optional
from .._typing import FloatArray
from .._validation import as_components, as_finite_array, check_positive
from .odometry import encoder_ticks, integrate_odometry
from .robot import JACKAL, TURTLEBOT3, Robot, load_model, wheel_speeds

__all__ = [
    "LEFT_FLOOR",
    "NON_FINITE_COMMAND",
    "NON_FINITE_STATE",
    "OK",
    "TIPPED_OVER",
    "PhysicsPlant",
    "jackal_plant",
    "turtlebot3_plant",
]

#: Statuses of a robot of the batch (``PhysicsPlant.status``).
OK = "ok"
TIPPED_OVER = "tipped over"
LEFT_FLOOR = "left the floor"
NON_FINITE_STATE = "non-finite state"
NON_FINITE_COMMAND = "non-finite command"

#: Time the robots settle on their wheels (zero command) before a run, s.
SETTLE_TIME = 0.2


class PhysicsPlant:
    """N robots of one kind in MuJoCo, advanced a control period at a time.

    Parameters
    ----------
    robot : Robot
        The robot (:data:`~tsfmpc.physics.TURTLEBOT3`,
        :data:`~tsfmpc.physics.JACKAL` or your own).
    friction : float or array_like, shape (N,), optional
        Factor on the floor's and the wheels' sliding friction, per robot.
    mass_scale : float or array_like, shape (N,), optional
        Factor on the base's mass and inertia (a payload), per robot.
    timestep : float, optional
        Physics step in s (the model's own, 2 ms, by default); every control
        period must be a whole number of steps.
    threads : int, optional
        Threads of the rollout pool; default: the CPUs this process may use.

    Notes
    -----
    A plant is stateful (MuJoCo's state of each robot): :meth:`reset` starts a
    run, :meth:`step` advances it. The odometry frame is the world frame at
    the start (odometry starts at `q0`), so truth and odometry are comparable.

    Examples
    --------
    >>> plant = turtlebot3_plant()
    >>> plant.reset(np.zeros((2, 3)))
    >>> for _ in range(50):
    ...     plant.step(np.array([[0.1, 0.0], [0.0, 1.0]]), 0.02)
    >>> np.abs(plant.pose).round(2)  # 1 s: 0.1 m ahead; a radian on the spot
    array([[0.1 , 0.  , 0.  ],
           [0.  , 0.  , 0.99]])
    >>> plant.status.tolist()
    ['ok', 'ok']
    """

    def __init__(
        self,
        robot: Robot,
        *,
        friction: npt.ArrayLike = 1.0,
        mass_scale: npt.ArrayLike = 1.0,
        timestep: float | None = None,
        threads: int | None = None,
    ) -> None:
        if not isinstance(robot, Robot):
            raise TypeError(f"`robot` must be a tsfmpc.physics.Robot, got {robot!r}")
        self.robot = robot
        self.friction = _positive_factors(friction, "friction")
        self.mass_scale = _positive_factors(mass_scale, "mass_scale")
        if threads is not None and (
            isinstance(threads, bool) or not isinstance(threads, int) or threads < 1
        ):
            raise ValueError(f"`threads` must be a positive integer, got {threads!r}")
        self.threads = threads
        self.timestep = (
            None if timestep is None else check_positive(timestep, "timestep")
        )
        # loaded once here: a model that does not load fails at construction
        nominal = load_model(robot, timestep=self.timestep)
        self._dt = float(nominal.opt.timestep)
        self._layout = _Layout.of(nominal, robot)
        self._models: list[Any] = []
        self._datas: list[Any] = []
        self._state: FloatArray = np.empty((0, 0))
        self._pose: FloatArray = np.empty((0, 3))
        self._odometry: FloatArray = np.empty((0, 3))
        self._ticks: FloatArray = np.empty((0, 2))
        self._status: npt.NDArray[np.str_] = np.empty(0, dtype="<U20")
        self._t = 0.0

    def __repr__(self) -> str:
        return f"PhysicsPlant({self.robot.name!r}, n_robots={self.n_robots})"

    # -- what a run reads -------------------------------------------------
    @property
    def n_robots(self) -> int:
        """The batch size of the current run (0 before :meth:`reset`)."""
        return len(self._pose)

    @property
    def t(self) -> float:
        """Time since :meth:`reset`, s."""
        return self._t

    @property
    def dt(self) -> float:
        """The physics step, s."""
        return self._dt

    @property
    def pose(self) -> FloatArray:
        """True planar pose (x, y, theta) of each robot, shape (N, 3).

        The heading is continuous over the run (not wrapped). A stopped robot
        keeps the pose at which it was stopped.
        """
        return np.array(self._pose)

    @property
    def odometry(self) -> FloatArray:
        """Wheel odometry (x, y, theta) of each robot, shape (N, 3)."""
        return np.array(self._odometry)

    @property
    def status(self) -> npt.NDArray[np.str_]:
        """Status of each robot, shape (N,): ``'ok'`` or why it was stopped."""
        return np.array(self._status)

    # -- a run ------------------------------------------------------------
    def reset(self, q0: npt.ArrayLike) -> None:
        """Start a run: N robots at rest at poses `q0`.

        Each robot first settles on its wheels at the origin for
        :data:`SETTLE_TIME` under a zero command; that state is then moved to
        its pose.

        Parameters
        ----------
        q0 : array_like, shape (N, 3) or (3,)
            Initial poses (x, y, theta) in m, m, rad.

        Raises
        ------
        ValueError
            If `q0` is not finite or of the wrong shape, `friction` or
            `mass_scale` do not have N values, or the model does not load.
        """
        q0 = as_components(q0, "q0", 3, ("x", "y", "theta"))
        if q0.ndim == 1:
            q0 = q0[None, :]
        if q0.ndim != 2:
            raise ValueError(f"`q0` must have shape (N, 3), got {q0.shape}")
        n = q0.shape[0]
        friction = _per_robot(self.friction, n, "friction")
        mass_scale = _per_robot(self.mass_scale, n, "mass_scale")
        mujoco = import_optional("mujoco", "mujoco", "tsfmpc.physics")
        cache: dict[tuple[float, float], tuple[Any, FloatArray]] = {}
        models, states = [], []
        for i in range(n):
            key = (float(friction[i]), float(mass_scale[i]))
            if key not in cache:
                model = load_model(
                    self.robot,
                    friction=key[0],
                    mass_scale=key[1],
                    timestep=self.timestep,
                )
                cache[key] = (model, _settled_state(model, mujoco))
            model, settled = cache[key]
            models.append(model)
            states.append(_moved(settled, q0[i], self._layout))
        self._models = models
        self._state = np.array(states)
        self._datas = [
            mujoco.MjData(models[0]) for _ in range(min(n, self._n_threads()))
        ]
        self._pose = q0.copy()
        self._odometry = q0.copy()
        self._ticks = encoder_ticks(self._wheel_angles(self._state), self.robot)
        self._status = np.full(n, OK, dtype="<U20")
        self._t = 0.0

    def step(self, u: npt.ArrayLike, period: float) -> None:
        """Advance every running robot by `period` under held commands `u`.

        Parameters
        ----------
        u : array_like, shape (N, 2)
            Command ``(v, omega)`` of each robot, m/s and rad/s; it passes the
            robot's driver (its limits, its wheel mapping) to the motors. A
            row that is not finite stops that robot (status
            ``'non-finite command'``).
        period : float
            Control period in s, a whole number of physics steps.

        Raises
        ------
        ValueError
            If `u` has the wrong shape, or `period` is not a whole number of
            physics steps.
        RuntimeError
            If called before :meth:`reset`.
        """
        if not self._models:
            raise RuntimeError("PhysicsPlant.step called before reset(q0)")
        n_steps = self.steps_per_period(period)
        u = np.asarray(u, dtype=float)
        if u.shape != (self.n_robots, 2):
            raise ValueError(f"`u` must have shape ({self.n_robots}, 2), got {u.shape}")
        running = self._status == OK
        bad = running & ~np.isfinite(u).all(axis=1)
        self._status[bad] = NON_FINITE_COMMAND
        running &= ~bad
        index = np.flatnonzero(running)
        if index.size:
            self._advance(index, u[index], n_steps)
        self._t += n_steps * self.dt

    def steps_per_period(self, period: float) -> int:
        """Return how many physics steps make `period`, or raise.

        Parameters
        ----------
        period : float
            Control period in s.

        Returns
        -------
        int
            ``period / dt``.

        Raises
        ------
        ValueError
            If `period` is not a positive whole multiple of the physics step.
        """
        period = check_positive(period, "period")
        dt = self.dt
        n_steps = round(period / dt)
        if n_steps < 1 or abs(n_steps * dt - period) > 1e-9 * max(1.0, period):
            raise ValueError(
                f"the control period ({period} s) must be a whole number of "
                f"physics steps of {self.robot.name!r} (`timestep` {dt} s)"
            )
        return int(n_steps)

    # -- internals ----------------------------------------------------------
    def _advance(
        self, index: npt.NDArray[np.intp], u: FloatArray, n_steps: int
    ) -> None:
        rollout = import_optional("mujoco.rollout", "mujoco", "tsfmpc.physics")
        wheels = wheel_speeds(u, self.robot)  # (n, 2): left, right
        n_side = len(self.robot.left_wheels)
        # the set points held over the period (rollout takes one per step)
        control = np.ascontiguousarray(
            np.broadcast_to(
                np.repeat(wheels, n_side, axis=1)[:, None, :],
                (len(index), n_steps, self.robot.n_wheels),
            )
        )
        models = [self._models[i] for i in index]
        trajectory = np.empty((len(index), n_steps, self._state.shape[1]))
        rollout.rollout(
            models,
            self._datas,
            np.ascontiguousarray(self._state[index]),
            control,
            nstep=n_steps,
            skip_checks=True,  # the shapes are built here
            state=trajectory,
            sensordata=np.empty((len(index), n_steps, 0)),
            persistent_pool=len(self._datas) > 1,
        )
        final = trajectory[:, -1, :]
        layout = self._layout
        expected = self._t + n_steps * self.dt
        qpos = final[:, layout.qpos]
        # MuJoCo resets a robot whose accelerations blow up (its time starts
        # again): that, or any non-finite number, is a non-finite state
        finite = np.isfinite(final).all(axis=1) & (
            np.abs(final[:, 0] - (expected + SETTLE_TIME)) < 1e-6
        )
        quat = qpos[:, 3:7]
        up_z = 1.0 - 2.0 * (quat[:, 1] ** 2 + quat[:, 2] ** 2)
        tipped = finite & (up_z < math.cos(self.robot.tip_angle))
        # every wheel off the floor by more than lift_height
        clearance = layout.lowest_hub(qpos) - self.robot.wheel_radius
        lifted = finite & ~tipped & (clearance > self.robot.lift_height)
        self._status[index[~finite]] = NON_FINITE_STATE
        self._status[index[tipped]] = TIPPED_OVER
        self._status[index[lifted]] = LEFT_FLOOR
        keep = index[finite]
        self._state[keep] = final[finite]
        yaw = _yaw(quat[finite])
        previous = self._pose[keep, 2]
        theta = previous + _wrap(yaw - previous)
        self._pose[keep] = np.stack((qpos[finite, 0], qpos[finite, 1], theta), -1)
        ticks = encoder_ticks(self._wheel_angles(final[finite]), self.robot)
        self._odometry[keep] = integrate_odometry(
            self._odometry[keep], ticks - self._ticks[keep], self.robot
        )
        self._ticks[keep] = ticks

    def _wheel_angles(self, state: FloatArray) -> FloatArray:
        return state[:, self._layout.wheels]

    def _n_threads(self) -> int:
        if self.threads is not None:
            return self.threads
        try:
            return max(1, len(os.sched_getaffinity(0)))
        except AttributeError:  # not on Linux
            return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class _Layout:
    """Where the base's pose and the wheel angles sit in a state vector."""

    qpos: slice
    wheels: list[int]
    hubs: FloatArray  # (n_wheels, 3): each wheel's centre in the base frame, m

    @classmethod
    def of(cls, model: Any, robot: Robot) -> _Layout:
        # mjSTATE_FULLPHYSICS: time, qpos, qvel, (act, mocap, userdata: none)
        base = model.body(robot.base_body)
        adr = int(model.jnt_qposadr[model.body_jntadr[base.id]])
        joints = [model.joint(w) for w in robot.wheels]
        wheels = [1 + int(model.jnt_qposadr[j.id]) for j in joints]
        hubs = np.array([model.body_pos[model.jnt_bodyid[j.id]] for j in joints])
        return cls(qpos=slice(1 + adr, 1 + adr + 7), wheels=wheels, hubs=hubs)

    def lowest_hub(self, qpos: FloatArray) -> FloatArray:
        """Height of the lowest wheel centre above the floor, m, shape (n,)."""
        w, x, y, z = qpos[:, 3], qpos[:, 4], qpos[:, 5], qpos[:, 6]
        # third row of the base's rotation matrix
        row = np.stack(
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)), -1
        )
        return np.asarray(qpos[:, 2] + (row @ self.hubs.T).min(axis=1))


def turtlebot3_plant(
    *,
    friction: float | npt.ArrayLike = 1.0,
    mass_scale: float | npt.ArrayLike = 1.0,
    timestep: float | None = None,
    threads: int | None = None,
) -> PhysicsPlant:
    """Return a physics plant of TurtleBot3 Burgers.

    Parameters
    ----------
    friction, mass_scale : float or array_like, shape (N,), optional
        Per-robot factors on friction and on the base's mass
        (:class:`PhysicsPlant`).
    timestep : float, optional
        Physics step in s (2 ms by default).
    threads : int, optional
        Threads of the rollout pool.

    Returns
    -------
    PhysicsPlant
        The plant, to :meth:`~PhysicsPlant.reset` with the initial poses.
    """
    return PhysicsPlant(
        TURTLEBOT3,
        friction=friction,
        mass_scale=mass_scale,
        timestep=timestep,
        threads=threads,
    )


def jackal_plant(
    *,
    friction: float | npt.ArrayLike = 1.0,
    mass_scale: float | npt.ArrayLike = 1.0,
    timestep: float | None = None,
    threads: int | None = None,
) -> PhysicsPlant:
    """Return a physics plant of Jackal-size skid-steer robots.

    Parameters
    ----------
    friction, mass_scale : float or array_like, shape (N,), optional
        Per-robot factors on friction and on the base's mass
        (:class:`PhysicsPlant`).
    timestep : float, optional
        Physics step in s (2 ms by default).
    threads : int, optional
        Threads of the rollout pool.

    Returns
    -------
    PhysicsPlant
        The plant, to :meth:`~PhysicsPlant.reset` with the initial poses.
    """
    return PhysicsPlant(
        JACKAL,
        friction=friction,
        mass_scale=mass_scale,
        timestep=timestep,
        threads=threads,
    )


def _positive_factors(value: npt.ArrayLike, name: str) -> FloatArray:
    arr = as_finite_array(value, name)
    if arr.ndim > 1 or (arr <= 0).any():
        raise ValueError(
            f"`{name}` must be a positive float or a 1-d array of them (one per "
            f"robot), got {value!r}"
        )
    return arr


def _per_robot(value: FloatArray, n: int, name: str) -> FloatArray:
    if value.ndim == 0:
        return np.full(n, float(value))
    if value.shape != (n,):
        raise ValueError(
            f"`{name}` must be a float or have one value per robot ({n}), got "
            f"shape {value.shape}"
        )
    return value


def _settled_state(model: Any, mujoco: Any) -> FloatArray:
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, round(SETTLE_TIME / model.opt.timestep))
    data.qvel[:] = 0.0
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    state[0] = SETTLE_TIME
    return state


def _moved(settled: FloatArray, q: FloatArray, layout: _Layout) -> FloatArray:
    """Return the settled state with its base moved to pose `q`."""
    state: FloatArray = settled.copy()
    qpos = state[layout.qpos]
    half = 0.5 * q[2]
    turn = np.array([math.cos(half), 0.0, 0.0, math.sin(half)])
    qpos[0], qpos[1] = q[0], q[1]
    qpos[3:7] = _quat_mul(turn, qpos[3:7])
    state[layout.qpos] = qpos
    return state


def _quat_mul(a: FloatArray, b: FloatArray) -> FloatArray:
    w1, x1, y1, z1 = (float(c) for c in a)
    w2, x2, y2, z2 = (float(c) for c in b)
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def _yaw(quat: FloatArray) -> FloatArray:
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _wrap(a: FloatArray) -> FloatArray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi
