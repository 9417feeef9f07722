"""Penetration energies: hand into object, object into hand, hand into itself."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch

from graspsmith.backend import Backend, dispatch
from graspsmith.errors import ShapeError
from graspsmith.geometry.point_clusters import PointClusters
from graspsmith.hands.collision_geoms import BOX, CAPSULE, CYLINDER, HULL, SPHERE, CollisionGeoms
from graspsmith.ops.registry import Op, register_op
from graspsmith.rigid.energy.geom_penetration_kernels import deepest_geom_hits, geom_depths
from graspsmith.rigid.energy.penetration_kernels import deepest_sphere_hits, overlapping_pairs
from graspsmith.tensor_cfg import kernel_array
from graspsmith.tolerances import tol

if TYPE_CHECKING:
    from graspsmith.hands.model import HandModel

#: Relative margin (of |p|^2 + |c|^2) on the expanded squared distance when preselecting
#: object points that may lie in a sphere; far above float32 round-off of the expansion.
CANDIDATE_MARGIN = 1e-5


def object_in_hand_energy(
    object_points: torch.Tensor,
    sphere_centers: torch.Tensor,
    sphere_radii: torch.Tensor,
    clusters: PointClusters | None = None,
    backend: Backend = "auto",
) -> torch.Tensor:
    """Depth of object surface points inside the hand's collision spheres.

    Each object point contributes its deepest penetration over all spheres,
    ``max_s (r_s - |x - c_s|)``, clamped at 0.

    The penetrating (grasp, point, sphere) triples are found without autograd and only they
    enter the differentiable part, so value and gradient equal those of the dense formula
    at a fraction of its cost. With ``clusters`` and the compiled backend (CPU) a kernel finds them,
    testing only the clusters whose bounding ball meets each sphere
    (:func:`~graspsmith.rigid.energy.penetration_kernels.deepest_sphere_hits`). Otherwise
    (any device) one matrix product of ``[-2c, |c|^2 - r^2]`` with ``[p, 1]`` gives
    ``|p - c|^2 - r^2 - |p|^2`` for every (grasp, sphere, point); its minimum over spheres
    marks the points that may lie in some sphere (with a margin against round-off of the
    expanded square), and only those are evaluated exactly.

    Args:
        object_points: (P, 3) object surface samples, object frame [m].
        sphere_centers: (B, S, 3) hand collision sphere centres, object frame [m].
        sphere_radii: (S,) radii [m].
        clusters: optional :class:`~graspsmith.geometry.point_clusters.PointClusters` built
            from exactly ``object_points`` (same points, same order: ``clusters.points``).
        backend: the search by the compiled kernel or its torch twin (:mod:`graspsmith.backend`).
    Returns:
        (B,) summed penetration depth [m].
    """
    B = sphere_centers.shape[0]
    if clusters is not None and clusters.points.shape[0] != object_points.shape[0]:
        raise ShapeError(
            f"clusters index {clusters.points.shape[0]} points, object_points has "
            f"{object_points.shape[0]}"
        )
    search = DEEPEST_SPHERE_HITS.reference  # the kernel needs the clusters
    if clusters is not None:
        search = dispatch(DEEPEST_SPHERE_HITS, backend, sphere_centers.device)
    with torch.no_grad():
        b, p, s = search(object_points, sphere_centers.detach(), sphere_radii, clusters)
    depth = sphere_radii[s] - (object_points[p] - sphere_centers[b, s]).norm(dim=-1)
    return sphere_centers.new_zeros(B).index_add(0, b, depth)


def _deepest_hits_compiled(object_points, c, radii, clusters):
    """(b, p, s) of the deepest penetrating sphere per (grasp, point), by the cluster-culled
    kernel (CPU; ``object_points`` are ``clusters.points``)."""
    return tuple(
        torch.from_numpy(a)
        for a in deepest_sphere_hits(
            clusters.points, clusters.offsets, clusters.centers, clusters.radii,
            kernel_array(c), kernel_array(radii),
        )
    )


def _deepest_hits_dense(object_points, c, radii, clusters=None):
    """(b, p, s) of the deepest penetrating sphere per (grasp, point), by one matrix product
    (``clusters`` unused: the torch twin of :func:`_deepest_hits_compiled`)."""
    B, S = c.shape[:2]
    lhs = torch.cat([-2.0 * c, ((c * c).sum(-1) - radii**2).unsqueeze(-1)], -1)
    rhs = torch.cat([object_points, torch.ones_like(object_points[:, :1])], -1)
    # (B*S, 4) @ (4, P) -> (B, S, P); + |p|^2 gives |p - c|^2 - r^2.
    excess = (lhs.reshape(B * S, 4) @ rhs.T).view(B, S, -1).amin(1) + (object_points**2).sum(-1)
    # per grasp, so that a NaN sphere only affects its own grasp
    scale = (object_points**2).sum(-1).max() + (c * c).sum(-1).amax(-1, keepdim=True)  # (B, 1)
    b, p = torch.nonzero(excess < CANDIDATE_MARGIN * scale, as_tuple=True)
    d = (object_points[p].unsqueeze(1) - c[b]).norm(dim=-1)  # (n, S) exact
    best, s_idx = (radii - d).max(-1)
    hit = best > 0
    return b[hit], p[hit], s_idx[hit]


def object_in_geoms_depth(
    object_points: torch.Tensor,
    geom_origin: torch.Tensor,
    geom_axes: torch.Tensor,
    geoms: CollisionGeoms,
    clusters: PointClusters,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Depths of object surface points inside the hand's collision geoms (what MuJoCo collides).

    Each penetrating object point contributes its deepest penetration over all geoms, by the
    analytic depths of :mod:`graspsmith.hands.collision_geoms` (exact inside a convex
    geom). The penetrating (grasp, point, geom) triples are found without autograd by a
    compiled CPU search over bounding-ball clusters; only they are differentiated. The search
    has no torch twin, so it runs on CPU copies of the tensors whatever the energy's
    ``backend`` (:mod:`graspsmith.backend`) and device.

    Args:
        object_points: (P, 3) object surface samples, object frame [m], in the order of
            ``clusters.points``.
        geom_origin: (B, G, 3) geom origins, object frame [m] (``HandPoints.geom_origin``).
        geom_axes: (B, G, 3, 3) geom axes as columns (``HandPoints.geom_axes``).
        geoms: the hand's :class:`~graspsmith.hands.collision_geoms.CollisionGeoms`.
        clusters: :class:`~graspsmith.geometry.point_clusters.PointClusters` of exactly
            ``object_points``.
    Returns:
        ``(b, depth, g)``: (n,) grasp index, (n,) depth [m] (> 0 at the search), (n,) geom
        index of every penetrating (grasp, point).
    """
    if clusters.points.shape[0] != object_points.shape[0]:
        raise ShapeError(
            f"clusters index {clusters.points.shape[0]} points, object_points has {object_points.shape[0]}"
        )
    with torch.no_grad():
        b, p, g, f = (
            torch.from_numpy(a).to(object_points.device)
            for a in deepest_geom_hits(
                clusters.points, clusters.offsets, clusters.centers, clusters.radii,
                kernel_array(geom_origin), kernel_array(geom_axes), geoms.kind, geoms.size,
                geoms.planes, geoms.bound_center, geoms.bound_radius,
            )
        )
    x = ((object_points[p] - geom_origin[b, g]).unsqueeze(-2) @ geom_axes[b, g]).squeeze(-2)  # (n, 3)
    # The depth is a smooth function of x given the active feature found by the search
    # (the nearest box face, hull plane or cylinder part), so value and gradient are exact.
    kind = torch.as_tensor(geoms.kind, device=x.device)[g]
    size = torch.as_tensor(geoms.size, dtype=x.dtype, device=x.device)[g]
    depth = x.new_zeros(x.shape[0])
    for k in (SPHERE, CAPSULE, BOX, CYLINDER, HULL):
        sel = torch.nonzero(kind == k, as_tuple=True)[0]
        if sel.numel() == 0:
            continue
        xs, ss, fs = x[sel], size[sel], f[sel]
        if k == SPHERE:
            d = ss[:, 0] - _safe_norm(xs)
        elif k == CAPSULE:
            axis = torch.stack([torch.zeros_like(xs[:, 0]), torch.zeros_like(xs[:, 0]),
                                torch.minimum(torch.maximum(xs[:, 2], -ss[:, 1]), ss[:, 1])], -1)
            d = ss[:, 0] - _safe_norm(xs - axis)
        elif k == BOX:
            d = ss.gather(1, fs[:, None])[:, 0] - xs.gather(1, fs[:, None])[:, 0].abs()
        elif k == CYLINDER:
            d = torch.where(fs == 0, ss[:, 0] - _safe_norm(xs[:, :2]), ss[:, 1] - xs[:, 2].abs())
        else:
            pl = torch.as_tensor(geoms.planes, dtype=x.dtype, device=x.device)[g[sel], fs]  # (n, 4)
            d = pl[:, 3] - (pl[:, :3] * xs).sum(-1)
        depth = depth.index_put((sel,), d)
    return b, depth, g


