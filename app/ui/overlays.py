"""Scene overlays drawn from planner and contact data: the planner's inflated obstacles, and
each sole coloured by its measured contact state.

Inflated obstacles (configuration space)
----------------------------------------
The planner treats the robot as a disc of radius r (``Telemetry.robot_radius``) and grows every
obstacle, the field's goal posts and nets included, by the margin m = r + c with c the
clearance (``planner.collision.Scene.build``, Minkowski sum): a disc of radius ρ becomes a disc
of radius ρ + m, a box of half sides (a, b) and yaw ψ the rounded rectangle of all points within
m of it. The robot's centre is valid iff it lies outside every grown shape and inside the
planning area shrunk by r. This layer draws exactly the grown shapes ``Scene.build`` returns
(its ``discs`` (D, 3) and ``boxes`` (B, 7) arrays, so nothing is copied from the planner) and
the shrunk area's outline, in the field frame [m] on the ground (z = ``INFLATED_Z``).

A grown box's outline in its own frame (u, v) is the four corner arcs
(±a, ±b) + m (cos φ, sin φ), φ over the quarter facing out of each corner, joined by straight
sides; the field-frame points are (x, y) + R(ψ) (u, v). Both shapes are convex, so each is
filled as a triangle fan about its centre. Checked numerically (tests/test_ui_overlays.py):
every outline point lies at signed clearance 0 ± 1 mm from ``Scene.points_clearance``.
"""

from __future__ import annotations

import math

import numpy as np
import viser

from app.telemetry import Telemetry
from app.ui.handlers import wxyz_from_yaw
from planner.collision import Scene
from planner.errors import PlannerError
from planner.field import Field
from sim.sides import SIDES

#: Height [m] of the inflated-obstacle layer: above the field lines (0.001 m), below the
#: footprints (0.002 .. 0.006 m).
INFLATED_Z = 0.0015
#: Points per full circle of an outline.
CIRCLE_POINTS = 48
#: Sole plate drawn for contact: a little larger than the 0.16 × 0.08 m sole so that its rim
#: shows around the NAO model's foot; thickness [m].
CONTACT_PLATE = (0.18, 0.10, 0.006)


def disc_outline(cx: float, cy: float, radius: float, n: int = CIRCLE_POINTS) -> np.ndarray:
    """(n, 2) points of a circle of ``radius`` [m] about (cx, cy), anticlockwise."""
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack([cx + radius * np.cos(a), cy + radius * np.sin(a)])


