"""E_dis: contact points must lie on the object surface, hand normal against object normal."""

from __future__ import annotations

import torch


def contact_distance_energy(
    distance: torch.Tensor, object_normals: torch.Tensor, hand_normals: torch.Tensor
) -> torch.Tensor:
    """Normal-weighted contact distance (the reference's "gendexgrasp" form).

    ``E_dis = sum_c exp(1 - <-n_obj, n_hand>) * |d|``: a contact whose hand normal points
    into the object (``n_hand = -n_obj``) is weighted by ``exp(0) = 1``; one facing away by
    up to ``exp(2)``.

    Args:
        distance: (B, C) signed distance of each contact point to the object surface [m].
        object_normals: (B, C, 3) unit outward object normals at the closest surface points.
        hand_normals: (B, C, 3) unit outward hand-surface normals at the contact candidates.
    Returns:
        (B,) energy [m].
    """
    align = (-object_normals * hand_normals).sum(-1)
    return (torch.exp(1.0 - align) * distance.abs()).sum(-1)


__all__ = ["contact_distance_energy"]
