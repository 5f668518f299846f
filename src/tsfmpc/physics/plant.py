"""A batch of MuJoCo robots: a plant :func:`~tsfmpc.simulate` drives.

:class:`PhysicsPlant` implements :class:`~tsfmpc.simulation.plant.Plant`: it
starts N robots at their poses and its run (:class:`PhysicsRun`) advances all
of them under held commands ``(v, omega)`` (through each robot's driver: its
limits and wheel mapping, then MuJoCo's motors, contacts and friction), and
reports the true pose, the wheel odometry its encoders give, and per robot
whether it runs. A robot that tips over, leaves the floor, or whose state or
command is not finite is stopped and named in its status; the others carry
on, and :func:`~tsfmpc.simulate` records the stopped ones as failures.

One model per robot (so that friction and mass may differ). A large batch runs
through :func:`mujoco.rollout.rollout` (MuJoCo's thread pool), a small one
robot by robot in the calling thread; both give the same numbers bit for bit.
``benchmarks/bench_physics.py`` measures them against a Python loop of
``mj_step``.
"""

from __future__ import annotations

import math
import os
from dataclasses import KW_ONLY, dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from .._optional import import_optional
from .._typing import FloatArray
from .._validation import (
    as_components,
    as_finite_array,
    check_positive,
    check_positive_int,
)
from ..simulation.plant import PlantState
from .odometry import encoder_ticks, integrate_odometry
from .robot import JACKAL, TURTLEBOT3, Robot, load_model, wheel_speeds

__all__ = [
    "LEFT_FLOOR",
    "NON_FINITE_COMMAND",
    "NON_FINITE_STATE",
    "OK",
    "TIPPED_OVER",
    "PhysicsPlant",
    "PhysicsRun",
    "jackal_plant",
    "turtlebot3_plant",
]

#: Statuses of a robot of the batch (``PhysicsRun.status``).
OK = "ok"
TIPPED_OVER = "tipped over"
LEFT_FLOOR = "left the floor"
NON_FINITE_STATE = "non-finite state"
NON_FINITE_COMMAND = "non-finite command"

#: Time the robots settle on their wheels (zero command) before a run, s.
SETTLE_TIME = 0.2

#: Batches of at least this many running robots go through MuJoCo's rollout
#: threads; smaller ones are stepped one by one in the calling thread (a
#: rollout call costs more than it saves for them: bench_physics.py).
ROLLOUT_FROM = 32


