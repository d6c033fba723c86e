"""The 3D scene of the playground: field, obstacles, ball, robot, target, plan, gait markers.

``PlaygroundScene`` builds every visual once and keeps its handle; ``update(tel)`` sets handle
properties from a ``Telemetry`` snapshot (the caller wraps it in ``server.atomic()``). Only nodes
whose count changes are re-created: obstacles when their number changes, the footprint batches when
their capacity is exceeded (capacity doubles, unused instances get scale 0).

Per-frame cost is kept low by sending only what changed: the robot's link frames are posed by
``UrdfPoser`` (one quaternion per joint whose angle moved, instead of ``ViserUrdf.update_cfg``'s
full forward kinematics and two property sets per link), and footprints, path, support polygon and
current request are rebuilt only when their telemetry content differs from the last frame's.

Drags on the target gizmo and the obstacle gizmos call the ``on_target`` / ``on_obstacle``
callbacks given to the constructor (``app.ui.server`` turns them into commands); the scene itself
never submits anything.

Parts: ``FieldNodes`` (grass, lines, goals), ``ObstacleNodes`` (obstacles, the obstacle gizmo and
its selection), ``TeamRobots`` (the other robots of a match), ``UrdfPoser`` / ``RootPose`` (the
robot's link frames) and ``FootprintBatch`` (one batch of soles); ``PlaygroundScene`` owns them,
the target gizmo, the plan and the gait markers.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
import viser
from viser import _messages
from viser.extras import ViserUrdf
from viser.transforms import SO3

from app.errors import InvalidArgument
from app.scenario import ObstacleSpec
from app.telemetry import Telemetry
from app.ui import handlers as h
from app.ui.handlers import Bounds, wxyz_from_yaw
from app.ui.overlays import ContactSoles, InflatedObstacles
from app.ui.plots import COLORS as PLOT_COLORS
from app.ui.plots import FOOT_COLORS, newest_subsample
from app.ui.viewer import Viewer
from planner.field import Field
from planner.obstacles import ObstacleKind
from sim.gait.frames import wrap_angle
from sim.gait.types import Footstep
from sim.physics.ball import BALLS
from sim.robot.model import SOLE_SIZE
from sim.sides import Side

URDF_PATH = Path(__file__).resolve().parents[2] / "static" / "nao" / "nao.urdf"

#: Height [m] of an obstacle cylinder: a standing NAO is about 0.57 m tall.
OBSTACLE_HEIGHT = 0.57
#: The smallest ball drawn [m]: the smaller of the two balls (sim.physics.ball.BALLS).
BALL_RADIUS = min(b.radius for b in BALLS.values())
#: A drawn footprint [m]: the model's sole, 4 mm thick.
SOLE = (SOLE_SIZE[0], SOLE_SIZE[1], 0.004)
#: Height [m] just above the NAO model's foot (static/nao/nao.urdf: a 0.015 m sole plate and,
#: over the ankle, a 6 x 5 cm block up to 0.042 m): the ZMP and COP, which in single support
#: sit near the ankle, would be hidden under that block at sole height. The discs lie here, one
#: above the other, wider than the block so that their rims show around the shin.
SOLE_TOP = 0.044
#: Gait markers: layer -> (disc radius [m], height above SOLE_TOP [m]); the smaller the disc
#: the higher it lies, so all three stay readable when they coincide.
MARKERS = {"zmp_des": (0.036, 0.000), "zmp_lip": (0.027, 0.002), "cop": (0.018, 0.004)}
#: Material of footprints and gait discs: viser's "standard" material takes most of its light
#: from the environment map and washes a (20, 60, 190) sole out to (160, 190, 240); a toon
#: material ignores it and shows about the colour the legend gives (measured in chromium).
FLAT_MATERIAL = "toon3"
#: Layers the GUI can hide: name -> checkbox label.
LAYERS = {
    "path": "path and current request",
    "footprints": "footprints",
    "com": "COM and its trail",
    "zmp_des": "desired ZMP",
    "zmp_lip": "LIP ZMP",
    "cop": "COP",
    "support": "support polygon",
    "contact": "foot contact (sole plates)",
    "inflated": "inflated obstacles (planner)",
    "team_footprints": "other robots' footprints",
}
#: Layers hidden until the user ticks them (the grown obstacles would cover the field).
HIDDEN_LAYERS = frozenset({"inflated"})


#: The COM trail is re-sent every TRAIL_EVERY scene frames (50 Hz / 5 = 10 Hz), with at most
#: TRAIL_POINTS samples (the session keeps 1500 at 50 Hz, a few mm apart: a stride of 3 is
#: invisible and sends a third of the bytes).
TRAIL_EVERY = 5
TRAIL_POINTS = 500


def _rgb(hex_color: str) -> tuple[int, int, int]:
    h = hex_color.lstrip("#")
    return (int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16))


COLOR = {
    "grass": (46, 125, 50),
    "grass_border": (36, 100, 40),
    "line": (245, 245, 245),
    "goal_blue": (60, 110, 230),
    "goal_yellow": (240, 200, 40),
    "obstacle": (120, 120, 130),
    "ball": (250, 250, 250),
    "path": (255, 60, 200),
    "waypoint": (255, 255, 255),
    "next_waypoint": (255, 200, 0),
    "left_done": _rgb(FOOT_COLORS[Side.LEFT]),
    "right_done": _rgb(FOOT_COLORS[Side.RIGHT]),
    "left_plan": (110, 165, 255),
    "right_plan": (255, 135, 135),
    "com_trail": _rgb(PLOT_COLORS["com"]),
    "zmp_des": _rgb(PLOT_COLORS["zmp_des"]),
    "zmp_lip": _rgb(PLOT_COLORS["zmp_lip"]),
    "cop": _rgb(PLOT_COLORS["cop"]),
    "support": (20, 20, 20),
    "target": (255, 140, 0),
    "contact_loaded": (0, 200, 200),
    "contact_free": (235, 235, 235),
    "inflated": (150, 60, 220),
    "team_blue": (30, 90, 230),
    "team_red": (220, 40, 40),
}


@dataclass(frozen=True)
class Goal:
    """A goal drawn at x = ``line_x`` [m], opening towards the field centre."""

    line_x: float
    width: float
    depth: float
    height: float
    color: tuple[int, int, int]
    post_radius: float


@dataclass(frozen=True)
class FieldGeometry:
    """What the scene draws of a field: size [m], white line segments (N, 2, 2), circles
    (cx, cy, r) and goals. Built from the planner's ``Field`` by ``field_geometry``."""

    half_length: float
    half_width: float
    segments: np.ndarray
    circles: tuple[tuple[float, float, float], ...]
    goals: tuple[Goal, ...]
    border: float


