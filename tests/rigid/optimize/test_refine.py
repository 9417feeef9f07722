"""The final refinement and its dense phase: the dense penetration energy is the sum of
what D takes its maximum over, it is differentiable, and the dense phase removes the
penetration that the energy's sparse samples miss."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from graspsmith.errors import ConfigError
from graspsmith.hands import load_hand
from graspsmith.objects import load_object
from graspsmith.rigid.energy.penetration import object_in_geoms_depth
from graspsmith.rigid.energy.total import GraspEnergy
from graspsmith.rigid.energy.total_cfg import GraspEnergyCfg
from graspsmith.rigid.optimize.init import GraspInitializer
from graspsmith.rigid.optimize.refine import refine
from graspsmith.rigid.optimize.refine_cfg import RefineCfg
from graspsmith.rigid.penetration_depth import PenetrationGauge
from graspsmith.rigid.pose import HandPose
from graspsmith.tensor_cfg import TensorCfg

F64 = TensorCfg(dtype=torch.float64)


@pytest.fixture(scope="module")
def setup():
    hand = load_hand("robotiq_2f140", tensor_cfg=F64)
    obj = load_object("primitive:box:x=0.06,y=0.05,z=0.10", tensor_cfg=F64)
    # few object samples, as sparse as the default energy's on a large object
    energy = GraspEnergy(hand, obj, GraspEnergyCfg(n_object_points=150))
    gauge = PenetrationGauge(hand, obj, n_object_samples=6000)
    init = GraspInitializer(hand, obj, hand.grasp_mask("power"), 4)
    pose, idx = init.sample(3, torch.Generator().manual_seed(0))
    pose = HandPose(pose.translation * 0.6, pose.rot6d, pose.q)  # pushed into the box
    return hand, obj, energy, gauge, pose, idx


def test_dense_energy_sums_what_d_maximises(setup):
    hand, obj, _, gauge, pose, _ = setup
    t, R, q = pose.translation, pose.rotation, pose.q
    D = gauge(t, R, q)
    assert (D > 1e-3).all()  # the poses do penetrate
    e = gauge.energy(t, R, q)
    hp = hand.hand_points(t, R, q)
    b, depth, _ = object_in_geoms_depth(gauge.object_points, hp.geom_origin, hp.geom_axes, gauge.geoms,
                                        gauge.clusters)
    xs = hand.forward_kinematics(t, R, q).to_world(gauge._link, gauge._local)
    sd = obj.signed_distance(xs).distance
    ref = torch.zeros(3, dtype=torch.float64).index_add(0, b, depth.clamp_min(0)) + (-sd).clamp_min(0).sum(1)
    torch.testing.assert_close(e, ref, rtol=1e-10, atol=1e-12)
    # D is the largest single depth of the same samples
    worst = np.zeros(3)
    np.maximum.at(worst, b.numpy(), depth.numpy())
    worst = np.maximum(worst, (-sd).amax(1).numpy())
    torch.testing.assert_close(torch.as_tensor(D), torch.as_tensor(worst), rtol=1e-10, atol=1e-12)


def test_dense_energy_gradient_matches_finite_differences(setup):
    hand, _, _, gauge, pose, _ = setup
    t = pose.translation[:1].clone().requires_grad_(True)
    R, q = pose.rotation[:1], pose.q[:1]
    gauge.energy(t, R, q).sum().backward()
    assert t.grad is not None
    h = 1e-7
    fd = torch.zeros(3, dtype=torch.float64)
    with torch.no_grad():
        for k in range(3):
            dt = torch.zeros(1, 3, dtype=torch.float64)
            dt[0, k] = h
            fd[k] = (gauge.energy(t + dt, R, q) - gauge.energy(t - dt, R, q)).sum() / (2 * h)
    torch.testing.assert_close(t.grad[0], fd, rtol=2e-3, atol=1e-3 * float(fd.abs().max()))


def test_dense_phase_lowers_d_below_the_sparse_refinement(setup):
    """Same steps, same poses: the dense phase leaves less penetration, as D measures it."""
    hand, _, energy, gauge, pose, idx = setup
    frozen = HandPose.frozen_dims(torch.zeros(hand.n_dof, dtype=torch.bool))
    cfg = RefineCfg(n_steps=20, dense_steps=0)
    sparse = refine(energy, pose, idx, frozen, cfg, gauge=gauge)
    dense = refine(energy, pose, idx, frozen, replace(cfg, dense_steps=40), gauge=gauge)
    d_sparse = gauge(sparse.translation, sparse.rotation, sparse.q)
    d_dense = gauge(dense.translation, dense.rotation, dense.q)
    deep = d_sparse > RefineCfg().target_depth
    assert deep.any()
    assert (d_dense[deep] < d_sparse[deep]).all()
    assert d_dense.mean() < 0.5 * d_sparse.mean()
    # grasps already below the target are left as the first phase made them
    np.testing.assert_array_equal(dense.flat()[~torch.as_tensor(deep)].numpy(),
                                  sparse.flat()[~torch.as_tensor(deep)].numpy())


@pytest.mark.parametrize("field,value", [("dense_steps", -1), ("target_depth", -1e-3),
                                         ("dense_weight", float("inf")), ("dense_weight", float("nan"))])
def test_refine_cfg_rejects_bad_dense_settings(field, value):
    with pytest.raises(ConfigError, match=field):
        RefineCfg(**{field: value})
