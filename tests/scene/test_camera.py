"""The one ray convention: pixel centres, row 0 at the top, vertical field of view."""

import math

import numpy as np
import pytest

from scene.camera import camera_frame, directions_at, pixel_directions, project
from scene.spec import CameraSpec

CAM = CameraSpec(position=(1.0, -5.0, 0.5), look_at=(0.0, 0.0, 2.0), up=(0, 0, 1), fov_deg=50.0,
                 width=40, height=30)


def test_look_at_projects_to_the_image_centre():
    xy, depth = project(CAM, np.array([CAM.look_at]))
    np.testing.assert_allclose(xy[0], [20.0, 15.0], atol=1e-9)
    assert depth[0] > 0


def test_row_zero_is_the_top_and_column_zero_the_left():
    fr = camera_frame(CAM)
    target = np.asarray(CAM.look_at)
    up_xy, _ = project(CAM, np.array([target + 0.5 * fr.up]))
    right_xy, _ = project(CAM, np.array([target + 0.5 * fr.right]))
    assert up_xy[0, 1] < 15.0 and right_xy[0, 0] > 20.0
    assert fr.up[2] > 0, "the image's up is the world's up"
    # Right is to the right when looking along +y from -y with z up: +x.
    flat = CameraSpec(position=(0, -5, 0), look_at=(0, 0, 0))
    assert camera_frame(flat).right[0] == pytest.approx(1.0)


def test_vertical_fov_spans_the_image_height():
    d = directions_at(CAM, np.array([20.0, 20.0]), np.array([0.0, 30.0]))
    ang = math.degrees(math.acos(np.clip(d[0] @ d[1], -1, 1)))
    assert ang == pytest.approx(CAM.fov_deg, rel=1e-12)


def test_pixel_directions_are_unit_and_project_back_to_pixel_centres():
    d = pixel_directions(CAM)
    assert d.shape == (30, 40, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0)
    pts = np.asarray(CAM.position) + 3.0 * d.reshape(-1, 3)
    xy, depth = project(CAM, pts)
    j, i = np.meshgrid(np.arange(30), np.arange(40), indexing="ij")
    np.testing.assert_allclose(xy[:, 0], (i + 0.5).ravel(), atol=1e-9)
    np.testing.assert_allclose(xy[:, 1], (j + 0.5).ravel(), atol=1e-9)
    assert np.all(depth > 0)


def test_points_behind_the_eye_have_negative_depth():
    _, depth = project(CAM, np.array([[1.0, -10.0, 0.5]]))
    assert depth[0] < 0


def test_far_from_points_masks_the_projection_neighbourhood():
    from scene.camera import far_from_points
    m = far_from_points(CAM, np.array([CAM.look_at, [1.0, -10.0, 0.5]]), 2.0)  # the second is behind the eye
    assert not m[15, 20] and not m[14, 19] and m[15, 23] and m.sum() == CAM.width * CAM.height - 12
