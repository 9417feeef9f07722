"""Rotation parameterisations, batched and differentiable (torch).

Conventions: rotation matrices act on column vectors (``x_world = R @ x_local``);
quaternions are ``(w, x, y, z)``, unit norm, with ``w >= 0`` on output.
The continuous 6D representation (Zhou et al., CVPR 2019) is the first two *columns*
of the rotation matrix, concatenated: ``r6 = [R[:, 0], R[:, 1]]``.
"""

from __future__ import annotations

import torch

from graspsmith.errors import ShapeError


def _check_last(x: torch.Tensor, n: int, name: str) -> None:
    if x.shape[-1] != n:
        raise ShapeError(f"{name} must have last dimension {n}, got shape {tuple(x.shape)}")


def rot6d_to_matrix(r6: torch.Tensor) -> torch.Tensor:
    """6D representation to rotation matrix by Gram-Schmidt.

    Args:
        r6: (..., 6) first two columns of R, any scale.
    Returns:
        (..., 3, 3) rotation matrices.
    """
    _check_last(r6, 6, "r6")
    a1, a2 = r6[..., :3], r6[..., 3:]
    b1 = torch.nn.functional.normalize(a1, dim=-1)
    b2 = torch.nn.functional.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
    b3 = torch.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], dim=-1)


def matrix_to_rot6d(R: torch.Tensor) -> torch.Tensor:
    """Rotation matrix (..., 3, 3) to the 6D representation (..., 6)."""
    if R.shape[-2:] != (3, 3):
        raise ShapeError(f"R must have shape (..., 3, 3), got {tuple(R.shape)}")
    return torch.cat([R[..., :, 0], R[..., :, 1]], dim=-1)


def quat_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """Quaternion (..., 4) wxyz (normalised here) to rotation matrix (..., 3, 3)."""
    _check_last(q, 4, "q")
    q = torch.nn.functional.normalize(q, dim=-1)
    w, x, y, z = q.unbind(-1)
    return torch.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        ],
        dim=-1,
    ).reshape(q.shape[:-1] + (3, 3))


def matrix_to_quat(R: torch.Tensor) -> torch.Tensor:
    """Rotation matrix (..., 3, 3) to unit quaternion (..., 4) wxyz with w >= 0.

    Uses the numerically stable branch selection (largest diagonal pivot).
    """
    if R.shape[-2:] != (3, 3):
        raise ShapeError(f"R must have shape (..., 3, 3), got {tuple(R.shape)}")
    m = R
    t = torch.stack(
        [
            1 + m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2],
            1 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
            1 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2],
            1 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2],
        ],
        dim=-1,
    )
    k = t.argmax(dim=-1)
    s = torch.sqrt(t.gather(-1, k.unsqueeze(-1)).squeeze(-1).clamp_min(1e-12)) * 2  # 4*|comp|
    cands = torch.stack(
        [
            torch.stack([s / 4, (m[..., 2, 1] - m[..., 1, 2]) / s, (m[..., 0, 2] - m[..., 2, 0]) / s, (m[..., 1, 0] - m[..., 0, 1]) / s], -1),
            torch.stack([(m[..., 2, 1] - m[..., 1, 2]) / s, s / 4, (m[..., 0, 1] + m[..., 1, 0]) / s, (m[..., 0, 2] + m[..., 2, 0]) / s], -1),
            torch.stack([(m[..., 0, 2] - m[..., 2, 0]) / s, (m[..., 0, 1] + m[..., 1, 0]) / s, s / 4, (m[..., 1, 2] + m[..., 2, 1]) / s], -1),
            torch.stack([(m[..., 1, 0] - m[..., 0, 1]) / s, (m[..., 0, 2] + m[..., 2, 0]) / s, (m[..., 1, 2] + m[..., 2, 1]) / s, s / 4], -1),
        ],
        dim=-2,
    )
    q = cands.gather(-2, k[..., None, None].expand(k.shape + (1, 4))).squeeze(-2)
    q = torch.nn.functional.normalize(q, dim=-1)
    return torch.where(q[..., :1] < 0, -q, q)


def axis_angle_to_matrix(axis: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """Rodrigues' formula.

    Args:
        axis: (..., 3) unit rotation axes.
        angle: (...) angles [rad].
    Returns:
        (..., 3, 3) rotation matrices.
    """
    _check_last(axis, 3, "axis")
    x, y, z = axis.unbind(-1)
    zero = torch.zeros_like(x)
    K = torch.stack([zero, -z, y, z, zero, -x, -y, x, zero], -1).reshape(axis.shape[:-1] + (3, 3))
    s = torch.sin(angle)[..., None, None]
    c = torch.cos(angle)[..., None, None]
    eye = torch.eye(3, dtype=axis.dtype, device=axis.device).expand(K.shape)
    return eye + s * K + (1 - c) * (K @ K)


def random_rotation(n: int, generator: torch.Generator | None = None, **kw) -> torch.Tensor:
    """(n, 3, 3) rotations uniform on SO(3) (from normalised Gaussian quaternions)."""
    q = torch.randn(n, 4, generator=generator, **kw)
    return quat_to_matrix(q)


__all__ = [
    "axis_angle_to_matrix",
    "matrix_to_quat",
    "matrix_to_rot6d",
    "quat_to_matrix",
    "random_rotation",
    "rot6d_to_matrix",
]
