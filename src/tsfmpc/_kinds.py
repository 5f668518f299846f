"""Objects of the right kind: checked where a public call receives them.

A reference given where a controller belongs, or a trajectory where a sample
belongs, used to surface deep inside a run as ``TypeError: __call__() takes 2
positional arguments`` or ``AttributeError: ... has no attribute 'q'``. These
checks name the argument instead, once at the front door, at the cost of an
``isinstance`` (a signature is read once per run, never per step).
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np

from .protocols import ReferenceSample

__all__ = ["check_arity", "check_sample"]


def check_arity(obj: Any, name: str, args: tuple[Any, ...], usage: str) -> None:
    """Raise ``TypeError`` naming `name` if `obj` cannot be called with `args`.

    An object whose signature cannot be read (some builtins and extensions)
    passes: it is then judged by its first call.
    """
    try:
        signature = inspect.signature(obj)
    except (TypeError, ValueError):
        return
    try:
        signature.bind(*args)
    except TypeError:
        raise TypeError(
            f"`{name}` must be callable as {usage}, got {_kind(obj)} whose "
            f"signature is {signature}"
        ) from None


def check_sample(ref: Any, q_shape: tuple[int, ...]) -> None:
    """Raise unless `ref` is a ReferenceSample whose batch fits poses `q_shape`.

    The sample's ``q`` (3,) serves every robot, ``(N, 3)`` one each; ``v`` and
    ``omega`` likewise. A batch of another size is refused with both shapes.
    """
    if not isinstance(ref, ReferenceSample):
        raise TypeError(
            "`ref` must be a ReferenceSample (the reference evaluated at a time, "
            f"`reference(t)`), got {_kind(ref)}"
        )
    try:
        np.broadcast_shapes(
            q_shape[:-1], ref.q.shape[:-1], np.shape(ref.v), np.shape(ref.omega)
        )
    except ValueError:
        raise ValueError(
            f"`ref` must be one reference for all robots or one per robot: `q` has "
            f"shape {q_shape}, `ref.q` {ref.q.shape}, `ref.v` {np.shape(ref.v)}"
        ) from None


def _kind(obj: Any) -> str:
    text = repr(obj)
    text = text if len(text) <= 60 else text[:57] + "..."
    return f"a {type(obj).__name__} ({text})"