def field_geometry(field: Field) -> FieldGeometry:
    """Drawing geometry of a planner ``Field``: its lines, circles and two goals (blue at -x,
    yellow at +x; posts centred at y = ±(goal_width/2 + post_radius) as in ``Field.goal_posts``).
    """
    hx, hy = field.half_size
    goals = tuple(
        Goal(
            line_x=sx * hx,
            width=field.goal_width + 2.0 * field.post_radius,
            depth=field.goal_depth,
            height=field.goal_height,
            color=COLOR["goal_blue"] if sx < 0 else COLOR["goal_yellow"],
            post_radius=field.post_radius,
        )
        for sx in (-1.0, 1.0)
    )
    return FieldGeometry(
        half_length=hx,
        half_width=hy,
        segments=np.asarray(field.lines(), dtype=float).reshape(-1, 2, 2),
        circles=tuple(tuple(float(v) for v in c) for c in np.asarray(field.circles())),
        goals=goals,
        border=field.border,
    )


def field_bounds(field: Field) -> Bounds:
    """Where a target or an obstacle may be placed: inside the field lines [m] (the session
    refuses points beyond them as "off the field")."""
    hx, hy = field.half_size
    return Bounds(-hx, hx, -hy, hy)


def _circle_segments(cx: float, cy: float, r: float, n: int = 64) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, n + 1)
    p = np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], axis=1)
    return np.stack([p[:-1], p[1:]], axis=1)


def _segments3(seg2: np.ndarray, z: float) -> np.ndarray:
    """(N, 2, 2) plane segments -> (N, 2, 3) at height ``z``."""
    seg2 = np.asarray(seg2, dtype=np.float32).reshape(-1, 2, 2)
    out = np.zeros((seg2.shape[0], 2, 3), dtype=np.float32)
    out[:, :, :2] = seg2
    out[:, :, 2] = z
    return out


#: Longest piece [m] a ground line (path, current request) is drawn in. A wide line's segment
#: with an end behind the eye is not drawn at all by the browser: the 24 m straight path of
#: cross_field vanished as soon as the robot had walked past the eye of the overview.
LINE_PIECE = 0.5


def densify(points: np.ndarray, max_len: float = LINE_PIECE) -> np.ndarray:
    """The polyline ``points`` (M, 3) with each leg cut into pieces of at most ``max_len`` [m]."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if p.shape[0] < 2:
        return p
    out = [p[:1]]
    for a, b in zip(p[:-1], p[1:], strict=True):
        n = max(1, int(math.ceil(float(np.linalg.norm(b - a)) / max_len)))
        out.append(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
    return np.vstack(out)


def _polyline_segments(points: np.ndarray) -> np.ndarray:
    """(M, 3) polyline -> (M-1, 2, 3) segments (empty when M < 2)."""
    p = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    if p.shape[0] < 2:
        return np.zeros((0, 2, 3), dtype=np.float32)
    return np.stack([p[:-1], p[1:]], axis=1)


_HIDDEN_SEGMENT = np.zeros((1, 2, 3), dtype=np.float32)
_MISSING = object()


def _same(a: object, b: object) -> bool:
    """Exact equality of two change keys (arrays: same shape and bytes, so NaN equals NaN)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()
    return a == b


def _set_segments(handle: viser.LineSegmentsHandle, segments: np.ndarray) -> None:
    """Set a line-segments handle's points, hiding it when there are none."""
    if segments.shape[0] == 0:
        handle.visible = False
        return
    handle.points = segments.astype(np.float32)
    handle.visible = True


