"""``EnergyTerms``: the typed result of evaluating the grasp energy on a batch."""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class EnergyTerms:
    """Per-grasp energies of a batch (all (B,) unless stated).

    Attributes:
        total: weighted sum.
        fc, qp, dis, pen, spen, joints: unweighted terms (``qp`` is E_QP inside E_FC).
        contact_points: (B, C, 3) selected contact candidates, object frame [m].
        contact_normals: (B, C, 3) outward object normals at their closest surface points.
        contact_distance: (B, C) signed distance of the contacts to the surface [m].
    """

    total: torch.Tensor
    fc: torch.Tensor
    qp: torch.Tensor
    dis: torch.Tensor
    pen: torch.Tensor
    spen: torch.Tensor
    joints: torch.Tensor
    contact_points: torch.Tensor
    contact_normals: torch.Tensor
    contact_distance: torch.Tensor

    def as_numpy(self) -> dict:
        """Term name -> (B,) float64 numpy array (detached)."""
        return {
            k: getattr(self, k).detach().double().cpu().numpy()
            for k in ("total", "fc", "qp", "dis", "pen", "spen", "joints")
        }


__all__ = ["EnergyTerms"]
