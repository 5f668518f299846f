"""The piece a robot's node calls at every pose: :class:`ControlLoop`.

``loop.step(stamp, pose)`` turns a measured pose into the command to send,
with the controllers and references of :func:`~tsfmpc.simulate` and what a
real loop adds around them: a time origin, stamps that must increase, poses
that arrive late, repeat or jump, the end of the reference, actuator and rate
limits, and a bounded log of every step that turns into a
:class:`~tsfmpc.SimulationResult` for the same metrics and plots. A step
never raises on what it receives: each returns a :class:`Command` with a
:class:`LoopStatus`, and anything but ``OK`` or ``HELD`` commands zero.

What happens at a step (``now`` defaults to `stamp`):

=========================  =============================================
``OK``                     a new pose: the controller's command
``HELD``                   no new pose (the same or an older stamp, or a
                           clock that went back) and the last one is within
                           `timeout`: the last command held
                           (``OUT_OF_ORDER`` when the stamp or clock went back)
``STALE``                  the newest pose is older than `timeout`: zero
``JUMP``                   the pose is more than `max_jump` from the last
                           good one: zero (a second pose near the far one is
                           a relocalisation: tracked from there)
``INVALID``                a non-finite or malformed stamp, pose or clock,
                           or a pose stamped more than `timeout` ahead of
                           the clock (``now``, or the newest plausible
                           stamp): zero (it changes nothing else)
``FAULT``                  the controller or the reference failed: zero
``FINISHED``               past the reference's end: zero
=========================  =============================================
"""

from __future__ import annotations

import collections
import enum
import functools
import math
import numbers
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from ._typing import FloatArray
from ._validation import check_finite_float, check_positive, check_positive_int
from ._version import __version__
from .protocols import (
    Controller,
    ControlsOne,
    EvaluatesOne,
    Reference,
    ReferencePoint,
    capabilities_of,
    reset_controller,
)
from .references import point_of
from .simulation.limits import ActuatorLimits
from .simulation.result import SimulationResult, describe

__all__ = ["DEFAULT_LIMITS", "Command", "ControlLoop", "LoopLog", "LoopStatus"]

#: The bound of a :class:`ControlLoop` given no `limits`: ``|v| <= 10`` m/s
#: and ``|omega| <= 10`` rad/s, scaled together (the curvature kept). It is a
#: guard against absurd commands (a relocalisation far away asks the law for
#: ``e / h``), not a robot model: 45 and 3.5 times what a TurtleBot3 Burger
#: drives (:data:`~tsfmpc.TURTLEBOT3_BURGER`). Give your robot's limits;
#: ``ActuatorLimits()`` (no bound at all) turns the guard off.
DEFAULT_LIMITS = ActuatorLimits(v_max=10.0, omega_max=10.0)


class LoopStatus(str, enum.Enum):
    """What a :meth:`ControlLoop.step` did (see :mod:`tsfmpc.control_loop`)."""

    OK = "OK"
    HELD = "HELD"
    OUT_OF_ORDER = "OUT_OF_ORDER"
    STALE = "STALE"
    JUMP = "JUMP"
    INVALID = "INVALID"
    FAULT = "FAULT"
    FINISHED = "FINISHED"

    def __str__(self) -> str:
        """Return the value."""
        return self.value


_CODES = list(LoopStatus)
_CODE = {status: code for code, status in enumerate(_CODES)}
_OK, _HELD = _CODE[LoopStatus.OK], _CODE[LoopStatus.HELD]
_OUT_OF_ORDER = _CODE[LoopStatus.OUT_OF_ORDER]
_STATUS_OK = LoopStatus.OK  # a global: an enum member's lookup is ~4x slower


class Command(NamedTuple):
    """The command of one step: ``v, omega, status = loop.step(...)``.

    Attributes
    ----------
    v : float
        Speed to send, m/s (``geometry_msgs/Twist.linear.x``).
    omega : float
        Turn rate to send, rad/s (``Twist.angular.z``).
    status : LoopStatus
        What the step did.
    """

    v: float
    omega: float
    status: LoopStatus


#: A Command from its tuple, without the Python frame of its ``__new__``.
_command = functools.partial(tuple.__new__, Command)


