"""Exact and grid signed distance to a triangle mesh, differentiable in torch, CPU or GPU.

Two evaluators, chosen by measurement (``benchmarks/bench_sdf.py``, ``docs/bench_sdf.md``):

* :class:`MeshSdf` -- the *exact* distance to the triangle surface. NVIDIA Warp's BVH
  (``warp-lang``, runs on CPU and CUDA) finds the closest face and the inside/outside sign
  in float32; the closest point on that face is then recomputed in torch in the query's
  dtype (float32 or float64), so distances are exact to the query precision. For
  watertight meshes the sign is computed in torch from the angle-weighted pseudo-normal
  of the closest feature (face, edge or vertex; Baerentzen & Aanaes 2005), which is exact
  for any closest feature, even on the medial axis. Open meshes use Warp's generalized
  (fast) winding number, except within ``SdfCfg.sign_band`` of the surface where the
  pseudo-normal is used as well. Gradients are analytic
  (a custom :class:`torch.autograd.Function`): ``d distance / d points = sign * (p - c) / |p - c|``,
  the unit outward direction, with the face normal where ``|p - c| = 0``.
* :class:`SdfGrid` -- a dense grid of exact signed distances sampled once per object and
  read back by trilinear interpolation (``torch.nn.functional.grid_sample``), which is
  differentiable by autograd. Cheap for thousands of points (penetration terms); its error
  near the surface is of the order of the voxel size times the local curvature (measured
  in the benchmark). Outside the grid box it returns the value at the nearest box point
  plus the distance to the box, an upper bound that keeps gradients pointing inward.

All coordinates are in the mesh frame [m]; signed distances are positive outside.
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import torch
import torch.nn.functional as F

from graspsmith.errors import (
    ConfigError,
    DependencyMissingError,
    MeshError,
    NonFiniteError,
    ShapeError,
)
from graspsmith.geometry.grid_kernels import trilinear_with_gradient
from graspsmith.geometry.sdf_kernels import closest_features
from graspsmith.tensor_cfg import kernel_array

_log = logging.getLogger(__name__)

NormalMode = Literal["gradient", "face", "smooth"]

#: Below this unsigned distance [m] the gradient direction is the face normal.
_ZERO_DIST = 1e-12


# --------------------------------------------------------------------------------------
# configs and results
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SdfCfg:
    """How the exact signed distance is evaluated.

    Attributes:
        normal_mode: ``"gradient"`` (default) -- the unit gradient of the signed distance,
            ``sign·(p − closest)/|p − closest|``, and the closest face's normal for points
            on the surface: equal to the face normal wherever the closest point lies inside
            a face, unique and continuous around edges and vertices, and invariant under
            rigid motions of the mesh; ``"face"`` -- the normal of the closest face (piecewise constant,
            exact for flat-faced objects; ambiguous for points nearest to an edge); ``"smooth"`` -- barycentric interpolation of
            angle-weighted vertex normals at the closest point (continuous; better on
            finely tessellated curved meshes, wrong near sharp box edges).
        sign_band: relative band (fraction of the mesh's bounding-box diagonal) within
            which an open mesh takes the sign from the pseudo-normal of the closest feature;
            beyond it the winding number decides.
        winding_accuracy: Warp's fast-winding-number accuracy (dipole expansion factor
            beta; larger is more accurate and slower).
        refine_float64: for float64 queries, re-pick the closest face among the faces that
            share a vertex with Warp's (float32) choice, so that distances are exact and
            smooth to float64 precision (Warp's float32 search cannot tell apart faces whose
            distances differ by less than ~1e-7 relative). Costs ~10-20 extra point-triangle
            tests per point; float32 queries never need it.
    """

    normal_mode: NormalMode = "gradient"
    sign_band: float = 1e-3
    winding_accuracy: float = 2.0
    refine_float64: bool = True

    def __post_init__(self) -> None:
        if self.normal_mode not in ("gradient", "face", "smooth"):
            raise ConfigError(
                f"SdfCfg.normal_mode must be 'gradient', 'face' or 'smooth', got {self.normal_mode!r}"
            )
        if not (0.0 <= self.sign_band < 1.0):
            raise ConfigError(f"SdfCfg.sign_band must be in [0, 1), got {self.sign_band}")
        if not (self.winding_accuracy > 0.0):
            raise ConfigError(f"SdfCfg.winding_accuracy must be > 0, got {self.winding_accuracy}")


@dataclass(frozen=True)
class SdfGridCfg:
    """The precomputed signed-distance grid.

    Attributes:
        resolution: samples along the longest side of the padded bounding box (>= 8); the
            other sides get the same voxel size, so voxels are cubes.
        padding: margin added around the mesh's bounding box on every side [m] (>= 0).
    """

    resolution: int = 64
    padding: float = 0.02

    def __post_init__(self) -> None:
        if not isinstance(self.resolution, int) or not (8 <= self.resolution <= 1024):
            raise ConfigError(
                f"SdfGridCfg.resolution must be an int in [8, 1024], got {self.resolution!r}"
            )
        if not (self.padding >= 0.0 and math.isfinite(self.padding)):
            raise ConfigError(
                f"SdfGridCfg.padding must be a finite value >= 0 [m], got {self.padding}"
            )


@dataclass(frozen=True)
class SignedDistanceResult:
    """Exact signed distance of query points to a mesh.

    Attributes:
        distance: (...,) signed distance [m], positive outside, negative inside;
            differentiable w.r.t. the query points.
        normal: (..., 3) unit outward surface normal at the closest point (see
            :attr:`SdfCfg.normal_mode`); in the default ``"gradient"`` mode it is
            differentiable w.r.t. the query points (exact wherever the closest feature
            does not change), in the other modes detached.
        closest: (..., 3) closest point on the surface, mesh frame [m]; detached.
        face: (...,) int64 index of the closest face.
    """

    distance: torch.Tensor
    normal: torch.Tensor
    closest: torch.Tensor
    face: torch.Tensor


# --------------------------------------------------------------------------------------
# warp kernels (built lazily: importing graspsmith does not import warp)
# --------------------------------------------------------------------------------------
def _quiet_native_init(init: Any) -> None:
    """Run ``init`` with the process's stderr captured, then log what it wrote.

    Warp's native library prints "CUDA driver not found" straight to file descriptor 2 on
    every CPU-only machine; we keep it at debug level instead of showing it to users.
    """
    import os
    import sys
    import tempfile

    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as cap:
        os.dup2(cap.fileno(), 2)
        try:
            init()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        cap.seek(0)
        text = cap.read().decode(errors="replace").strip()
    if text:
        logging.getLogger(__name__).debug("warp init: %s", text)


@functools.cache
def _warp() -> tuple[Any, Any, Any]:
    """Import warp once, quietly, and define the two query kernels."""
    try:
        import warp as wp
    except ImportError as exc:  # pragma: no cover - warp-lang is a core dependency
        raise DependencyMissingError(
            "exact signed distance needs 'warp-lang' (pip install warp-lang)"
        ) from exc
    # No greeting, module-load lines or "CUDA driver not found" on CPU-only machines.
    quiet = getattr(wp, "LOG_ERROR", wp.LOG_WARNING)
    if wp.config.log_level < quiet:
        wp.config.log_level = quiet
    _quiet_native_init(wp.init)

    @wp.kernel
    def query_nosign(
        mesh: wp.uint64,
        pts: wp.array(dtype=wp.vec3),  # type: ignore[valid-type]  # warp kernel annotation
        face: wp.array(dtype=wp.int32),  # type: ignore[valid-type]  # warp kernel annotation
        sign: wp.array(dtype=wp.float32),  # type: ignore[valid-type]  # warp kernel annotation
    ):
        i = wp.tid()
        r = wp.mesh_query_point_no_sign(mesh, pts[i], 1.0e10)
        if r.result:  # type: ignore[attr-defined]  # warp stubs omit MeshQueryPoint fields
            face[i] = r.face  # type: ignore[attr-defined]  # warp stubs omit MeshQueryPoint fields
        else:
            face[i] = -1
        sign[i] = 1.0

    @wp.kernel
    def query_winding(
        mesh: wp.uint64,
        pts: wp.array(dtype=wp.vec3),  # type: ignore[valid-type]  # warp kernel annotation
        accuracy: wp.float32,
        face: wp.array(dtype=wp.int32),  # type: ignore[valid-type]  # warp kernel annotation
        sign: wp.array(dtype=wp.float32),  # type: ignore[valid-type]  # warp kernel annotation
    ):
        i = wp.tid()
        r = wp.mesh_query_point_sign_winding_number(mesh, pts[i], 1.0e10, accuracy, 0.5)
        if r.result:  # type: ignore[attr-defined]  # warp stubs omit MeshQueryPoint fields
            face[i] = r.face  # type: ignore[attr-defined]  # warp stubs omit MeshQueryPoint fields
            sign[i] = r.sign  # type: ignore[attr-defined]  # warp stubs omit MeshQueryPoint fields
        else:
            face[i] = -1
            sign[i] = 1.0

    return wp, query_nosign, query_winding


# --------------------------------------------------------------------------------------
# exact closest point on triangles (Ericson, Real-Time Collision Detection, 5.1.5)
# --------------------------------------------------------------------------------------
def _closest_weights(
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
    wb, wc, region = _closest_weights(p.T.contiguous(), aT, bT, cT)
    out = aT + wb * (bT - aT) + wc * (cT - aT)
    # exact corners where the closest feature is a vertex
    out = torch.where(
        region == 1, aT, torch.where(region == 2, bT, torch.where(region == 3, cT, out))
    )
    return out.T.contiguous(), region


def _differentiable_gradient_normal(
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
    t = ((p - e0) * edge).sum(-1, keepdim=True) / (edge * edge).sum(-1, keepdim=True).clamp_min(1e-300)
    q_edge = e0 + t.clamp(0.0, 1.0) * edge
    q_vtx = torch.where(r == 1, a, torch.where(r == 2, b, c))
    q_face = p - ((p - a) * fn).sum(-1, keepdim=True) * fn
    q = torch.where(r == 0, q_face, torch.where(r <= 3, q_vtx, q_edge))
    diff = p - q
    d = diff.norm(dim=-1, keepdim=True)
    on_surface = d <= _ZERO_DIST
    unit = diff * (sign.unsqueeze(-1) / d.clamp_min(_ZERO_DIST))
    return torch.where(on_surface | (r == 0), fn, unit)


# --------------------------------------------------------------------------------------
# exact signed distance
# --------------------------------------------------------------------------------------
class _SignedDistanceFn(torch.autograd.Function):
    """distance = f(points) with the analytic gradient ``grad_dir`` computed in forward."""

    @staticmethod
    def forward(
        ctx, points: torch.Tensor, distance: torch.Tensor, grad_dir: torch.Tensor
    ) -> torch.Tensor:  # type: ignore[override]
        ctx.save_for_backward(grad_dir)
        return distance.clone()

    @staticmethod
    def backward(ctx, grad_out: torch.Tensor):  # type: ignore[override]
        (grad_dir,) = ctx.saved_tensors
        return grad_out.unsqueeze(-1) * grad_dir, None, None


class _DistanceNormalFn(torch.autograd.Function):
    """(distance, normal) = f(points) with their Jacobians computed in forward:
    ``d distance / dp = grad_dir`` (M, 3) and ``d normal / dp = jac`` (M, 3, 3), symmetric."""

    @staticmethod
    def forward(ctx, points, distance, normal, grad_dir, jac):  # type: ignore[override]
        ctx.save_for_backward(grad_dir, jac)
        return distance.clone(), normal.clone()

    @staticmethod
    def backward(ctx, g_distance, g_normal):  # type: ignore[override]
        grad_dir, jac = ctx.saved_tensors
        g = g_distance.unsqueeze(-1) * grad_dir + (jac @ g_normal.unsqueeze(-1)).squeeze(-1)
        return g, None, None, None, None


class MeshSdf:
    """Exact signed distance to one triangle mesh (see the module docstring).

    Args:
        vertices: (V, 3) float, mesh frame [m].
        faces: (F, 3) int, outward (counter-clockwise seen from outside) winding.
        watertight: True selects the pseudo-normal sign, False the winding-number sign
            (beyond ``cfg.sign_band`` from the surface).
        cfg: :class:`SdfCfg`.

    The Warp BVH is built on first use on each device and kept; face tensors are cached per
    (device, dtype).
    """

    def __init__(
        self, vertices: np.ndarray, faces: np.ndarray, watertight: bool, cfg: SdfCfg | None = None
    ) -> None:
        v = np.ascontiguousarray(vertices, dtype=np.float64)
        f = np.ascontiguousarray(faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0:
            raise ShapeError(f"vertices must be (V, 3) with V > 0, got {v.shape}")
        if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
            raise ShapeError(f"faces must be (F, 3) with F > 0, got {f.shape}")
        if f.min() < 0 or f.max() >= len(v):
            raise MeshError(
                f"face indices out of range [{f.min()}, {f.max()}] for {len(v)} vertices"
            )
        self.cfg = cfg or SdfCfg()
        self.vertices = v
        self.faces = f
        self.watertight = bool(watertight)
        tri = v[f]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        nn = np.linalg.norm(n, axis=1, keepdims=True)
        self.face_normals = n / np.maximum(nn, 1e-300)
        self.vertex_normals = _angle_weighted_vertex_normals(v, f, self.face_normals)
        self.sign_band = float(self.cfg.sign_band * np.linalg.norm(v.max(0) - v.min(0)))
        self.face_neighbours = _vertex_sharing_faces(f, len(v))
        self.edge_neighbours = _edge_neighbours(f)
        self._wp_mesh: dict[str, Any] = {}
        self._tensors: dict[tuple[str, torch.dtype], dict[str, torch.Tensor]] = {}

    # -- caches -------------------------------------------------------------------------
    def _device_mesh(self, device: torch.device) -> Any:
        key = str(device)
        if key not in self._wp_mesh:
            wp, _, _ = _warp()
            wdev = wp.device_from_torch(device)
            pts = wp.array(self.vertices.astype(np.float32), dtype=wp.vec3, device=wdev)
            idx = wp.array(self.faces.astype(np.int32).reshape(-1), dtype=wp.int32, device=wdev)
            mesh = wp.Mesh(points=pts, indices=idx, support_winding_number=not self.watertight)
            self._wp_mesh[key] = (mesh, pts, idx)  # keep the buffers alive with the mesh
        return self._wp_mesh[key][0]

    def _t(self, device: torch.device, dtype: torch.dtype) -> dict[str, torch.Tensor]:
        key = (str(device), dtype)
        if key not in self._tensors:
            def t(a: np.ndarray) -> torch.Tensor:
                return torch.as_tensor(a, device=device, dtype=dtype)

            self._tensors[key] = {
                "v": t(self.vertices),
                "vT": t(self.vertices.T.copy()),  # (3, V)
                "fnT": t(self.face_normals.T.copy()),  # (3, F)
                "vnT": t(self.vertex_normals.T.copy()),  # (3, V)
                "f": torch.as_tensor(self.faces, device=device),
                "fn": t(self.face_normals),
                "vn": t(self.vertex_normals),
                "nbr": torch.as_tensor(self.face_neighbours, device=device),
                "enbr": torch.as_tensor(self.edge_neighbours, device=device),
            }
        return self._tensors[key]

    # -- queries ------------------------------------------------------------------------
    def closest_faces(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Closest face for each point (float32 BVH query, no autograd), and for open meshes
        the winding-number sign.

        Args:
            points: (M, 3) float, mesh frame [m].

        Returns:
            ``(face (M,) int64, sign (M,) float32 in {-1, +1})``; ``sign`` is all +1 for
            watertight meshes (their sign comes from :meth:`query`'s pseudo-normal).
        """
        wp, k_pn, k_wn = _warp()
        dev = points.device
        mesh = self._device_mesh(dev)
        p32 = points.detach().to(torch.float32).contiguous()
        m = p32.shape[0]
        face = torch.empty(m, dtype=torch.int32, device=dev)
        sign = torch.empty(m, dtype=torch.float32, device=dev)
        if m == 0:
            return face.long(), sign
        wdev = wp.device_from_torch(dev)
        pts = wp.from_torch(p32, dtype=wp.vec3)
        if self.watertight:
            wp.launch(
                k_pn,
                dim=m,
                inputs=[mesh.id, pts],
                outputs=[wp.from_torch(face), wp.from_torch(sign)],
                device=wdev,
            )
        else:
            wp.launch(
                k_wn,
                dim=m,
                inputs=[mesh.id, pts, float(self.cfg.winding_accuracy)],
                outputs=[wp.from_torch(face), wp.from_torch(sign)],
                device=wdev,
            )
        if dev.type == "cuda":  # warp launches on its own stream
            wp.synchronize_device(wdev)
        face64 = face.long()
        if bool((face64 < 0).any()):
            raise MeshError("closest-face query found no face (every face is degenerate?)")
        return face64, torch.where(sign < 0, -1.0, 1.0)

    def query(self, points: torch.Tensor) -> SignedDistanceResult:
        """Exact signed distance, closest point and normal.

        Args:
            points: (..., 3) float32/float64, mesh frame [m]; any leading shape, e.g. (B, N, 3).

        Returns:
            :class:`SignedDistanceResult` with leading shape ``points.shape[:-1]``;
            ``distance`` carries the analytic gradient w.r.t. ``points``.

        Raises:
            ShapeError: last dimension is not 3 or dtype is not floating point.
            NonFiniteError: a point is NaN or inf.
        """
        return self._query(points, compiled=points.device.type == "cpu")

    def _query(self, points: torch.Tensor, compiled: bool) -> SignedDistanceResult:
        """:meth:`query`; ``compiled`` picks the Numba closest-feature kernel (CPU, gradient
        normals) over the torch implementation (any device, every normal mode)."""
        if points.shape[-1:] != (3,) or not points.is_floating_point():
            raise ShapeError(
                f"points must be (..., 3) floating point, got {tuple(points.shape)} {points.dtype}"
            )
        lead = points.shape[:-1]
        grad_on = torch.is_grad_enabled()
        with torch.no_grad():
            p = points.detach().reshape(-1, 3)
            if not bool(torch.isfinite(p).all()):
                raise NonFiniteError(f"points contain NaN or inf (shape {tuple(points.shape)})")
            t = self._t(p.device, p.dtype)
            face, wsign = self.closest_faces(p)
            pT = p.T.contiguous()  # (3, M)
            if p.dtype == torch.float64 and self.cfg.refine_float64:
                face = self._refine(pT, face, t)
            if compiled and self.cfg.normal_mode == "gradient":
                with torch.set_grad_enabled(grad_on):  # the caller's autograd mode
                    return self._query_compiled(points, p, face, wsign)
            fv = t["f"][face]  # (M, 3)
            vT = t["vT"]
            aT, bT, cT = vT[:, fv[:, 0]], vT[:, fv[:, 1]], vT[:, fv[:, 2]]  # (3, M)
            wb, wc, region = _closest_weights(pT, aT, bT, cT)
            cl = aT + wb * (bT - aT) + wc * (cT - aT)
            cl = torch.where(
                region == 1, aT, torch.where(region == 2, bT, torch.where(region == 3, cT, cl))
            )
            diff = pT - cl
            dist = torch.sqrt(diff[0] * diff[0] + diff[1] * diff[1] + diff[2] * diff[2])
            fn = t["fnT"][:, face]  # (3, M)
            # angle-weighted pseudo-normal of the closest feature
            vtx = fv.gather(1, (region - 1).clamp(0, 2).unsqueeze(1)).squeeze(1)
            across = t["enbr"][face].gather(1, (region - 4).clamp(0, 2).unsqueeze(1)).squeeze(1)
            pn = torch.where(
                region == 0,
                fn,
                torch.where(region <= 3, t["vnT"][:, vtx], fn + t["fnT"][:, across]),
            )
            pdot = diff[0] * pn[0] + diff[1] * pn[1] + diff[2] * pn[2]
            psign = torch.where(pdot < 0, -1.0, 1.0).to(p.dtype)
            if self.watertight:
                sign = psign
            else:
                sign = torch.where(dist <= self.sign_band, psign, wsign.to(p.dtype))
            grad_dir = torch.where(
                dist <= _ZERO_DIST, fn, diff * (sign / dist.clamp_min(_ZERO_DIST))
            )
            if self.cfg.normal_mode == "gradient":
                normal = grad_dir
            elif self.cfg.normal_mode == "face":
                normal = fn
            else:
                vn = t["vnT"]
                wa = 1.0 - wb - wc
                normal = wa * vn[:, fv[:, 0]] + wb * vn[:, fv[:, 1]] + wc * vn[:, fv[:, 2]]
                normal = normal / torch.sqrt((normal * normal).sum(0)).clamp_min(_ZERO_DIST)
            sdist = sign * dist
            closest, normal, grad_dir = cl.T, normal.T, grad_dir.T  # (M, 3) views
        if self.cfg.normal_mode == "gradient" and points.requires_grad and torch.is_grad_enabled():
            normal = _differentiable_gradient_normal(
                points.reshape(-1, 3), aT.T, bT.T, cT.T, region, fn.T, sign
            )
        distance = _SignedDistanceFn.apply(points.reshape(-1, 3), sdist, grad_dir)
        return SignedDistanceResult(
            distance=distance.reshape(lead),
            normal=normal.reshape(*lead, 3),
            closest=closest.reshape(*lead, 3),
            face=face.reshape(lead),
        )

    def _query_compiled(self, points: torch.Tensor, p: torch.Tensor, face: torch.Tensor,
                        wsign: torch.Tensor) -> SignedDistanceResult:
        """:meth:`query`'s closest-feature part by the compiled kernel (CPU, gradient normals)."""
        lead = points.shape[:-1]
        m = p.shape[0]
        arrays = (np.empty(m), np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 3, 3)))
        closest_features(
            kernel_array(p), np.ascontiguousarray(face.numpy()), kernel_array(wsign),
            self.vertices, self.faces,
            self.face_normals, self.vertex_normals, self.edge_neighbours, self.watertight,
            self.sign_band, *arrays,
        )
        dist, closest, normal, grad_dir, jac = (torch.from_numpy(a).to(p.dtype) for a in arrays)
        distance, normal = _DistanceNormalFn.apply(points.reshape(-1, 3), dist, normal, grad_dir, jac)
        return SignedDistanceResult(
            distance=distance.reshape(lead),
            normal=normal.reshape(*lead, 3),
            closest=closest.reshape(*lead, 3),
            face=face.reshape(lead),
        )

    def _refine(
        self, pT: torch.Tensor, face: torch.Tensor, t: dict[str, torch.Tensor], chunk: int = 8192
    ) -> torch.Tensor:
        """(M,) the closest face among ``face`` and its vertex-sharing neighbours.

        Args:
            pT: (3, M) query points; face: (M,) Warp's closest faces.
        """
        out = face.clone()
        vT = t["vT"]
        for s in range(0, pT.shape[1], chunk):
            cand = t["nbr"][face[s : s + chunk]]  # (m, K)
            m, k = cand.shape
            fv = t["f"][cand.reshape(-1)]
            pp = pT[:, s : s + chunk].unsqueeze(2).expand(3, m, k).reshape(3, -1)
            aT, bT, cT = vT[:, fv[:, 0]], vT[:, fv[:, 1]], vT[:, fv[:, 2]]
            wb, wc, _ = _closest_weights(pp, aT, bT, cT)
            d = pp - (aT + wb * (bT - aT) + wc * (cT - aT))
            d2 = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).reshape(m, k)
            out[s : s + chunk] = cand.gather(1, d2.argmin(1, keepdim=True)).squeeze(1)
        return out


