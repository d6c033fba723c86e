"""Closed-form 3D linear inverted pendulum (LIP_MATH §1) and its optimal real ZMP (§3.1).

All functions work on one horizontal axis; the dynamics are decoupled, so x and y use the same
formulas. Lengths in m, times in s, velocities in m/s.
"""

from __future__ import annotations

import math


def lip_state(x0: float, v0: float, p: float, tau: float, tc: float) -> tuple[float, float]:
    """COM position [m] and velocity [m/s] after ``tau`` [s] under a constant ZMP ``p`` [m].

    Paper eqs (3)-(4) (LIP_MATH §1): x = (x0−p)cosh(τ/T_C) + T_C v0 sinh(τ/T_C) + p.
    """
    ch = math.cosh(tau / tc)
    sh = math.sinh(tau / tc)
    dx = x0 - p
    return dx * ch + tc * v0 * sh + p, dx * sh / tc + v0 * ch


def optimal_zmp(
    x0: float, v0: float, xd: float, vd: float, *, T: float, tc: float, alpha: float, beta: float
) -> float:
    """Real ZMP [m] minimising α(x_d − x_f)² + β(v_d − v_f)² over a primitive of duration T [s].

    Paper eq (17), corrected (LIP_MATH §3.1): the second bracket holds (S/T_C)·x0, a position.
    ``alpha`` [1/m²] and ``beta`` [s²/m²] are the paper's weights.
    """
    C = math.cosh(T / tc)
    S = math.sinh(T / tc)
    D = alpha * (C - 1.0) ** 2 + beta * (S / tc) ** 2
    f1 = -alpha * (C - 1.0) / D
    f2 = -beta * S / (tc * D)
    return f1 * (xd - C * x0 - tc * S * v0) + f2 * (vd - (S / tc) * x0 - C * v0)


def steady_speed(step: float, T: float, tc: float) -> float:
    """COM speed [m/s] at each mid-point of a 2-periodic walk of step ``step`` [m] (LIP_MATH §3.2).

    v_ss(l) = l(1 + C)/(2 T_C S).
    """
    C = math.cosh(T / tc)
    S = math.sinh(T / tc)
    return step * (1.0 + C) / (2.0 * tc * S)


def end_speed(d_next: float, d_prev: float, T: float, tc: float) -> float:
    """End velocity [m/s] of the mid-point-to-mid-point primitive (LIP_MATH §3.2).

    v_f(n) = (C d_n + d_{n−1})/(2 T_C S) with d_n = P(n+1) − P(n) and d_{n−1} = P(n) − P(n−1).
    """
    C = math.cosh(T / tc)
    S = math.sinh(T / tc)
    return (C * d_next + d_prev) / (2.0 * tc * S)


def minjerk(u: float) -> tuple[float, float, float]:
    """Rest-to-rest quintic 10u³ − 15u⁴ + 6u⁵ and its first two u-derivatives (LIP_MATH §2.2)."""
    u2 = u * u
    return (
        u2 * u * (10.0 - 15.0 * u + 6.0 * u2),
        30.0 * u2 * (1.0 - 2.0 * u + u2),
        60.0 * u * (1.0 - 3.0 * u + 2.0 * u2),
    )
