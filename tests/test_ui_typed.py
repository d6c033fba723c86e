"""Typed values reach the handlers as typed (browser-free).

The pose and push boxes were viser number boxes, which drop the "e" as it is typed: "1e300"
arrived as 1300, "1e-300" as -1300, "1e5" as 15 (applied: a target at the field's edge), and an
emptied or "abc" box sent nothing. They are text boxes read by ``handlers`` now.
"""

from __future__ import annotations

import math

import pytest
import viser

from app.commands import MoveObstacle, Push, SetTarget
from app.ui import handlers as h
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
