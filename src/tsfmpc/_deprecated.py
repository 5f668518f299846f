"""Old module paths kept for one release, each re-exporting its new home."""

from __future__ import annotations

import importlib
import warnings
from typing import Any

__all__ = ["moved"]


def moved(
    old: str, new: str, namespace: dict[str, Any], also: tuple[str, ...] = ()
) -> None:
    """Warn that module `old` moved to `new` and re-export its public names.

    The names of ``new.__all__`` and the module constants listed in `also`.
    """
    warnings.warn(
        f"{old} is deprecated and will be removed: import from {new}",
        DeprecationWarning,
        stacklevel=3,
    )
    module = importlib.import_module(new)
    names = [*getattr(module, "__all__", ()), *also]
    namespace.update({name: getattr(module, name) for name in names})
    namespace["__all__"] = names