def _safe_norm(x: torch.Tensor) -> torch.Tensor:
    return (x * x).sum(-1).clamp_min(tol.sqrt_guard).sqrt()


def object_in_geoms_energy(
    object_points: torch.Tensor,
    geom_origin: torch.Tensor,
    geom_axes: torch.Tensor,
    geoms: CollisionGeoms,
    clusters: PointClusters,
) -> torch.Tensor:
    """(B,) summed depth [m] of object points inside the hand's collision geoms
    (:func:`object_in_geoms_depth`)."""
    b, depth, _ = object_in_geoms_depth(object_points, geom_origin, geom_axes, geoms, clusters)
    return geom_origin.new_zeros(geom_origin.shape[0]).index_add(0, b, depth.clamp_min(0.0))


def hand_in_object_energy(hand_point_sdf: torch.Tensor) -> torch.Tensor:
    """Depth of hand surface points inside the object.

    Args:
        hand_point_sdf: (B, Q) object signed distance at hand surface samples [m]
            (positive outside, negative inside).
    Returns:
        (B,) summed penetration depth [m].
    """
    return (-hand_point_sdf).clamp_min(0.0).sum(-1)


def self_penetration_energy(
    sphere_centers: torch.Tensor, sphere_radii: torch.Tensor, pairs: torch.Tensor,
    backend: Backend = "auto",
) -> torch.Tensor:
    """Overlap of collision-sphere pairs that belong to non-adjacent links.

    Args:
        sphere_centers: (B, S, 3) sphere centres [m].
        sphere_radii: (S,) radii [m].
        pairs: (P, 2) long indices of sphere pairs to test.
        backend: the search by the compiled kernel or its torch twin (:mod:`graspsmith.backend`).
    Returns:
        (B,) summed overlap ``sum relu(r_i + r_j - |c_i - c_j|)`` [m].

    The overlapping pairs are found without autograd (the compiled backend: one loop over
    the pairs, CPU; torch: one ``cdist``); only they are differentiated.
    """
    B = sphere_centers.shape[0]
    if pairs.numel() == 0:
        return sphere_centers.new_zeros(B)
    search = dispatch(OVERLAPPING_PAIRS, backend, sphere_centers.device)
    with torch.no_grad():
        b, si, sj = search(sphere_centers.detach(), sphere_radii, pairs)
    gap = (sphere_centers[b, si] - sphere_centers[b, sj]).norm(dim=-1)
    return sphere_centers.new_zeros(B).index_add(0, b, sphere_radii[si] + sphere_radii[sj] - gap)


