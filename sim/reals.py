"""Real numbers as the gait, physics and balance value types accept them, below every room of
``sim`` (it imports nothing of the project).

A value is a real number when it is a Python or numpy integer or float (``numbers.Real``), not a
bool. ``as_finite`` gives it as a float, or None when it is not one or not finite: a huge integer
such as 10**400 overflows a float and is not finite either (``float()`` raised OverflowError
from deep inside before). ``show`` puts a value in a message short; the planner's messages use
it too (``planner.limits``).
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
    """``value`` short, for a message (a 1e300 or a long string must not make a 400-character
    one): a float in 6 significant digits, an integer in full up to 40 digits (beyond, as
    ``~1e+400``), anything else as its repr cut at 40 characters. The planner's messages use it
    too (``planner.limits``)."""
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        text = str(int(value))
        digits = len(text.lstrip("-"))
        return text if digits <= 40 else f"{'-' if value < 0 else ''}~1e+{digits - 1}"
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return f"{float(value):.6g}"
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:37]}..."
