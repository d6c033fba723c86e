"""Time segments of a walking pattern: LIP primitives and double-support COM shifts (field frame).

A segment is fixed when it starts (at a primitive boundary) and can be evaluated in closed form at
any time inside it: LIP primitives by eqs (3)-(4) (LIP_MATH §1), shifts by the rest-to-rest quintic
of §2.2. Each segment also carries the two feet: the support foot stays, the swing foot lifts,
travels (straight, or along an arc about the turn centre) and lands exactly on its foothold.

Torso yaw [ADD: issue 12 item 6, asking less of the support foot]
------------------------------------------------------------------
Definitions (rad, s): a swing of duration T turns its foot by Δψ = wrap(ψ_land − ψ_lift) along
the min-jerk progress s(u) = 10u³ − 15u⁴ + 6u⁵, u = τ/T ∈ [0, 1] (:func:`swing_pose`). The
posture (sim/robot/posture.py) puts the torso at the feet's mean yaw ψ̄, so during a swing
ψ̄(u) = ψ̄_0 + ½Δψ·s(u): the torso yaw accelerates and stops again in every step, with a peak
yaw acceleration ½Δψ·5.77/T² (40° steps at T 0.18 s: 62 rad/s²), and the support sole has to
supply that torque by friction. The pattern asks for a torso turning at a *constant* rate over
the swing instead, ψ_torso(u) = ψ̄_0 + ½Δψ·u, i.e. the offset from the feet's mean

    δ(τ) = ½Δψ·(u − s(u))                                                        (T1)

(:meth:`Segment.torso_yaw_offset`, carried by every ``GaitSample`` as ``torso_yaw_offset``).
δ = 0 at lift-off and landing (the torso is at the feet's mean at every boundary: nothing
changes in double support, in straight walking or at the end of a walk), |δ| ≤ 0.1467·½|Δψ|
(at u = 0.240; 2.9° for 40° steps); in a turn's cruise successive swings turn the mean by the
same ½Δψ, so the torso turns at one rate ½Δψ/T across steps and its yaw acceleration vanishes
between the start and the end of the turn (tests/test_gait_reentry.py checks the constant rate
to 1e-9 rad per tick², the bound and the zero offset of straight walks).

Checked in physics, stabiliser on, with ``playground bench balance``'s twist probe
(tests/test_balance_physics.py): 360° with 40° steps at T_st 0.18 s, the support sole's peak
twist 0.90 → 0.63 μNr and its 95th percentile 0.40 → 0.19, ending 0.3° off instead of 3.7°; the
``fast`` preset's 540° from 8 starts (the nominal one and 7 jittered by ≤ 1 mm / 1 mrad,
``playground bench optimise``) within 10° from 7 of 8 instead of 3, the worst 22.6° short
instead of 89.5°. ``WorldConfig.steady_torso_yaw`` False puts the torso back at the feet's mean
(δ ignored).
"""

from __future__ import annotations

import math
from enum import StrEnum

from sim.gait.errors import GaitError
from sim.gait.frames import Frame, Pose, wrap_angle
from sim.gait.lip import minjerk
from sim.gait.types import Phase, enum_member
from sim.sides import Side, Support


class SegmentKind(StrEnum):
    """A segment's motion: LIP primitive (constant real ZMP) or double-support quintic shift."""

    LIP = "lip"
    SHIFT = "shift"


class Nature(StrEnum):
    """What a segment, a foothold or a pattern walks: a translation, a turn (LIP_MATH §4) or
    the continuous stepping of arcs, chains and direct connections (a pattern only)."""

    TRANSLATE = "translate"
    ROTATE = "rotate"
    STEP = "step"


