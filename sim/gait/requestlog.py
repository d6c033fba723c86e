"""Bookkeeping of a walking engine's requests: ids, records, the pending request and the chain.

The engine (sim/gait/engine.py) decides *when* a request starts, connects, halts or ends; this
module only records it. A request id is issued once (1, 2, …); its :class:`RequestRecord` moves
'pending' → 'active' → 'finished' | 'superseded' | 'failed'. At most one request is active (the
one the engine acts on), at most one is pending (the newest ``request()``, not started as its own
pattern yet) and the chain holds the ``follow()`` requests not handed to a pattern yet, in order.
Ended records beyond the log's limit are forgotten oldest first (a long session stays flat).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from enum import StrEnum

from sim.gait.frames import Pose, compose, wrap_angle
from sim.gait.requests import Stop, Translate, WalkRequest
from sim.gait.stepping import Leg


class RequestStatus(StrEnum):
    """Life of a walk request: PENDING → ACTIVE → FINISHED | SUPERSEDED | FAILED."""

    PENDING = "pending"
    ACTIVE = "active"
    FINISHED = "finished"
    SUPERSEDED = "superseded"
    FAILED = "failed"


#: Statuses of a request that has not ended yet.
OPEN_STATUSES: frozenset[RequestStatus] = frozenset({RequestStatus.PENDING, RequestStatus.ACTIVE})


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
    status: RequestStatus = RequestStatus.PENDING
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


class RequestLog:
    """The records of one engine's requests and which of them is active, pending or chained.

    ``clock()`` is the engine time [s] and ``pose()`` the robot's ground pose (field frame) at the
    last sample: a record that ends without an explicit time ends now, at the pose of now.
    ``limit``: ended records kept at most (older ones are dropped, live ones never).
    """

    def __init__(self, clock: Callable[[], float], pose: Callable[[], Pose], limit: int) -> None:
        self._clock, self._pose, self._limit = clock, pose, limit
        self.records: dict[int, RequestRecord] = {}
        self._next_id = 1
        self.active: int | None = None
        self.pending: int | None = None
        self.chain: list[int] = []

    def __getitem__(self, rid: int) -> RequestRecord:
        return self.records[rid]

    def __contains__(self, rid: object) -> bool:
        return rid in self.records

    def get(self, rid: int) -> RequestRecord | None:
        return self.records.get(rid)

    def add(self, req: WalkRequest, ref: Pose | None = None) -> int:
        """A new 'pending' record issued now (relative to ``ref`` if given); returns its id."""
        rid = self._next_id
        self._next_id += 1
        self.records[rid] = RequestRecord(rid, req, self._clock(), ref_pose=ref)
        self.trim()
        return rid

    def open_twin(self, req: WalkRequest, ref: Pose | None) -> int | None:
        """The request the engine is about to act on (pending, else active) if it equals ``req``
        relative to the same ``ref`` (to 1e-9): issuing it again changes nothing, so it goes
        on. Replacing it restarted a walk's start (a waiting request cuts the pre-step), and a
        caller re-issuing its walk every 0.32 s never landed a foot (soccer, app/soccer)."""
        rid = self.pending if self.pending is not None else self.active
        rec = self.records.get(rid) if rid is not None else None
        if rec is None or rec.status not in OPEN_STATUSES or rec.request != req:
            return None
        if (ref is None) != (rec.ref_pose is None):
            return None
        if ref is not None and (
            math.dist(ref[:2], rec.ref_pose[:2]) + abs(wrap_angle(ref[2] - rec.ref_pose[2])) > 1e-9
        ):
            return None
        return rid

    def trim(self) -> None:
        """Forget the oldest ended requests beyond the limit (a long session stays flat)."""
        log = self.records
        if len(log) <= self._limit:
            return
        live = {self.active, self.pending, *self.chain}
        for rid in list(log)[: len(log) - self._limit]:
            if rid not in live and log[rid].status not in OPEN_STATUSES:
                del log[rid]

    def end(self, rid: int, status: RequestStatus, t: float | None = None) -> None:
        """Close ``rid`` with ``status`` at time ``t`` (default now) and the pose of now."""
        rec = self.records[rid]
        self.records[rid] = replace(
            rec, status=status, t_ended=self._clock() if t is None else t, end_pose=self._pose()
        )
        if self.active == rid:
            self.active = None
        self.trim()

    def fail(self, rid: int, t: float, message: str) -> None:
        """``rid`` could not be walked: it starts and ends at ``t`` [s] with ``message``."""
        rec = self.records[rid]
        self.records[rid] = replace(
            rec, status=RequestStatus.FAILED, t_started=t, t_ended=t, message=message
        )

    def note(self, rid: int, message: str) -> None:
        """Append ``message`` (if any) to the record's message."""
        if message:
            rec = self.records[rid]
            msg = f"{rec.message}; {message}" if rec.message else message
            self.records[rid] = replace(rec, message=msg)

    def activate(self, rid: int, t: float, **kw: object) -> None:
        """Make ``rid`` the active request at ``t`` [s] (the previous one is superseded);
        ``kw`` sets record fields (t_motion, ref_pose, target_pose, via_halt)."""
        if self.active is not None and self.active != rid:
            self.end(self.active, RequestStatus.SUPERSEDED, t)
        rec = self.records[rid]
        upd = {"status": RequestStatus.ACTIVE, **kw}
        if rec.t_started is None:
            upd["t_started"] = t
        self.records[rid] = replace(rec, **upd)
        self.active = rid

    def finish_at_rest(self, rid: int, t: float, pose: Pose) -> None:
        """``rid`` has nothing to walk (a Stop, a zero move): it starts and ends at ``t``."""
        self.activate(rid, t, t_motion=t, ref_pose=pose, target_pose=pose)
        self.end(rid, RequestStatus.FINISHED, t)

    def walk_ended(self, t: float, pose: Pose) -> None:
        """The walk came to rest at ``t`` [s], ``pose``: the active request is finished, the next
        one (pending, else the first chained) waits; a ``Stop`` there starts and ends now."""
        if self.active is not None and self.active != self.pending:
            self.end(self.active, RequestStatus.FINISHED, t)
        while self.pending is None and self.chain:
            self.pending = self.chain.pop(0)
        if self.pending is not None and isinstance(self[self.pending].request, Stop):
            self.finish_at_rest(self.pending, t, pose)
            self.pending = None
            if self.chain:
                self.pending = self.chain.pop(0)

    def enter_leg(self, legs: list[Leg], rid: int, tb: float) -> None:
        """A step pattern's segment of request ``rid`` starts at ``tb`` [s]: ``rid`` becomes (or
        stays) active, its own motion starting now unless the segment is a halt's; ``legs``
        before it that walk nothing (a zero translation) start and end here too."""
        if rid != self.active:
            if self.active is not None:
                self.end(self.active, RequestStatus.FINISHED, tb)
            ids = [g.request_id for g in legs]
            for g in legs[: ids.index(rid)] if rid in ids else []:
                rec = self.records.get(g.request_id)
                if rec is not None and rec.status == RequestStatus.PENDING:
                    self.activate(g.request_id, tb, t_motion=tb, target_pose=g.target)
                    self.end(g.request_id, RequestStatus.FINISHED, tb)
            leg = next((g for g in legs if g.request_id == rid), None)
            kw: dict = {}
            if leg is not None and not leg.halt:
                ref = self.records[rid].ref_pose or leg.origin or self._pose()
                kw = {"t_motion": tb, "ref_pose": ref, "target_pose": leg.target}
            self.activate(rid, tb, **kw)
        else:
            leg = next((g for g in legs if g.request_id == rid), None)
            if leg is not None and not leg.halt and self.records[rid].t_motion is None:
                # it was active through a halt: its own motion starts now
                ref = self.records[rid].ref_pose or leg.origin or self._pose()
                self.activate(rid, tb, t_motion=tb, ref_pose=ref, target_pose=leg.target)

    def legs(self, rid: int | None) -> list[Leg]:
        """The request ``rid`` (if any) then the chain, as legs of a step pattern, up to the
        first ``Stop`` (which ends the walk there)."""
        legs = []
        for r in ([rid] if rid is not None else []) + self.chain:
            req = self.records[r].request
            if isinstance(req, Stop):
                break
            tgt = None
            ref = self.records[r].ref_pose
            if isinstance(req, Translate) and ref is not None:
                tgt = compose(ref, req.forward, req.sideways, req.turn)
            legs.append(Leg(r, req, tgt))
        return legs

    def drop_from_chain(self, legs: list[Leg]) -> None:
        """Remove the requests now walked by ``legs`` from the chain."""
        used = {g.request_id for g in legs}
        self.chain = [r for r in self.chain if r not in used]
