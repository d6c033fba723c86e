"""Soccer matches (app/soccer): one robot from midfield scores, four robots cross without
touching, and the runner reports goal_time, ball_touches and ball_distance.

CPU budget: the kinematic checks are the acceptance's 5/5 seeded balls and the 4-robot crossing;
physics plays one seeded ball with the contact checks, the acceptance's 4 of 5 seeded balls, and
4 robots for 6 s. ``playground bench soccer`` plays 10 seeds (its numbers are in README.md).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from app.presets import preset_command
from app.runner import run_scenarios
from app.scenario import list_scenarios, load_scenario
from app.soccer.behaviour import CONCEDE_SIDE, CONCEDE_TIME, HOLD_TOLERANCE, State
from app.soccer.match import Match
from app.soccer.player import FOOTPRINT_RADIUS
from app.soccer.seeds import ball_positions, with_ball
from planner.approach import is_goal
from sim.physics.ball import Rect, contact_normal
from sim.robot.model import SOLE_SIZE

#: The acceptance's seeded balls: the first five of seed 1 (app/soccer/seeds.py).
SEEDED = ball_positions(1, 5)
GOAL_LIMIT = 60.0


def _play(scenario, mode: str) -> Match:
    m = Match(scenario, mode)
    try:
        m.run()
    finally:
        m.close()
    return m


def _assert_scored(m: Match, ball0: tuple[float, float]) -> None:
    met = m.metrics
    assert met.scored and met.scoring_team == "blue", m.events[-5:]
    assert met.goal_time <= GOAL_LIMIT
    assert not met.fell
    ball = m.ball_trail[-1]  # where the match ended
    assert is_goal(m.field, (float(ball[0]), float(ball[1])), m.ball_spec.radius)
    assert met.ball_touches >= 1
    # the ball travelled at least the straight line from its start over the goal line
    assert met.ball_distance >= 0.5 * m.field.length + m.ball_spec.radius - ball0[0] - 1e-6


@pytest.mark.parametrize("k", range(len(SEEDED)))
def test_one_robot_from_midfield_scores_kinematic(k: int) -> None:
    sc = with_ball(load_scenario("soccer_midfield"), SEEDED[k], seed=k + 1)
    _assert_scored(_play(sc, "kinematic"), SEEDED[k])


def _sole_gap(m: Match) -> float:
    """Smallest horizontal gap [m] between the ball and any sole plate (0.16 x 0.08 x 0.015 m,
    bottom at the measured sole height) at the plate's heights; < 0 means the ball is inside."""
    r, zc = m.ball_spec.radius, m.arena.ball_height
    b = m.arena.ball.position
    worst = math.inf
    for p in m.players:
        for f in p.measurement.feet:
            dz = min(max(zc, f[2]), f[2] + SOLE_SIZE[2]) - zc
            if abs(dz) < r:
                d, _ = contact_normal(Rect(f[0], f[1], f[3], *(0.5 * np.array(SOLE_SIZE[:2]))), b)
                worst = min(worst, d - math.sqrt(r * r - dz * dz))
    return worst


@pytest.mark.physics
def test_one_robot_from_midfield_scores_in_physics_without_falling() -> None:
    k = 2  # the seeded ball nearest the goal line: the shortest physics match (~18 s simulated)
    sc = with_ball(load_scenario("soccer_midfield"), SEEDED[k], seed=k + 1)
    m = Match(sc, "physics")
    gaps: list[float] = []
    try:
        m.run(lambda mt: gaps.append(_sole_gap(mt)))
    finally:
        m.close()
    _assert_scored(m, SEEDED[k])
    assert m.metrics.robots[0].touches >= 2  # pushed by the feet through contacts, not teleported
    assert min(gaps) > -3e-3  # never inside a foot (Bullet's contact slop is about a millimetre)


