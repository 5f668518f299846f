"""What a call can finish: workloads refused before any work, time-domain ends.

Small validators called by the front doors (the stability bound, the Wilson
interval, the references' end checks) before anything runs: a
hundred-million-pass search, a count beyond float range, or a grid that a
divisor search would walk for hours is refused or shortened at once (the step
count of a run is refused by ``simulation.settings.run_length``). And the
end of a reference's time domain is compared with a round-off allowance, so
that ``190 * 0.02 = 3.8000000000000003`` is the end of a 3.8 s path, not
beyond it.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

__all__ = [
    "END_ROUNDOFF",
    "check_count",
    "past_end",
    "record_stride",
]

#: Relative round-off allowed at the end of a time domain: a time within
#: ``END_ROUNDOFF * max(1, |t_max|)`` s past ``t_max`` is ``t_max``. A grid
#: built as ``k * dt`` or by summing ``n`` steps is off by at most about
#: ``n`` ulps (``n * 2.2e-16`` relative); 1e-12 covers ``n`` up to 4500 and
#: is a picosecond on a path of seconds.
END_ROUNDOFF = 1e-12


def past_end(t_latest: float, t_max: float) -> bool:
    """Return True if `t_latest` is beyond `t_max` by more than round-off.

    See :data:`END_ROUNDOFF`. A caller evaluates a time that is not past
    the end at ``min(t, t_max)``.
    """
    return t_latest > t_max + END_ROUNDOFF * max(1.0, abs(t_max))


def check_count(value: Any, name: str, low: int, high: int, why: str) -> int:
    """Return `value` as an int in ``[low, high]``, or raise naming `name`.

    `why` says what bounds it from above (what one more costs).
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"`{name}` must be an int in [{low}, {high}], got {value!r}")
    number = int(value)
    if not low <= number <= high:
        shown = (
            number if abs(number) < 10**12 else f"about 1e{len(str(abs(number))) - 1}"
        )
        raise ValueError(
            f"`{name}` must be an int in [{low}, {high}] ({why}), got {shown}"
        )
    return number


def record_stride(n_steps: int, rows: int) -> int:
    """Return the largest divisor of `n_steps` that keeps at least `rows` rows.

    That is the largest ``d`` dividing `n_steps` with ``d <= n_steps //
    rows`` (1 at least), found among the divisor pairs ``(d, n_steps / d)``
    with ``d <= sqrt(n_steps)``: ``1e5`` trials for ``1e10`` steps, never a
    walk down from ``n_steps / rows``.
    """
    wanted = max(1, n_steps // rows)
    best = 1
    for d in range(1, math.isqrt(n_steps) + 1):
        if n_steps % d == 0:
            for candidate in (d, n_steps // d):
                if best < candidate <= wanted:
                    best = candidate
    return best