def geom_depth(x: torch.Tensor, g: torch.Tensor, kind: torch.Tensor, size: torch.Tensor,
               planes: torch.Tensor) -> torch.Tensor:
    """(n,) signed depth [m] of geom-frame points ``x`` (n, 3) inside their geoms ``g`` (n,)
    (positive inside; the formulas of :mod:`graspsmith.hands.collision_geoms`),
    differentiable in ``x``.

    Args:
        x: (n, 3) points, each in the frame of its geom [m].
        g: (n,) long geom index of each point.
        kind: (G,) long geom kinds; size: (G, 3) sizes [m]; planes: (G, F, 4) hull planes
            (inf-padded; gathered for the hull points only).
    """
    depth = x.new_zeros(x.shape[0])
    kg = kind[g]
    for k in (SPHERE, CAPSULE, BOX, CYLINDER, HULL):
        sel = torch.nonzero(kg == k, as_tuple=True)[0]
        if sel.numel() == 0:
            continue
        xs, ss = x[sel], size[g[sel]]
        if k == SPHERE:
            d = ss[:, 0] - _safe_norm(xs)
        elif k == CAPSULE:
            z = torch.minimum(torch.maximum(xs[:, 2], -ss[:, 1]), ss[:, 1])
            d = ss[:, 0] - _safe_norm(xs - torch.stack([torch.zeros_like(z), torch.zeros_like(z), z], -1))
        elif k == BOX:
            d = (ss - xs.abs()).amin(-1)
        elif k == CYLINDER:
            d = torch.minimum(ss[:, 0] - _safe_norm(xs[:, :2]), ss[:, 1] - xs[:, 2].abs())
        else:
            pl = planes[g[sel]]  # (n_hull, F, 4)
            d = (pl[..., 3] - (pl[..., :3] @ xs.unsqueeze(-1)).squeeze(-1)).amin(-1)
        depth = depth.index_put((sel,), d)
    return depth


def hand_in_hand_energy(surface_points: torch.Tensor, geom_origin: torch.Tensor, geom_axes: torch.Tensor,
                        hand: HandModel) -> torch.Tensor:
    """Depth of the hand's surface samples inside the collision geoms of the links MuJoCo
    collides them with (self-penetration on the geoms MuJoCo collides).

    Sample ``i`` is tested against geom ``j`` where ``hand.self_test_mask[i, j]`` (their
    links collide in MuJoCo, :func:`graspsmith.hands.self_collision.self_test_mask`);
    :func:`points_in_geoms_energy` does the test.

    Args:
        surface_points: (B, Q, 3) hand surface samples, object frame [m] (``HandPoints.surface_points``).
        geom_origin: (B, G, 3) geom origins [m]; geom_axes: (B, G, 3, 3) their axes (columns).
        hand: the hand (its ``self_test_mask`` and ``geom_shape``; same dtype and device).
    Returns:
        (B,) summed depth [m] of the samples inside the geoms they are tested against.
    """
    return points_in_geoms_energy(surface_points, hand.self_test_mask, geom_origin, geom_axes, hand)


