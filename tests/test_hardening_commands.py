"""Any sequence of user commands, hostile values included, leaves the session running: random
command sequences (fixed seeds, so a failure replays) against a real physics session, ticked
between commands as the server's loop would. No exception may leave ``tick`` and no
``internal error`` event may appear; bad values are refused by name ("error" events)."""

from __future__ import annotations

import math
import random
from dataclasses import replace

import pytest

from app import commands as C
from app.scenario import load_scenario
from app.session import Session
from app.soccer.live import SoccerSession
from sim.gait.params import GaitParams

SCENARIOS = ["cross_field", "slalom", "tour", "narrow_gap", "paper_fig4_turn40", "soccer_2v2"]
HOSTILE = [1e300, -1e300, 1e-300, math.nan, math.inf, 0.0]


def _command(r: random.Random) -> object:
    def v(lo: float, hi: float) -> float:
        return r.choice(HOSTILE) if r.random() < 0.15 else r.uniform(lo, hi)

    match r.randrange(17):
        case 0:
            return C.SetTarget(v(-14, 14), v(-9, 9), v(-3, 3))
        case 1:
            return C.MoveObstacle(r.randrange(-2, 30), v(-14, 14), v(-9, 9), radius=r.choice(
                [None, 0.1, 0.5, 1e300]))  # fmt: skip
        case 2:
            return C.AddObstacle(v(-14, 14), v(-9, 9), r.choice([0.1, 0.3, 1e-300]))
        case 3:
            return C.RemoveObstacle(r.randrange(-2, 30))
        case 4:
            return C.SetGait(replace(GaitParams(), step_time=r.choice([0.2, 0.24, 0.3])))
        case 5:
            return C.SetPlanner(name=r.choice(["RRTConnect", "RRT*", "nope", None]),
                                time_limit=r.choice([None, 0.05, 0.1, 1e300]))  # fmt: skip
        case 6:
            return C.ReplanNow()
        case 7 | 8:
            return r.choice([C.Play(), C.Play(), C.Pause(), C.StepOnce()])
        case 9:
            return C.Reset()
        case 10:
            return C.SetSpeed(r.choice([0.25, 1.0, 8.0, 1e300, -1.0, math.nan]))
        case 11:
            return C.SetMode(r.choice(["kinematic", "physics", "nope"]))
        case 12:
            return C.LoadScenario(r.choice([*SCENARIOS, "nosuch"]))
        case 13 | 14:
            return C.Push(v(-80, 80), v(-80, 80), r.choice([0.05, 0.1, 1e-300, 5.0]))
        case 15:
            return C.SetBalance(r.random() < 0.7)
        case _:
            return C.SelectRobot(r.randrange(-1, 5))


@pytest.mark.physics
@pytest.mark.parametrize(
    ("scenario", "seed"), [("cross_field", 1), ("cross_field", 2), ("cross_field", 3),
                           ("soccer_2v2", 4)],
)  # fmt: skip
def test_random_commands_never_stop_the_session(scenario: str, seed: int) -> None:
    """The one-robot session, and the soccer session (4 robots in one world) that the server
    switches to for a match."""
    r = random.Random(seed)
    sc = load_scenario(scenario).with_mode("physics")
    s = SoccerSession(sc) if sc.soccer is not None else Session(sc, planning="sync")
    try:
        s.submit(C.Play())
        walked = 0.0
        for _ in range(150):
            cmd = _command(r)
            s.submit(cmd)
            if isinstance(cmd, (C.Reset, C.LoadScenario, C.SetMode)):
                s.submit(C.Play())  # they leave the session paused: keep it walking
            for _ in range(r.choice([1, 2, 5, 25, 50])):
                t0 = s.snapshot().t
                s.tick()  # raises if a command broke the session
                walked += max(0.0, s.snapshot().t - t0)
        s.submit(C.Play())
        for _ in range(10):
            s.tick()
        events = list(s.snapshot().events)
        assert not [e for e in events if "internal error" in e.message], events[-5:]
        assert math.isfinite(float(s.snapshot().pose[0]))
        assert walked > 20.0  # simulated seconds: the commands met a walking robot
    finally:
        s.stop()
