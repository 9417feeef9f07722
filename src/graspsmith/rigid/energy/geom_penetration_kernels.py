"""Compiled (Numba) CPU search for points inside the hand's collision geoms.

For every grasp and object surface point, the collision geom of deepest penetration, by the
analytic depths of :mod:`graspsmith.hands.collision_geoms`. Only clusters of object points
whose bounding ball meets a geom's bounding ball are visited. No gradient: the energy
differentiates only the (grasp, point, geom) triples found here. float64 throughout.
"""

from __future__ import annotations

import numba
import numpy as np

from graspsmith.rigid.energy.penetration_kernels import cluster_meets_ball

_JIT = dict(cache=True, nogil=True, error_model="numpy")


@numba.njit(**_JIT)
def _depth(kind, size, planes, x0, x1, x2):  # pragma: no cover - compiled
    """(depth, active feature): the box axis, the cylinder part (0 side, 1 cap) or the hull
    plane that attains the depth (0 for spheres and capsules)."""
    if kind == 0:  # sphere
        return size[0] - np.sqrt(x0 * x0 + x1 * x1 + x2 * x2), 0
    if kind == 1:  # capsule along z
        z = min(max(x2, -size[1]), size[1])
        dz = x2 - z
        return size[0] - np.sqrt(x0 * x0 + x1 * x1 + dz * dz), 0
    if kind == 2:  # box
        a, b, c = size[0] - abs(x0), size[1] - abs(x1), size[2] - abs(x2)
        if a <= b and a <= c:
            return a, 0
        return (b, 1) if b <= c else (c, 2)
    if kind == 3:  # cylinder along z
        side, cap = size[0] - np.sqrt(x0 * x0 + x1 * x1), size[1] - abs(x2)
        return (side, 0) if side <= cap else (cap, 1)
    best = np.inf  # convex hull: min over planes of d - n.x
    arg = 0
    for f in range(planes.shape[0]):
        d = planes[f, 3]
        if not d < np.inf:
            break
        v = d - (planes[f, 0] * x0 + planes[f, 1] * x1 + planes[f, 2] * x2)
        if v < best:
            best = v
            arg = f
            if best <= 0.0:
                break
    return best, arg


@numba.njit(**_JIT)
def deepest_geom_hits(points, offsets, cluster_centers, cluster_radii, origin, axes, kind, size,
                      planes, bound_center, bound_radius):  # pragma: no cover - compiled
    """For every (grasp b, point p) inside some geom, the geom g of largest depth.

    Args:
        points: (P, 3) object points sorted by cluster, with ``offsets`` (K + 1,),
            ``cluster_centers`` (K, 3), ``cluster_radii`` (K,) of
            :class:`graspsmith.geometry.point_clusters.PointClusters`.
        origin: (B, G, 3) geom origins; axes: (B, G, 3, 3) geom axes (columns), world.
        kind, size, planes, bound_center, bound_radius: the
            :class:`~graspsmith.hands.collision_geoms.CollisionGeoms` arrays.
    Returns:
        ``(b, p, g, f)`` int64 arrays, one entry per penetrated (b, p), ordered by b then p;
        ``f`` is the active feature of the depth (see ``_depth``). NaN poses never hit.
    """
    P, K = points.shape[0], cluster_centers.shape[0]
    B, G = origin.shape[0], origin.shape[1]
    out_b = np.empty(B * P, dtype=np.int64)
    out_p = np.empty(B * P, dtype=np.int64)
    out_g = np.empty(B * P, dtype=np.int64)
    out_f = np.empty(B * P, dtype=np.int64)
    best = np.empty(P)
    arg = np.empty(P, dtype=np.int64)
    feat = np.empty(P, dtype=np.int64)
    n = 0
    for b in range(B):
        best[:] = 0.0
        arg[:] = -1
        for g in range(G):
            A = axes[b, g]
            o = origin[b, g]
            bc = bound_center[g]
            cx = o[0] + A[0, 0] * bc[0] + A[0, 1] * bc[1] + A[0, 2] * bc[2]
            cy = o[1] + A[1, 0] * bc[0] + A[1, 1] * bc[1] + A[1, 2] * bc[2]
            cz = o[2] + A[2, 0] * bc[0] + A[2, 1] * bc[1] + A[2, 2] * bc[2]
            rg = bound_radius[g]
            for k in range(K):
                if not cluster_meets_ball(cluster_centers, cluster_radii, k, cx, cy, cz, rg):
                    continue
                for p in range(offsets[k], offsets[k + 1]):
                    dx = points[p, 0] - o[0]
                    dy = points[p, 1] - o[1]
                    dz = points[p, 2] - o[2]
                    qx = cx - points[p, 0]
                    qy = cy - points[p, 1]
                    qz = cz - points[p, 2]
                    if qx * qx + qy * qy + qz * qz >= rg * rg:
                        continue
                    x0 = A[0, 0] * dx + A[1, 0] * dy + A[2, 0] * dz
                    x1 = A[0, 1] * dx + A[1, 1] * dy + A[2, 1] * dz
                    x2 = A[0, 2] * dx + A[1, 2] * dy + A[2, 2] * dz
                    v, f = _depth(kind[g], size[g], planes[g], x0, x1, x2)
                    if v > best[p]:
                        best[p] = v
                        arg[p] = g
                        feat[p] = f
        for p in range(P):
            if arg[p] >= 0:
                out_b[n], out_p[n], out_g[n], out_f[n] = b, p, arg[p], feat[p]
                n += 1
    return out_b[:n], out_p[:n], out_g[:n], out_f[:n]


@numba.njit(**_JIT)
def geom_depths(x, g, kind, size, planes):  # pragma: no cover - compiled
    """(n,) depth [m] of geom-frame points ``x`` (n, 3) in their geoms ``g`` (n,): exact
    where positive; a hull point stops at the first plane it lies outside of, so a negative
    value is only an upper bound of its distance (callers test ``> 0``)."""
    n = x.shape[0]
    out = np.empty(n)
    for i in range(n):
        j = g[i]
        out[i] = _depth(kind[j], size[j], planes[j], x[i, 0], x[i, 1], x[i, 2])[0]
    return out


__all__ = ["deepest_geom_hits", "geom_depths"]
