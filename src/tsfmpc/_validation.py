"""Validators used once at the public boundary.

They turn array-likes into float arrays and raise ``TypeError``/``ValueError``
whose message names the argument, the expectation and what was received.
Private helpers elsewhere assume their inputs already passed through here.
"""

from __future__ import annotations

import functools
import math
import numbers
from collections.abc import Callable
from typing import Any, ParamSpec, TypeVar

import numpy as np
import numpy.typing as npt

from ._typing import FloatArray

__all__ = [
    "FLOAT64",
    "as_components",
    "as_finite_array",
    "check_finite_float",
    "check_not_negative",
    "check_positive",
    "check_positive_int",
    "finite_output",
]


#: numpy's float64 dtype: the one object an array of its floats carries (an
#: identity test is a third of the cost of ``dtype == np.float64``).
FLOAT64 = np.dtype(np.float64)


def as_finite_array(value: npt.ArrayLike, name: str) -> FloatArray:
    """Return `value` as a finite float64 array, or raise naming `name`."""
    if type(value) is float and math.isfinite(value):  # fast path, hot loops
        return np.array(value)
    if isinstance(value, (str, bytes, complex, bool, np.bool_)) or value is None:
        raise TypeError(f"`{name}` must be a number or array of numbers, got {value!r}")
    raw = value if isinstance(value, np.ndarray) else None
    if raw is None and isinstance(value, (list, tuple)):
        try:
            raw = np.asarray(value)
        except ValueError:  # ragged: reported below
            raw = None
    if raw is not None and raw.dtype.kind not in "iuf":
        raise TypeError(
            f"`{name}` must hold real numbers, got {raw.dtype.name} values "
            f"{_short(value)}"
        )
    try:
        arr = np.asarray(value, dtype=np.float64)
    except OverflowError:  # a Python int beyond float range
        raise ValueError(
            f"`{name}` must be finite (within float range), got {_short(value)}"
        ) from None
    except (ValueError, TypeError) as exc:
        raise (ValueError if isinstance(exc, ValueError) else TypeError)(
            f"`{name}` must be a (non-ragged) array of numbers, got {_short(value)}"
        ) from None
    _check_finite(arr, name)
    return arr


def as_components(
    value: npt.ArrayLike, name: str, size: int, labels: tuple[str, ...]
) -> FloatArray:
    """Return `value` as a finite array of shape ``(..., size)``.

    Column vectors ``(size, 1)`` are refused: the component axis is last.
    """
    if (  # fast path for one pose/input (hot loops): finiteness via math
        type(value) is np.ndarray
        and value.shape == (size,)
        and value.dtype is FLOAT64
        and all(map(math.isfinite, value.tolist()))
    ):
        return value
    arr = as_finite_array(value, name)
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise ValueError(
            f"`{name}` must have shape (..., {size}) with components "
            f"({', '.join(labels)}), got shape {arr.shape}"
        )
    return arr


def check_finite_float(value: Any, name: str) -> float:
    """Return `value` as a finite Python float, or raise naming `name`."""
    if type(value) is float and math.isfinite(value):  # fast path, hot loops
        return value
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, np.floating)):
        if (
            isinstance(value, np.ndarray)
            and value.ndim == 0
            and value.dtype.kind in "iuf"
        ):
            value = value.item()
        else:
            raise TypeError(f"`{name}` must be a real number, got {value!r}")
    result = _to_float(value, name)
    if not math.isfinite(result):
        raise ValueError(f"`{name}` must be finite, got {result}")
    return result


def check_not_negative(value: Any, name: str) -> float:
    """Return `value` as a float >= 0, or raise naming `name`."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"`{name}` must be a number, got {value!r}") from None
    if not (np.isfinite(out) and out >= 0.0):
        raise ValueError(f"`{name}` must be >= 0 and finite, got {value!r}")
    return out


def check_positive(value: Any, name: str) -> float:
    """Return `value` as a positive, finite float, or raise naming `name`."""
    if type(value) is float and 0.0 < value < math.inf:  # fast path, hot loops
        return value
    if isinstance(value, (numbers.Real, np.floating)) and not isinstance(value, bool):
        result = _to_float(value, name)
        if math.isfinite(result) and result > 0.0:
            return result
        raise ValueError(f"`{name}` must be positive and finite, got {result}")
    raise TypeError(f"`{name}` must be a positive real number, got {value!r}")


def check_positive_int(value: Any, name: str) -> int:
    """Return `value` as a positive int, or raise naming `name`."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Integral,)):
        raise TypeError(f"`{name}` must be a positive integer, got {value!r}")
    if value < 1:
        raise ValueError(f"`{name}` must be a positive integer, got {value}")
    return int(value)


P = ParamSpec("P")
R = TypeVar("R")


def finite_output(function: Callable[P, R]) -> Callable[P, R]:
    """Make a public function refuse to return non-finite numbers.

    The computation runs without numpy's floating-point warnings; if what it
    returns holds NaN or inf (the inputs overflowed floating point), a
    ``ValueError`` naming the function says so instead.
    """

    @functools.wraps(function)
    def checked(*args: P.args, **kwargs: P.kwargs) -> R:
        try:
            with np.errstate(all="ignore"):
                value = function(*args, **kwargs)
        except ValueError as exc:
            if "broadcast" not in str(exc):
                raise
            raise ValueError(
                f"`{function.__name__}`'s array arguments must broadcast against "
                f"each other: {exc}"
            ) from None
        parts = value if isinstance(value, tuple) else (value,)
        if not all(np.isfinite(np.asarray(p, dtype=float)).all() for p in parts):
            raise ValueError(
                f"`{function.__name__}` overflows floating point for these "
                "arguments (values beyond a physical scale): its result is not "
                "finite"
            )
        return value

    return checked


def _check_finite(arr: FloatArray, name: str) -> None:
    """Raise if `arr` holds NaN or inf, naming the first offending index."""
    if arr.size <= 8:
        bad = [i for i, a in enumerate(arr.flat) if not math.isfinite(a)]
        if not bad:
            return
        first = int(bad[0])
    else:
        finite = np.isfinite(arr)
        if finite.all():
            return
        first = int(np.argmin(finite.ravel()))
    index = np.unravel_index(first, arr.shape) if arr.ndim else ()
    raise ValueError(
        f"`{name}` must be finite, got {arr.flat[first]} "
        f"at index {tuple(map(int, index))}"
    )


def _to_float(value: Any, name: str) -> float:
    """Return ``float(value)``; a Python int beyond float range is named."""
    try:
        return float(value)
    except OverflowError:
        raise ValueError(
            f"`{name}` must be finite (within float range), got {_short(value)}"
        ) from None


def _short(value: object) -> str:
    try:
        text = repr(value)
    except ValueError:  # an int of more digits than Python prints
        return f"an {type(value).__name__} too large to print"
    return text if len(text) <= 60 else text[:57] + "..."
