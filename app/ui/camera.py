"""Camera math of the playground: framing points, the preset views, projection to the canvas.

Pure numpy, no viser and no browser (``app.ui.viewer`` binds it to the clients' cameras). A view
is an eye ``position`` and a ``look_at`` point in the field frame (z up, metres); a ``Lens`` is a
pinhole camera's vertical field of view, aspect ratio and the part of the canvas left free by
the GUI panel (which floats over the right of the canvas). Normalised device coordinates (NDC)
run from -1 to 1 across the canvas, x to the right and y up.

The presets:

- ``overview``: an eye over the robot's shoulder, looking so that the robot, its planned path and
  its target all lie in the free part of the canvas (a perspective view: the robot near and
  large, the target far). The page opens on it and ⚙ → Reset View returns to it.
- ``closeup``: the robot, from its front left, filling the free canvas.
- ``feet``: the legs and soles from the robot's left side, slightly from above, so the ZMP and
  COP markers on the soles read against the sole outlines.
- ``field``: the whole field from straight above (+x to the right, +y up on screen).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from viser.transforms import SO3

from app.errors import InvalidArgument

Z_UP = np.array([0.0, 0.0, 1.0])
#: Width [px] of the canvas strip the GUI panel covers on the right (viser's "large" panel
#: measured 384 px wide plus its 16 px margin and a few px of slack).
PANEL_PX = 420.0
#: The robot's bounding box in its own frame [m]: x along its heading, y to its left, z up
#: (a NAO is 0.57 m tall; the arms reach about 0.15 m to each side).
ROBOT_BOX = ((-0.10, 0.10), (-0.15, 0.15), (0.0, 0.58))
#: Box around the legs and soles [m] (robot frame) framed by the feet view: a step ahead and
#: behind, both soles, from the ground up to the hips.
FEET_BOX = ((-0.22, 0.22), (-0.16, 0.16), (0.0, 0.34))
#: Over-the-shoulder eye of the overview [m]: behind the robot, to its left, above the ground.
SHOULDER = (1.1, 0.45, 0.95)


class Preset(StrEnum):
    """A camera preset: the overview over the robot's shoulder, the robot close up, its feet from
    its left, the whole field from above."""

    OVERVIEW = "overview"
    CLOSEUP = "closeup"
    FEET = "feet"
    FIELD = "field"


@dataclass(frozen=True)
class Lens:
    """Pinhole camera: vertical field of view ``fov_y`` [rad], ``aspect`` = width / height, and
    ``x_max`` the right edge [NDC] of the canvas part not covered by the GUI panel."""

    fov_y: float = math.radians(75.0)
    aspect: float = 1.6
    x_max: float = 1.0

    def __post_init__(self) -> None:
        if not (0.05 < self.fov_y < 3.0 and 0.1 < self.aspect < 10.0):
            raise InvalidArgument(f"Lens needs fov_y in (0.05, 3) rad, aspect in (0.1, 10): {self}")
        if not 0.2 - 1e-9 <= self.x_max <= 1.0:
            raise InvalidArgument(f"Lens.x_max must lie in [0.2, 1], got {self.x_max}")

    @staticmethod
    def for_canvas(
        width: float, height: float, fov_y: float = math.radians(75.0), panel_px: float = PANEL_PX
    ) -> Lens:
        """The lens of a ``width`` × ``height`` [px] canvas whose right ``panel_px`` are covered
        (never more than 40 % of the width)."""
        if not (width > 0 and height > 0 and math.isfinite(width) and math.isfinite(height)):
            return Lens(fov_y=fov_y)
        covered = min(max(panel_px, 0.0) / width, 0.4)
        return Lens(fov_y=fov_y, aspect=width / height, x_max=1.0 - 2.0 * covered)

    @property
    def tan_y(self) -> float:
        """tan of half the vertical field of view."""
        return math.tan(0.5 * self.fov_y)

    @property
    def tan_x(self) -> float:
        """tan of half the horizontal field of view."""
        return self.aspect * self.tan_y


@dataclass(frozen=True)
class View:
    """A camera pose: eye ``position`` and ``look_at`` point [m], field frame, z up."""

    position: np.ndarray
    look_at: np.ndarray

    def __post_init__(self) -> None:
        p = np.asarray(self.position, dtype=float).reshape(3)
        q = np.asarray(self.look_at, dtype=float).reshape(3)
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            raise InvalidArgument(f"View needs finite points, got {p}, {q}")
        if np.linalg.norm(q - p) < 1e-6:
            raise InvalidArgument("View.look_at must differ from its position")
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "look_at", q)

    @property
    def forward(self) -> np.ndarray:
        """Unit viewing direction."""
        d = self.look_at - self.position
        return d / np.linalg.norm(d)

    def moved(self, delta: Sequence[float]) -> View:
        """The same view translated by ``delta`` [m] (what following the robot does)."""
        d = np.asarray(delta, dtype=float).reshape(3)
        return View(self.position + d, self.look_at + d)

    def __repr__(self) -> str:
        p, q = self.position, self.look_at
        return f"View(position=({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}), look_at=({q[0]:.2f}, {q[1]:.2f}, {q[2]:.2f}))"  # noqa: E501


def camera_axes(forward: Sequence[float], up: Sequence[float] = Z_UP) -> np.ndarray:
    """Rows (right, up, forward) of a camera looking along ``forward`` with ``up`` as the world
    up (the screen's up is ``up`` made perpendicular to ``forward``). Looking straight along
    ``up`` the screen's up is taken as +y."""
    f = np.asarray(forward, dtype=float)
    f = f / np.linalg.norm(f)
    r = np.cross(f, np.asarray(up, dtype=float))
    if np.linalg.norm(r) < 1e-9:
        r = np.cross(f, (0.0, 1.0, 0.0))
    r = r / np.linalg.norm(r)
    return np.stack([r, np.cross(r, f), f])


def axes_from_wxyz(wxyz: Sequence[float]) -> np.ndarray:
    """Rows (right, up, forward) of a viser client camera of orientation ``wxyz`` (OpenCV
    convention: camera +x right, +y down, +z forward)."""
    rot = SO3(np.asarray(wxyz, dtype=float).reshape(4)).as_matrix()  # normalises ``wxyz``
    return np.stack([rot[:, 0], -rot[:, 1], rot[:, 2]])


def project(
    eye: Sequence[float], axes: np.ndarray, lens: Lens, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """NDC (N, 2) and depth (N,) [m] of ``points`` (N, 3) seen from ``eye`` with camera
    ``axes`` (rows right, up, forward). Points at or behind the eye get NaN NDC."""
    rel = np.asarray(points, dtype=float).reshape(-1, 3) - np.asarray(eye, dtype=float)
    cam = rel @ np.asarray(axes, dtype=float).T
    depth = cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc = np.column_stack([cam[:, 0] / depth / lens.tan_x, cam[:, 1] / depth / lens.tan_y])
    ndc[depth <= 1e-6] = np.nan
    return ndc, depth


def project_view(view: View, lens: Lens, points: np.ndarray) -> np.ndarray:
    """NDC (N, 2) of ``points`` in ``view`` (NaN behind the eye)."""
    return project(view.position, camera_axes(view.forward), lens, points)[0]


def to_pixels(ndc: np.ndarray, width: float, height: float) -> np.ndarray:
    """Canvas pixel coordinates (x right, y down) of NDC points."""
    ndc = np.asarray(ndc, dtype=float).reshape(-1, 2)
    return np.column_stack([(ndc[:, 0] + 1.0) * 0.5 * width, (1.0 - ndc[:, 1]) * 0.5 * height])


def slack(ndc: np.ndarray, lens: Lens) -> float:
    """How far [NDC] the worst point lies inside the free canvas (negative: outside, -inf: a
    point behind the eye)."""
    ndc = np.asarray(ndc, dtype=float).reshape(-1, 2)
    if ndc.shape[0] == 0:
        return math.inf
    if not np.all(np.isfinite(ndc)):
        return -math.inf
    x, y = ndc[:, 0], ndc[:, 1]
    return float(np.min(np.minimum.reduce([x + 1.0, lens.x_max - x, y + 1.0, 1.0 - y])))


def _window(lo: float, hi: float, margin: float) -> tuple[float, float]:
    """[lo, hi] shrunk about its centre by the fraction ``margin``."""
    c, w = 0.5 * (lo + hi), 0.5 * (hi - lo) * (1.0 - margin)
    return c - w, c + w


def _fit_axis(a: np.ndarray, depth: np.ndarray, lo: float, hi: float) -> tuple[float, float]:
    """Lateral offset and depth of the eye, along one screen axis, closest to the points that
    still sees them all within the slopes [lo, hi] (lo < 0 < hi): a point at lateral ``a`` and
    depth ``d`` is in view when lo ≤ (a − a_e)/(d − d_e) ≤ hi."""
    right = float(np.min(depth - a / hi))  # d_e ≤ right + a_e / hi
    left = float(np.min(depth - a / lo))  # d_e ≤ left + a_e / lo
    a_e = (left - right) / (1.0 / hi - 1.0 / lo)
    return a_e, right + a_e / hi


def frame_points(
    points: np.ndarray,
    forward: Sequence[float],
    lens: Lens,
    *,
    margin: float = 0.1,
    focus: Sequence[float] | None = None,
    min_distance: float = 0.3,
    up: Sequence[float] = Z_UP,
) -> View:
    """The closest view looking along ``forward`` that shows every point of ``points`` (N, 3)
    in the free canvas shrunk by ``margin`` (fraction of each half-extent).

    Exact for a pinhole: per screen axis the eye must lie behind the two planes through the
    outermost points at the window's edge slopes; the lateral offset that meets both planes
    gives the nearest eye (``_fit_axis``). The eye stays ``min_distance`` [m] in front of the
    nearest point. ``look_at`` is on the viewing axis at the depth of ``focus`` (default: the
    points' centroid), so orbiting turns about the framed thing.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if pts.shape[0] == 0 or not np.all(np.isfinite(pts)):
        raise InvalidArgument("frame_points needs at least one finite point")
    if not 0.0 <= margin < 0.9:
        raise InvalidArgument(f"margin must lie in [0, 0.9), got {margin}")
    axes = camera_axes(forward, up)
    local = pts @ axes.T
    x_lo, x_hi = _window(-lens.tan_x, lens.x_max * lens.tan_x, margin)
    y_lo, y_hi = _window(-lens.tan_y, lens.tan_y, margin)
    x_e, dx = _fit_axis(local[:, 0], local[:, 2], x_lo, x_hi)
    y_e, dy = _fit_axis(local[:, 1], local[:, 2], y_lo, y_hi)
    d_e = min(dx, dy, float(np.min(local[:, 2])) - min_distance)
    eye = axes.T @ np.array([x_e, y_e, d_e])
    target = pts.mean(axis=0) if focus is None else np.asarray(focus, dtype=float)
    depth = max(float((target - eye) @ axes[2]), min_distance)
    return View(eye, eye + depth * axes[2])


def aim(
    eye: Sequence[float], points: np.ndarray, lens: Lens, up: Sequence[float] = Z_UP
) -> tuple[np.ndarray, float]:
    """The viewing direction from a fixed ``eye`` that keeps ``points`` (N, 3) deepest inside
    the free canvas, and that depth (``slack``; negative when they cannot all be seen).

    A coarse-to-fine search over heading and pitch (5° then 1° steps, each one vectorised
    projection of all candidates): unlike centring the points' angular extent it is right for
    an off-centre window and for points far apart in depth. Pitch stays within ±70° of level.
    """
    e = np.asarray(eye, dtype=float)
    rel = np.asarray(points, dtype=float).reshape(-1, 3) - e
    mean = rel.mean(axis=0)
    yaw, pitch = math.atan2(mean[1], mean[0]), math.atan2(mean[2], math.hypot(mean[0], mean[1]))
    best = -math.inf
    for span, step in ((math.radians(70.0), math.radians(5.0)), (math.radians(5.0), 0.0175)):
        offsets = np.arange(-span, span + 1e-9, step)
        yy, pp = np.meshgrid(yaw + offsets, np.clip(pitch + offsets, -1.22, 1.22))
        yy, pp = yy.ravel(), pp.ravel()
        f = np.column_stack([np.cos(pp) * np.cos(yy), np.cos(pp) * np.sin(yy), np.sin(pp)])
        r = np.cross(f, np.asarray(up, dtype=float))
        r /= np.linalg.norm(r, axis=1, keepdims=True)
        u = np.cross(r, f)
        depth = rel @ f.T  # (N, K)
        with np.errstate(divide="ignore", invalid="ignore"):
            x = (rel @ r.T) / depth / lens.tan_x
            y = (rel @ u.T) / depth / lens.tan_y
        s = np.minimum.reduce([x + 1.0, lens.x_max - x, y + 1.0, 1.0 - y])
        s = np.where(depth > 1e-6, s, -np.inf).min(axis=0)
        k = int(np.argmax(s))
        if s[k] > best:
            best, yaw, pitch = float(s[k]), float(yy[k]), float(pp[k])
    return _direction(yaw, pitch), best


def box_corners(
    x: float, y: float, yaw: float, box: tuple[tuple[float, float], ...] = ROBOT_BOX
) -> np.ndarray:
    """The 8 corners (8, 3) of a box given in a robot frame at (x, y) turned by ``yaw`` [rad]."""
    (x0, x1), (y0, y1), (z0, z1) = box
    local = np.array([[a, b, c] for a in (x0, x1) for b in (y0, y1) for c in (z0, z1)])
    c, s = math.cos(yaw), math.sin(yaw)
    out = local.copy()
    out[:, 0] = x + c * local[:, 0] - s * local[:, 1]
    out[:, 1] = y + s * local[:, 0] + c * local[:, 1]
    return out


def _direction(azimuth: float, pitch: float) -> np.ndarray:
    """Unit vector of heading ``azimuth`` [rad] pitched by ``pitch`` [rad] (negative: down)."""
    return np.array(
        [math.cos(pitch) * math.cos(azimuth), math.cos(pitch) * math.sin(azimuth), math.sin(pitch)]
    )


def overview(
    pose: Sequence[float],
    target: Sequence[float],
    path: np.ndarray,
    lens: Lens,
    *,
    margin: float = 0.06,
    max_path_points: int = 40,
) -> View:
    """Over the robot's shoulder: robot at ``pose`` (x, y, yaw), its ``path`` (N, ≥2) and its
    ``target`` (x, y, ...) all in the free canvas, the robot near (≈ 1.4 m from the eye).

    The eye sits ``SHOULDER`` behind the robot (away from the target, or from its heading when
    the target is close) and to its left; when the way ahead (``path_ahead``) bends too far to
    be seen from there the eye backs off a little, then drops the path and keeps the robot and
    target; when even those do not fit (the target behind the robot's shoulder, e.g. just
    after a re-target) it gives the close-up rather than a view where the robot is small.
    """
    x, y, yaw = (float(v) for v in pose[:3])
    goal = np.array([float(target[0]), float(target[1])])
    d = goal - (x, y)
    dist = float(np.hypot(*d))
    u = d / dist if dist > 0.5 else np.array([math.cos(yaw), math.sin(yaw)])
    left = np.array([-u[1], u[0]])
    robot = box_corners(x, y, yaw)
    far = np.array([[goal[0], goal[1], 0.0], [goal[0], goal[1], 0.3]])
    way = path_ahead(path, x, y)
    if way.shape[0] > max_path_points:
        way = way[np.linspace(0, way.shape[0] - 1, max_path_points).round().astype(int)]
    way3 = np.column_stack([way[:, :2], np.zeros(way.shape[0])]) if way.size else np.zeros((0, 3))
    back, side, height = SHOULDER
    # Backing off shrinks the robot: at most 1.5 × SHOULDER (the robot then covers ≥ 1 % of
    # the canvas), else the close-up.
    tries = (
        (np.vstack([robot, far, way3]), (1.0, 1.3)),
        (np.vstack([robot, far]), (1.0, 1.5)),
    )
    for points, scales in tries:
        for k in scales:
            ground = np.array([x, y]) - k * back * u + k * side * left
            eye = np.array([ground[0], ground[1], k * height])
            f, s = aim(eye, points, lens)
            if s >= margin:
                depth = max(float((robot.mean(axis=0) - eye) @ f), 0.3)
                return View(eye, eye + depth * f)
    return closeup(pose, lens)


def path_ahead(path: np.ndarray, x: float, y: float) -> np.ndarray:
    """The waypoints (K, 3) of ``path`` (N, 3) still ahead of a robot at (x, y) [m]: those
    after the waypoint closest to it (the path of a plan starts where the plan was made)."""
    way = np.asarray(path, dtype=float).reshape(-1, 3)
    if way.shape[0] < 2:
        return way
    k = int(np.argmin(np.hypot(way[:, 0] - x, way[:, 1] - y)))
    return way[min(k + 1, way.shape[0] - 1) :]


def closeup(pose: Sequence[float], lens: Lens, margin: float = 0.15) -> View:
    """The robot at ``pose`` (x, y, yaw) from its front left, 18° from above, filling the free
    canvas; orbiting turns about its torso."""
    x, y, yaw = (float(v) for v in pose[:3])
    forward = _direction(yaw + math.radians(35.0) + math.pi, math.radians(-18.0))
    return frame_points(box_corners(x, y, yaw), forward, lens, margin=margin, focus=(x, y, 0.3))


def feet(pose: Sequence[float], lens: Lens, margin: float = 0.08) -> View:
    """The legs and soles of the robot at ``pose`` from its left side, 25° from above (the
    walking direction runs across the screen, the ZMP and COP markers read on the soles)."""
    x, y, yaw = (float(v) for v in pose[:3])
    forward = _direction(yaw - math.pi / 2, math.radians(-25.0))
    corners = box_corners(x, y, yaw, FEET_BOX)
    return frame_points(corners, forward, lens, margin=margin, focus=(x, y, 0.05))


def field(half_length: float, half_width: float, border: float, lens: Lens) -> View:
    """The whole field (with its border) from above, +x to the right and +y up on screen."""
    hx, hy = half_length + border, half_width + border
    corners = np.array([[sx * hx, sy * hy, 0.0] for sx in (-1, 1) for sy in (-1, 1)])
    forward = np.array([0.0, 0.02, -1.0])  # a hair off vertical keeps the orbit's up defined
    return frame_points(corners, forward, lens, margin=0.02, focus=(0.0, 0.0, 0.0))


class EyeOffset:
    """The eye offset (eye − orbit centre) [m] following keeps for one tab, and its centre height.

    viser's server-side copy of a tab's camera is replaced whole by each report of the tab, but
    the server's own moves set it one attribute at a time (centre, eye, centre), so a report
    that lands in the middle of a move leaves a copy with the tab's older eye and the server's
    newer centre. Read back as the offset, that tear shortens or lengthens it by the robot's
    travel since the report's view was sent (measured at ×4: 1.31 → 1.41 m in one frame, and
    1.31 → 2.27 → 3.07 m over 5 s of walking). So following keeps its own offset, set by the
    views it sends (:meth:`sent` with ``adopt``) and changed by a report only when the report's
    eye is none the server sent in the last ``keep`` moves, i.e. the user orbited or zoomed
    (:meth:`report`). A report of a sent eye — late, torn or not — changes nothing.
    """

    #: [m] how close a reported eye must lie to a sent one to be that one (a sent eye came back
    #: from the browser equal to the millimetre in the logged reports; a user's orbit or zoom
    #: moves it centimetres).
    SAME = 2e-3

    def __init__(self, eye: Sequence[float], centre: Sequence[float], keep: int = 1024) -> None:
        if keep < 1:
            raise InvalidArgument(f"EyeOffset keeps at least one sent eye, got keep={keep}")
        self._eyes = np.zeros((keep, 3))
        self._n = 0
        self._adopt(eye, centre)

    def _adopt(self, eye: Sequence[float], centre: Sequence[float]) -> None:
        e, c = np.asarray(eye, dtype=float), np.asarray(centre, dtype=float)
        self.offset = e - c
        self.centre_z = float(c[2])

    def sent(self, eye: Sequence[float], centre: Sequence[float], *, adopt: bool) -> None:
        """The server sent the tab this eye and centre; ``adopt``: a new view (a preset, the
        start of following) whose offset following keeps from now on."""
        self._eyes[self._n % len(self._eyes)] = eye
        self._n += 1
        if adopt:
            self._adopt(eye, centre)

    def was_sent(self, eye: Sequence[float]) -> bool:
        """Is ``eye`` one of the last ``keep`` eyes sent?"""
        if self._n == 0:
            return False
        eyes = self._eyes[: min(self._n, len(self._eyes))]
        d = np.abs(eyes - np.asarray(eye, dtype=float)).max(axis=1)
        return bool(d.min() <= self.SAME)

    def report(self, eye: Sequence[float], centre: Sequence[float]) -> bool:
        """The tab reported its camera; True when that is the user's own view, now adopted."""
        if self.was_sent(eye):
            return False
        self._adopt(eye, centre)
        return True