@dataclass(frozen=True, eq=False)  # per-robot arrays: compared by identity
class PhysicsPlant:
    """N robots of one kind in MuJoCo: a plant :func:`~tsfmpc.simulate` drives.

    It implements :class:`~tsfmpc.simulation.plant.Plant`: :meth:`start` puts
    N robots at rest at their poses and returns a :class:`PhysicsRun`, which
    advances them under held commands and reports the true pose, the wheel
    odometry and a status per robot. The plant itself is configuration only
    and may be shared (runs do not share state).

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
        Physics step in s (the model's own, 2 ms, by default); the simulator's
        step must be a whole number of them.
    threads : int, optional
        Threads of the rollout pool; default: the CPUs this process may use.

    Raises
    ------
    ValueError
        If the robot's model does not load, or a factor is not positive.

    Notes
    -----
    The odometry frame is the world frame at the start (odometry starts at
    `q0`), so truth and odometry are comparable. The base driver integrates
    the encoders at every :meth:`PhysicsRun.advance`: at the control rate when
    the simulator's step is the control period
    (``simulate(..., dt=period, control_period=period)``).

    Examples
    --------
    >>> plant = turtlebot3_plant()
    >>> run, state = plant.start(np.zeros((2, 3)), 0.02)
    >>> for _ in range(50):
    ...     state = run.advance(np.array([[0.1, 0.0], [0.0, 1.0]]), 1)
    >>> np.abs(state.q).round(2)  # 1 s: 0.1 m ahead; a radian on the spot
    array([[0.1 , 0.  , 0.  ],
           [0.  , 0.  , 0.99]])
    >>> run.status.tolist()
    ['ok', 'ok']
    """

    robot: Robot
    _: KW_ONLY
    friction: npt.ArrayLike = 1.0
    mass_scale: npt.ArrayLike = 1.0
    timestep: float | None = None
    threads: int | None = None
    _dt: float = field(default=0.0, init=False, repr=False)
    _layout: Any = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.robot, Robot):
            raise TypeError(
                f"`robot` must be a tsfmpc.physics.Robot, got {self.robot!r}"
            )
        for name in ("friction", "mass_scale"):
            object.__setattr__(self, name, _positive_factors(getattr(self, name), name))
        threads = self.threads
        if threads is not None and (
            isinstance(threads, bool) or not isinstance(threads, int) or threads < 1
        ):
            raise ValueError(f"`threads` must be a positive integer, got {threads!r}")
        if self.timestep is not None:
            object.__setattr__(
                self, "timestep", check_positive(self.timestep, "timestep")
            )
        # loaded once here: a model that does not load fails at construction
        nominal = load_model(self.robot, timestep=self.timestep)
        object.__setattr__(self, "_dt", float(nominal.opt.timestep))
        object.__setattr__(self, "_layout", _Layout.of(nominal, self.robot))

    @property
    def dt(self) -> float:
        """The physics step, s."""
        return self._dt

    def steps_per(self, dt: float) -> int:
        """Return how many physics steps make `dt`, or raise.

        Parameters
        ----------
        dt : float
            A step of the simulator (or a control period), s.

        Returns
        -------
        int
            ``dt / timestep``.

        Raises
        ------
        ValueError
            If `dt` is not a positive whole multiple of the physics step.
        """
        dt = check_positive(dt, "dt")
        n_steps = round(dt / self.dt)
        if n_steps < 1 or abs(n_steps * self.dt - dt) > 1e-9 * max(1.0, dt):
            raise ValueError(
                f"`dt` ({dt} s) must be a whole number of the physics steps of "
                f"{self.robot.name!r} (`timestep` {self.dt} s)"
            )
        return int(n_steps)

    def start(self, q0: npt.ArrayLike, dt: float, /) -> tuple[PhysicsRun, PlantState]:
        """Start N robots at rest at poses `q0`, advanced in steps of `dt`.

        Each robot first settles on its wheels at the origin for
        :data:`SETTLE_TIME` under a zero command; that state is then moved to
        its pose.

        Parameters
        ----------
        q0 : array_like, shape (N, 3) or (3,)
            Initial poses (x, y, theta) in m, m, rad.
        dt : float
            The step of :meth:`PhysicsRun.advance`, s: a whole number of
            physics steps.

        Returns
        -------
        tuple of PhysicsRun and PlantState
            The run and its state at ``t = 0``.

        Raises
        ------
        ValueError
            If `q0` is not finite or of the wrong shape, `dt` is not a whole
            number of physics steps, or `friction` or `mass_scale` do not have
            N values.
        """
        q0 = as_components(q0, "q0", 3, ("x", "y", "theta"))
        q0 = q0[None, :] if q0.ndim == 1 else q0
        if q0.ndim != 2:
            raise ValueError(f"`q0` must have shape (N, 3), got {q0.shape}")
        run = PhysicsRun(self, q0, self.steps_per(dt))
        return run, run.state()

    def n_threads(self) -> int:
        """Return the threads a run uses (`threads`, or the usable CPUs)."""
        if self.threads is not None:
            return self.threads
        try:
            return max(1, len(os.sched_getaffinity(0)))
        except AttributeError:  # not on Linux
            return max(1, os.cpu_count() or 1)


