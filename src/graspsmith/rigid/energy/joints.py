"""E_joints: joint-limit violation."""

from __future__ import annotations

import torch


def joint_limit_energy(q: torch.Tensor, lower: torch.Tensor, upper: torch.Tensor) -> torch.Tensor:
    """Linear penalty outside the joint limits.

    Args:
        q: (B, D) joint values [rad or m].
        lower, upper: (D,) limits.
    Returns:
        (B,) ``sum relu(q - upper) + relu(lower - q)``.
    """
    return ((q - upper).clamp_min(0.0) + (lower - q).clamp_min(0.0)).sum(-1)


__all__ = ["joint_limit_energy"]
