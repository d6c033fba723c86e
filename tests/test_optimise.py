"""Issue 13: gait presets, search spaces and a short CMA-ES run (kinematic, cheap course) with
checkpoint and resume. Real cma, real engine, real spawned worker processes."""

from __future__ import annotations

import json
import math
from dataclasses import fields, replace
from pathlib import Path

import pytest

from app.cli import main
from app.errors import InvalidArgument, InvalidScenario
from app.gaitcheck import gait_refusal
from app.optimise.backends import LocalPool
from app.optimise.cmaes import CHECKPOINT, optimise
from app.optimise.harness import COURSES, INFEASIBLE_COST, evaluate_item, gait_values
from app.optimise.space import DEFAULT_SPACE, load_space, parse_space
from app.presets import list_presets, preset_text
from app.scenario import DEFAULT_GAIT, load_preset, parse_scenario
from sim.gait.params import PARAM_RANGES, GaitParams

BASE = """\
[robot]
x = 0.0
y = 0.0

[[goals]]
x = 1.0
y = 0.0
"""

#: A two-dimensional space: the cheap course's time depends on both.
SMALL_SPACE = """\
base = "default"
sigma = 0.3

[params.step_time]
low = 0.16
high = 0.26
start = 0.24

[params.max_step_x]
low = 0.04
high = 0.10
start = 0.05
"""


# ------------------------------------------------------------------------------------ presets


def test_paper_preset_is_exactly_the_papers_values():
    sc = parse_scenario(BASE + '[gait]\npreset = "paper"\n', "p.toml")
    assert sc.gait == GaitParams()
    for f in fields(GaitParams):
        assert getattr(sc.gait, f.name) == getattr(GaitParams(), f.name), f.name


def test_shipped_presets_load_and_default_matches_the_scenario_default():
    assert {"paper", "default", "fast"} <= set(list_presets())
    assert load_preset("default") == DEFAULT_GAIT
    for name in list_presets():
        assert isinstance(load_preset(name), GaitParams)


@pytest.mark.parametrize("name", list_presets())
def test_shipped_presets_pass_the_sessions_gait_check(name):
    # the UI's picker and the session apply a gait only after this dry run (app/gaitcheck.py)
    assert gait_refusal(load_preset(name)) is None


def test_a_gait_the_gait_check_refuses_is_infeasible_for_the_harness():
    # walkable as a straight 4 m walk, refused by the check's forward-then-sideways chain
    long_steps = replace(DEFAULT_GAIT, step_time=0.20, max_step_x=0.11)
    refusal = gait_refusal(long_steps)
    assert refusal is not None and "hip-ankle distance" in refusal
    r = evaluate_item(COURSES["cheap"][0], gait_values(long_steps), "kinematic")
    assert r.cost == INFEASIBLE_COST and r.error == f"gait check: {refusal}"
    ok = evaluate_item(COURSES["cheap"][0], gait_values(DEFAULT_GAIT), "kinematic")
    assert ok.error == "" and ok.cost < 10.0 and ok.position_error < 1e-3


def test_preset_keys_override_the_preset():
    sc = parse_scenario(BASE + '[gait]\npreset = "paper"\nstep_time = 0.2\n', "p.toml")
    assert sc.gait.step_time == 0.2
    assert sc.gait.max_step_turn == GaitParams().max_step_turn


def test_unknown_preset_names_file_line_and_key():
    text = BASE + '\n[gait]\nstep_time = 0.2\npreset = "nope"\n'
    with pytest.raises(InvalidScenario) as e:
        parse_scenario(text, "mine.toml")
    assert (e.value.path, e.value.line, e.value.key) == ("mine.toml", 11, "gait.preset")
    assert "unknown preset 'nope'" in str(e.value) and "paper" in str(e.value)
    assert str(e.value).startswith("mine.toml:11: [gait.preset]")


def test_preset_text_round_trips(tmp_path):
    g = GaitParams(step_time=0.2, max_step_turn=math.radians(25.0), alpha=33.3)
    (tmp_path / "x.toml").write_text(preset_text(g, 'a "quoted" description', "line 1\nline 2"))
    assert load_preset("x", tmp_path) == g


