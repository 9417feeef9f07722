"""The geom-based self-penetration term: MuJoCo's collision filter, brute force, exact
gradients, and agreement with the self-contacts MuJoCo itself finds."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from graspsmith.errors import ConfigError
from graspsmith.hands import load_hand
from graspsmith.hands.collision_geoms import BOX, CAPSULE, CYLINDER, HULL, SPHERE, geom_depth_np
from graspsmith.hands.self_collision import (
    self_contact_depths,
    self_test_mask,
)
from graspsmith.rigid.energy.geom_penetration_kernels import geom_depths
from graspsmith.rigid.energy.penetration import geom_depth, hand_in_hand_energy
from graspsmith.rigid.energy.total_cfg import GraspEnergyCfg
from graspsmith.tensor_cfg import TensorCfg


def _random_poses(hand, B: int, seed: int):
    g = torch.Generator().manual_seed(seed)
    dt = hand.lower.dtype
    q = hand.lower + torch.rand(B, hand.n_dof, generator=g, dtype=dt) * (hand.upper - hand.lower)
    t = torch.zeros(B, 3, dtype=dt)
    R = torch.eye(3, dtype=dt).expand(B, 3, 3).contiguous()
    return t, R, q


def _brute(hand, hp) -> np.ndarray:
    """Every allowed (sample, geom) pair, by the NumPy reference depth."""
    cg = hand.collision_geoms
    mask = hand.self_test_mask.numpy()
    sp, go, ga = hp.surface_points.detach().numpy(), hp.geom_origin.detach().numpy(), hp.geom_axes.detach().numpy()
    out = np.zeros(sp.shape[0])
    for b in range(sp.shape[0]):
        for j in range(cg.n_geoms):
            pts = sp[b, mask[:, j]]
            if len(pts) == 0:
                continue
            d = geom_depth_np(int(cg.kind[j]), cg.size[j], cg.planes[j], (pts - go[b, j]) @ ga[b, j])
            out[b] += np.clip(d, 0.0, None).sum()
    return out


@pytest.mark.parametrize("name", ["leap", "shadow", "allegro", "robotiq_3f"])
def test_filter_covers_every_self_contact_mujoco_finds(name):
    """Every hand-hand contact MuJoCo reports at random joint values is between two links
    of ``collidable_link_pairs``, and no pair of it is one MuJoCo's filter rejects."""
    hand = load_hand(name)
    m = hand.mj_model
    link_of_body = {int(b): i for i, b in enumerate(hand.tree.body_ids)}
    allowed = {tuple(p) for p in hand.collidable_link_pairs.tolist()}
    t, R, q = _random_poses(hand, 48, seed=3)
    d = mujoco.MjData(m)
    seen = set()
    for qp in hand.to_mujoco_qpos(q):
        d.qpos[:] = qp
        mujoco.mj_forward(m, d)
        for c in d.contact[: d.ncon]:
            a = link_of_body[int(m.geom_bodyid[c.geom1])]
            b = link_of_body[int(m.geom_bodyid[c.geom2])]
            seen.add((min(a, b), max(a, b)))
    assert seen, "the random poses collide somewhere"
    assert seen <= allowed
    # parent-child links (MuJoCo's default filter) never appear in the list
    parent = hand.tree.parent
    for a, b in allowed:
        assert parent[b] != a and parent[a] != b


def test_mask_is_symmetric_in_the_link_pairs():
    pairs = np.array([[0, 2]])
    point_link = np.array([0, 0, 1, 2])
    geom_link = np.array([0, 1, 2, 2])
    m = self_test_mask(pairs, point_link, geom_link)
    want = np.array([[0, 0, 1, 1], [0, 0, 1, 1], [0, 0, 0, 0], [1, 0, 0, 0]], dtype=bool)
    np.testing.assert_array_equal(m, want)


@pytest.mark.parametrize("name", ["leap", "shadow", "ability", "robotiq_2f140"])
def test_energy_equals_brute_force(name):
    hand = load_hand(name, tensor_cfg=TensorCfg(dtype=torch.float64))
    hp = hand.hand_points(*_random_poses(hand, 6, seed=1))
    e = hand_in_hand_energy(hp.surface_points, hp.geom_origin, hp.geom_axes, hand)
    ref = _brute(hand, hp)
    assert ref.max() > 0  # some pose does self-penetrate
    np.testing.assert_allclose(e.detach().numpy(), ref, rtol=1e-12, atol=1e-15)


