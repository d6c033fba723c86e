"""Re-entrance rules of the walking engine: what a waiting request does to the running pattern.

At every primitive boundary (and, for a cut, at any sample of a double-support phase) the engine
(sim/gait/engine.py) asks these functions whether the newest request (``RequestLog.pending``) or
the chain (``RequestLog.chain``) takes over now. The rules are LIP_MATH §5 (same-nature re-plan,
otherwise halt with parallel feet and start from STAND) and, with ``direct``, the direct
connections and cuts of sim/gait/stepping.py section 4. The functions only read the engine's
stance (:class:`Stance`) and update the request log and the running pattern's own re-plan/halt
state; a new pattern they build is returned for the engine to run (None: keep the running one).
"""

from __future__ import annotations

from dataclasses import dataclass

from sim.gait.errors import GaitError, InfeasibleStep
from sim.gait.frames import Pose, compose
from sim.gait.params import GaitParams
from sim.gait.pattern import ComState, WalkPattern
from sim.gait.requestlog import RequestLog, RequestStatus
from sim.gait.requests import Stop, Translate
from sim.gait.rotation import RotationPattern
from sim.gait.segments import Segment
from sim.gait.stepping import Leg, StepPattern, fit_start_shift
from sim.gait.translation import TranslationPattern
from sim.gait.types import PRE_STEPS
from sim.sides import Side


@dataclass(frozen=True)
class Stance:
    """The engine's landed feet (x, y, yaw) and COM (x, y, vx, vy), field frame, with its gait."""

    params: GaitParams
    left: Pose
    right: Pose
    com: ComState


def support_next(seg: Segment) -> Side | None:
    """The foot that supports the next primitive if a foot has just landed at the end of ``seg``
    (or its pre-step ended); None at other boundaries."""
    if seg.swing is not None and seg._lift:
        return seg.swing
    if seg.phase in PRE_STEPS:
        return seg.support.side.other
    return None


def remaining_legs(book: RequestLog, pat: WalkPattern | None) -> list[Leg]:
    """The running request (its remaining motion to its target) and, in a step pattern, the legs
    after it that have not started, as the head of a new chain."""
    rid = book.active
    if rid is None:
        return []
    if isinstance(pat, StepPattern):
        legs = pat.legs
        ids = [g.request_id for g in legs]
        return legs[ids.index(rid) :] if rid in ids else []
    target = book[rid].target_pose
    return [] if target is None else [Leg(rid, Translate(0.0), target)]


def connect(
    book: RequestLog, stance: Stance, pat: WalkPattern | None, seg: Segment
) -> StepPattern | None:
    """The direct connection at the boundary that ends ``seg`` (stepping.py section 4), or None
    when the rules or the connection's stability check say no (the reason goes to the log)."""
    sup = support_next(seg)
    if sup is None or pat is None:
        return None
    replace_rid = book.pending
    if replace_rid is not None:
        legs = book.legs(replace_rid)
        if not legs:  # Stop: halting is the paper's (or the step pattern's) business
            return None
    else:
        if isinstance(pat, RotationPattern) and not pat.halting:
            return None  # chain after the turn's own cruise: connect once it closes
        if isinstance(pat, TranslationPattern) and not (pat.can_replan() or pat.halting):
            return None
        more = book.legs(None)
        if not more:
            return None  # the chain goes on after a Stop: nothing to connect now
        legs = remaining_legs(book, pat) + more
    try:
        new = StepPattern.from_stance(
            stance.params,
            left=stance.left,
            right=stance.right,
            support=sup,
            state=stance.com,
            legs=legs,
        )  # type: ignore[arg-type]
    except (InfeasibleStep, GaitError) as e:
        for g in legs:
            if g.request_id != book.active:
                book.note(g.request_id, f"{e}; falling back to the halt")
        return None
    if replace_rid is not None:
        book.pending = None
        book.note(replace_rid, new.message)
    book.drop_from_chain(legs)
    return new


def wants_cut(book: RequestLog, seg: Segment, pat: WalkPattern | None, t_now: float) -> bool:
    """Cut the double-support phase ``seg`` at ``t_now`` [s] for a waiting request (stepping.py
    section 4)."""
    if seg.swing is not None or t_now >= seg.t_end - 1e-9 or t_now <= seg.t0 + 1e-9:
        return False
    if seg.phase in PRE_STEPS and book.pending is None:
        return False
    if book.pending is not None:
        return not isinstance(book[book.pending].request, Stop)
    return bool(book.chain) and pat is not None and pat.halting


def plan_cut(book: RequestLog, stance: Stance) -> tuple[StepPattern, list[Leg]] | None:
    """The walk from double support that a cut starts, with the legs it walks; None if there is
    nothing to walk or the start is infeasible (the reason goes to the log)."""
    legs = book.legs(book.pending)
    if not legs:
        return None
    try:
        new = StepPattern.from_stand(stance.params, stance.left, stance.right, stance.com, legs)
    except (InfeasibleStep, GaitError) as e:
        book.note(legs[0].request_id, f"{e}; waiting for the next boundary")
        return None
    fit_start_shift(new, stance.com)
    return new, legs


def consider_pending(
    book: RequestLog,
    stance: Stance,
    pat: WalkPattern | None,
    ended: Segment,
    tb: float,
    *,
    direct: bool,
    pose: Pose,
    halt_ramp: bool = True,
) -> StepPattern | None:
    """Apply the newest request (or the chain) at the boundary ``tb`` [s] that ends ``ended`` if
    the rules allow (LIP_MATH §5): re-plan a same-nature translation, connect directly, or start
    the running pattern's halt (half a step on where the cruise needs it, unless not
    ``halt_ramp``). ``pose``: the robot's ground pose now. Returns the pattern of a direct
    connection (None: the running pattern goes on, maybe re-planned or halting)."""
    if pat is None:
        return None
    rid = book.pending
    if rid is not None:
        rec = book[rid]
        req = rec.request
        straight = isinstance(req, Translate) and not req.is_arc
        if straight and isinstance(pat, TranslationPattern) and not book.chain:
            if not pat.can_replan():
                return connect(book, stance, pat, ended) if direct else None
            ref = rec.ref_pose or pose
            target = compose(ref, req.forward, req.sideways, 0.0)
            pat.replan(pat.frame.to_local(target[:2]), req.step_time)
            tgt = pat.frame.point(pat.target)
            book.pending = None
            book.activate(rid, tb, t_motion=tb, ref_pose=ref, target_pose=(*tgt, pat.frame.yaw))
            return None
    elif not book.chain:
        return None
    may_connect = direct or rid is None or isinstance(pat, StepPattern)
    if may_connect:
        new = connect(book, stance, pat, ended)
        if new is not None:
            return new
    if rid is None:
        return None  # a chain waits for the running request to end (or connect later)
    rec = book[rid]
    # cross nature, a turn, or Stop: halt with parallel feet, then start from STAND
    if pat.halting:
        if rec.status != RequestStatus.ACTIVE:
            book.activate(rid, tb, via_halt=True)
        return None
    if isinstance(pat, StepPattern):
        if pat.can_halt():
            book.note(rid, pat.halt(stance.com, rid, ramp=halt_ramp))
            book.activate(rid, tb, via_halt=True)
    elif isinstance(pat, TranslationPattern) and pat.can_replan():
        pat.replan(None, ramp=halt_ramp)
        book.activate(rid, tb, via_halt=True)
    elif isinstance(pat, RotationPattern) and pat.can_halt():
        pat.halt()
        book.activate(rid, tb, via_halt=True)
    return None
