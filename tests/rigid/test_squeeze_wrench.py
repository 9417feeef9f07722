"""The squeeze shaped by the contact wrench (graspsmith.rigid.squeeze_wrench, StageCfg.squeeze)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch.testing import assert_close

from graspsmith.errors import ConfigError
from graspsmith.hands import load_hand
from graspsmith.rigid.squeeze_wrench import (
    ActuatorStiffness,
    actuator_stiffness,
    contact_forces,
    coupling_jacobian,
    wrench_offset,
)
from graspsmith.rigid.stages import StageCfg, contact_jacobian, grasp_stages
from graspsmith.tensor_cfg import TensorCfg

f64 = torch.float64


def _planar_finger(l1: float, l2: float, a: float, b: float) -> torch.Tensor:
    """(3, 2) Jacobian of the tip of a planar two-link finger (joint angles a, b; z out of plane)."""
    return torch.tensor([[-l1 * np.sin(a) - l2 * np.sin(a + b), -l2 * np.sin(a + b)],
                         [l1 * np.cos(a) + l2 * np.cos(a + b), l2 * np.cos(a + b)],
                         [0.0, 0.0]], dtype=f64)


def _stiff(C, k, lim=None) -> ActuatorStiffness:
    C = np.asarray(C, dtype=np.float64)
    return ActuatorStiffness(C, np.asarray(k, dtype=np.float64),
                             np.full(C.shape[0], np.inf) if lim is None else np.asarray(lim, dtype=np.float64),
                             tuple(f"a{i}" for i in range(C.shape[0])))


def test_one_finger_offset_is_the_joint_torque_over_the_stiffness():
    J = _planar_finger(0.05, 0.03, 0.3, 0.7)[None, None]  # (1, 1, 3, 2)
    n = torch.tensor([[[0.6, -0.8, 0.0]]], dtype=f64)  # outward object normal at the tip
    F, kp = 2.5, np.array([0.4, 1.5])
    f = contact_forces(torch.zeros(1, 1, 3, dtype=f64), n, F, "normal")
    assert_close(f, -F * n)
    dq = wrench_offset(J, f, torch.eye(2, dtype=f64)[None], _stiff(np.eye(2), kp))
    want = (J[0, 0].T @ (-F * n[0, 0])) / torch.tensor(kp, dtype=f64)  # J^T f / kp, per joint
    assert_close(dq[0], want, rtol=1e-12, atol=1e-15)
    # the joints close towards the object: the tip moves along -n
    assert float((J[0, 0] @ dq[0]) @ n[0, 0]) < 0


def test_a_tendon_over_two_coupled_joints_is_four_times_as_stiff():
    """One independent joint drives two (q2 = q1); a tendon actuator L = q1 + q2 with k:
    K = T^T C^T k C T = 4 k, so dq = tau / (4 k)."""
    J = _planar_finger(0.04, 0.02, 0.2, 0.5)
    Jind = (J @ torch.tensor([[1.0], [1.0]], dtype=f64))[None, None]  # (1, 1, 3, 1)
    T = torch.tensor([[[1.0], [1.0]]], dtype=f64)  # (1, J=2, D=1)
    f = torch.tensor([[[0.0, -1.5, 0.0]]], dtype=f64)
    k = 0.5
    dq = wrench_offset(Jind, f, T, _stiff([[1.0, 1.0]], [k]))
    assert_close(dq[0], (Jind[0, 0].T @ f[0, 0]) / (4 * k), rtol=1e-12, atol=1e-15)


def test_force_range_clips_only_the_joints_of_the_saturated_actuator():
    J = _planar_finger(0.05, 0.03, 0.3, 0.7)[None, None]
    f = torch.tensor([[[0.0, -20.0, 0.0]]], dtype=f64)
    kp = np.array([1.0, 1.0])
    free = wrench_offset(J, f, torch.eye(2, dtype=f64)[None], _stiff(np.eye(2), kp))
    lim = np.array([0.1, 10.0])  # joint 0's actuator can hold only 0.1 N m
    dq = wrench_offset(J, f, torch.eye(2, dtype=f64)[None], _stiff(np.eye(2), kp, lim), force_fraction=0.8)
    assert abs(float(free[0, 0])) * kp[0] > lim[0]
    assert_close(dq[0, 0].abs() * kp[0], torch.tensor(0.8 * lim[0], dtype=f64), rtol=1e-12, atol=0.0)
    assert_close(dq[0, 1], free[0, 1], rtol=0.0, atol=0.0)


def test_frozen_joints_keep_their_value():
    J = _planar_finger(0.05, 0.03, 0.3, 0.7)[None, None]
    f = torch.tensor([[[0.0, -2.0, 0.0]]], dtype=f64)
    dq = wrench_offset(J, f, torch.eye(2, dtype=f64)[None], _stiff(np.eye(2), [2.0, 3.0]),
                       frozen=torch.tensor([True, False]))
    assert float(dq[0, 0]) == 0.0
    assert_close(dq[0, 1], (J[0, 0, :, 1] @ f[0, 0]) / 3.0, rtol=1e-12, atol=1e-15)


def test_balanced_forces_cancel_and_the_weakest_contact_presses_the_stated_force():
    # three contacts around a sphere's equator, 120 degrees apart: internal forces exist
    ang = torch.tensor([0.0, 2.1, 4.2], dtype=f64)
    n = torch.stack([ang.cos(), ang.sin(), torch.zeros(3, dtype=f64)], -1)[None]
    p = 0.04 * n
    f = contact_forces(p, n, 1.5, "balanced")
    assert_close(f.sum(1), torch.zeros(1, 3, dtype=f64), rtol=0, atol=1e-6)
    torque = torch.linalg.cross(p, f).sum(1)
    assert_close(torque, torch.zeros(1, 3, dtype=f64), rtol=0, atol=1e-7)
    lam = -(f * n).sum(-1)
    assert_close(lam.min(), torch.tensor(1.5, dtype=f64), rtol=1e-12, atol=0)


@pytest.fixture(scope="module")
def allegro():
    return load_hand("allegro", tensor_cfg=TensorCfg(dtype=f64))


def test_allegro_squeeze_is_held_by_its_own_actuators_at_the_contact_forces(allegro):
    hand = allegro
    q = (hand.lower + 0.4 * (hand.upper - hand.lower))[None]
    t, R = torch.zeros(1, 3, dtype=f64), torch.eye(3, dtype=f64)[None]
    idx = torch.tensor([[0, hand.n_candidates // 2, hand.n_candidates - 1]])
    n = torch.nn.functional.normalize(torch.tensor([[[1.0, 0.2, 0.1], [0.0, 1.0, 0.3], [-0.5, 0.1, 1.0]]], dtype=f64), dim=-1)
    F = 0.7
    st = grasp_stages(hand, t, R, q, idx, n, cfg=StageCfg(squeeze="normal", squeeze_force=F))
    stiff = actuator_stiffness(hand.mj_model, tuple(hand.joint_names), hand.name)
    assert stiff.k.min() > 0
    K = stiff.joint_stiffness(coupling_jacobian(hand.coupling.full, q))
    J = contact_jacobian(hand, t, R, q, idx).double()
    tau = torch.einsum("ncid,nci->nd", J, -F * n)
    assert bool(((st.squeeze > hand.lower) & (st.squeeze < hand.upper)).all())  # no joint limit clipped it
    assert_close((K @ (st.squeeze - q).unsqueeze(-1)).squeeze(-1), tau, rtol=1e-9, atol=1e-12)
    # the pregrasp does not depend on the squeeze rule
    geo = grasp_stages(hand, t, R, q, idx, n)
    assert_close(st.pregrasp, geo.pregrasp, rtol=0, atol=0)
    assert not torch.equal(st.squeeze, geo.squeeze)


def test_shadow_tendon_stiffness_counts_both_coupled_joints():
    hand = load_hand("shadow", tensor_cfg=TensorCfg(dtype=f64))
    stiff = actuator_stiffness(hand.mj_model, tuple(hand.joint_names), hand.name)
    q = (0.5 * (hand.lower + hand.upper))[None]
    K = stiff.joint_stiffness(coupling_jacobian(hand.coupling.full, q))[0]
    a = stiff.names.index("rh_A_FFJ0")  # J1 + J2 tendon, J1 coupled 1:1 to J2
    j = hand.joint_names.index("rh_FFJ2")
    assert_close(K[j, j], torch.tensor(4 * stiff.k[a], dtype=f64), rtol=1e-9, atol=0)


@pytest.mark.parametrize("kw", [{"squeeze": "firm"}, {"stiffness": "servo"}, {"squeeze_force": -1.0}, {"squeeze_force": float("nan")},
                                {"force_fraction": 0.0}, {"force_fraction": 1.5}])
def test_stage_cfg_refuses_bad_values(kw):
    with pytest.raises(ConfigError, match=next(iter(kw))):
        StageCfg(**kw)


def test_default_stage_rule_is_the_geometric_squeeze():
    assert StageCfg().squeeze == "geometric"


def test_softest_takes_the_softer_of_model_and_servo_per_joint():
    J = _planar_finger(0.05, 0.03, 0.3, 0.7)[None, None]
    f = torch.tensor([[[0.0, -2.0, 0.0]]], dtype=f64)
    soft = _stiff(np.eye(2), [24.0, 4.0]).softest(kp=10.0, force_limit=5.0)
    dq = wrench_offset(J, f, torch.eye(2, dtype=f64)[None], soft)
    assert_close(dq[0], (J[0, 0].T @ f[0, 0]) / torch.tensor([10.0, 4.0], dtype=f64), rtol=1e-12, atol=1e-15)
    # and the servo's torque limit clips the joint it drives
    tight = _stiff(np.eye(2), [24.0, 4.0]).softest(kp=10.0, force_limit=1e-3)
    dq = wrench_offset(J, f, torch.eye(2, dtype=f64)[None], tight, force_fraction=1.0)
    assert_close((10.0 * dq[0, 0]).abs(), torch.tensor(1e-3, dtype=f64), rtol=1e-12, atol=0)


def test_a_default_stage_config_keeps_the_earlier_run_config():
    """The run's config (and its resume fingerprint) of a default run is what it was before
    the squeeze rules existed; a wrench squeeze is recorded."""
    from graspsmith.rigid.synthesize_cfg import SynthesisCfg

    assert SynthesisCfg().to_dict()["stages"] == {"squeeze_depth": 0.01, "pregrasp_distance": 0.01}
    d = StageCfg(squeeze="wrench", stiffness="softest").to_dict()
    assert d["squeeze"] == "wrench" and d["stiffness"] == "softest" and d["squeeze_force"] == 1.0
