"""A worker process's watch on its parent (private; plain names).

A worker forked or spawned for a batch or a study outlives a parent killed by
SIGKILL (init adopts it and it keeps its memory). It runs a daemon thread
that checks its parent's pid every :data:`PARENT_POLL` seconds and ends the
worker (``os._exit``) once the parent has changed, however it died.
"""

from __future__ import annotations

import os
import threading
import time

__all__ = ["PARENT_POLL", "watch_parent"]

#: How often [s] a worker checks that its parent lives.
PARENT_POLL = 0.2


def watch_parent(parent: int) -> None:
    """Start the thread that ends this process once `parent` is not its parent."""
    threading.Thread(
        target=_watch, args=(parent,), name="tsfmpc-parent-watch", daemon=True
    ).start()


def _watch(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_POLL)
    os._exit(1)  # orphaned: nobody will read what this worker computes
