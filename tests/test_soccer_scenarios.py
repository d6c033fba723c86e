"""Soccer scenario keys ([ball], [[robots]], expect = "goal"): the shipped files load, and bad
input names the file, the line and the key."""

from __future__ import annotations

import pytest

from app.errors import InvalidScenario
from app.scenario import load_scenario, parse_scenario
from app.soccer.spec import Role, Team

BASE = """\
[field]
kind = "spl"

[ball]
x = {bx}
y = 0.5

[[robots]]
team = "blue"
x = 0.0
y = 0.0

[[robots]]
team = "{team}"
x = {rx}
y = 0.1
{extra}
[success]
expect = "goal"
"""


def _text(bx="1.0", team="red", rx="2.0", extra="") -> str:
    return BASE.format(bx=bx, team=team, rx=rx, extra=extra)


def _line_of(text: str, needle: str, nth: int = 0) -> int:
    lines = [i + 1 for i, ln in enumerate(text.split("\n")) if ln.startswith(needle)]
    return lines[nth]


def test_a_soccer_scenario_parses_teams_roles_and_goals() -> None:
    sc = parse_scenario(_text(extra="goal_x = -2.0\ngoal_y = 1.0\ngoal_yaw_deg = 90.0\n"))
    assert sc.soccer is not None and sc.soccer.ball == (1.0, 0.5)
    a, b = sc.soccer.robots
    assert (a.team, a.role, a.goal) == (Team.BLUE, Role.PLAYER, None)
    assert b.team is Team.RED and b.role is Role.GOTO
    assert b.goal == pytest.approx((-2.0, 1.0, 1.5707963267948966))
    assert sc.success.expect == "goal"
    assert (sc.start.x, sc.start.y) == (0.0, 0.0)  # the first robot is the session's


@pytest.mark.parametrize(
    "text, key, needle, nth, words",
    [
        (_text(rx="0.1"), "robots[1].x", "x = 0.1", 0, "starts 0.14 m from robots[0]"),
        (_text(rx="0.0"), "robots[1].x", "x = 0.0", 1, "starts 0.10 m from robots[0]"),
        (_text(bx="4.7"), "ball.x", "x = 4.7", 0, "off the spl field"),
        (_text(bx="1e300"), "ball.x", "x = 1e300", 0, "off the spl field"),
        (_text(team="green"), "robots[1].team", 'team = "green"', 0, "must be one of blue, red"),
        (_text(extra='role = "goalie"\n'), "robots[1].role", "role =", 0, "must be one of"),
        (_text(extra='role = "goto"\n'), "robots[1].role", "role =", 0, "needs goal_x"),
        (_text(extra="goal_x = 9.0\ngoal_y = 0.0\n"), "robots[1].goal_x", "goal_x", 0, "off the"),
        (_text(extra="speed = 2\n"), "robots[1].speed", "speed", 0, "unknown key"),
    ],
)  # fmt: skip
def test_bad_soccer_input_names_file_line_and_key(text, key, needle, nth, words) -> None:
    with pytest.raises(InvalidScenario) as e:
        parse_scenario(text, "match.toml")
    err = e.value
    assert err.key == key
    assert err.line == _line_of(text, needle, nth)
    assert words in err.problem
    assert str(err).startswith(f"match.toml:{err.line}: [{key}]")


ONE_ROBOT_TABLES = [
    "[robot]\nx = 0.0\ny = 0.0\n",
    "[[goals]]\nx = 1.0\ny = 0.0\n",
    '[[events]]\nt = 1.0\naction = "retarget"\nx = 1.0\ny = 0.0\n',
]


@pytest.mark.parametrize("table", ONE_ROBOT_TABLES)
def test_one_robot_keys_are_refused_in_a_match(table: str) -> None:
    text = _text() + table
    key = table.strip("[]\n").split("]")[0].strip("[]")
    with pytest.raises(InvalidScenario, match=r"not used in a soccer match") as e:
        parse_scenario(text, "m.toml")
    assert e.value.key == key and e.value.line == _line_of(text, table.split("\n")[0])


def test_goal_needs_a_ball_and_robots() -> None:
    text = '[robot]\nx = 0.0\ny = 0.0\n[[goals]]\nx = 1.0\ny = 0.0\n[success]\nexpect = "goal"\n'
    with pytest.raises(InvalidScenario, match=r"\[success.expect\] 'goal' needs a \[ball\]"):
        parse_scenario(text, "x.toml")
    with pytest.raises(InvalidScenario, match=r"\[ball\] missing table"):
        parse_scenario('[[robots]]\nteam = "blue"\nx = 0.0\ny = 0.0\n', "x.toml")


