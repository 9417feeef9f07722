"""Which parts of a hand MuJoCo collides with each other: the link pairs of its own filter.

The sphere-based self-penetration term (:func:`~graspsmith.rigid.energy.penetration.self_penetration_energy`)
tests spheres fitted inside the links, and misses overlaps of the collision geoms themselves
(LEAP's and Shadow's neighbouring finger boxes overlapped by 1-25 mm at grasps whose
spheres did not touch; docs/results_rigid.md, "An outside judge"). The geom-based term
tests the hand's surface samples of one link against the collision geoms of every link
MuJoCo would collide it with. That set is MuJoCo's own filter, applied to the hand's
compiled model:

* geoms on the same body, or on bodies welded together, never collide;
* a body and its parent (their weld bodies) do not collide unless the model disables the
  parent filter (``mjDSBL_FILTERPARENT``);
* ``<exclude>`` pairs (the model's own, and the rest-contact pairs graspsmith adds,
  :func:`graspsmith.hands.build.prepare_hand`) do not collide;
* two geoms collide only if ``contype`` of one and ``conaffinity`` of the other share a bit.
"""

from __future__ import annotations

import mujoco
import numpy as np


def collidable_link_pairs(m: mujoco.MjModel, body_ids: list[int]) -> np.ndarray:
    """(P, 2) int64 link-index pairs ``(a, b)``, ``a < b``, of links with at least one geom
    pair MuJoCo's collision filter lets through (module docstring).

    Args:
        m: the hand's compiled model (with its exclusions).
        body_ids: (L,) MuJoCo body id of each link (link index = position in the list).
    """
    excluded = {int(s) for s in np.asarray(m.exclude_signature).ravel()}
    filter_parent = not (int(m.opt.disableflags) & int(mujoco.mjtDisableBit.mjDSBL_FILTERPARENT))
    weld = np.asarray(m.body_weldid)
    parent = np.asarray(m.body_parentid)

    def geoms(b: int) -> list[int]:
        start, count = int(m.body_geomadr[b]), int(m.body_geomnum[b])
        if start < 0:
            return []
        return [g for g in range(start, start + count) if m.geom_contype[g] or m.geom_conaffinity[g]]

    per_link = [geoms(b) for b in body_ids]
    out = []
    for a in range(len(body_ids)):
        for b in range(a + 1, len(body_ids)):
            b1, b2 = int(body_ids[a]), int(body_ids[b])
            w1, w2 = int(weld[b1]), int(weld[b2])
            if w1 == w2:
                continue
            if filter_parent and w1 != 0 and w2 != 0 and (
                    w1 == int(weld[parent[w2]]) or w2 == int(weld[parent[w1]])):
                continue
            lo, hi = min(b1, b2), max(b1, b2)
            if (lo << 16) + hi in excluded:
                continue
            if any((int(m.geom_contype[g1]) & int(m.geom_conaffinity[g2]))
                   or (int(m.geom_contype[g2]) & int(m.geom_conaffinity[g1]))
                   for g1 in per_link[a] for g2 in per_link[b]):
                out.append((a, b))
    return np.asarray(out, dtype=np.int64).reshape(-1, 2)


def self_test_mask(pairs: np.ndarray, point_link: np.ndarray, geom_link: np.ndarray) -> np.ndarray:
    """(Q, G) bool: which surface samples the geom-based self-penetration term tests against
    which collision geoms: sample ``i`` against geom ``j`` where their links form a collidable
    pair (in either order).

    Args:
        pairs: (P, 2) link pairs (:func:`collidable_link_pairs`).
        point_link: (Q,) link of each surface sample.
        geom_link: (G,) link of each collision geom.
    """
    n = int(max(int(np.max(point_link, initial=-1)), int(np.max(geom_link, initial=-1)),
                int(np.max(pairs, initial=-1))) + 1)
    link_pair = np.zeros((n, n), dtype=bool)
    p = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    link_pair[p[:, 0], p[:, 1]] = True
    link_pair[p[:, 1], p[:, 0]] = True
    return link_pair[np.asarray(point_link)[:, None], np.asarray(geom_link)[None, :]]


def self_contact_depths(m: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray) -> np.ndarray:
    """(K,) penetration depths [m] (> 0) of the contacts MuJoCo finds between the hand's own
    geoms at ``qpos``, on a model holding the hand only (``m``: its reduced model).

    Args:
        m, data: the hand-only model and a data of it.
        qpos: (nq,) the hand's joint positions (``HandModel.to_mujoco_qpos``).
    """
    data.qpos[:] = qpos
    mujoco.mj_forward(m, data)
    n = int(data.ncon)
    if n == 0:
        return np.zeros(0)
    d = -np.asarray([data.contact[i].dist for i in range(n)], dtype=np.float64)
    return d[d > 0]


__all__ = ["collidable_link_pairs", "self_contact_depths", "self_test_mask"]