class Segment:
    """One primitive or shift, evaluated at local time τ ∈ [0, T] [s]; all values field frame.

    ``kind`` is 'lip' (constant real ZMP ``zmp``, initial COM ``c0``/``v0``) or 'shift' (quintic
    from ``c0`` to ``c1`` at rest at both ends), a :class:`SegmentKind` (its plain string value
    is accepted). ``support`` is a :class:`Support`, ``swing`` the moving foot's :class:`Side`
    or None (their plain strings are accepted too).
    """

    __slots__ = (
        "phase", "kind", "t0", "T", "support", "zmp_desired", "c0", "v0", "zmp", "c1",
        "left0", "left1", "right0", "right1", "swing", "height", "arc_center", "request_id",
        "_tc", "_ex", "_ey", "_sw0", "_dyaw", "_lift", "nature", "_cut",
    )  # fmt: skip

    def __init__(
        self,
        phase: Phase | str,
        kind: SegmentKind | str,
        t0: float,
        T: float,
        *,
        support: Support | str,
        zmp_desired: tuple[float, float],
        c0: tuple[float, float],
        v0: tuple[float, float],
        zmp: tuple[float, float],
        c1: tuple[float, float],
        left0: Pose,
        left1: Pose,
        right0: Pose,
        right1: Pose,
        swing: Side | str | None,
        height: float,
        tc: float,
        arc_center: tuple[float, float] | None = None,
        request_id: int | None = None,
        nature: Nature = Nature.TRANSLATE,
    ) -> None:
        if not (T > 0.0 and math.isfinite(T)):
            raise GaitError(f"segment {phase}: duration must be finite and > 0, got {T!r}")
        phase = enum_member(Phase, phase, "segment phase")
        kind = enum_member(SegmentKind, kind, f"segment {phase}: kind")
        nature = enum_member(Nature, nature, f"segment {phase}: nature")
        support = enum_member(Support, support, f"segment {phase}: support")
        swing = None if swing is None else enum_member(Side, swing, f"segment {phase}: swing")
        self.phase, self.kind, self.t0, self.T = phase, kind, t0, T
        self.support, self.zmp_desired = support, zmp_desired
        self.c0, self.v0, self.zmp, self.c1 = c0, v0, zmp, c1
        self.left0, self.left1, self.right0, self.right1 = left0, left1, right0, right1
        self.swing, self.height, self.arc_center = swing, height, arc_center
        self.request_id, self.nature = request_id, nature
        self._tc = tc
        self._cut: float | None = None
        self._ex = c0[0] - zmp[0]
        self._ey = c0[1] - zmp[1]
        if swing is not None:
            a, b = (left0, left1) if swing == Side.LEFT else (right0, right1)
            self._sw0, self._dyaw = a, wrap_angle(b[2] - a[2])
            self._lift = a != b
        else:
            self._sw0, self._dyaw, self._lift = left0, 0.0, False

    @property
    def t_end(self) -> float:
        return self.t0 + (self.T if self._cut is None else self._cut)

    def cut(self, tau: float) -> None:
        """End this (double-support) segment early, at local time τ ∈ (0, T] [s]."""
        if not 0.0 < tau <= self.T:
            raise GaitError(f"segment {self.phase}: cut at {tau!r} outside (0, {self.T}]")
        self._cut = tau

    def com(self, tau: float) -> tuple[float, float, float, float, float, float]:
        """(x, y, vx, vy, zmp_x, zmp_y) at τ [s]: eqs (3)-(4), or the quintic with p = x − T_C²ẍ."""
        if self.kind is SegmentKind.LIP:  # a SegmentKind: checked when the segment is built
            tc = self._tc
            ch = math.cosh(tau / tc)
            sh = math.sinh(tau / tc)
            (vx, vy), (px, py) = self.v0, self.zmp
            ex, ey = self._ex, self._ey
            return (
                ex * ch + tc * vx * sh + px,
                ey * ch + tc * vy * sh + py,
                ex * sh / tc + vx * ch,
                ey * sh / tc + vy * ch,
                px,
                py,
            )
        T = self.T
        u = min(max(tau / T, 0.0), 1.0)
        s, ds, dds = minjerk(u)
        # h(u) = u − 6u³ + 8u⁴ − 3u⁵ carries an initial velocity to rest (h'(0) = 1, zero
        # position/velocity/acceleration at u = 1); it is zero for shifts that start at rest
        u2 = u * u
        h = u * (1.0 - 6.0 * u2 + 8.0 * u2 * u - 3.0 * u2 * u2)
        dh = 1.0 - 18.0 * u2 + 32.0 * u2 * u - 15.0 * u2 * u2
        ddh = -36.0 * u + 96.0 * u2 - 60.0 * u2 * u
        (x0, y0), (x1, y1), (vx, vy) = self.c0, self.c1, self.v0
        dx, dy = x1 - x0, y1 - y0
        k2 = self._tc * self._tc / (T * T)
        px = x0 + dx * s + vx * T * h
        py = y0 + dy * s + vy * T * h
        return (
            px,
            py,
            dx * ds / T + vx * dh,
            dy * ds / T + vy * dh,
            px - k2 * (dx * dds + vx * T * ddh),
            py - k2 * (dy * dds + vy * T * ddh),
        )

    def end_state(self) -> tuple[float, float, float, float]:
        """COM (x, y, vx, vy) at the end of the segment (closed form at τ = T)."""
        x, y, vx, vy, _, _ = self.com(self.T if self._cut is None else self._cut)
        return x, y, vx, vy

    def feet(self, tau: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Left and right foot (x, y, z, yaw) at τ [s]; the swing foot lands exactly at τ = T."""
        lf = (self.left0[0], self.left0[1], 0.0, self.left0[2])
        rf = (self.right0[0], self.right0[1], 0.0, self.right0[2])
        if self.swing is None or not self._lift:
            return lf, rf
        u = min(max(tau / self.T, 0.0), 1.0)
        b = self.left1 if self.swing == Side.LEFT else self.right1
        px, py, yaw = swing_pose(self._sw0, b, minjerk(u)[0], self.arc_center)
        z = self.height * math.sin(math.pi * u) ** 2
        f = (px, py, z, yaw)
        return (f, rf) if self.swing == Side.LEFT else (lf, f)

    def torso_yaw_offset(self, tau: float) -> float:
        """δ(τ) [rad] of eq (T1) (module docstring, "Torso yaw"): the torso's yaw over the feet's
        mean that makes it turn at a constant rate during this swing; 0 without a swing."""
        if self.swing is None or not self._lift:
            return 0.0
        u = min(max(tau / self.T, 0.0), 1.0)
        return 0.5 * self._dyaw * (u - minjerk(u)[0])


def swing_pose(a: Pose, b: Pose, s: float, arc_center: tuple[float, float] | None = None) -> Pose:
    """Ground pose (x, y, yaw) of a swing foot going from ``a`` to ``b`` at progress s ∈ [0, 1].

    The yaw turns by wrap(yaw_b − yaw_a)·s. With an ``arc_center`` C the ankle moves in polar
    coordinates about C (angle and radius linear in s), which is the arc of LIP_MATH §4.1 when
    |a − C| = |b − C| and also opens or closes a turn's stance; otherwise it moves straight.
    """
    dyaw = wrap_angle(b[2] - a[2])
    if arc_center is not None:
        cx, cy = arc_center
        ra, rb = math.hypot(a[0] - cx, a[1] - cy), math.hypot(b[0] - cx, b[1] - cy)
        pa = math.atan2(a[1] - cy, a[0] - cx)
        dp = wrap_angle(math.atan2(b[1] - cy, b[0] - cx) - pa)
        r, ang = ra + (rb - ra) * s, pa + dp * s
        px, py = cx + r * math.cos(ang), cy + r * math.sin(ang)
    else:
        px, py = a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s
    return (px, py, a[2] + dyaw * s)


def lip_segment(
    frame: Frame,
    phase: Phase,
    t0: float,
    T: float,
    *,
    support: Side,
    zmp_desired: tuple[float, float],
    c0: tuple[float, float],
    v0: tuple[float, float],
    zmp: tuple[float, float],
    feet0: tuple[Pose, Pose],
    feet1: tuple[Pose, Pose],
    tc: float,
    swing: Side | None = None,
    height: float = 0.0,
    arc_center: tuple[float, float] | None = None,
    nature: Nature = Nature.TRANSLATE,
) -> Segment:
    """Build a LIP primitive from local-frame quantities (LIP_MATH §1: the dynamics are invariant
    under rigid motions and reflections, so the closed form holds in the field frame).
    ``support``/``swing`` are local sides (:class:`Side`; ``swing`` None: both feet stay);
    ``feet0``/``feet1`` the (left, right) local feet at the start and end, ``height`` [m] the
    swing apex, ``tc`` T_C [s]."""
    return _make(
        frame, phase=phase, kind=SegmentKind.LIP, t0=t0, T=T, support_local=support,
        zmp_desired=zmp_desired, c0=c0, v0=v0, zmp=zmp, c1=c0, feet0=feet0, feet1=feet1,
        swing_local=swing, height=height, tc=tc, arc_center=arc_center, nature=nature,
    )  # fmt: skip


def shift_segment(
    frame: Frame,
    phase: Phase,
    t0: float,
    T: float,
    *,
    c0: tuple[float, float],
    c1: tuple[float, float],
    feet: tuple[Pose, Pose],
    tc: float,
    nature: Nature = Nature.TRANSLATE,
    v0: tuple[float, float] = (0.0, 0.0),
) -> Segment:
    """Double-support quintic shift of the COM from c0 (velocity v0) to rest at c1.

    With v0 = 0 this is the rest-to-rest minimum-jerk shift of LIP_MATH §2.2 / §3.4 item 3; a
    non-zero v0 (a last primitive whose stopping ZMP had to be clamped into the sole) is carried
    to rest by the extra term, keeping C¹ continuity.
    """
    mid = (0.5 * (feet[0][0] + feet[1][0]), 0.5 * (feet[0][1] + feet[1][1]))
    return _make(
        frame, phase=phase, kind=SegmentKind.SHIFT, t0=t0, T=T, support_local=Support.DOUBLE,
        zmp_desired=mid, c0=c0, v0=v0, zmp=c0, c1=c1, feet0=feet, feet1=feet, swing_local=None,
        height=0.0, tc=tc, arc_center=None, nature=nature,
    )  # fmt: skip


def _make(
    frame: Frame, *, phase, kind, t0, T, support_local, zmp_desired, c0, v0, zmp, c1, feet0,
    feet1, swing_local, height, tc, arc_center, nature,
) -> Segment:  # fmt: skip
    f = frame
    l0, r0 = feet0
    l1, r1 = feet1
    # feet tuples are given as (left_local, right_local); a mirrored frame swaps the sides
    L0, R0 = f.pose(l0), f.pose(r0)
    L1, R1 = f.pose(l1), f.pose(r1)
    support = enum_member(Support, support_local, f"segment {phase}: support")
    if support.side is not None:
        support = Support(f.side(support.side))
    swing = None
    if swing_local is not None:
        swing = f.side(enum_member(Side, swing_local, f"segment {phase}: swing"))
    if f.m < 0:
        L0, R0, L1, R1 = R0, L0, R1, L1
    return Segment(
        phase, kind, t0, T, support=support, zmp_desired=f.point(zmp_desired), c0=f.point(c0),
        v0=f.vec(v0), zmp=f.point(zmp), c1=f.point(c1), left0=L0, left1=L1, right0=R0,
        right1=R1, swing=swing, height=height, tc=tc,
        arc_center=None if arc_center is None else f.point(arc_center), nature=nature,
    )  # fmt: skip