def test_a_match_outcome_it_cannot_judge_is_refused_at_load_and_goal_is_its_default() -> None:
    """'reached' with no robot sent to a goal pose, or 'no_path', was judged a failure after the
    whole match had run; both are refused at load now, and a match without [success] plays for
    a goal ('reached' if a robot has a goal pose)."""
    for outcome, words in (("reached", "needs a robot with a goal"), ("no_path", "not a soccer")):
        text = _text().replace('expect = "goal"', f'expect = "{outcome}"')
        with pytest.raises(InvalidScenario, match=words) as e:
            parse_scenario(text, "m.toml")
        assert e.value.key == "success.expect" and e.value.line == _line_of(text, "expect")
    bare = _text().replace('[success]\nexpect = "goal"\n', "")
    assert parse_scenario(bare).success.expect == "goal"
    sent = _text(extra="goal_x = -2.0\ngoal_y = 1.0\n").replace('[success]\nexpect = "goal"\n', "")
    assert parse_scenario(sent).success.expect == "reached"


def test_more_robots_than_a_pitch_holds_are_refused_at_the_first_one_too_many() -> None:
    from sim.physics.arena import MAX_ROBOTS

    def more(n: int) -> str:
        return "".join(
            f'[[robots]]\nteam = "red"\nrole = "static"\nx = {-4.0 + 0.4 * i:.1f}\ny = -2.5\n'
            for i in range(n)
        )

    text = _text() + more(MAX_ROBOTS - 1)
    with pytest.raises(
        InvalidScenario, match=f"23 robots: a pitch holds at most {MAX_ROBOTS}"
    ) as e:
        parse_scenario(text, "m.toml")
    assert e.value.line == _line_of(text, 'team = "red"', MAX_ROBOTS - 1)
    assert len(parse_scenario(_text() + more(MAX_ROBOTS - 2)).soccer.robots) == MAX_ROBOTS


@pytest.mark.parametrize("name", ["soccer_midfield", "soccer_defenders", "soccer_crossing",
                                  "soccer_2v2"])  # fmt: skip
def test_shipped_soccer_scenarios_load(name: str) -> None:
    sc = load_scenario(name)
    assert sc.soccer is not None and sc.field_kind == "spl"


def _one(ball: tuple[float, float], robot: tuple[float, float], extra: str = "") -> str:
    """An SPL match: the ball and one blue robot at the given points, then ``extra``."""
    return (
        f'[field]\nkind = "spl"\n\n[ball]\nx = {ball[0]}\ny = {ball[1]}\n\n'
        f'[[robots]]\nteam = "blue"\nx = {robot[0]}\ny = {robot[1]}\n\n{extra}'
    )


def _refused(text: str, key: str, needle: str, nth: int = 0) -> InvalidScenario:
    with pytest.raises(InvalidScenario) as e:
        parse_scenario(text, "m.toml")
    assert e.value.key == key, e.value
    assert e.value.line == _line_of(text, needle, nth), e.value
    return e.value


def test_a_robot_starting_on_the_ball_is_refused_with_the_distance() -> None:
    """A robot on the ball carried it sideways between its feet for 23 s. Its disc (the
    planner's robot radius) must clear the ball (the SPL ball's radius): 0.25 m between
    centres."""
    from planner.limits import DEFAULT_ROBOT_RADIUS
    from sim.physics.ball import BALLS

    need = DEFAULT_ROBOT_RADIUS + BALLS["spl"].radius
    err = _refused(_one((1.0, 0.0), (1.0, 0.0)), "robots[0].x", "x = 1.0", 1)
    assert "starts 0.00 m from the ball" in err.problem and f"{need:.2f} m" in err.problem
    err = _refused(_one((1.0, 0.0), (0.8, 0.0)), "robots[0].x", "x = 0.8")
    assert "starts 0.20 m from the ball" in err.problem
    assert parse_scenario(_one((1.0, 0.0), (1.0 - need, 0.0))).soccer is not None  # touching


