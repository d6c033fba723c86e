"""Typed values reach the handlers as typed (browser-free).

The pose and push boxes were viser number boxes, which drop the "e" as it is typed: "1e300"
arrived as 1300, "1e-300" as -1300, "1e5" as 15 (applied: a target at the field's edge), and an
emptied or "abc" box sent nothing. They are text boxes read by ``handlers`` now. A slider's
number box cannot be replaced: it clamps a typed value into the slider when it loses focus and
sends that end, and 1e300 (sent as 1300) typed into Budget applied 2 s; the clamp is undone, and
a value off the slider is refused (in beta's range, 1300 was applied).
"""

from __future__ import annotations

import asyncio
import math

import pytest
import viser

from app.commands import MoveObstacle, Push, SetGait, SetPlanner, SetTarget
from app.ui import handlers as h
from sim.gait.params import GaitParams
from tests import test_ui_scene
from tests.test_ui_scene import Recorder, build

server = test_ui_scene.server  # the same real viser server fixture

#: What the audit typed into every number box of the page.
TYPED = ("1e300", "-1e300", "1e-300", "1e5", "abc", "", "0.5")


@pytest.mark.parametrize(
    ("typed", "value"),
    [
        ("1e300", 1e300),
        ("-1e300", -1e300),
        ("1e-300", 1e-300),
        ("1e5", 1e5),
        (" 0.5 ", 0.5),
        ("abc", None),
        ("", None),
        ("1e400", None),  # beyond a float
        ("nan", None),
        ("-inf", None),
        (2.5, 2.5),
        (True, None),
    ],
)
def test_typed_value_reads_the_text_as_typed(typed: object, value: float | None) -> None:
    assert h.typed_value(typed) == value


def test_a_typed_value_is_named_as_typed() -> None:
    assert (h.as_typed("1e300"), h.as_typed(" -1e-300 "), h.as_typed(100.0)) == (
        "1e300",
        "-1e-300",
        "100",
    )
    assert (h.as_typed("abc"), h.as_typed("")) == ("'abc'", "''")
    assert len(h.as_typed("9" * 500)) == 40 and len(h.as_typed("x" * 500)) == 42


#: Target x typed (the session's target is (3, 0), yaw 0): the command, or the refusal's words.
TARGET_X = {
    "1e300": "target (+1e+300, +0.00) m is off the field",
    "-1e300": "target (-1e+300, +0.00) m is off the field",
    "1e-300": SetTarget(x=1e-300, y=0.0, yaw=0.0),
    "1e5": "target (+100000.00, +0.00) m is off the field",  # 15 before: applied
    "abc": "target x is not a number: 'abc'",
    "": "target x is empty: type a number",
    "0.5": SetTarget(x=0.5, y=0.0, yaw=0.0),
}


@pytest.mark.parametrize("typed", TYPED)
def test_a_typed_target_x_is_applied_or_refused_as_typed(
    server: viser.ViserServer, typed: str
) -> None:
    rec = Recorder()
    _scene, gui = build(server, rec)
    gui.update(rec.tel)
    box = gui.entry.target["x"]
    box.value = typed
    gui.entry.apply_target.value = True  # what a click does on the server side
    want = TARGET_X[typed]
    if isinstance(want, SetTarget):
        assert rec.commands == [want] and rec.commands[0].x == float(typed)  # exactly
        return
    assert rec.commands == [], rec.commands  # nothing changes
    assert want in gui.message_md.content, gui.message_md.content
    assert box.value == "3"  # back to the session's target x


def test_a_typed_obstacle_is_refused_as_typed(server: viser.ViserServer) -> None:
    rec = Recorder()
    scene, gui = build(server, rec)
    scene.update(rec.tel)
    scene.select_obstacle(0)
    gui.update(rec.tel)
    e = gui.entry
    for key, typed, words in (
        ("x", "1e5", "obstacle (+100000.00, +0.80) m would be off the field"),  # 15 before
        ("radius", "-1e300", "obstacle radius = -1e+300 is outside"),
        ("radius", "abc", "obstacle radius is not a number: 'abc'"),
    ):
        e.obstacle[key].value = typed
        e.apply_obstacle.value = True
        assert words in gui.message_md.content, gui.message_md.content
        assert rec.commands == [] and e.obstacle[key].value in ("1.5", "0.2")
    e.obstacle["radius"].value = "1e-300"  # inside the planner's (0, 3] m: taken as typed
    e.apply_obstacle.value = True
    assert rec.commands[-1] == MoveObstacle(index=0, x=1.5, y=0.8, radius=1e-300)


