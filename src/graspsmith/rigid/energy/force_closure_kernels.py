"""Compiled (Numba) CPU kernel of the friction-cone wrench matrix, with its backward pass.

For unit outward normals n, arms a = p − c and tangent references r (the contact links'
x-axes), the ``graspqp`` wrench matrix of :mod:`graspsmith.rigid.energy.force_closure` is::

    t1 = (r − (r·n) n) / |r − (r·n) n|,   t2 = n × t1,
    f_k = (μ (cos θ_k t1 + sin θ_k t2) − sqrt(1 − μ²) n) / K',    θ_k = 2πk / K,
    column c·K + k of W = [f_k ; s · a × f_k]

(K' = K when edges are divided by K, else 1). In torch that is ~40 small operations forward
and backward; here it is one pass each way. The backward pass chains dL/dW through the
cross products, the edges, ``t2 = n × t1``, the normalisation of t1 and the projection, to
dL/dn, dL/da and dL/dr. All arithmetic is float64.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import torch

from graspsmith.tensor_cfg import kernel_array
from graspsmith.tolerances import tol

_DIV_GUARD_F32 = tol.div_guard_f32  # Numba freezes it at compile time

_JIT = dict(cache=True, nogil=True, error_model="numpy")


@numba.njit(**_JIT)
def _frames(n, r, eps, t1, t2, qn):  # pragma: no cover - compiled
    """Tangent frames (B, C, 3) ×2 and |q| (B, C); returns False if a reference is (nearly)
    parallel to its normal (the caller then uses the torch path and its fallback frame)."""
    B, C = n.shape[0], n.shape[1]
    for b in range(B):
        for c in range(C):
            nx, ny, nz = n[b, c, 0], n[b, c, 1], n[b, c, 2]
            rx, ry, rz = r[b, c, 0], r[b, c, 1], r[b, c, 2]
            d = rx * nx + ry * ny + rz * nz
            qx, qy, qz = rx - d * nx, ry - d * ny, rz - d * nz
            q = math.sqrt(qx * qx + qy * qy + qz * qz)
            if not q > eps * max(math.sqrt(rx * rx + ry * ry + rz * rz), _DIV_GUARD_F32):
                return False
            qn[b, c] = q
            ax, ay, az = qx / q, qy / q, qz / q
            t1[b, c, 0], t1[b, c, 1], t1[b, c, 2] = ax, ay, az
            t2[b, c, 0] = ny * az - nz * ay
            t2[b, c, 1] = nz * ax - nx * az
            t2[b, c, 2] = nx * ay - ny * ax
    return True


@numba.njit(**_JIT)
def _forward(n, a, t1, t2, mu, beta, inv, s, cs, sn, W):  # pragma: no cover - compiled
    B, C, K = n.shape[0], n.shape[1], cs.shape[0]
    for b in range(B):
        for c in range(C):
            for k in range(K):
                col = c * K + k
                fx = (mu * (cs[k] * t1[b, c, 0] + sn[k] * t2[b, c, 0]) - beta * n[b, c, 0]) * inv
                fy = (mu * (cs[k] * t1[b, c, 1] + sn[k] * t2[b, c, 1]) - beta * n[b, c, 1]) * inv
                fz = (mu * (cs[k] * t1[b, c, 2] + sn[k] * t2[b, c, 2]) - beta * n[b, c, 2]) * inv
                ax, ay, az = a[b, c, 0], a[b, c, 1], a[b, c, 2]
                W[b, 0, col], W[b, 1, col], W[b, 2, col] = fx, fy, fz
                W[b, 3, col] = s * (ay * fz - az * fy)
                W[b, 4, col] = s * (az * fx - ax * fz)
                W[b, 5, col] = s * (ax * fy - ay * fx)


@numba.njit(**_JIT)
def _backward(G, n, a, r, t1, t2, qn, mu, beta, inv, s, cs, sn, gn, ga, gr):  # pragma: no cover
    B, C, K = n.shape[0], n.shape[1], cs.shape[0]
    for b in range(B):
        for c in range(C):
            nx, ny, nz = n[b, c, 0], n[b, c, 1], n[b, c, 2]
            ax, ay, az = a[b, c, 0], a[b, c, 1], a[b, c, 2]
            t1x, t1y, t1z = t1[b, c, 0], t1[b, c, 1], t1[b, c, 2]
            t2x, t2y, t2z = t2[b, c, 0], t2[b, c, 1], t2[b, c, 2]
            g1x = g1y = g1z = 0.0  # dL/dt1
            g2x = g2y = g2z = 0.0  # dL/dt2
            gnx = gny = gnz = 0.0  # dL/dn
            gax = gay = gaz = 0.0  # dL/da
            for k in range(K):
                col = c * K + k
                fx = (mu * (cs[k] * t1x + sn[k] * t2x) - beta * nx) * inv
                fy = (mu * (cs[k] * t1y + sn[k] * t2y) - beta * ny) * inv
                fz = (mu * (cs[k] * t1z + sn[k] * t2z) - beta * nz) * inv
                hx, hy, hz = G[b, 3, col], G[b, 4, col], G[b, 5, col]  # dL/dtorque
                # torque = s a × f:  dL/df += s (h × a),  dL/da += s (f × h)
                gfx = G[b, 0, col] + s * (hy * az - hz * ay)
                gfy = G[b, 1, col] + s * (hz * ax - hx * az)
                gfz = G[b, 2, col] + s * (hx * ay - hy * ax)
                gax += s * (fy * hz - fz * hy)
                gay += s * (fz * hx - fx * hz)
                gaz += s * (fx * hy - fy * hx)
                w1, w2 = mu * cs[k] * inv, mu * sn[k] * inv
                g1x += w1 * gfx
                g1y += w1 * gfy
                g1z += w1 * gfz
                g2x += w2 * gfx
                g2y += w2 * gfy
                g2z += w2 * gfz
                gnx -= beta * inv * gfx
                gny -= beta * inv * gfy
                gnz -= beta * inv * gfz
            # t2 = n × t1:  dL/dn += t1 × g2,  dL/dt1 += g2 × n
            gnx += t1y * g2z - t1z * g2y
            gny += t1z * g2x - t1x * g2z
            gnz += t1x * g2y - t1y * g2x
            g1x += g2y * nz - g2z * ny
            g1y += g2z * nx - g2x * nz
            g1z += g2x * ny - g2y * nx
            # t1 = q / |q|:  dL/dq = (g1 − (g1·t1) t1) / |q|
            d = g1x * t1x + g1y * t1y + g1z * t1z
            q = qn[b, c]
            gqx, gqy, gqz = (g1x - d * t1x) / q, (g1y - d * t1y) / q, (g1z - d * t1z) / q
            # q = r − (r·n) n
            rx, ry, rz = r[b, c, 0], r[b, c, 1], r[b, c, 2]
            rn = rx * nx + ry * ny + rz * nz
            qn_dot = gqx * nx + gqy * ny + gqz * nz
            gr[b, c, 0] = gqx - qn_dot * nx
            gr[b, c, 1] = gqy - qn_dot * ny
            gr[b, c, 2] = gqz - qn_dot * nz
            gn[b, c, 0] = gnx - (rn * gqx + qn_dot * rx)
            gn[b, c, 1] = gny - (rn * gqy + qn_dot * ry)
            gn[b, c, 2] = gnz - (rn * gqz + qn_dot * rz)
            ga[b, c, 0], ga[b, c, 1], ga[b, c, 2] = gax, gay, gaz


class _ConeWrenchFn(torch.autograd.Function):
    @staticmethod
    def forward(ctx, normals, arms, reference, consts, arrays):  # type: ignore[override]
        # n, r and the frames were computed from normals / reference by cone_wrench_matrix
        n, r, t1, t2, qn = arrays
        a = kernel_array(arms)
        mu, beta, inv, s, cs, sn = consts
        B, C, _ = n.shape
        W = np.empty((B, 6, C * cs.shape[0]))
        _forward(n, a, t1, t2, mu, beta, inv, s, cs, sn, W)
        ctx.arrays = (n, a, r, t1, t2, qn)
        ctx.consts = consts
        return torch.from_numpy(W).to(normals.dtype)

    @staticmethod
    def backward(ctx, grad_W):  # type: ignore[override]
        n, a, r, t1, t2, qn = ctx.arrays
        mu, beta, inv, s, cs, sn = ctx.consts
        gn, ga, gr = np.empty_like(n), np.empty_like(a), np.empty_like(r)
        _backward(kernel_array(grad_W), n, a, r, t1, t2, qn, mu, beta, inv, s, cs, sn, gn, ga, gr)
        dt = grad_W.dtype
        return (torch.from_numpy(gn).to(dt), torch.from_numpy(ga).to(dt),
                torch.from_numpy(gr).to(dt), None, None)


def cone_wrench_matrix(normals: torch.Tensor, arms: torch.Tensor, reference: torch.Tensor,
                       mu: float, n_edges: int, divide_by_k: bool, torque_scale: float,
                       reference_eps: float) -> torch.Tensor | None:
    """The ``graspqp`` wrench matrix W (B, 6, C·K) from unit normals, arms and tangent
    references (all (B, C, 3), CPU), differentiable w.r.t. all three; None if some reference
    is within ``reference_eps`` (relative) of parallel to its normal (use the torch path)."""
    n, r = kernel_array(normals), kernel_array(reference)
    B, C, _ = n.shape
    t1, t2, qn = np.empty((B, C, 3)), np.empty((B, C, 3)), np.empty((B, C))
    if not _frames(n, r, float(reference_eps), t1, t2, qn):
        return None
    ang = np.arange(n_edges) * (2 * math.pi / n_edges)
    consts = (float(mu), math.sqrt(1.0 - mu * mu), 1.0 / n_edges if divide_by_k else 1.0,
              float(torque_scale), np.cos(ang), np.sin(ang))
    out = _ConeWrenchFn.apply(normals, arms, reference, consts, (n, r, t1, t2, qn))
    assert isinstance(out, torch.Tensor)
    return out


__all__ = ["cone_wrench_matrix"]
