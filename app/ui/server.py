"""The browser playground: a viser server, one Session, a 50 Hz scene loop.

``serve()`` starts viser (127.0.0.1 by default; a busy port moves to the next), a ``Session`` of the
chosen scenario with its ticking thread, and a loop that poses the scene from the latest telemetry
snapshot at 50 Hz (plots and text panels at 10 Hz). Every user action goes through
``app.ui.handlers`` into ``Session.submit``; nothing here touches the engine or PyBullet.
Each frame draws what ``app.ui.timeline.Timeline`` says: the live snapshot, or while paused
the recorded instant the Scrub slider points at (the plots end at that instant too).
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from contextlib import nullcontext

import numpy as np
import viser

from app.commands import Command, LoadScenario, MoveObstacle, SetTarget
from app.errors import InvalidScenario
from app.pacing import run_paced
from app.scenario import DEFAULT_SCENARIO, list_scenarios, load_scenario
from app.session import Session
from app.soccer.live import SoccerSession, open_session
from app.stopping import stop_on_signals
from app.telemetry import Telemetry
from app.ui import handlers as h
from app.ui.gui import PlaygroundGui
from app.ui.plots import LivePlots
from app.ui.scene import PlaygroundScene, field_bounds, field_geometry
from app.ui.timeline import Timeline
from sim.gait.params import GaitParams

log = logging.getLogger(__name__)


class OneLinePerBadClient(logging.Filter):
    """Turn the websockets server's "connection handler failed" traceback (garbage frames from a
    client: ``KeyError: 'id'``, ``AssertionError``, ``msgspec.DecodeError``) into one line."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.exc_info and str(record.msg).startswith("connection handler failed"):
            exc = record.exc_info[1]
            record.msg = "dropped a websocket client that sent a bad frame: %s: %s"
            record.args = (type(exc).__name__, str(exc)[:200])
            record.exc_info = None
            record.exc_text = None
        return True


logging.getLogger("websockets.server").addFilter(OneLinePerBadClient())

SCENE_RATE_HZ = 50.0
#: Seconds behind schedule the scene loop still catches up (5 frames); later, it restarts.
SCENE_MAX_LAG = 0.1
PANEL_EVERY = 5  # plots and text panels every 5th frame: 10 Hz
DRAG_INTERVAL = 0.05  # [s] at most 20 SetTarget/MoveObstacle commands a second while dragging


