"""One BLAS thread in a worker process (private; plain names).

numpy's and scipy's wheels bundle OpenBLAS, which starts a thread per core
for a matrix product. In a process that shares the cores with other workers
(a study's pool, ``simulate(workers=N)``), those threads contend with the
other workers' and slow them: two processes running MPPI, whose horizon
sums are matrix products, each ran 2.4x slower than one alone with the
default threads, and about as fast as it with one
(``benchmarks/bench_nav2.py``).

The thread count is read from ``OPENBLAS_NUM_THREADS`` only when the
library loads, which a forked worker has long done; so the worker sets it
through OpenBLAS's own ``set_num_threads``, found in the bundled libraries
beside numpy and scipy. A numpy built on another BLAS (MKL, a system
OpenBLAS) is left as it is: set its thread variable before Python starts.
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

__all__ = [
    "blas_threads",
    "bundled_openblas",
    "one_blas_thread",
    "set_blas_threads",
    "single_threaded_blas",
]

#: OpenBLAS's setter, by the names the wheels' builds export it under.
SETTERS = (
    "scipy_openblas_set_num_threads64_",
    "scipy_openblas_set_num_threads",
    "openblas_set_num_threads64_",
    "openblas_set_num_threads",
)

#: Its getter, likewise.
GETTERS = tuple(name.replace("_set_", "_get_") for name in SETTERS)


def bundled_openblas() -> list[Path]:
    """Return the OpenBLAS libraries bundled with the installed numpy and scipy."""
    found: list[Path] = []
    for package in ("numpy", "scipy"):
        spec = importlib.util.find_spec(package)
        if spec is None or spec.origin is None:
            continue
        libs = Path(spec.origin).parent.parent / f"{package}.libs"
        found += sorted(libs.glob("lib*openblas*.so*"))
    return found


def blas_threads() -> list[int]:
    """Return the thread count of every bundled OpenBLAS."""
    return [int(get()) for get, _ in _controls()]


def set_blas_threads(counts: int | list[int]) -> None:
    """Set every bundled OpenBLAS to `counts` threads (one count, or one each)."""
    controls = _controls()
    each = [counts] * len(controls) if isinstance(counts, int) else counts
    for (_, put), count in zip(controls, each, strict=True):
        put(count)


def single_threaded_blas() -> int:
    """Set every bundled OpenBLAS to one thread; return how many were set."""
    controls = _controls()
    for _, put in controls:
        put(1)
    return len(controls)


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Hold every bundled OpenBLAS at one thread while inside; restore after.

    Threads of one process may hold it at once (two ``simulate(workers=2)``
    calls from two threads): the first to enter saves the counts, the last
    to leave restores them.
    """
    global _holders, _saved
    with _hold:
        if _holders == 0:
            _saved = blas_threads()
            single_threaded_blas()
        _holders += 1
    try:
        yield
    finally:
        with _hold:
            _holders -= 1
            if _holders == 0:
                set_blas_threads(_saved)


# one_blas_thread's holders in this process, and the counts the first found
_hold = threading.Lock()
_holders = 0
_saved: list[int] = []


def _reset_after_fork() -> None:
    """Start a forked child with no holder (a parent's thread may hold it)."""
    global _hold, _holders
    _hold, _holders = threading.Lock(), 0


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_reset_after_fork)


def _controls() -> list[tuple[Any, Any]]:
    """Return ``(get, set)`` of each bundled OpenBLAS that exports both."""
    controls = []
    for path in bundled_openblas():
        try:
            library = ctypes.CDLL(str(path))  # loaded already: the same handle
        except OSError:
            continue
        for get_name, set_name in zip(GETTERS, SETTERS, strict=True):
            get = getattr(library, get_name, None)
            put = getattr(library, set_name, None)
            if get is not None and put is not None:
                controls.append((get, put))
                break
    return controls
