"""Exact closest point on triangles (Ericson, Real-Time Collision Detection, 5.1.5) and the
signed distance's unit gradient as a differentiable function of the query point."""

from __future__ import annotations

import torch

from graspsmith.tolerances import tol

#: Below this unsigned distance [m] the gradient direction is the face normal.
ZERO_DIST = tol.zero_length


def closest_weights(
    p: torch.Tensor, a: torch.Tensor, b: torch.Tensor, c: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Ericson's closest point on triangles in structure-of-arrays layout.

    Args:
        p, a, b, c: (3, M) float, rows x, y, z (contiguous rows are much faster in torch
            than reductions over a trailing dimension of size 3).

    Returns:
        ``(wb (M,), wc (M,), region (M,) int64)``: the closest point is
        ``a + wb * (b - a) + wc * (c - a)``; region as in :func:`closest_point_on_triangles`.
    """

    def dot(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]

    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = dot(ab, ap), dot(ac, ap)
    bp = p - b
    d3, d4 = dot(ab, bp), dot(ac, bp)
    cp = p - c
    d5, d6 = dot(ab, cp), dot(ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2

    tiny = torch.finfo(p.dtype).tiny
    in_a = (d1 <= 0) & (d2 <= 0)
    in_b = (d3 >= 0) & (d4 <= d3)
    in_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    in_c = (d6 >= 0) & (d5 <= d6)
    in_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    in_bc = (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)

    zero, one = torch.zeros_like(d1), torch.ones_like(d1)
    denom = (va + vb + vc).clamp_min(tiny)
    wb, wc = vb / denom, vc / denom  # interior
    t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6)).clamp_min(tiny)
    wb, wc = torch.where(in_bc, 1.0 - t_bc, wb), torch.where(in_bc, t_bc, wc)
    t_ac = d2 / (d2 - d6).clamp_min(tiny)
    wb, wc = torch.where(in_ac, zero, wb), torch.where(in_ac, t_ac, wc)
    wb, wc = torch.where(in_c, zero, wb), torch.where(in_c, one, wc)
    t_ab = d1 / (d1 - d3).clamp_min(tiny)
    wb, wc = torch.where(in_ab, t_ab, wb), torch.where(in_ab, zero, wc)
    wb, wc = torch.where(in_b, one, wb), torch.where(in_b, zero, wc)
    wb, wc = torch.where(in_a, zero, wb), torch.where(in_a, zero, wc)
    region = torch.zeros(d1.shape, dtype=torch.long, device=p.device)
    for code, mask in ((5, in_bc), (6, in_ac), (3, in_c), (4, in_ab), (2, in_b), (1, in_a)):
        region = torch.where(mask, code, region)
    return wb, wc, region


def closest_point_on_triangles(
    p: torch.Tensor, a: torch.Tensor, b: torch.Tensor, c: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Closest point on each triangle to each point (no autograd intended).

    Args:
        p, a, b, c: (M, 3) float: query points and the triangles' corners [m].

    Returns:
        ``(closest (M, 3), region (M,) int64)``; region 0: inside the triangle, 1/2/3: at
        vertex a/b/c, 4/5/6: on edge ab/bc/ca.
    """
    aT, bT, cT = a.T.contiguous(), b.T.contiguous(), c.T.contiguous()
    wb, wc, region = closest_weights(p.T.contiguous(), aT, bT, cT)
    out = aT + wb * (bT - aT) + wc * (cT - aT)
    # exact corners where the closest feature is a vertex
    out = torch.where(
        region == 1, aT, torch.where(region == 2, bT, torch.where(region == 3, cT, out))
    )
    return out.T.contiguous(), region


def differentiable_gradient_normal(
    p: torch.Tensor, a: torch.Tensor, b: torch.Tensor, c: torch.Tensor,
    region: torch.Tensor, fn: torch.Tensor, sign: torch.Tensor,
) -> torch.Tensor:
    """The SDF's unit gradient at ``p`` as a differentiable function of ``p``.

    With the closest feature fixed (``region`` from the exact query), the closest point is a
    smooth function of p: a vertex (constant), the projection on an edge, or the projection
    on the face plane (where the normal is the constant face normal). So the normal's
    derivative is exact wherever the closest feature does not change.

    Args:
        p: (M, 3) query points (with grad); a, b, c: (M, 3) corners of the closest faces;
        region: (M,) as in :func:`closest_point_on_triangles`; fn: (M, 3) unit face normals;
        sign: (M,) +1 outside, -1 inside.
    Returns:
        (M, 3) unit outward normals.
    """
    r = region.unsqueeze(-1)
    e0 = torch.where(r == 4, a, torch.where(r == 5, b, c))
    e1 = torch.where(r == 4, b, torch.where(r == 5, c, a))
    edge = e1 - e0
    t = ((p - e0) * edge).sum(-1, keepdim=True) / (edge * edge).sum(-1, keepdim=True).clamp_min(tol.div_guard)
    q_edge = e0 + t.clamp(0.0, 1.0) * edge
    q_vtx = torch.where(r == 1, a, torch.where(r == 2, b, c))
    q_face = p - ((p - a) * fn).sum(-1, keepdim=True) * fn
    q = torch.where(r == 0, q_face, torch.where(r <= 3, q_vtx, q_edge))
    diff = p - q
    d = diff.norm(dim=-1, keepdim=True)
    on_surface = d <= ZERO_DIST
    unit = diff * (sign.unsqueeze(-1) / d.clamp_min(ZERO_DIST))
    return torch.where(on_surface | (r == 0), fn, unit)


__all__ = ["ZERO_DIST", "closest_point_on_triangles", "closest_weights", "differentiable_gradient_normal"]
