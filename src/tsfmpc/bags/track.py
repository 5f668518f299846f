"""Run a controller offline on a bag's path into a bag a robot could have written."""

from __future__ import annotations

import math
import os

import numpy as np

from .._outputs import check_target
from .._validation import check_positive, check_positive_int
from ..protocols import Controller
from ..simulation import ActuatorLimits, SimulationResult, simulate
from ._messages import NS
from .clock import check_clock
from .evaluate import path_reference
from .read import read_bag
from .records import StampedCommands, StampedPoses, StampedTransforms
from .tf import compose, invert
from .write import write_bag

__all__ = ["track_bag"]


def track_bag(
    bag: str | os.PathLike[str],
    out: str | os.PathLike[str],
    controller: Controller,
    *,
    rate: float = 50.0,
    steps_per_sample: int = 10,
    limits: ActuatorLimits | None = None,
    accel_max: float | None = None,
    path_topic: str = "/plan",
    odom_topic: str = "/odom",
    cmd_topic: str = "/cmd_vel",
    path_index: int = -1,
    clock: str = "header",
    cmd_type: str = "Twist",
    storage: str = "sqlite3",
    overwrite: bool = False,
) -> SimulationResult:
    """Run `controller` offline on a bag's path and write what it commanded.

    The robot starts at the bag's first pose on `odom_topic` expressed in
    the path's frame through the bag's TF (or at the path's start);
    :func:`~tsfmpc.simulate` runs the loop at `rate` Hz under `limits` in the
    path's frame. The output bag holds, stamped from the time origin for
    ``ros2 bag play``: the path as read, a command on `cmd_topic` at every
    control sample, and the simulated ``nav_msgs/Odometry`` on `odom_topic`
    with its ``odom -> base_link`` on ``/tf`` as a robot's driver publishes
    them. Odometry read in another frame than the path's (``odom`` under a
    path in ``map``) is written in that frame, and the input's ``map ->
    odom`` at the start is written on ``/tf`` at every pose (a localizer
    that does not drift), so the output evaluates in the path's frame again.

    Parameters
    ----------
    bag, out : path
        The input bag and the output bag's folder (must not exist unless
        `overwrite`).
    controller : Controller
        Any controller (built with ``period=1/rate`` for the mid-sample law).
    rate : float, optional
        Control rate in Hz.
    steps_per_sample : int, optional
        RK4 steps of the plant per control sample.
    limits : ActuatorLimits, optional
        Applied to every command; also times a path without stamps.
    accel_max : float, optional
        For timing a path without stamps (see :func:`path_reference`).
    path_topic, odom_topic, cmd_topic : str, optional
        Topic names, in and out.
    path_index : int, optional
        Which path message of the input.
    clock : {'header', 'receive'}, optional
        The input's clock (see :func:`read_bag`).
    cmd_type : {'Twist', 'TwistStamped'}, optional
        The commands' message type (see :func:`write_bag`).
    storage : {'sqlite3', 'mcap'}, optional
        The output bag's storage.
    overwrite : bool, optional
        Replace an existing output bag that tsfmpc wrote (never the input,
        nor anything else: see :func:`~tsfmpc.bags.write_bag`).

    Returns
    -------
    SimulationResult
        The simulated run in the path's frame (its ``t`` from the time
        origin).

    Raises
    ------
    ValueError
        As :func:`read_bag`, :func:`path_reference` and
        :meth:`~tsfmpc.bags.tf.Transforms.express` (a start pose in a frame the
        bag's TF does not connect to the path's).
    """
    hz = check_positive(rate, "rate")
    steps = check_positive_int(steps_per_sample, "steps_per_sample")
    check_target(out, kind="bag", overwrite=overwrite, inputs=[bag])  # before the run
    check_clock(clock)
    run = read_bag(
        bag,
        path_topic=path_topic,
        odom_topic=odom_topic,
        cmd_topic=None,
        path_index=path_index,
        clock=clock,
    )
    reference, t0 = path_reference(run.path, limits=limits, accel_max=accel_max)
    frame = run.path.frame_id
    start = None
    if run.odometry is not None:
        start = run.transforms.express(
            run.odometry, frame, what=f"the poses on {odom_topic!r}"
        )
    if t0 is None:
        t0 = int(start.stamps[0]) if start is not None else 0
    period = 1.0 / hz
    t_max = float(reference.t_max)  # type: ignore[attr-defined]  # both kinds have one
    n = math.floor(t_max / period + 1e-9)
    if n < 1:
        raise ValueError(f"the path lasts {t_max} s: shorter than one control period")
    result = simulate(
        controller,
        reference,
        reference(0.0).q if start is None else start.poses[0],
        t_final=n * period,
        dt=period / steps,
        control_period=period,
        limits=limits,
        record_every=steps,
    )
    stamps = t0 + np.round(result.t * NS).astype(np.int64)
    odometry = StampedPoses(stamps, result.q, frame)
    transforms: tuple[StampedTransforms, ...] = ()
    read_in = frame if run.odometry is None else run.odometry.frame_id
    if start is not None and read_in != frame:
        # the input's map -> odom where the run starts, held
        held = run.transforms.lookup(frame, read_in, start.stamps[:1])[0]
        odometry = StampedPoses(stamps, compose(invert(held), result.q), read_in)
        transforms = (
            StampedTransforms(
                frame,
                read_in,
                stamps,
                np.repeat(held, len(stamps), axis=0),
            ),
        )
    write_bag(
        out,
        path=run.path,
        odometry=odometry,
        twists=result.u,
        commands=StampedCommands(stamps[:-1], result.u),
        transforms=transforms,
        path_topic=path_topic,
        odom_topic=odom_topic,
        cmd_topic=cmd_topic,
        cmd_type=cmd_type,
        storage=storage,
        overwrite=overwrite,
    )
    return result