def points_in_geoms_energy(points: torch.Tensor, test_mask: torch.Tensor, geom_origin: torch.Tensor,
                           geom_axes: torch.Tensor, hand: HandModel) -> torch.Tensor:
    """Summed depth of points inside the hand's collision geoms they are tested against.

    The points outside a geom's bounding ball are skipped and the rest are tested exactly
    (on CPU by a compiled loop,
    :func:`~graspsmith.rigid.energy.geom_penetration_kernels.geom_depths`, on other devices
    by :func:`geom_depth`); this search runs without autograd, and only the penetrating
    points are differentiated (so value and gradient are those of testing every allowed
    point-geom pair).

    Args:
        points: (B, Q, 3) points, object frame [m].
        test_mask: (Q, G) bool, which point is tested against which geom.
        geom_origin: (B, G, 3) geom origins [m]; geom_axes: (B, G, 3, 3) their axes (columns).
        hand: the hand whose ``geom_shape`` and ``collision_geoms`` the geoms are.
    Returns:
        (B,) summed depth [m] of the points inside the geoms they are tested against.
    """
    B = points.shape[0]
    out = points.new_zeros(B)
    kind, size, planes, g_center, g_radius = hand.geom_shape
    with torch.no_grad():
        sp = points.detach()
        gc = geom_origin.detach() + (geom_axes.detach() @ g_center.unsqueeze(-1)).squeeze(-1)  # (B, G, 3)
        near = (torch.cdist(sp, gc) < g_radius) & test_mask  # (B, Q, G)
        bb, q, g = torch.nonzero(near, as_tuple=True)
        x = ((sp[bb, q] - geom_origin[bb, g]).unsqueeze(-2) @ geom_axes[bb, g]).squeeze(-2)
        if x.device.type == "cpu":  # compiled, stops at a hull's first separating plane
            cg = hand.collision_geoms
            hit = torch.from_numpy(geom_depths(kernel_array(x), g.numpy(), cg.kind, cg.size, cg.planes) > 0)
        else:
            hit = geom_depth(x, g, kind, size, planes) > 0
        bb, q, g = bb[hit], q[hit], g[hit]
    if bb.numel() == 0:
        return out + 0.0 * points.sum()
    x = ((points[bb, q] - geom_origin[bb, g]).unsqueeze(-2) @ geom_axes[bb, g]).squeeze(-2)
    depth = geom_depth(x, g, kind, size, planes).clamp_min(0.0)
    return out.index_add(0, bb, depth)


def _overlaps_compiled(c, radii, pairs):
    """(b, i, j) of the overlapping allowed sphere pairs, by one compiled loop over the pairs (CPU)."""
    return tuple(
        torch.from_numpy(a)
        for a in overlapping_pairs(kernel_array(c), kernel_array(radii), np.ascontiguousarray(pairs.numpy()))
    )


def _overlaps_dense(c, radii, pairs):
    """(b, i, j) of the overlapping allowed sphere pairs, from one (B, S, S) ``cdist``."""
    S = c.shape[1]
    allowed = torch.zeros(S, S, dtype=torch.bool, device=pairs.device)
    allowed[pairs[:, 0], pairs[:, 1]] = True
    reach = radii[:, None] + radii[None, :]
    return torch.nonzero((torch.cdist(c, c) < reach) & allowed, as_tuple=True)


DEEPEST_SPHERE_HITS = register_op(Op(
    "penetration.deepest_sphere_hits", compiled=_deepest_hits_compiled, reference=_deepest_hits_dense,
    doc="(object points (P, 3), sphere centres (B, S, 3), radii (S,), PointClusters of the "
        "points) -> (b, p, s) long: the deepest penetrating sphere of each (grasp, point)",
))
OVERLAPPING_PAIRS = register_op(Op(
    "penetration.overlapping_pairs", compiled=_overlaps_compiled, reference=_overlaps_dense,
    doc="(sphere centres (B, S, 3), radii (S,), allowed pairs (P, 2) long) -> (b, i, j) long: "
        "the overlapping allowed pairs",
))

__all__ = [
    "DEEPEST_SPHERE_HITS",
    "OVERLAPPING_PAIRS",
    "geom_depth",
    "hand_in_hand_energy",
    "hand_in_object_energy",
    "object_in_geoms_depth",
    "object_in_geoms_energy",
    "object_in_hand_energy",
    "points_in_geoms_energy",
    "self_penetration_energy",
]
