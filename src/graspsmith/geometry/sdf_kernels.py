"""Compiled (Numba) closest-feature evaluation of the exact signed distance (CPU).

Given each query point's closest face (from the Warp BVH), one pass computes what
:meth:`graspsmith.geometry.mesh_sdf.MeshSdf.query` needs in ``"gradient"`` normal mode: the
closest point (Ericson, *Real-Time Collision Detection*, 5.1.5, the same region logic as
``closest_point.closest_weights``), the sign from the closest feature's angle-weighted pseudo-normal
(or the winding number beyond the sign band of an open mesh), the unit gradient
``sign·(p − q)/|p − q|`` (the face normal on the surface), and the Jacobian of that normal
with respect to p for the backward pass:

* closest point inside a face, or p on the surface: the normal is the constant face
  normal, Jacobian 0;
* at a vertex: ``sign·(I − u uᵀ)/d`` with ``u = (p − q)/d``;
* on an edge with unit direction e: ``sign·(I − u uᵀ − e eᵀ)/d`` (q slides along the edge).

All arithmetic is float64.
"""

from __future__ import annotations

import numba
import numpy as np

from graspsmith.geometry.closest_point import ZERO_DIST
from graspsmith.tolerances import tol

_DENORMAL_MIN = tol.denormal_min  # module constants: Numba freezes them at compile time
_DIV_GUARD = tol.div_guard

_JIT = dict(cache=True, nogil=True, error_model="numpy")