def footstep_arrays(
    steps: tuple[Footstep, ...], left: tuple[int, int, int], right: tuple[int, int, int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions (N, 3), quaternions (N, 4) and colours (N, 3) of footprints on the ground."""
    n = len(steps)
    pos = np.zeros((n, 3), dtype=np.float32)
    wxyz = np.zeros((n, 4), dtype=np.float32)
    col = np.zeros((n, 3), dtype=np.uint8)
    for i, s in enumerate(steps):
        pos[i] = (s.x, s.y, 0.5 * SOLE[2] + 0.002)
        wxyz[i] = wxyz_from_yaw(s.yaw)
        col[i] = left if s.side == Side.LEFT else right
    return pos, wxyz, col


def current_request_points(span: np.ndarray, radius: float = 0.3) -> np.ndarray:
    """Polyline (K, 3) drawing a request from pose ``span[0]`` to ``span[1]``: the straight leg
    of a translation, or for a turn in place an arc of ``radius`` [m] sweeping its headings."""
    a, b = span[0], span[1]
    z = 0.03
    if np.hypot(*(b[:2] - a[:2])) > 0.01:
        return np.array([[a[0], a[1], z], [b[0], b[1], z]])
    dyaw = wrap_angle(float(b[2] - a[2]))
    th = a[2] + np.linspace(0.0, dyaw, max(2, int(abs(dyaw) / 0.05) + 2))
    return np.column_stack([a[0] + radius * np.cos(th), a[1] + radius * np.sin(th),
                            np.full(th.shape, z)])  # fmt: skip


def send_pose(
    node: viser.SceneNodeHandle,
    position: np.ndarray | None = None,
    wxyz: np.ndarray | None = None,
) -> None:
    """Set ``node``'s position and/or orientation that the caller knows changed, without
    viser's per-set cast and ``np.allclose`` (about half the cost of a frame with four walking
    robots): the same node state and the same message as viser's setters (viser 1.1.1
    internals, like :class:`UrdfPoser`; ``fast_pose_supported`` says whether they are there)."""
    impl = node._impl  # noqa: SLF001 - see the docstring
    if position is not None:
        v3 = (float(position[0]), float(position[1]), float(position[2]))
        impl.position[:] = v3
        impl.api._queue_scene_message(_messages.SetPositionMessage(impl.name, v3))  # noqa: SLF001
    if wxyz is not None:
        v4 = (float(wxyz[0]), float(wxyz[1]), float(wxyz[2]), float(wxyz[3]))
        impl.wxyz[:] = v4
        impl.api._queue_scene_message(_messages.SetOrientationMessage(impl.name, v4))  # noqa: SLF001


def fast_pose_supported(node: object) -> bool:
    """Whether :func:`send_pose` can pose ``node`` (else use the handle's setters)."""
    impl = getattr(node, "_impl", None)
    return (
        impl is not None
        and hasattr(impl, "api")
        and hasattr(impl.api, "_queue_scene_message")
        and hasattr(_messages, "SetOrientationMessage")
        and hasattr(_messages, "SetPositionMessage")
    )


class RootPose:
    """Poses a robot's root frame from telemetry, sending only a position or orientation that
    differs from the one last sent (exact comparison: a standing robot sends nothing)."""

    def __init__(self, frame: viser.FrameHandle) -> None:
        self.frame = frame
        self.fast = fast_pose_supported(frame)
        self._sent: tuple[bytes, bytes] | None = None

    def update(self, position: np.ndarray, wxyz: np.ndarray) -> None:
        p = np.asarray(position, dtype=float)
        q = np.asarray(wxyz, dtype=float)
        key = (p.tobytes(), q.tobytes())
        if self._sent is not None and key == self._sent:
            return
        if self._sent is None or not self.fast:
            self.frame.position, self.frame.wxyz = p, q
        else:
            pos = None if key[0] == self._sent[0] else p
            send_pose(self.frame, pos, None if key[1] == self._sent[1] else q)
        self._sent = key


class UrdfPoser:
    """Poses a ``ViserUrdf``'s joint frames directly from a joint vector, sending only changes.

    ViserUrdf nests one frame per joint under its parent link's frame, posed at
    T_parent_child = origin · R(axis, q) (revolute/continuous) or origin · Tr(q·axis)
    (prismatic), with q = cfg[i] or, for a mimic joint, multiplier · cfg[k] + offset — the same
    transform yourdfpy's forward kinematics computes. For a revolute joint the translation is the
    constant origin translation and the rotation is the quaternion product
    q_origin ⊗ (cos(q/2), sin(q/2)·axis), so a frame costs one vectorised product and one
    ``wxyz`` set, and only joints whose angle moved by more than ``tol`` [rad or m] since the
    value last sent are re-sent (the shown pose is never more than ``tol`` from the true one).

    Relies on ViserUrdf's ``_urdf`` and ``_joint_frames`` (viser 1.1.1: frames in
    ``joint_map`` order); :meth:`supported` says whether they are there.
    """

    def __init__(self, urdf: ViserUrdf, tol: float = 1e-5) -> None:
        robot = urdf._urdf  # noqa: SLF001 - see the class docstring
        frames = list(urdf._joint_frames)  # noqa: SLF001
        joints = list(robot.joint_map.values())
        if len(frames) != len(joints):
            raise InvalidArgument(f"{len(frames)} joint frames for {len(joints)} URDF joints")
        self.frames = frames
        self.tol = float(tol)
        names = list(robot.actuated_joint_names)
        n = len(joints)
        self.kind = np.zeros(n, dtype=int)  # 0 fixed, 1 rotation, 2 translation
        self.source = np.full(n, -1, dtype=int)  # cfg index driving the joint (-1: none)
        self.multiplier = np.ones(n)
        self.offset = np.zeros(n)
        self.axis = np.zeros((n, 3))
        self.origin_wxyz = np.zeros((n, 4))
        self.origin_xyz = np.zeros((n, 3))
        self.origin_rot = np.zeros((n, 3, 3))
        for i, jt in enumerate(joints):
            origin = np.eye(4) if jt.origin is None else np.asarray(jt.origin, dtype=float)
            self.origin_rot[i] = origin[:3, :3]
            self.origin_xyz[i] = origin[:3, 3]
            self.origin_wxyz[i] = SO3.from_matrix(origin[:3, :3]).wxyz
            if jt.type not in ("revolute", "continuous", "prismatic"):
                continue  # fixed, floating and planar joints sit at their origin (as yourdfpy)
            self.kind[i] = 2 if jt.type == "prismatic" else 1
            axis = np.asarray(jt.axis if jt.axis is not None else (1.0, 0.0, 0.0), dtype=float)
            self.axis[i] = axis / np.linalg.norm(axis)
            if jt.mimic is not None:
                self.source[i] = names.index(jt.mimic.joint) if jt.mimic.joint in names else -1
                self.multiplier[i] = jt.mimic.multiplier
                self.offset[i] = jt.mimic.offset
            else:
                self.source[i] = names.index(jt.name)
        self.dof = len(names)
        self._sent: np.ndarray | None = None
        self.fast = all(fast_pose_supported(f) for f in frames)

    @staticmethod
    def supported(urdf: ViserUrdf) -> bool:
        """Whether ``urdf`` exposes the frames and model this poser needs."""
        return hasattr(urdf, "_urdf") and hasattr(urdf, "_joint_frames")

    def joint_values(self, cfg: np.ndarray) -> np.ndarray:
        """Per-joint value (n,) [rad or m]: cfg entry or mimic multiplier·cfg + offset."""
        cfg = np.asarray(cfg, dtype=float).reshape(-1)
        if cfg.shape != (self.dof,) or not np.all(np.isfinite(cfg)):
            raise InvalidArgument(f"need {self.dof} finite joint values, got shape {cfg.shape}")
        src = np.where(self.source >= 0, self.source, 0)
        q = np.where(self.source >= 0, cfg[src], 0.0)
        return np.where(self.kind > 0, q * self.multiplier + self.offset, 0.0)

    def transforms(self, cfg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(wxyz (n, 4), xyz (n, 3)) of every joint frame relative to its parent link."""
        q = self.joint_values(cfg)
        half = np.where(self.kind == 1, 0.5 * q, 0.0)
        local = np.column_stack([np.cos(half), np.sin(half)[:, None] * self.axis])
        wxyz = (SO3(self.origin_wxyz) @ SO3(local)).wxyz
        shift = np.where(self.kind == 2, q, 0.0)[:, None] * self.axis
        xyz = self.origin_xyz + np.einsum("nij,nj->ni", self.origin_rot, shift)
        return wxyz, xyz

    def update(self, cfg: np.ndarray) -> int:
        """Pose the frames for ``cfg`` (actuated-joint order); returns how many were sent."""
        q = self.joint_values(cfg)
        if self._sent is None:
            changed = np.ones(q.shape, dtype=bool)
        else:
            changed = np.abs(q - self._sent) > self.tol
            if not changed.any():
                return 0
        wxyz, xyz = self.transforms(cfg)
        first = self._sent is None
        for i in np.flatnonzero(changed):
            frame = self.frames[i]
            if first or not self.fast:
                frame.wxyz = wxyz[i]
                if first or self.kind[i] == 2:
                    frame.position = xyz[i]
            else:  # changed by more than tol: send without viser's own comparison
                send_pose(frame, xyz[i] if self.kind[i] == 2 else None, wxyz[i])
        if first:
            self._sent = q.copy()
        else:
            self._sent[changed] = q[changed]
        return int(changed.sum())

    def invalidate(self) -> None:
        """Send every frame on the next :meth:`update` (e.g. after the frames were re-created)."""
        self._sent = None


class FootprintBatch:
    """Footprints as one batched mesh with a capacity; unused instances are scaled to zero so
    the node is re-created only when the capacity doubles."""

    def __init__(
        self, server: viser.ViserServer, name: str, opacity: float | None, capacity: int = 64
    ) -> None:
        self.server = server
        self.name = name
        self.opacity = opacity
        box = trimesh.creation.box(extents=SOLE)
        self._vertices = np.asarray(box.vertices, dtype=np.float32)
        self._faces = np.asarray(box.faces, dtype=np.uint32)
        self.capacity = 0
        self.handle: viser.BatchedMeshHandle | None = None
        self.rebuilds = 0
        self.uploads = 0
        self._steps: tuple[Footstep, ...] | None = None
        self._visible = True
        self._allocate(capacity)

    @property
    def visible(self) -> bool:
        return self._visible

    @visible.setter
    def visible(self, on: bool) -> None:
        """Show or hide the batch (sent only on a change; kept across a re-allocation)."""
        if bool(on) != self._visible:
            self._visible = bool(on)
            assert self.handle is not None
            self.handle.visible = self._visible

    def remove(self) -> None:
        if self.handle is not None:
            self.handle.remove()
            self.handle = None

    def _allocate(self, capacity: int) -> None:
        if self.handle is not None:
            self.handle.remove()
            self.rebuilds += 1
        self.capacity = capacity
        self.handle = self.server.scene.add_batched_meshes_simple(
            self.name,
            vertices=self._vertices,
            faces=self._faces,
            batched_wxyzs=np.tile(np.array([1.0, 0, 0, 0], dtype=np.float32), (capacity, 1)),
            batched_positions=np.zeros((capacity, 3), dtype=np.float32),
            batched_scales=np.zeros((capacity,), dtype=np.float32),
            batched_colors=np.full((capacity, 3), 200, dtype=np.uint8),
            opacity=self.opacity,
            material=FLAT_MATERIAL,
            cast_shadow=False,
            lod="off",
            visible=self._visible,
        )

    def show(
        self, steps: tuple[Footstep, ...], left: tuple[int, int, int], right: tuple[int, int, int]
    ) -> bool:
        """Show ``steps`` (coloured by side); does nothing when they equal the last ones shown.

        Returns whether the arrays were rebuilt and sent.
        """
        if self._steps is not None and steps == self._steps:
            return False
        self.set(*footstep_arrays(steps, left, right))
        self._steps = tuple(steps)
        return True

    def set(self, pos: np.ndarray, wxyz: np.ndarray, colors: np.ndarray) -> None:
        """Show ``len(pos)`` footprints, growing the capacity if needed."""
        self._steps = None
        self.uploads += 1
        n = pos.shape[0]
        if n > self.capacity:
            cap = self.capacity
            while cap < n:
                cap *= 2
            self._allocate(cap)
        cap = self.capacity
        p = np.zeros((cap, 3), dtype=np.float32)
        q = np.tile(np.array([1.0, 0, 0, 0], dtype=np.float32), (cap, 1))
        s = np.zeros((cap,), dtype=np.float32)
        c = np.full((cap, 3), 200, dtype=np.uint8)
        p[:n], q[:n], s[:n], c[:n] = pos, wxyz, 1.0, colors
        assert self.handle is not None
        self.handle.batched_positions = p
        self.handle.batched_wxyzs = q
        self.handle.batched_scales = s
        self.handle.batched_colors = c


class TeamRobots:
    """The robots of a soccer match besides the shown one (``/robot``): each drawn and animated
    under ``/team/r<k>`` with a team-coloured marker above its head (the shown robot gets one
    too), and each one's executed footprints in its team's colour in its own batch
    (``feet[index]``, layer ``team_footprints``: one robot's new step re-sends only its own),
    hidden while its Layers checkbox is off (``Viewer.hidden_footprints``)."""

    def __init__(self, server: viser.ViserServer, urdf_path: Path, view: Viewer) -> None:
        self.server = server
        self.urdf_path = urdf_path
        self.view = view
        #: (root pose, URDF, poser, team marker, team shown) of each other robot
        self.robots: list[list] = []
        self.feet: dict[int, FootprintBatch] = {}
        self._shown_mark: viser.IcosphereHandle | None = None

    def update(self, tel: Telemetry, joints: tuple[int, np.ndarray] | None) -> None:
        """Pose from ``tel``; ``joints`` (URDF actuated-joint count, index of each in
        ``tel.joint_names`` or -1), None while the model's joints are unknown."""
        others = [r for r in tel.robots if r.index != tel.shown_robot]
        self._rebuild(len(others))
        if tel.robots and self._shown_mark is None:
            self._shown_mark = self.server.scene.add_icosphere(
                "/robot/team_mark", radius=0.04, position=(0, 0, 0.3), cast_shadow=False
            )
        if self._shown_mark is not None:
            self._shown_mark.visible = bool(tel.robots)
            if 0 <= tel.shown_robot < len(tel.robots):
                self._shown_mark.color = COLOR[f"team_{tel.robots[tel.shown_robot].team}"]
        self._footprints(others)
        if joints is None:
            return
        n, idx = joints
        for entry, r in zip(self.robots, others, strict=True):
            root, urdf, poser, mark, team = entry
            root.update(r.base_position, r.base_wxyz)
            if team != r.team:
                mark.color = COLOR[f"team_{r.team}"]
                entry[4] = r.team
            q = np.zeros(n)
            q[idx >= 0] = np.asarray(r.joint_angles, dtype=float)[idx[idx >= 0]]
            if poser is not None:
                poser.update(q)
            else:
                urdf.update_cfg(q)

    def _rebuild(self, count: int) -> None:
        if len(self.robots) == count:
            return
        for root, *_ in self.robots:
            root.frame.remove()  # with its URDF and marker below it
        self.robots = []
        sc = self.server.scene
        for k in range(count):
            frame = sc.add_frame(f"/team/r{k}", show_axes=False)
            urdf = ViserUrdf(self.server, self.urdf_path, root_node_name=f"/team/r{k}")
            poser = UrdfPoser(urdf) if UrdfPoser.supported(urdf) else None
            mark = sc.add_icosphere(f"/team/r{k}/mark", radius=0.04, position=(0, 0, 0.3),
                                    color=COLOR["team_blue"], cast_shadow=False)  # fmt: skip
            self.robots.append([RootPose(frame), urdf, poser, mark, "blue"])

    def _footprints(self, others: list) -> None:
        hidden = self.view.hidden_footprints
        wanted = {r.index for r in others}
        for index in [i for i in self.feet if i not in wanted]:
            self.feet.pop(index).remove()
        for r in others:
            batch = self.feet.get(r.index)
            if batch is None:
                name = f"/layers/team_footprints/r{r.index}"
                batch = self.feet[r.index] = FootprintBatch(self.server, name, None)
            colour = COLOR[f"team_{r.team}"]
            batch.show(r.footsteps, colour, colour)
            batch.visible = r.index not in hidden


class FieldNodes:
    """The static field: grass, white lines and goals under ``/field`` (rebuilt on a field swap);
    it also tells the viewer the field size (camera presets)."""

    def __init__(self, server: viser.ViserServer, view: Viewer, geometry: FieldGeometry) -> None:
        self.server, self.view, self.geometry = server, view, geometry
        self._build()

    def rebuild(self, geometry: FieldGeometry) -> None:
        """Replace the field nodes (a scenario on another field kind was loaded)."""
        for node in self.nodes:
            node.remove()
        self.geometry = geometry
        self._build()

    def _build(self) -> None:
        g = self.geometry
        self.view.field_size = (g.half_length, g.half_width, g.border)
        sc = self.server.scene
        L, W, b = 2 * g.half_length, 2 * g.half_width, g.border
        self.nodes: list = []
        add = self.nodes.append
        add(
            sc.add_box(
                "/field/grass",
                color=COLOR["grass"],
                dimensions=(L + 2 * b, W + 2 * b, 0.02),
                position=(0.0, 0.0, -0.011),
                cast_shadow=False,
            )
        )
        segs = [np.asarray(g.segments, dtype=float).reshape(-1, 2, 2)]
        segs += [_circle_segments(*c) for c in g.circles]
        add(
            sc.add_line_segments(
                "/field/lines",
                points=_segments3(np.concatenate(segs, axis=0), 0.001),
                colors=COLOR["line"],
                thickness=0.05,
                thickness_units="world",
            )
        )
        for i, goal in enumerate(g.goals):
            self._build_goal(i, goal)

    def _build_goal(self, i: int, goal: Goal) -> None:
        sc = self.server.scene
        sign = 1.0 if goal.line_x > 0 else -1.0
        back = goal.line_x + sign * goal.depth
        for j, y in enumerate((-0.5 * goal.width, 0.5 * goal.width)):
            self.nodes.append(
                sc.add_cylinder(
                    f"/field/goal{i}/post{j}",
                    radius=goal.post_radius,
                    height=goal.height,
                    color=goal.color,
                    position=(goal.line_x, y, 0.5 * goal.height),
                )
            )
        self.nodes.append(
            sc.add_cylinder(
                f"/field/goal{i}/bar",
                radius=goal.post_radius,
                height=goal.width,
                color=goal.color,
                position=(goal.line_x, 0.0, goal.height),
                wxyz=SO3.from_x_radians(0.5 * math.pi).wxyz,  # the cylinder's axis along y
            )
        )
        hw, h = 0.5 * goal.width, goal.height
        net = np.array(
            [
                [[goal.line_x, -hw, h], [back, -hw, h]],
                [[goal.line_x, hw, h], [back, hw, h]],
                [[back, -hw, h], [back, hw, h]],
                [[back, -hw, 0.0], [back, -hw, h]],
                [[back, hw, 0.0], [back, hw, h]],
                [[back, -hw, 0.0], [back, hw, 0.0]],
                [[goal.line_x, -hw, 0.0], [back, -hw, 0.0]],
                [[goal.line_x, hw, 0.0], [back, hw, 0.0]],
            ],
            dtype=np.float32,
        )
        self.nodes.append(
            sc.add_line_segments(
                f"/field/goal{i}/net", points=net, colors=(220, 220, 220), thickness=0.02
            )
        )


class ObstacleNodes:
    """The obstacles (and the ball) under ``/obstacles``, re-created only when their set changes,
    and the one obstacle gizmo, shown on the obstacle clicked (not one on each of 22 obstacles).

    A drag calls ``on_drag(index, phase, position)``; a release the session refuses (the same
    check as the server's, ``handlers.move_obstacle_command`` within ``bounds()``) snaps back.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        bounds: Callable[[], Bounds],
        on_drag: Callable[[int, h.DragPhase, np.ndarray], None],
    ) -> None:
        self.server = server
        self._bounds = bounds
        self._on_drag = on_drag
        self.selected: int | None = None
        self._dragging: int | None = None
        self._key: tuple | None = None
        self.nodes: list[viser.FrameHandle] = []
        self.views: tuple[ObstacleSpec, ...] = ()
        self._free: h.KeepFree = ()  # what a moved obstacle must not cover (the robot, target)
        self._scenario: str | None = None
        self._snap = h.SnapBack()
        self.gizmo = server.scene.add_transform_controls(
            "/obstacle_gizmo",
            scale=0.5,
            active_axes=(True, True, False),
            disable_rotations=True,
            depth_test=False,
            visible=False,
        )
        self.gizmo.on_update(self._on_gizmo)

    def select(self, index: int | None) -> None:
        """Show the obstacle gizmo on obstacle ``index`` (None, or the selected one: hide it)."""
        if index is None or index == self.selected or index >= len(self.views):
            self.selected = None
            self.gizmo.visible = False
            return
        self.selected = index
        ob = self.views[index]
        self.gizmo.position = (ob.x, ob.y, 0.0)
        self.gizmo.visible = True

    def _on_gizmo(self, event: viser.TransformControlsEvent) -> None:
        index = self.selected
        if index is None or index >= len(self.nodes):
            return
        phase = h.DragPhase(event.phase)
        position = np.asarray(self.gizmo.position)
        self._dragging = None if phase is h.DragPhase.END else index
        self.nodes[index].position = (position[0], position[1], 0.0)
        if phase is h.DragPhase.START:
            self._snap.start()
        elif phase is h.DragPhase.END:
            try:
                cmd = h.move_obstacle_command(
                    index,
                    position,
                    len(self.views),
                    self._bounds(),
                    obstacle=self.views[index],
                    free=self._free,
                )
                self._snap.end((cmd.x, cmd.y), time.monotonic())
            except h.UiInputError:
                self._snap.end(None, time.monotonic())
        self._on_drag(index, phase, position)

    def _rebuild(self, obstacles: tuple[ObstacleSpec, ...]) -> None:
        sc = self.server.scene
        for node in self.nodes:
            node.remove()
        self.nodes = []
        for i, ob in enumerate(obstacles):
            frame = sc.add_frame(f"/obstacles/o{i}", show_axes=False, position=(ob.x, ob.y, 0.0))
            if ob.is_ball:
                r = max(ob.radius, BALL_RADIUS)
                body = sc.add_icosphere(
                    f"/obstacles/o{i}/body", radius=r, color=COLOR["ball"], position=(0, 0, r)
                )
            elif ob.kind == ObstacleKind.BOX:
                body = sc.add_box(
                    f"/obstacles/o{i}/body",
                    color=COLOR["obstacle"],
                    dimensions=(ob.size_x, ob.size_y, OBSTACLE_HEIGHT),
                    position=(0.0, 0.0, 0.5 * OBSTACLE_HEIGHT),
                    wxyz=wxyz_from_yaw(ob.yaw),
                )
            else:
                body = sc.add_cylinder(
                    f"/obstacles/o{i}/body",
                    radius=ob.radius,
                    height=OBSTACLE_HEIGHT,
                    color=COLOR["obstacle"],
                    position=(0.0, 0.0, 0.5 * OBSTACLE_HEIGHT),
                )
            body.on_click(lambda _ev, i=i: self.select(i))
            self.nodes.append(frame)
        if self.selected is not None and self.selected >= len(obstacles):
            self.select(None)

    def update(self, tel: Telemetry) -> None:
        """Follow ``tel``'s obstacles. A removal or another scenario clears the selection: the
        selected index would name another obstacle (the gizmo jumped to it before)."""
        obstacles = tel.obstacles
        self._free = h.keep_free(tel.pose, tel.target)
        if self.selected is not None and (
            len(obstacles) < len(self.views) or tel.scenario != self._scenario
        ):
            self.select(None)
        self._scenario = tel.scenario
        key = tuple((o.kind, o.radius, o.size_x, o.size_y, o.yaw, o.is_ball) for o in obstacles)
        self.views = obstacles
        if key != self._key:
            self._rebuild(obstacles)
            self._key = key
            return
        now = time.monotonic()
        for i, (node, ob) in enumerate(zip(self.nodes, obstacles, strict=True)):
            if i == self._dragging:
                continue
            if i == self.selected and not self._snap.follow((ob.x, ob.y), now):
                continue  # a release the session has not applied yet: stay where it was dropped
            if abs(node.position[0] - ob.x) > 1e-4 or abs(node.position[1] - ob.y) > 1e-4:
                node.position = (ob.x, ob.y, 0.0)
            if i == self.selected:
                giz = self.gizmo.position
                if abs(giz[0] - ob.x) > 1e-4 or abs(giz[1] - ob.y) > 1e-4:
                    self.gizmo.position = (ob.x, ob.y, 0.0)


class PlaygroundScene:
    """All scene nodes of the playground; ``update(tel)`` poses them from a snapshot."""

    def __init__(
        self,
        server: viser.ViserServer,
        geometry: FieldGeometry,
        on_target: Callable[[h.DragPhase, np.ndarray, np.ndarray], None],
        on_obstacle: Callable[[int, h.DragPhase, np.ndarray], None],
        urdf_path: Path = URDF_PATH,
    ) -> None:
        """``on_target(phase, position, wxyz)`` and ``on_obstacle(index, phase, position)`` are
        called from the gizmos' callbacks with the drag's ``handlers.DragPhase``."""
        self.server = server
        self._on_target = on_target
        self._on_obstacle = on_obstacle
        self.dragging_target = False
        self._last_target = np.full(3, np.nan)
        self._keys: dict[str, object] = {}  # change keys of the nodes re-sent only on change
        self._target_snap = h.SnapBack()
        self.view = Viewer.of(server)
        self.layers = {
            name: self.view.add_layer(name, label, visible=name not in HIDDEN_LAYERS)
            for name, label in LAYERS.items()
        }
        self.field = FieldNodes(server, self.view, geometry)
        self._build_dynamic()
        self._build_robot(urdf_path)
        self.team = TeamRobots(server, urdf_path, self.view)

    # ----------------------------------------------------------------- build (once)
    @property
    def geometry(self) -> FieldGeometry:
        """The field drawn (:class:`FieldNodes`)."""
        return self.field.geometry

    def rebuild_field(self, geometry: FieldGeometry) -> None:
        """Replace the field nodes (a scenario on another field kind was loaded)."""
        self.field.rebuild(geometry)

    @property
    def selected_obstacle(self) -> int | None:
        """Index of the obstacle the gizmo is on (None: no gizmo shown)."""
        return self.obstacles.selected

    @property
    def obstacle_gizmo(self) -> viser.TransformControlsHandle:
        return self.obstacles.gizmo

    def select_obstacle(self, index: int | None) -> None:
        """Show the obstacle gizmo on obstacle ``index`` (None, or the selected one: hide it)."""
        self.obstacles.select(index)

    def _build_dynamic(self) -> None:
        sc = self.server.scene
        g = self.geometry
        lim = ((-g.half_length - g.border, g.half_length + g.border),) * 1 + (
            (-g.half_width - g.border, g.half_width + g.border),
            (0.0, 0.0),
        )
        self.target = sc.add_transform_controls(
            "/target",
            scale=0.6,
            active_axes=(True, True, False),
            disable_sliders=False,
            translation_limits=lim,
            depth_test=False,
        )
        sc.add_icosphere("/target/dot", radius=0.06, color=COLOR["target"], cast_shadow=False)
        sc.add_line_segments(
            "/target/heading",
            points=np.array([[[0, 0, 0.01], [0.35, 0, 0.01]]], dtype=np.float32),
            colors=COLOR["target"],
            thickness=0.04,
        )
        self.target.on_update(self._target_event)
        self._target_locked = False

        self.path_line = sc.add_line_segments(
            "/layers/path/line", points=_HIDDEN_SEGMENT, colors=COLOR["path"], thickness=0.03
        )
        self.path_line.visible = False
        self.waypoints = sc.add_point_cloud(
            "/layers/path/waypoints",
            points=np.zeros((1, 3), dtype=np.float32),
            colors=COLOR["waypoint"],
            point_size=0.08,
            point_shape="circle",
            precision="float32",
        )
        self.waypoints.visible = False
        self.next_waypoint = sc.add_icosphere(
            "/layers/path/next", radius=0.07, color=COLOR["next_waypoint"], cast_shadow=False
        )
        self.next_waypoint.visible = False
        self.current_request = sc.add_line_segments(
            "/layers/path/current_request",
            points=_HIDDEN_SEGMENT,
            colors=COLOR["next_waypoint"],
            thickness=0.045,
        )
        self.current_request.visible = False

        self.feet_done = FootprintBatch(self.server, "/layers/footprints/executed", opacity=None)
        self.feet_plan = FootprintBatch(self.server, "/layers/footprints/planned", opacity=None)

        self.com_trail = sc.add_line_segments(
            "/layers/com/trail", points=_HIDDEN_SEGMENT, colors=COLOR["com_trail"], thickness=0.015
        )
        self.com_trail.visible = False
        self._gait_frames = 0
        self.support = sc.add_line_segments(
            "/layers/support/polygon",
            points=_HIDDEN_SEGMENT,
            colors=COLOR["support"],
            thickness=0.008,
        )
        self.support.visible = False
        # Flat discs just above the sole plate (viser 1.1 meshes have no depth-test switch: lying
        # on the sole keeps them in front of it from above and from the side).
        self.markers: dict[str, viser.CylinderHandle | viser.IcosphereHandle] = {
            "com_trail": sc.add_icosphere(
                "/layers/com/marker", radius=0.025, color=COLOR["com_trail"], cast_shadow=False
            )
        }
        self._marker_z = {"com_trail": SOLE_TOP + 0.006}
        for key, (radius, lift) in MARKERS.items():
            self.markers[key] = sc.add_cylinder(
                f"/layers/{key}/marker",
                radius=radius,
                height=0.002,
                color=COLOR[key],
                material=FLAT_MATERIAL,
                cast_shadow=False,
                receive_shadow=False,
            )
            self._marker_z[key] = SOLE_TOP + lift
        for m in self.markers.values():
            m.visible = False
        self.obstacles = ObstacleNodes(self.server, self._bounds, self._on_obstacle)
        self.contact = ContactSoles(
            self.server, "/layers/contact", COLOR["contact_loaded"], COLOR["contact_free"]
        )
        self.inflated = InflatedObstacles(self.server, "/layers/inflated", COLOR["inflated"])

    def _build_robot(self, urdf_path: Path) -> None:
        self.robot_root = self.server.scene.add_frame("/robot", show_axes=False)
        self._robot_pose = RootPose(self.robot_root)
        self.urdf: ViserUrdf | None = None
        self._urdf_joints: tuple[str, ...] = ()
        if urdf_path.exists():
            self.urdf = ViserUrdf(self.server, urdf_path, root_node_name="/robot")
            self._urdf_joints = tuple(self.urdf.get_actuated_joint_names())
        self.poser: UrdfPoser | None = None
        if self.urdf is not None and UrdfPoser.supported(self.urdf):
            self.poser = UrdfPoser(self.urdf)
        self._joint_map: tuple[tuple[str, ...], np.ndarray] | None = None

    def _changed(self, name: str, key: object) -> bool:
        """Whether ``key`` differs from the one last recorded under ``name`` (then record it)."""
        old = self._keys.get(name, _MISSING)
        if old is not _MISSING and _same(old, key):
            return False
        self._keys[name] = key.copy() if isinstance(key, np.ndarray) else key
        return True

    # ----------------------------------------------------------------- gizmo events
    def _bounds(self) -> Bounds:
        g = self.geometry
        return Bounds(-g.half_length, g.half_length, -g.half_width, g.half_width)

    def _target_event(self, event: viser.TransformControlsEvent) -> None:
        phase = h.DragPhase(event.phase)
        self.dragging_target = phase is not h.DragPhase.END
        position, wxyz = np.asarray(self.target.position), np.asarray(self.target.wxyz)
        if phase is h.DragPhase.START:
            self._target_snap.start()
        elif phase is h.DragPhase.END:
            # The same check the server makes before submitting: a refused release snaps back.
            try:
                cmd = h.target_command(position, wxyz, self._bounds(), self.obstacles.views)
                self._target_snap.end((cmd.x, cmd.y, cmd.yaw), time.monotonic())
            except h.UiInputError:
                self._target_snap.end(None, time.monotonic())
            self._last_target = np.full(3, np.nan)  # re-place the gizmo from the telemetry
        self._on_target(phase, position, wxyz)

    # ----------------------------------------------------------------- per frame
    def _update_robot(self, tel: Telemetry) -> None:
        self._robot_pose.update(tel.base_position, tel.base_wxyz)
        if self.urdf is None or not self._urdf_joints:
            return
        names = tuple(tel.joint_names)
        if self._joint_map is None or self._joint_map[0] != names:
            index = {n: i for i, n in enumerate(names)}
            self._joint_map = (
                names,
                np.array([index.get(n, -1) for n in self._urdf_joints], dtype=int),
            )
        idx = self._joint_map[1]
        q = np.zeros(len(self._urdf_joints))
        angles = np.asarray(tel.joint_angles, dtype=float)
        have = idx >= 0
        q[have] = angles[idx[have]]
        if self.poser is not None:
            self.poser.update(q)
        else:
            self.urdf.update_cfg(q)

    def _update_team(self, tel: Telemetry) -> None:
        """A soccer match: the other robots (:class:`TeamRobots`); the shown robot's own
        footprints (``footprints`` layer) follow its footprints checkbox too."""
        joints = None if self._joint_map is None else (len(self._urdf_joints), self._joint_map[1])
        self.team.update(tel, joints)
        shown = not tel.robots or tel.shown_robot not in self.view.hidden_footprints
        self.feet_done.visible = shown
        self.feet_plan.visible = shown

    def _update_target(self, tel: Telemetry) -> None:
        self._lock_target(bool(tel.robots))
        t = np.asarray(tel.target, dtype=float)
        if not self._target_snap.follow(t, time.monotonic()):
            return  # being dragged, or released and not yet applied by the session
        if np.allclose(t, self._last_target, atol=1e-6):
            return
        self._last_target = t.copy()
        self.target.position = (t[0], t[1], 0.0)
        self.target.wxyz = wxyz_from_yaw(t[2])

    def _lock_target(self, locked: bool) -> None:
        """A match sets every robot's goal itself (a dragged target would be refused): there the
        target shows the shown robot's goal with no handles to drag; a one-robot scenario gets
        them back."""
        if locked == self._target_locked:
            return
        self._target_locked = locked
        self.target.active_axes = (False, False, False) if locked else (True, True, False)
        self.target.disable_rotations = locked
        self.target.disable_sliders = locked

    def _update_plan(self, tel: Telemetry) -> None:
        path = np.asarray(tel.path, dtype=float).reshape(-1, 3)
        if path.shape[0] >= 2:
            if self._changed("path", path):
                pts = np.column_stack([path[:, :2], np.full(path.shape[0], 0.02)])
                _set_segments(self.path_line, _polyline_segments(densify(pts)))
                self.waypoints.points = pts.astype(np.float32)
                colors = np.tile(np.array(COLOR["waypoint"], np.uint8), (len(pts), 1))
                self.waypoints.colors = colors
                self.waypoints.visible = True
            nxt = self._next_waypoint(tel, path)
            self.next_waypoint.position = (nxt[0], nxt[1], 0.05)
            self.next_waypoint.visible = True
        else:
            self._keys.pop("path", None)
            self.path_line.visible = False
            self.waypoints.visible = False
            self.next_waypoint.visible = False

    def _update_current_request(self, tel: Telemetry) -> None:
        """Highlight the request being walked: its straight leg, or an arc for a turn."""
        span = np.asarray(tel.current_request_span, dtype=float).reshape(-1, 3)
        if not self._changed("request", span):
            return
        if span.shape[0] != 2:
            self.current_request.visible = False
            return
        points = densify(current_request_points(span))
        _set_segments(self.current_request, _polyline_segments(points))

    @staticmethod
    def _next_waypoint(tel: Telemetry, path: np.ndarray) -> np.ndarray:
        """The first waypoint ahead of the robot: the one after the closest to its pose."""
        d = np.hypot(path[:, 0] - tel.pose[0], path[:, 1] - tel.pose[1])
        k = int(np.argmin(d))
        return path[min(k + 1, path.shape[0] - 1)]

    def _update_gait(self, tel: Telemetry) -> None:
        self.feet_done.show(tel.footsteps_executed, COLOR["left_done"], COLOR["right_done"])
        self.feet_plan.show(tel.footsteps_planned, COLOR["left_plan"], COLOR["right_plan"])
        self._gait_frames += 1
        if self._gait_frames % TRAIL_EVERY == 1 or TRAIL_EVERY == 1:
            # the trail is the largest array sent per frame (up to 1500 segments): 10 Hz is enough
            trail = np.asarray(tel.com_trail, dtype=float).reshape(-1, 3)
            trail = trail[newest_subsample(trail.shape[0], TRAIL_POINTS)]
            _set_segments(self.com_trail, _polyline_segments(trail))
        poly = np.asarray(tel.support_polygon, dtype=float).reshape(-1, 2)
        if self._changed("support", poly):
            if poly.shape[0] >= 2:
                closed = np.vstack([poly, poly[:1]])
                pts = np.column_stack([closed, np.full(closed.shape[0], 0.006)])
                _set_segments(self.support, _polyline_segments(pts))
            else:
                self.support.visible = False
        g = tel.gait
        points = {
            "com_trail": np.asarray(tel.com_measured, dtype=float)[:2],
            "zmp_des": None if g is None else np.asarray(g.zmp_desired, dtype=float)[:2],
            "zmp_lip": None if g is None else np.asarray(g.zmp_lip, dtype=float)[:2],
            "cop": np.asarray(tel.cop, dtype=float)[:2],
        }
        for key, p in points.items():
            m = self.markers[key]
            if p is None or not np.all(np.isfinite(p)):
                m.visible = False
                continue
            m.position = (p[0], p[1], self._marker_z[key])
            m.visible = True

    def update(self, tel: Telemetry) -> None:
        """Pose every node from ``tel`` (call inside ``server.atomic()``)."""
        self._update_robot(tel)
        self._update_team(tel)
        self._update_target(tel)
        self.obstacles.update(tel)
        self._update_plan(tel)
        self._update_current_request(tel)
        self._update_gait(tel)
        self.contact.update(tel)
        if self.layers["inflated"].visible:  # rebuilt when shown again (a rolling ball moves it)
            self.inflated.update(tel)
        self.view.update(tel)
