"""Camera free-space screen: the grasp checker's rules on what the depth camera saw."""

from __future__ import annotations

import numpy as np
import pytest

from graspsmith.cloth.assets import make_cloth
from graspsmith.cloth.camera import DepthCamera, render_point_cloud
from graspsmith.cloth.estimate.free_space import DepthView, box_samples, camera_screen
from graspsmith.cloth.evaluate.grasp import (
    REASON_COLLISION,
    REASON_EMPTY,
    REASON_OK,
    REASON_TABLE,
    Box,
    check_grasp,
)
from graspsmith.cloth.evaluate.gripper import GraspPose, ParallelJawGripper
from graspsmith.cloth.types import ClothState
from graspsmith.errors import ConfigError

CAM = DepthCamera(position=(0.0, -0.6, 1.2))
GRIP = ParallelJawGripper()


def _height(x: np.ndarray) -> np.ndarray:
    return 0.04 * np.clip(1 - np.abs(x) / 0.1, 0, None)  # a 4 cm ridge along y at x = 0


@pytest.fixture(scope="module")
def ridge():
    a = make_cloth("towel")
    v = a.rest_vertices.astype(np.float64).copy()
    v[:, 2] = _height(v[:, 0])
    st = ClothState(asset=a, vertices=v)
    return st, DepthView.from_cloud(render_point_cloud(v, a.faces, CAM))


def _top_down(x: float, y: float, yaw: float) -> GraspPose:
    return GraspPose.top_down([x, y, float(_height(np.array([x]))[0]) - 0.003], yaw)


def test_points_in_front_of_the_surface_are_free_behind_it_not(ridge):
    _, view = ridge
    above = np.array([[0.2, 0.0, 0.05], [0.0, 0.0, 0.1], [0.3, 0.2, 0.01]])
    below = np.array([[0.2, 0.0, -0.01], [0.0, 0.0, 0.03], [0.3, 0.2, -0.05]])  # under the cloth
    assert not view.behind_surface(above).any()
    assert view.behind_surface(below).all()
    assert not view.behind_surface(np.array([[3.0, 0.0, 0.0], [0.0, -0.7, 1.3]])).any()  # off the image, behind the camera


def test_each_rule_of_the_checker_on_the_ridge(ridge):
    st, view = ridge
    across = _top_down(0.06, 0.0, 0.0)  # a finger lands on the ridge's flank, 1 cm deep
    along = _top_down(0.06, 0.0, np.pi / 2)
    assert check_grasp(st, across, GRIP).reason == REASON_COLLISION
    assert camera_screen(view, across, GRIP) == REASON_COLLISION
    assert check_grasp(st, along, GRIP).success
    assert camera_screen(view, along, GRIP) == REASON_OK
    assert camera_screen(view, GraspPose.top_down([0.2, 0.0, 0.3], 0.0), GRIP) == REASON_EMPTY
    assert camera_screen(view, GraspPose.top_down([0.2, 0.0, -0.02], 0.0), GRIP) == REASON_TABLE


def test_the_screen_agrees_with_the_checker_on_a_grid_of_grasps(ridge):
    st, view = ridge
    agree, n = 0, 0
    for x in np.linspace(-0.3, 0.3, 25):
        for y in (-0.2, 0.0, 0.2):
            for yaw in (0.0, np.pi / 4, np.pi / 2):
                p = _top_down(float(x), y, yaw)
                agree += int(check_grasp(st, p, GRIP).success == (camera_screen(view, p, GRIP) == ""))
                n += 1
    assert agree / n >= 0.95, f"{agree} of {n}"


def test_box_samples_cover_the_box_and_reject_a_bad_step():
    b = Box(np.array([0.0, 0.0, 0.0]), np.array([0.01, 0.02, 0.1]))
    s = box_samples(b, 0.004)
    np.testing.assert_allclose(s.min(axis=0), b.lo)
    np.testing.assert_allclose(s.max(axis=0), b.hi)
    assert np.diff(np.unique(s[:, 2])).max() <= 0.004 + 1e-12
    with pytest.raises(ConfigError, match="step"):
        box_samples(b, 0.0)
