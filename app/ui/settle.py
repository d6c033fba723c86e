"""Commands built from GUI controls once they settle, and what the sliders' number boxes typed.

Viser sends a slider's every step and a box's every keystroke: typing "100" applied a budget of
1 s and then 10 s before 100 was refused. So a control's callback only notes the change
(``SettledCommands.callback``); the command is built from the controls' values once they have not
moved for ``SLIDER_SETTLE`` (``flush``, every frame). A slider's number box clamps a value typed
beyond the slider into it when it loses focus and sends that end as if chosen (1e300 typed into
z_G applied 0.4): the box's sends are noted in message order (``box_sent``,
``handlers.TypedSliders``), the value typed is checked instead of its clamp, and it must lie on
the slider as shown (``handlers.slider_entry``). The validation itself stays in
:mod:`app.ui.handlers`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from typing import Any

import viser

from app.commands import Command
from app.ui import handlers as h

#: A slider's command is sent once the slider has not moved for this long [s] (``callback``).
SLIDER_SETTLE = 0.4
#: ... or, while its number box holds a value typed beyond the slider (``h.TypedSliders.typing``),
#: once the box has lost focus (it then sends its clamp) or after this long [s].
BOX_FOCUS_WAIT = 5.0

Make = Callable[[], Command | None]


class SettledCommands:
    """The commands waiting for their controls to settle: key -> (builder, last change, the
    sliders that changed). ``guarded(fn)`` wraps a callback as the GUI does (its command
    submitted, a refusal shown), ``set_quietly(handle, value)`` sets a control without its
    callbacks, ``syncing()`` is true while the GUI itself sets controls."""

    def __init__(
        self,
        guarded: Callable[[Callable[[Any], Command | None]], Callable[[Any], None]],
        set_quietly: Callable[[Any, Any], None],
        syncing: Callable[[], bool],
    ) -> None:
        self._guarded, self._set_quietly, self._syncing = guarded, set_quietly, syncing
        self._waiting: dict[str, tuple[Make, float, dict[str, Any]]] = {}
        self._typed = h.TypedSliders()  # what the sliders' number boxes sent
        self._lock = threading.Lock()

    async def box_sent(self, event: Any) -> None:
        """Note what a slider's number box sent (``h.TypedSliders``). Async: viser awaits it
        on its event loop in the order the messages came, so the value read is this message's
        (a plain callback runs later in a thread pool and may read the next one)."""
        if event.client is not None:  # not the server's own setting
            self._typed.seen(event.target.label, float(event.target.value))

    def callback(self, key: str, make: Make) -> Callable[[Any], None]:
        """A control callback that waits for the control to settle (``SLIDER_SETTLE``): the
        command ``make`` builds from the controls' values then is submitted by :meth:`flush`."""

        def changed(event: Any) -> None:
            if self._syncing():
                return
            handle = getattr(event, "target", None)
            with self._lock:
                sliders = self._waiting.get(key, (make, 0.0, {}))[2]
                if isinstance(handle, viser.GuiSliderHandle):
                    sliders[handle.label] = handle
                self._waiting[key] = (make, time.monotonic(), sliders)

        return changed

    def flush(self, now: float) -> None:
        """Submit the commands whose controls settled by ``now`` [s, monotonic] (``math.inf``
        submits every waiting one). A slider whose number box clamped a typed value into the
        slider gets the typed value back first (``h.unclamped``), so that value is what is
        checked. A value off its slider is refused (``h.slider_entry``)."""
        with self._lock:
            due = [
                k
                for k, (_m, t, sliders) in self._waiting.items()
                if now - t >= SLIDER_SETTLE
                and (now - t >= BOX_FOCUS_WAIT or not self._typing(sliders.values()))
            ]
            waiting = [self._waiting.pop(k) for k in due]
        for make, _t, sliders in waiting:
            for slider in sliders.values():
                value = float(slider.value)
                typed = self._typed.typed(slider.label, value, slider.min, slider.max)
                if typed != value:
                    self._set_quietly(slider, typed)
            self._guarded(lambda _e, make=make, s=sliders: _on_sliders(s.values(), make))(None)

    def _typing(self, sliders: Iterable[viser.GuiSliderHandle]) -> bool:
        """Whether one of ``sliders``' number boxes is still being typed in."""
        return any(self._typed.typing(s.label, float(s.value), s.min, s.max) for s in sliders)


def _on_sliders(sliders: Iterable[viser.GuiSliderHandle], make: Make) -> Command | None:
    """``make()``, once every one of ``sliders`` lies on its slider (``h.slider_entry``)."""
    for s in sliders:
        h.slider_entry(s.label, float(s.value), s.min, s.max)
    return make()
