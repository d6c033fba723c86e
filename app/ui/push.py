"""The Balance folder's push controls: direction, strength (checked as typed) and the button.

The strength is a number box, not a slider: viser clamps a slider's typed value into its range
and sends that, so "100" pushed 6 N s while the box still read 100. A typed strength outside
``handlers.PUSH_IMPULSE_RANGE`` is refused in the message line and the box returns to the last
accepted value; nothing is pushed until the button (``handlers.push_command``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import viser

from app.commands import Command
from app.ui import handlers as h


class PushControls:
    """The push's three controls in the folder being built on ``gui``."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self.direction = gui.add_dropdown(
            "Push direction", tuple(h.PUSH_DIRECTIONS), initial_value="forward"
        )
        lo, hi = h.PUSH_IMPULSE_RANGE
        self.strength = gui.add_number(
            "Push [N s]", h.PUSH_IMPULSE_DEFAULT, step=0.25,
            hint=f"impulse {lo:g}-{hi:g} N s, over {1e3 * h.PUSH_UI_DURATION:.0f} ms",
        )  # fmt: skip
        self.button = gui.add_button("Push")
        self._accepted = h.PUSH_IMPULSE_DEFAULT
        self._on_accepted: Callable[[], None] = lambda: None

    @property
    def controls(self) -> list[Any]:
        return [self.direction, self.strength, self.button]

    def bind(
        self,
        guarded: Callable[[Callable[[Any], Command | None]], Callable[[Any], None]],
        heading: Callable[[], float],
        accepted: Callable[[], None],
    ) -> None:
        """Wire the callbacks through the GUI's ``guarded`` (commands submitted, refusals shown);
        ``heading()`` is the robot's yaw [rad] the push's direction is relative to;
        ``accepted()`` clears a refusal once a strength is accepted (it sends no command)."""
        self._on_accepted = accepted
        self.strength.on_update(guarded(self._check_strength))
        self.button.on_click(
            guarded(
                lambda _e: h.push_command(
                    heading(), str(self.direction.value), float(self.strength.value)
                )
            )
        )

    def _check_strength(self, _event: Any) -> None:
        value = self.strength.value
        try:
            h.push_strength(value)
        except h.UiInputError:
            self.strength.value = self._accepted
            raise
        self._accepted = float(value)
        self._on_accepted()
