"""Penetration energies: hand into object, object into hand, hand into itself."""

from __future__ import annotations

import torch


def object_in_hand_energy(
    object_points: torch.Tensor, sphere_centers: torch.Tensor, sphere_radii: torch.Tensor
) -> torch.Tensor:
    """Depth of object surface points inside the hand's collision spheres.

    Each object point contributes its deepest penetration over all spheres,
    ``max_s (r_s - |x - c_s|)``, clamped at 0.

    The full (B, P, S) distance table is computed without autograd; only the few
    (grasp, point, sphere) triples that actually penetrate enter the differentiable part,
    so the value and gradient equal those of the dense formula at a fraction of the cost.

    Args:
        object_points: (P, 3) object surface samples, object frame [m].
        sphere_centers: (B, S, 3) hand collision sphere centres, object frame [m].
        sphere_radii: (S,) radii [m].
    Returns:
        (B,) summed penetration depth [m].
    """
    B = sphere_centers.shape[0]
    with torch.no_grad():
        d = torch.cdist(object_points.unsqueeze(0).expand(B, -1, -1), sphere_centers)  # (B, P, S)
        best, s_idx = (sphere_radii.view(1, 1, -1) - d).max(-1)  # (B, P)
        b, p = torch.nonzero(best > 0, as_tuple=True)
        s = s_idx[b, p]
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
