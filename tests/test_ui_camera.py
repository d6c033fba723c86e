"""Camera math without a browser: framing, presets, projection (app/ui/camera.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.errors import InvalidArgument
from app.ui import camera as cam

LENS = cam.Lens.for_canvas(1280, 800)  # the GUI panel covers the right 420 px
FULL = cam.Lens(aspect=1.6)
START = (-12.0, -3.5, 0.0)  # cross_field: the robot's start and its goal
GOAL = (12.0, 3.0, 0.0)
PATH = np.array([[-12.0, -3.5, 0.0], [-4.0, -1.0, 0.3], [5.0, 2.0, 0.2], [12.0, 3.0, 0.0]])


def robot_share(view: cam.View, pose, lens: cam.Lens) -> float:
    """Share of the canvas covered by the robot's bounding box's projected bounding rectangle."""
    ndc = cam.project_view(view, lens, cam.box_corners(*pose))
    w, h = np.ptp(ndc, axis=0)
    return float(w * h / 4.0)


def test_lens_of_a_canvas_leaves_out_the_panel() -> None:
    assert LENS.aspect == pytest.approx(1.6)
    assert LENS.x_max == pytest.approx(1.0 - 2.0 * 420.0 / 1280.0)
    assert cam.Lens.for_canvas(600, 800).x_max == pytest.approx(0.2)  # at most 40 % covered
    assert cam.Lens.for_canvas(0, 0) == cam.Lens()  # a tab that reported no size yet
    with pytest.raises(InvalidArgument, match="x_max"):
        cam.Lens(x_max=0.1)


def test_projection_of_the_client_camera_matches_the_view() -> None:
    """A client's wxyz (OpenCV axes) built from a view projects points as the view does."""
    view = cam.View(np.array([1.0, -2.0, 1.5]), np.array([3.0, 1.0, 0.2]))
    axes = cam.camera_axes(view.forward)
    rot = np.column_stack([axes[0], -axes[1], axes[2]])  # camera x right, y down, z forward
    w = math.sqrt(max(0.0, 1.0 + np.trace(rot))) / 2.0
    wxyz = (w, (rot[2, 1] - rot[1, 2]) / (4 * w), (rot[0, 2] - rot[2, 0]) / (4 * w),
            (rot[1, 0] - rot[0, 1]) / (4 * w))  # fmt: skip
    np.testing.assert_allclose(cam.axes_from_wxyz(wxyz), axes, atol=1e-12)
    pts = np.array([[3.0, 1.0, 0.2], [2.0, 0.0, 0.0], [-5.0, 0.0, 0.0]])
    ndc = cam.project_view(view, FULL, pts)
    np.testing.assert_allclose(ndc[0], (0.0, 0.0), atol=1e-12)  # the look-at point: centre
    assert np.all(np.isnan(ndc[2]))  # behind the eye
    px = cam.to_pixels(ndc[:1], 1280, 800)
    np.testing.assert_allclose(px, [[640.0, 400.0]])


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(0, 3)), min_size=1, max_size=12
    ),
    st.floats(-math.pi, math.pi),
    st.floats(-1.4, -0.1),
)
def test_frame_points_shows_every_point_and_touches_the_margin(points, yaw, pitch) -> None:
    pts = np.array(points)
    forward = (math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch))
    view = cam.frame_points(pts, forward, LENS, margin=0.1, min_distance=0.3)
    ndc = cam.project_view(view, LENS, pts)
    np.testing.assert_allclose(view.forward, np.array(forward) / np.linalg.norm(forward), atol=1e-9)
    s = cam.slack(ndc, LENS)
    assert s >= 0.0  # every point in the free canvas
    depth = (pts - view.position) @ view.forward
    if depth.min() > 0.3 + 1e-6:  # not held back by the minimum distance: as close as can be
        x_lo, x_hi = cam._window(-1.0, LENS.x_max, 0.1)
        y_lo, y_hi = cam._window(-1.0, 1.0, 0.1)
        worst = np.min(np.minimum.reduce(
            [ndc[:, 0] - x_lo, x_hi - ndc[:, 0], ndc[:, 1] - y_lo, y_hi - ndc[:, 1]]))  # fmt: skip
        assert worst == pytest.approx(0.0, abs=1e-6)


def test_overview_frames_robot_path_and_target_with_the_robot_near() -> None:
    view = cam.overview(START, GOAL, PATH, LENS)
    pts = np.vstack([cam.box_corners(*START), [[GOAL[0], GOAL[1], 0.0]], PATH])
    assert cam.slack(cam.project_view(view, LENS, pts), LENS) > 0.0
    eye_to_robot = np.linalg.norm(view.position - np.array([START[0], START[1], 0.3]))
    assert eye_to_robot < 1.6  # near: the robot is large
    assert robot_share(view, START, LENS) > 0.02
    assert view.position[2] > 0.5  # above the robot, not in the grass
    # The orbit centre is ahead of the eye, on its axis.
    assert float((view.look_at - view.position) @ view.forward) > 0.3


def test_overview_ignores_the_path_already_walked_and_falls_back() -> None:
    mid = (-4.0, -1.0, 0.3)
    near = cam.overview(mid, GOAL, PATH, LENS)
    assert np.linalg.norm(near.position[:2] - mid[:2]) < 1.6  # not backed off by the path behind
    np.testing.assert_allclose(cam.path_ahead(PATH, *mid[:2]), PATH[2:])
    # At the target the eye goes behind the robot's heading.
    done = cam.overview(GOAL, GOAL, np.zeros((0, 3)), LENS)
    assert done.position[0] < GOAL[0]
    assert cam.slack(cam.project_view(done, LENS, cam.box_corners(*GOAL)), LENS) > 0.0


