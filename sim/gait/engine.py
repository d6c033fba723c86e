"""The re-entrant 3D-LIP walking engine (LIP_MATH §5): requests in, one GaitSample per T_s out.

Everything is in the field frame. A request is robot-relative: a ``Translate`` issued while the
robot walks a translation is measured from the robot's reference point at the moment it is
issued (x_G along the walk axis, mid-line of the landed feet across it: LIP_MATH §5 "engineering
details"), so the remaining distance at the next boundary is d − progress. Any other request is
relative to the standing pose at the moment its own pattern starts.

Timing: samples are at t = t_base + k·T_s. A pattern's primitives have their own durations (T(0),
T_L are not multiples of T_s); the engine crosses each boundary exactly, so the remainder is
carried into the next primitive (LIP_MATH §3.5).

Parts: the engine owns the clock, the feet, the COM and the running pattern; the request records,
the pending request and the chain live in its ``RequestLog`` (sim/gait/requestlog.py); the
re-entrance rules (re-plan, direct connection, cut, halt) are sim/gait/reentry.py.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from sim.angles import bounded_heading
from sim.gait.errors import GaitError
from sim.gait.footsteps import EPS
from sim.gait.frames import Frame, Pose, compose, wrap_angle
from sim.gait.params import GaitParams, check_step_time
from sim.gait.pattern import WalkPattern
from sim.gait.reentry import Stance, consider_pending, plan_cut, wants_cut
from sim.gait.requestlog import RequestLog, RequestRecord, RequestStatus
from sim.gait.requests import (
    MAX_ANGLE,
    MAX_CENTER_X,
    MAX_DISTANCE,
    MAX_TURN,
    SPEED_RANGE,
    STEP_TIME_RANGE,
    Rotate,
    Stop,
    Translate,
    WalkRequest,
    end_pose,
)
from sim.gait.rotation import RotationPattern, plan_turn
from sim.gait.segments import Segment
from sim.gait.stepping import StepPattern
from sim.gait.translation import TranslationPattern
from sim.gait.types import PRE_STEPS, Footstep, GaitSample, Phase, Side, Support
from sim.reals import as_finite, show

__all__ = ["MAX_EXECUTED", "MAX_LOG", "RequestRecord", "RequestStatus", "WalkEngine"]

#: Executed footholds and request records an engine keeps (a long walk stays flat in memory).
MAX_EXECUTED = 2000
MAX_LOG = 512


_compose = compose


def _check_pose(pose: object) -> Pose:
    try:
        vals = tuple(float(v) for v in pose)  # type: ignore[union-attr]
    except (TypeError, ValueError, OverflowError) as e:
        raise GaitError(f"pose must be (x, y, yaw) numbers, got {show(pose)}") from e
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise GaitError(f"pose must be 3 finite numbers (x, y, yaw), got {show(pose)}")
    if abs(vals[0]) > 1e3 or abs(vals[1]) > 1e3:
        raise GaitError(f"pose position must be within 1 km of the origin, got {show(pose)}")
    return (vals[0], vals[1], bounded_heading(vals[2]))


def _validate_request(req: object) -> None:
    """Re-check a request (frozen dataclasses can still be forged with object.__setattr__)."""

    def num(name: str, v: object, lim: float) -> None:
        if as_finite(v) is None:
            raise GaitError(f"{name} must be a finite number, got {show(v)}")
        if abs(v) > lim:
            raise GaitError(f"{name} = {v} exceeds {lim}")

    def st(name: str, v: object) -> None:
        if v is not None:
            num(name, v, 1e9)
            if not STEP_TIME_RANGE[0] <= v <= STEP_TIME_RANGE[1]:  # type: ignore[operator]
                raise GaitError(f"{name} must lie in {STEP_TIME_RANGE} s, got {v!r}")

    if isinstance(req, Translate):
        num("Translate.forward", req.forward, MAX_DISTANCE)
        num("Translate.sideways", req.sideways, MAX_DISTANCE)
        num("Translate.turn", req.turn, MAX_TURN)
        num("Translate.speed", req.speed, SPEED_RANGE[1])
        if req.speed < SPEED_RANGE[0]:
            raise GaitError(f"Translate.speed must lie in {list(SPEED_RANGE)}, got {req.speed!r}")
        st("Translate.step_time", req.step_time)
    elif isinstance(req, Rotate):
        num("Rotate.angle", req.angle, MAX_ANGLE)
        num("Rotate.center_x", req.center_x, MAX_CENTER_X)
        st("Rotate.step_time", req.step_time)
    elif not isinstance(req, Stop):
        raise GaitError(f"request must be Translate, Rotate or Stop, got {req!r}")


def _check_new_params(params: object, current: GaitParams) -> None:
    """Validate ``params`` for a running engine walking ``current``. ``foot_spacing`` cannot
    change: the next start is planned from the stance 2a apart (LIP_MATH §2), but the feet stand
    where the old gait put them. A 0.142 → 0.10 m change mid-walk (found by fuzzing) planned
    the start of a turn for ±0.05 m with the feet at ±0.071 m, and the COM left for 6e5 m; a
    new engine takes another stance."""
    if not isinstance(params, GaitParams):
        raise GaitError(f"params must be a GaitParams, got {type(params).__name__}")
    params.validate()
    if params.foot_spacing != current.foot_spacing:
        raise GaitError(
            f"GaitParams.foot_spacing cannot change on a walking engine "
            f"({current.foot_spacing:g} m -> {params.foot_spacing:g} m): its feet stand at the "
            "old spacing; build a new WalkEngine for another stance"
        )


def _check_request(req: WalkRequest, params: GaitParams) -> None:
    """Validate ``req``; a turn is also checked for feasibility now (LIP_MATH §4.4)."""
    _validate_request(req)
    if isinstance(req, (Translate, Rotate)) and req.step_time is not None:
        check_step_time(f"{type(req).__name__}.step_time", req.step_time, params)
    if isinstance(req, Rotate):
        if abs(req.angle) < 1e-6:
            raise GaitError(f"{req!r}: angle is zero")
        plan_turn(req.angle, req.center_x, req.step_time or params.turn_step_time, params)


class WalkEngine:
    """Re-entrant walking engine (LIP_MATH §5 state machine) producing one sample per T_s.

    ``request()`` may be called at any time; the newest request wins (it replaces the running
    one and every chained one). ``follow()`` chains a request after the last one, walked without
    a halt in between (sim/gait/stepping.py). With ``direct`` (default) a request of another
    nature connects directly at the next primitive boundary (sim/gait/stepping.py section 4), and
    a request that arrives during a double-support phase cuts it at the next sample; when the
    connection's stability check fails the engine falls back to the paper's halt and says so in
    the request's ``message``. With ``direct=False`` the paper's rules hold: same-nature
    translations re-plan at the next boundary, anything else halts with parallel feet first.
    A halt from a cruise too fast to stop on its next support goes half a step on first
    (sim/gait/translation.py, "A halt from a cruise"); ``halt_ramp=False`` closes the feet at the
    next step even then (the paper's halt).
    """

    def __init__(
        self,
        params: GaitParams | None = None,
        pose: Pose = (0.0, 0.0, 0.0),
        *,
        direct: bool = True,
        halt_ramp: bool = True,
    ) -> None:
        if params is None:
            params = GaitParams()
        if not isinstance(params, GaitParams):
            raise GaitError(f"params must be a GaitParams, got {type(params).__name__}")
        params.validate()
        x, y, yaw = _check_pose(pose)
        self._params = params
        self._direct = bool(direct)
        self._halt_ramp = bool(halt_ramp)
        self._next_params: GaitParams | None = None
        self._t_base = 0.0
        self._k = 0
        a = params.half_spacing
        self._left: Pose = compose((x, y, yaw), 0.0, a, 0.0)
        self._right: Pose = compose((x, y, yaw), 0.0, -a, 0.0)
        self._com = (x, y, 0.0, 0.0)
        self._cur_left: tuple[float, ...] = (*self._left[:2], 0.0, yaw)
        self._cur_right: tuple[float, ...] = (*self._right[:2], 0.0, yaw)
        self._seg: Segment | None = None
        self._pattern: WalkPattern | None = None
        self._book = RequestLog(lambda: self.t, lambda: self.pose, MAX_LOG)
        self._executed: deque[Footstep] = deque(
            [
                Footstep(Side.LEFT, *self._left, 0.0, True),
                Footstep(Side.RIGHT, *self._right, 0.0, True),
            ],
            maxlen=MAX_EXECUTED,
        )
        self._planned: list[Footstep] = []

    # ------------------------------------------------------------------ public state
    @property
    def params(self) -> GaitParams:
        """Gait parameters of the running walk, or of the last one while standing (a change from
        :meth:`set_params` shows here once the next walk starts)."""
        return self._params

    def _params_for_request(self) -> GaitParams:
        """The gait a request made now is walked with: a walk that is running takes it in with
        its own gait; from standing the next walk starts with a pending :meth:`set_params`."""
        if self._seg is None and self._book.active is None:
            return self._next_params or self._params
        return self._params

    @property
    def t(self) -> float:
        """Engine time [s] of the last sample."""
        return self._t_base + self._k * self._params.sample_time

    @property
    def is_standing(self) -> bool:
        """True when no pattern runs and no request waits (COM at rest over the feet mid-point)."""
        return self._seg is None and self._book.pending is None and not self._book.chain

    @property
    def active_request_id(self) -> int | None:
        """Id of the request the engine currently acts on (None when standing)."""
        return self._book.active

    @property
    def pending_request_id(self) -> int | None:
        """Id of the newest request not yet started as its own pattern, if any."""
        return self._book.pending

    @property
    def chained_request_ids(self) -> list[int]:
        """Ids of the chained requests not started yet, in the order they will be walked."""
        later = []
        if isinstance(self._pattern, StepPattern):
            later = [g.request_id for g in self._pattern.legs]
            later = [
                r
                for r in later
                if r in self._book and self._book[r].status == RequestStatus.PENDING
            ]
        return [*later, *(r for r in self._book.chain if r not in later)]

    def record(self, rid: int) -> RequestRecord | None:
        """The record of request ``rid`` (None if unknown or trimmed), without copying the log."""
        return self._book.get(rid)

    @property
    def request_log(self) -> dict[int, RequestRecord]:
        """Per request id: issue/start/end times, status, reference and target poses."""
        return dict(self._book.records)

    @property
    def footsteps(self) -> list[Footstep]:
        """Executed footholds (incl. the initial stance) then planned ones, field frame."""
        return [*self._executed, *self._planned]

    @property
    def planned_footsteps(self) -> list[Footstep]:
        """The planned footholds not landed yet, field frame."""
        return list(self._planned)

    @property
    def pose(self) -> Pose:
        """Ground pose (x, y, yaw): mid-point of the two feet and their mean yaw.

        At standstill the feet are parallel, so this is the robot pose; while walking the swing
        foot's current position is used.
        """
        lf, rf = self._cur_left, self._cur_right
        d = wrap_angle(rf[3] - lf[3])
        return (0.5 * (lf[0] + rf[0]), 0.5 * (lf[1] + rf[1]), lf[3] + 0.5 * d)

    @property
    def feet(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Left and right foot (x, y, z, yaw) at the last sample, engine frame."""
        return self._cur_left, self._cur_right

    @property
    def segment(self) -> Segment | None:
        """The primitive or shift being executed (read-only diagnostics; None when standing)."""
        return self._seg

    @property
    def com_state(self) -> tuple[float, float, float, float]:
        """COM (x, y, vx, vy) at the last sample [m, m/s]."""
        return self._last_com

    _last_com: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ configuration
    def set_params(self, params: GaitParams) -> str:
        """Use ``params`` from the next walk start (from STAND). Returns when it takes effect.
        Raises ``GaitError`` (nothing changes) for invalid params (:func:`_check_new_params`)."""
        _check_new_params(params, self._params)
        self._next_params = params
        if self._seg is None:
            return "gait parameters take effect at the next walk start (robot standing)"
        return "gait parameters take effect at the next walk start, after the current walk stops"

    # ------------------------------------------------------------------ requests
    def _ref(self, req: WalkRequest, ref: Pose | None) -> Pose | None:
        """The pose a request issued now is relative to (None: the robot's pose at its start)."""
        if ref is not None:
            return _check_pose(ref)
        if isinstance(req, Translate) and isinstance(
            self._pattern, (TranslationPattern, StepPattern)
        ):
            return self._reference_pose()
        return None

    def next_boundary_pose(self) -> Pose:
        """The stance a request issued now starts from (engine frame): at the next primitive
        boundary where a foot lands, the landing foot's pose ∘ (0, ∓a) (stepping.py section 4);
        standing or in double support, the feet mid-point. Re-targets plan from here."""
        seg = self._seg
        return self.pose if seg is None else _boundary_pose(seg, self._params) or self.pose

    def request(self, req: WalkRequest, *, ref: Pose | None = None) -> int:
        """Queue a walk request that replaces the running one and every chained one; returns
        its id. Raises ValueError (nothing changes) if invalid.

        Turns are checked for feasibility now (LIP_MATH §4.4), so ``InfeasibleStep`` is raised
        here rather than later. ``ref`` (engine frame) makes a ``Translate`` relative to that
        pose instead of the robot's reference point now (e.g. ``next_boundary_pose()``). The
        same request from the same pose as the one about to be walked, with nothing chained,
        changes nothing: its id is returned (``RequestLog.open_twin``).
        """
        _check_request(req, self._params_for_request())
        ref = self._ref(req, ref)
        twin = None if self.chained_request_ids else self._book.open_twin(req, ref)
        if twin is not None:
            return twin  # the same walk from the same pose goes on
        rid = self._book.add(req, ref)
        if self._book.pending is not None:
            self._book.end(self._book.pending, RequestStatus.SUPERSEDED)
        for r in self.chained_request_ids:
            self._book.end(r, RequestStatus.SUPERSEDED)
        self._book.chain = []
        if isinstance(self._pattern, StepPattern):
            self._pattern.legs = [
                g for g in self._pattern.legs if g.request_id == self._book.active
            ]
        self._book.pending = rid
        return rid

    def follow(self, req: WalkRequest) -> int:
        """Chain ``req`` after the last request (running, pending or chained): it starts where
        that one ends, with no halt in between. Returns its id; ValueError if invalid.

        A ``Stop`` in a chain ends the walk there. Standing with nothing queued, this is
        :meth:`request`.
        """
        if self.is_standing and self._book.active is None:
            return self.request(req)
        _check_request(req, self._params_for_request())
        rid = self._book.add(req)
        self._book.chain.append(rid)
        return rid

    def _reference_pose(self) -> Pose:
        """x_G along the walk axis and the landed feet mid-line across it (LIP_MATH §5)."""
        left, right = self._left, self._right
        seg = self._seg
        if seg is not None and seg.swing is not None and seg.t_end <= self.t + 1e-9:
            left, right = seg.left1, seg.right1  # the swing foot has just landed at this sample
        f = self._pattern.frame
        cx, _ = f.to_local(self._last_com[:2])
        _, ly = f.to_local(left[:2])
        _, ry = f.to_local(right[:2])
        x, y = f.point((cx, 0.5 * (ly + ry)))
        return (x, y, f.yaw)

    # ------------------------------------------------------------------ time stepping
    def step(self) -> GaitSample:
        """Advance one sample time T_s and return the sample at the new time."""
        t_now = self.t
        if self._seg is None and (self._book.pending is not None or self._book.chain):
            self._start_pending(t_now)
        elif (
            self._direct
            and self._seg is not None
            and wants_cut(self._book, self._seg, self._pattern, t_now)
        ):
            self._cut(t_now)
        t_new = self._t_base + (self._k + 1) * self._params.sample_time
        while self._seg is not None and t_new > self._seg.t_end + 1e-9:
            self._boundary()
        self._k += 1
        return self._sample(t_new)

    def run_until_standing(self, max_time: float = 120.0) -> list[GaitSample]:
        """Step until standing (or ``max_time`` [s] of engine time elapsed); returns the samples."""
        t_max = as_finite(max_time)
        if t_max is None or t_max <= 0:  # True is no time
            raise GaitError(f"max_time must be finite and > 0, got {show(max_time)}")
        out = []
        t_end = self.t + t_max
        while not self.is_standing and self.t < t_end - 1e-12:
            out.append(self.step())
        return out

    def _sample(self, t: float) -> GaitSample:
        seg = self._seg
        if seg is None:
            x, y = self._com[0], self._com[1]
            self._last_com = (x, y, 0.0, 0.0)
            lf, rf = self._cur_left, self._cur_right
            mid = np.array([0.5 * (lf[0] + rf[0]), 0.5 * (lf[1] + rf[1])])
            return GaitSample(
                t, Phase.STAND, Support.DOUBLE, np.array([x, y, self._params.com_height]),
                np.zeros(3), mid, np.array([x, y]), np.array(lf), np.array(rf), None,
            )  # fmt: skip
        tau = t - seg.t0
        x, y, vx, vy, px, py = seg.com(tau)
        self._last_com = (x, y, vx, vy)
        lf, rf = seg.feet(tau)
        self._cur_left, self._cur_right = lf, rf
        return GaitSample(
            t, seg.phase, seg.support, np.array([x, y, self._params.com_height]),
            np.array([vx, vy, 0.0]), np.array(seg.zmp_desired), np.array([px, py]),
            np.array(lf), np.array(rf), seg.request_id, seg.torso_yaw_offset(tau),
        )  # fmt: skip

    def _boundary(self) -> None:
        seg = self._seg
        assert seg is not None
        tb = seg.t_end
        self._com = seg.end_state()
        self._last_com = self._com
        lf, rf = seg.feet(seg.T)
        self._cur_left, self._cur_right = lf, rf
        if seg.swing is not None and seg._lift:
            pose = seg.left1 if seg.swing == Side.LEFT else seg.right1
            if seg.swing == Side.LEFT:
                self._left = pose
            else:
                self._right = pose
            self._executed.append(Footstep(seg.swing, *pose, tb, True))
        if self._book.pending is not None or self._book.chain:
            self._consider_pending(tb, seg)
        nxt = self._pattern.next_segment(self._com, tb) if self._pattern else None
        if nxt is None:
            self._finish_walk(tb)
            if self._book.pending is not None or self._book.chain:
                self._start_pending(tb)
        else:
            self._enter(nxt, tb)
            self._planned = _planned_footsteps(self._pattern, tb)

    def _enter(self, seg: Segment, tb: float) -> None:
        """Make ``seg`` current; a step pattern's segment names the request it belongs to."""
        if isinstance(self._pattern, StepPattern) and seg.request_id is not None:
            self._book.enter_leg(self._pattern.legs, seg.request_id, tb)
        else:
            seg.request_id = self._book.active
        self._seg = seg

    # ------------------------------------------------------------------ re-entrance
    def _stance(self, com: tuple[float, float, float, float]) -> Stance:
        return Stance(self._params, self._left, self._right, com)

    def _cut(self, t: float) -> None:
        """Cut the running double-support phase at ``t`` [s] for the waiting request(s)."""
        book = self._book
        rid = book.pending
        planned = plan_cut(book, self._stance(self._last_com))
        if planned is None:
            return
        new, legs = planned
        old = self._seg
        if old is not None and t > old.t0:
            old.cut(t - old.t0)  # the cut segment ends here (its samples so far are unchanged)
        if rid is None and book.active is not None:
            book.end(book.active, RequestStatus.FINISHED, t)
        book.pending = None
        book.drop_from_chain(legs)
        self._pattern = new
        seg = new.next_segment(self._last_com, t)
        assert seg is not None
        self._enter(seg, t)
        self._planned = _planned_footsteps(self._pattern, t)

    def _consider_pending(self, tb: float, ended: Segment) -> None:
        """Apply the newest request at this primitive boundary if the rules allow (LIP_MATH §5)."""
        new = consider_pending(
            self._book, self._stance(self._com), self._pattern, ended, tb,
            direct=self._direct, pose=self.pose, halt_ramp=self._halt_ramp,
        )  # fmt: skip
        if new is not None:
            self._pattern = new

    def _finish_walk(self, tb: float) -> None:
        self._seg = None
        self._pattern = None
        self._planned = []
        self._com = (self._com[0], self._com[1], 0.0, 0.0)
        lf, rf = self._left, self._right
        self._cur_left = (lf[0], lf[1], 0.0, lf[2])
        self._cur_right = (rf[0], rf[1], 0.0, rf[2])
        self._book.walk_ended(tb, self.pose)

    def _start_pending(self, t: float) -> None:
        """Start the pending request (and the chain) as a new pattern from STAND at time t [s]."""
        book = self._book
        if book.pending is None:
            book.pending = book.chain.pop(0)
        rid = book.pending
        assert rid is not None and self._seg is None
        rec = book[rid]
        req = rec.request
        if self._next_params is not None:
            self._t_base, self._k = t, 0
            self._params = self._next_params
            self._next_params = None
        p = self._params
        stand = self.pose
        book.pending = None
        if isinstance(req, Stop):
            book.finish_at_rest(rid, t, stand)
            return
        chain_or_arc = bool(book.chain) or (isinstance(req, Translate) and req.is_arc)
        if chain_or_arc or not _feet_nominal(self._left, self._right, self.pose, p.half_spacing):
            legs = book.legs(rid)
            try:
                step = StepPattern.from_stand(p, self._left, self._right, self._com, legs)
            except GaitError as e:  # InfeasibleStep included
                book.fail(rid, t, str(e))
                return
            book.drop_from_chain(legs)
            self._pattern = step
            seg = step.next_segment(self._com, t)
            assert seg is not None
            self._enter(seg, t)
            self._planned = _planned_footsteps(self._pattern, t)
            return
        try:
            pat, ref, tgt = _paper_pattern(p, rec, stand)
        except GaitError as e:  # InfeasibleStep included
            book.fail(rid, t, str(e))
            return
        book.activate(rid, t, t_motion=t, ref_pose=ref, target_pose=tgt)
        if pat is None:  # a zero translation: nothing to walk
            book.end(rid, RequestStatus.FINISHED, t)
            return
        self._pattern = pat
        seg = pat.next_segment(self._com, t)
        assert seg is not None
        seg.request_id = rid
        self._seg = seg
        self._planned = _planned_footsteps(self._pattern, t)


def _feet_nominal(lf: Pose, rf: Pose, pose: Pose, a: float) -> bool:
    """True if the standing feet ``lf``, ``rf`` about ``pose`` are parallel and 2a apart (the
    paper's patterns start so)."""
    want = compose(pose, 0.0, -a, 0.0)
    return math.dist(rf[:2], want[:2]) < 1e-9 and abs(lf[2] - rf[2]) < 1e-12


def _paper_pattern(
    p: GaitParams, rec: RequestRecord, stand: Pose
) -> tuple[TranslationPattern | RotationPattern | None, Pose, Pose]:
    """The paper's pattern from STAND at ``stand`` for a straight ``Translate`` or a ``Rotate``
    (LIP_MATH §3, §4), with the pose the request is relative to and its target; the pattern is
    None when the translation is shorter than ``EPS`` (nothing to walk)."""
    req = rec.request
    frame = Frame(stand[0], stand[1], stand[2])
    if isinstance(req, Translate):
        T = req.step_time or p.step_time
        if rec.ref_pose is not None:
            tgt = _compose(rec.ref_pose, req.forward, req.sideways, 0.0)
            dx, dy = frame.to_local(tgt[:2])
            ref = rec.ref_pose
        else:
            dx, dy, ref = req.forward, req.sideways, stand
            tgt = _compose(stand, dx, dy, 0.0)
        if math.hypot(dx, dy) <= EPS:
            return None, ref, tgt
        pat = TranslationPattern(p, frame, dx, dy, T)
        return pat, ref, (*frame.point(pat.target), stand[2])
    assert isinstance(req, Rotate)
    T = req.step_time or p.turn_step_time
    plan = plan_turn(req.angle, req.center_x, T, p)
    m = 1 if req.angle > 0 else -1
    frame = Frame(stand[0], stand[1], stand[2], m)
    return RotationPattern(p, frame, plan, T, req.center_x), stand, end_pose(stand, [req])


def _planned_footsteps(pat: WalkPattern | None, tb: float) -> list[Footstep]:
    """The running pattern's future footholds as planned ``Footstep``s from boundary ``tb`` [s]."""
    return [] if pat is None else pat.planned_footsteps(tb)


def _boundary_pose(seg: Segment, p: GaitParams) -> Pose | None:
    """The stance origin at the end of ``seg`` when a foot lands there (or its pre-step ends):
    the support foot's pose ∘ (0, ∓a) (stepping.py section 4); None at other boundaries."""
    if seg.swing is not None and seg._lift:
        f = seg.left1 if seg.swing == Side.LEFT else seg.right1
        sig = seg.swing.sign
    elif seg.phase in PRE_STEPS:
        sup = seg.support.side.other
        f = seg.left0 if sup == Side.LEFT else seg.right0
        sig = sup.sign
    else:
        return None
    return compose(f, 0.0, -sig * p.half_spacing, 0.0)