def _edge_neighbours(f: np.ndarray) -> np.ndarray:
    """(F, 3) int64: the face across local edge (v0 v1), (v1 v2), (v2 v0) of each face; the
    face itself where that edge is a boundary or non-manifold edge."""
    n_f = len(f)
    e = np.stack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=1).reshape(-1, 2)
    key = np.sort(e, axis=1)
    _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    out = np.repeat(np.arange(n_f, dtype=np.int64), 3)
    order = np.argsort(inv, kind="stable")
    sorted_inv = inv[order]
    starts = np.searchsorted(sorted_inv, np.arange(len(counts)))
    pair = counts == 2
    first = order[starts[pair]]
    second = order[starts[pair] + 1]
    out[first] = second // 3
    out[second] = first // 3
    return out.reshape(n_f, 3)


def _vertex_sharing_faces(f: np.ndarray, n_vertices: int) -> np.ndarray:
    """(F, K) int64: for each face, itself (column 0) and every face sharing a vertex with it,
    padded by repeating the face itself."""
    import scipy.sparse as sp

    n_f = len(f)
    inc = sp.csr_matrix(
        (np.ones(3 * n_f, dtype=np.int32), (np.repeat(np.arange(n_f), 3), f.reshape(-1))),
        shape=(n_f, n_vertices),
    )
    adj = (inc @ inc.T).tocsr()
    counts = np.diff(adj.indptr)
    k = int(counts.max())
    out = np.repeat(np.arange(n_f, dtype=np.int64)[:, None], k + 1, axis=1)
    rows = np.repeat(np.arange(n_f), counts)
    cols = np.arange(len(adj.indices)) - np.repeat(adj.indptr[:-1], counts) + 1
    out[rows, cols] = adj.indices
    return out


