"""Issue 13, item 1 ("with a given gait and, once it exists, balance gains"): presets carry the
stabiliser gains they were tuned with ([balance]), search spaces search gains ([balance.<key>]),
the harness plays them and the optimiser writes them. Real sessions, real PyBullet, real cma."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest

from app import commands as C
from app.errors import InvalidScenario
from app.optimise.backends import LocalPool
from app.optimise.cmaes import optimise
from app.optimise.harness import (
    INFEASIBLE_COST,
    CourseItem,
    ItemKind,
    Measure,
    evaluate_item,
    gait_values,
    preset_values,
    split_candidate,
)
from app.optimise.space import BALANCE_PREFIX, parse_space
from app.presets import preset_text
from app.scenario import (
    DEFAULT_GAIT,
    SESSION_GAINS,
    Preset,
    parse_preset_file,
    parse_scenario,
    read_preset,
)
from sim.balance.stabiliser import GAIN_RANGES, StabiliserGains
from sim.gait.requests import Translate
from tests.test_optimise import SMALL_SPACE

GAINS = {"k_ankle": 2.5, "max_steer": math.radians(4.0), "com_shift": True}

SCENARIO = """\
[robot]
x = 0.0
y = 0.0

[[goals]]
x = 0.5
y = 0.0

[gait]
preset = "tuned"
"""

#: test_optimise's two-dimensional gait space with two balance gains.
BALANCE_SPACE = (
    SMALL_SPACE.split("[params.max_step_x]")[0]
    + """[balance.k_ankle]
low = 0.5
high = 3.0

