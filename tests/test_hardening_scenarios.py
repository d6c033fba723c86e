"""Hostile scenario files (issue 11): each is refused by name, line and key with its allowed range.

Every case here was once accepted and then crashed or hung the session, or was refused without a
line, on the wrong key or with a traceback. A refusal must be ``InvalidScenario`` whose message
starts ``file:line: [key]``, stays short and, for a value out of range, says the range.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import pytest

from app.errors import InvalidScenario
from app.scenario import SCENARIO_DIR, load_scenario, parse_scenario
from tests.test_scenarios import GOOD  # the valid file the malformed ones there are made from

END = GOOD.count("\n")  # the last line of GOOD; appended tables start two lines later
#: A range as the packages' messages write it: [0, 1], (0, 40], 1..4294967295, ±15.
RANGE = re.compile(r"[\[(]\s*-?[\d.e+-]+,\s*[\d.e+]+\s*[\])]|\d\.\.\d|\d \.\. \d|±\d")


@contextmanager
def deadline(seconds: float):
    """Fail instead of hanging (the loader once never returned on some of these)."""

    def expire(_signum, _frame):
        raise TimeoutError(f"no answer within {seconds} s")

    old = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def refused(text: str, path: str = "bad.toml") -> InvalidScenario:
    with deadline(10), pytest.raises(InvalidScenario) as ei:
        parse_scenario(text, path)
    e = ei.value
    assert str(e).startswith(f"{path}:{e.line}: [{e.key}] "), str(e)
    assert len(str(e)) <= 200, str(e)
    return e


def with_table(table: str, body: str) -> str:
    return GOOD + f"\n[{table}]\n{body}\n"


OUT_OF_RANGE = [
    # accepted, then OverflowError in the collision grid
    (with_table("planner", "clearance = 1e300"), "planner.clearance", END + 3),
    (with_table("planner", "robot_radius = 1e300"), "planner.robot_radius", END + 3),
    # a 20-digit value: accepted, then the grid build never returned
    (with_table("planner", "clearance = 12345678901234567890"), "planner.clearance", END + 3),
    (with_table("planner", "robot_radius = 1234567890123456789"), "planner.robot_radius", END + 3),
    # a ValueError traceback from the planning worker
    (with_table("planner", "seed = -5"), "planner.seed", END + 3),
    (with_table("planner", "time_limit = 1e6"), "planner.time_limit", END + 3),
    # a box of 1e300 m: no exit within 30 s
    (
        GOOD + '\n[[obstacles]]\nkind = "box"\nx = 3.0\ny = 3.0\nsize_x = 1e300\nsize_y = 0.2\n',
        "obstacles[1].size_x",
        END + 6,
    ),
    (GOOD.replace("radius = 0.2", "radius = 5.0"), "obstacles[0].radius", 18),
    # OverflowError, ZeroDivisionError and a hang in the gait engine
    (with_table("gait", "step_time = 1e300"), "gait.step_time", END + 3),
    (with_table("gait", "com_height = 1e300"), "gait.com_height", END + 3),
    (with_table("gait", "max_step_y = 1e-300"), "gait.max_step_y", END + 3),
    (with_table("gait", "max_step_turn_deg = 1000.0"), "gait.max_step_turn_deg", END + 3),
    # the scenario's own keys
    (GOOD.replace("time_limit = 30.0", "time_limit = 1e300"), "time_limit", 3),
    (with_table("success", "position_tol = 1e300"), "success.position_tol", END + 3),
    (with_table("planner", "replan_drift = 0.0"), "planner.replan_drift", END + 3),
    (GOOD.replace("yaw_deg = 90.0", "yaw_deg = 1e300"), "goals[0].yaw_deg", 13),
]


@pytest.mark.parametrize(("text", "key", "line"), OUT_OF_RANGE)
def test_a_value_the_session_cannot_run_is_refused_with_its_range(text, key, line):
    e = refused(text)
    assert (e.key, e.line) == (key, line), str(e)
    assert RANGE.search(e.problem) or "64-bit" in e.problem, str(e)


def test_an_off_field_y_is_reported_as_y_on_its_line():
    e = refused(GOOD.replace("x = 1.0\ny = 0.5", "x = 1.0\ny = 50.0"))
    assert (e.key, e.line) == ("goals[0].y", 12)
    assert "±10 m" in e.problem


def test_a_huge_coordinate_makes_a_short_message():
    e = refused(GOOD.replace("x = 1.0\ny = 0.5", "x = 1e300\ny = 0.5"))
    assert (e.key, e.line) == ("goals[0].x", 11)
    assert "1e+300" in e.problem and len(str(e)) < 100


@pytest.mark.parametrize(
    ("body", "key", "line"),
    [
        ("foot_spacing = 0.3", "gait.foot_spacing", END + 3),  # > turn_foot_spacing 0.18
        ("step_time = 0.09\nsample_time = 0.1", "gait.sample_time", END + 4),  # > a step
        ("sample_time = 0.1\nturn_step_time = 0.09", "gait.turn_step_time", END + 4),
    ],
)
def test_gait_cross_field_checks_name_the_key_that_breaks_them(body, key, line):
    e = refused(with_table("gait", body))
    assert (e.key, e.line) == (key, line), str(e)


def test_deep_nesting_is_refused_on_its_key_not_a_recursion_error():
    e = refused(GOOD + "zz = " + "[" * 3000 + "]" * 3000 + "\n")
    assert (e.key, e.line) == ("zz", END + 1)
    assert "nested too deeply" in e.problem


@pytest.mark.parametrize(
    ("text", "key", "line"),
    [
        (GOOD[:60], "<syntax>", 6),  # truncated inside [robot]: "at end of document"
        ('name = "unterminated', "<syntax>", 1),
        ("", "robot", 1),  # empty file
        ("# only a comment\n", "robot", 1),
        (GOOD.replace("[[goals]]\nx = 1.0\ny = 0.5\nyaw_deg = 90.0\n", ""), "goals", 1),
        (GOOD + "seed = " + "9" * 5000 + "\n", "<syntax>", END + 1),  # int beyond 4300 digits
        (GOOD.replace("[robot]\nx = 0.0\ny = 0.0", "robot = { x = 0.0 }\n"), "robot.y", 5),
    ],
)
def test_every_rejection_has_a_line(text, key, line):
    e = refused(text)
    assert (e.key, e.line) == (key, line), str(e)


def test_a_name_cannot_leave_the_output_folder():
    e = refused(GOOD.replace('name = "t"', 'name = "../../etc"'))
    assert (e.key, e.line) == ("name", 1)


def test_the_name_all_is_reserved():
    """``playground run all`` reads "all" as every shipped scenario, so a file of that name
    could not be run by it."""
    e = refused(GOOD.replace('name = "t"', 'name = "all"'))
    assert (e.key, e.line) == ("name", 1) and "reserved" in e.problem


def test_an_integer_key_says_it_wants_an_integer():
    """``seed = "abc"`` said "expected a number", while ``seed = 1.5`` said "an integer"."""
    for bad in ('"abc"', "true", "1.5"):
        e = refused(GOOD + f"[planner]\nseed = {bad}\n")
        assert e.key == "planner.seed" and e.problem.startswith("expected an integer"), str(e)


def test_encoding_errors_and_empty_files_name_the_line(tmp_path: Path):
    bad = tmp_path / "latin.toml"
    bad.write_bytes(GOOD.replace("radius = 0.2", "radius = 0.2 # \xb5m").encode("latin-1"))
    with pytest.raises(InvalidScenario) as ei:
        load_scenario(bad)
    assert (ei.value.key, ei.value.line) == ("<encoding>", 18)
    assert "0xb5" in ei.value.problem
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    with pytest.raises(InvalidScenario) as ei:
        load_scenario(empty)
    assert (ei.value.key, ei.value.line) == ("robot", 1)


def test_the_cli_refuses_hostile_files_in_one_line_each_and_writes_nothing(tmp_path: Path):
    files = {
        "nested": GOOD + "zz = " + "[" * 3000 + "]" * 3000 + "\n",
        "huge": with_table("planner", "clearance = 12345678901234567890"),
        "box": GOOD
        + '\n[[obstacles]]\nkind = "box"\nx = 3.0\ny = 3.0\nsize_x = 1e300\nsize_y = 1\n',
        "truncated": GOOD[:60],
    }
    for name, text in files.items():
        (tmp_path / f"{name}.toml").write_text(text)
    out = tmp_path / "out"
    r = subprocess.run(
        [sys.executable, "-m", "app.cli", "run", *sorted(map(str, tmp_path.glob("*.toml")))]
        + ["--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 1
    assert "Traceback" not in r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("invalid scenario:")]
    assert len(lines) == len(files), r.stderr
    assert all(len(ln) < 220 for ln in lines), lines
    assert not out.exists()


def test_serve_with_a_bad_scenario_says_so_in_one_line(tmp_path: Path):
    bad = tmp_path / "bad.toml"
    bad.write_text(with_table("gait", "step_time = 1e300"))
    r = subprocess.run(
        [sys.executable, "-m", "app.cli", "serve", "--port", "0", "--scenario", str(bad)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert f"{bad}:{END + 3}: [gait.step_time]" in r.stderr


def test_more_obstacles_than_one_plan_takes_are_refused():
    many = "".join(
        f"\n[[obstacles]]\nx = {0.05 * i - 10:.2f}\ny = 5.0\nradius = 0.01\n" for i in range(300)
    )
    e = refused(GOOD + many)
    assert e.key == "obstacles" and "allowed" in e.problem
    assert (GOOD + many).split("\n")[e.line - 1] == "[[obstacles]]"


def test_a_gait_the_legs_cannot_walk_is_refused_at_load_on_its_key():
    """T_st 0.8 s lies in its range, but the legs cannot walk it (LAnkleRoll past its limit):
    it loaded, and the session then refused every slider change made from it."""
    text = (SCENARIO_DIR / "paper_fig3_forward.toml").read_text() + "\n[gait]\nstep_time = 0.8\n"
    with pytest.raises(InvalidScenario, match=r"the NAO cannot walk this gait: Unreach") as e:
        parse_scenario(text, "slow.toml")
    assert (
        e.value.key == "gait.step_time"
        and e.value.line == text.split("\n").index("step_time = 0.8") + 1
    )
    assert parse_scenario(text.replace("0.8", "0.3"), "ok.toml").gait.step_time == 0.3


def test_a_gait_refusal_blames_the_key_that_causes_it_not_the_first_set():
    """ℓx 0.25 m is out of the legs' reach; com_height 0.32 m after it is the default and walks:
    the refusal named com_height (the first set key in GaitParams' order), line 16."""
    base = (SCENARIO_DIR / "paper_fig3_forward.toml").read_text()
    text = base + "\n[gait]\nmax_step_x = 0.25\ncom_height = 0.32\n"
    with pytest.raises(InvalidScenario, match=r"the NAO cannot walk this gait") as e:
        parse_scenario(text, "reach.toml")
    assert e.value.key == "gait.max_step_x"
    assert e.value.line == text.split("\n").index("max_step_x = 0.25") + 1


@pytest.mark.parametrize("sample_time", [0.01, 0.001, 0.03])
def test_a_sample_time_the_physics_step_does_not_divide_is_refused_on_its_key(sample_time):
    """[0.001, 0.1] s is the gait's range, but the world ticks in whole 4 ms physics steps: 0.01
    loaded and then World() raised a PhysicsError traceback at the first run or serve."""
    base = (SCENARIO_DIR / "paper_fig3_forward.toml").read_text()
    text = base + f"\n[gait]\nsample_time = {sample_time}\n"
    with pytest.raises(InvalidScenario, match=r"not a multiple of the physics step 0.004 s") as e:
        parse_scenario(text, "tick.toml")
    assert e.value.key == "gait.sample_time" and "e.g." in e.value.problem
    assert parse_scenario(base + "\n[gait]\nsample_time = 0.012\n", "ok.toml")


def test_an_event_after_the_last_tick_is_refused_and_one_at_it_plays(tmp_path: Path):
    """time_limit 30 s at 20 ms ticks: the last tick starts at 29.98 s. An event at 30 s was
    accepted (t in [0, time_limit]) and never played, in silence; at 29.98 s it plays."""
    from app.runner import play

    event = '\n[[events]]\nt = {}\naction = "add_obstacle"\nx = -3.0\ny = 3.0\n'
    late = GOOD + event.format("30.0")
    e = refused(late)
    assert e.key == "events[0].t" and "29.98 s" in e.problem and "never play" in e.problem
    assert late.split("\n")[e.line - 1] == "t = 30.0"
    sc = parse_scenario(GOOD.replace('name = "t"', 'name = "late"') + event.format("29.98"), "l")
    o = play(sc, tmp_path / "late")
    log = (tmp_path / "late" / "events.log").read_text()
    assert "scenario event at t=29.98 s: add_obstacle" in log, log
    assert o.metrics["refused_events"] == []


def test_a_push_in_a_kinematic_file_is_refused_on_its_action():
    """It loaded and the run said "reached": the push was refused only when its time came."""
    text = GOOD + '\n[[events]]\nt = 1.0\naction = "push"\nfy = 20.0\nduration = 0.1\n'
    e = refused(text)
    assert e.key == "events[0].action" and "physics" in e.problem
    assert parse_scenario(text.replace('mode = "kinematic"', 'mode = "physics"'), "ok.toml")


def test_a_scripted_event_refused_when_its_time_comes_fails_the_run(tmp_path: Path):
    """A retarget into an obstacle (known only then: obstacles move) was refused in the log and
    the run still passed as "reached" for the old goal; and a push in a kinematic run (the
    runner's --mode kinematic on a physics file)."""
    from app.runner import play

    into = GOOD + '\n[[events]]\nt = 0.5\naction = "retarget"\nx = 0.5\ny = -1.0\n'
    o = play(parse_scenario(into, "into.toml"), tmp_path / "into")
    assert not o.ok and o.verdict.startswith("scenario event retarget at t=0.50 s refused")
    assert "inside an obstacle" in o.verdict
    saved = (tmp_path / "into" / "metrics.json").read_text()
    assert '"refused_events": [' in saved and "inside an obstacle" in saved
    push = GOOD.replace('mode = "kinematic"', 'mode = "physics"')
    push += '\n[[events]]\nt = 0.5\naction = "push"\nfy = 20.0\nduration = 0.1\n'
    o = play(parse_scenario(push, "push.toml").with_mode("kinematic"), tmp_path / "push")
    assert not o.ok and o.verdict == (
        "scenario event push at t=0.50 s refused: a push needs physics mode"
    )


def test_a_key_inside_a_multi_line_string_is_not_its_line():
    """A description's text "time_limit = 5" on line 2 was named as the bad time_limit's line."""
    text = 'description = """\ntime_limit = 5\n"""\n' + GOOD.replace(
        "time_limit = 30.0", "time_limit = 9999"
    )
    e = refused(text)
    assert e.key == "time_limit" and text.split("\n")[e.line - 1] == "time_limit = 9999"


def test_an_unknown_sub_table_is_named_on_its_header_line():
    """[gait.extra] without a [gait] header was reported at line 1."""
    text = GOOD + "\n[gait.extra]\nfoo = 1\n"
    e = refused(text)
    assert e.key == "gait.extra" and text.split("\n")[e.line - 1] == "[gait.extra]"
    text = GOOD + "\n[planner]\nseed = 3\n\n[planner.more]\nfoo = 1\n"
    e = refused(text)
    assert e.key == "planner.more" and text.split("\n")[e.line - 1] == "[planner.more]"


def test_a_long_unknown_key_is_shortened_in_the_message():
    """A 100 000-character key was echoed whole, twice: a 200 KB line on stderr."""
    e = refused(GOOD + "k" * 100_000 + " = 1\n")
    assert len(str(e)) < 300 and "unknown key" in str(e)


@pytest.mark.parametrize("name", [" ", " t", "t ", "a\x7fb", "a\u2028b", "a\u00a0b"])
def test_a_name_that_cannot_name_a_folder_plainly_is_refused(name):
    """Each became an output folder name (a blank one, a DEL, a line separator)."""
    escaped = "".join(c if c.isascii() and c.isprintable() else f"\\u{ord(c):04x}" for c in name)
    e = refused(GOOD.replace('name = "t"', f'name = "{escaped}"'))
    assert e.key == "name" and "printable" in e.problem


def test_a_path_that_is_no_file_is_not_read_as_a_shipped_name(tmp_path: Path):
    """some/missing/cross_field ran the shipped cross_field; a folder said "no such file"."""
    with pytest.raises(InvalidScenario, match="no such scenario file"):
        load_scenario("some/missing/cross_field")
    with pytest.raises(InvalidScenario, match="a folder, not a scenario file"):
        load_scenario(tmp_path)
    assert load_scenario("cross_field").name == "cross_field"


def test_a_second_ball_is_refused_on_its_key():
    """Two obstacles marked ball = true loaded, and the field showed two balls."""
    ball = "\n[[obstacles]]\nx = {}\ny = 2.0\nball = true\n"
    text = GOOD + ball.format(-2.0) + ball.format(2.0)
    e = refused(text)
    assert e.key == "obstacles[2].ball" and "one ball" in e.problem
    assert e.line == text[: text.rindex("ball = true")].count("\n") + 1  # the second one
    assert sum(o.is_ball for o in parse_scenario(GOOD + ball.format(2.0), "one").obstacles) == 1
