"""Executors beyond the standard library's, for :func:`~tsfmpc.montecarlo.monte_carlo`.

Any :class:`concurrent.futures.Executor` runs a study's chunks: a process pool,
a ``dask.distributed`` client's ``get_executor()``. :func:`process_pool` is
the standard library's process pool whose workers never outlive the process
that started them; :class:`RayExecutor` adapts Ray (the optional extra
``pip install 'tsfmpc[ray]'``) to that interface.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any, TypeVar

from ._blas import single_threaded_blas
from ._parent import PARENT_POLL, watch_parent

__all__ = ["PARENT_POLL", "RayExecutor", "process_pool"]

R = TypeVar("R")


class RayExecutor(Executor):
    """Run tasks as Ray remote functions, as a :class:`concurrent.futures.Executor`.

    Parameters
    ----------
    **init : Any
        Passed to ``ray.init`` when Ray is not running yet (e.g. ``address=
        "ray://head:10001"`` for a cluster, or ``num_cpus=2`` locally); the
        executor then shuts Ray down with itself. When Ray already runs, it is
        used as it is and left running.

    Examples
    --------
    Run a study's chunks on a local Ray instance (tested in
    ``tests/test_study.py``)::

        with RayExecutor(num_cpus=2) as executor:
            table = monte_carlo(controller, reference, e0, t_final=20.0,
                                dt=5e-3, executor=executor)
    """

    def __init__(self, **init: Any) -> None:
        try:
            import ray
        except ImportError:
            raise ImportError(
                "RayExecutor needs Ray: pip install 'tsfmpc[ray]'"
            ) from None
        self._ray = ray
        self._owner = not ray.is_initialized()
        if self._owner:
            ray.init(**{"include_dashboard": False, **init})
        self._remote: dict[Callable[..., Any], Any] = {}

    def submit(self, fn: Callable[..., R], /, *args: Any, **kwargs: Any) -> Future[R]:
        """Schedule ``fn(*args, **kwargs)`` on Ray; return its future."""
        remote = self._remote.get(fn)
        if remote is None:
            remote = self._remote[fn] = self._ray.remote(fn)
        future: Future[R] = remote.remote(*args, **kwargs).future()
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Shut Ray down if this executor started it."""
        if self._owner and self._ray.is_initialized():
            self._ray.shutdown()


def process_pool(
    max_workers: int, *, initializer: Callable[[], object] | None = None
) -> ProcessPoolExecutor:
    """Return a process pool whose workers end when this process ends.

    A worker of a plain :class:`~concurrent.futures.ProcessPoolExecutor`
    outlives a parent killed by SIGKILL (it is adopted by init and keeps its
    memory). Each worker of this pool runs a watchdog thread that checks its
    parent's pid every :data:`PARENT_POLL` seconds and ends the worker
    (``os._exit``) once the parent is gone, however it died. (Linux's
    ``PR_SET_PDEATHSIG`` is not used: it fires when the *thread* that
    started the worker ends, which need not be the parent's end.)

    Parameters
    ----------
    max_workers : int
        Worker processes.
    initializer : callable, optional
        Called with no argument in each worker once its watchdog runs (a
        module-level function: it is pickled for ``spawn``).

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor
        The pool (use it as a context manager).
    """
    return ProcessPoolExecutor(
        max_workers, initializer=_die_with_parent, initargs=(os.getpid(), initializer)
    )


def _die_with_parent(owner: int, then: Callable[[], object] | None) -> None:
    """Start the worker's watchdog (the pool's initializer).

    The worker's parent is the pool's `owner` (``fork``) or the process that
    forks for it (``forkserver``, which ends with the owner): either way the
    worker ends once its parent has changed.
    """
    parent = os.getppid()
    if parent != owner:
        try:
            os.kill(owner, 0)
        except ProcessLookupError:  # the owner died before the worker got here
            os._exit(1)
        except PermissionError:  # pragma: no cover - alive, another user's pid
            pass
    watch_parent(parent)
    single_threaded_blas()  # the pool's workers share the cores
    if then is not None:
        then()
