"""Exact signed distance to a triangle mesh, differentiable in torch, CPU or GPU.

Chosen by measurement (``benchmarks/bench_sdf.py``, ``docs/bench_sdf.md``) together with
the grid (:mod:`graspsmith.geometry.grid_sdf`):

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

All coordinates are in the mesh frame [m]; signed distances are positive outside.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from graspsmith.backend import Backend, dispatch
from graspsmith.errors import MeshError, NonFiniteError, ShapeError
from graspsmith.geometry.closest_point import (
    ZERO_DIST,
    closest_weights,
    differentiable_gradient_normal,
)
from graspsmith.geometry.mesh_topology import (
    angle_weighted_vertex_normals,
    edge_neighbours,
    vertex_sharing_faces,
)
from graspsmith.geometry.sdf_cfg import SdfCfg
from graspsmith.geometry.sdf_kernels import closest_features
from graspsmith.geometry.sdf_result import SignedDistanceResult
from graspsmith.geometry.warp_backend import warp_kernels
from graspsmith.ops.registry import Op, register_op
from graspsmith.tensor_cfg import kernel_array
from graspsmith.tolerances import tol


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
        self.face_normals = n / np.maximum(nn, tol.div_guard)
        self.vertex_normals = angle_weighted_vertex_normals(v, f, self.face_normals)
        self.sign_band = float(self.cfg.sign_band * np.linalg.norm(v.max(0) - v.min(0)))
        self.face_neighbours = vertex_sharing_faces(f, len(v))
        self.edge_neighbours = edge_neighbours(f)
        self._wp_mesh: dict[str, Any] = {}
        self._tensors: dict[tuple[str, torch.dtype], dict[str, torch.Tensor]] = {}

    # -- caches -------------------------------------------------------------------------
    def _device_mesh(self, device: torch.device) -> Any:
        key = str(device)
        if key not in self._wp_mesh:
            wp, _, _ = warp_kernels()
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
        wp, k_pn, k_wn = warp_kernels()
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

    def query(self, points: torch.Tensor, backend: Backend = "auto") -> SignedDistanceResult:
        """Exact signed distance, closest point and normal.

        Args:
            points: (..., 3) float32/float64, mesh frame [m]; any leading shape, e.g. (B, N, 3).
            backend: the closest-feature part by the compiled kernel
                (:func:`~graspsmith.geometry.sdf_kernels.closest_features`, CPU) or by torch
                (any device); see :mod:`graspsmith.backend`. The kernel covers the default
                ``"gradient"`` normals; the other normal modes always run in torch. The
                closest face itself always comes from Warp's BVH.

        Returns:
            :class:`SignedDistanceResult` with leading shape ``points.shape[:-1]``;
            ``distance`` carries the analytic gradient w.r.t. ``points``.

        Raises:
            ShapeError: last dimension is not 3 or dtype is not floating point.
            NonFiniteError: a point is NaN or inf.
            ConfigError: unknown ``backend``, or ``"compiled"`` off the CPU.
        """
        features = dispatch(CLOSEST_FEATURES, backend, points.device)
        if points.shape[-1:] != (3,) or not points.is_floating_point():
            raise ShapeError(
                f"points must be (..., 3) floating point, got {tuple(points.shape)} {points.dtype}"
            )
        with torch.no_grad():
            p = points.detach().reshape(-1, 3)
            if not bool(torch.isfinite(p).all()):
                raise NonFiniteError(f"points contain NaN or inf (shape {tuple(points.shape)})")
            t = self._t(p.device, p.dtype)
            face, wsign = self.closest_faces(p)
            pT = p.T.contiguous()  # (3, M)
            if p.dtype == torch.float64 and self.cfg.refine_float64:
                face = self._refine(pT, face, t)
        if self.cfg.normal_mode != "gradient":  # the kernel covers gradient normals only
            features = CLOSEST_FEATURES.reference
        return features(self, points, p, face, wsign)

    def _closest_features_torch(self, points: torch.Tensor, p: torch.Tensor, face: torch.Tensor,
                                wsign: torch.Tensor) -> SignedDistanceResult:
        """:meth:`query`'s closest-feature part in torch (any device, every normal mode)."""
        lead = points.shape[:-1]
        with torch.no_grad():
            t = self._t(p.device, p.dtype)
            pT = p.T.contiguous()  # (3, M)
            fv = t["f"][face]  # (M, 3)
            vT = t["vT"]
            aT, bT, cT = vT[:, fv[:, 0]], vT[:, fv[:, 1]], vT[:, fv[:, 2]]  # (3, M)
            wb, wc, region = closest_weights(pT, aT, bT, cT)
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
                dist <= ZERO_DIST, fn, diff * (sign / dist.clamp_min(ZERO_DIST))
            )
            if self.cfg.normal_mode == "gradient":
                normal = grad_dir
            elif self.cfg.normal_mode == "face":
                normal = fn
            else:
                vn = t["vnT"]
                wa = 1.0 - wb - wc
                normal = wa * vn[:, fv[:, 0]] + wb * vn[:, fv[:, 1]] + wc * vn[:, fv[:, 2]]
                normal = normal / torch.sqrt((normal * normal).sum(0)).clamp_min(ZERO_DIST)
            sdist = sign * dist
            closest, normal, grad_dir = cl.T, normal.T, grad_dir.T  # (M, 3) views
        if self.cfg.normal_mode == "gradient" and points.requires_grad and torch.is_grad_enabled():
            normal = differentiable_gradient_normal(
                points.reshape(-1, 3), aT.T, bT.T, cT.T, region, fn.T, sign
            )
        distance = _SignedDistanceFn.apply(points.reshape(-1, 3), sdist, grad_dir)
        return SignedDistanceResult(
            distance=distance.reshape(lead),
            normal=normal.reshape(*lead, 3),
            closest=closest.reshape(*lead, 3),
            face=face.reshape(lead),
        )

    def _closest_features_compiled(self, points: torch.Tensor, p: torch.Tensor, face: torch.Tensor,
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
            wb, wc, _ = closest_weights(pp, aT, bT, cT)
            d = pp - (aT + wb * (bT - aT) + wc * (cT - aT))
            d2 = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).reshape(m, k)
            out[s : s + chunk] = cand.gather(1, d2.argmin(1, keepdim=True)).squeeze(1)
        return out


CLOSEST_FEATURES = register_op(Op(
    "mesh_sdf.closest_features", compiled=MeshSdf._closest_features_compiled,
    reference=MeshSdf._closest_features_torch,
    doc="(sdf, points (..., 3), p = points (M, 3) detached, face (M,), Warp sign (M,)) -> "
        "SignedDistanceResult: distance [m], normal, closest point, face; differentiable",
))

__all__ = ["CLOSEST_FEATURES", "MeshSdf"]
