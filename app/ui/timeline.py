"""Pause and scrub: the last ``RECORD_SECONDS`` of telemetry, replayed at a chosen instant.

The session records one row per tick (``app.telemetry.TelemetryRecorder``: plotted signals,
per-foot contact and force, robot state). While the session is paused the Timeline folder's
slider picks an instant up to ``RECORD_SECONDS`` before the newest tick; the scene (robot, COM,
ZMP, COP, support polygon, foot contact) and the plots then show that instant, built by the pure
``instant_telemetry`` from the live snapshot and the recorded row. Play returns the slider to
0 s (live). The folder's button sends the recording to the browser as a CSV file.

``scrub_time`` and ``instant_telemetry`` are pure and tested without a browser; ``Timeline`` is
the thin viser binding.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
import viser

from app.errors import InvalidArgument, UiInputError
from app.telemetry import RECORD_SECONDS, Recording, Telemetry, TelemetryRecorder
from sim.physics.geometry import corners_hull

log = logging.getLogger(__name__)

#: Slider step [s] of the scrub timeline.
SCRUB_STEP = 0.1
#: Seconds of telemetry the plots show (the window ends at the instant shown).
PLOT_WINDOW = 6.0


def scrub_time(recording: Recording, offset: float) -> float:
    """The recorded time [s] ``offset`` [s] (≤ 0) before the newest row, clamped to the
    oldest row. Raises ``UiInputError`` for a non-finite or positive offset or an empty
    recording."""
    offset = float(offset)
    if not math.isfinite(offset) or offset > 1e-9:
        raise UiInputError(f"scrub offset must be a number ≤ 0 s, got {offset!r}")
    if len(recording) == 0:
        raise UiInputError("nothing recorded yet: play the session first")
    times = recording.times
    return float(min(max(times[-1] + offset, times[0]), times[-1]))


def support_polygon(sole_corners: np.ndarray, contact: tuple[bool, bool]) -> np.ndarray:
    """Convex hull (K, 2) of the loaded soles' recorded ground corners ``sole_corners``
    (2, 4, 2), K = 0 when no foot is loaded: the polygon the world measured
    (``Measurement.support_polygon``)."""
    return corners_hull(sole_corners, [k for k in range(2) if contact[k]])


def instant_telemetry(tel: Telemetry, recording: Recording, t: float) -> Telemetry:
    """``tel`` with the robot's state at recorded time ``t`` [s]: torso frame, joint angles,
    pose, measured COM, COP, per-foot force/contact/COP, soles, support polygon, the gait
    sample's COM and ZMPs, the recorded balance estimate and flag (``recorded_balance``; the
    live ``balance`` is dropped: the readout showed "balanced" beside a recorded fall), and
    ``history`` ending at ``t``. Target, obstacles and plan stay
    the live ones (what the session holds now)."""
    if len(recording) == 0:
        raise InvalidArgument("the recording is empty")
    row = recording.instant(recording.index_at(t))
    gait = tel.gait
    if gait is not None:
        com = np.array(gait.com, dtype=float)
        com[:2] = row.com_lip
        gait = replace(gait, t=row.t, com=com, zmp_desired=row.zmp_desired, zmp_lip=row.zmp_lip)
    names = row.joint_names if row.joint_names else tel.joint_names
    angles = row.joint_angles if row.joint_names else tel.joint_angles
    window = _window(recording, row.t)
    return replace(
        tel,
        t=row.t,
        # the Status line's speed and distance to the (live) target at the instant: they were
        # the live ones (0 m/s, 0 m beside a robot recorded mid-walk 14 m from the goal)
        speed=_recorded_speed(window),
        distance_to_goal=float(np.hypot(*(row.pose[:2] - np.asarray(tel.target)[:2]))),
        pose=row.pose,
        base_position=row.base_position,
        base_wxyz=row.base_wxyz,
        joint_names=names,
        joint_angles=angles,
        gait=gait,
        com_measured=row.com_measured,
        cop=row.cop,
        support_polygon=support_polygon(row.sole_corners, row.foot_contact),
        history=window.history.copy(),
        foot_force=row.foot_force,
        foot_contact=row.foot_contact,
        foot_cop=row.foot_cop,
        feet=row.feet,
        # the balance readout shows the instant's recorded estimate, not the live one
        balance=None,
        balance_flag=row.balance_flag,
        recorded_balance=(
            tuple(float(v) for v in row.balance) if np.isfinite(row.balance[0]) else None
        ),
    )


#: Seconds over which a scrubbed instant's speed is measured from the recorded poses.
SPEED_SPAN = 0.5


def _recorded_speed(window: Recording) -> float:
    """Ground speed [m/s] over the last ``SPEED_SPAN`` s of ``window``'s recorded poses (the
    live speed is smoothed over about as long); 0 with fewer than two rows."""
    t = window.times
    if len(window) < 2:
        return 0.0
    first = int(np.searchsorted(t, t[-1] - SPEED_SPAN - 1e-9))
    x, y = window.column("pose_x"), window.column("pose_y")
    span = float(t[-1] - t[first])
    return float(np.hypot(x[-1] - x[first], y[-1] - y[first]) / span) if span > 0 else 0.0


def _window(recording: Recording, t: float) -> Recording:
    """The rows of the ``PLOT_WINDOW`` [s] that ends at ``t`` [s]."""
    times = recording.times
    keep = (times <= t + 1e-9) & (times >= t - PLOT_WINDOW - 1e-9)
    return Recording(recording.columns, recording.units, recording.data[keep])


def csv_filename(tel: Telemetry) -> str:
    """Download name of the telemetry CSV: scenario, mode and the newest time."""
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in tel.scenario) or "session"
    return f"telemetry_{safe}_{tel.mode}_t{tel.t:.1f}s.csv"


class Timeline:
    """The Timeline folder: scrub slider (paused only), the instant shown, CSV download."""

    def __init__(
        self,
        server: viser.ViserServer,
        recorder: Callable[[], TelemetryRecorder],
        snapshot: Callable[[], Telemetry],
        guarded: Callable[[Callable[[Any], None]], Callable[[Any], None]],
    ) -> None:
        """``recorder()`` gives the session's current recorder (a Reset makes a new one);
        ``guarded`` wraps callbacks so that errors become the GUI's message line."""
        self._recorder = recorder
        self._snapshot = snapshot
        gui = server.gui
        self.slider = gui.add_slider(
            "Scrub [s]",
            min=-RECORD_SECONDS,
            max=0.0,
            step=SCRUB_STEP,
            initial_value=0.0,
            disabled=True,
            hint=f"pause, then look back up to {RECORD_SECONDS:g} s; Play returns to live",
        )
        self.label = gui.add_markdown("_live_")
        self.download = gui.add_button("Download telemetry CSV", icon=viser.Icon.DOWNLOAD)
        self.download.on_click(guarded(self._send_csv))
        self.csv_sent = 0
        self._paused = False
        self._cache: tuple[TelemetryRecorder, int, Recording] | None = None

    @property
    def offset(self) -> float:
        """The slider's offset [s] (≤ 0); 0 is live."""
        return float(self.slider.value)

    def view(self, tel: Telemetry) -> Telemetry:
        """What to draw for live snapshot ``tel``: itself (live, or Playing) or, paused with
        the slider below 0, the recorded instant the slider points at."""
        paused = not tel.playing
        if paused != self._paused:
            self._paused = paused
            if not paused and self.slider.value != 0.0:
                self.slider.value = 0.0  # Play returns to live
            self.slider.disabled = not paused
        if not paused or self.offset >= 0.0:
            self._label("_live_")
            return tel
        rec = self._paused_recording()
        if len(rec) == 0:
            self._label("_nothing recorded yet_")
            return tel
        shown = instant_telemetry(tel, rec, scrub_time(rec, self.offset))
        self._label(f"**t** {shown.t:.2f} s ({shown.t - float(rec.times[-1]):+.2f} s)")
        return shown

    def _paused_recording(self) -> Recording:
        """The whole recording, copied again only when the recorder got new rows (a Step)."""
        recorder = self._recorder()
        cache = self._cache
        if cache is None or cache[0] is not recorder or cache[1] != recorder.written:
            cache = self._cache = (recorder, recorder.written, recorder.recording())
        return cache[2]

    def plot_rows(self, shown: Telemetry) -> Recording:
        """The recorded rows the plots show: the ``PLOT_WINDOW`` ending at ``shown.t``."""
        return self._recorder().recording(PLOT_WINDOW, t_end=shown.t)

    def _label(self, text: str) -> None:
        if self.label.content != text:
            self.label.content = text

    def _send_csv(self, event: Any) -> None:
        client = getattr(event, "client", None)
        if client is None:
            raise UiInputError("no browser tab to send the CSV to")
        rec = self._recorder().recording()
        if len(rec) == 0:
            raise UiInputError("nothing recorded yet: play the session first")
        name = csv_filename(self._snapshot())
        client.send_file_download(name, rec.to_csv().encode(), save_immediately=True)
        self.csv_sent += 1
        log.info("sent %s (%d rows)", name, len(rec))
