"""What each browser tab sees: its camera (preset views, follow mode) and the scene's layers.

One ``Viewer`` per viser server (``Viewer.of(server)``): the scene registers its layer frames
and calls ``update(tel)`` every frame; the GUI puts the camera buttons, the follow checkbox and
the layer checkboxes in its folders (``add_camera_controls`` / ``add_layer_controls``). The
camera math is ``app.ui.camera`` (pure, unit-tested); here it is only applied to clients.

- A new tab opens on the overview (robot, path and target in the free canvas). viser's
  ``initial_camera`` carries it, so the first frame is right and ⚙ → Reset View returns to the
  current overview; it is applied again to the tab's own camera ``SETTLE`` seconds after the
  connection, after anything else the server's connect callbacks did to that camera.
- The preset buttons move the camera of the tab that clicked.
- Following keeps every tab's orbit centre at the same place relative to the robot (where it
  was when following started, or where the last preset put it) and the eye at the tab's own
  offset from that centre, so the user's orbit and zoom are kept while the robot walks; a tab
  that does not see the robot when following is switched on gets the overview first. The eye
  is set from the robot's pose each frame, not moved by the robot's motion: viser's copy of a
  tab's camera is overwritten by the tab's reports, which lag behind what was last sent, so
  increments would be lost (measured: the robot fell 7 m behind in 6 s at ×4). Nor is the
  eye's offset read back from that copy: a report landing in the middle of a move tears it
  (``camera.EyeOffset``), so each tab's offset is kept here and changed only by a report of an
  eye the server never sent (the user's orbit or zoom).
"""

from __future__ import annotations

import threading
import time
import weakref
from typing import Any

import numpy as np
import viser

from app.errors import InvalidArgument
from app.telemetry import Telemetry
from app.ui import camera as cam
from app.ui import handlers as h
from planner.field import Field

#: [s] after a tab connects when its camera is set to the overview (see the module docstring).
SETTLE = 0.3
#: The camera buttons: label -> preset of ``app.ui.camera``.
CAMERA_BUTTONS: dict[str, cam.Preset] = {
    "Overview": cam.Preset.OVERVIEW,
    "Robot": cam.Preset.CLOSEUP,
    "Feet": cam.Preset.FEET,
    "Field": cam.Preset.FIELD,
}
#: After a preset, following keeps the preset's eye offset and orbit-centre height rather than
#: the tab's reports until a report shows the preset (one sent before the preset arrived would
#: undo it; a slow software-rendered tab reports seconds late), at most HOLD [s].
HOLD = 5.0
#: How close [m] and how far the orbit may zoom (a sole up close; the whole field).
ORBIT_DISTANCE = (0.15, 80.0)