def pushed(rec: Recorder) -> list[float]:
    """The impulses [N s] of the pushes submitted."""
    return [math.hypot(c.fx, c.fy) * c.duration for c in rec.commands if isinstance(c, Push)]


def test_push_strength_is_checked_once_typing_pauses_and_the_box_is_left_as_typed(
    server: viser.ViserServer,
) -> None:
    """Typing "0.5" sent "0" first: it was refused and the box reset to 1 under the user's
    fingers, so the ".5" that followed made "1.5", accepted and pushed."""
    rec = Recorder()
    _scene, gui = build(server, rec)
    box = gui.push.strength
    box.value = "0"
    gui.flush(math.inf)  # typing paused
    assert "push strength must lie in [0.25, 6] N s, got 0" in gui.message_md.content
    assert box.value == "0"  # not rewritten: the user may go on typing
    box.value = "0.5"
    gui.flush(math.inf)
    assert "push strength" not in gui.message_md.content  # accepted
    gui.push.button.value = True
    assert pushed(rec) == [pytest.approx(0.5, abs=1e-12)]


@pytest.mark.parametrize("typed", TYPED)
def test_push_refuses_a_bad_typed_strength_and_puts_the_last_accepted_one_back(
    server: viser.ViserServer, typed: str
) -> None:
    rec = Recorder()
    _scene, gui = build(server, rec)
    box = gui.push.strength
    box.value = "2.5"
    gui.push.button.value = True  # pushed: 2.5 is the last accepted strength
    box.value = typed
    gui.push.button.value = True
    if typed == "0.5":
        assert pushed(rec) == [pytest.approx(2.5), pytest.approx(0.5)] and box.value == "0.5"
        return
    assert pushed(rec) == [pytest.approx(2.5)]  # nothing more
    assert f"got {h.as_typed(typed)}" in gui.message_md.content, gui.message_md.content
    assert box.value == "2.5"
    gui.flush(math.inf)  # the strength put back is not checked again (it cleared the line)
    assert f"got {h.as_typed(typed)}" in gui.message_md.content, gui.message_md.content


class FromTab:
    """The event viser hands a callback for a message from a browser tab."""

    def __init__(self, target: object) -> None:
        self.client, self.target = object(), target


def box_sends(gui, slider, *values: float) -> None:
    """``slider``'s number box sends ``values`` in turn, as viser delivers them: the handle
    takes each (its plain callbacks run), then the GUI's async callback is awaited."""
    for v in values:
        slider.value = v
        asyncio.run(gui.settling.box_sent(FromTab(slider)))


def test_unclamped_takes_back_the_box_clamp_only() -> None:
    assert h.unclamped(1300.0, 2.0, 0.05, 2.0) == 1300.0  # the clamp after 1300
    assert h.unclamped(-1300.0, 0.05, 0.05, 2.0) == -1300.0
    assert h.unclamped(1.5, 2.0, 0.05, 2.0) == 2.0  # dragged to the end
    assert h.unclamped(1300.0, 1.0, 0.05, 2.0) == 1.0  # typed on after the overshoot
    typed = h.TypedSliders()
    typed.seen("Budget [s]", 1300.0)
    typed.seen("Budget [s]", 2.0)
    assert typed.typed("Budget [s]", 2.0, 0.05, 2.0) == 1300.0
    assert typed.typed("Budget [s]", 2.0, 0.05, 2.0) == 2.0  # the history went with the answer
    typed.seen("Budget [s]", 1300.0)
    typed.seen("Budget [s]", 2.0)
    assert typed.typed("Budget [s]", 0.3, 0.05, 2.0) == 0.3  # the server set it since


