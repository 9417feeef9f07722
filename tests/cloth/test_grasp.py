"""Parallel-jaw grasp check on analytic cloth states."""

from __future__ import annotations

import numpy as np
import pytest

from graspsmith.cloth.assets import make_cloth
from graspsmith.cloth.evaluate.analytic import flat_state, folded_in_half
from graspsmith.cloth.evaluate.grasp import (
    REASON_COLLISION,
    REASON_EMPTY,
    REASON_TABLE,
    Box,
    check_grasp,
    triangles_intersect_box,
)
from graspsmith.cloth.evaluate.gripper import GraspPose, ParallelJawGripper
from graspsmith.errors import ConfigError, ShapeError

G = ParallelJawGripper()


def _corner_pose(asset, verts, name, inset=0.0):
    """Top-down at a towel corner, closing axis perpendicular to the corner's diagonal."""
    ids = asset.clusters[name]
    corner = ids[np.argmax(np.linalg.norm(asset.rest_vertices[ids], axis=1))]
    p = verts[corner].copy()
    inward = verts[ids, :2].mean(axis=0) - p[:2]  # towards the cloth, in the current state
    inward = np.append(inward / np.linalg.norm(inward), 0.0)
    closing = np.cross(inward, [0, 0, 1.0])
    return corner, GraspPose.from_axes(p + inset * inward, [0, 0, -1.0], closing)


@pytest.fixture(scope="module")
def towel():
    return make_cloth("towel", 30)


def test_grasp_on_free_corner_succeeds(towel):
    st = flat_state(towel)
    corner, pose = _corner_pose(towel, st.vertices, "C1")
    res = check_grasp(st, pose, G)
    assert res.success, res.reason
    assert res.reason == ""
    assert corner in res.captured
    assert set(res.captured) <= set(towel.clusters["C1"])  # only that corner's vertices


def test_grasp_slightly_inside_corner_captures_more_and_presses_cloth(towel):
    st = flat_state(towel)
    _, pose = _corner_pose(towel, st.vertices, "C3", inset=0.02)
    res = check_grasp(st, pose, G)
    assert res.success, res.reason
    assert len(res.captured) >= 2
    assert set(res.captured) <= set(towel.clusters["C3"])


def test_grasp_far_from_cloth_is_empty(towel):
    st = flat_state(towel)
    _, pose = _corner_pose(towel, st.vertices, "C1")
    away = GraspPose(pose.position + np.array([-0.10, -0.10, 0.0]) / np.sqrt(2), pose.rotation)
    res = check_grasp(st, away, G)
    assert not res.success
    assert res.reason == REASON_EMPTY
    assert len(res.captured) == 0


def test_finger_below_table(towel):
    st = flat_state(towel)
    _, pose = _corner_pose(towel, st.vertices, "C1")
    low = GraspPose(pose.position - np.array([0, 0, 0.01]), pose.rotation)
    assert check_grasp(st, low, G).reason == REASON_TABLE
    # a tilted approach reaching under the table top also fails
    tilted = GraspPose.from_axes(pose.position, [0.7, 0, -0.7], [0, 1.0, 0])
    assert check_grasp(st, tilted, G).reason == REASON_TABLE


def test_finger_through_upper_layer_collides(towel):
    """Grasping the buried corner C4 from above, 6 cm inside the corner: the fingers must
    pass through the top layer (2 cm above) to reach it."""
    st = folded_in_half(towel)
    corner, pose = _corner_pose(towel, st.vertices, "C4", inset=0.06)
    res = check_grasp(st, pose, G)
    assert not res.success
    assert res.reason == REASON_COLLISION
    assert len(res.colliding) > 0
    # the exposed corner C3 on top of it is fine
    _, pose3 = _corner_pose(towel, st.vertices, "C3", inset=0.06)
    res3 = check_grasp(st, pose3, G)
    assert res3.success, res3.reason
    assert (st.vertices[res3.captured, 2] > 0.015).all()  # only the top layer is pinched
    # right at the corner the jaws straddle both layers and pinch them together
    _, pose4 = _corner_pose(towel, st.vertices, "C4")
    res4 = check_grasp(st, pose4, G)
    assert res4.success
    assert set(res4.captured) & set(towel.clusters["C4"])
    assert set(res4.captured) & set(towel.clusters["C3"])


def test_coarse_mesh_capture_fallback():
    asset = make_cloth("towel", 5)  # 17.5 cm vertex spacing, wider than the jaws
    st = flat_state(asset)
    pose = GraspPose.top_down(np.array([0.1, 0.05, 0.0]), yaw=0.3)
    res = check_grasp(st, pose, G)
    assert res.success
    assert len(res.captured) == 1
    assert "nearest vertex" in res.note


def test_non_orthonormal_rotation_raises():
    with pytest.raises(ConfigError, match="not orthonormal"):
        GraspPose(np.zeros(3), np.diag([1.0, 1.0, 1.1]))
    with pytest.raises(ConfigError, match="reflection"):
        GraspPose(np.zeros(3), np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ShapeError, match=r"\(3, 3\)"):
        GraspPose(np.zeros(3), np.eye(2))
    with pytest.raises(ConfigError, match="max_opening"):
        ParallelJawGripper(max_opening=-0.01)


def test_pose_axes_convention():
    pose = GraspPose.top_down(np.array([0.1, 0.2, 0.3]), yaw=np.pi / 2)
    np.testing.assert_allclose(pose.approach, [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(pose.closing, [0, 1, 0], atol=1e-12)
    p = np.array([[0.01, 0.02, 0.03]])
    np.testing.assert_allclose(pose.to_gripper(pose.to_world(p)), p, atol=1e-12)
    assert np.linalg.det(pose.rotation) == pytest.approx(1.0)


def test_triangle_box_sat_matches_dense_sampling():
    rng = np.random.default_rng(1)
    box = Box(np.array([-0.1, -0.05, -0.2]), np.array([0.1, 0.05, 0.0]))
    tri = rng.uniform(-0.3, 0.3, size=(400, 3, 3))
    sat = triangles_intersect_box(tri, box)
    # dense barycentric sampling: a sample inside proves overlap
    w = rng.dirichlet(np.ones(3), size=4000)
    pts = np.einsum("sk,tkd->tsd", w, tri)
    sampled = box.contains(pts.reshape(-1, 3)).reshape(len(tri), -1).any(axis=1)
    assert not (sampled & ~sat).any()  # SAT never misses a sampled overlap
    assert sat.sum() - sampled.sum() <= 0.1 * sat.sum()  # and rarely exceeds sampling
    assert 20 < sat.sum() < 380