class PhysicsRun:
    """One run of a :class:`PhysicsPlant`: the MuJoCo state of N robots.

    Parameters
    ----------
    plant : PhysicsPlant
        The plant.
    q0 : ndarray, shape (N, 3)
        Validated initial poses.
    steps_per_dt : int
        Physics steps in one step of :meth:`advance`.
    """

    def __init__(self, plant: PhysicsPlant, q0: FloatArray, steps_per_dt: int) -> None:
        n = q0.shape[0]
        self.plant, self.robot, self.layout = plant, plant.robot, plant._layout
        self.steps_per_dt = steps_per_dt
        friction = _per_robot(np.asarray(plant.friction), n, "friction")
        mass_scale = _per_robot(np.asarray(plant.mass_scale), n, "mass_scale")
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
                    timestep=plant.timestep,
                )
                cache[key] = (model, _settled_state(model, mujoco))
            model, settled = cache[key]
            models.append(model)
            states.append(_moved(settled, q0[i], self.layout))
        self.models = models
        self.physics_state: FloatArray = np.array(states)
        self.datas = [
            mujoco.MjData(models[0]) for _ in range(min(n, plant.n_threads()))
        ]
        self._pose: FloatArray = q0.copy()
        self._odometry: FloatArray = q0.copy()
        self._ticks = encoder_ticks(
            self.physics_state[:, self.layout.wheels], self.robot
        )
        self._status: npt.NDArray[np.str_] = np.full(n, OK, dtype="<U20")
        self._stopped = 0  # robots not OK: the state's status is None while 0
        self._mujoco = mujoco
        self._rollout_module: Any = None  # mujoco.rollout, imported on first use
        self.t = 0.0

    def __repr__(self) -> str:
        return f"PhysicsRun({self.robot.name!r}, n_robots={self.n_robots}, t={self.t})"

    @property
    def n_robots(self) -> int:
        """The batch size."""
        return len(self._pose)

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

    def state(self) -> PlantState:
        """Return the current state as the simulator reads it.

        Returns
        -------
        PlantState
            True pose, odometry, and per robot None (running) or its status.
        """
        if not self._stopped:
            return PlantState(self.pose, self.odometry, None)
        status = [None if s == OK else str(s) for s in self._status.tolist()]
        return PlantState(self.pose, self.odometry, status)

    def advance(self, u: npt.ArrayLike, steps: int, /) -> PlantState:
        """Advance every running robot by `steps` steps under held commands `u`.

        Parameters
        ----------
        u : array_like, shape (N, 2)
            Command ``(v, omega)`` of each robot, m/s and rad/s; it passes the
            robot's driver (its limits, its wheel mapping) to the motors. A
            row that is not finite stops that robot (status
            ``'non-finite command'``).
        steps : int
            Steps of the run's `dt`.

        Returns
        -------
        PlantState
            The state after the steps.

        Raises
        ------
        ValueError
            If `u` has the wrong shape or `steps` is not a positive integer.
        """
        steps = check_positive_int(steps, "steps")
        u = np.asarray(u, dtype=float)
        if u.shape != (self.n_robots, 2):
            raise ValueError(f"`u` must have shape ({self.n_robots}, 2), got {u.shape}")
        n_steps = steps * self.steps_per_dt
        finite_u = np.isfinite(u).all(axis=1)
        if not self._stopped and finite_u.all():  # the common case: all running
            self._advance(None, u, n_steps)
        else:
            running = self._status == OK
            bad = running & ~finite_u
            self._stop(np.flatnonzero(bad), NON_FINITE_COMMAND)
            index = np.flatnonzero(running & ~bad)
            if index.size:
                self._advance(index, u[index], n_steps)
        self.t += n_steps * self.plant.dt
        return self.state()

    # -- internals ----------------------------------------------------------
    def _stop(self, index: npt.NDArray[np.intp], why: str) -> None:
        """Stop the robots `index` (running ones) with status `why`."""
        if index.size:
            self._status[index] = why
            self._stopped = int(np.count_nonzero(self._status != OK))

    def _step_each(
        self, index: list[int], ctrl: FloatArray, n_steps: int
    ) -> FloatArray:
        """Step the robots one after the other in this thread: a small batch."""
        mujoco, data = self._mujoco, self.datas[0]
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        final = np.empty((len(index), self.physics_state.shape[1]))
        for j, i in enumerate(index):
            model = self.models[i]
            mujoco.mj_setState(model, data, self.physics_state[i], spec)
            data.qacc_warmstart[:] = 0.0  # as a rollout starts: no carry-over
            data.ctrl[:] = ctrl[j]
            mujoco.mj_step(model, data, n_steps)
            mujoco.mj_getState(model, data, final[j], spec)
        return final

    def _rollout(self, index: list[int], ctrl: FloatArray, n_steps: int) -> FloatArray:
        """Step the robots in MuJoCo's rollout threads: a large batch."""
        if self._rollout_module is None:
            self._rollout_module = import_optional(
                "mujoco.rollout", "mujoco", "tsfmpc.physics"
            )
        n = len(index)
        # the set points held over the period (rollout takes one per step)
        control = np.ascontiguousarray(
            np.broadcast_to(ctrl[:, None, :], (n, n_steps, ctrl.shape[1]))
        )
        trajectory = np.empty((n, n_steps, self.physics_state.shape[1]))
        everyone = n == self.n_robots
        self._rollout_module.rollout(
            self.models if everyone else [self.models[i] for i in index],
            self.datas,
            self.physics_state if everyone else self.physics_state[index],
            control,
            nstep=n_steps,
            skip_checks=True,  # the shapes are built here
            state=trajectory,
            sensordata=np.empty((n, n_steps, 0)),
            persistent_pool=len(self.datas) > 1,
        )
        return np.asarray(trajectory[:, -1, :])

    def _advance(
        self, index: npt.NDArray[np.intp] | None, u: FloatArray, n_steps: int
    ) -> None:
        """Advance the robots `index` (None: all) under commands `u` (theirs)."""
        wheels = wheel_speeds(u, self.robot)  # (n, 2): left, right
        per_side = len(self.robot.left_wheels)
        ctrl = wheels if per_side == 1 else np.repeat(wheels, per_side, axis=1)
        order = range(self.n_robots) if index is None else index.tolist()
        if len(order) < ROLLOUT_FROM:
            final = self._step_each(list(order), ctrl, n_steps)
        else:
            final = self._rollout(list(order), ctrl, n_steps)
        layout = self.layout
        expected = self.t + n_steps * self.plant.dt + SETTLE_TIME
        # MuJoCo resets a robot whose accelerations blow up (its time starts
        # again): that, or any non-finite number, is a non-finite state
        finite = np.isfinite(final).all(axis=1) & (
            np.abs(final[:, 0] - expected) < 1e-6
        )
        if not finite.all():  # those keep their last state and pose
            where = np.arange(len(final)) if index is None else index
            self._stop(where[~finite], NON_FINITE_STATE)
            index, final = where[finite], final[finite]
            if not index.size:
                return
        qpos = final[:, layout.qpos]
        quat = qpos[:, 3:7]
        up_z = 1.0 - 2.0 * (quat[:, 1] ** 2 + quat[:, 2] ** 2)
        tipped = up_z < math.cos(self.robot.tip_angle)
        # every wheel off the floor by more than lift_height
        clearance = layout.lowest_hub(qpos) - self.robot.wheel_radius
        lifted = ~tipped & (clearance > self.robot.lift_height)
        if tipped.any() or lifted.any():  # stopped after this step, recorded
            where = np.arange(len(final)) if index is None else index
            self._stop(where[tipped], TIPPED_OVER)
            self._stop(where[lifted], LEFT_FLOOR)
        keep = slice(None) if index is None else index
        self.physics_state[keep] = final
        previous = self._pose[keep, 2]
        pose = np.empty((len(final), 3))
        pose[:, 0], pose[:, 1] = qpos[:, 0], qpos[:, 1]
        pose[:, 2] = previous + _wrap(_yaw(quat) - previous)
        self._pose[keep] = pose
        ticks = encoder_ticks(final[:, layout.wheels], self.robot)
        self._odometry[keep] = integrate_odometry(
            self._odometry[keep], ticks - self._ticks[keep], self.robot
        )
        self._ticks[keep] = ticks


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
        # third row of the base's rotation matrix, times each hub's position
        hx, hy, hz = self.hubs[:, 0], self.hubs[:, 1], self.hubs[:, 2]
        height = (
            (2.0 * (x * z - w * y))[:, None] * hx
            + (2.0 * (y * z + w * x))[:, None] * hy
            + (1.0 - 2.0 * (x * x + y * y))[:, None] * hz
        )
        return np.asarray(qpos[:, 2] + height.min(axis=1))


def turtlebot3_plant(
    *,
    friction: npt.ArrayLike = 1.0,
    mass_scale: npt.ArrayLike = 1.0,
    timestep: float | None = None,
    threads: int | None = None,
) -> PhysicsPlant:
    """Return a physics plant of TurtleBot3 Burgers (:data:`TURTLEBOT3`).

    Parameters
    ----------
    friction, mass_scale, timestep, threads
        As for :class:`PhysicsPlant`.

    Returns
    -------
    PhysicsPlant
        The plant, to :meth:`~PhysicsPlant.start` at the initial poses.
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
    friction: npt.ArrayLike = 1.0,
    mass_scale: npt.ArrayLike = 1.0,
    timestep: float | None = None,
    threads: int | None = None,
) -> PhysicsPlant:
    """Return a physics plant of Jackal-size skid-steers (:data:`JACKAL`).

    Parameters
    ----------
    friction, mass_scale, timestep, threads
        As for :class:`PhysicsPlant`.

    Returns
    -------
    PhysicsPlant
        The plant, to :meth:`~PhysicsPlant.start` at the initial poses.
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