def test_a_ball_or_robot_on_a_goal_post_is_refused() -> None:
    """(4.5, 0.8) is the centre of an SPL goal post: a robot there fell at once in physics."""
    err = _refused(_one((4.5, 0.8), (0.0, 0.0)), "ball.x", "x = 4.5")
    assert "overlaps the goal post at (4.50, 0.80)" in err.problem
    err = _refused(_one((1.0, 0.0), (-4.5, -0.65)), "robots[0].x", "x = -4.5")
    assert "robot's disc (0.2 m radius)" in err.problem
    assert "overlaps the goal post at (-4.50, -0.80)" in err.problem
    # the ball on the goal line in the mouth, clear of the posts, is a ball like any other
    assert parse_scenario(_one((4.5, 0.0), (0.0, 0.0))).soccer.ball == (4.5, 0.0)


@pytest.mark.parametrize(
    "obstacle",
    ["x = {x}\ny = {y}\nradius = 0.3\n",
     'kind = "box"\nx = {x}\ny = {y}\nsize_x = 0.4\nsize_y = 1.0\nyaw_deg = 30.0\n'],
)  # fmt: skip
def test_a_ball_or_robot_start_inside_an_obstacle_is_refused(obstacle: str) -> None:
    """The attacker stood for the whole match, and events.log said nothing."""
    around_ball = "[[obstacles]]\n" + obstacle.format(x=1.0, y=0.2)
    err = _refused(_one((1.0, 0.0), (-1.0, 0.0), around_ball), "ball.x", "x = 1.0")
    assert "overlaps obstacles[0] at (1.00, 0.20)" in err.problem
    around_robot = "[[obstacles]]\n" + obstacle.format(x=-1.0, y=0.2)
    err = _refused(_one((1.0, 0.0), (-1.0, 0.0), around_robot), "robots[0].x", "x = -1.0")
    assert "overlaps obstacles[0] at (-1.00, 0.20)" in err.problem
    clear = "[[obstacles]]\n" + obstacle.format(x=0.0, y=2.0)
    assert len(parse_scenario(_one((1.0, 0.0), (-1.0, 0.0), clear)).obstacles) == 1


def test_an_obstacle_marked_as_the_ball_is_refused_in_a_match() -> None:
    """It was dropped without a word (the match has its own ball)."""
    text = _one((1.0, 0.0), (-1.0, 0.0), "[[obstacles]]\nx = 2.0\ny = 1.0\nball = true\n")
    err = _refused(text, "obstacles[0].ball", "ball = true")
    assert "the match has its own ball" in err.problem


def test_a_robots_or_ball_table_of_the_wrong_kind_is_named_at_its_header() -> None:
    """[robots] instead of [[robots]] was reported at line 1."""
    text = _one((1.0, 0.0), (-1.0, 0.0)).replace("[[robots]]", "[robots]")
    err = _refused(text, "robots", "[robots]")
    assert "expected an array of tables [[robots]], got a table" in err.problem
    text = _one((1.0, 0.0), (-1.0, 0.0)).replace("[ball]", "[[ball]]")
    err = _refused(text, "ball", "[[ball]]")
    assert "expected a table [ball], got an array" in err.problem


def test_a_bad_expect_in_a_match_lists_only_the_outcomes_a_match_accepts() -> None:
    text = _one((1.0, 0.0), (-1.0, 0.0), '[success]\nexpect = "won"\n')
    err = _refused(text, "success.expect", "expect")
    assert "must be one of goal, reached; got 'won'" in err.problem


def test_the_match_figure_draws_the_obstacles_it_plays_with(tmp_path) -> None:
    """field.png drew the goal posts only: a match's [[obstacles]] stood unseen."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from app.soccer.match import Match
    from app.soccer.report import draw_field

    extra = (
        "[[obstacles]]\nx = 0.0\ny = 2.0\nradius = 0.3\n\n"
        '[[obstacles]]\nkind = "box"\nx = 2.0\ny = -2.0\nsize_x = 0.4\nsize_y = 1.0\n'
    )
    match = Match(parse_scenario(_one((1.0, 0.0), (-1.0, 0.0), extra)), "kinematic")
    try:
        fig, ax = plt.subplots()
        draw_field(ax, match)
    finally:
        match.close()
    shapes = ax.patches[len(match.field.goal_posts()) :]
    plt.close(fig)
    assert len(shapes) == 2
    disc, box = shapes
    assert disc.center == pytest.approx((0.0, 2.0)) and disc.radius == pytest.approx(0.3)
    corners = sorted(map(tuple, box.get_xy()[:4].round(6)))
    assert corners == [(1.8, -2.5), (1.8, -1.5), (2.2, -2.5), (2.2, -1.5)]