def _angle_weighted_vertex_normals(v: np.ndarray, f: np.ndarray, fn: np.ndarray) -> np.ndarray:
    """(V, 3) unit vertex normals, each face normal weighted by its corner angle."""
    tri = v[f]
    acc = np.zeros_like(v)
    for k in range(3):
        e1 = tri[:, (k + 1) % 3] - tri[:, k]
        e2 = tri[:, (k + 2) % 3] - tri[:, k]
        cosang = np.einsum("ij,ij->i", e1, e2) / np.maximum(
            np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1), 1e-300
        )
        ang = np.arccos(np.clip(cosang, -1.0, 1.0))
        np.add.at(acc, f[:, k], fn * ang[:, None])
    return acc / np.maximum(np.linalg.norm(acc, axis=1, keepdims=True), 1e-300)


# --------------------------------------------------------------------------------------
# grid
# --------------------------------------------------------------------------------------
@dataclass
class SdfGrid:
    """Dense signed-distance samples on a regular grid, read by trilinear interpolation.

    Attributes:
        values: (D, H, W) float64 signed distances [m]; index ``[k, j, i]`` is the sample at
            ``origin + voxel * (i, j, k)`` (x fastest, as ``grid_sample`` expects).
        origin: (3,) lowest grid corner, mesh frame [m].
        voxel: edge length of a voxel [m].
        cfg: the :class:`SdfGridCfg` it was built with.
    """

    values: np.ndarray
    origin: np.ndarray
    voxel: float
    cfg: SdfGridCfg
    _cache: dict[tuple[str, torch.dtype], tuple[torch.Tensor, torch.Tensor, torch.Tensor]] = field(
        default_factory=dict, repr=False
    )

    @property
    def shape_xyz(self) -> tuple[int, int, int]:
        """Samples along x, y, z."""
        d, h, w = self.values.shape
        return (w, h, d)

    @classmethod
    def build(cls, sdf: MeshSdf, cfg: SdfGridCfg | None = None, chunk: int = 262144) -> SdfGrid:
        """Sample the exact signed distance of ``sdf`` on a grid over its padded bounding box.

        Args:
            sdf: the exact evaluator.
            cfg: grid resolution and padding.
            chunk: points per exact query (memory bound).
        """
        cfg = cfg or SdfGridCfg()
        lo = sdf.vertices.min(0) - cfg.padding
        hi = sdf.vertices.max(0) + cfg.padding
        voxel = float((hi - lo).max() / (cfg.resolution - 1))
        n = np.maximum(
            np.ceil((hi - lo) / voxel - 1e-9).astype(int) + 1, 2
        )  # samples per axis x, y, z
        axes = [lo[i] + voxel * np.arange(n[i]) for i in range(3)]
        zz, yy, xx = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
        # float32 queries: exact to ~1e-8 m, far below the interpolation error, and fast.
        pts = torch.as_tensor(np.stack([xx, yy, zz], -1).reshape(-1, 3), dtype=torch.float32)
        vals = torch.empty(len(pts), dtype=torch.float64)
        for s in range(0, len(pts), chunk):
            vals[s : s + chunk] = sdf.query(pts[s : s + chunk]).distance.detach()
        values = vals.reshape(int(n[2]), int(n[1]), int(n[0])).numpy()
        _log.debug("built SDF grid %s (voxel %.4g m)", values.shape, voxel)
        return cls(values=values, origin=lo.astype(np.float64), voxel=voxel, cfg=cfg)

    def _tensors(
        self, device: torch.device, dtype: torch.dtype
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        key = (str(device), dtype)
        if key not in self._cache:
            vol = torch.as_tensor(self.values, device=device, dtype=dtype)[
                None, None
            ]  # (1, 1, D, H, W)
            lo = torch.as_tensor(self.origin, device=device, dtype=dtype)
            span = torch.as_tensor(
                (np.array(self.shape_xyz, dtype=np.float64) - 1.0) * self.voxel,
                device=device,
                dtype=dtype,
            )
            self._cache[key] = (vol, lo, span)
        return self._cache[key]

    def query(self, points: torch.Tensor) -> torch.Tensor:
        """Approximate signed distance by trilinear interpolation (autograd-differentiable).

        Args:
            points: (..., 3) float32/float64, mesh frame [m].

        Returns:
            (...,) signed distance [m], positive outside. Outside the grid box: value at the
            nearest box point plus the distance to the box.
        """
        if points.shape[-1:] != (3,) or not points.is_floating_point():
            raise ShapeError(
                f"points must be (..., 3) floating point, got {tuple(points.shape)} {points.dtype}"
            )
        lead = points.shape[:-1]
        if points.device.type == "cpu":  # compiled kernel: value and gradient in one pass
            return _GridSdfFn.apply(points.reshape(-1, 3), self).reshape(lead)
        return self._query_grid_sample(points)

    def _query_grid_sample(self, points: torch.Tensor) -> torch.Tensor:
        """:meth:`query` by ``torch.nn.functional.grid_sample`` (any device)."""
        lead = points.shape[:-1]
        vol, lo, span = self._tensors(points.device, points.dtype)
        p = points.reshape(-1, 3)
        pc = torch.maximum(torch.minimum(p, lo + span), lo)
        outside = (p - pc).norm(dim=-1)
        g = (2.0 * (pc - lo) / span - 1.0).reshape(1, 1, 1, -1, 3)
        val = F.grid_sample(vol, g, mode="bilinear", padding_mode="border", align_corners=True)
        return (val.reshape(-1) + outside).reshape(lead)


class _GridSdfFn(torch.autograd.Function):
    """Trilinear grid SDF on CPU: value and gradient from one compiled pass."""

    @staticmethod
    def forward(ctx, points: torch.Tensor, grid: SdfGrid) -> torch.Tensor:  # type: ignore[override]
        p = kernel_array(points)
        value = np.empty(p.shape[0])
        grad = np.empty_like(p)
        trilinear_with_gradient(grid.values, grid.origin, float(grid.voxel), p, value, grad)
        ctx.save_for_backward(torch.from_numpy(grad).to(points.dtype))
        return torch.from_numpy(value).to(points.dtype)

    @staticmethod
    def backward(ctx, grad_out: torch.Tensor):  # type: ignore[override]
        (grad,) = ctx.saved_tensors
        return grad_out.unsqueeze(-1) * grad, None


__all__ = [
    "MeshSdf",
    "SdfCfg",
    "SdfGrid",
    "SdfGridCfg",
    "SignedDistanceResult",
    "closest_point_on_triangles",
]
