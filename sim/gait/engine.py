"""The re-entrant 3D-LIP walking engine (LIP_MATH §5): requests in, one GaitSample per T_s out.

Everything is in the field frame. A request is robot-relative: a ``Translate`` issued while the
robot walks a translation is measured from the robot's reference point at the moment it is
issued (x_G along the walk axis, mid-line of the landed feet across it: LIP_MATH §5 "engineering
details"), so the remaining distance at the next boundary is d − progress. Any other request is
relative to the standing pose at the moment its own pattern starts.

Timing: samples are at t = t_base + k·T_s. A pattern's primitives have their own durations (T(0),
T_L are not multiples of T_s); the engine crosses each boundary exactly, so the remainder is
carried into the next primitive (LIP_MATH §3.5).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from sim.gait.errors import GaitError, InfeasibleStep
from sim.gait.footsteps import EPS
from sim.gait.frames import Frame, compose, wrap_angle
from sim.gait.params import GaitParams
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
)
from sim.gait.rotation import RotationPattern, plan_turn
from sim.gait.segments import Segment
from sim.gait.stepping import Leg, StepPattern, rotate_target
from sim.gait.translation import TranslationPattern
from sim.gait.types import Footstep, GaitSample

Pose = tuple[float, float, float]
#: Executed footholds and request records an engine keeps (a long walk stays flat in memory).
MAX_EXECUTED = 2000
MAX_LOG = 512


@dataclass(frozen=True)
class RequestRecord:
    """What happened to one request (times in s, poses (x, y, yaw) field frame).

    ``status``: 'pending' (not acted on yet), 'active' (the engine acts on it: re-planned, halting
    towards it, or walking it), 'finished', 'superseded' (a newer request won) or 'failed'.
    ``t_started``: the primitive boundary at which the engine first acted on it (re-plan, start of
    the halt that precedes it, or start from STAND). ``t_motion``: start of its own pattern.
    ``ref_pose``: the pose it is relative to; ``target_pose``: where it ends if not superseded;
    ``end_pose``: the pose when it finished or was superseded.
    """

    id: int
    request: WalkRequest
    t_issued: float
    status: str = "pending"
    t_started: float | None = None
    t_motion: float | None = None
    t_ended: float | None = None
    via_halt: bool = False
    ref_pose: Pose | None = None
    target_pose: Pose | None = None
    end_pose: Pose | None = None
    message: str = ""

    @property
    def delay(self) -> float | None:
        """Re-entry delay t_started − t_issued [s] (None while pending)."""
        return None if self.t_started is None else self.t_started - self.t_issued


_compose = compose


def _check_pose(pose: object) -> Pose:
    try:
        vals = tuple(float(v) for v in pose)  # type: ignore[union-attr]
    except (TypeError, ValueError) as e:
        raise GaitError(f"pose must be (x, y, yaw) numbers, got {pose!r}") from e
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise GaitError(f"pose must be 3 finite numbers (x, y, yaw), got {pose!r}")
    if abs(vals[0]) > 1e3 or abs(vals[1]) > 1e3:
        raise GaitError(f"pose position must be within 1 km of the origin, got {pose!r}")
    return vals  # type: ignore[return-value]


def _validate_request(req: object) -> None:
    """Re-check a request (frozen dataclasses can still be forged with object.__setattr__)."""

    def num(name: str, v: object, lim: float) -> None:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise GaitError(f"{name} must be a finite number, got {v!r}")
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
    """

    def __init__(
        self,
        params: GaitParams | None = None,
        pose: Pose = (0.0, 0.0, 0.0),
        *,
        direct: bool = True,
    ) -> None:
        if params is None:
            params = GaitParams()
        if not isinstance(params, GaitParams):
            raise GaitError(f"params must be a GaitParams, got {type(params).__name__}")
        params.validate()
        x, y, yaw = _check_pose(pose)
        self._params = params
        self._direct = bool(direct)
        self._next_params: GaitParams | None = None
        self._t_base = 0.0
        self._k = 0
        a = params.half_spacing
        self._left: Pose = (x - math.sin(yaw) * a, y + math.cos(yaw) * a, yaw)
        self._right: Pose = (x + math.sin(yaw) * a, y - math.cos(yaw) * a, yaw)
        self._com = (x, y, 0.0, 0.0)
        self._cur_left: tuple[float, ...] = (*self._left[:2], 0.0, yaw)
        self._cur_right: tuple[float, ...] = (*self._right[:2], 0.0, yaw)
        self._seg: Segment | None = None
        self._pattern: TranslationPattern | RotationPattern | StepPattern | None = None
        self._pending: int | None = None
        self._chain: list[int] = []
        self._active: int | None = None
        self._log: dict[int, RequestRecord] = {}
        self._next_id = 1
        self._executed: deque[Footstep] = deque(
            [Footstep("left", *self._left, 0.0, True), Footstep("right", *self._right, 0.0, True)],
            maxlen=MAX_EXECUTED,
        )
        self._planned: list[Footstep] = []

    # ------------------------------------------------------------------ public state
    @property
    def params(self) -> GaitParams:
        """Gait parameters of the current (or next, if standing with none pending) walk."""
        return self._params

    @property
    def t(self) -> float:
        """Engine time [s] of the last sample."""
        return self._t_base + self._k * self._params.sample_time

    @property
    def is_standing(self) -> bool:
        """True when no pattern runs and no request waits (COM at rest over the feet mid-point)."""
        return self._seg is None and self._pending is None and not self._chain

    @property
    def active_request_id(self) -> int | None:
        """Id of the request the engine currently acts on (None when standing)."""
        return self._active

    @property
    def pending_request_id(self) -> int | None:
        """Id of the newest request not yet started as its own pattern, if any."""
        return self._pending

    @property
    def chained_request_ids(self) -> list[int]:
        """Ids of the chained requests not started yet, in the order they will be walked."""
        later = []
        if isinstance(self._pattern, StepPattern):
            later = [g.request_id for g in self._pattern.legs]
            later = [r for r in later if r in self._log and self._log[r].status == "pending"]
        return [*later, *(r for r in self._chain if r not in later)]

    def _trim_log(self) -> None:
        """Forget the oldest ended requests beyond ``MAX_LOG`` (a long session stays flat)."""
        if len(self._log) <= MAX_LOG:
            return
        live = {self._active, self._pending, *self._chain}
        for rid in list(self._log)[: len(self._log) - MAX_LOG]:
            if rid not in live and self._log[rid].status not in ("pending", "active"):
                del self._log[rid]

    def record(self, rid: int) -> RequestRecord | None:
        """The record of request ``rid`` (None if unknown or trimmed), without copying the log."""
        return self._log.get(rid)

    @property
    def request_log(self) -> dict[int, RequestRecord]:
        """Per request id: issue/start/end times, status, reference and target poses."""
        return dict(self._log)

    @property
    def footsteps(self) -> list[Footstep]:
        """Executed footholds (incl. the initial stance) then planned ones, field frame."""
        return [*self._executed, *self._planned]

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
        """Use ``params`` from the next walk start (from STAND). Returns when it takes effect."""
        if not isinstance(params, GaitParams):
            raise GaitError(f"params must be a GaitParams, got {type(params).__name__}")
        params.validate()
        self._next_params = params
        if self._seg is None:
            return "gait parameters take effect at the next walk start (robot standing)"
        return "gait parameters take effect at the next walk start, after the current walk stops"

    # ------------------------------------------------------------------ requests
    def _check_request(self, req: WalkRequest) -> None:
        _validate_request(req)
        params = self._next_params or self._params
        if isinstance(req, Rotate):
            if abs(req.angle) < 1e-6:
                raise GaitError(f"{req!r}: angle is zero")
            plan_turn(req.angle, req.center_x, req.step_time or params.turn_step_time, params)

    def _new_record(self, req: WalkRequest, ref: Pose | None = None) -> int:
        rid = self._next_id
        self._next_id += 1
        if ref is not None:
            ref = _check_pose(ref)
        elif isinstance(req, Translate) and isinstance(
            self._pattern, (TranslationPattern, StepPattern)
        ):
            ref = self._reference_pose()
        self._log[rid] = RequestRecord(rid, req, self.t, ref_pose=ref)
        self._trim_log()
        return rid

    def next_boundary_pose(self) -> Pose:
        """The stance a request issued now starts from (engine frame): at the next primitive
        boundary where a foot lands, the landing foot's pose ∘ (0, ∓a) (stepping.py section 4);
        standing or in double support, the feet mid-point. Re-targets plan from here."""
        seg = self._seg
        if seg is None or seg.swing is None or not seg._lift:
            if seg is not None and seg.phase in ("pre-step", "turn-pre-step"):
                sup = "right" if seg.support == "left" else "left"
                f = seg.left0 if sup == "left" else seg.right0
                sig = 1 if sup == "left" else -1
                return compose(f, 0.0, -sig * self._params.half_spacing, 0.0)
            return self.pose
        f = seg.left1 if seg.swing == "left" else seg.right1
        sig = 1 if seg.swing == "left" else -1
        return compose(f, 0.0, -sig * self._params.half_spacing, 0.0)

    def request(self, req: WalkRequest, *, ref: Pose | None = None) -> int:
        """Queue a walk request that replaces the running one and every chained one; returns
        its id. Raises ValueError (nothing changes) if invalid.

        Turns are checked for feasibility now (LIP_MATH §4.4), so ``InfeasibleStep`` is raised
        here rather than later. ``ref`` (engine frame) makes a ``Translate`` relative to that
        pose instead of the robot's reference point now (e.g. ``next_boundary_pose()``).
        """
        self._check_request(req)
        rid = self._new_record(req, ref)
        if self._pending is not None:
            self._end(self._pending, "superseded")
        for r in self.chained_request_ids:
            self._end(r, "superseded")
        self._chain = []
        if isinstance(self._pattern, StepPattern):
            self._pattern.legs = [g for g in self._pattern.legs if g.request_id == self._active]
        self._pending = rid
        return rid

    def follow(self, req: WalkRequest) -> int:
        """Chain ``req`` after the last request (running, pending or chained): it starts where
        that one ends, with no halt in between. Returns its id; ValueError if invalid.

        A ``Stop`` in a chain ends the walk there. Standing with nothing queued, this is
        :meth:`request`.
        """
        if self.is_standing and self._active is None:
            return self.request(req)
        self._check_request(req)
        rid = self._next_id
        self._next_id += 1
        self._log[rid] = RequestRecord(rid, req, self.t)
        self._trim_log()
        self._chain.append(rid)
        return rid

    def _reference_pose(self) -> Pose:
        """x_G along the walk axis and the landed feet mid-line across it (LIP_MATH §5)."""
        f = self._pattern.frame  # type: ignore[union-attr]
        cx, _ = f.to_local(self._last_com[:2])
        left, right = self._left, self._right
        seg = self._seg
        if seg is not None and seg.swing is not None and seg.t_end <= self.t + 1e-9:
            left, right = seg.left1, seg.right1  # the swing foot has just landed at this sample
        _, ly = f.to_local(left[:2])
        _, ry = f.to_local(right[:2])
        x, y = f.point((cx, 0.5 * (ly + ry)))
        return (x, y, f.yaw)

    def _end(self, rid: int, status: str, t: float | None = None) -> None:
        rec = self._log[rid]
        self._log[rid] = replace(
            rec, status=status, t_ended=self.t if t is None else t, end_pose=self.pose
        )
        if self._active == rid:
            self._active = None
        self._trim_log()

    def _note(self, rid: int, message: str) -> None:
        if message:
            rec = self._log[rid]
            msg = f"{rec.message}; {message}" if rec.message else message
            self._log[rid] = replace(rec, message=msg)

    def _activate(self, rid: int, t: float, **kw: object) -> None:
        if self._active is not None and self._active != rid:
            self._end(self._active, "superseded", t)
        rec = self._log[rid]
        upd = {"status": "active", **kw}
        if rec.t_started is None:
            upd["t_started"] = t
        self._log[rid] = replace(rec, **upd)
        self._active = rid

    # ------------------------------------------------------------------ time stepping
    def step(self) -> GaitSample:
        """Advance one sample time T_s and return the sample at the new time."""
        t_now = self.t
        if self._seg is None and (self._pending is not None or self._chain):
            self._start_pending(t_now)
        elif self._direct and self._seg is not None and self._wants_cut(t_now):
            self._cut(t_now)
        t_new = self._t_base + (self._k + 1) * self._params.sample_time
        while self._seg is not None and t_new > self._seg.t_end + 1e-9:
            self._boundary()
        self._k += 1
        return self._sample(t_new)

    def run_until_standing(self, max_time: float = 120.0) -> list[GaitSample]:
        """Step until standing (or ``max_time`` [s] of engine time elapsed); returns the samples."""
        if not (isinstance(max_time, (int, float)) and math.isfinite(max_time) and max_time > 0):
            raise GaitError(f"max_time must be finite and > 0, got {max_time!r}")
        out = []
        t_end = self.t + max_time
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
                t, "stand", "double", np.array([x, y, self._params.com_height]),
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
            np.array(lf), np.array(rf), seg.request_id,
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
            pose = seg.left1 if seg.swing == "left" else seg.right1
            if seg.swing == "left":
                self._left = pose
            else:
                self._right = pose
            self._executed.append(Footstep(seg.swing, *pose, tb, True))
        if self._pending is not None or self._chain:
            self._consider_pending(tb, seg)
        nxt = self._pattern.next_segment(self._com, tb) if self._pattern else None
        if nxt is None:
            self._finish_walk(tb)
            if self._pending is not None or self._chain:
                self._start_pending(tb)
        else:
            self._enter(nxt, tb)
            self._refresh_planned(tb)

    def _enter(self, seg: Segment, tb: float) -> None:
        """Make ``seg`` current; a step pattern's segment names the request it belongs to."""
        if isinstance(self._pattern, StepPattern) and seg.request_id is not None:
            rid = seg.request_id
            if rid != self._active:
                if self._active is not None:
                    self._end(self._active, "finished", tb)
                legs = self._pattern.legs
                ids = [g.request_id for g in legs]
                # legs before this one that walk nothing (a zero translation) end here too
                for g in legs[: ids.index(rid)] if rid in ids else []:
                    rec = self._log.get(g.request_id)
                    if rec is not None and rec.status == "pending":
                        self._activate(g.request_id, tb, t_motion=tb, target_pose=g.target)
                        self._end(g.request_id, "finished", tb)
                leg = next((g for g in legs if g.request_id == rid), None)
                own = leg is not None and not leg.halt
                kw: dict = {}
                if own:
                    ref = self._log[rid].ref_pose or leg.origin or self.pose
                    kw = {"t_motion": tb, "ref_pose": ref, "target_pose": leg.target}
                self._activate(rid, tb, **kw)
            else:
                leg = next((g for g in self._pattern.legs if g.request_id == rid), None)
                if leg is not None and not leg.halt and self._log[rid].t_motion is None:
                    # it was active through a halt: its own motion starts now
                    ref = self._log[rid].ref_pose or leg.origin or self.pose
                    self._activate(rid, tb, t_motion=tb, ref_pose=ref, target_pose=leg.target)
        else:
            seg.request_id = self._active
        self._seg = seg

    # ------------------------------------------------------------------ re-entrance
    def _support_next(self, seg: Segment) -> str | None:
        """The foot that supports the next primitive if a foot has just landed (or the pre-step
        ended); None at other boundaries."""
        if seg.swing is not None and seg._lift:
            return seg.swing
        if seg.phase in ("pre-step", "turn-pre-step"):
            return "right" if seg.support == "left" else "left"
        return None

    def _legs(self, rid: int | None) -> list[Leg]:
        """The pending (or still running) request then the chain, as legs of a step pattern."""
        legs = []
        for r in ([rid] if rid is not None else []) + self._chain:
            req = self._log[r].request
            if isinstance(req, Stop):
                break
            tgt = None
            ref = self._log[r].ref_pose
            if isinstance(req, Translate) and ref is not None:
                tgt = compose(ref, req.forward, req.sideways, req.turn)
            legs.append(Leg(r, req, tgt))
        return legs

    def _remaining_legs(self) -> list[Leg]:
        """The running request (its remaining motion to its target) and, in a step pattern,
        the legs after it that have not started, as the head of a new chain."""
        rid = self._active
        if rid is None:
            return []
        if isinstance(self._pattern, StepPattern):
            legs = self._pattern.legs
            ids = [g.request_id for g in legs]
            return legs[ids.index(rid) :] if rid in ids else []
        target = self._log[rid].target_pose
        return [] if target is None else [Leg(rid, Translate(0.0), target)]

    def _connect(self, tb: float, seg: Segment) -> bool:
        """Try the direct connection at this boundary (stepping.py section 4)."""
        sup = self._support_next(seg)
        pat = self._pattern
        if sup is None or pat is None:
            return False
        replace_rid = self._pending
        if replace_rid is not None:
            legs = self._legs(replace_rid)
            if not legs:  # Stop: halting is the paper's (or the step pattern's) business
                return False
        else:
            if isinstance(pat, RotationPattern) and not pat.halting:
                return False  # chain after the turn's own cruise: connect once it closes
            if isinstance(pat, TranslationPattern) and not (pat.can_replan() or pat.halting):
                return False
            more = self._legs(None)
            if not more:
                return False  # the chain goes on after a Stop: nothing to connect now
            legs = self._remaining_legs() + more
        try:
            new = StepPattern.from_stance(
                self._params, self._left, self._right, sup, self._com, legs
            )  # type: ignore[arg-type]
        except (InfeasibleStep, GaitError) as e:
            for g in legs:
                if g.request_id != self._active:
                    self._note(g.request_id, f"{e}; falling back to the halt")
            return False
        self._pattern = new
        if replace_rid is not None:
            self._pending = None
            self._note(replace_rid, new.message)
        used = {g.request_id for g in legs}
        self._chain = [r for r in self._chain if r not in used]
        return True

    def _wants_cut(self, t_now: float) -> bool:
        """Cut a double-support phase now for a waiting request (stepping.py section 4)."""
        seg = self._seg
        assert seg is not None
        if seg.swing is not None or t_now >= seg.t_end - 1e-9 or t_now <= seg.t0 + 1e-9:
            return False
        if seg.phase in ("pre-step", "turn-pre-step") and self._pending is None:
            return False
        if self._pending is not None:
            return not isinstance(self._log[self._pending].request, Stop)
        return bool(self._chain) and self._pattern is not None and self._pattern.halting

    def _cut(self, t: float) -> None:
        rid = self._pending
        legs = self._legs(rid)
        if not legs:
            return
        try:
            new = StepPattern.from_stand(
                self._params, self._left, self._right, self._last_com, legs
            )
        except (InfeasibleStep, GaitError) as e:
            self._note(legs[0].request_id, f"{e}; waiting for the next boundary")
            return
        old = self._seg
        if old is not None and t > old.t0:
            old.cut(t - old.t0)  # the cut segment ends here (its samples so far are unchanged)
        if rid is None and self._active is not None:
            self._end(self._active, "finished", t)
        self._pending = None
        used = {g.request_id for g in legs}
        self._chain = [r for r in self._chain if r not in used]
        self._pattern = new
        seg = new.next_segment(self._last_com, t)
        assert seg is not None
        self._enter(seg, t)
        self._refresh_planned(t)

    def _consider_pending(self, tb: float, ended: Segment) -> None:
        """Apply the newest request at this primitive boundary if the rules allow (LIP_MATH §5)."""
        pat = self._pattern
        if pat is None:
            return
        rid = self._pending
        if rid is not None:
            rec = self._log[rid]
            req = rec.request
            straight = isinstance(req, Translate) and not req.is_arc
            if straight and isinstance(pat, TranslationPattern) and not self._chain:
                if not pat.can_replan():
                    if self._direct:
                        self._connect(tb, ended)
                    return
                ref = rec.ref_pose or self.pose
                target = _compose(ref, req.forward, req.sideways, 0.0)
                pat.replan(pat.frame.to_local(target[:2]), req.step_time)
                tgt = pat.frame.point(pat.target)
                self._pending = None
                self._activate(
                    rid, tb, t_motion=tb, ref_pose=ref, target_pose=(*tgt, pat.frame.yaw)
                )
                return
        elif not self._chain:
            return
        may_connect = self._direct or rid is None or isinstance(pat, StepPattern)
        if may_connect and self._connect(tb, ended):
            return
        if rid is None:
            return  # a chain waits for the running request to end (or connect later)
        rec = self._log[rid]
        # cross nature, a turn, or Stop: halt with parallel feet, then start from STAND
        if pat.halting:
            if not rec.status == "active":
                self._activate(rid, tb, via_halt=True)
            return
        if isinstance(pat, StepPattern):
            if pat.can_halt():
                self._note(rid, pat.halt(self._com, rid))
                self._activate(rid, tb, via_halt=True)
        elif isinstance(pat, TranslationPattern) and pat.can_replan():
            pat.replan(None)
            self._activate(rid, tb, via_halt=True)
        elif isinstance(pat, RotationPattern) and pat.can_halt():
            pat.halt()
            self._activate(rid, tb, via_halt=True)

    def _finish_walk(self, tb: float) -> None:
        self._seg = None
        self._pattern = None
        self._planned = []
        self._com = (self._com[0], self._com[1], 0.0, 0.0)
        lf, rf = self._left, self._right
        self._cur_left = (lf[0], lf[1], 0.0, lf[2])
        self._cur_right = (rf[0], rf[1], 0.0, rf[2])
        if self._active is not None and self._active != self._pending:
            self._end(self._active, "finished", tb)
        while self._pending is None and self._chain:
            self._pending = self._chain.pop(0)
        if self._pending is not None and isinstance(self._log[self._pending].request, Stop):
            here = self.pose
            self._activate(self._pending, tb, t_motion=tb, ref_pose=here, target_pose=here)
            self._end(self._pending, "finished", tb)
            self._pending = None
            if self._chain:
                self._pending = self._chain.pop(0)

    def _start_pending(self, t: float) -> None:
        """Start the pending request (and the chain) as a new pattern from STAND at time t [s]."""
        if self._pending is None:
            self._pending = self._chain.pop(0)
        rid = self._pending
        assert rid is not None and self._seg is None
        rec = self._log[rid]
        req = rec.request
        if self._next_params is not None:
            self._t_base, self._k = t, 0
            self._params = self._next_params
            self._next_params = None
        p = self._params
        stand = self.pose
        frame = Frame(stand[0], stand[1], stand[2])
        if isinstance(req, Stop):
            self._pending = None
            self._activate(rid, t, t_motion=t, ref_pose=stand, target_pose=stand)
            self._end(rid, "finished", t)
            return
        chain_or_arc = bool(self._chain) or (isinstance(req, Translate) and req.is_arc)
        if chain_or_arc or not self._feet_nominal():
            legs = self._legs(rid)
            try:
                pat = StepPattern.from_stand(p, self._left, self._right, self._com, legs)
            except (InfeasibleStep, GaitError) as e:
                self._pending = None
                self._log[rid] = replace(
                    rec, status="failed", t_started=t, t_ended=t, message=str(e)
                )
                return
            self._pending = None
            self._chain = [r for r in self._chain if r not in {g.request_id for g in legs}]
            self._pattern = pat
            seg = pat.next_segment(self._com, t)
            assert seg is not None
            self._enter(seg, t)
            self._refresh_planned(t)
            return
        self._pending = None
        try:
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
                    self._activate(rid, t, t_motion=t, ref_pose=ref, target_pose=tgt)
                    self._end(rid, "finished", t)
                    return
                pat: TranslationPattern | RotationPattern = TranslationPattern(p, frame, dx, dy, T)
                tgt = (*frame.point(pat.target), stand[2])
            else:
                assert isinstance(req, Rotate)
                T = req.step_time or p.turn_step_time
                plan = plan_turn(req.angle, req.center_x, T, p)
                m = 1 if req.angle > 0 else -1
                frame = Frame(stand[0], stand[1], stand[2], m)
                pat = RotationPattern(p, frame, plan, T, req.center_x)
                ref = stand
                tgt = rotate_target(stand, req)
        except (InfeasibleStep, GaitError, ValueError) as e:
            self._log[rid] = replace(rec, status="failed", t_started=t, t_ended=t, message=str(e))
            return
        self._pattern = pat
        self._activate(rid, t, t_motion=t, ref_pose=ref, target_pose=tgt)
        seg = pat.next_segment(self._com, t)
        assert seg is not None
        seg.request_id = rid
        self._seg = seg
        self._refresh_planned(t)

    def _feet_nominal(self) -> bool:
        """True if the standing feet are parallel and 2a apart (the paper's patterns start so)."""
        lf, rf = self._left, self._right
        a = self._params.half_spacing
        want = compose(self.pose, 0.0, -a, 0.0)
        return math.dist(rf[:2], want[:2]) < 1e-9 and abs(lf[2] - rf[2]) < 1e-12

    def _refresh_planned(self, tb: float) -> None:
        pat = self._pattern
        if pat is None:
            self._planned = []
            return
        if isinstance(pat, StepPattern):
            self._planned = pat.planned_footsteps(tb)
            return
        f = pat.frame
        out = []
        for item in pat.planned(tb):
            if len(item) == 3:
                side, pt, tl = item
                yaw = 0.0
            else:
                side, pt, yaw, tl = item
            x, y = f.point(pt)
            out.append(Footstep(f.side(side), x, y, f.yaw + f.m * yaw, tl, False))
        self._planned = out
