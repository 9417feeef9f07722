"""Penetration energies: hand into object, object into hand, hand into itself."""

from __future__ import annotations

import torch

#: Relative margin (of |p|^2 + |c|^2) on the expanded squared distance when preselecting
#: object points that may lie in a sphere; far above float32 round-off of the expansion.
CANDIDATE_MARGIN = 1e-5


def object_in_hand_energy(
    object_points: torch.Tensor, sphere_centers: torch.Tensor, sphere_radii: torch.Tensor
) -> torch.Tensor:
    """Depth of object surface points inside the hand's collision spheres.

    Each object point contributes its deepest penetration over all spheres,
    ``max_s (r_s - |x - c_s|)``, clamped at 0.

    The (B, P, S) table is never differentiated: without autograd, one matrix product of
    ``[-2c, |c|^2 - r^2]`` with ``[p, 1]`` gives ``|p - c|^2 - r^2 - |p|^2`` for every
    (grasp, sphere, point), and its minimum over spheres marks the object points that may
    lie inside some sphere (with a small margin against round-off of the expanded square).
    Only those rows are re-evaluated exactly, and only the (grasp, point, sphere) triples that
    actually penetrate enter the differentiable part, so value and gradient equal those of
    the dense formula at a fraction of its cost.

    Args:
        object_points: (P, 3) object surface samples, object frame [m].
        sphere_centers: (B, S, 3) hand collision sphere centres, object frame [m].
        sphere_radii: (S,) radii [m].
    Returns:
        (B,) summed penetration depth [m].
    """
    B, S = sphere_centers.shape[:2]
    with torch.no_grad():
        c = sphere_centers.detach()
        lhs = torch.cat([-2.0 * c, ((c * c).sum(-1) - sphere_radii**2).unsqueeze(-1)], -1)
        rhs = torch.cat([object_points, torch.ones_like(object_points[:, :1])], -1)
        # (B*S, 4) @ (4, P) -> (B, S, P); + |p|^2 gives |p - c|^2 - r^2.
        excess = (lhs.reshape(B * S, 4) @ rhs.T).view(B, S, -1).amin(1) + (object_points**2).sum(-1)
        scale = (object_points**2).sum(-1).max() + (c * c).sum(-1).max()
        b, p = torch.nonzero(excess < CANDIDATE_MARGIN * scale, as_tuple=True)
        d = (object_points[p].unsqueeze(1) - c[b]).norm(dim=-1)  # (n, S) exact
        best, s_idx = (sphere_radii - d).max(-1)
        hit = best > 0
        b, p, s = b[hit], p[hit], s_idx[hit]
    depth = sphere_radii[s] - (object_points[p] - sphere_centers[b, s]).norm(dim=-1)
    return sphere_centers.new_zeros(B).index_add(0, b, depth)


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
    sphere_centers: torch.Tensor, sphere_radii: torch.Tensor, pairs: torch.Tensor
) -> torch.Tensor:
    """Overlap of collision-sphere pairs that belong to non-adjacent links.

    Args:
        sphere_centers: (B, S, 3) sphere centres [m].
        sphere_radii: (S,) radii [m].
        pairs: (P, 2) long indices of sphere pairs to test.
    Returns:
        (B,) summed overlap ``sum relu(r_i + r_j - |c_i - c_j|)`` [m].

    All sphere distances come from one ``cdist`` without autograd, masked to ``pairs``;
    only the overlapping pairs are differentiated.
    """
    B, S = sphere_centers.shape[:2]
    if pairs.numel() == 0:
        return sphere_centers.new_zeros(B)
    i, j = pairs[:, 0], pairs[:, 1]
    with torch.no_grad():
        allowed = torch.zeros(S, S, dtype=torch.bool, device=pairs.device)
        allowed[i, j] = True
        reach = sphere_radii[:, None] + sphere_radii[None, :]
        dist = torch.cdist(sphere_centers, sphere_centers)  # (B, S, S)
        b, si, sj = torch.nonzero((dist < reach) & allowed, as_tuple=True)
    gap = (sphere_centers[b, si] - sphere_centers[b, sj]).norm(dim=-1)
    return sphere_centers.new_zeros(B).index_add(0, b, sphere_radii[si] + sphere_radii[sj] - gap)


__all__ = ["hand_in_object_energy", "object_in_hand_energy", "self_penetration_energy"]
