"""Grid signed distance: :class:`SdfGrid`.

A dense grid of exact signed distances sampled once per object and
read back by trilinear interpolation (``torch.nn.functional.grid_sample``), which is
differentiable by autograd. Cheap for thousands of points (penetration terms); its error
near the surface is of the order of the voxel size times the local curvature (measured
in the benchmark). Outside the grid box it returns the value at the nearest box point
plus the distance to the box, an upper bound that keeps gradients pointing inward.

On CPU a compiled kernel (:mod:`graspsmith.geometry.grid_kernels`) gives value and gradient
in one pass. All coordinates are in the mesh frame [m]; signed distances are positive
outside.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import torch
import torch.nn.functional as F

from graspsmith.backend import Backend, dispatch
from graspsmith.errors import ShapeError
from graspsmith.geometry.grid_kernels import trilinear_with_gradient
from graspsmith.geometry.sdf_cfg import SdfGridCfg
from graspsmith.ops.registry import Op, register_op
from graspsmith.tensor_cfg import kernel_array
from graspsmith.tolerances import tol

if TYPE_CHECKING:
    from graspsmith.geometry.mesh_sdf import MeshSdf

_log = logging.getLogger(__name__)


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
            np.ceil((hi - lo) / voxel - tol.grid_ceil).astype(int) + 1, 2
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

    def query(self, points: torch.Tensor, backend: Backend = "auto") -> torch.Tensor:
        """Approximate signed distance by trilinear interpolation (autograd-differentiable).

        Args:
            points: (..., 3) float32/float64, mesh frame [m].
            backend: value and gradient in one compiled pass (CPU,
                :func:`~graspsmith.geometry.grid_kernels.trilinear_with_gradient`) or by
                ``torch.nn.functional.grid_sample`` (any device); see :mod:`graspsmith.backend`.

        Returns:
            (...,) signed distance [m], positive outside. Outside the grid box: value at the
            nearest box point plus the distance to the box.
        """
        if points.shape[-1:] != (3,) or not points.is_floating_point():
            raise ShapeError(
                f"points must be (..., 3) floating point, got {tuple(points.shape)} {points.dtype}"
            )
        lead = points.shape[:-1]
        return dispatch(GRID_TRILINEAR, backend, points.device)(self, points.reshape(-1, 3)).reshape(lead)


def _trilinear_compiled(grid: SdfGrid, p: torch.Tensor) -> torch.Tensor:
    """(M,) grid value at ``p`` (M, 3): value and gradient in one compiled pass (CPU)."""
    return _GridSdfFn.apply(p, grid)


def _trilinear_torch(grid: SdfGrid, p: torch.Tensor) -> torch.Tensor:
    """(M,) grid value at ``p`` (M, 3) by ``grid_sample`` (any device)."""
    vol, lo, span = grid._tensors(p.device, p.dtype)
    pc = torch.maximum(torch.minimum(p, lo + span), lo)
    outside = (p - pc).norm(dim=-1)
    g = (2.0 * (pc - lo) / span - 1.0).reshape(1, 1, 1, -1, 3)
    val = F.grid_sample(vol, g, mode="bilinear", padding_mode="border", align_corners=True)
    return val.reshape(-1) + outside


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


GRID_TRILINEAR = register_op(Op(
    "grid_sdf.trilinear", compiled=_trilinear_compiled, reference=_trilinear_torch,
    doc="(grid: SdfGrid, points (M, 3) [m]) -> (M,) trilinear signed distance [m], differentiable",
))

__all__ = ["GRID_TRILINEAR", "SdfGrid"]