@pytest.mark.physics
def test_one_robot_from_midfield_scores_in_physics_for_four_of_five_seeded_balls() -> None:
    """Issue 14: the robot scores within 60 s of simulated time without falling for >= 4 of the
    5 seeded balls (~35 s of CPU: five matches of 17-45 s simulated at ~7x real time).

    A seed counts when the match ends in a blue goal within the limit and the robot never fell;
    a fall is a miss of that seed, as the issue counts it, not a failure of the whole test. Which
    seed misses is round-off: with every joint target moved by +/-1e-15 or +/-1e-12 rad, the robot
    falls in some runs for k = 1 (the ball behind its start: the longest dribble, 5.4 m) and
    scores in others, while >= 4 of 5 hold in every run (docs/MEASUREMENTS.md, "Round-off and
    the physics tests").
    """
    scored, fell = [], []
    for k, ball in enumerate(SEEDED):
        m = _play(with_ball(load_scenario("soccer_midfield"), ball, seed=k + 1), "physics")
        if m.metrics.fell:
            fell.append(k)
            continue
        ok = m.metrics.scored and m.metrics.scoring_team == "blue"
        if ok and m.metrics.goal_time <= GOAL_LIMIT:
            _assert_scored(m, ball)
            scored.append(k)
    print(f"\nscored without falling: seeds {scored}; fell: seeds {fell}")
    assert len(scored) >= 4, f"scored only seeds {scored} of {len(SEEDED)} (fell: {fell})"


def test_four_robots_cross_without_touching_kinematic() -> None:
    m = _play(load_scenario("soccer_crossing"), "kinematic")
    met = m.metrics
    assert all(p.metrics.reached for p in m.players), [p.state for p in m.players]
    assert met.sole_overlaps == 0
    # never closer than two soles side by side (0.18 m wide): nobody walked through anybody
    assert met.min_robot_distance > 0.25
    for p in m.players:
        assert np.hypot(*(p.pose[:2] - np.array(p.spec.goal[:2]))) < 0.1


@pytest.mark.physics
def test_four_robots_walking_in_one_physics_world_do_not_fall() -> None:
    sc = replace(load_scenario("soccer_crossing"), time_limit=6.0)
    m = _play(sc, "physics")
    assert not m.metrics.fell, m.events
    assert all(p.metrics.distance_walked > 0.3 for p in m.players)


@pytest.mark.physics
def test_a_pushed_players_flag_and_reflexes_reach_the_match_metrics_and_events() -> None:
    """A 3 N s forward push (50 ms at the torso) on robot 0 of the physics crossing: the times
    its loss-of-balance flag rose (watched here tick by tick) and its capture-step reflexes are
    the player's metrics (metrics.json ``robots``) and ``balance``/``reflex`` events."""
    sc = replace(load_scenario("soccer_crossing"), time_limit=3.0)
    m = Match(sc, "physics")
    t_push, rises, was = 1.6, [], False
    try:
        while m.t < 2.6:
            if rises == [] and abs(m.t - t_push) < 1e-9:
                yaw = float(m.players[0].pose[2])
                f = 3.0 / 0.05
                m.arena.robots[0].push(np.array([f * math.cos(yaw), f * math.sin(yaw), 0.0]), 0.05)
            m.tick()
            flag = m.players[0].balance.flag
            if flag and not was:
                rises.append(round(m.t, 6))
            was = flag
        pm = m.players[0].metrics
        print(f"\nflag rose at {rises}, reflexes at {pm.reflexes}")
        assert rises and rises[0] >= t_push and pm.balance_flags == rises
        assert pm.reflexes and pm.reflexes[0] >= t_push
        for kind, times in (("balance", pm.balance_flags), ("reflex", pm.reflexes)):
            seen = [e.t for e in m.events if e.kind == kind and e.message.startswith("robot 0:")]
            assert seen == pytest.approx(times, abs=1e-9)
        robot = m.metrics_dict(1.0)["robots"][0]
        assert robot["balance_flags"] == rises and robot["reflexes"] == pm.reflexes
    finally:
        m.close()


