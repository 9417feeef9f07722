"""PCA grasp estimator: surface variation on synthetic geometry, frames, bad input, method."""

from __future__ import annotations

import math

import numpy as np
import pytest

from graspsmith.cloth.assets import make_cloth
from graspsmith.cloth.camera import DepthCamera, render_point_cloud
from graspsmith.cloth.estimate.frame import gram_schmidt_frame, pose_from_thesis_frame
from graspsmith.cloth.estimate.pca import (
    PCACfg,
    estimate_grasps,
    local_pca,
    symmetric_eigenvalues,
)
from graspsmith.cloth.evaluate.gripper import ParallelJawGripper
from graspsmith.cloth.methods import Observation, PCAMethod
from graspsmith.cloth.types import ClothState
from graspsmith.errors import ConfigError, GraspsmithError


def _grid(n: int = 40, step: float = 0.01) -> np.ndarray:
    u = (np.arange(n) - (n - 1) / 2) * step
    x, y = np.meshgrid(u, u)
    return np.stack([x.ravel(), y.ravel()], axis=1)


def _crease(angle_deg: float = 90.0) -> np.ndarray:
    """Two half-planes meeting along the y axis at ``angle_deg`` (a ridge, z up)."""
    xy = _grid(60, 0.005)
    half = math.radians(angle_deg) / 2
    z = -np.abs(xy[:, 0]) / math.tan(half)
    return np.c_[xy, z]


def test_flat_plane_has_zero_surface_variation():
    rng = np.random.default_rng(0)
    xy = _grid()
    tilted = np.c_[xy, 0.3 * xy[:, 0] - 0.2 * xy[:, 1] + 0.5]  # any plane, not only z = const
    lp = local_pca(tilted, k=50)
    assert lp.sigma.max() < 1e-9
    noisy = np.c_[xy, rng.normal(0.0, 0.0005, len(xy))]  # 0.5 mm noise at 1 cm spacing
    assert np.median(local_pca(noisy, k=50).sigma) < 0.02


@pytest.mark.parametrize("angle, sharpest", [(45.0, 0.20), (90.0, 0.10)])
def test_sharp_crease_scores_high_and_far_from_it_is_flat(angle, sharpest):
    p = _crease(angle)  # sampled on a 5 mm xy grid
    lp = local_pca(p, k=50)
    near = np.abs(p[:, 0]) < 0.03
    assert lp.sigma[near].max() > sharpest  # (sigma <= 1/3; a 45 deg fold reaches ~0.22)
    assert lp.sigma[np.abs(p[:, 0]) > 0.05].max() < 1e-9  # flat away from the crease
    if angle <= 45:
        sharp = lp.sigma > 0.16
        assert sharp.sum() >= 20 and near[sharp].all()  # every sharp point is on the crease


def test_fast_local_pca_matches_naive_per_point():
    rng = np.random.default_rng(1)
    p = np.c_[_grid(30, 0.01), rng.normal(0, 0.003, 900)]
    k = 20
    lp = local_pca(p, k=k)
    for i in rng.choice(len(p), 25, replace=False):
        nb = p[np.argsort(np.linalg.norm(p - p[i], axis=1), kind="stable")[:k]]
        w = np.linalg.eigvalsh(np.cov(nb.T, bias=True))
        np.testing.assert_allclose(lp.sigma[i], w[0] / w.sum(), rtol=1e-6, atol=1e-9)


def test_closed_form_eigenvalues_match_lapack():
    rng = np.random.default_rng(2)
    a = rng.normal(size=(500, 3, 3))
    c = a @ a.transpose(0, 2, 1)
    c[:5] = np.eye(3)  # repeated eigenvalues
    c[5:10] = np.diag([1e-8, 1.0, 1.0])
    np.testing.assert_allclose(symmetric_eigenvalues(c), np.linalg.eigvalsh(c), atol=1e-9)


def test_closed_form_normals_match_eigh_up_to_sign():
    """LocalPCA.normals (cross products of C - l0 I) against LAPACK's smallest eigenvector,
    on real neighbourhoods and on degenerate ones (its eigh fallback)."""
    rng = np.random.default_rng(3)
    p = np.c_[_grid(30, 0.01), 0.02 * np.sin(20 * _grid(30, 0.01)[:, 0]) + rng.normal(0, 0.002, 900)]
    lp = local_pca(p, k=20)
    ref, _ = lp.axes(np.arange(len(p)))
    n = lp.normals()
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", n, ref)), 1.0, atol=1e-9)
    cov = np.array([np.eye(3), np.diag([1e-8, 1.0, 1.0]), np.zeros((3, 3)), np.diag([1.0, 1.0, 2.0])])
    deg = type(lp)(sigma=np.zeros(4), eigenvalues=np.linalg.eigvalsh(cov), covariance=cov,
                   neighbours=np.zeros((4, 1), np.int64), means=np.zeros((4, 3)))
    n = deg.normals()
    assert np.isfinite(n).all()
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(n[1]), [1.0, 0.0, 0.0], atol=1e-9)  # well defined


@pytest.mark.parametrize("seed", range(5))
def test_gram_schmidt_frame_orthonormal_right_handed(seed):
    rng = np.random.default_rng(seed)
    rx, v = rng.normal(size=3), rng.normal(size=3)
    R = gram_schmidt_frame(rx, v)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 0], rx / np.linalg.norm(rx))
    assert R[:, 1] @ v > 0  # r_y keeps v's direction
    pose = pose_from_thesis_frame([0.0, 0.0, 0.1], R)
    np.testing.assert_allclose(pose.approach, R[:, 0])
    np.testing.assert_allclose(pose.closing, R[:, 1])


