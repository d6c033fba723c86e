"""Numeric pose entry: type the target's pose or the selected obstacle's pose and size, Apply.

A thin binding of text inputs and an Apply button per object. Apply builds the command with
the same pure handlers a drag uses (``handlers.target_entry_command`` /
``handlers.obstacle_entry_command``), which read the typed text; a refusal becomes the message
line and the inputs return to what the session holds, so they never show a value that was not
accepted. The inputs follow the session (a drag, a timed event, a scenario load) whenever its
value changes.

Text inputs, not viser's number inputs: those drop the "e" of "1e300" as it is typed (their
Mantine box takes digits, "." and "-" only), so 1e300 arrived as 1300, 1e-300 as -1300 and 1e5
as 15 (on the field: applied), and an emptied or "abc" box sent nothing while Apply used the
value it held before.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from app.commands import Command
from app.scenario import ObstacleSpec
from app.telemetry import Telemetry
from app.ui import handlers as h
from planner.obstacles import ObstacleKind

#: Obstacle inputs: key -> (label, kinds it applies to).
OBSTACLE_FIELDS: dict[str, tuple[str, tuple[ObstacleKind, ...]]] = {
    "x": ("obstacle x [m]", (ObstacleKind.DISC, ObstacleKind.BOX)),
    "y": ("obstacle y [m]", (ObstacleKind.DISC, ObstacleKind.BOX)),
    "radius": ("radius [m]", (ObstacleKind.DISC,)),
    "size_x": ("size x [m]", (ObstacleKind.BOX,)),
    "size_y": ("size y [m]", (ObstacleKind.BOX,)),
    "yaw": ("obstacle yaw [deg]", (ObstacleKind.BOX,)),
}
#: Target inputs: key -> label.
TARGET_FIELDS: dict[str, str] = {
    "x": "target x [m]",
    "y": "target y [m]",
    "yaw": "target yaw [deg]",
}


def entry_text(v: float) -> str:
    """An input's text for the value ``v`` (already rounded for people): "12", "-14.41"."""
    v = float(v) + 0.0  # no "-0"
    text = f"{v:g}"
    return text if float(text) == v else repr(v)


def target_values(target: Any) -> dict[str, float]:
    """Input values (x, y [m], yaw [deg]) of a target (x, y, yaw [rad]), rounded for people."""
    x, y, yaw = (float(v) for v in target[:3])
    return {"x": round(x, 3), "y": round(y, 3), "yaw": round(math.degrees(yaw), 1)}


def obstacle_values(ob: ObstacleSpec) -> dict[str, float]:
    """Input values of an obstacle (lengths [m], yaw [deg]), rounded for people."""
    return {
        "x": round(ob.x, 3),
        "y": round(ob.y, 3),
        "radius": round(ob.radius, 3),
        "size_x": round(ob.size_x, 3),
        "size_y": round(ob.size_y, 3),
        "yaw": round(math.degrees(ob.yaw), 1),
    }


class PoseEntry:
    """Number inputs + Apply for the target and for the selected obstacle."""

    def __init__(
        self,
        snapshot: Callable[[], Telemetry],
        bounds: Callable[[], h.Bounds],
        selected_obstacle: Callable[[], int | None],
        guarded: Callable[[Callable[[Any], Command | None]], Callable[[Any], None]],
    ) -> None:
        self._snapshot = snapshot
        self._bounds = bounds
        self._selected = selected_obstacle
        self._guarded = guarded
        self.target: dict[str, Any] = {}
        self.obstacle: dict[str, Any] = {}
        self._shown_target: tuple[dict[str, float], int] | None = None
        self._shown_obstacle: tuple[int | None, ObstacleSpec | None] | None = None

    # ----------------------------------------------------------------- controls
    def add_target_controls(self, gui: Any) -> None:
        """The target's inputs and its Apply button, in the GUI's current folder."""
        values = target_values(self._snapshot().target)
        for key, label in TARGET_FIELDS.items():
            self.target[key] = gui.add_text(label, entry_text(values[key]))
        self.apply_target = gui.add_button("Apply target")
        self.apply_target.on_click(self._guarded(self._on_apply_target))
        self._shown_target = (values, self._snapshot().target_refusals)

    def add_obstacle_controls(self, gui: Any) -> None:
        """The selected obstacle's inputs and its Apply button, in the GUI's current folder."""
        self.obstacle_md = gui.add_markdown("_click an obstacle to edit it_")
        for key, (label, kinds) in OBSTACLE_FIELDS.items():
            self.obstacle[key] = gui.add_text(
                label, entry_text(0.0), visible=False, hint=f"for a {' or '.join(kinds)}"
            )
        self.apply_obstacle = gui.add_button("Apply obstacle", visible=False)
        self.apply_obstacle.on_click(self._guarded(self._on_apply_obstacle))

    # ----------------------------------------------------------------- callbacks
    def _on_apply_target(self, _event: Any) -> Command:
        tel = self._snapshot()
        v = {k: self.target[k].value for k in TARGET_FIELDS}
        try:
            return h.target_entry_command(v["x"], v["y"], v["yaw"], self._bounds(), tel.obstacles)
        except h.UiInputError:
            self._show_target(target_values(tel.target), tel.target_refusals)  # the session's
            raise

    def _on_apply_obstacle(self, _event: Any) -> Command:
        tel = self._snapshot()
        index = self._selected()
        values = {k: handle.value for k, handle in self.obstacle.items()}
        try:
            return h.obstacle_entry_command(
                index, tel.obstacles, self._bounds(), values, free=h.keep_free(tel.pose, tel.target)
            )
        except h.UiInputError:
            self._shown_obstacle = None  # re-show the session's values
            self.update(tel)
            raise

    # ----------------------------------------------------------------- refresh
    def _show_target(self, values: dict[str, float], refusals: int) -> None:
        for key, v in values.items():
            if self.target[key].value != entry_text(v):
                self.target[key].value = entry_text(v)
        self._shown_target = (values, refusals)

    def update(self, tel: Telemetry) -> None:
        """Show the session's target and selected obstacle when they changed, and the target
        again after the planner refused one (the refused target may never have been shown)."""
        values = target_values(tel.target)
        if self.target and (values, tel.target_refusals) != self._shown_target:
            self._show_target(values, tel.target_refusals)
        if not self.obstacle:
            return
        index = self._selected()
        ob = tel.obstacles[index] if index is not None and index < len(tel.obstacles) else None
        if self._shown_obstacle == (index, ob):
            return
        self._shown_obstacle = (index, ob)
        if ob is None:
            self.obstacle_md.content = "_click an obstacle to edit it_"
        else:
            what = "ball" if ob.is_ball else ob.kind
            self.obstacle_md.content = f"**obstacle {index}** ({what})"
        shown = obstacle_values(ob) if ob is not None else {}
        for key, (_label, kinds) in OBSTACLE_FIELDS.items():
            handle = self.obstacle[key]
            handle.visible = ob is not None and ob.kind in kinds
            if key in shown and handle.value != entry_text(shown[key]):
                handle.value = entry_text(shown[key])
        self.apply_obstacle.visible = ob is not None
