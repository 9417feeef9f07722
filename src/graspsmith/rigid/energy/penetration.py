"""Penetration energies: hand into object, object into hand, hand into itself."""

from __future__ import annotations

import torch


def object_in_hand_energy(
    object_points: torch.Tensor, sphere_centers: torch.Tensor, sphere_radii: torch.Tensor
) -> torch.Tensor:
    """Depth of object surface points inside the hand's collision spheres.

    Each object point contributes its deepest penetration over all spheres,
    ``max_s (r_s - |x - c_s|)``, clamped at 0.

    Args:
        object_points: (P, 3) object surface samples, object frame [m].
        sphere_centers: (B, S, 3) hand collision sphere centres, object frame [m].
        sphere_radii: (S,) radii [m].
    Returns:
        (B,) summed penetration depth [m].
    """
    d = torch.cdist(object_points.unsqueeze(0).expand(sphere_centers.shape[0], -1, -1), sphere_centers)
    depth = (sphere_radii.view(1, 1, -1) - d).amax(-1)  # (B, P)
    return depth.clamp_min(0.0).sum(-1)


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
    """
    if pairs.numel() == 0:
        return sphere_centers.new_zeros(sphere_centers.shape[0])
    ci = sphere_centers[:, pairs[:, 0]]
    cj = sphere_centers[:, pairs[:, 1]]
    dist = (ci - cj).norm(dim=-1)
    overlap = sphere_radii[pairs[:, 0]] + sphere_radii[pairs[:, 1]] - dist
    return overlap.clamp_min(0.0).sum(-1)


__all__ = ["hand_in_object_energy", "object_in_hand_energy", "self_penetration_energy"]