@pytest.mark.physics
@pytest.mark.parametrize("name", [n for n in list_scenarios() if load_scenario(n).soccer])
def test_shipped_match_passes_in_physics_and_never_raises_the_loss_of_balance_flag(
    name, tmp_path
) -> None:
    """Issue 12: every shipped scenario passes with the stabiliser on and its flag stays low —
    the matches too, at their own gait, every robot (the landings that raised it at the 1 cm
    threshold: sim/balance/detector.py)."""
    code = run_scenarios([name], out=tmp_path, mode="physics", workers=1)
    m = json.loads((tmp_path / name / "metrics.json").read_text())
    assert code == 0 and m["success"], m["verdict"]
    assert not m["fell"] and m["falls"] == 0
    assert {r["index"]: r["balance_flags"] for r in m["robots"]} == {
        r["index"]: [] for r in m["robots"]
    }


def test_runner_writes_soccer_metrics(tmp_path) -> None:
    code = run_scenarios(["soccer_midfield"], out=tmp_path, mode="kinematic", workers=1)
    assert code == 0
    m = json.loads((tmp_path / "soccer_midfield" / "metrics.json").read_text())
    assert m["success"] and m["scored"] and m["verdict"].startswith("goal for blue")
    assert 0.0 < m["goal_time"] <= GOAL_LIMIT
    assert m["ball_touches"] >= 1 and m["ball_distance"] > 3.0
    assert m["robots"][0]["ball_touches"] == m["ball_touches"]
    for f in ("trajectory.csv", "events.log", "field.png"):
        assert (tmp_path / "soccer_midfield" / f).stat().st_size > 0


@pytest.mark.physics
def test_physics_players_walk_with_the_balance_room() -> None:
    """Each robot of a physics match runs the session's balance room between its engine and the
    arena (the scenario's [balance] gains: the stabiliser and the capture-step reflex);
    ``stabilise=False`` and kinematic matches walk the engine's samples unchanged."""
    sc = replace(load_scenario("soccer_crossing"), time_limit=1.0)
    m = Match(sc, "physics")
    try:
        assert all(p.balance is not None for p in m.players)
        assert all(p.balance.stabiliser.gains == sc.balance for p in m.players)
        m.run()
        # every robot was estimated from its measurements, tick by tick
        assert all(p.balance.state is not None for p in m.players)
    finally:
        m.close()
    for match in (Match(sc, "physics", stabilise=False), Match(sc, "kinematic")):
        try:
            # open loop: estimate and flag only in physics, nothing in kinematic mode
            assert all(
                (p.balance is None) if match.mode == "kinematic" else (p.balance.stabiliser is None)
                for p in match.players
            )
            match.tick()
            # the arena is given the engine's own samples
            assert all(p.next_sample() is p.gait_sample for p in match.players)
        finally:
            match.close()


def _two_robots(tmp_path, ball: tuple[float, float], red_role: str = "player", red_x: float = 0.3):
    """A kinematic SPL match for 20 s: blue at the origin facing +x, red ``red_x`` ahead facing
    it (0.3 m: the least start distance), the ball at ``ball``."""
    path = tmp_path / "two_robots.toml"
    path.write_text(
        f"""
name = "two_robots"
description = "blue and red 0.3 m apart, facing each other"
mode = "kinematic"
time_limit = 20.0

[field]
kind = "spl"

[ball]
x = {ball[0]}
y = {ball[1]}

[[robots]]
team = "blue"
x = 0.0
y = 0.0
yaw_deg = 0.0

[[robots]]
team = "red"
x = {red_x}
y = 0.0
yaw_deg = 180.0
role = "{red_role}"

[success]
expect = "goal"
""",
        encoding="utf-8",
    )
    return load_scenario(path)


