"""One clock per bag: header stamps, or the time the recorder received each message.

A bag holds two clocks. Every message is logged at the time ``ros2 bag
record`` received it (the *receive* clock: wall time, unless the recorder ran
with ``--use-sim-time``), and a message with a header carries the stamp its
publisher gave it (the *header* clock: simulation time when the nodes run
with ``use_sim_time``, as Nav2's simulations do). On a simulation the two are
about 1.8e9 s apart, and simulation time may run slower than wall time.

A run is read on one clock. On the header clock (the default) a message
without a header (``geometry_msgs/Twist``, Nav2 Humble's ``/cmd_vel``) is
mapped from its receive time by a :class:`ClockMap` estimated from a topic
that carries both (``/clock`` when it was recorded, else the robot's poses,
else ``/tf``): the offset ``header - receive`` of that topic, interpolated
in receive time, so that a simulation running at a real-time factor other
than one is followed too; beyond the topic's first and last message the
offset is held. On the receive clock every message is
timed by its receive time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["CLOCKS", "ClockMap", "check_clock"]

#: the clocks a bag can be read on
CLOCKS = ("header", "receive")


def check_clock(clock: str) -> str:
    """Return `clock` if it is one of :data:`CLOCKS`, else raise ValueError."""
    if clock not in CLOCKS:
        raise ValueError(f"`clock` must be 'header' or 'receive', got {clock!r}")
    return clock


@dataclass(frozen=True)
class ClockMap:
    """Receive time to header time, from a topic that carries both.

    Parameters
    ----------
    topic : str
        The topic it was estimated from.
    receive : ndarray of int64, shape (n,)
        Receive times of that topic's messages, ns, increasing.
    offset : ndarray of int64, shape (n,)
        ``header - receive`` of those messages, ns.
    """

    topic: str
    receive: Any
    offset: Any

    @classmethod
    def estimate(cls, topic: str, receive: Any, header: Any) -> ClockMap:
        """Return the map given by the messages of `topic`.

        Parameters
        ----------
        topic : str
            The topic (for messages).
        receive, header : ndarray of int64, shape (n,)
            Each message's receive time and header stamp, ns.

        Returns
        -------
        ClockMap
            The map; of several messages received at the same time, the
            first is kept.

        Raises
        ------
        ValueError
            If `topic` has no message.
        """
        r = np.asarray(receive, dtype=np.int64)
        h = np.asarray(header, dtype=np.int64)
        if len(r) == 0:
            raise ValueError(f"topic {topic!r} has no message to relate the clocks")
        order = np.argsort(r, kind="stable")
        r, h = r[order], h[order]
        first = np.insert(r[1:] != r[:-1], 0, True)
        return cls(topic, r[first], (h - r)[first])

    @property
    def median_offset_ns(self) -> int:
        """The median of ``header - receive``, ns."""
        return int(np.median(self.offset))

    def __call__(self, receive: Any) -> Any:
        """Return the header time of messages received at `receive`.

        Parameters
        ----------
        receive : ndarray of int64, shape (m,)
            Receive times, ns.

        Returns
        -------
        ndarray of int64, shape (m,)
            ``receive + offset(receive)``, the offset interpolated linearly
            between this map's messages and held beyond them.
        """
        r = np.asarray(receive, dtype=np.int64)
        # integers near 1.8e18 ns lose 8 bits in float64: interpolate the
        # offset relative to its median and the time relative to the first
        # message, both small enough to be exact
        base = self.median_offset_ns
        x = (self.receive - self.receive[0]).astype(np.float64)
        residual = (self.offset - base).astype(np.float64)
        at = np.interp((r - self.receive[0]).astype(np.float64), x, residual)
        return r + base + np.round(at).astype(np.int64)
