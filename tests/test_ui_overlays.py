"""Inflated obstacles and foot-contact plates on a real viser server, from the planner's own
geometry (planner.collision.Scene) and hand-made telemetry."""

from __future__ import annotations

import numpy as np
import pytest
import viser

from app.scenario import ObstacleSpec
from app.ui.gui import feet_markdown, status_markdown
from app.ui.overlays import INFLATED_Z, inflated_outlines, rounded_box_outline
from app.ui.scene import COLOR, HIDDEN_LAYERS
from planner.collision import Scene
from planner.field import Field
from tests import test_ui_scene
from tests.test_ui_scene import Recorder, build, make_telemetry

server = test_ui_scene.server  # the same real viser server fixture

DISC = ObstacleSpec(kind="disc", x=1.5, y=0.8, radius=0.25)
BOX = ObstacleSpec(kind="box", x=-3.0, y=2.0, size_x=0.4, size_y=1.5, yaw=0.6)


@pytest.mark.parametrize("clearance", [0.0, 0.05, 0.3])
def test_outlines_are_the_planners_grown_boundary(clearance: float) -> None:
    tel = make_telemetry(obstacles=(DISC, BOX), clearance=clearance, robot_radius=0.2)
    outlines, bounds = inflated_outlines(tel)
    full = Scene.build(Field.robocup3d(), [DISC.planner_obstacle(), BOX.planner_obstacle()],
                       0.2, clearance)  # fmt: skip
    # every grown shape the planner checks is drawn, goal posts and nets included
    assert len(outlines) == len(full.discs) + len(full.boxes) > 2
    np.testing.assert_allclose(bounds, full.bounds)
    for ob, shape in ((DISC, outlines[0]), (BOX, outlines[len(full.discs)])):
        alone = Scene.build(Field.robocup3d(), [ob.planner_obstacle()], 0.2, clearance,
                            include_fixed=False)  # fmt: skip
        # on the boundary: signed clearance 0 within 1 mm (the polygon's chords cut the
        # arcs by at most m (1 - cos(pi / 48)) ~ 0.3 mm at m = 0.5 m)
        c = alone.points_clearance(shape)
        assert np.abs(c).max() < 1e-3, (ob.kind, clearance, np.abs(c).max())


def test_rounded_box_outline_is_the_box_grown_by_the_margin() -> None:
    p = rounded_box_outline(0.0, 0.0, 1.0, 0.0, hx=0.5, hy=0.25, margin=0.1)
    assert p[:, 0].max() == pytest.approx(0.6) and p[:, 1].max() == pytest.approx(0.35)
    assert p[:, 0].min() == pytest.approx(-0.6) and p[:, 1].min() == pytest.approx(-0.35)


def test_inflated_layer_hidden_by_default_follows_clearance_and_obstacles(
    server: viser.ViserServer,
) -> None:
    scene, gui = build(server, Recorder())
    assert "inflated" in HIDDEN_LAYERS and not scene.layers["inflated"].visible
    assert gui.layer_boxes["inflated"].value is False
    gui.layer_boxes["inflated"].value = True
    assert scene.layers["inflated"].visible
    tel = make_telemetry(obstacles=(DISC,), clearance=0.05, robot_radius=0.2)
    scene.update(tel)
    scene.update(tel)
    lay = scene.inflated
    assert lay.rebuilds == 1  # unchanged obstacles and clearance: nothing re-sent

    def disc_reach() -> float:
        v = np.asarray(lay.mesh.vertices)
        near = np.hypot(v[:, 0] - DISC.x, v[:, 1] - DISC.y) < 1.5
        assert np.allclose(v[:, 2], INFLATED_Z)
        return float(np.hypot(v[near, 0] - DISC.x, v[near, 1] - DISC.y).max())

    assert disc_reach() == pytest.approx(0.25 + 0.2 + 0.05, abs=1e-6)
    scene.update(make_telemetry(obstacles=(DISC,), clearance=0.3, robot_radius=0.2))
    assert lay.rebuilds == 2 and disc_reach() == pytest.approx(0.75, abs=1e-6)
    moved = ObstacleSpec(kind="disc", x=4.0, y=-1.0, radius=0.25)
    n = lay.shapes
    scene.update(make_telemetry(obstacles=(moved, BOX), clearance=0.3, robot_radius=0.2))
    assert lay.rebuilds == 3 and lay.shapes == n + 1
    v = np.asarray(lay.mesh.vertices)
    assert np.hypot(v[:, 0] - 4.0, v[:, 1] + 1.0).min() < 1e-6  # the fan's centre moved too
    assert COLOR["inflated"] not in (COLOR["obstacle"], COLOR["path"])


def test_soles_coloured_by_contact_and_force_readout(server: viser.ViserServer) -> None:
    scene, _gui = build(server, Recorder())
    feet = np.array([[0.0, 0.05, 0.0, 0.0], [0.1, -0.05, 0.02, 0.3]])
    tel = make_telemetry(feet=feet, foot_contact=(True, False), foot_force=np.array([49.7, 0.0]))
    scene.update(tel)
    left, right = scene.contact.plates
    assert tuple(left.color) == COLOR["contact_loaded"]
    assert tuple(right.color) == COLOR["contact_free"]
    assert left.visible and right.visible
    np.testing.assert_allclose(right.position[:2], (0.1, -0.05))
    assert right.position[2] > 0.02  # the lifted foot's plate is under that foot, not the grass
    scene.update(make_telemetry(feet=feet, foot_contact=(False, True)))
    assert tuple(left.color) == COLOR["contact_free"]
    assert tuple(right.color) == COLOR["contact_loaded"]
    text = feet_markdown(tel)
    assert "L loaded  49.7 N" in text and "R in the air   0.0 N" in text
    assert text in status_markdown(tel)
    scene.update(make_telemetry())  # no measured feet yet: no plates
    assert not left.visible and not right.visible
