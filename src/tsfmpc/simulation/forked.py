"""Shares of a batch run in forked processes, their records in shared memory.

A batch's robots are independent, so each contiguous share of them can run
its own loop anywhere. Threads share one interpreter: numpy releases its lock
over each array operation, but the loop's Python between them holds the lock
(measured on a loaded machine: two threads slower than one on a 10,000-robot batch).
A forked child runs its share with an interpreter of its own and writes its
records (the large arrays) straight into memory mapped before the fork, which
the parent then reads without a copy through a pipe; only the small rest of
the loop's state (failures, counters, the reference record) is pickled back.

The parent runs the first share itself, so that its objects (the caller's
controller and generator) end as a one-process run leaves them. A child that
fails sends its exception, which the parent raises; a child that dies is an
error naming its signal; an interrupted parent kills its children. A child
ends (``os._exit``) whatever happens, so it never runs the parent's cleanup,
and ends by itself once its parent is gone.
"""

from __future__ import annotations

import mmap
import os
import pickle
import signal
from collections.abc import Callable
from typing import Any

import numpy as np

from .._blas import one_blas_thread, single_threaded_blas
from .._parent import watch_parent
from .._typing import FloatArray

__all__ = ["Arena", "can_fork", "run_forked"]

_ALIGN = 64  # bytes: each array starts on a cache line


def can_fork() -> bool:
    """Whether this platform forks (POSIX; not Windows)."""
    return hasattr(os, "fork")


class Arena:
    """Float64 arrays carved from one shared anonymous mapping, in order.

    Memory mapped before a fork is shared by parent and child: what the
    child writes, the parent reads. Pages are committed as they are written.
    """

    def __init__(self, nbytes: int) -> None:
        self.buffer = mmap.mmap(-1, max(int(nbytes), 1))
        self.size = len(self.buffer)
        self.offset = 0
        self._base = np.frombuffer(self.buffer, dtype=np.uint8).ctypes.data

    @staticmethod
    def bytes_for(*shapes: tuple[int, ...]) -> int:
        """Return the bytes that arrays of `shapes` take in an arena."""
        return sum(_aligned(8 * int(np.prod(s))) for s in shapes)

    def empty(self, shape: tuple[int, ...]) -> FloatArray:
        """Return the next uninitialized array of `shape`."""
        nbytes = 8 * int(np.prod(shape))
        if self.offset + nbytes > self.size:
            raise MemoryError(
                f"the shared record holds {self.size} bytes, {self.offset} used: "
                f"no room for an array of shape {shape}"
            )
        out: FloatArray = np.ndarray(
            shape, dtype=np.float64, buffer=self.buffer, offset=self.offset
        )
        self.offset += _aligned(nbytes)
        return out

    def locate(self, array: FloatArray | None) -> tuple[int, tuple[int, ...]] | None:
        """Return where `array` (one of this arena's) lies: offset and shape."""
        if array is None:
            return None
        return array.ctypes.data - self._base, array.shape

    def view(self, where: tuple[int, tuple[int, ...]] | None) -> FloatArray | None:
        """Return the array at `where` (from :meth:`locate`)."""
        if where is None:
            return None
        offset, shape = where
        out: FloatArray = np.ndarray(
            shape, dtype=np.float64, buffer=self.buffer, offset=offset
        )
        return out


def _aligned(nbytes: int) -> int:
    return -(-nbytes // _ALIGN) * _ALIGN


#: A share's work: given its index and the allocator of its records, run it
#: and return its records (name -> array or None) and the rest (picklable).
ShareWork = Callable[
    [int, Callable[[tuple[int, ...]], FloatArray]],
    tuple[dict[str, FloatArray | None], dict[str, Any]],
]


def run_forked(
    work: ShareWork, shares: int, record_bytes: list[int]
) -> list[tuple[dict[str, FloatArray | None], dict[str, Any]]]:
    """Run ``work(j, empty)`` for each share, shares 1.. in forked children.

    Parameters
    ----------
    work : callable
        ``work(j, empty) -> (records, rest)``; `empty` allocates the share's
        records (shared memory in a child, ``np.empty`` here).
    shares : int
        The number of shares (share 0 runs in this process).
    record_bytes : list of int
        For each share, an upper bound of the bytes its records take.

    Returns
    -------
    list
        Each share's ``(records, rest)``, in order.

    Raises
    ------
    Exception
        The first failing share's own exception (children's in share order);
        RuntimeError for a child that died without reporting.
    """
    arenas = [Arena(record_bytes[j]) for j in range(shares)]
    children: list[tuple[int, int]] = []  # (pid, read end of its pipe)
    owner = os.getpid()
    try:
        for j in range(1, shares):
            read, write = os.pipe()
            pid = os.fork()
            if pid == 0:  # the child: never returns
                os.close(read)
                _child(work, j, arenas[j], write, owner)
            os.close(write)
            children.append((pid, read))
        with one_blas_thread():  # the children share the cores with it
            outcomes = [work(0, np.empty)]
        failure: BaseException | None = None
        for j in range(1, shares):
            pid, read = children[0]
            report = _read_all(read)
            children[0] = (pid, -1)  # read and closed; not yet reaped
            _, code = os.waitpid(pid, 0)
            children.pop(0)
            try:
                kind, payload = pickle.loads(report)
            except Exception:
                kind, payload = "died", _death(code)
            if kind == "ok":
                where, rest = payload
                records = {name: arenas[j].view(w) for name, w in where.items()}
                outcomes.append((records, rest))
            elif failure is None:
                failure = payload if kind == "error" else RuntimeError(payload)
        if failure is not None:
            raise failure
        return outcomes
    finally:
        for pid, read in children:  # interrupted: the children are not needed
            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass
            if read >= 0:
                os.close(read)


def _child(work: ShareWork, j: int, arena: Arena, write: int, owner: int) -> None:
    """Run share `j`, send its report down `write`, and end the process."""
    code = 0
    try:
        watch_parent(owner)
        single_threaded_blas()
        records, rest = work(j, arena.empty)
        where = {name: arena.locate(a) for name, a in records.items()}
        report = pickle.dumps(("ok", (where, rest)))
    except BaseException as exc:
        code = 1
        try:
            report = pickle.dumps(("error", exc))
        except Exception:
            report = pickle.dumps(("died", f"share {j} failed: {exc!r}"))
    try:
        view = memoryview(report)
        while view:
            view = view[os.write(write, view) :]
    finally:
        os._exit(code)


def _read_all(fd: int) -> bytes:
    chunks = []
    try:
        while chunk := os.read(fd, 1 << 20):
            chunks.append(chunk)
    finally:
        os.close(fd)
    return b"".join(chunks)


def _death(code: int) -> str:
    if os.WIFSIGNALED(code):
        name = signal.Signals(os.WTERMSIG(code)).name
        return f"a worker process of the batch was killed by {name}"
    return (
        "a worker process of the batch ended without reporting "
        f"(exit status {os.waitstatus_to_exitcode(code)})"
    )