def test_gram_schmidt_rejects_parallel_v():
    with pytest.raises(ConfigError, match="parallel"):
        gram_schmidt_frame([0, 0, 1], [0, 0, 2])


@pytest.mark.parametrize("bad, match", [
    (np.zeros((0, 3)), "0 points"),
    (np.zeros((10, 3)), "10 points"),
    (np.zeros((100, 2)), "shape"),
    (np.r_[np.zeros((99, 3)), [[np.nan, 0, 0]]], "non-finite"),
])
def test_bad_point_cloud_is_one_clear_error(bad, match):
    with pytest.raises(GraspsmithError, match=match) as exc:
        estimate_grasps(bad)
    assert "\n" not in str(exc.value)


def test_bad_cfg():
    with pytest.raises(ConfigError):
        PCACfg(threshold=0.4)
    with pytest.raises(ConfigError):
        PCACfg(rank="nearest")


def _crumpled_towel() -> ClothState:
    a = make_cloth("towel")
    v = a.rest_vertices.copy()
    # a ridge across the towel and a raised corner
    v[:, 2] = 0.12 * np.clip(1 - np.abs(v[:, 0]) / 0.05, 0, None)  # a ~45 deg fold
    r = np.linalg.norm(v[:, :2] - [0.35, 0.35], axis=1)
    v[:, 2] += 0.08 * np.clip(1 - r / 0.15, 0, None)
    return ClothState(asset=a, vertices=v)


def test_estimate_grasps_two_separated_valid_poses():
    st = _crumpled_towel()
    cam = DepthCamera(position=(0.0, -0.6, 1.2))
    pc = render_point_cloud(st.vertices, st.asset.faces, cam)
    cfg = PCACfg(threshold=0.16)
    res = estimate_grasps(pc.points, cfg, view_point=cam.position, table_z=0.0)
    assert res.n_sharp > 0 and len(res.candidates) >= 1
    a, b = (p.position for p in res.poses)
    assert np.linalg.norm(a[:2] - b[:2]) >= cfg.min_separation
    for pose in res.poses:
        assert pose.position[2] >= 0.0
        assert math.acos(np.clip(pose.approach @ [0, 0, -1], -1, 1)) <= cfg.max_tilt + 1e-9
        np.testing.assert_allclose(pose.rotation.T @ pose.rotation, np.eye(3), atol=1e-9)


def test_pca_method_uses_the_point_cloud():
    st = _crumpled_towel()
    cam = DepthCamera(position=(0.0, -0.6, 1.2))
    pc = render_point_cloud(st.vertices, st.asset.faces, cam)
    m = PCAMethod(threshold=0.16)
    prop = m.propose(Observation(st, np.random.default_rng(0), ParallelJawGripper(), point_cloud=pc))
    assert prop.target_vertices.shape == (2,)
    assert set(prop.target_vertices.tolist()) <= set(pc.vertex_index.tolist())
    with pytest.raises(ConfigError, match="point cloud"):
        PCAMethod().propose(Observation(st, np.random.default_rng(0), ParallelJawGripper()))


class _StillEngine:
    """Stands in for the simulator: the cloth does not move (tests the plumbing only)."""

    def version(self) -> str:
        return "still"

    def grasp_lift_stretch(self, state, **kwargs):
        from graspsmith.cloth.types import StretchResult

        return StretchResult(vertices=state.vertices, ok=True,
                             gripper_positions=kwargs["grip_positions"])


def test_runner_hands_the_point_cloud_to_pca(tmp_path):
    from graspsmith.cloth.evaluate.eval_cfg import ClothEvalCfg
    from graspsmith.cloth.evaluate.records import EvalSample
    from graspsmith.cloth.evaluate.runner import evaluate
    from graspsmith.cloth.methods import make_method

    st = _crumpled_towel()
    cam = DepthCamera(position=(0.0, -0.6, 1.2))
    pc = render_point_cloud(st.vertices, st.asset.faces, cam)
    s = EvalSample(sample_id="s0", state=st, camera=cam, point_cloud=pc)
    rep = evaluate(make_method("pca", threshold=0.16), [s], ClothEvalCfg(render=0), out=tmp_path / "r",
                   engine=_StillEngine())
    rec = rep.records[0]
    assert rec.status == "ok", rec.reason
    assert rec.method == "pca" and set(rec.target_vertices) <= set(pc.vertex_index.tolist())
    import json

    assert json.loads((tmp_path / "r" / "run.json").read_text())["config"]["method_config"]["threshold"] == 0.16


def test_hanging_grasp_lowest_sharp_point_near_camera():
    from graspsmith.cloth.estimate.pca import estimate_hanging_grasp

    # a vertical sheet (x-z plane at y = 0) with a sharp vertical crease at x = 0.1
    x, z = np.meshgrid(np.arange(-0.3, 0.3, 0.005), np.arange(0.2, 1.0, 0.005))
    x, z = x.ravel(), z.ravel()
    y = -np.clip(0.04 - 2.0 * np.abs(x - 0.1), 0.0, None)  # a ridge towards the camera (-y)
    p = np.c_[x, y, z]
    cam = np.array([0.0, -1.0, 0.6])
    res = estimate_hanging_grasp(p, cam, PCACfg(threshold=0.16))
    assert res.from_sharp and abs(p[res.point_index, 0] - 0.1) < 0.03  # on the crease
    assert p[res.point_index, 2] < 0.4  # low on the cloth among the near sharp points
    R = res.pose.rotation
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert abs(res.pose.closing[2]) < 1e-9  # jaws close horizontally (x = up x z)