class PlaygroundServer:
    """A running playground: ``.url``, ``.session``, ``.viser``, ``.stop()``."""

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 8080,
        scenario: str | None = None,
        mode: str | None = None,
    ) -> None:
        self.session: Session | SoccerSession = open_session(scenario or DEFAULT_SCENARIO, mode)
        self.viser = viser.ViserServer(host=host, port=port, label="Humanoid playground")
        self.viser.gui.configure_theme(control_width="large", dark_mode=False)
        self.url = f"http://{host}:{self.viser.get_port()}"
        if port and self.viser.get_port() != port:  # viser moves on to the next free port
            print(f"playground: port {port} is in use; serving on {self.viser.get_port()}")
        self._stop = threading.Event()
        self._target_throttle = h.DragThrottle(DRAG_INTERVAL)
        self._obstacle_throttle = h.DragThrottle(DRAG_INTERVAL)
        self._throttle_lock = threading.Lock()
        self._before_drag: Command | None = None  # where a refused drop puts the drag back
        self.frame_times: deque[float] = deque(maxlen=500)
        self.frame_durations: deque[float] = deque(maxlen=500)
        self.frames = 0

        tel = self.session.snapshot()
        self._field_kind = tel.field_kind
        self._scenario = tel.scenario
        self.scene = PlaygroundScene(
            self.viser,
            field_geometry(self.session.field),
            on_target=self._on_target,
            on_obstacle=self._on_obstacle,
        )
        self.gui = PlaygroundGui(
            self.viser,
            submit=self.submit,
            snapshot=lambda: self.session.snapshot(),
            bounds=self.bounds,
            gait_base=self.gait_base,
            scenarios=list_scenarios(),
            scenario=tel.scenario,
            selected_obstacle=lambda: self.scene.selected_obstacle,
        )
        with self.viser.gui.add_folder("Timeline"):
            self.timeline = Timeline(
                self.viser,
                recorder=lambda: self.session.telemetry_log,
                snapshot=self.session.snapshot,
                guarded=self.gui.guarded,
            )
        with self.viser.gui.add_folder("Plots"):
            self.plots = LivePlots(self.viser)

        self.session.start()
        self._loop = threading.Thread(target=self._run, name="playground-scene", daemon=True)
        self._loop.start()

    # ----------------------------------------------------------------- session access
    def submit(self, cmd: Command) -> None:
        """Put ``cmd`` on the session's queue (the only way the UI changes anything); loading a
        soccer scenario into a one-robot session (or back) starts the other kind of session."""
        if isinstance(cmd, LoadScenario) and self._swap_session(cmd.name):
            return
        self.session.submit(cmd)

    def _swap_session(self, name: str) -> bool:
        try:
            sc = load_scenario(name)
        except InvalidScenario:
            return False  # the session reports it
        soccer = sc.soccer is not None
        if soccer == isinstance(self.session, SoccerSession):
            return False
        new = SoccerSession(sc) if soccer else Session(sc)
        new.speed_factor = self.session.speed_factor  # the user's playback speed carries over
        old, self.session = self.session, new
        new.start()
        old.stop()
        return True

    def bounds(self) -> h.Bounds:
        """Where a target or obstacle may be placed on the current field."""
        return field_bounds(self.session.field)

    def gait_base(self, tel: Telemetry | None = None) -> GaitParams:
        """The gait the sliders start from and show (of ``tel``, default the latest snapshot):
        the one waiting for the next walk start if the user chose one while walking, else the
        one in force."""
        tel = tel or self.session.snapshot()
        return tel.gait_pending or tel.gait_params or self.session.params

    # ----------------------------------------------------------------- gizmo callbacks
    def _on_target(self, phase: h.DragPhase, position: np.ndarray, wxyz: np.ndarray) -> None:
        phase = h.DragPhase(phase)  # viser's and a caller's plain name too
        run = self.gui.guarded(lambda _e: self._target_command(phase, position, wxyz))
        run(None)

    def _target_command(
        self, phase: h.DragPhase, position: np.ndarray, wxyz: np.ndarray
    ) -> Command | None:
        tel = self.session.snapshot()
        if phase is h.DragPhase.START:  # where a refused drop puts the target back
            self._before_drag = SetTarget(*(float(v) for v in tel.target[:3]))
            return None
        now = time.monotonic()
        try:
            cmd = h.target_command(position, wxyz, self.bounds(), tel.obstacles)
        except h.UiInputError as e:
            if phase is h.DragPhase.END:
                self._undo_drag(self._target_throttle, e, now, "the target")
            raise
        with self._throttle_lock:
            if phase is h.DragPhase.END:
                return self._target_throttle.release(cmd, now)
            if not self.gui.auto_replan.value:
                return None  # without auto-replan the target moves on release only
            return self._target_throttle.offer(cmd, now)

    def _undo_drag(
        self, throttle: h.DragThrottle, refusal: h.UiInputError, now: float, what: str
    ) -> None:
        """A refused drop: the drag's accepted updates (auto-replan sends them as it goes) are
        undone, so ``what`` goes back to where the drag began, and the refusal says so. It
        used to stay at the last point the drag passed over, replanned to, while the message
        named the refused one."""
        before, self._before_drag = self._before_drag, None
        with self._throttle_lock:
            back = throttle.release(before, now) if before is not None else None
        if back is None or not self.gui.auto_replan.value:
            return  # nothing moved during the drag
        self.submit(back)
        refusal.args = (f"{refusal.args[0]} · {what} is back where the drag began",)

    def _on_obstacle(self, index: int, phase: h.DragPhase, position: np.ndarray) -> None:
        phase = h.DragPhase(phase)
        run = self.gui.guarded(lambda _e: self._obstacle_command(index, phase, position))
        run(None)

    def _obstacle_command(
        self, index: int, phase: h.DragPhase, position: np.ndarray
    ) -> Command | None:
        tel = self.session.snapshot()
        ob = tel.obstacles[index] if 0 <= index < len(tel.obstacles) else None
        if phase is h.DragPhase.START:
            self._before_drag = MoveObstacle(index, ob.x, ob.y) if ob is not None else None
            return None
        now = time.monotonic()
        try:
            cmd = h.move_obstacle_command(
                index,
                position,
                len(tel.obstacles),
                self.bounds(),
                obstacle=ob,
                free=h.keep_free(tel.pose, tel.target),
            )
        except h.UiInputError as e:
            if phase is h.DragPhase.END:
                self._undo_drag(self._obstacle_throttle, e, now, f"obstacle {index}")
            raise
        with self._throttle_lock:
            if phase is h.DragPhase.END:
                return self._obstacle_throttle.release(cmd, now)
            if not self.gui.auto_replan.value:
                return None
            return self._obstacle_throttle.offer(cmd, now)

    # ----------------------------------------------------------------- the loop
    def _frame(self, panels: bool) -> None:
        tel = self.session.snapshot()
        if tel.field_kind != self._field_kind:
            self.scene.rebuild_field(field_geometry(self.session.field))
            self._field_kind = tel.field_kind
        now = time.monotonic()
        self.gui.flush(now)  # slider commands whose slider settled
        with self._throttle_lock:
            pending = [t.flush(now) for t in (self._target_throttle, self._obstacle_throttle)]
        for cmd in pending:
            if cmd is not None:
                self.submit(cmd)
        live = tel
        tel = self.timeline.view(live)  # the live snapshot, or the instant scrubbed back to
        # One atomic block per frame: the clients get the frame as one message window, and
        # viser wakes its event loop once instead of once per property set.
        with self.viser.atomic():
            self.scene.update(tel)
            if panels:
                if tel.scenario != self._scenario:  # another scenario: the old line is not news
                    self._scenario = tel.scenario
                    self.gui.board.reset()
                # the sliders follow the session's gait (set only when it changed, see gui)
                self.gui.sync_controls(live, gait=self.gait_base(live))
                self.gui.update(tel)
                rows = self.timeline.plot_rows(tel)
                self.plots.update(rows)
                self.gui.balance_plot.update(rows)

    def _run(self) -> None:
        """The scene loop: :func:`app.pacing.run_paced` at ``SCENE_RATE_HZ`` on an absolute
        schedule. A frame late by up to ``SCENE_MAX_LAG`` is caught up by the next ones (before,
        every late frame restarted the schedule, so a physics tick holding the interpreter for a
        few ms cost the rate for good: 48 Hz with four robots); further behind, the schedule
        restarts rather than sending a burst of frames."""
        run_paced(
            self._timed_frame,
            self._stop,
            lambda: 1.0 / SCENE_RATE_HZ,
            lambda _e: log.exception("scene update failed"),
            max_lag=SCENE_MAX_LAG,
        )

    def _timed_frame(self) -> None:
        t0 = time.perf_counter()
        try:
            self._frame(panels=self.frames % PANEL_EVERY == 0)
        finally:
            self.frames += 1
            self.frame_durations.append(time.perf_counter() - t0)
            self.frame_times.append(time.monotonic())

    def scene_rate(self, window: float = 2.0) -> float:
        """Measured scene update rate [Hz] over the last ``window`` [s]."""
        times = [t for t in list(self.frame_times) if t >= time.monotonic() - window]
        if len(times) < 2:
            return 0.0
        return (len(times) - 1) / (times[-1] - times[0])

    def stop(self) -> None:
        """Stop the scene loop, the session and the viser server."""
        self._stop.set()
        self._loop.join(timeout=2.0)
        self.session.stop()
        self.viser.stop()