def test_two_attackers_pressed_together_step_clear_and_play_on(tmp_path) -> None:
    """Two opposing attackers 0.3 m apart, each inside the other's planning disc, the ball at
    the ball keep-out from both: neither can plan from where it stands. Each steps clear of the
    other (not of the ball, which it already keeps out of) and the match goes on: the ball is
    touched. Before, both backed off from the ball (a step of 0 m) and stood facing each
    other to the time limit (seen in physics with the ``fast`` preset's 2v2)."""
    m = _play(_two_robots(tmp_path, (0.15, 0.4136)), "kinematic")  # 0.44 m from both
    d = np.hypot(*(m.players[0].pose[:2] - m.players[1].pose[:2]))
    print(f"\nend {m.t:.1f} s, touches {m.metrics.ball_touches}, robots {d:.2f} m apart")
    assert m.metrics.ball_touches >= 1, m.events[-6:]
    assert sum(p.metrics.distance_walked for p in m.players) > 1.0


@pytest.mark.parametrize(("red_x", "ball_y"), [(1.2, 0.0), (1.2, 0.05), (1.0, -0.1), (1.6, 0.1)])
def test_two_attackers_meeting_head_on_at_the_ball_never_touch(tmp_path, red_x, ball_y) -> None:
    """The two attackers start facing each other with the ball half way between them, so they
    meet head on at it. The duel rule makes the one farther from the ball concede: it steps
    sideways off the winner's line through the ball and keeps out for a while. Over 40 s their
    soles never overlap and their centres stay two footprint radii apart (soles side by side
    fit in one), and the ball is played on. Before, they pushed into each other at the ball:
    their centres came 0.20, 0.10, 0.22 and 0.15 m close, in the second and fourth start their
    soles overlapped (for 150 and 21 ticks) and neither scored in 40 s."""
    sc = replace(_two_robots(tmp_path, (0.5 * red_x, ball_y), red_x=red_x), time_limit=40.0)
    m = Match(sc, "kinematic")
    lateral: list[float] = []  # the conceding robot's distance from the winner's line
    rule = m._duel_rule

    def watched() -> set[int]:
        out = rule()
        for b in m.behaviours:
            if b.conceding(m.t) and not b.player.walking:
                w = m.players[b.winner].pose[:2]
                u = np.asarray(m.ball_rest()) - w
                d = b.player.pose[:2] - w
                lateral.append(abs(float(u[0] * d[1] - u[1] * d[0])) / float(np.hypot(*u)))
        return out

    m._duel_rule = watched
    try:
        m.run()
    finally:
        m.close()
    met = m.metrics
    concessions = [e for e in m.events if "concedes the ball" in e.message]
    end = f"goal {met.scoring_team} at {met.goal_time:.1f} s" if met.scored else "no goal"
    print(
        f"\n{len(concessions)} concessions, least gap {met.min_robot_distance:.3f} m, off the "
        f"line up to {max(lateral, default=0.0):.2f} m, ball {met.ball_distance:.1f} m, {end}"
    )
    assert concessions, m.events[-6:]
    assert met.sole_overlaps == 0
    assert met.min_robot_distance >= 2.0 * FOOTPRINT_RADIUS
    # the conceding robot stood off the winner's line by CONCEDE_SIDE (within the hold tolerance)
    assert max(lateral) >= CONCEDE_SIDE - HOLD_TOLERANCE[0]
    assert met.ball_distance >= 1.0


def test_a_ball_moved_by_hand_ends_a_conceded_duel(tmp_path) -> None:
    """A duel is for the ball where it was: once the user puts the ball elsewhere, the robot
    that conceded it goes for the ball at once (the next tick decides, not 4 s later), and
    may dribble it (the concession's block is lifted too)."""
    m = Match(_two_robots(tmp_path, (0.6, 0.0), red_x=1.2), "kinematic")
    try:
        while not any(b.conceding(m.t) for b in m.behaviours) and m.t < 20.0:
            m.tick()
        loser = next(b for b in m.behaviours if b.conceding(m.t))
        assert loser.state is State.CONCEDE
        t_conceded = m.t
        m.arena.place_ball((-2.0, 1.5))
        m.ball_moved()
        m.tick()
        assert not loser.conceding(m.t) and loser.state is not State.CONCEDE
        assert loser.blocked_until < m.t
        assert m.t - t_conceded < CONCEDE_TIME
    finally:
        m.close()