def test_gradient_matches_finite_differences():
    """d E / d(joints) by autograd equals central differences (float64, LEAP)."""
    hand = load_hand("leap", tensor_cfg=TensorCfg(dtype=torch.float64))
    t, R, q = _random_poses(hand, 6, seed=1)
    q = q.clone().requires_grad_(True)

    def f(qq):
        hp = hand.hand_points(t, R, qq)
        return hand_in_hand_energy(hp.surface_points, hp.geom_origin, hp.geom_axes, hand)

    e = f(q)
    b = int(torch.argmax(e))
    assert e[b] > 0
    (grad,) = torch.autograd.grad(e[b], q)
    h = 1e-6
    fd = torch.zeros(hand.n_dof, dtype=torch.float64)
    for j in range(hand.n_dof):
        dq = torch.zeros_like(q)
        dq[b, j] = h
        fd[j] = (f(q.detach() + dq)[b] - f(q.detach() - dq)[b]) / (2 * h)
    np.testing.assert_allclose(grad[b].numpy(), fd.numpy(), rtol=1e-4, atol=1e-7)
    assert grad[b].abs().max() > 0


@pytest.mark.parametrize("name", ["leap", "shadow", "allegro", "ability", "robotiq_3f"])
def test_term_sees_the_self_contacts_mujoco_sees(name):
    """At random joint values, a pose MuJoCo finds more than 2 mm self-penetrating has a
    positive geom term (the sphere term alone misses such overlaps)."""
    hand = load_hand(name, tensor_cfg=TensorCfg(dtype=torch.float64))
    t, R, q = _random_poses(hand, 64, seed=5)
    hp = hand.hand_points(t, R, q)
    e = hand_in_hand_energy(hp.surface_points, hp.geom_origin, hp.geom_axes, hand).numpy()
    d = mujoco.MjData(hand.mj_model)
    deep = np.array([max([0.0, *self_contact_depths(hand.mj_model, d, qp)]) for qp in hand.to_mujoco_qpos(q)])
    assert (deep > 2e-3).any()
    assert np.all(e[deep > 2e-3] > 0)
    assert np.all(e[deep == 0] == 0)  # and nothing where MuJoCo finds no contact at all


def test_depth_twins_agree_with_the_numpy_reference():
    """The torch depth and the compiled one (exact where positive) against ``geom_depth_np``
    for one geom of every kind."""
    rng = np.random.default_rng(0)
    planes = np.full((8, 4), np.inf)
    planes[:, :3] = 0.0
    cube = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    planes[:6, :3] = cube
    planes[:6, 3] = 0.01
    kinds = np.array([SPHERE, CAPSULE, BOX, CYLINDER, HULL])
    size = np.array([[0.01, 0, 0], [0.008, 0.02, 0], [0.01, 0.02, 0.005], [0.01, 0.015, 0], [0, 0, 0]])
    all_planes = np.repeat(planes[None], 5, axis=0)
    x = rng.uniform(-0.03, 0.03, size=(4000, 3))
    g = rng.integers(0, 5, size=4000)
    ref = np.array([geom_depth_np(int(kinds[j]), size[j], all_planes[j], x[i:i + 1])[0] for i, j in enumerate(g)])
    got = geom_depth(torch.as_tensor(x), torch.as_tensor(g), torch.as_tensor(kinds), torch.as_tensor(size),
                     torch.as_tensor(all_planes)).numpy()
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-15)
    comp = geom_depths(x, g, kinds, size, all_planes)
    inside = ref > 0
    assert inside.sum() > 100
    np.testing.assert_array_equal(comp > 0, inside)
    np.testing.assert_allclose(comp[inside], ref[inside], rtol=1e-12, atol=1e-15)


def test_config_refuses_an_unknown_model():
    with pytest.raises(ConfigError, match="self_penetration"):
        GraspEnergyCfg(self_penetration="boxes")
