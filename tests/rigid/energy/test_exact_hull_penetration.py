"""The penetration gauge sees the convex hulls MuJoCo collides, also where the sampler's
energy keeps a reduced hull (a mesh hull of more than ``MAX_PLANES`` planes: the Robotiq
2F-140's palm)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from graspsmith.geometry.point_clusters import PointClusters
from graspsmith.geometry.rotations import random_rotation
from graspsmith.hands import load_hand
from graspsmith.hands.collision_geoms import HULL, MAX_PLANES, exact_collision_geoms
from graspsmith.rigid.energy.penetration import object_in_geoms_depth
from graspsmith.tensor_cfg import TensorCfg

PROBE = 1e-4  # [m] radius of the MuJoCo probe sphere


@pytest.fixture(scope="module")
def gripper():
    hand = load_hand("robotiq_2f140", tensor_cfg=TensorCfg(dtype=torch.float64))
    return hand, exact_collision_geoms(hand.mj_model, hand.link_names)


def _reduced_hull_geom(hand) -> int:
    cg = hand.collision_geoms
    n = np.isfinite(cg.planes[:, :, 3]).sum(1)
    big = np.flatnonzero((cg.kind == HULL) & (n >= MAX_PLANES * 0.9))
    assert len(big), "the 2F-140 palm hull is expected to exceed MAX_PLANES"
    return int(big[0])


def _probes(hand, exact, g: int, depth: float, n: int) -> np.ndarray:
    """(n, 3) geom-frame points ``depth`` inside the exact hull of geom ``g``, each below the
    point of one hull plane nearest the hull's centre; most of them where the reduced hull is
    shallower."""
    pl = exact.planes[g][np.isfinite(exact.planes[g][:, 3])]
    c = exact.bound_center[g]
    x = c + (pl[:, 3] - pl[:, :3] @ c)[:, None] * pl[:, :3] - depth * pl[:, :3]
    ok = np.abs(exact.depth(g, x) - depth) < 1e-9
    missed = ok & (hand.collision_geoms.depth(g, x) < depth - 2e-4)
    pick = np.concatenate([np.flatnonzero(missed)[: n // 2], np.flatnonzero(ok & ~missed)[: n - n // 2]])
    assert len(pick) == n
    return x[pick]


def test_exact_hull_depth_equals_mujoco_and_the_reduced_hull_misses_it(gripper):
    """On three root poses, points 1 mm inside the 2F-140 palm's exact hull: our exact depth
    equals MuJoCo's contact depth with a tiny probe sphere; the reduced hull (what the
    sampler's energy uses) reports them shallower or outside somewhere."""
    hand, exact = gripper
    g = _reduced_hull_geom(hand)
    assert exact.names == hand.collision_geoms.names
    assert np.isfinite(exact.planes[g][:, 3]).sum() > MAX_PLANES
    depth = 1e-3
    x_geom = _probes(hand, exact, g, depth, 4)
    reduced = hand.collision_geoms.depth(g, x_geom)
    assert (reduced < depth - 2e-4).any()  # the mismatch that this gauge removes
    gen = torch.Generator().manual_seed(3)
    n_palm = 0
    for pose in range(3):
        t = 0.05 * torch.randn(1, 3, generator=gen, dtype=torch.float64)
        R = random_rotation(1, generator=gen, dtype=torch.float64)
        q = hand.default_q[None]
        hp = hand.hand_points(t, R, q)
        o, A = hp.geom_origin[0, g].numpy(), hp.geom_axes[0, g].numpy()
        x = o + x_geom @ A.T  # world
        clusters = PointClusters.build(x, 1)
        np.testing.assert_array_equal(clusters.points, x)  # one cluster keeps the order
        _, got, gi = object_in_geoms_depth(torch.as_tensor(x), hp.geom_origin, hp.geom_axes, exact, clusters)
        assert got.numel() == len(x)
        spec = hand.mujoco_spec(t[0].numpy(), R[0].numpy())
        for p in x:
            body = spec.worldbody.add_body()
            body.pos = p
            body.add_freejoint()  # the palm is welded to the world: a static probe would not collide
            geom = body.add_geom()
            geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
            geom.size = [PROBE, 0, 0]
            geom.density = 1e6  # a moving body needs mass
        m = spec.compile()
        d = mujoco.MjData(m)
        hq = hand.to_mujoco_qpos(q)[0]
        d.qpos[: len(hq)] = hq
        mujoco.mj_forward(m, d)
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, exact.names[g])
        probes = list(range(m.ngeom - len(x), m.ngeom))
        for i, pg in enumerate(probes):
            dists = [c.dist for c in d.contact[: d.ncon] if {c.geom1, c.geom2} == {pg, gid}]
            assert dists, f"MuJoCo reports no contact for probe {i} (pose {pose})"
            # the deepest geom may be another one that overlaps the palm; against the palm:
            torch.testing.assert_close(-min(dists), depth + PROBE, atol=2e-6, rtol=0.0)
            if int(gi[i]) == g:
                torch.testing.assert_close(float(got[i]), depth, atol=1e-9, rtol=0.0)
                n_palm += 1
            else:  # another geom holds the probe deeper
                assert float(got[i]) >= depth - 1e-9
    assert n_palm >= 4
