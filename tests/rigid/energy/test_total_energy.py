"""The full grasp energy on a real hand and object: gradients, batching, invariance."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import trimesh

from graspsmith.geometry.rotations import axis_angle_to_matrix, matrix_to_rot6d
from graspsmith.hands import load_hand
from graspsmith.objects import load_object
from graspsmith.rigid.energy.distance import contact_distance_energy
from graspsmith.rigid.energy.joints import joint_limit_energy
from graspsmith.rigid.energy.total import GraspEnergy
from graspsmith.rigid.energy.total_cfg import GraspEnergyCfg
from graspsmith.rigid.optimize.init import GraspInitializer
from graspsmith.rigid.pose import HandPose
from graspsmith.tensor_cfg import TensorCfg

F64 = TensorCfg(dtype=torch.float64)
BOX = "primitive:box:x=0.08,y=0.05,z=0.12"


@pytest.fixture(scope="module")
def setup():
    hand = load_hand("allegro", tensor_cfg=F64)
    obj = load_object(BOX, tensor_cfg=F64)
    energy = GraspEnergy(hand, obj, GraspEnergyCfg(n_object_points=256))
    init = GraspInitializer(hand, obj, hand.grasp_mask("power"), 12)
    pose, idx = init.sample(4, torch.Generator().manual_seed(0))
    # pull the hands onto the object so that every term is active
    pose = HandPose(pose.translation * 0.55, pose.rot6d, pose.q)
    return hand, obj, energy, pose, idx


def test_distance_and_joint_terms_gradcheck():
    g = torch.Generator().manual_seed(0)
    d = (torch.rand(3, 5, generator=g, dtype=torch.float64) - 0.5).requires_grad_(True)
    n_obj = torch.nn.functional.normalize(torch.randn(3, 5, 3, generator=g, dtype=torch.float64), dim=-1)
    n_hand = torch.nn.functional.normalize(torch.randn(3, 5, 3, generator=g, dtype=torch.float64), dim=-1).requires_grad_(True)
    assert torch.autograd.gradcheck(lambda a, b: contact_distance_energy(a, n_obj, b), (d, n_hand))
    lo, hi = -torch.ones(4, dtype=torch.float64), torch.ones(4, dtype=torch.float64)
    q = (torch.rand(6, 4, generator=g, dtype=torch.float64) * 3 - 1.5).requires_grad_(True)
    assert torch.autograd.gradcheck(lambda x: joint_limit_energy(x, lo, hi), (q,))
    torch.testing.assert_close(
        joint_limit_energy(torch.tensor([[1.5, -2.0, 0.0, 1.0]], dtype=torch.float64), lo, hi),
        torch.tensor([1.5], dtype=torch.float64),
    )


def test_every_term_is_finite_and_active(setup):
    _, _, energy, pose, idx = setup
    t = energy(pose, idx)
    for name in ("total", "fc", "qp", "dis", "pen", "spen", "joints"):
        assert torch.isfinite(getattr(t, name)).all(), name
    assert (t.dis > 0).all() and (t.fc > 0).all()


def test_total_energy_gradient_matches_finite_differences(setup):
    """Directional derivative of the full energy along random pose directions, float64."""
    _, _, energy, pose, idx = setup
    x = pose.flat().detach().requires_grad_(True)
    e = energy(HandPose.from_flat(x), idx).total
    (g,) = torch.autograd.grad(e.sum(), x)
    gen = torch.Generator().manual_seed(1)
    for _ in range(3):
        v = torch.randn(x.shape, generator=gen, dtype=torch.float64)
        v[:, 3:9] *= 0.1
        h = 1e-7
        with torch.no_grad():
            ep = energy(HandPose.from_flat(x + h * v), idx).total
            em = energy(HandPose.from_flat(x - h * v), idx).total
        fd = (ep - em) / (2 * h)
        an = (g * v).sum(-1)
        torch.testing.assert_close(an, fd, rtol=2e-3, atol=2e-3 * an.abs().max().item())


def test_batch_equals_loop_of_singles(setup):
    _, _, energy, pose, idx = setup
    batch = energy(pose, idx)
    for i in range(pose.batch_size):
        one = energy(pose.index(slice(i, i + 1)), idx[i : i + 1])
        for name in ("total", "fc", "dis", "pen", "spen", "joints"):
            torch.testing.assert_close(getattr(one, name)[0], getattr(batch, name)[i], rtol=1e-9, atol=1e-12)


def test_energy_invariant_under_common_rigid_motion(setup, tmp_path):
    hand, obj, energy, pose, idx = setup
    R = axis_angle_to_matrix(torch.nn.functional.normalize(torch.tensor([0.3, -0.5, 0.8], dtype=torch.float64), dim=0),
                             torch.tensor(math.radians(40.0), dtype=torch.float64))
    d = torch.tensor([0.2, -0.1, 0.05], dtype=torch.float64)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R.numpy(), d.numpy()
    moved_mesh = obj.mesh.copy()
    moved_mesh.apply_transform(T)
    path = tmp_path / "moved_box.stl"
    trimesh.Trimesh(moved_mesh.vertices, moved_mesh.faces).export(path)
    obj2 = load_object(str(path), tensor_cfg=F64)
    energy2 = GraspEnergy(hand, obj2, GraspEnergyCfg(n_object_points=256))
    pose2 = HandPose(pose.translation @ R.T + d, matrix_to_rot6d(R @ pose.rotation), pose.q)
    a, b = energy(pose, idx), energy2(pose2, idx)
    for name in ("fc", "qp", "dis", "spen", "joints"):
        # (the moved mesh went through a float32 STL file: ~1e-7 relative vertex error)
        torch.testing.assert_close(getattr(b, name), getattr(a, name), rtol=1e-4, atol=1e-7, msg=name)
    # E_pen uses an axis-aligned SDF grid for the hand points: equal up to its interpolation error
    torch.testing.assert_close(b.pen, a.pen, rtol=0.1, atol=2e-3)


@pytest.mark.parametrize("penetration", ["geoms", "spheres"])
def test_the_backend_switch_reaches_every_term_and_the_twins_agree(setup, penetration, monkeypatch):
    """``GraspEnergyCfg.backend`` picks the compiled kernels or their torch twins everywhere:
    with "torch" no compiled kernel with a torch twin runs, and both give the same energy."""
    import graspsmith.geometry.grid_sdf as grid_sdf
    import graspsmith.geometry.mesh_sdf as mesh_sdf
    import graspsmith.rigid.energy.force_closure as force_closure
    import graspsmith.rigid.energy.penetration as penetration_mod
    import graspsmith.rigid.energy.qp as qp

    hand, obj, _, pose, idx = setup
    terms = {}
    for backend in ("compiled", "torch"):
        cfg = GraspEnergyCfg(n_object_points=256, penetration=penetration, backend=backend)
        e = GraspEnergy(hand, obj, cfg)
        if backend == "torch":
            def boom(*a, **k):
                raise AssertionError("a compiled kernel ran under backend='torch'")

            for mod, name in ((grid_sdf, "trilinear_with_gradient"), (mesh_sdf, "closest_features"),
                              (force_closure, "cone_wrench_matrix"), (qp.qp_numba, "solve"),
                              (penetration_mod, "deepest_sphere_hits"),
                              (penetration_mod, "overlapping_pairs")):
                monkeypatch.setattr(mod, name, boom)
            monkeypatch.setattr(type(hand._link_vectors), "__call__", boom)
        x = pose.flat().clone().requires_grad_(True)
        t = e(HandPose.from_flat(x), idx)
        (grad,) = torch.autograd.grad(t.total.sum(), x)
        terms[backend] = (t, grad)
    (a, ga), (b, gb) = terms["compiled"], terms["torch"]
    for name in ("fc", "dis", "pen", "spen", "joints", "total"):
        torch.testing.assert_close(getattr(a, name), getattr(b, name), rtol=1e-7, atol=1e-9, msg=name)
    torch.testing.assert_close(ga, gb, rtol=1e-6, atol=1e-7)


def test_backend_is_validated():
    from graspsmith.backend import use_compiled
    from graspsmith.errors import ConfigError

    with pytest.raises(ConfigError, match="numba"):
        GraspEnergyCfg(backend="numba")
    with pytest.raises(ConfigError, match="cuda"):
        use_compiled("compiled", torch.device("cuda"))
    assert use_compiled("auto", torch.device("cpu")) and not use_compiled("auto", torch.device("cuda"))
    assert not use_compiled("torch", torch.device("cpu"))
