"""Imports of the optional extras, with a message that says how to install them."""

from __future__ import annotations

import importlib
from types import ModuleType


def import_optional(module: str, extra: str, purpose: str) -> ModuleType:
    """Return `module`, or raise ImportError naming the extra that provides it."""
    try:
        return importlib.import_module(module)
    except ImportError:  # every extra is installed in CI; a test removes one
        raise ImportError(
            f"{purpose} needs the optional package {module.split('.')[0]}: "
            f"pip install 'tsfmpc[{extra}]'"
        ) from None