# ------------------------------------------------------------------------------ search spaces


@pytest.mark.parametrize("path", sorted(DEFAULT_SPACE.parent.glob("*.toml")), ids=lambda p: p.stem)
def test_shipped_spaces_are_inside_the_param_ranges_and_round_trip(path):
    from dataclasses import replace

    from app.optimise.harness import split_candidate
    from app.optimise.space import BALANCE_PREFIX
    from sim.balance.stabiliser import GAIN_RANGES, StabiliserGains

    space = load_space(path)
    assert len(space.dims) >= 5
    for d in space.dims:
        gain = d.name.startswith(BALANCE_PREFIX)
        lo, hi = GAIN_RANGES[d.name[len(BALANCE_PREFIX) :]] if gain else PARAM_RANGES[d.name]
        assert lo <= d.low < d.high <= hi and d.low <= d.start <= d.high
    n = len(space.dims)
    u = [(i + 1) / (n + 1) for i in range(n)]  # inside the unit cube for any n
    gait = space.decode(u)
    assert space.encode(gait) == pytest.approx(u, abs=1e-12)
    values, balance = split_candidate(space.decode(space.x0()))
    GaitParams(**values)
    replace(StabiliserGains(), **balance)
    from app.gaitcheck import gait_refusal

    # the search starts from a gait the session walks (the default space's start, 0.20 s with
    # 0.10 m steps at z_G 0.32 m, was refused: every start item cost 200 s)
    assert gait_refusal(GaitParams(**values)) is None


@pytest.mark.parametrize(
    ("text", "line", "key", "words"),
    [
        (SMALL_SPACE + "\n[params.stride]\nlow = 0.1\nhigh = 0.2\n", 14, "params.stride",
         "unknown parameter 'stride'"),
        (SMALL_SPACE.replace("high = 0.10", "high = 0.30"), 11, "params.max_step_x.high",
         "must be within 0.005 .. 0.25"),
        (SMALL_SPACE.replace("low = 0.16", "low = 0.30"), 6, "params.step_time.high",
         "must be above low"),
        (SMALL_SPACE.replace("start = 0.24", "start = 1e300"), 7, "params.step_time.start",
         "must be within 0.16 .. 0.26"),
        (SMALL_SPACE.replace('"default"', '"nope"'), 1, "base", "unknown preset 'nope'"),
        (SMALL_SPACE.replace("sigma = 0.3", "sigma = 1e-300"), 2, "sigma", "must be within"),
        ("extra = 1\n" + SMALL_SPACE, 1, "extra", "unknown key"),
        ('base = "default"\n', 1, "params", "two or more parameters"),
        # cma cannot search one dimension: a traceback from its internals at the first generation
        (SMALL_SPACE.split("[params.max_step_x]")[0], 4, "params", "this space has 1"),
        # cma caps the step at 1/3 of the bounds: 0.5 searched as 1/3, reported as 0.5
        (SMALL_SPACE.replace("sigma = 0.3", "sigma = 0.5"), 2, "sigma", "must be within"),
    ],
)  # fmt: skip
def test_bad_search_space_names_file_line_and_key(text, line, key, words):
    with pytest.raises(InvalidScenario) as e:
        parse_space(text, "space.toml")
    assert (e.value.path, e.value.key) == ("space.toml", key), str(e.value)
    assert e.value.line == line, str(e.value)
    assert words in str(e.value)