[balance.max_steer_deg]
low = 2.0
high = 8.0
start = 6.0
"""
)


#: A space of two stabiliser gains alone (no gait parameter).
GAINS_ONLY = (
    'base = "default"\n\n[balance.k_yaw]\nlow = 0.2\nhigh = 1.2\n\n'
    "[balance.k_ankle]\nlow = 0.5\nhigh = 3.0\n"
)


@pytest.fixture
def tuned(tmp_path, monkeypatch):
    """A preset folder holding 'tuned' (the default gait with GAINS) that scenarios can name."""
    import app.presets
    import app.scenario

    (tmp_path / "tuned.toml").write_text(preset_text(DEFAULT_GAIT, "tuned", "", balance=GAINS))
    monkeypatch.setattr(app.presets, "list_presets", lambda folder=tmp_path: ["tuned"])
    monkeypatch.setattr(
        app.scenario, "read_preset", lambda name, folder=None: read_preset(name, tmp_path)
    )
    return tmp_path


# ------------------------------------------------------------------------------------ presets


def test_a_presets_balance_table_round_trips_and_goes_under_a_scenarios_own(tuned):
    p = read_preset("tuned", tuned)
    assert p == Preset(DEFAULT_GAIT, GAINS, "tuned")
    assert "max_steer_deg = 4.0" in (tuned / "tuned.toml").read_text()  # degrees in files
    sc = parse_scenario(SCENARIO, "s.toml")
    assert sc.gait == DEFAULT_GAIT and sc.balance == replace(SESSION_GAINS, **GAINS)
    own = parse_scenario(SCENARIO + "\n[balance]\nk_ankle = 0.5\n", "s.toml")
    assert own.balance == replace(SESSION_GAINS, **{**GAINS, "k_ankle": 0.5})
    # a preset without [balance] leaves the gains alone
    assert read_preset("default").balance == {}
    assert read_preset("fast").gains(SESSION_GAINS) == SESSION_GAINS


@pytest.mark.parametrize(
    ("line", "key", "words"),
    [
        ("k_ankle = 1e300", "balance.k_ankle", "must lie in [0.0, 100.0]"),
        ("deadband = -1e-300", "balance.deadband", "must lie in"),
        ("max_steer_deg = 45.0", "balance.max_steer_deg", "in degrees"),
        ("k_anckle = 1.0", "balance.k_anckle", "unknown key"),
        ("capture_step = 1", "balance.capture_step", "true or false"),
    ],
)
def test_a_bad_preset_balance_table_names_file_line_and_key(line, key, words):
    text = 'description = "x"\n\n[gait]\nstep_time = 0.2\n\n[balance]\n' + line + "\n"
    with pytest.raises(InvalidScenario) as e:
        parse_preset_file(text, "bad.toml")
    assert (e.value.path, e.value.key, e.value.line) == ("bad.toml", key, 7), str(e.value)
    assert words in str(e.value)


def test_picking_a_preset_sets_its_gains_in_a_physics_session(tuned):
    """SetGait(balance=...) (the UI's picker, app/presets.py): the gains are in force from the
    next engine start, with the gait's own LIP; picking a preset without [balance] gives the
    session's defaults back. A bad gains object changes nothing."""
    from app.errors import InvalidCommand
    from app.presets import preset_command
    from app.session import Session

    plain = parse_scenario(SCENARIO.replace('preset = "tuned"', "com_height = 0.28"), "s.toml")
    s = Session(plain.with_mode("physics"), planning="sync")
    try:
        assert s.balance.stabiliser.gains == SESSION_GAINS
        assert s.balance.estimator.omega == pytest.approx(math.sqrt(9.81 / 0.28))
        cmd = preset_command("tuned")
        assert cmd.balance == replace(SESSION_GAINS, **GAINS)
        s.submit(cmd)
        s.tick()
        assert s.params == DEFAULT_GAIT
        assert s.balance.stabiliser.gains == cmd.balance
        # the controller is built for the gait in force: its pendulum height, not 0.28 m
        omega = math.sqrt(9.81 / DEFAULT_GAIT.com_height)
        assert s.balance.estimator.omega == pytest.approx(omega)
        with pytest.raises(InvalidCommand, match="StabiliserGains"):
            s._apply(C.SetGait(DEFAULT_GAIT, balance={"k_ankle": 2.0}))
        assert s.balance.stabiliser.gains == cmd.balance and s.params == DEFAULT_GAIT
        s.submit(C.SetGait(DEFAULT_GAIT, balance=SESSION_GAINS))
        s.tick()
        assert s.balance.stabiliser.gains == SESSION_GAINS
    finally:
        s.stop()


def test_a_preset_that_fails_in_a_walk_reverts_its_gains_with_its_gait(tuned):
    """A gait change the legs cannot follow in a walk is reverted (app/session_commands.py,
    ``_revert_gait``); the preset's [balance] came with it, so the gains go back too. The leg
    failure is injected at the world (the IK refusing a pose raises RobotError there)."""
    from app.presets import preset_command
    from app.session import Session
    from sim.physics.walk import RELAX_TRIES
    from sim.robot.errors import RobotError

    plain = parse_scenario(SCENARIO.replace('preset = "tuned"', "com_height = 0.28"), "s.toml")
    s = Session(plain.with_mode("physics"), planning="sync")
    try:
        before = s.params
        s.submit(preset_command("tuned"))
        s.tick()
        assert s.params == DEFAULT_GAIT and s.balance.stabiliser.gains != SESSION_GAINS
        s.submit(C.Play())
        tick = s.world.tick
        calls = []

        def failing(*args, **kwargs):  # one sample fails, with every milder retry of it
            calls.append(1)
            if 3 <= len(calls) <= 3 + RELAX_TRIES:
                raise RobotError("injected: the leg cannot reach the pose")
            return tick(*args, **kwargs)

        s.world.tick = failing
        for _ in range(8):
            s.tick()
        assert len(calls) > 3 + RELAX_TRIES
        assert any("previous gait restored" in e.message for e in s.events)
        assert s.params == before
        assert s.scenario.balance == SESSION_GAINS
        assert s.balance.stabiliser.gains == SESSION_GAINS
        assert "gait change reverted" in s.notice
    finally:
        s.stop()


# ------------------------------------------------------------------------------ search spaces


def test_a_search_space_searches_balance_gains_as_candidate_entries():
    space = parse_space(BALANCE_SPACE, "b.toml")
    names = [d.name for d in space.dims]
    assert names == ["step_time", "balance.k_ankle", "balance.max_steer"]
    ank, steer = space.dims[1], space.dims[2]
    assert (ank.low, ank.high, ank.start) == (0.5, 3.0, StabiliserGains().k_ankle)
    assert steer.low == pytest.approx(math.radians(2.0)) and steer.start == pytest.approx(
        math.radians(6.0)
    )
    u = [0.25, 0.5, 0.75]
    cand = space.decode(u)
    assert space.encode(cand) == pytest.approx(u, abs=1e-12)
    gait, balance = split_candidate(cand)
    assert gait == {**gait_values(DEFAULT_GAIT), "step_time": pytest.approx(0.185)}
    assert balance == {
        "k_ankle": pytest.approx(1.75),
        "max_steer": pytest.approx(math.radians(6.5)),
    }
    # a space of gains alone is a space
    alone = parse_space(GAINS_ONLY)
    assert [d.name for d in alone.dims] == ["balance.k_yaw", "balance.k_ankle"]


@pytest.mark.parametrize(
    ("text", "line", "key", "words"),
    [
        ("[balance.capture_step]\nlow = 0\nhigh = 1\n", 3, "balance.capture_step",
         "a switch cannot be searched"),
        ("[balance.k_ankel]\nlow = 0\nhigh = 1\n", 3, "balance.k_ankel", "unknown gain"),
        ("[balance.k_ankle]\nlow = 0\nhigh = 1e300\n", 5, "balance.k_ankle.high",
         "StabiliserGains' GAIN_RANGES"),
        ("[balance.max_steer_deg]\nlow = 1\nhigh = 30\n", 5, "balance.max_steer_deg.high",
         "must be within 0 .. 20.05"),
        ("[balance.k_yaw]\nlow = 1.0\nhigh = 0.5\n", 5, "balance.k_yaw.high", "above low"),
        ("[balance]\nk_yaw = 1.0\n", 4, "balance.k_yaw", "expected a table"),
        ("", 1, "params", "two or more parameters"),
    ],
)  # fmt: skip
def test_a_bad_balance_dimension_names_file_line_and_key(text, line, key, words):
    with pytest.raises(InvalidScenario) as e:
        parse_space('base = "default"\n\n' + text, "space.toml")
    assert (e.value.path, e.value.key, e.value.line) == ("space.toml", key, line), str(e.value)
    assert words in str(e.value)


# ------------------------------------------------------------------------------ the harness

WALK = CourseItem(
    "forward 0.6 m", ItemKind.WALK, requests=(Translate(0.6),), measure=Measure.FORWARD
)


def test_a_candidates_gains_reach_the_walk_controller_in_physics():
    """The same gait with other gains walks otherwise (the ankle damping acts on every stance:
    with k_ankle 0 the measured end pose differs); gains StabiliserGains refuses make the
    candidate infeasible, named; kinematic mode has no balance, so gains change nothing."""
    base = gait_values(DEFAULT_GAIT)
    plain = evaluate_item(WALK, base, "physics")
    same = evaluate_item(WALK, base | {BALANCE_PREFIX + "k_ankle": 1.0}, "physics")
    other = evaluate_item(WALK, base | {BALANCE_PREFIX + "k_ankle": 0.0}, "physics")
    assert plain.error == "" and not plain.fell and plain.position_error < 0.05
    assert same == plain  # the default's value: the same play, bit for bit
    assert (other.position_error, other.time, other.cop_inside) != (
        plain.position_error,
        plain.time,
        plain.cop_inside,
    )
    bad = evaluate_item(WALK, base | {BALANCE_PREFIX + "k_ankle": 1e300}, "physics")
    assert bad.cost == INFEASIBLE_COST and "BalanceError" in bad.error and "k_ankle" in bad.error
    kin = [evaluate_item(WALK, base | {BALANCE_PREFIX + "k_ankle": k}, "kinematic") for k in (0, 2)]
    assert kin[0] == kin[1]


def test_a_presets_candidate_carries_its_gains():
    p = Preset(DEFAULT_GAIT, GAINS)
    cand = preset_values(p)
    assert split_candidate(cand) == (gait_values(DEFAULT_GAIT), GAINS)


def test_a_run_searching_gains_writes_them_into_the_preset(tmp_path):
    """Kinematic (no balance): the gains cannot change a cost, but the run must still carry them
    from the space through CMA-ES, the report and the written preset's [balance]."""
    space = parse_space(BALANCE_SPACE, "b.toml")
    pool = LocalPool(2)
    try:
        rep = optimise(
            space, pool, tmp_path / "o", name="withgains", course="cheap", mode="kinematic",
            generations=2, popsize=4, seed=3, preset_dir=tmp_path / "p",
        )  # fmt: skip
    finally:
        pool.close()
    best = rep["best"]["gait"]
    gait, balance = split_candidate(best)
    assert set(balance) == {"k_ankle", "max_steer"}
    for name, v in balance.items():
        lo, hi = GAIN_RANGES[name]
        assert lo <= v <= hi
    written = read_preset("withgains", tmp_path / "p")
    assert written.balance == pytest.approx(balance, abs=1e-12)
    assert written.gait.step_time == pytest.approx(gait["step_time"], abs=1e-12)
    assert "[balance]" in (tmp_path / "p" / "withgains.toml").read_text()


def test_degrees_in_preset_files_are_the_shortest_that_load_back():
    """A preset's radians go to file in degrees: 3° is written 3.0 (math.degrees gives
    3.0000000000000004), and every value loads back within one ulp, most of them exactly."""
    import random

    from app.presets import _value

    assert _value(math.radians(3.0), True) == "3.0"
    assert _value(math.radians(38.002954808106296), True) == "38.002954808106296"
    assert _value(0.1, False) == "0.1" and _value(True, False) == "true"
    rng = random.Random(7)
    values = [rng.uniform(0.0, 1.5) for _ in range(2000)]
    back = [math.radians(float(_value(v, True))) for v in values]
    assert all(abs(b - v) <= math.ulp(v) for b, v in zip(back, values, strict=True))
    assert sum(b == v for b, v in zip(back, values, strict=True)) >= 0.85 * len(values)


def test_cma_stopping_on_its_own_criteria_ends_the_run_and_says_so(tmp_path, capsys):
    """Two gains in kinematic mode (no balance): every cost ties. cma's es.stop() said
    {'tolfun': 1e-11} after 3 generations and the loop ran on to --generations regardless."""
    space = parse_space(GAINS_ONLY, "flat.toml")
    pool = LocalPool(2)
    try:
        rep = optimise(
            space, pool, tmp_path / "o", name="flat", course="cheap", mode="kinematic",
            generations=40, popsize=4, seed=3, preset_dir=tmp_path / "p",
        )  # fmt: skip
    finally:
        pool.close()
    costs = {c for g in rep["generations"] for c in g["costs"]}
    assert len(costs) == 1  # flat: the gains change nothing without physics
    assert "tolfun" in rep["stopped"] and len(rep["generations"]) < 40
    said = capsys.readouterr().out
    assert "balance.k_yaw, balance.k_ankle change nothing in kinematic mode" in said
    assert f"CMA-ES stopped after {len(rep['generations'])} of 40 generations: tolfun" in said
    assert json.loads((tmp_path / "o" / "report.json").read_text())["stopped"] == rep["stopped"]


def test_the_report_is_written_last_and_names_the_preset_written(tmp_path, monkeypatch):
    """report.json was written before the preset: interrupted between them, it named a preset
    that did not exist."""
    import app.optimise.report

    space = parse_space(GAINS_ONLY, "two.toml")

    def killed(*_a, **_k):
        raise KeyboardInterrupt  # as Ctrl-C while the figure is drawn

    monkeypatch.setattr(app.optimise.report, "convergence_plot", killed)
    pool = LocalPool(2)
    try:
        with pytest.raises(KeyboardInterrupt):
            optimise(
                space, pool, tmp_path / "o", name="two", course="cheap", mode="kinematic",
                generations=1, popsize=4, seed=3, preset_dir=tmp_path / "p",
            )  # fmt: skip
        assert (tmp_path / "p" / "two.toml").is_file()
        assert not (tmp_path / "o" / "report.json").exists()
        monkeypatch.undo()
        rep = optimise(
            space, pool, tmp_path / "o", name="two", course="cheap", mode="kinematic",
            generations=1, popsize=4, seed=3, preset_dir=tmp_path / "p", resume=True,
        )  # fmt: skip
    finally:
        pool.close()
    assert rep["preset_file"] == str(tmp_path / "p" / "two.toml")
    assert json.loads((tmp_path / "o" / "report.json").read_text())["preset_file"]