def test_seeded_2v2s_never_touch_soles_kinematic() -> None:
    """The 2v2 with six other balls (``ball_positions(3, 6)``, planner seeds 1–6) at the ``fast``
    and ``paper`` presets, kinematic, where nothing physical keeps robots apart: no two robots'
    soles ever overlap, and at least 10 of the 12 matches score within the scenario's 90 s
    (contested matches may not). Before the duel rule all 12 scored, but the soles overlapped in
    two of them (28 and 18 ticks: the attackers pushing into each other at the ball); now 11 of
    12 score, none touching."""
    scored, touching = 0, {}
    for preset in ("fast", "paper"):
        ch = preset_command(preset)
        base = replace(load_scenario("soccer_2v2"), gait=ch.params, balance=ch.balance)
        for k, ball in enumerate(ball_positions(3, 6)):
            m = _play(with_ball(base, ball, seed=k + 1), "kinematic")
            scored += m.metrics.scored
            if m.metrics.sole_overlaps:
                touching[(preset, k)] = m.metrics.sole_overlaps
    print(f"\n{scored} of 12 scored; soles touching {touching}")
    assert touching == {}
    assert scored >= 10


def test_a_robot_stepping_clear_of_a_standing_one_is_not_stopped_by_it(tmp_path) -> None:
    """The attacker stands inside the static defender's planning disc, facing it, the ball
    behind it: it steps clear straight back, and later walks round the defender, with the
    defender ahead within the yield rule's standing distance. Walking away from it, it is
    never stopped by it (before: 29 stops in the same 20 s, each halting a walk that was
    taking it away from the defender), and it plays the ball."""
    m = Match(_two_robots(tmp_path, (-0.8, 0.3), red_role="static"), "kinematic")
    attacker, stops = m.players[0], []
    halt = attacker.stop
    attacker.stop = lambda: (stops.append(m.t), halt())
    try:
        m.run()
    finally:
        m.close()
    assert stops == []
    assert m.metrics.ball_touches >= 1, m.events[-6:]


@pytest.mark.physics
def test_four_robots_cross_in_physics_with_the_paper_gait_without_touching() -> None:
    """The ``paper`` preset's slow steps in physics: blue robot 0 came from the side at red robot
    1, which had it 85° off its heading (outside its yield cone) and walked on, and their soles
    touched in two ticks (the only failing run of every shipped scenario with every preset).
    Robot 1 now stops for a routing robot of higher priority that walks at it (match.py, yield
    rule), and all four reach their goals without touching."""
    ch = preset_command("paper")
    sc = replace(load_scenario("soccer_crossing"), gait=ch.params, balance=ch.balance)
    m = _play(sc, "physics")
    met = m.metrics
    assert met.sole_overlaps == 0, met.min_robot_distance
    assert not met.fell
    assert all(p.metrics.reached for p in m.players), [p.state for p in m.players]


def test_a_robot_walked_round_by_one_of_higher_priority_is_not_held_up(tmp_path) -> None:
    """Blue starts 0.31 m from red's side with red 38° off its heading, the two routes
    diverging. Red stops only while blue closes in on it: stopped whenever blue merely had it
    in its heading, red stood for most of 30 s and did not reach its goal."""
    path = tmp_path / "side.toml"
    path.write_text(
        """
name = "side_approach"
description = "blue walks past red's side"
mode = "kinematic"
time_limit = 30.0

[field]
kind = "spl"

[ball]
x = -3.0
y = 2.5

[[robots]]
team = "blue"
x = 0.93
y = 0.29
yaw_deg = -30.0
goal_x = 2.66
goal_y = -0.71
goal_yaw_deg = -30.0

[[robots]]
team = "red"
x = 1.05
y = 0.0
yaw_deg = 23.0
goal_x = 2.89
goal_y = 0.78
goal_yaw_deg = 23.0
""",
        encoding="utf-8",
    )
    m = _play(load_scenario(path), "kinematic")
    assert all(p.metrics.reached for p in m.players), [p.state for p in m.players]
    assert m.t < 20.0
    assert m.metrics.sole_overlaps == 0
