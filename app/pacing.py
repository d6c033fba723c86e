"""The tick loop and command drain that the one-robot session and the soccer session share.

``run_paced`` calls ``tick`` every ``period()`` seconds of wall time until ``stop`` is set: the
schedule is absolute (a slow tick is caught up by the next ones) and is dropped when it falls more
than ``MAX_LAG`` behind (after a pause of the process, say), so it never runs a burst of ticks.
``drain`` applies every queued command; a command that raises one of ``errors`` becomes a message
and the rest still apply. ``wait_for`` polls a condition another thread makes true (the drag
bench, the server and browser tests).
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable

from app.telemetry import EventKind

#: Seconds behind schedule after which the loop restarts its schedule from now.
MAX_LAG = 0.5


def run_paced(
    tick: Callable[[], None],
    stop: threading.Event,
    period: Callable[[], float],
    on_crash: Callable[[Exception], None],
    max_lag: float = MAX_LAG,
) -> None:
    """Call ``tick`` every ``period()`` [s] until ``stop`` is set; an exception out of ``tick``
    goes to ``on_crash`` and the loop goes on (the server never dies from a user action).
    Behind schedule by up to ``max_lag`` [s] the next calls come at once to catch up; beyond it
    the schedule restarts from now."""
    next_t = time.perf_counter()
    while not stop.is_set():
        try:
            tick()
        except Exception as e:  # noqa: BLE001 - reported by on_crash, the loop must go on
            on_crash(e)
        next_t += period()
        delay = next_t - time.perf_counter()
        if delay > 0:
            stop.wait(delay)
        elif delay < -max_lag:
            next_t = time.perf_counter()


def drain(
    cmds: queue.Queue,
    apply: Callable[[object], bool],
    errors: tuple[type[Exception], ...],
    on_error: Callable[[str], None],
) -> bool:
    """Apply every queued command with ``apply`` (True: a single step was asked for); returns
    whether any command asked for a step. ``errors`` raised by a command go to ``on_error``."""
    step = False
    while True:
        try:
            cmd = cmds.get_nowait()
        except queue.Empty:
            return step
        try:
            step |= apply(cmd)
        except errors as e:
            on_error(str(e))


class PacedLoop:
    """The background loop of a session (mixin): ticks at ``params.sample_time`` divided by the
    speed factor; a crash of a tick becomes an error event and pauses, it never ends the loop.
    ``_init_loop`` sets up its state; the session brings ``tick``, ``params`` and ``_event``."""

    def _init_loop(self) -> None:
        """The loop's state: lock, command queue, no thread yet, paused at ×1, stabiliser on."""
        self._lock = threading.RLock()
        self._cmds: queue.SimpleQueue = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.playing = False
        self.speed_factor = 1.0
        #: balance stabiliser on (physics mode; ``C.SetBalance`` switches it)
        self.stabilise = True

    def _loop(self) -> None:
        run_paced(self.tick, self._stop, self._period, self._crashed)

    def _start_loop(self, name: str) -> bool:
        """Start the loop thread ``name`` unless it runs; True if it was started. Needs
        ``_thread`` (None when not running)."""
        if self._thread is not None:
            return False
        self._stop.clear()
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()
        return True

    def _join_loop(self) -> None:
        """Stop the loop thread and wait for it (at most 5 s)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None

    def _period(self) -> float:
        """Wall time [s] between ticks at the current speed factor."""
        return self.params.sample_time / max(self.speed_factor, 1e-6)

    def _crashed(self, e: Exception) -> None:
        with self._lock:
            self._event(EventKind.ERROR, f"internal error: {type(e).__name__}: {e}")
            self.playing = False


def wait_for(pred: Callable[[], bool], timeout: float = 15.0, period: float = 0.05) -> bool:
    """Poll ``pred`` every ``period`` [s] until it holds (True) or ``timeout`` [s] passes
    (False)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(period)
    return False
