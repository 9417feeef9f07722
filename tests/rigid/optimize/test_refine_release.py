"""The refinement's release: a finger that a thin part of the object passes through is
freed along the hand's way out (opening, backing off), which a descent cannot do.

The stuck grasp is one of the small power grid's (robotiq_2f140 on ycb:011_banana, seed 0,
1500 MALA* steps + the refinement, grasp 7): the banana passes through the right inner
finger, D = 16.8 mm, and 3000 more refinement steps leave it at 16.3 mm."""

from __future__ import annotations

import pytest
import torch

from graspsmith.geometry.rotations import matrix_to_rot6d, quat_to_matrix
from graspsmith.hands import load_hand
from graspsmith.objects import load_object
from graspsmith.rigid.energy.total import GraspEnergy
from graspsmith.rigid.optimize.refine import refine
from graspsmith.rigid.optimize.refine_cfg import RefineCfg
from graspsmith.rigid.penetration_depth import PenetrationGauge
from graspsmith.rigid.pose import HandPose
from graspsmith.tensor_cfg import TensorCfg

F32 = TensorCfg(dtype=torch.float32)
#: The stuck grasp as the grid stored it (object frame, m; wxyz; rad) and its contacts.
TRANSLATION = [0.028468400239944458, 0.02047886699438095, 0.22943785786628723]
QUATERNION = [0.31322041153907776, 0.145914226770401, 0.10660181939601898, 0.9323294162750244]
Q = [0.3505847156047821]
CONTACTS = [31, 28, 42, 36, 34, 43, 34, 36, 11, 34, 38, 40]


@pytest.fixture(scope="module")
def stuck():
    hand = load_hand("robotiq_2f140", tensor_cfg=F32)
    obj = load_object("ycb:011_banana", tensor_cfg=F32)
    R = quat_to_matrix(torch.tensor([QUATERNION]))
    pose = HandPose(torch.tensor([TRANSLATION]), matrix_to_rot6d(R), torch.tensor([Q]))
    return hand, obj, pose, torch.tensor([CONTACTS])


def test_release_frees_a_finger_the_object_passes_through(stuck):
    hand, obj, pose, idx = stuck
    gauge = PenetrationGauge(hand, obj, n_object_samples=8000)
    d0 = float(gauge(pose.translation, pose.rotation, pose.q)[0])
    assert d0 > 0.01  # the banana is 1 cm and more inside the finger
    frozen = HandPose.frozen_dims(torch.zeros(hand.n_dof, dtype=torch.bool))
    out = refine(GraspEnergy(hand, obj), pose, idx, frozen, RefineCfg(n_steps=5, dense_steps=20), gauge=gauge)
    d1 = float(gauge(out.translation, out.rotation, out.q)[0])
    assert d1 < 1e-3, f"D {d0 * 1e3:.2f} mm -> {d1 * 1e3:.2f} mm"
    assert float(hand.limit_violation(out.q).max()) <= 0.0


#: A grid grasp the release alone would push deeper (robotiq_2f140 on ycb:052_extra_large_clamp,
#: seed 0, grasp 4: the clamp's jaw through a pad; its lowest-objective release went from 4.7 to 6.9 mm).
CLAMP_T = [-0.03144145384430885, 0.006207995116710663, -0.20692723989486694]
CLAMP_QUAT = [0.02254992537200451, -0.8743636012077332, -0.4847472012042999, -1.723242166917771e-05]
CLAMP_Q = [0.2663576602935791]
CLAMP_CONTACTS = [25, 38, 17, 8, 33, 7, 38, 42, 12, 9, 18, 33]


def test_a_release_that_would_deepen_the_grasp_is_not_kept(monkeypatch):
    import graspsmith.rigid.optimize.refine as refine_mod

    hand = load_hand("robotiq_2f140", tensor_cfg=F32)
    obj = load_object("ycb:052_extra_large_clamp", tensor_cfg=F32)
    R = quat_to_matrix(torch.tensor([CLAMP_QUAT]))
    pose = HandPose(torch.tensor([CLAMP_T]), matrix_to_rot6d(R), torch.tensor([CLAMP_Q]))
    idx = torch.tensor([CLAMP_CONTACTS])
    gauge = PenetrationGauge(hand, obj, n_object_samples=8000)
    frozen = HandPose.frozen_dims(torch.zeros(hand.n_dof, dtype=torch.bool))
    cfg = RefineCfg(n_steps=5, dense_steps=20)

    def depth(p):
        return float(gauge(p.translation, p.rotation, p.q)[0])

    guarded = depth(refine(GraspEnergy(hand, obj), pose, idx, frozen, cfg, gauge=gauge))
    # the same refinement with the release switched off: the dense phase's own result
    monkeypatch.setattr(refine_mod, "release", lambda obj_, x0, *a: (x0, torch.zeros(len(x0), dtype=torch.bool)))
    dense_only = depth(refine(GraspEnergy(hand, obj), pose, idx, frozen, cfg, gauge=gauge))
    assert dense_only > 1e-3  # the jaw stays through the pad either way
    assert guarded <= dense_only + 1e-7, f"release kept at {guarded * 1e3:.2f} mm > {dense_only * 1e3:.2f} mm"