def test_a_value_typed_beyond_a_slider_is_checked_not_its_clamp(
    server: viser.ViserServer,
) -> None:
    """1e300 typed into Budget's box reached the server as 1, 1300 and, once the box lost
    focus, 2 (its clamp to the slider): 2 s was applied. Now 1300 is what is checked: refused,
    off the slider, as a value inside the gait's range is (beta took 1300)."""
    rec = Recorder()
    _scene, gui = build(server, rec)
    gui.sync_controls(rec.tel, gait=GaitParams())
    box_sends(gui, gui.time_limit, 1.0, 1300.0, 2.0)
    gui.flush(math.inf)
    assert rec.commands == [] and "Budget [s] must lie in [0.05, 2] on its slider, got 1300" in (
        gui.message_md.content
    )
    gui.sync_controls(rec.tel, gait=GaitParams())
    assert gui.time_limit.value == rec.tel.planner_time_limit  # back to the session's 0.2 s
    box_sends(gui, gui.gait["z_G [m]"], -1.0, -13.0, -1300.0, 0.15)  # "-1e300"
    gui.flush(math.inf)
    assert rec.commands == [] and "z_G [m] must lie in [0.15, 0.4] on its slider, got -1300" in (
        gui.message_md.content
    )
    gui.sync_controls(rec.tel, gait=GaitParams())
    assert gui.gait["z_G [m]"].value == GaitParams().com_height
    # beta 1300 lies inside the gait's range (<= 1e6) but off its slider [0.05, 5]: refused
    box_sends(gui, gui.gait["β [s²/m²]"], 1.0, 13.0, 130.0, 1300.0, 5.0)
    gui.flush(math.inf)
    assert rec.commands == [] and "got 1300" in gui.message_md.content
    gui.sync_controls(rec.tel, gait=GaitParams())
    box_sends(gui, gui.gait["T_st [s]"], 0.35)  # typed on the slider
    gui.flush(math.inf)
    assert isinstance(rec.commands[-1], SetGait) and rec.commands[-1].params.step_time == 0.35
    # the slider dragged to its end is the end
    box_sends(gui, gui.clearance, 0.45, 0.5)
    gui.flush(math.inf)
    assert rec.commands[-1] == SetPlanner(clearance=0.5)


def test_a_slider_waits_while_its_box_holds_a_value_beyond_it(server: viser.ViserServer) -> None:
    """Checked 0.4 s after a key, "1" of "1e300" was applied to z_G (inside the gait's range)
    and "-1" of "-1e300" refused, the slider's snap back landing in the text being typed. A
    value beyond the slider is typing in progress: it waits for the box's clamp on blur."""
    import time

    from app.ui.settle import BOX_FOCUS_WAIT

    rec = Recorder()
    _scene, gui = build(server, rec)
    gui.sync_controls(rec.tel, gait=GaitParams())
    box_sends(gui, gui.gait["z_G [m]"], 1.0)  # beyond the slider's [0.15, 0.4]
    gui.flush(time.monotonic() + 1.0)  # a pause after the "1"
    assert rec.commands == [] and gui.message_md.content == ""
    box_sends(gui, gui.gait["z_G [m]"], 13.0, 0.4)  # "13", then the box's clamp on blur
    gui.flush(time.monotonic() + 1.0)
    assert rec.commands == [] and "z_G [m] must lie in [0.15, 0.4] on its slider, got 13" in (
        gui.message_md.content
    )
    gui.sync_controls(rec.tel, gait=GaitParams())
    box_sends(gui, gui.clearance, 13.0)  # and focus kept: checked after BOX_FOCUS_WAIT
    gui.flush(time.monotonic() + 1.0)
    assert "clearance" not in gui.message_md.content
    gui.flush(time.monotonic() + BOX_FOCUS_WAIT + 0.1)
    assert rec.commands == [] and "Clearance [m] must lie in [0, 0.5] on its slider, got 13" in (
        gui.message_md.content
    )


@pytest.mark.parametrize(
    ("value", "words"),
    [(0.05, None), (2.0, None), (1300.0, "got 1300"), (-1300.0, "got -1300"), (math.nan, "nan")],
)
def test_a_slider_entry_must_lie_on_the_slider(value: float, words: str | None) -> None:
    if words is None:
        assert h.slider_entry("Budget [s]", value, 0.05, 2.0) == value
        return
    with pytest.raises(h.UiInputError, match="Budget .s. must lie in .0.05, 2. on its slider"):
        h.slider_entry("Budget [s]", value, 0.05, 2.0)
