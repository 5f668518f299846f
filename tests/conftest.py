"""Shared fixtures: headless plotting, figure cleanup, seeded randomness."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np
import pytest
from hypothesis import settings

# Deterministic property tests in CI (as numpy/scipy do): no flaky shrinking runs.
settings.register_profile(
    "ci", derandomize=True, database=None, deadline=None, max_examples=200
)
settings.load_profile("ci")


@pytest.fixture(scope="session")
def quick_reproduction(tmp_path_factory):
    """One ``tsfmpc reproduce --quick`` folder for the tests that read it.

    Shared by the session (the run is the suite's longest setup): tests copy
    it before they change anything in it.
    """
    from tsfmpc.cli import main

    out = tmp_path_factory.mktemp("quick") / "results"
    assert main(["reproduce", "--quick", "--quiet", "--out", str(out)]) == 0
    return out


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20221234)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import sys

    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close("all")


@pytest.fixture(autouse=True)
def _global_rng_untouched():
    """No library code may draw from or reseed numpy's global RNG (N3)."""
    state = np.random.get_state()[1].copy()
    yield
    np.testing.assert_array_equal(np.random.get_state()[1], state)


def _kill_while_running(code, marker_path, timeout=60.0):
    """Start `code` in a fresh interpreter; SIGKILL it once `marker_path` appears."""
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)])
    deadline = time.monotonic() + timeout
    while not marker_path.exists():
        assert proc.poll() is None, "the writer ended before it was killed"
        assert time.monotonic() < deadline, "the writer never started writing"
        time.sleep(0.001)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL


@pytest.fixture
def kill_while_running():
    """Return a runner that starts code in a process and SIGKILLs it mid-write."""
    return _kill_while_running
