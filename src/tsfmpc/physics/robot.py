"""A wheeled robot for the physics plant: its MJCF model and its base driver.

A :class:`Robot` is what a robot's base driver knows about it: the wheel
radius and the wheel separation its ``(v, omega) -> wheel speeds`` mapping
uses, the velocity limits it enforces before the motors, the encoder
resolution its odometry reads, and which joints and actuators are the left
and the right wheels. The MuJoCo model (``physics/robots/*.xml``) holds the
rest: masses, inertias, contacts and the motors; every number in it has its
source named in a comment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .._optional import import_optional
from .._typing import FloatArray
from .._validation import as_components, check_positive, check_positive_int
from ..simulation.limits import ActuatorLimits

__all__ = ["JACKAL", "TURTLEBOT3", "Robot", "load_model"]

_INPUT = ("v", "omega")


@dataclass(frozen=True)
class Robot:
    """A differential-drive or skid-steer robot, as its base driver sees it.

    Parameters
    ----------
    name : str
        A name for messages and records.
    model_file : str or Path
        The MJCF model: a file name in ``tsfmpc/physics/robots/`` or a path.
    wheel_radius : float
        The radius the driver's mapping uses, m.
    track : float
        The wheel separation the driver's mapping uses, m. For a skid-steer
        this is the effective separation (geometric track times the driver's
        slip multiplier), the one that turns wheel speeds into the yaw rate.
    v_max, omega_max : float
        The driver's limits, m/s and rad/s: each axis of a command is clamped
        to ``[-max, max]`` before the wheel mapping, as the robot's firmware
        or velocity controller does.
    wheel_speed_max : float
        The fastest a wheel turns, rad/s (the motor's, or its set point's
        range in the model): what :meth:`limits` bounds the wheels by.
    encoder_ticks : int
        Encoder pulses per wheel revolution.
    left_wheels, right_wheels : tuple of str
        The wheel hinge joints of each side; each has a velocity actuator of
        the same name. The odometry reads the mean of a side's encoders.
    base_body : str, optional
        The free body whose planar pose is the robot's pose ``q``.
    tip_angle : float, optional
        Tilt of the base (rad) beyond which the robot has tipped over.
    lift_height : float, optional
        Height above the floor (m) of the lowest wheel beyond which the robot
        has left the floor.
    """

    name: str
    model_file: str | Path
    wheel_radius: float
    track: float
    v_max: float
    omega_max: float
    wheel_speed_max: float
    encoder_ticks: int
    left_wheels: tuple[str, ...]
    right_wheels: tuple[str, ...]
    base_body: str = "base_footprint"
    tip_angle: float = math.pi / 4
    lift_height: float = 0.02

    def __post_init__(self) -> None:
        for name in (
            "wheel_radius",
            "track",
            "v_max",
            "omega_max",
            "wheel_speed_max",
            "tip_angle",
            "lift_height",
        ):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))
        check_positive_int(self.encoder_ticks, "encoder_ticks")
        for side in ("left_wheels", "right_wheels"):
            wheels = getattr(self, side)
            if (
                not isinstance(wheels, tuple)
                or not wheels
                or not all(isinstance(w, str) for w in wheels)
            ):
                raise TypeError(
                    f"`{side}` must be a non-empty tuple of joint names, got {wheels!r}"
                )
        if len(self.left_wheels) != len(self.right_wheels):
            raise ValueError(
                "`left_wheels` and `right_wheels` must have as many wheels, got "
                f"{len(self.left_wheels)} and {len(self.right_wheels)}"
            )

    @property
    def model_path(self) -> Path:
        """The MJCF file: `model_file` if it is a path, else the packaged one."""
        path = Path(self.model_file)
        if path.is_absolute() or path.parent != Path("."):
            return path
        return Path(__file__).with_name("robots") / path.name

    @property
    def wheels(self) -> tuple[str, ...]:
        """All wheel joints, left side first (the order of the actuators)."""
        return self.left_wheels + self.right_wheels

    @property
    def n_wheels(self) -> int:
        """How many wheels (and velocity actuators) the robot has."""
        return len(self.wheels)

    @property
    def tick(self) -> float:
        """One encoder pulse, rad."""
        return 2.0 * math.pi / self.encoder_ticks

    def wheel_speeds(self, u: npt.ArrayLike) -> FloatArray:
        """Return the wheel set points the driver sends for a command.

        Each axis is clamped to the driver's limits (``|v| <= v_max``,
        ``|omega| <= omega_max``), then ``w_left = (v - omega l / 2) / r`` and
        ``w_right = (v + omega l / 2) / r``.

        Parameters
        ----------
        u : array_like, shape (..., 2)
            Command ``(v, omega)``, m/s and rad/s.

        Returns
        -------
        ndarray, shape (..., 2)
            ``(w_left, w_right)`` in rad/s, for every wheel of that side.

        Examples
        --------
        >>> TURTLEBOT3.wheel_speeds([0.22, 0.0]).round(3)
        array([6.667, 6.667])
        >>> TURTLEBOT3.wheel_speeds([1.0, 0.0]).round(3)  # clamped to 0.22 m/s
        array([6.667, 6.667])
        """
        u = as_components(u, "u", 2, _INPUT)
        return wheel_speeds(u, self)

    def limits(self) -> ActuatorLimits:
        """Return the robot's bounds as :class:`~tsfmpc.ActuatorLimits`.

        Returns
        -------
        ActuatorLimits
            `v_max`, `omega_max` and `wheel_speed_max` with the driver's wheel
            model: what :func:`~tsfmpc.feasible_path` times a path within.
        """
        return ActuatorLimits(
            v_max=self.v_max,
            omega_max=self.omega_max,
            wheel_speed_max=self.wheel_speed_max,
            wheel_radius=self.wheel_radius,
            track=self.track,
        )

    def unicycle_from_ticks(self, d_left: Any, d_right: Any) -> tuple[Any, Any]:
        """Return the travelled distance and turn of encoder increments.

        Parameters
        ----------
        d_left, d_right : ndarray
            Encoder increments of each side, in ticks (a side's mean).

        Returns
        -------
        ds, dtheta : ndarray
            Distance (m) and heading change (rad) by the driver's mapping.
        """
        s_left = d_left * (self.tick * self.wheel_radius)
        s_right = d_right * (self.tick * self.wheel_radius)
        return 0.5 * (s_left + s_right), (s_right - s_left) / self.track


def wheel_speeds(u: FloatArray, robot: Robot) -> FloatArray:
    """Return the driver's wheel set points of a validated command."""
    v = np.minimum(np.maximum(u[..., 0], -robot.v_max), robot.v_max)
    omega = np.minimum(np.maximum(u[..., 1], -robot.omega_max), robot.omega_max)
    half = 0.5 * robot.track * omega
    out = np.empty(u.shape)
    out[..., 0] = (v - half) / robot.wheel_radius
    out[..., 1] = (v + half) / robot.wheel_radius
    return out


def load_model(
    robot: Robot,
    *,
    friction: float = 1.0,
    mass_scale: float = 1.0,
    timestep: float | None = None,
) -> Any:
    """Compile the robot's MuJoCo model, optionally varied.

    Parameters
    ----------
    robot : Robot
        The robot.
    friction : float, optional
        Factor on the sliding friction of every geom (the floor's and the
        wheels'; MuJoCo takes the larger of a contact's two).
    mass_scale : float, optional
        Factor on the mass and inertia of the base body (a payload at its
        centre of mass, or a lighter build).
    timestep : float, optional
        Physics step in s; the model's own by default.

    Returns
    -------
    mujoco.MjModel
        The compiled model.

    Raises
    ------
    ValueError
        If the file cannot be read or compiled, or lacks a body, joint or
        actuator the robot names.
    """
    mujoco = import_optional("mujoco", "mujoco", "tsfmpc.physics")
    friction = check_positive(friction, "friction")
    mass_scale = check_positive(mass_scale, "mass_scale")
    path = robot.model_path
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        raise ValueError(
            f"robot {robot.name!r}: its model {path} could not be read: {exc}"
        ) from None
    if timestep is not None:
        spec.option.timestep = check_positive(timestep, "timestep")
    for geom in spec.geoms:
        geom.friction[0] *= friction
    base = spec.body(robot.base_body)
    if base is None:
        raise ValueError(
            f"robot {robot.name!r}: its model {path} has no body "
            f"{robot.base_body!r} (`base_body`)"
        )
    base.mass *= mass_scale
    base.inertia = np.asarray(base.inertia) * mass_scale
    try:
        model = spec.compile()
    except ValueError as exc:
        raise ValueError(
            f"robot {robot.name!r}: its model {path} does not compile: {exc}"
        ) from None
    _check_names(robot, model, mujoco, path)
    return model


def _check_names(robot: Robot, model: Any, mujoco: Any, path: Path) -> None:
    root = model.body(robot.base_body)
    if model.jnt_type[model.body_jntadr[root.id]] != mujoco.mjtJoint.mjJNT_FREE:
        raise ValueError(
            f"robot {robot.name!r}: body {robot.base_body!r} of {path} must have "
            "a free joint as its first joint"
        )
    for i, wheel in enumerate(robot.wheels):
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, wheel) < 0:
            raise ValueError(
                f"robot {robot.name!r}: its model {path} has no joint {wheel!r}"
            )
        actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, wheel)
        if actuator != i:
            raise ValueError(
                f"robot {robot.name!r}: actuator {i} of {path} must be the velocity "
                f"actuator {wheel!r} (the wheels' order, left side first), got "
                f"{'none' if actuator < 0 else model.actuator(i).name!r}"
            )
    if model.nu != len(robot.wheels):
        raise ValueError(
            f"robot {robot.name!r}: {path} has {model.nu} actuators, the robot "
            f"names {len(robot.wheels)} wheels"
        )


