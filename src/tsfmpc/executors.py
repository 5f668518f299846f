"""Executors beyond the standard library's, for :func:`~tsfmpc.montecarlo.monte_carlo`.

Any :class:`concurrent.futures.Executor` runs a study's chunks: a process pool,
a ``dask.distributed`` client's ``get_executor()``. :class:`RayExecutor` adapts
Ray (the optional extra ``pip install 'tsfmpc[ray]'``) to that interface.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor, Future
from typing import Any, TypeVar

__all__ = ["RayExecutor"]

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
