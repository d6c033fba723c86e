"""Balance state estimate from what the world measures: ZMP offset, capture point, slip, margin.

Definitions (field frame, metres, seconds, radians; LIP_MATH §1 for the pendulum):

- ω = √(g / z_c) [1/s] with z_c the LIP height the plan is made for (``GaitParams.com_height``:
  the model's effective pendulum height, see ``sim.robot.model.NAO_LIP_HEIGHT``).
- Divergent component of motion (DCM, the instantaneous capture point) ξ = c + ċ/ω, from the
  measured whole-body COM c and its velocity ċ (``Measurement.com``/``com_vel``); the plan's
  ξ_p = c_p + ċ_p/ω from the gait sample. The LIP gives ξ̇ = ω(ξ − p): the DCM runs away from
  the ZMP p, so it is the part of the motion the ZMP must catch (the COM converges by itself).
- Plan-to-robot rotation R = R(ψ_m − ψ_p): ψ_m the measured torso yaw, ψ_p the planned torso
  yaw mapped to the field. The robot walks open loop and drifts from the plan's absolute
  positions (a turn may end 100° short), so every comparison with the plan is made relative to
  the support: plan vectors are rotated by R and anchored on measured points.
- ZMP offset: d = (COP − s_m) − R (p_p − s_p) with s the support reference (the support ankle in
  single support, the ankle mid-point in double support; m measured, p planned) and p_p the
  plan's LIP ZMP; reported in the support frame (sagittal, lateral) [m].
- Required ZMP: p_req = ξ − R (ξ_p − p_p). Subtracting the plan's DCM-to-ZMP offset from the
  measured DCM gives the ZMP that would make the measured DCM follow the plan's DCM dynamics
  (ξ̇ − ξ̇_p = ω(ξ − p) − ω(ξ_p − p_p) = 0 ⇔ p = p_req). While p_req lies inside the support
  polygon the ankles can hold the plan; outside it, no admissible ZMP can, the DCM error grows
  as e^{ωt} and only a step (or a fall) ends it. Its signed distance inside the measured support
  polygon is the **stability margin** [m] (positive inside). The support polygon is the hull of
  the measured soles that are loaded or planned down (:func:`support_region`; each sole's
  corners from the foot's full pose, so a sole rolled onto its edge has its COP on the hull's
  edge: :mod:`sim.physics.sensing`). Checked
  numerically (tests/test_balance.py): in the kinematic world (the robot is the plan) p_req
  equals the LIP ZMP and d is 0 to 0.02 mm (the kinematic posture tolerance).
- Foot slip: at the first sample of each planned stance of a foot (plan z = 0, loaded) the
  estimator records the measured ankle (x, y, yaw); slip = current − recorded, position [m] and
  yaw [rad], until the foot lifts again. The largest per stance is kept for the summary.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from sim.gait.frames import wrap_angle
from sim.gait.types import GaitSample
from sim.gravity import G as _G
from sim.physics.geometry import corners_hull, signed_distance_inside
from sim.physics.world import Measurement
from sim.sides import SIDES, Side, Support

#: Finished stances whose slips the estimator keeps (about 4 min of walking at 2 steps/s).
SLIP_HISTORY = 500


def _rot_product(a: float, b: float) -> tuple[float, float, float, float]:
    """(r00, r01, r10, r11) of R(a)·R(b), the 2×2 product written out."""
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    return ca * cb - sa * sb, -(ca * sb) - sa * cb, sa * cb + ca * sb, ca * cb - sa * sb


@dataclass(frozen=True)
class BalanceState:
    """One estimate (field frame unless said; SI units).

    ``dcm``/``dcm_plan`` (2,) measured and planned capture point (the plan's anchored on the
    robot: the measured support reference plus the rotated planned offset); ``zmp_offset`` (2,)
    measured COP − planned ZMP in the support frame (sagittal, lateral), NaN without COP;
    ``required_zmp`` (2,) p_req; ``margin`` [m] signed distance of p_req inside the support
    polygon (NaN airborne); ``cop_margin`` [m] the same for the measured COP; ``slip`` (2, 2)
    per foot (position [m], yaw [rad]) since its stance began (0 for a swinging foot);
    ``foot_yaw_error`` (2,) measured − planned (field) yaw [rad] of the left and right sole;
    ``foot_position_error`` (2, 2) measured − planned position [m] of the left and right
    ankle, *plan frame* (the measured ankle mapped back through the plan-to-field transform);
    ``torso_tilt`` (2,) torso (roll, pitch) [rad] about its own yaw frame (R = Rz(ψ)·Ry·Rx);
    ``dcm_error`` (2,) ξ − ξ_p anchored, field frame, ``dcm_error_plan`` the same vector in
    the plan frame (rotated back by R and the plan-to-field yaw: what feedback adds to plan
    positions); ``tilt`` [rad] and ``gyro`` [rad/s] as
    measured; ``support`` the plan's :class:`Support` of the tick.
    """

    t: float
    dcm: np.ndarray
    dcm_plan: np.ndarray
    dcm_error: np.ndarray
    dcm_error_plan: np.ndarray
    zmp_offset: np.ndarray
    required_zmp: np.ndarray
    margin: float
    cop_margin: float
    slip: np.ndarray
    tilt: float
    gyro: np.ndarray = field(repr=False)
    torso_tilt: np.ndarray = field(default_factory=lambda: np.zeros(2), repr=False)
    foot_yaw_error: np.ndarray = field(default_factory=lambda: np.zeros(2), repr=False)
    foot_position_error: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)), repr=False)
    support: Support = Support.DOUBLE

    def __repr__(self) -> str:
        e = self.dcm_error
        return (
            f"BalanceState(t={self.t:.3f} margin={1e3 * self.margin:+.1f}mm "
            f"dcm_err=({1e3 * e[0]:+.1f},{1e3 * e[1]:+.1f})mm "
            f"zmp_off=({1e3 * self.zmp_offset[0]:+.1f},{1e3 * self.zmp_offset[1]:+.1f})mm "
            f"slip=({1e3 * self.slip[0, 0]:.1f}mm,{math.degrees(self.slip[0, 1]):.1f}deg|"
            f"{1e3 * self.slip[1, 0]:.1f}mm,{math.degrees(self.slip[1, 1]):.1f}deg))"
        )


def torso_roll_pitch(wxyz: np.ndarray) -> np.ndarray:
    """(roll, pitch) [rad] of a torso orientation quaternion (w, x, y, z): R = Rz(ψ)·Ry(θ)·Rx(φ)."""
    w, x, y, z = (float(v) for v in wxyz)
    r20 = 2.0 * (x * z - w * y)
    r21 = 2.0 * (y * z + w * x)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    return np.array([math.atan2(r21, r22), math.asin(max(-1.0, min(1.0, -r20)))])


def support_region(sample: GaitSample, m: Measurement) -> np.ndarray:
    """Convex hull (K, 2) of the measured soles (``Measurement.sole_corners``) that are loaded
    or planned on the ground.

    A foot the plan has just put down carries the LIP ZMP from that sample on, a few
    milliseconds before its contact force passes the world's threshold; a loaded foot the plan
    lifts still supports the robot until it leaves the ground.
    """
    loaded = (m.contact_left, m.contact_right)
    if (sample.left_foot[2] > 1e-6 or loaded[0]) and (sample.right_foot[2] > 1e-6 or loaded[1]):
        return m.support_polygon  # the same soles as the world's hull of the loaded ones
    feet = (sample.left_foot, sample.right_foot)
    return corners_hull(m.sole_corners, [k for k in range(2) if loaded[k] or feet[k][2] <= 1e-6])


class Estimator:
    """Turns (gait sample, measurement) pairs into :class:`BalanceState` (see module docstring).

    ``com_height`` [m] is the plan's LIP height (ω = √(g/z_c)). Call :meth:`update` once per tick
    with the sample sent and the measurement returned, and ``plan_to_field`` (x, y, yaw) of the
    world (:attr:`sim.physics.world.World.plan_to_field`). :meth:`reset` forgets the stances.
    """

    def __init__(self, com_height: float) -> None:
        self.omega = math.sqrt(_G / com_height)
        self.reset()

    def reset(self) -> None:
        self._anchor: list[tuple[float, float, float] | None] = [None, None]
        #: largest (position [m], yaw [rad]) slip of the last ``SLIP_HISTORY`` finished stances
        #: (a live session walks for hours: the history is bounded, the maxima below are not)
        self.stance_slips: deque[tuple[Side, float, float]] = deque(maxlen=SLIP_HISTORY)
        #: largest position [m] and yaw [rad] slip of any stance since the reset
        self.max_slip = 0.0
        self.max_yaw_slip = 0.0
        self._cur = [(0.0, 0.0), (0.0, 0.0)]

    def _end_stance(self, k: int) -> None:
        d, dyaw = self._cur[k]
        self.stance_slips.append((SIDES[k], d, dyaw))
        self.max_slip = max(self.max_slip, d)
        self.max_yaw_slip = max(self.max_yaw_slip, dyaw)

    def _slip(self, sample: GaitSample, m: Measurement) -> np.ndarray:
        out = np.zeros((2, 2))
        loaded = (m.contact_left, m.contact_right)
        for k, plan in enumerate((sample.left_foot, sample.right_foot)):
            planted = plan[2] <= 1e-6 and loaded[k]
            if not planted:
                if self._anchor[k] is not None:
                    self._end_stance(k)
                self._anchor[k] = None
                self._cur[k] = (0.0, 0.0)
                continue
            fx, fy, _, fyaw = m.feet[k].tolist()
            if self._anchor[k] is None:
                self._anchor[k] = (fx, fy, fyaw)
            ax, ay, ayaw = self._anchor[k]
            d = math.hypot(fx - ax, fy - ay)
            dyaw = abs(wrap_angle(fyaw - ayaw))
            self._cur[k] = (max(self._cur[k][0], d), max(self._cur[k][1], dyaw))
            out[k] = (d, dyaw)
        return out

    def finish(self) -> None:
        """Close the running stances (call at the end of a walk before reading slips)."""
        for k in range(2):
            if self._anchor[k] is not None:
                self._end_stance(k)
            self._anchor[k] = None
            self._cur[k] = (0.0, 0.0)

    def update(self, sample: GaitSample, m: Measurement, plan_to_field: np.ndarray) -> BalanceState:
        """The estimate for this tick (see the module docstring for every quantity).

        Plain floats: the 2×2 rotations and products of the module docstring written out
        (they agree with the matrix form within 1e-12 m, tests/test_balance.py)."""
        pyaw = float(plan_to_field[2])
        lf, rf = sample.left_foot.tolist(), sample.right_foot.tolist()
        fm = m.feet.tolist()
        if sample.support == Support.DOUBLE:
            spx, spy = 0.5 * (lf[0] + rf[0]), 0.5 * (lf[1] + rf[1])
            smx, smy = 0.5 * (fm[0][0] + fm[1][0]), 0.5 * (fm[0][1] + fm[1][1])
            yaw_p = 0.5 * (lf[3] + rf[3])
            yaw_m = fm[0][3] + 0.5 * wrap_angle(fm[1][3] - fm[0][3])
        else:
            k = sample.support.side.index
            fp = (lf, rf)[k]
            spx, spy, yaw_p = fp[0], fp[1], fp[3]
            smx, smy, yaw_m = fm[k][0], fm[k][1], fm[k][3]
        # plan vectors to the field frame, then onto the robot's measured support orientation:
        # rot = R(wrap(ψ_m − (ψ_p + ψ_pf)))·R(ψ_pf)
        r00, r01, r10, r11 = _rot_product(wrap_angle(yaw_m - (yaw_p + pyaw)), pyaw)
        w = self.omega
        cx, cy, _ = m.com.tolist()
        vx, vy, _ = m.com_vel.tolist()
        xi = (cx + vx / w, cy + vy / w)
        pcx, pcy, _ = sample.com.tolist()
        pvx, pvy, _ = sample.com_vel.tolist()
        xpx, xpy = pcx + pvx / w, pcy + pvy / w
        ppx, ppy = sample.zmp_lip.tolist()
        dx, dy = xpx - spx, xpy - spy
        dcm_plan = (smx + (r00 * dx + r01 * dy), smy + (r10 * dx + r11 * dy))
        dx, dy = xpx - ppx, xpy - ppy
        p_req = (xi[0] - (r00 * dx + r01 * dy), xi[1] - (r10 * dx + r11 * dy))
        poly = support_region(sample, m)
        corners = poly.tolist()
        cop = m.cop.tolist()
        margin = signed_distance_inside(corners, p_req) if len(poly) >= 3 else math.nan
        cop_margin = signed_distance_inside(corners, cop) if len(poly) >= 3 else math.nan
        dx, dy = ppx - spx, ppy - spy
        ox = (cop[0] - smx) - (r00 * dx + r01 * dy)
        oy = (cop[1] - smy) - (r10 * dx + r11 * dy)
        c, s = math.cos(yaw_m), math.sin(yaw_m)  # R(−ψ_m)
        ex, ey = xi[0] - dcm_plan[0], xi[1] - dcm_plan[1]
        # ankles field → plan frame: R(−ψ_pf)·(f − t_pf), minus the planned ankles
        cp, sp = math.cos(pyaw), math.sin(pyaw)
        tx, ty = float(plan_to_field[0]), float(plan_to_field[1])
        pos_err = []
        for f, fp in ((fm[0], lf), (fm[1], rf)):
            qx, qy = f[0] - tx, f[1] - ty
            pos_err.append((cp * qx + sp * qy - fp[0], -sp * qx + cp * qy - fp[1]))
        return BalanceState(
            t=m.t,
            dcm=np.array(xi),
            dcm_plan=np.array(dcm_plan),
            dcm_error=np.array((ex, ey)),
            dcm_error_plan=np.array((r00 * ex + r10 * ey, r01 * ex + r11 * ey)),
            zmp_offset=np.array((c * ox + s * oy, -s * ox + c * oy)),
            required_zmp=np.array(p_req),
            margin=float(margin),
            cop_margin=float(cop_margin),
            slip=self._slip(sample, m),
            tilt=float(m.tilt),
            gyro=np.asarray(m.gyro, dtype=float),
            torso_tilt=torso_roll_pitch(m.base_wxyz),
            foot_yaw_error=np.array(
                (wrap_angle(fm[0][3] - lf[3] - pyaw), wrap_angle(fm[1][3] - rf[3] - pyaw))
            ),
            foot_position_error=np.array(pos_err),
            support=sample.support,
        )
