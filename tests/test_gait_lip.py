"""Closed-form LIP identities, eq (17) optimality, nb_steps (LIP_MATH §1, §3.1, §3.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.gait import GaitError, GaitParams, Translate, WalkEngine, nb_steps
from sim.gait.lip import lip_state, optimal_zmp, steady_speed
from sim.gait.translation import prestep_time

P = GaitParams()
TC = P.tc


def rk4(x0: float, v0: float, p: float, T: float, n: int = 2000) -> tuple[float, float]:
    h = T / n
    x, v = x0, v0

    def f(x, v):
        return v, (x - p) / TC**2

    for _ in range(n):
        k1 = f(x, v)
        k2 = f(x + h / 2 * k1[0], v + h / 2 * k1[1])
        k3 = f(x + h / 2 * k2[0], v + h / 2 * k2[1])
        k4 = f(x + h * k3[0], v + h * k3[1])
        x += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        v += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return x, v


@pytest.mark.parametrize("x0,v0,p,T", [(0.0, 0.3, 0.05, 0.24), (0.1, -0.2, -0.03, 0.18)])
def test_closed_form_matches_rk4(x0, v0, p, T):
    assert np.allclose(lip_state(x0, v0, p, T, TC), rk4(x0, v0, p, T), atol=1e-10)


def test_optimal_zmp_is_the_minimum_of_q():
    x0, v0, xd, vd, T = 0.01, 0.25, 0.07, 0.33, 0.24

    def q(p):
        xf, vf = lip_state(x0, v0, p, T, TC)
        return P.alpha * (xd - xf) ** 2 + P.beta * (vd - vf) ** 2

    p = optimal_zmp(x0, v0, xd, vd, T=T, tc=TC, alpha=P.alpha, beta=P.beta)
    assert q(p) < q(p + 1e-4) and q(p) < q(p - 1e-4)
    # the gains of LIP_MATH §3.1
    C, S = math.cosh(T / TC), math.sinh(T / TC)
    D = P.alpha * (C - 1) ** 2 + P.beta * (S / TC) ** 2
    assert -P.alpha * (C - 1) / D == pytest.approx(-0.47335, abs=1e-5)
    assert -P.beta * S / (TC * D) == pytest.approx(-0.04545, abs=1e-5)


def test_steady_walk_has_zero_zmp_offset():
    """2-periodic forward walk: starting at a mid-point with v_ss, eq (17) returns P* = P."""
    l, T = 0.07, 0.24
    v = steady_speed(l, T, TC)
    assert v == pytest.approx(0.3361, abs=1e-4)
    p = optimal_zmp(-l / 2, v, l / 2, v, T=T, tc=TC, alpha=P.alpha, beta=P.beta)
    assert abs(p) < 1e-12


def test_prestep_time_of_the_note():
    """T(0) = T_st/2 for l_y = 0 (LIP_MATH §2.4), y_G^i(0) = 9.83 mm."""
    a = P.half_spacing
    T0, ys = prestep_time(a, -a, a, 0.24, TC)
    assert T0 == pytest.approx(0.12, abs=1e-12)
    assert ys == -a
    C0 = math.cosh(T0 / TC)
    assert (C0 - 1) / C0 * a == pytest.approx(0.00983, abs=1e-5)


@pytest.mark.parametrize(
    "d,expect",
    [((0.4, 0.0), 6), ((0.07, 0.0), 1), ((0.0705, 0.0), 1), ((0.0715, 0.0), 2), ((0.3, 0.1), 6),
     ((0.0, 0.14), 4), ((0.0, 0.141), 4), ((0.0, 0.1411), 6), ((-0.2, -0.05), 4), ((0.0, 0.0), 1),
     ((0.21, 0.001), 3), ((0.21, 0.0011), 4)],
)  # fmt: skip
def test_nb_steps_paper_procedure(d, expect):
    assert nb_steps(d[0], d[1], 0.07, 0.07) == expect


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_nb_steps_rejects_non_finite(bad):
    with pytest.raises(GaitError, match="finite"):
        nb_steps(bad, 0.0, 0.07, 0.07)
    with pytest.raises(GaitError, match="step limits"):
        nb_steps(0.1, 0.0, 0.0, 0.07)


def test_samples_follow_the_ode():
    """Independent of the engine's closed form: RK4 through the sampled ZMP reproduces the COM."""
    e = WalkEngine()
    e.request(Translate(0.3, 0.1))
    segs, samples = [], []
    while not e.is_standing:
        samples.append(e.step())
        if e.segment is not None and (not segs or segs[-1] is not e.segment):
            segs.append(e.segment)
    lips = [s for s in segs if s.kind == "lip"]
    assert len(lips) >= 8
    for a, b in zip(lips, lips[1:], strict=False):
        if abs(a.t_end - b.t0) > 1e-12:
            continue
        for ax in (0, 1):
            xe, ve = rk4(a.c0[ax], a.v0[ax], a.zmp[ax], a.T, 400)
            assert abs(xe - b.c0[ax]) < 1e-9 and abs(ve - b.v0[ax]) < 1e-9
