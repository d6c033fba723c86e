"""Runner verdicts (issue 11): an approximate plan is no path, ``no_path`` is the last outcome,
and a verdict says why in words."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from app.runner import evaluate, play
from app.scenario import parse_scenario

#: The goal at (4, 0) inside a closed square of four walls: the planner can only come close.
WALLED = """\
name = "walled"
mode = "kinematic"
time_limit = 60.0

[robot]
x = 0.0
y = 0.0

[[goals]]
x = 4.0
y = 0.0

[[obstacles]]
kind = "box"
x = 3.3
y = 0.0
size_x = 0.2
size_y = 1.6

[[obstacles]]
kind = "box"
x = 4.7
y = 0.0
size_x = 0.2
size_y = 1.6

[[obstacles]]
kind = "box"
x = 4.0
y = 0.7
size_x = 1.6
size_y = 0.2

[[obstacles]]
kind = "box"
x = 4.0
y = -0.7
size_x = 1.6
size_y = 0.2
"""


def run(text: str, tmp_path: Path):
    sc = parse_scenario(text, "t.toml")
    o = play(sc, tmp_path / sc.name)
    saved = json.loads((tmp_path / sc.name / "metrics.json").read_text())
    assert saved["verdict"] == o.verdict and saved["no_path"] == o.metrics["no_path"]
    return o


def test_a_walled_in_goal_is_no_path_and_the_robot_stays(tmp_path: Path):
    o = run(WALLED + '\n[success]\nexpect = "no_path"\n', tmp_path)
    assert o.ok, o.verdict
    assert o.metrics["no_path"]
    assert o.metrics["distance_walked"] <= 0.05
    assert o.verdict.startswith("no path, reported cleanly (approximate path: ends")


def test_a_walled_in_goal_expected_reached_fails_as_no_path(tmp_path: Path):
    o = run(WALLED, tmp_path)
    assert not o.ok
    assert o.verdict.startswith("not reached: no path (approximate path: ends")
    assert o.verdict.endswith("short of the goal)")
    assert o.metrics["distance_walked"] <= 0.05
    assert o.metrics["final_position_error"] == pytest.approx(4.0, abs=0.05)


def test_no_path_is_the_last_outcome_not_sticky(tmp_path: Path):
    # the first goal is inside the obstacle; at t = 0.2 s the target moves next to the robot
    text = """\
name = "recovers"
mode = "kinematic"
time_limit = 30.0

[robot]
x = 0.0
y = 0.0

[[goals]]
x = 2.0
y = 0.0

[[obstacles]]
x = 2.0
y = 0.0
radius = 0.3

[[events]]
t = 0.2
action = "retarget"
x = 0.3
y = 0.0
"""
    o = run(text, tmp_path)
    assert o.ok, o.verdict
    assert o.metrics["reached"] and not o.metrics["no_path"]


def test_a_verdict_carries_the_planners_reason(tmp_path: Path):
    text = WALLED.replace("x = 0.0\ny = 0.0\n", "x = 4.7\ny = 0.0\n", 1)  # start in a wall
    o = run(text, tmp_path)
    assert not o.ok
    assert "start" in o.verdict and "inside an obstacle" in o.verdict, o.verdict


def metrics(**kw) -> dict:
    m = {
        "fell": False,
        "no_path": False,
        "reached": False,
        "distance_walked": 0.0,
        "final_position_error": 3.139,
        "final_heading_error_deg": 12.0,
        "reason": "",
    }
    return {**m, **kw}


def test_evaluate_says_why():
    sc = parse_scenario(WALLED, "t.toml")
    ok, verdict = evaluate(sc, metrics(reason="cannot walk Translate(0.5): too long"))
    assert not ok
    assert verdict == "not reached: 3139 mm, 12.0 deg off (cannot walk Translate(0.5): too long)"
    ok, verdict = evaluate(sc, metrics(no_path=True, reason="goal is inside an obstacle"))
    assert (ok, verdict) == (False, "not reached: no path (goal is inside an obstacle)")
    no_path = parse_scenario(WALLED + '\n[success]\nexpect = "no_path"\n', "t.toml")
    ok, verdict = evaluate(no_path, metrics(reached=True))
    assert (ok, verdict) == (False, "expected no path, but planning succeeded")


#: A 1000 N sideways shove for 2 s at t = 1 s (the push event): the robot falls at once.
SHOVED = """\
name = "shoved"
mode = "physics"
time_limit = 20.0

[field]
kind = "spl"

[robot]
x = -1.0
y = 0.0

[[goals]]
x = 0.0
y = 0.0

[[events]]
t = 1.0
action = "push"
fy = 1000
duration = 2.0
"""


@pytest.mark.physics
def test_the_trajectory_logs_the_tick_the_robot_fell(tmp_path: Path):
    """The session stands a fallen robot up within its fall tick, and the row was written from
    the stood-up state: no row of a fallen run ever had fell = 1, its last row showed an upright
    robot with no balance estimate."""
    import csv

    o = run(SHOVED, tmp_path)
    assert o.metrics["fell"] and o.verdict.startswith("fell")
    rows = list(csv.DictReader(open(tmp_path / "shoved" / "trajectory.csv")))
    fallen = [r for r in rows if r["fell"] == "1"]
    assert len(fallen) == 1 and fallen[0] is rows[-1]
    assert float(rows[-1]["t"]) == pytest.approx(o.metrics["sim_time"], abs=1e-9)
    # the fallen tick's own balance estimate: the flag up and the margin negative
    assert rows[-1]["balance_flag"] == "1" and float(rows[-1]["balance_margin"]) < 0.0


def test_a_run_cut_short_while_writing_leaves_no_metrics_and_no_older_files(
    tmp_path: Path, monkeypatch
):
    """metrics.json ("success": true) was written first and nothing was cleared: a run killed
    while writing left it beside a cut-off trajectory, or beside an older run's figures."""
    import app.figures

    sc = parse_scenario(GOOD_KINEMATIC, "t.toml")
    folder = tmp_path / sc.name
    folder.mkdir()
    for name in ("metrics.json", "field.png", "com_zmp.png", "events.log"):
        (folder / name).write_text("an older run's")

    def killed(*_a, **_k):
        raise KeyboardInterrupt  # as a worker killed in the middle of writing

    monkeypatch.setattr(app.figures, "time_figure", killed)
    with pytest.raises(KeyboardInterrupt):
        play(sc, folder)
    assert not (folder / "metrics.json").exists()
    assert not (folder / "com_zmp.png").exists()
    assert (folder / "field.png").read_bytes()[:4] == b"\x89PNG"  # this run's
    monkeypatch.undo()
    o = play(sc, folder)
    assert json.loads((folder / "metrics.json").read_text())["verdict"] == o.verdict


GOOD_KINEMATIC = """\
name = "short"
mode = "kinematic"
time_limit = 10.0

[robot]
x = 0.0
y = 0.0

[[goals]]
x = 0.5
y = 0.0
"""