#: ROBOTIS TurtleBot3 Burger (``robots/turtlebot3_burger.xml``): wheel radius
#: 0.033 m and separation 0.160 m, limits 0.22 m/s and 2.84 rad/s (ROBOTIS
#: e-Manual, TurtleBot3 specifications; the OpenCR firmware clamps commands to
#: them), wheels at most 6.707 rad/s (the XL430-W250's no-load speed at a
#: charged 12.6 V battery: robots/turtlebot3_burger.xml), 4096 pulses per
#: revolution (XL430-W250 encoder).
TURTLEBOT3 = Robot(
    name="turtlebot3_burger",
    model_file="turtlebot3_burger.xml",
    wheel_radius=0.033,
    track=0.160,
    v_max=0.22,
    omega_max=2.84,
    wheel_speed_max=6.707,
    encoder_ticks=4096,
    left_wheels=("wheel_left",),
    right_wheels=("wheel_right",),
)

#: A four-wheel skid-steer of Clearpath Jackal size
#: (``robots/clearpath_jackal.xml``): wheel radius 0.098 m and track
#: 0.37559 m (jackal_description), the velocity controller's wheel separation
#: multiplier 1.5 and limits 2.0 m/s and 4.0 rad/s (jackal_control
#: control.yaml), wheel set points within +-26 rad/s (MuJoCo Menagerie's
#: Jackal). Encoder: the driver here reads 4096 pulses per wheel
#: revolution (Clearpath does not publish the Jackal's; an assumption).
JACKAL = Robot(
    name="clearpath_jackal",
    model_file="clearpath_jackal.xml",
    wheel_radius=0.098,
    track=1.5 * 0.37559,
    v_max=2.0,
    omega_max=4.0,
    wheel_speed_max=26.0,
    encoder_ticks=4096,
    left_wheels=("wheel_front_left", "wheel_rear_left"),
    right_wheels=("wheel_front_right", "wheel_rear_right"),
)
