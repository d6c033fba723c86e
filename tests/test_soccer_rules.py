"""Soccer match rules found wanting by an audit: a player that cannot plan any stand-off says so
(once), an own goal is no success, the ball put back after going out lands clear of the robots,
and the reported numbers are rounded like the rest (kinematic matches of a few seconds)."""

from __future__ import annotations

from app.scenario import parse_scenario
from app.soccer.behaviour import NO_STANDOFF
from app.soccer.match import Match
from app.telemetry import EventKind


def _match_text(ball, robots, extra: str = "", time_limit: float = 3.0) -> str:
    """A kinematic SPL match: the ball, robots as (team, x, y[, extra keys]), then ``extra``."""
    text = (
        f'name = "rules"\nmode = "kinematic"\ntime_limit = {time_limit}\n\n'
        f'[field]\nkind = "spl"\n\n[ball]\nx = {ball[0]}\ny = {ball[1]}\n\n'
    )
    for team, x, y, *keys in robots:
        text += f'[[robots]]\nteam = "{team}"\nx = {x}\ny = {y}\n' + "".join(keys) + "\n"
    return text + extra


def _played(text: str) -> Match:
    m = Match(parse_scenario(text, "rules.toml"))
    try:
        m.run()
    finally:
        m.close()
    return m


def test_a_player_that_cannot_plan_any_stand_off_logs_one_error() -> None:
    """A box just behind the ball (ball and robot clear of it, so the file loads) covers every
    stand-off: the attacker stood for the whole match and events.log said nothing (each failed
    stand-off cleared the error). Now one error event, not one per decision."""
    box = '[[obstacles]]\nkind = "box"\nx = 0.55\ny = 0.0\nsize_x = 0.6\nsize_y = 1.2\n'
    m = _played(_match_text((1.0, 0.0), [("blue", -1.0, 0.0)], box))
    errors = [e.message for e in m.events if e.kind == EventKind.ERROR]
    assert errors == [NO_STANDOFF.format(index=0)]