@pytest.mark.parametrize("yaw", [0.0, 1.0, -2.5])
def test_closeup_and_feet_views_fill_the_canvas_with_the_robot(yaw: float) -> None:
    pose = (2.0, -1.0, yaw)
    close = cam.closeup(pose, LENS)
    assert cam.slack(cam.project_view(close, LENS, cam.box_corners(*pose)), LENS) >= 0.0
    assert robot_share(close, pose, LENS) > 0.2
    feet = cam.feet(pose, LENS)
    box = cam.box_corners(*pose, cam.FEET_BOX)
    assert cam.slack(cam.project_view(feet, LENS, box), LENS) >= 0.0
    side = np.array([-math.sin(yaw), math.cos(yaw)])  # the robot's left
    eye = feet.position[:2] - pose[:2]
    assert float(eye @ side) > 0.8 * np.linalg.norm(eye)  # from the robot's left side
    assert math.degrees(math.asin(-feet.forward[2])) == pytest.approx(25.0)


def test_field_view_shows_the_whole_field_from_above() -> None:
    view = cam.field(15.0, 10.0, 1.0, LENS)
    corners = np.array([[sx * 16.0, sy * 11.0, 0.0] for sx in (-1, 1) for sy in (-1, 1)])
    ndc = cam.project_view(view, LENS, corners)
    assert cam.slack(ndc, LENS) >= 0.0
    assert view.forward[2] < -0.99
    # +x to the right, +y up on the screen.
    assert ndc[2, 0] > ndc[0, 0] and ndc[1, 1] > ndc[0, 1]


def test_aim_reports_points_it_cannot_show() -> None:
    eye = np.array([0.0, 0.0, 1.0])
    around = np.array([[3.0, 0.0, 0.0], [-3.0, 0.0, 0.0]])  # in front and behind
    _f, s = cam.aim(eye, around, LENS)
    assert s < 0.0
    f, s = cam.aim(eye, np.array([[3.0, 1.0, 0.0], [5.0, -1.0, 0.0]]), LENS)
    assert s > 0.0 and f[0] > 0.8 and f[2] < 0.0  # ahead, looking down at them


def test_views_are_validated_and_print_usefully() -> None:
    with pytest.raises(InvalidArgument, match="look_at"):
        cam.View(np.zeros(3), np.zeros(3))
    with pytest.raises(InvalidArgument, match="finite"):
        cam.View(np.array([np.nan, 0, 0]), np.zeros(3))
    v = cam.View(np.array([1.0, 2.0, 3.0]), np.zeros(3))
    assert repr(v) == "View(position=(1.00, 2.00, 3.00), look_at=(0.00, 0.00, 0.00))"
    np.testing.assert_allclose(v.moved((1.0, 0.0, 0.0)).look_at, (1.0, 0.0, 0.0))


def test_overview_keeps_the_robot_large_when_the_target_is_behind_it() -> None:
    """Just after a re-target the path may still be the old one, ahead, and the target behind."""
    pose = (0.0, 0.0, 0.0)
    old_path = np.array([[0.0, 0.0, 0.0], [8.0, 1.0, 0.0]])
    view = cam.overview(pose, (-10.0, 5.0), old_path, LENS)
    assert cam.slack(cam.project_view(view, LENS, cam.box_corners(*pose)), LENS) >= 0.0
    assert robot_share(view, pose, LENS) > 0.02


def test_following_keeps_its_eye_offset_through_late_and_torn_reports() -> None:
    # A tab followed at ×4: the server sends eye = centre + offset each frame while the robot
    # walks along x. A late report shows an older sent view; a torn copy (a report landing in
    # the middle of a move) pairs an older sent eye with a newer centre. Neither is the user's.
    offset = np.array([-1.099, 0.565, 0.436])
    centres = [np.array([-12.0 + 0.03 * k, -3.7, 0.514]) for k in range(200)]
    eo = cam.EyeOffset(centres[0] + offset, centres[0])
    for c in centres:
        eo.sent(c + offset, c, adopt=False)
    assert not eo.report(centres[150] + offset, centres[150])  # late, consistent
    assert not eo.report(centres[150] + offset, centres[199])  # torn: 1.47 m of travel apart
    assert np.allclose(eo.offset, offset) and eo.centre_z == pytest.approx(0.514)
    # the user zooms in to half the distance: an eye never sent, adopted with its centre
    zoomed = centres[199] + 0.5 * offset
    assert eo.report(zoomed, centres[199])
    assert np.allclose(eo.offset, 0.5 * offset)
    # a preset is a new view: its offset is kept from then on
    eo.sent(np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.0, 0.5]), adopt=True)
    assert np.allclose(eo.offset, (0.0, 0.0, 2.5)) and eo.centre_z == 0.5


def test_eye_offset_forgets_eyes_sent_longer_ago_than_it_keeps() -> None:
    eo = cam.EyeOffset((0.0, -2.0, 1.0), (0.0, 0.0, 0.5), keep=4)
    for k in range(6):
        eo.sent((float(k), -2.0, 1.0), (float(k), 0.0, 0.5), adopt=False)
    assert eo.was_sent((5.0, -2.0, 1.0)) and eo.was_sent((2.0, -2.0, 1.0))
    assert not eo.was_sent((1.0, -2.0, 1.0))  # pushed out of the last four
    assert not eo.was_sent((5.0, -2.0, 1.0 + 3 * cam.EyeOffset.SAME))
    with pytest.raises(InvalidArgument, match="at least one"):
        cam.EyeOffset((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), keep=0)
