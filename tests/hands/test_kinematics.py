"""Torch FK of every hand against MuJoCo's own mj_kinematics, gradients, batching, dtypes."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch

from graspsmith.geometry.rotations import random_rotation
from graspsmith.hands import list_hands, load_hand
from graspsmith.tensor_cfg import TensorCfg

F64 = TensorCfg(dtype=torch.float64)
USER_YAML = Path(__file__).parent / "data" / "inspire_user.yaml"
ALL = [*list_hands(), str(USER_YAML)]


def _random_q(hand, n, gen):
    u = torch.rand(n, hand.n_dof, generator=gen, dtype=hand.lower.dtype)
    return hand.lower + (hand.upper - hand.lower) * u


@pytest.mark.parametrize("name", ALL)
def test_fk_matches_mujoco(name):
    hand = load_hand(name, F64)
    gen = torch.Generator().manual_seed(1)
    B = 6
    q = _random_q(hand, B, gen)
    R = random_rotation(B, generator=gen, dtype=torch.float64)
    t = torch.randn(B, 3, generator=gen, dtype=torch.float64) * 0.3
    fk = hand.forward_kinematics(t, R, q)
    m = hand.mj_model
    d = mujoco.MjData(m)
    qpos = hand.to_mujoco_qpos(q)
    assert qpos.shape == (B, m.nq)
    ids = hand.tree.body_ids
    for b in range(B):
        d.qpos[:] = qpos[b]
        mujoco.mj_kinematics(m, d)
        # MuJoCo has the root at the origin; map through the root pose
        Rb, tb = R[b].numpy(), t[b].numpy()
        np.testing.assert_allclose(fk.link_pos[b].numpy(), d.xpos[ids] @ Rb.T + tb, atol=1e-6, rtol=0)
        np.testing.assert_allclose(
            fk.link_rot[b].numpy(), Rb[None] @ d.xmat[ids].reshape(-1, 3, 3), atol=1e-6, rtol=0
        )


@pytest.mark.parametrize("name", ["allegro", "shadow", "robotiq_2f85", "robotiq_2f140"])
def test_fk_gradcheck(name):
    hand = load_hand(name, F64)
    gen = torch.Generator().manual_seed(2)
    B = 2
    # stay off the loop map's knots and the limits
    q = (hand.lower + (hand.upper - hand.lower) * (0.2 + 0.6 * torch.rand(B, hand.n_dof, generator=gen,
                                                                           dtype=torch.float64)))
    q = q.requires_grad_()
    t = torch.randn(B, 3, generator=gen, dtype=torch.float64).requires_grad_()
    R = random_rotation(B, generator=gen, dtype=torch.float64).requires_grad_()
    pts_idx = torch.arange(0, hand.n_candidates, 7)

    def f(t_, R_, q_):
        fk = hand.forward_kinematics(t_, R_, q_)
        p, n = hand.contact_candidates(fk)
        return fk.link_pos, fk.link_rot, p[:, pts_idx], n[:, pts_idx]

    assert torch.autograd.gradcheck(f, (t, R, q), eps=1e-6, atol=1e-5)


@pytest.mark.parametrize("name", ["allegro", "shadow", "robotiq_2f85"])
def test_batch_equals_loop_of_singles(name):
    hand = load_hand(name, F64)
    gen = torch.Generator().manual_seed(3)
    B = 5
    q = _random_q(hand, B, gen)
    R = random_rotation(B, generator=gen, dtype=torch.float64)
    t = torch.randn(B, 3, generator=gen, dtype=torch.float64)
    fk = hand.forward_kinematics(t, R, q)
    pts, _ = hand.contact_candidates(fk)
    for b in range(B):
        one = hand.forward_kinematics(t[b:b + 1], R[b:b + 1], q[b:b + 1])
        torch.testing.assert_close(one.link_pos[0], fk.link_pos[b])
        torch.testing.assert_close(one.link_rot[0], fk.link_rot[b])
        torch.testing.assert_close(hand.contact_candidates(one)[0][0], pts[b])


@pytest.mark.parametrize("name", ["allegro", "shadow"])
def test_float32_agrees_with_float64(name):
    h32 = load_hand(name, TensorCfg(dtype=torch.float32))
    h64 = load_hand(name, F64)
    gen = torch.Generator().manual_seed(4)
    q = _random_q(h64, 4, gen)
    R = random_rotation(4, generator=gen, dtype=torch.float64)
    t = torch.randn(4, 3, generator=gen, dtype=torch.float64) * 0.1
    fk64 = h64.forward_kinematics(t, R, q)
    fk32 = h32.forward_kinematics(t.float(), R.float(), q.float())
    assert fk32.link_pos.dtype == torch.float32
    torch.testing.assert_close(fk32.link_pos.double(), fk64.link_pos, atol=2e-6, rtol=0)
    # the candidates were sampled from the same seed in both dtypes
    torch.testing.assert_close(h32.contact_candidates(fk32)[0].double(), h64.contact_candidates(fk64)[0],
                               atol=2e-6, rtol=0)


def test_shapes_are_checked():
    hand = load_hand("allegro")
    from graspsmith.errors import ShapeError

    with pytest.raises(ShapeError, match=r"\(B, 16\)"):
        hand.forward_kinematics(torch.zeros(2, 3), torch.eye(3).expand(2, 3, 3), torch.zeros(2, 15))
