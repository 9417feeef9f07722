"""BVH ray casting on triangle meshes through Intel Embree (``embreex``, via trimesh).

Used by the cloth pipeline (Algorithm 1 occlusion counts, depth-camera point clouds) and
available to the rigid pipeline. All coordinates are in the mesh's frame [m].
"""

from __future__ import annotations

import numpy as np
import trimesh

from graspsmith.errors import DependencyMissingError, ShapeError
from graspsmith.tolerances import tol


def _check_rays(origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    o = np.asarray(origins, dtype=np.float64)
    d = np.asarray(directions, dtype=np.float64)
    if o.ndim != 2 or o.shape[1] != 3 or d.shape != o.shape:
        raise ShapeError(f"origins and directions must both be (R, 3), got {o.shape} and {d.shape}")
    if not (np.isfinite(o).all() and np.isfinite(d).all()):
        raise ShapeError("ray origins/directions contain NaN or inf")
    n = np.linalg.norm(d, axis=1, keepdims=True)
    if (n < tol.zero_length).any():
        raise ShapeError("ray directions must be non-zero")
    return o, d / n


class RayCaster:
    """Embree BVH over one triangle mesh.

    Args:
        vertices: (V, 3) float, [m].
        faces: (F, 3) int vertex indices.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        v = np.asarray(vertices, dtype=np.float64)
        f = np.asarray(faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3:
            raise ShapeError(f"vertices must be (V, 3), got {v.shape}")
        if f.ndim != 2 or f.shape[1] != 3:
            raise ShapeError(f"faces must be (F, 3), got {f.shape}")
        try:
            from trimesh.ray.ray_pyembree import RayMeshIntersector
        except ImportError as exc:  # pragma: no cover - embreex is a core dependency
            raise DependencyMissingError("ray casting needs 'embreex' (pip install embreex)") from exc
        self.mesh = trimesh.Trimesh(v, f, process=False)
        self._isect = RayMeshIntersector(self.mesh)

    def all_hits(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every triangle each ray crosses (forward only, t > 0).

        Returns:
            ``(face_index (H,), ray_index (H,), location (H, 3))``.
        """
        o, d = _check_rays(origins, directions)
        if len(o) == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3))
        tri, ray, loc = self._isect.intersects_id(o, d, multiple_hits=True, return_locations=True)
        return np.asarray(tri, np.int64), np.asarray(ray, np.int64), np.asarray(loc, np.float64)

    def first_hit(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest hit per ray.

        Returns:
            ``(face_index (R,), location (R, 3))``; face_index is -1 and location NaN on a miss.
        """
        o, d = _check_rays(origins, directions)
        tri, ray, loc = self._isect.intersects_id(o, d, multiple_hits=False, return_locations=True)
        face = np.full(len(o), -1, np.int64)
        out = np.full((len(o), 3), np.nan)
        face[ray] = tri
        out[ray] = loc
        return face, out


__all__ = ["RayCaster"]