@numba.njit(**_JIT)
def closest_features(points, face, wsign, V, F, FN, VN, ENBR, watertight, sign_band,
                     distance, closest, normal, grad_dir, jac):  # pragma: no cover - compiled
    """Fill ``distance`` (M,), ``closest`` (M, 3), ``normal`` (M, 3), ``grad_dir`` (M, 3)
    (the gradient of the distance) and ``jac`` (M, 3, 3) (d normal / d point).

    Args:
        points: (M, 3) query points; face: (M,) int64 closest faces; wsign: (M,) ±1
            winding-number signs (used only for open meshes beyond ``sign_band`` [m]).
        V: (V, 3) vertices; F: (F, 3) int64 faces; FN: (F, 3) unit face normals; VN: (V, 3)
            angle-weighted vertex normals; ENBR: (F, 3) int64 face across each local edge
            (v0 v1), (v1 v2), (v2 v0).
    """
    for m in range(points.shape[0]):
        f = face[m]
        ia, ib, ic = F[f, 0], F[f, 1], F[f, 2]
        px, py, pz = points[m, 0], points[m, 1], points[m, 2]
        ax, ay, az = V[ia, 0], V[ia, 1], V[ia, 2]
        bx, by, bz = V[ib, 0], V[ib, 1], V[ib, 2]
        cx, cy, cz = V[ic, 0], V[ic, 1], V[ic, 2]
        abx, aby, abz = bx - ax, by - ay, bz - az
        acx, acy, acz = cx - ax, cy - ay, cz - az
        d1 = abx * (px - ax) + aby * (py - ay) + abz * (pz - az)
        d2 = acx * (px - ax) + acy * (py - ay) + acz * (pz - az)
        d3 = abx * (px - bx) + aby * (py - by) + abz * (pz - bz)
        d4 = acx * (px - bx) + acy * (py - by) + acz * (pz - bz)
        d5 = abx * (px - cx) + aby * (py - cy) + abz * (pz - cz)
        d6 = acx * (px - cx) + acy * (py - cy) + acz * (pz - cz)
        va = d3 * d6 - d5 * d4
        vb = d5 * d2 - d1 * d6
        vc = d1 * d4 - d3 * d2
        tiny = _DENORMAL_MIN
        # region: 0 face, 1/2/3 vertex a/b/c, 4/5/6 edge ab/bc/ca (priority as Ericson's)
        if d1 <= 0 and d2 <= 0:
            region, wb, wc = 1, 0.0, 0.0
        elif d3 >= 0 and d4 <= d3:
            region, wb, wc = 2, 1.0, 0.0
        elif vc <= 0 and d1 >= 0 and d3 <= 0:
            region, wb, wc = 4, d1 / max(d1 - d3, tiny), 0.0
        elif d6 >= 0 and d5 <= d6:
            region, wb, wc = 3, 0.0, 1.0
        elif vb <= 0 and d2 >= 0 and d6 <= 0:
            region, wb, wc = 6, 0.0, d2 / max(d2 - d6, tiny)
        elif va <= 0 and (d4 - d3) >= 0 and (d5 - d6) >= 0:
            t = (d4 - d3) / max((d4 - d3) + (d5 - d6), tiny)
            region, wb, wc = 5, 1.0 - t, t
        else:
            den = max(va + vb + vc, tiny)
            region, wb, wc = 0, vb / den, vc / den
        if region == 1:
            qx, qy, qz = ax, ay, az
        elif region == 2:
            qx, qy, qz = bx, by, bz
        elif region == 3:
            qx, qy, qz = cx, cy, cz
        else:
            qx, qy, qz = ax + wb * abx + wc * acx, ay + wb * aby + wc * acy, az + wb * abz + wc * acz
        dx, dy, dz = px - qx, py - qy, pz - qz
        dist = np.sqrt(dx * dx + dy * dy + dz * dz)
        fx, fy, fz = FN[f, 0], FN[f, 1], FN[f, 2]
        # pseudo-normal of the closest feature
        if region == 0:
            nx, ny, nz = fx, fy, fz
        elif region <= 3:
            vtx = F[f, region - 1]
            nx, ny, nz = VN[vtx, 0], VN[vtx, 1], VN[vtx, 2]
        else:
            g = ENBR[f, region - 4]
            nx, ny, nz = fx + FN[g, 0], fy + FN[g, 1], fz + FN[g, 2]
        sign = -1.0 if dx * nx + dy * ny + dz * nz < 0 else 1.0
        if not watertight and dist > sign_band:
            sign = wsign[m]
        distance[m] = sign * dist
        closest[m, 0], closest[m, 1], closest[m, 2] = qx, qy, qz
        jac[m, :, :] = 0.0
        if dist <= ZERO_DIST:
            grad_dir[m, 0], grad_dir[m, 1], grad_dir[m, 2] = fx, fy, fz
        else:
            grad_dir[m, 0], grad_dir[m, 1], grad_dir[m, 2] = dx * (sign / dist), dy * (sign / dist), dz * (sign / dist)
        if dist <= ZERO_DIST or region == 0:
            normal[m, 0], normal[m, 1], normal[m, 2] = fx, fy, fz
            continue
        ux, uy, uz = dx / dist, dy / dist, dz / dist
        normal[m, 0], normal[m, 1], normal[m, 2] = sign * ux, sign * uy, sign * uz
        u = (ux, uy, uz)
        s = sign / dist
        for i in range(3):
            for k in range(3):
                jac[m, i, k] = s * ((1.0 if i == k else 0.0) - u[i] * u[k])
        if region >= 4:
            if region == 4:
                e0, e1 = ia, ib
            elif region == 5:
                e0, e1 = ib, ic
            else:
                e0, e1 = ic, ia
            ex, ey, ez = V[e1, 0] - V[e0, 0], V[e1, 1] - V[e0, 1], V[e1, 2] - V[e0, 2]
            el2 = ex * ex + ey * ey + ez * ez
            tt = ((px - V[e0, 0]) * ex + (py - V[e0, 1]) * ey + (pz - V[e0, 2]) * ez) / max(el2, _DIV_GUARD)
            if 0.0 < tt < 1.0:  # q slides along the edge
                el = np.sqrt(el2)
                e = (ex / el, ey / el, ez / el)
                for i in range(3):
                    for k in range(3):
                        jac[m, i, k] -= s * e[i] * e[k]


__all__ = ["ZERO_DIST", "closest_features"]
