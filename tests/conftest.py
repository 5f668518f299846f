"""Shared fixtures: headless plotting, figure cleanup, seeded randomness."""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np
import pytest
from hypothesis import settings

# Deterministic property tests in CI (as numpy/scipy do): no flaky shrinking runs.
settings.register_profile(
    "ci", derandomize=True, database=None, deadline=None, max_examples=200
)
settings.load_profile("ci")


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