class LoopLog(NamedTuple):
    """The steps a :class:`ControlLoop` kept, oldest first.

    Attributes
    ----------
    now, stamp : ndarray, shape (n,)
        The step's clock and its pose's stamp, s (as given).
    pose : ndarray, shape (n, 3)
        The pose given.
    command : ndarray, shape (n, 2)
        The command returned.
    status : ndarray of LoopStatus, shape (n,)
        What each step did.
    saturated : ndarray of bool, shape (n,)
        Where a limit changed the command.
    """

    now: FloatArray
    stamp: FloatArray
    pose: FloatArray
    command: FloatArray
    status: Any
    saturated: Any


#: columns of a log row: now, stamp, x, y, theta, v, omega, status, saturated
_COLUMNS = 9


class ControlLoop:
    """A controller and its reference, run one pose at a time on a robot.

    Parameters
    ----------
    controller : Controller
        Any controller of :func:`~tsfmpc.simulate` (``u = ctrl(t, q, ref)``);
        what it declares is used: its reference lead (a controller with a
        period sees the reference that far ahead).
    reference : Reference
        The reference; its fast float path (``evaluate_one``) when it has one.
        A reference with ``t_max`` ends there: the loop then commands zero.
    limits : ActuatorLimits, optional
        Applied to every command (rate limits over the time since the last
        command; a zero command of a fault is not rate-limited). Default:
        :data:`DEFAULT_LIMITS`, a guard of 10 m/s and 10 rad/s against absurd
        commands; the log's ``saturated`` says where a bound acted.
    t0 : float, optional
        The clock value (s) at which the reference's time is 0. Default: the
        stamp of the first new pose.
    timeout : float, optional
        A pose older than this (``now - stamp``, s) stops the robot; a pose
        stamped more than this ahead of the clock (`now`, or without it the
        newest plausible stamp) is refused (INVALID): without `now`, poses are
        expected at least this often.
    max_jump : float or None, optional
        A pose farther than this (m) from the last good one stops the robot
        (a localisation glitch); a second pose consistent with the far one is
        taken as a relocalisation and tracked from. None: no check.
    log_size : int, optional
        Steps kept in the log (a ring buffer: the oldest go first).

    Examples
    --------
    >>> import tsfmpc
    >>> loop = ControlLoop(tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle())
    >>> v, omega, status = loop.step(0.0, (1.0, 0.0, 1.6))
    >>> status
    <LoopStatus.OK: 'OK'>
    >>> loop.step(0.02, (float("nan"), 0.0, 1.6)).status
    <LoopStatus.INVALID: 'INVALID'>
    """

    def __init__(
        self,
        controller: Controller,
        reference: Reference,
        *,
        limits: ActuatorLimits | None = None,
        t0: float | None = None,
        timeout: float = 0.1,
        max_jump: float | None = 1.0,
        log_size: int = 100_000,
    ) -> None:
        if not callable(controller):
            raise TypeError(f"`controller` must be callable, got {controller!r}")
        if not callable(reference):
            raise TypeError(f"`reference` must be callable, got {reference!r}")
        if limits is not None and not isinstance(limits, ActuatorLimits):
            raise TypeError(f"`limits` must be an ActuatorLimits, got {limits!r}")
        self.controller, self.reference = controller, reference
        self.limits = DEFAULT_LIMITS if limits is None else limits
        self.lead = capabilities_of(controller).reference_lead
        self.t0 = None if t0 is None else check_finite_float(t0, "t0")
        self.timeout = check_positive(timeout, "timeout")
        self.max_jump = (
            None if max_jump is None else check_positive(max_jump, "max_jump")
        )
        self._log: collections.deque[tuple[float, ...]] = collections.deque(
            maxlen=check_positive_int(log_size, "log_size")
        )
        t_max = getattr(reference, "t_max", None)
        self.t_max = math.inf if t_max is None else float(t_max)
        self._one = (
            reference.evaluate_one
            if isinstance(reference, EvaluatesOne)
            else lambda t: point_of(reference(t))
        )
        self._law = (
            controller.evaluate_one
            if isinstance(controller, ControlsOne)
            else self._call_controller
        )
        self.last_error = ""
        self._stamp = -math.inf  # the newest pose accepted
        self._pose: tuple[float, float, float] | None = None  # the last good one
        self._candidate: tuple[float, float] | None = None  # a jumped position
        self._ahead: float | None = None  # a stamp far ahead of the newest
        self._behind: float | None = None  # a stamp far behind the newest
        self._command = (0.0, 0.0)  # the command returned last
        self._now = -math.inf
        reset_controller(controller, reference)  # a stateful one starts clean

    def __repr__(self) -> str:
        """Show the controller and the reference."""
        return f"ControlLoop({self.controller!r}, {describe(self.reference)})"

    def step(
        self, stamp: float, pose: npt.ArrayLike, now: float | None = None
    ) -> Command:
        """Return the command for a pose measured at `stamp`.

        Parameters
        ----------
        stamp : float
            When the pose was measured, s (the clock of `t0`).
        pose : sequence of 3 floats
            ``(x, y, theta)`` in m, m, rad.
        now : float, optional
            The clock at this step, s (default `stamp`): a pose older than
            `timeout` at `now` stops the robot.

        Returns
        -------
        Command
            ``(v, omega, status)``; never raises on what it is given.
        """
        fast = False
        if (  # a driver's usual call: floats, the pose a tuple of them, no clock
            type(stamp) is float
            and now is None
            and type(pose) is tuple  # type: ignore[comparison-overlap]  # (ArrayLike)
            and len(pose) == 3
        ):
            x, y, th = pose
            newest, last = self._stamp, self._pose
            # a new pose on a clock moving on: what the checks of _admit find
            # for it, in fewer steps (the stamp stands for the clock; it is
            # neither held, out of order, stale nor ahead, and finite between
            # two finite stamps), not jumped
            fast = (
                type(x) is float
                and type(y) is float
                and type(th) is float
                and newest < stamp <= newest + self.timeout
                and stamp >= self._now
                and math.isfinite(x + y + th)
                and (
                    self.max_jump is None
                    or last is None
                    or math.hypot(x - last[0], y - last[1]) <= self.max_jump
                )
            )
        if fast:
            self._ahead = self._behind = self._candidate = None
            self._stamp = now = stamp
            # the caller's tuple, checked to hold three floats
            q: tuple[float, float, float] = pose  # type: ignore[assignment]
            self._pose = q
            t = stamp - self.t0  # type: ignore[operator]  # set at the first pose
        else:
            admitted = self._admit(stamp, pose, now)
            if type(admitted) is Command:
                return admitted
            now, stamp, x, y, th, t = admitted  # type: ignore[misc]
            q = (x, y, th)
        if t >= self.t_max:
            return self._stop(now, stamp, q, LoopStatus.FINISHED)
        t_seen = t + self.lead  # the reference the controller declares it needs
        if t_seen > self.t_max:
            t_seen = self.t_max
        try:
            v, w = self._law(t, q, self._one(t_seen))
        except Exception as error:  # a node must not die: any failure is a FAULT
            self.last_error = f"{type(error).__name__}: {error}"
            return self._stop(now, stamp, q, LoopStatus.FAULT)
        if not math.isfinite(v + w):
            self.last_error = f"the controller returned ({v}, {w})"
            return self._stop(now, stamp, q, LoopStatus.FAULT)
        last_now = self._now
        if math.isfinite(last_now):
            v, w, hit = self.limits.apply_one(v, w, self._command, now - last_now)
        else:
            v, w, hit = self.limits.apply_one(v, w)
        self._command, self._now = (v, w), now
        self._log.append((now, stamp, x, y, th, v, w, _OK, hit))
        return _command((v, w, _STATUS_OK))

    def _admit(
        self, stamp: Any, pose: Any, now: Any
    ) -> Command | tuple[float, float, float, float, float, float]:
        """Check a step's stamp, pose and clock: a stop or hold, or what to track.

        Returns the :class:`Command` of a step that stops or holds, or
        ``(now, stamp, x, y, theta, t)`` of a new pose to track at
        reference time ``t``.
        """
        if (  # a driver's usual call: floats, and the pose as a tuple of them
            type(stamp) is float
            and now is None
            and isinstance(pose, tuple)
            and len(pose) == 3
            and type(pose[0]) is type(pose[1]) is type(pose[2]) is float
        ):
            clock, (x, y, th) = None, pose
        else:
            try:
                stamp = _number(stamp)
                clock = None if now is None else _number(now)
                if isinstance(pose, (str, bytes)):
                    raise TypeError("a pose is 3 numbers, not a string")
                x, y, th = (_number(c) for c in pose)
            except Exception as error:  # anything (10**400, a str, an object)
                self.last_error = f"unreadable stamp, pose or now: {error}"
                return self._stop(
                    math.nan, math.nan, (math.nan,) * 3, LoopStatus.INVALID
                )
        if clock is None:
            # no clock given: the newest plausible stamp stands for it
            clock = stamp if stamp > self._stamp else self._stamp
            guessed = True
        else:
            guessed = False
        if not math.isfinite(stamp + clock + x + y + th):
            self.last_error = "a non-finite stamp, pose or now"
            return self._stop(clock, stamp, (x, y, th), LoopStatus.INVALID)
        ahead = self._ahead_of_clock(stamp, clock, guessed)
        if ahead:
            self.last_error = ahead
            return self._stop(clock, stamp, (x, y, th), LoopStatus.INVALID)
        if guessed and stamp < self._stamp - self.timeout:
            # far behind the newest stamp: one is a late pose (held); a second
            # continuing it is a clock that went back (a restart): follow it
            behind, self._behind = self._behind, stamp
            if behind is not None and behind < stamp <= behind + self.timeout:
                self._stamp, self._behind = -math.inf, None
                clock = self._now = stamp
        now = clock
        if stamp <= self._stamp or now < self._now:
            # nothing new (the same or an older stamp, or a clock that went
            # back): hold the last command while the last pose is fresh
            code = _HELD if stamp == self._stamp else _OUT_OF_ORDER
            if now < self._now:
                # a clock that went back is the clock from now on; a pose
                # stamped well after it was stamped ahead of it: forgotten
                self._now = now
                if self._stamp > now + self.timeout:
                    self._stamp = -math.inf
            if now - self._stamp > self.timeout:
                return self._stop(now, stamp, (x, y, th), LoopStatus.STALE)
            v, w = self._command
            self._keep(now, stamp, x, y, th, v, w, code, False)
            return Command(v, w, _CODES[code])
        self._behind = None
        if self.t0 is None:
            self.t0 = stamp  # the first new pose is at the reference's time 0
        self._stamp, last = stamp, self._pose
        if now - stamp > self.timeout:
            self._pose = (x, y, th)
            return self._stop(now, stamp, (x, y, th), LoopStatus.STALE)
        if (
            self.max_jump is not None
            and last is not None
            and math.hypot(x - last[0], y - last[1]) > self.max_jump
        ):
            # one pose far away is a glitch (the last good pose stays the
            # baseline); a second one consistent with it, a relocalisation
            candidate, self._candidate = self._candidate, (x, y)
            if candidate is None or (
                math.hypot(x - candidate[0], y - candidate[1]) > self.max_jump
            ):
                return self._stop(now, stamp, (x, y, th), LoopStatus.JUMP)
        self._candidate = None
        self._pose = (x, y, th)
        return now, stamp, x, y, th, stamp - self.t0

    def _ahead_of_clock(self, stamp: float, clock: float, guessed: bool) -> str:
        """Return why `stamp` is ahead of the clock, or '' if it is not.

        Stamps may lead the clock by up to `timeout` (clocks of two machines
        differ a little). Without a clock, the newest plausible stamp stands
        for it: a stamp more than `timeout` after it is refused once, and a
        second stamp continuing the first (later, within `timeout`) is taken
        as the clock having moved on (a gap in the poses, a restart).
        """
        if not guessed:
            if stamp > clock + self.timeout:
                return (
                    f"the pose is stamped {stamp - clock:.6g} s ahead of the clock "
                    f"(`now` = {clock}), more than `timeout` = {self.timeout}"
                )
            return ""
        newest = self._stamp
        if stamp <= newest + self.timeout or not math.isfinite(newest):
            self._ahead = None
            return ""
        candidate, self._ahead = self._ahead, stamp
        if candidate is not None and candidate < stamp <= candidate + self.timeout:
            self._ahead = None
            return ""
        return (
            f"the pose is stamped {stamp - newest:.6g} s ahead of the newest plausible "
            f"stamp {newest}, more than `timeout` = {self.timeout} (no `now` "
            "given); a second pose continuing it is followed"
        )

    def _call_controller(
        self, t: float, pose: tuple[float, float, float], ref: ReferencePoint
    ) -> tuple[float, float]:
        """Return the law of a controller without a float path, by its call."""
        t_seen = min(t + self.lead, self.t_max)
        u = self.controller(t, np.array(pose), ref.sample(t_seen))
        v, w = (float(c) for c in np.asarray(u).reshape(2))
        return v, w

    def _stop(
        self,
        now: float,
        stamp: float,
        pose: tuple[float, float, float],
        status: LoopStatus,
    ) -> Command:
        """Command zero (not rate-limited: a stop is a stop) and log it."""
        self._command = (0.0, 0.0)
        if math.isfinite(now) and status is not LoopStatus.INVALID:
            self._now = now  # (an invalid step's clock is no evidence)
        self._keep(now, stamp, *pose, 0.0, 0.0, _CODE[status], False)
        return Command(0.0, 0.0, status)

    def _keep(self, *row: float) -> None:
        self._log.append(row)

    @property
    def log(self) -> LoopLog:
        """The steps kept, oldest first (a copy)."""
        rows = np.array(self._log, dtype=np.float64).reshape(-1, _COLUMNS)
        return LoopLog(
            now=rows[:, 0],
            stamp=rows[:, 1],
            pose=rows[:, 2:5],
            command=rows[:, 5:7],
            status=np.array([_CODES[int(c)] for c in rows[:, 7]], dtype=object),
            saturated=rows[:, 8].astype(bool),
        )

    def to_result(self) -> SimulationResult:
        """Return the steps that had a new pose as a record for metrics and plots.

        ``t`` are their stamps (in the reference's time), ``q`` and
        ``q_measured`` their poses, ``u[k]`` the command returned at pose
        ``k`` (so ``u`` has one row fewer, as in a simulation: the last
        command's interval has not ended), the reference and the error at the
        stamps. Metrics of it (``summarize``) are those of the measured poses.

        Raises
        ------
        ValueError
            If fewer than two steps had a new pose.
        """
        log = self.log
        # a new pose: a valid step whose stamp is later than every valid
        # step's before it (an invalid step's stamp, even a huge one, is no
        # evidence of anything)
        valid = log.status != LoopStatus.INVALID
        stamps = np.where(valid, log.stamp, -np.inf)
        earlier = np.maximum.accumulate(np.concatenate(([-np.inf], stamps[:-1])))
        fresh = valid & (log.stamp > earlier)
        if np.count_nonzero(fresh) < 2:
            raise ValueError(
                "the log must hold at least two steps with a new pose to make a "
                f"record, got {np.count_nonzero(fresh)}"
            )
        t0 = 0.0 if self.t0 is None else self.t0
        t = log.stamp[fresh] - t0
        q = log.pose[fresh]
        counts = collections.Counter(str(s) for s in log.status)
        return SimulationResult.from_poses(
            t,
            q,
            log.command[fresh][:-1],
            lambda times: self.reference(np.minimum(times, self.t_max)),
            message=f"a ControlLoop's log: {dict(sorted(counts.items()))}",
            metadata={
                "source": "ControlLoop",
                "controller": describe(self.controller),
                "reference": describe(self.reference),
                "limits": describe(self.limits),
                "t0": t0,
                "statuses": dict(counts),
                "saturated_fraction": float(np.mean(log.saturated[fresh])),
                "version": __version__,
            },
        )


def _number(value: Any) -> float:
    """Return a real number as a float (a str, a bool or a complex raises)."""
    if isinstance(value, float):
        return float(value)
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"not a real number: {type(value).__name__}")
    return float(value)  # an int beyond float range raises OverflowError
