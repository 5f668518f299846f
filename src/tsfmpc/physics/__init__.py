"""MuJoCo physics for the controllers: robots that are not the law's model.

The kinematic unicycle that every controller here assumes is what
:func:`tsfmpc.simulate` integrates by default. This package gives robots with
mass, inertia, motors with torque limits and a velocity loop, tyres that slip
and a caster, and odometry integrated from wheel encoders: a TurtleBot3 Burger
(:data:`TURTLEBOT3`) and a four-wheel skid-steer of Clearpath Jackal size
(:data:`JACKAL`), each an MJCF model in ``tsfmpc/physics/robots/`` with every
number's source named, behind :class:`PhysicsPlant`.

Needs the ``mujoco`` extra (``pip install 'tsfmpc[mujoco]'``); MuJoCo is
imported only inside this package.
"""

from __future__ import annotations

from .odometry import encoder_ticks, integrate_odometry
from .plant import (
    LEFT_FLOOR,
    NON_FINITE_COMMAND,
    NON_FINITE_STATE,
    OK,
    TIPPED_OVER,
    PhysicsPlant,
    PhysicsRun,
    jackal_plant,
    turtlebot3_plant,
)
from .robot import JACKAL, TURTLEBOT3, Robot, load_model

__all__ = [
    "JACKAL",
    "LEFT_FLOOR",
    "NON_FINITE_COMMAND",
    "NON_FINITE_STATE",
    "OK",
    "TIPPED_OVER",
    "TURTLEBOT3",
    "PhysicsPlant",
    "PhysicsRun",
    "Robot",
    "encoder_ticks",
    "integrate_odometry",
    "jackal_plant",
    "load_model",
    "turtlebot3_plant",
]
