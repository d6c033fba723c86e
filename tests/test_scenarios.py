"""Scenario files: the shipped ones parse; malformed ones are refused with file, key and line."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from app.errors import InvalidScenario
from app.scenario import Expect, list_scenarios, load_scenario, parse_scenario

GOOD = """\
name = "t"
mode = "kinematic"
time_limit = 30.0

[robot]
x = 0.0
y = 0.0
yaw_deg = 0.0

[[goals]]
x = 1.0
y = 0.5
yaw_deg = 90.0

[[obstacles]]
x = 0.5
y = -1.0
radius = 0.2
"""


def test_shipped_scenarios_parse_and_cover_the_required_cases():
    names = list_scenarios()
    for required in (
        "paper_fig3_forward",
        "paper_fig4_turn40",
        "paper_fig5_turn90",
        "cross_field",
        "behind_ball",
        "retarget_midwalk",
        "narrow_gap",
        "goal_in_obstacle",
    ):
        assert required in names
    for n in names:
        sc = load_scenario(n)
        assert sc.name == n
        assert sc.goals
    cross = load_scenario("cross_field")
    assert sum(o.kind == "disc" and not o.is_ball for o in cross.obstacles) == 22
    ball = load_scenario("behind_ball")
    assert any(o.is_ball for o in ball.obstacles)
    g = ball.goals[0]
    # facing the opponent goal centre (15, 0) from the goal point, within 0.5 degrees
    assert math.degrees(abs(g.yaw - math.atan2(0 - g.y, 15 - g.x))) < 0.5
    re = load_scenario("retarget_midwalk")
    assert [e.action for e in re.events] == ["retarget", "retarget"]


def test_good_text_parses_with_units_converted():
    sc = parse_scenario(GOOD, "good.toml")
    assert sc.goals[0].yaw == pytest.approx(math.pi / 2, abs=1e-12)
    assert sc.obstacles[0].radius == 0.2
    assert sc.mode == "kinematic"
    assert sc.success.expect is Expect.REACHED
    assert parse_scenario(GOOD + '\n[success]\nexpect = "no_path"\n', "g.toml").success.expect is (
        Expect.NO_PATH
    )


@pytest.mark.parametrize(
    ("text", "key", "line"),
    [
        (GOOD.replace("x = 1.0\ny = 0.5\n", "x = 1.0\n"), "goals[0].y", 10),  # header
        (GOOD.replace("time_limit = 30.0", 'time_limit = "long"'), "time_limit", 3),
        (GOOD.replace("x = 0.5\ny = -1.0", "x = nan\ny = -1.0"), "obstacles[0].x", 16),
        (GOOD.replace("x = 1.0\ny = 0.5", "x = 40.0\ny = 0.5"), "goals[0].x", 11),
        (GOOD.replace('mode = "kinematic"', 'mode = "kinematic"\ncolour = "red"'), "colour", 3),
        (GOOD.replace("radius = 0.2", "radius = -0.2"), "obstacles[0].radius", 18),
        (GOOD + "\n[gait]\nstep_time = 0.0\n", "gait.step_time", 21),
        (GOOD + '\n[planner]\nname = "A*"\n', "planner.name", 21),
        (GOOD.replace("[robot]", "[robot"), "<syntax>", 5),
        (GOOD + '\n[success]\nexpect = "win"\n', "success.expect", 21),
    ],
)
def test_malformed_text_names_key_and_line(text, key, line):
    with pytest.raises(InvalidScenario) as ei:
        parse_scenario(text, "bad.toml")
    e = ei.value
    assert e.path == "bad.toml"
    assert e.key == key
    assert e.line == line
    assert str(e).startswith(f"bad.toml:{line}: [{key}]")


def test_missing_robot_table_is_named():
    text = GOOD.split("[robot]")[0] + "[[goals]]\nx = 1.0\ny = 0.0\n"
    with pytest.raises(InvalidScenario, match=r"bad.toml:1: \[robot\] missing required table"):
        parse_scenario(text, "bad.toml")


def test_runner_refuses_malformed_files_and_writes_nothing(tmp_path: Path):
    bad = tmp_path / "broken.toml"
    bad.write_text(GOOD.replace("x = 1.0\ny = 0.5", "x = 1.0\ny = nan"))
    out = tmp_path / "out"
    r = subprocess.run(
        [sys.executable, "-m", "app.cli", "run", str(bad), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode != 0
    assert "broken.toml" in r.stderr and "goals[0].y" in r.stderr and "finite" in r.stderr
    assert not (out / "broken").exists()
    assert not out.exists() or not any(out.iterdir())