def test_bad_space_on_the_command_line_is_one_line_and_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL_SPACE.replace("max_step_x", "max_stepx"))
    out, presets = tmp_path / "out", tmp_path / "presets"
    argv = ["optimise", "--space", str(bad), "--out", str(out), "--preset-dir", str(presets)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "unknown parameter 'max_stepx'" in err and "bad.toml:" in err
    assert not out.exists() and not presets.exists()


# ------------------------------------------------------------------------------ optimisation


@pytest.fixture(scope="module")
def pool():
    p = LocalPool(2)
    yield p
    p.close()


def _run(
    space, pool, out: Path, presets: Path, generations: int, resume: bool = False, **kw
) -> dict:
    return optimise(
        space, pool, out, name="quick", course="cheap", mode="kinematic",
        generations=generations, popsize=6, seed=7, resume=resume, preset_dir=presets, **kw,
    )  # fmt: skip


def test_short_optimisation_improves_and_resume_is_identical(tmp_path, pool):
    space = parse_space(SMALL_SPACE, "small.toml")
    full = _run(space, pool, tmp_path / "full", tmp_path / "p1", 3)
    start, best = full["start"]["cost"], full["best"]["cost"]
    # the cheap course is 1 m forward and a 90 deg turn: its time, a few seconds, must drop
    assert best < start - 0.5, (start, best)
    assert len(full["generations"]) == 3
    # the balance switch is recorded (kinematic mode has no balance: the header says so)
    assert full["settings"]["stabilise"] is True and full["settings"]["mode"] == "kinematic"
    assert "no balance in kinematic mode" in (tmp_path / "p1" / "quick.toml").read_text()
    assert [g["best_so_far"] for g in full["generations"]] == sorted(
        (g["best_so_far"] for g in full["generations"]), reverse=True
    )
    # the preset, the report and the plot
    gait = load_preset("quick", tmp_path / "p1")
    assert gait == GaitParams(**full["best"]["gait"])
    assert json.loads((tmp_path / "full" / "report.json").read_text()) == json.loads(
        json.dumps(full)
    )
    png = (tmp_path / "full" / "convergence.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000

    # interrupted after 2 generations, resumed to 3: the same numbers, bit for bit
    part = _run(space, pool, tmp_path / "part", tmp_path / "p2", 2)
    assert part["generations"] == full["generations"][:2]
    assert (tmp_path / "part" / CHECKPOINT).is_file()
    resumed = _run(space, pool, tmp_path / "part", tmp_path / "p2", 3, resume=True)
    assert resumed["generations"] == full["generations"]
    assert resumed["best"] == full["best"] and resumed["start"] == full["start"]
    assert load_preset("quick", tmp_path / "p2") == gait


def test_validation_chooses_the_preset_among_the_start_and_each_new_best(tmp_path, pool):
    """cmaes.py "Validation": the candidates are the start and every new best so far, each also
    played on the validation course; the preset is the lowest train + validation total, the
    earliest on a tie, and a resumed run validates the same."""
    space = parse_space(SMALL_SPACE, "small.toml")
    rep = _run(space, pool, tmp_path / "v", tmp_path / "pv", 3, validate="cheap")
    v = rep["validation"]
    improvements = [
        g
        for i, g in enumerate(rep["generations"])
        if i == 0 or g["best_so_far"] < rep["generations"][i - 1]["best_so_far"]
    ]
    sources = [c["source"] for c in v["candidates"]]
    assert sources[0] == "start" and len(sources) >= 2
    assert [c["train_cost"] for c in v["candidates"]][1:] == [
        g["best_so_far"] for g in improvements if g["best_so_far"] < rep["start"]["cost"]
    ][: len(sources) - 1]
    for c in v["candidates"]:
        assert c["total"] == c["train_cost"] + c["validation_cost"] and c["validation_cost"] > 0
    totals = [c["total"] for c in v["candidates"]]
    assert v["chosen"] == sources[totals.index(min(totals))]
    assert load_preset("quick", tmp_path / "pv") == GaitParams(**v["gait"])
    header = (tmp_path / "pv" / "quick.toml").read_text()
    assert "validated on 'cheap'" in header
    assert f"Chosen among {len(sources)} candidates" in header and v["chosen"] in header
    with pytest.raises(InvalidArgument, match="unknown validation course"):
        _run(space, pool, tmp_path / "w", tmp_path / "pw", 1, validate="nowhere")
    assert not (tmp_path / "w").exists()
    _run(space, pool, tmp_path / "r", tmp_path / "pr", 2, validate="cheap")
    resumed = _run(space, pool, tmp_path / "r", tmp_path / "pr", 3, resume=True, validate="cheap")
    assert resumed["validation"] == v


def test_resume_with_other_settings_is_refused(tmp_path, pool):
    space = parse_space(SMALL_SPACE, "small.toml")
    with pytest.raises(InvalidArgument, match="no checkpoint"):
        _run(space, pool, tmp_path / "none", tmp_path / "p", 1, resume=True)
    assert not (tmp_path / "none").exists()  # a failed --resume leaves no empty folder
    _run(space, pool, tmp_path / "o", tmp_path / "p", 1)
    other = parse_space(SMALL_SPACE.replace("sigma = 0.3", "sigma = 0.2"), "small.toml")
    with pytest.raises(InvalidArgument, match="other settings"):
        _run(other, pool, tmp_path / "o", tmp_path / "p", 2, resume=True)
    with pytest.raises(InvalidArgument, match="balance switch"):
        _run(space, pool, tmp_path / "o", tmp_path / "p", 2, resume=True, stabilise=False)
    with pytest.raises(InvalidArgument, match="spread"):
        _run(space, pool, tmp_path / "o", tmp_path / "p", 2, resume=True, spread=2)


def test_a_spread_run_scores_the_mean_over_its_starts(tmp_path, pool):
    """cmaes.py "Spread": every item from N starts, the cost their mean. In the kinematic world a
    jittered start is the nominal task to 1e-9, so spread 2 retraces the spread-1 run; each
    candidate's items come item by item, nominal start first."""
    space = parse_space(SMALL_SPACE, "small.toml")
    one = _run(space, pool, tmp_path / "s1", tmp_path / "p1", 2)
    two = _run(space, pool, tmp_path / "s2", tmp_path / "p2", 2, spread=2)
    assert two["settings"]["spread"] == 2
    assert two["start"]["cost"] == pytest.approx(one["start"]["cost"], abs=1e-6)
    for a, b in zip(one["generations"], two["generations"], strict=True):
        assert b["costs"] == pytest.approx(a["costs"], abs=1e-6)
    names = [r["name"] for r in two["best"]["items"]]
    course = [it.name for it in COURSES["cheap"]]
    assert names == [n for c in course for n in (c, f"{c} (start 1)")]
    assert "each item from 2 starts" in (tmp_path / "p2" / "quick.toml").read_text()
    with pytest.raises(InvalidArgument, match="spread"):
        _run(space, pool, tmp_path / "s9", tmp_path / "p9", 1, spread=9)
    assert not (tmp_path / "s9").exists()


# ------------------------------------------------------------------------------ UI picker


def test_preset_command_and_unknown_preset_refused():
    from app.errors import InvalidCommand
    from app.presets import preset_command

    assert preset_command("paper").params == GaitParams()
    with pytest.raises(InvalidCommand, match="unknown gait preset 'nope'; one of default"):
        preset_command("nope")


def test_ui_preset_picker_sets_the_sessions_gait_and_the_sliders():
    import time

    from app.ui.gui import NO_PRESET
    from app.ui.server import PlaygroundServer

    srv = PlaygroundServer(port=0, mode="kinematic")
    try:
        picker = srv.gui.preset
        assert picker.options == (NO_PRESET, *list_presets())
        picker.value = "paper"
        # applied at once when the robot stands, else at its next walk start (the session's
        # info event says which); either way the session holds exactly the paper's gait
        for _ in range(200):
            held = (srv.session.params, getattr(srv.session, "_pending_params", None))
            if GaitParams() in held:
                break
            time.sleep(0.05)
        assert GaitParams() in held, srv.gui.message_md.content
        assert any("gait change" in e.message for e in srv.session.snapshot().events)
        srv.gui.sync_controls(srv.session.snapshot(), GaitParams())
        assert srv.gui.gait_values()["θmax [deg]"] == 40.0
        assert srv.gui.gait_values()["z_G [m]"] == 0.30
    finally:
        srv.stop()


def test_run_with_a_preset_walks_that_gait(tmp_path, capsys):
    argv = ["run", "paper_fig4_turn40", "--mode", "kinematic", "--out", str(tmp_path / "o")]
    assert main([*argv, "--preset", "nope"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "unknown gait preset 'nope'" in err
    assert not (tmp_path / "o").exists()
    times = {}
    for preset in ("paper", "default"):
        out = tmp_path / preset
        assert main(["run", "paper_fig4_turn40", "--mode", "kinematic", "--out", str(out),
                     "--preset", preset, "--workers", "1"]) == 0  # fmt: skip
        times[preset] = json.loads((out / "paper_fig4_turn40" / "metrics.json").read_text())
    # the same 40 deg turn: one 40 deg step pair (paper) against two 30 deg-limited ones
    assert times["paper"]["sim_time"] < times["default"]["sim_time"]


@pytest.mark.parametrize("item", COURSES["cheap"], ids=lambda it: it.name)
def test_a_jittered_start_is_the_same_task(item):
    """harness "Spread": a play from a start offset by <= 1 mm / 1 mrad measures from that start,
    so in the kinematic world (nothing chaotic) it gives the nominal result to 1e-9."""
    from app.optimise.harness import JITTER_POSITION, JITTER_YAW, jitter_pose

    assert jitter_pose(0) == (0.0, 0.0, 0.0)
    starts = {jitter_pose(k) for k in range(1, 6)}
    assert len(starts) == 5 and starts == {jitter_pose(k) for k in range(1, 6)}  # seeded
    for x, y, yaw in starts:
        assert max(abs(x), abs(y)) <= JITTER_POSITION and abs(yaw) <= JITTER_YAW
    gait = gait_values(DEFAULT_GAIT)
    nominal = evaluate_item(item, gait, "kinematic")
    for k in (1, 4):
        r = evaluate_item(item, gait, "kinematic", 1, True, k)
        assert r.time == nominal.time and r.fell == nominal.fell
        assert r.speed == pytest.approx(nominal.speed, abs=1e-9)
        assert r.position_error == pytest.approx(nominal.position_error, abs=1e-9)
        assert r.yaw_error_deg == pytest.approx(nominal.yaw_error_deg, abs=1e-7)
        assert r.cost == pytest.approx(nominal.cost, abs=1e-6)


def test_a_start_the_session_refuses_a_shipped_name_and_no_walkable_gait_write_no_preset(
    tmp_path, pool
):
    """Refused before anything is written: a space whose start the gait check refuses, and a
    shipped preset's name in the shipped folder (``--name default`` replaced the gait every
    scenario walks). A search whose best gait the check refuses writes its report but no
    preset (it wrote one the UI then refused, "forward nan m/s")."""
    from app.errors import NoWalkableGait
    from app.optimise.cmaes import _finish, _State, settings_for
    from app.presets import PRESET_DIR, SHIPPED_PRESETS

    assert set(SHIPPED_PRESETS) <= set(list_presets())
    refused = SMALL_SPACE.replace("high = 0.10\nstart = 0.05", "high = 0.14\nstart = 0.14")
    with pytest.raises(InvalidArgument, match="start .* is a gait the session refuses"):
        _run(parse_space(refused, "r.toml"), pool, tmp_path / "o1", tmp_path / "p1", 1)
    space = parse_space(SMALL_SPACE, "small.toml")
    with pytest.raises(InvalidArgument, match="--name default is a shipped preset"):
        optimise(space, pool, tmp_path / "o2", name="default", preset_dir=PRESET_DIR,
                 course="cheap", mode="kinematic", generations=1, popsize=2)  # fmt: skip
    assert not (tmp_path / "o1").exists() and not (tmp_path / "o2").exists()
    assert not (tmp_path / "p1").exists()
    out = tmp_path / "o3"
    _run(space, pool, out, tmp_path / "p3", 1)
    state = _State.load(out, settings_for(space, "cheap", "kinematic", 6, 7))
    bad = space.decode([0.0, 1.0]) | {"max_step_x": 0.14}  # 0.16 s steps of 0.14 m: refused
    state.best = (state.best[0], bad, state.best[2])
    (tmp_path / "p3" / "quick.toml").unlink()
    with pytest.raises(NoWalkableGait, match="no gait the session accepts was found"):
        _finish(state, space, out, "quick", preset_dir=tmp_path / "p3", chosen=None)
    assert not (tmp_path / "p3" / "quick.toml").exists() and (out / "report.json").is_file()
