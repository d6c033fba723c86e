"""Real numbers as the gait, physics and balance value types accept them, below every room of
``sim`` (it imports nothing of the project).

A value is a real number when it is a Python or numpy integer or float (``numbers.Real``), not a
bool. ``as_finite`` gives it as a float, or None when it is not one or not finite: a huge integer
such as 10**400 overflows a float and is not finite either (``float()`` raised OverflowError
from deep inside before). The planner's own check is ``planner.limits`` (the same rule).
"""

from __future__ import annotations

import math
import numbers


def as_finite(value: object) -> float | None:
    """``value`` as a finite float, or None (not a real number, a bool, NaN, ±inf, or too large
    for a float)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None
    try:
        v = float(value)
    except OverflowError:
        return None
    return v if math.isfinite(v) else None


def show(value: object) -> str:
    """``value`` short, for a message: a number in 6 significant digits (an integer too large for
    a float as ``~1e+400``), anything else as its repr cut at 40 characters."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        try:
            return f"{float(value):.6g}"
        except OverflowError:
            digits = len(str(abs(int(value))))
            return f"{'-' if value < 0 else ''}~1e+{digits - 1}"
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:37]}..."