def serve(
    host: str = "127.0.0.1",
    port: int = 8080,
    scenario: str | None = None,
    mode: str | None = None,
    block: bool = True,
    stop: threading.Event | None = None,
) -> PlaygroundServer | None:
    """Start the playground and print its URL; with ``block`` run until SIGINT (Ctrl-C) or
    SIGTERM, then stop the scene loop, the session (and its planning worker) and viser, so the
    process exits 0 with no process left behind. A second signal during that exits at once.
    ``stop``: an event the caller's handlers already set on those signals (the command line
    installs them before importing this module); None returns when a signal during start-up
    took the planning worker down with it (a Ctrl-C to the terminal's process group)."""
    own = stop is None
    stop = threading.Event() if stop is None else stop
    # Handlers first (block only): a signal while starting up stops the server once it is built.
    with stop_on_signals(stop) if block and own else nullcontext():
        try:
            server = PlaygroundServer(host=host, port=port, scenario=scenario, mode=mode)
        except (EOFError, OSError):  # the forkserver died of the same signal: EOFError
            if not stop.is_set():
                raise
            print("playground: stopped while starting", flush=True)
            return None
        # flushed: a supervisor or a test reading the log waits for this line
        tel = server.session.snapshot()
        print(f"playground: {server.url}  (scenario {tel.scenario})", flush=True)
        if not block:
            return server
        try:
            while not stop.wait(0.5):
                pass
        finally:
            server.stop()
            print("playground: stopped")
    return server
