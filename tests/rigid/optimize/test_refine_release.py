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
