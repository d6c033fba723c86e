"""``playground bench drag``: drag latency of latest-wins planning (issue 15).

A browser drag sends the target at 20 Hz (``app.ui.handlers`` throttle). Here a session runs its
own real-time loop (``Session.start``, as under the server), kinematic mode, paused, on
``cross_field``; for each planner, ``reps`` drags of 1 s (20 re-targets, 50 ms apart, along a
seeded random direction near the scenario's goal) are made, each after the previous drag's plans
settled. Latency is measured with the session's clock (``time.monotonic``, the planner client's
``accepted`` log): from the release (the last re-target submitted) to the first plan of the
released target handed to the session (``first``: the preview stage of an optimising planner)
and to its full-budget plan (``final``). Goal: final p95 ≤ budget + 100 ms. Also counted: any
accepted plan older than one accepted before it (must be 0).
"""

from __future__ import annotations

import math
import random
import time

import numpy as np

from app import commands as C
from app.pacing import wait_for
from app.planning import PlanningMode, PlanStage
from app.scenario import load_scenario
from app.session import Session
from planner import PlannerName
from sim.physics.world import Mode

#: The planners the drag bench measures.
DRAG_PLANNERS = (PlannerName.RRT_STAR, PlannerName.BIT_STAR, PlannerName.RRT_CONNECT)
DRAG_RATE = 20.0  # Hz
DRAG_SECONDS = 1.0
SETTLE_TIMEOUT = 30.0
#: [s] between looks at the session while timing a drag's plan
POLL = 0.005


def _drag(s: Session, rng: random.Random, x0: float, y0: float) -> tuple[float, float, bool]:
    """One drag; returns (first, final) latency [s] (nan: never) and whether it ended where the
    released target is."""
    client = s.planner_client
    a = rng.uniform(-math.pi, math.pi)
    n = int(DRAG_RATE * DRAG_SECONDS)
    pts = [(x0 + 0.05 * k * math.cos(a), y0 + 0.05 * k * math.sin(a)) for k in range(1, n + 1)]
    for x, y in pts:
        s.submit(C.SetTarget(x, y, a))
        time.sleep(1.0 / DRAG_RATE)
    release = time.monotonic() - 1.0 / DRAG_RATE  # the last re-target went out one period ago
    wait_for(s.commands_applied, 1.0, period=POLL)
    with s.lock:
        number = client.newest

    def final_in() -> bool:
        return any((n_, st) == (number, PlanStage.FINAL) for n_, st, _ in client.accepted)

    wait_for(final_in, SETTLE_TIMEOUT, period=POLL)
    times = {stage: t for n_, stage, t in client.accepted if n_ == number}
    first = min(times.values(), default=math.nan) - release
    final = times.get(PlanStage.FINAL, math.nan) - release
    with s.lock:  # the accepted log is written in the tick that installs the plan
        path = s.plan_path
    ends = path is not None and bool(np.allclose(path.waypoints[-1][:2], pts[-1], atol=1e-9))
    wait_for(lambda: not client.busy, SETTLE_TIMEOUT, period=POLL)
    return first, final, ends


def bench_drag(reps: int = 10, budget: float = 0.3, seed: int = 15) -> None:
    """The table of the module docstring; one session per planner (its worker warmed first)."""
    print(f"\n== drag: release -> plan of the released target, {reps} drags of 1 s at 20 Hz,")
    print(f"   budget {budget:g} s, cross_field, session clock; goal: final p95 <= budget+0.1 s ==")
    print(
        f"{'planner':11s} {'first p50':>9s} {'p95':>6s} {'final p50':>9s} {'p95':>6s} "
        f"{'at target':>9s} {'stale':>5s} {'goal':>5s}"
    )
    sc = load_scenario("cross_field").with_mode(Mode.KINEMATIC)
    g = sc.goals[0]
    for name in DRAG_PLANNERS:
        rng = random.Random(seed)
        s = Session(sc, planning=PlanningMode.ASYNC)
        s.start()  # the session's own real-time loop, as under the server
        try:
            # the planning worker warm
            wait_for(lambda s=s: s.plan_path is not None, SETTLE_TIMEOUT, period=POLL)
            s.submit(C.SetPlanner(name=name, time_limit=budget))
            firsts, finals, ends = [], [], 0
            for _ in range(reps):
                s.submit(C.SetTarget(g.x, g.y, g.yaw))
                wait_for(lambda s=s: not s.planner_client.busy, SETTLE_TIMEOUT, period=POLL)
                first, final, ok = _drag(s, rng, g.x - 0.5, g.y)
                firsts.append(first)
                finals.append(final)
                ends += ok
            keys = [(n, st is PlanStage.FINAL) for n, st, _t in s.planner_client.accepted]
            stale = sum(1 for a, b in zip(keys, keys[1:], strict=False) if b <= a)
        finally:
            s.stop()
        f, F = np.array(firsts), np.array(finals)
        p95 = float(np.nanpercentile(F, 95)) if np.isfinite(F).any() else math.nan
        ok = "ok" if p95 <= budget + 0.1 and np.isfinite(F).all() and stale == 0 else "MISS"
        print(
            f"{name:11s} {np.nanmedian(f):9.3f} {np.nanpercentile(f, 95):6.3f} "
            f"{np.nanmedian(F):9.3f} {p95:6.3f} {ends:5d}/{reps:<3d} {stale:5d} {ok:>5s}"
        )