class Viewer:
    """Camera presets, follow mode and layer visibility for every tab of one viser server."""

    _registry: weakref.WeakKeyDictionary[viser.ViserServer, Viewer] = weakref.WeakKeyDictionary()
    _registry_lock = threading.Lock()

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.follow = False
        self.layers: dict[str, Any] = {}  # layer name -> scene frame handle (parent of its nodes)
        self.layer_labels: dict[str, str] = {}
        #: the robots of a match whose footprints are hidden (their Layers checkbox is off)
        self.hidden_footprints: frozenset[int] = frozenset()
        #: half length, half width, border [m] of the field the "Field" preset frames: the
        #: default field until the scene loads its scenario's
        default = Field.robocup3d()
        self.field_size = (0.5 * default.length, 0.5 * default.width, default.border)
        self._tel: Telemetry | None = None
        self._pending: dict[int, float] = {}
        self._focus: dict[int, np.ndarray] = {}  # client -> orbit centre - robot (x, y) [m]
        self._held: dict[int, tuple[np.ndarray, np.ndarray, float]] = {}  # eye, centre, time
        self._eye: dict[int, cam.EyeOffset] = {}  # client -> the eye offset following keeps
        self._unheard: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # last report while held
        self._initial: cam.View | None = None
        self._initial_at = -np.inf
        self.follow_box: viser.GuiCheckboxHandle | None = None
        # Button callbacks (viser's thread pool) and following (the scene loop) both move
        # cameras; one move must not read a camera another has half set.
        self._camera_lock = threading.RLock()
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(self._on_disconnect)

    @classmethod
    def of(cls, server: viser.ViserServer) -> Viewer:
        """The viewer of ``server`` (created on first use)."""
        with cls._registry_lock:
            viewer = cls._registry.get(server)
            if viewer is None:
                viewer = cls._registry[server] = cls(server)
            return viewer

    # ----------------------------------------------------------------- layers
    def add_layer(self, name: str, label: str, visible: bool = True) -> Any:
        """A frame ``/layers/<name>`` whose children form a layer the GUI can hide."""
        frame = self.server.scene.add_frame(f"/layers/{name}", show_axes=False, visible=visible)
        self.layers[name] = frame
        self.layer_labels[name] = label
        return frame

    def set_layer(self, name: str, visible: bool) -> None:
        """Show or hide layer ``name`` in every tab."""
        self.layers[name].visible = bool(visible)

    def show_footprints(self, index: int, visible: bool, n_robots: int) -> None:
        """Show or hide robot ``index``'s footprints in every tab (``handlers.footprints_hidden``
        checks the index)."""
        self.hidden_footprints = h.footprints_hidden(
            self.hidden_footprints, index, visible, n_robots
        )

    def add_layer_controls(self, gui: Any) -> dict[str, viser.GuiCheckboxHandle]:
        """One checkbox per registered layer, in the GUI's current folder."""
        boxes = {}
        for name, label in self.layer_labels.items():
            box = gui.add_checkbox(label, bool(self.layers[name].visible))
            box.on_update(lambda _e, n=name, b=box: self.set_layer(n, b.value))
            boxes[name] = box
        return boxes

    # ----------------------------------------------------------------- camera controls
    def add_camera_controls(self, gui: Any) -> None:
        """The camera buttons and the follow checkbox, in the GUI's current folder."""
        buttons = gui.add_button_group("Camera", tuple(CAMERA_BUTTONS))
        buttons.on_click(lambda e: self._on_button(e.client, e.target.value))
        self.follow_box = gui.add_checkbox(
            "Follow robot", self.follow, hint="keep the robot framed; orbit and zoom still work"
        )
        self.follow_box.on_update(lambda e: self.set_follow(bool(e.target.value)))

    def _on_button(self, client: viser.ClientHandle | None, label: str) -> None:
        preset = CAMERA_BUTTONS.get(label)
        if client is not None and preset is not None:
            self.show_preset(client, preset)

    def set_follow(self, on: bool) -> None:
        """Switch following on or off (all tabs); a tab not seeing the robot gets the overview."""
        self.follow = on
        if not on or self._tel is None:
            return
        for c in self.server.get_clients().values():
            with self._camera_lock:
                if self._pending_preset(c) is not None:
                    continue  # a preset on its way set the focus; the tab's report is older
            if not self.sees_robot(c):
                self.show_preset(c, cam.Preset.OVERVIEW)
            else:
                with self._camera_lock:
                    self._keep_focus(c, c.camera.look_at)

    # ----------------------------------------------------------------- views
    def view(self, preset: cam.Preset, lens: cam.Lens, tel: Telemetry | None = None) -> cam.View:
        """The ``preset`` view of ``tel`` (default: the latest telemetry) through ``lens``."""
        try:
            preset = cam.Preset(preset)
        except ValueError:
            choices = ", ".join(cam.Preset)
            raise InvalidArgument(
                f"unknown camera preset {preset!r}; choose one of {choices}"
            ) from None
        tel = tel if tel is not None else self._tel
        if preset is cam.Preset.FIELD:
            return cam.field(*self.field_size, lens)
        if tel is None:
            return cam.View(np.array([-3.0, -3.0, 2.0]), np.zeros(3))
        pose = np.asarray(tel.pose, dtype=float)
        match preset:
            case cam.Preset.OVERVIEW:
                return cam.overview(pose, tel.target, tel.path, lens)
            case cam.Preset.CLOSEUP:
                return cam.closeup(pose, lens)
            case cam.Preset.FEET:
                return cam.feet(pose, lens)

    @staticmethod
    def lens(client: viser.ClientHandle) -> cam.Lens:
        """The lens of a client's canvas (its field of view and size, the GUI panel cut off)."""
        c = client.camera
        return cam.Lens.for_canvas(c.image_width, c.image_height, fov_y=float(c.fov))

    def show(self, client: viser.ClientHandle, view: cam.View) -> None:
        """Move ``client``'s camera to ``view``."""
        with self._camera_lock, client.atomic():
            client.camera.up_direction = (0.0, 0.0, 1.0)
            self._place(client, view.position, view.look_at, adopt=True)
            self._keep_focus(client, view.look_at)
            self._held[client.client_id] = (view.position, view.look_at, time.monotonic())
            self._unheard.pop(client.client_id, None)

    def _place(
        self, client: viser.ClientHandle, eye: np.ndarray, look: np.ndarray, *, adopt: bool
    ) -> None:
        """Put ``client``'s eye at ``eye`` and its orbit centre at ``look`` [m] (``adopt``: a new
        view, whose eye offset following keeps; otherwise a move that keeps it).

        The browser moves the eye and keeps the orbit centre on a position message, and moves
        the centre and keeps the eye on a look-at message; viser's server-side copy instead
        moves the centre along with the eye, and drops a message whose value equals its copy.
        So the centre is sent first, then the eye, then the centre once more: the third set
        only brings viser's copy back to what the browser shows (it is dropped when nothing
        moved). Sending the eye alone, or eye then centre, loses the centre of a translation.
        """
        c = client.camera
        self._eye_offset(client).sent(eye, look, adopt=adopt)
        with client.atomic():
            c.look_at = tuple(look)
            c.position = tuple(eye)
            c.look_at = tuple(look)

    def _eye_offset(self, client: viser.ClientHandle) -> cam.EyeOffset:
        """The eye offset kept for ``client`` (first: its camera as viser last heard of it,
        before anything was sent to it, so not torn)."""
        eo = self._eye.get(client.client_id)
        if eo is None:
            c = client.camera
            eo = self._eye[client.client_id] = cam.EyeOffset(c.position, c.look_at)
        return eo

    def _keep_focus(self, client: viser.ClientHandle, look_at: np.ndarray) -> None:
        """Remember where ``client``'s orbit centre lies relative to the robot (for following)."""
        if self._tel is not None:
            rel = np.asarray(look_at, dtype=float)[:2] - np.asarray(self._tel.base_position)[:2]
            self._focus[client.client_id] = rel

    def _follow(self, client: viser.ClientHandle, robot: np.ndarray) -> None:
        """Put ``client``'s orbit centre at its place relative to ``robot`` and the eye at the
        tab's own offset from the centre (its orbit and zoom)."""
        c = client.camera
        with self._camera_lock:
            rel = self._focus.get(client.client_id)
            if rel is None:
                self._keep_focus(client, c.look_at)
                return
            held = self._pending_preset(client)
            if held is not None:
                offset, z = held[0] - held[1], float(held[1][2])
            else:
                eo = self._eye_offset(client)
                offset, z = eo.offset, eo.centre_z
            look = np.array([robot[0] + rel[0], robot[1] + rel[1], z])
            eye = look + offset
            if np.linalg.norm(eye - np.asarray(c.position)) > 1e-4:
                self._place(client, eye, look, adopt=False)

    def _pending_preset(self, client: viser.ClientHandle) -> tuple[np.ndarray, np.ndarray] | None:
        """(eye, centre) of the preset last sent to ``client`` while no report of the tab has
        shown it yet (and for at most HOLD s); None once the tab's reports can be trusted."""
        held = self._held.get(client.client_id)
        if held is None:
            return None
        if time.monotonic() - held[2] > HOLD:
            # the tab never showed the preset: trust its last report, as after any report
            self._held.pop(client.client_id, None)
            last = self._unheard.pop(client.client_id, None)
            if last is not None:
                self._eye_offset(client).report(*last)
            return None
        return held[0], held[1]

    def _on_report(self, client_id: int, camera: viser.CameraHandle) -> None:
        """A tab reported its camera: once a report shows the preset last sent (or HOLD s
        passed, then with the last report), the tab's reports are trusted again (viser's copy is
        also changed by the server's own sets, so only a report can tell that the browser
        applied the preset); a trusted report changes the eye offset following keeps when its
        eye is none the server sent (``camera.EyeOffset``)."""
        with self._camera_lock:
            held = self._held.get(client_id)
            if held is None:
                eo = self._eye.get(client_id)
                if eo is not None:  # the user's orbit or zoom, unless it is an eye we sent
                    eo.report(camera.position, camera.look_at)
                return
            eye, centre = np.array(camera.position), np.array(camera.look_at)
            if np.linalg.norm((eye - centre) - (held[0] - held[1])) < 0.01:
                self._held.pop(client_id, None)
                self._unheard.pop(client_id, None)
            else:
                self._unheard[client_id] = (eye, centre)

    def show_preset(self, client: viser.ClientHandle, preset: cam.Preset) -> cam.View:
        """Move ``client``'s camera to ``preset``; returns the view."""
        view = self.view(preset, self.lens(client))
        self.show(client, view)
        return view

    def sees_robot(self, client: viser.ClientHandle) -> bool:
        """Whether the robot's torso lies in the free part of ``client``'s canvas."""
        if self._tel is None:
            return False
        c = client.camera
        lens = self.lens(client)
        axes = cam.axes_from_wxyz(c.wxyz)
        ndc, _ = cam.project(c.position, axes, lens, np.asarray(self._tel.base_position)[None])
        return cam.slack(ndc, lens) > 0.0

    # ----------------------------------------------------------------- clients
    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        self._pending.pop(client.client_id, None)
        self._focus.pop(client.client_id, None)
        self._held.pop(client.client_id, None)
        self._eye.pop(client.client_id, None)
        self._unheard.pop(client.client_id, None)

    def _on_connect(self, client: viser.ClientHandle) -> None:
        c = client.camera
        c.min_orbit_distance, c.max_orbit_distance = ORBIT_DISTANCE
        c.on_update(lambda camera, cid=client.client_id: self._on_report(cid, camera))
        self._pending[client.client_id] = time.monotonic()

    def update(self, tel: Telemetry, now: float | None = None) -> None:
        """Per frame: frame tabs that just connected, follow the robot, refresh the view a new
        tab opens on (at most once a second)."""
        now = time.monotonic() if now is None else now
        self._tel = tel
        robot = np.asarray(tel.base_position, dtype=float)
        clients = self.server.get_clients()
        for cid, client in clients.items():
            since = self._pending.get(cid)
            if since is not None:
                if now - since >= SETTLE:
                    self._pending.pop(cid, None)
                    self.show_preset(client, cam.Preset.OVERVIEW)
                continue
            if self.follow:
                self._follow(client, robot)
        if now - self._initial_at >= 1.0:
            self._initial_at = now
            self._refresh_initial(tel)

    def _refresh_initial(self, tel: Telemetry) -> None:
        view = self.view(cam.Preset.OVERVIEW, cam.Lens.for_canvas(1440.0, 900.0), tel)
        old = self._initial
        if old is not None and np.linalg.norm(view.position - old.position) < 0.2:
            return
        self._initial = view
        ic = self.server.initial_camera
        ic.up = (0.0, 0.0, 1.0)
        ic.position = tuple(view.position)
        ic.look_at = tuple(view.look_at)