def rounded_box_outline(
    cx: float, cy: float, c: float, s: float, *, hx: float, hy: float, margin: float,
    n: int = CIRCLE_POINTS,
) -> np.ndarray:  # fmt: skip
    """(K, 2) outline of the box of half sides (hx, hy) [m] grown by ``margin`` [m], centred at
    (cx, cy) with heading cos ``c``, sin ``s`` (a row of ``Scene.boxes``), anticlockwise."""
    per = max(2, n // 4)
    pts = []
    for k, (su, sv) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
        phi = 0.5 * math.pi * k + np.linspace(0.0, 0.5 * math.pi, per)
        pts.append(
            np.column_stack([su * hx + margin * np.cos(phi), sv * hy + margin * np.sin(phi)])
        )
    uv = np.vstack(pts)
    return np.column_stack([cx + c * uv[:, 0] - s * uv[:, 1], cy + s * uv[:, 0] + c * uv[:, 1]])


def inflated_outlines(tel: Telemetry) -> tuple[list[np.ndarray], np.ndarray]:
    """The planner's grown shapes for ``tel`` (obstacles, field, robot radius, clearance) as
    outlines (each (K, 2), anticlockwise) and the planning area for the robot's centre as
    (x_min, x_max, y_min, y_max) [m]. Raises ``PlannerError`` for values the planner refuses."""
    scene = Scene.build(
        Field.by_kind(tel.field_kind),
        [o.planner_obstacle() for o in tel.obstacles],
        tel.robot_radius,
        tel.clearance,
    )
    shapes = [disc_outline(x, y, r) for x, y, r in scene.discs]
    shapes += [
        rounded_box_outline(cx, cy, c, s, hx=hx, hy=hy, margin=r)
        for cx, cy, c, s, hx, hy, r in scene.boxes
    ]
    return shapes, np.asarray(scene.bounds, dtype=float)


def fan_mesh(outlines: list[np.ndarray], z: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and faces (F, 3) filling convex ``outlines`` as triangle fans."""
    verts, faces, base = [], [], 0
    for p in outlines:
        k = p.shape[0]
        centre = p.mean(axis=0)
        verts.append(np.vstack([centre, p]))
        i = np.arange(k)
        faces.append(np.column_stack([np.zeros(k, int), 1 + i, 1 + (i + 1) % k]) + base)
        base += k + 1
    if not verts:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32)
    v2 = np.vstack(verts)
    v = np.column_stack([v2, np.full(v2.shape[0], z)]).astype(np.float32)
    return v, np.vstack(faces).astype(np.uint32)


def outline_segments(outlines: list[np.ndarray], bounds: np.ndarray, z: float) -> np.ndarray:
    """(N, 2, 3) closed-outline segments of every shape and of the area ``bounds``."""
    x0, x1, y0, y1 = (float(v) for v in bounds)
    area = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    segs = [np.stack([p, np.roll(p, -1, axis=0)], axis=1) for p in [*outlines, area]]
    s2 = np.concatenate(segs, axis=0)
    out = np.zeros((s2.shape[0], 2, 3), dtype=np.float32)
    out[:, :, :2] = s2
    out[:, :, 2] = z
    return out


class InflatedObstacles:
    """The ``inflated`` layer: a translucent fill and an outline of the planner's grown
    obstacles, rebuilt only when obstacles, field, robot radius or clearance change."""

    def __init__(self, server: viser.ViserServer, root: str, color: tuple[int, int, int]) -> None:
        self.server = server
        self.root = root
        self.color = color
        self.mesh: viser.MeshHandle | None = None
        self.outline: viser.LineSegmentsHandle | None = None
        self.rebuilds = 0
        self.shapes = 0
        self._key: tuple | None = None

    def update(self, tel: Telemetry) -> None:
        key = (tel.field_kind, tel.obstacles, float(tel.robot_radius), float(tel.clearance))
        if key == self._key:
            return
        self._key = key
        for h in (self.mesh, self.outline):
            if h is not None:
                h.remove()
        self.mesh = self.outline = None
        try:
            outlines, bounds = inflated_outlines(tel)
        except PlannerError:  # an obstacle the planner refuses: nothing true to draw
            self.shapes = 0
            return
        verts, faces = fan_mesh(outlines, INFLATED_Z)
        sc = self.server.scene
        self.mesh = sc.add_mesh_simple(
            f"{self.root}/fill",
            vertices=verts,
            faces=faces,
            color=self.color,
            opacity=0.3,
            material="toon3",
            side="double",
            cast_shadow=False,
            receive_shadow=False,
        )
        self.outline = sc.add_line_segments(
            f"{self.root}/outline",
            points=outline_segments(outlines, bounds, INFLATED_Z + 0.0005),
            colors=self.color,
            thickness=0.02,
        )
        self.shapes = len(outlines)
        self.rebuilds += 1


class ContactSoles:
    """The ``contact`` layer: a plate under each sole at its measured pose, coloured by whether
    the world measures that foot loaded."""

    def __init__(
        self,
        server: viser.ViserServer,
        root: str,
        loaded: tuple[int, int, int],
        unloaded: tuple[int, int, int],
    ) -> None:
        self.loaded, self.unloaded = loaded, unloaded
        self.plates = [
            server.scene.add_box(
                f"{root}/{side}",
                dimensions=CONTACT_PLATE,
                color=unloaded,
                material="toon3",
                cast_shadow=False,
                receive_shadow=False,
                visible=False,
            )
            for side in SIDES
        ]

        self._shown: list[tuple[bytes, bool] | None] = [None, None]

    def update(self, tel: Telemetry) -> None:
        """Pose and colour the plates from ``tel.feet`` / ``tel.foot_contact`` (sent only when
        a foot moved or its contact changed)."""
        feet = np.asarray(tel.feet, dtype=float).reshape(2, 4)
        for k, (plate, foot, on) in enumerate(
            zip(self.plates, feet, tel.foot_contact, strict=True)
        ):
            key = (foot.tobytes(), bool(on))
            if key == self._shown[k]:
                continue
            self._shown[k] = key
            if not np.all(np.isfinite(foot)) or not np.any(foot):
                plate.visible = False  # nothing measured yet
                continue
            plate.position = (foot[0], foot[1], foot[2] + 0.5 * CONTACT_PLATE[2] + 0.0005)
            plate.wxyz = wxyz_from_yaw(foot[3])
            color = self.loaded if on else self.unloaded
            if tuple(plate.color) != color:
                plate.color = color
            plate.visible = True
