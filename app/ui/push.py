"""The Balance folder's push controls: direction, strength (checked as typed) and the button.

The strength is a text box read by ``handlers.push_strength``. Not a slider: viser clamps a
slider's typed value into its range and sends that, so "100" pushed 6 N s while the box still
read 100. Not a number box either: viser's drops the "e" of "1e300" as it is typed and sent 1300.
Once typing pauses (the GUI's ``settled``), a strength outside ``handlers.PUSH_IMPULSE_RANGE``
is refused in the message line, the text left as typed: the box is never rewritten under the
user's fingers (a strength reset while "0.5" was typed became "1.5", accepted). The Push button
pushes the box's strength (``handlers.push_command``) or, when it is refused, pushes nothing and
puts the last accepted strength back in the box.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import viser

from app.commands import Command, Push
from app.ui import handlers as h
from app.ui.entry import entry_text

Guard = Callable[[Callable[[Any], Command | None]], Callable[[Any], None]]
Settle = Callable[[str, Callable[[], Command | None]], Callable[[Any], None]]


class PushControls:
    """The push's three controls in the folder being built on ``gui``."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self.direction = gui.add_dropdown(
            "Push direction", tuple(h.PUSH_DIRECTIONS), initial_value="forward"
        )
        lo, hi = h.PUSH_IMPULSE_RANGE
        self.strength = gui.add_text(
            "Push [N s]", entry_text(h.PUSH_IMPULSE_DEFAULT),
            hint=f"impulse {lo:g}-{hi:g} N s, over {1e3 * h.PUSH_UI_DURATION:.0f} ms",
        )  # fmt: skip
        self.button = gui.add_button("Push")
        self._accepted = h.PUSH_IMPULSE_DEFAULT
        self._on_accepted: Callable[[], None] = lambda: None
        self._put_back: str | None = None  # the text a refused Push put in the box

    @property
    def controls(self) -> list[Any]:
        return [self.direction, self.strength, self.button]

    def bind(
        self,
        guarded: Guard,
        settled: Settle,
        heading: Callable[[], float],
        accepted: Callable[[], None],
    ) -> None:
        """Wire the callbacks through the GUI's ``guarded`` (commands submitted, refusals shown)
        and ``settled`` (the strength is checked once typing pauses); ``heading()`` is the
        robot's yaw [rad] the push's direction is relative to; ``accepted()`` clears a refusal
        once a strength is accepted (it sends no command)."""
        self._on_accepted = accepted
        self.strength.on_update(settled("push strength", self._check_strength))
        self.button.on_click(guarded(lambda _e: self._push(heading())))

    def _check_strength(self) -> None:
        """The typed strength, checked: accepted, or refused with the text left as typed. The
        strength a refused Push put back is not checked (that would clear the refusal)."""
        put_back, self._put_back = self._put_back, None
        if self.strength.value == put_back:
            return
        self._accepted = h.push_strength(self.strength.value)
        self._on_accepted()

    def _push(self, yaw: float) -> Push:
        try:
            self._accepted = h.push_strength(self.strength.value)
        except h.UiInputError:
            self._put_back = entry_text(self._accepted)
            self.strength.value = self._put_back
            raise
        return h.push_command(yaw, str(self.direction.value), self._accepted)
