"""Deterministic point sampling: farthest-point sampling and area-weighted surface sampling."""

from __future__ import annotations

import numpy as np

from graspsmith.errors import ConfigError, ShapeError


def farthest_point_sampling(points: np.ndarray, k: int, seed: int = 0) -> np.ndarray:
    """Greedy farthest-point sampling (FPS).

    The first point is drawn with ``numpy.random.default_rng(seed)``; each next point is the
    one farthest (Euclidean) from all points chosen so far. Deterministic given ``seed``.

    Args:
        points: (N, 3) float, any frame [m].
        k: number of points to choose, ``1 <= k``; if ``k >= N`` all indices are returned
            (in FPS order).
        seed: seed of the first pick.
    Returns:
        (min(k, N),) int64 indices into ``points``, in selection order.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ShapeError(f"points must have shape (N, 3), got {pts.shape}")
    if k < 1:
        raise ConfigError(f"farthest_point_sampling needs k >= 1, got {k}")
    n = pts.shape[0]
    if n == 0:
        raise ShapeError("farthest_point_sampling got an empty point set")
    k = min(k, n)
    rng = np.random.default_rng(seed)
    chosen = np.empty(k, dtype=np.int64)
    chosen[0] = int(rng.integers(n))
    diff = pts - pts[chosen[0]]
    dist = np.einsum("ij,ij->i", diff, diff)  # squared distances to the chosen set
    for i in range(1, k):
        nxt = int(np.argmax(dist))
        chosen[i] = nxt
        diff = pts - pts[nxt]
        np.minimum(dist, np.einsum("ij,ij->i", diff, diff), out=dist)
    return chosen


def sample_triangle_surface(
    vertices: np.ndarray, faces: np.ndarray, n: int, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted uniform samples on a triangle mesh.

    Args:
        vertices: (V, 3) float [m].
        faces: (F, 3) int vertex indices.
        n: number of samples.
        seed: RNG seed (``numpy.random.default_rng``).
    Returns:
        points (n, 3) float64 [m] and face_index (n,) int64 of the face each lies on.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise ShapeError(f"need vertices (V,3) and faces (F,3), got {v.shape} and {f.shape}")
    tri = v[f]  # (F, 3, 3)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    total = area.sum()
    if not np.isfinite(total) or total <= 0:
        raise ShapeError("mesh has zero surface area")
    rng = np.random.default_rng(seed)
    face_idx = rng.choice(len(f), size=n, p=area / total)
    r1 = np.sqrt(rng.random(n))
    r2 = rng.random(n)
    a, b, c = tri[face_idx, 0], tri[face_idx, 1], tri[face_idx, 2]
    pts = (1 - r1)[:, None] * a + (r1 * (1 - r2))[:, None] * b + (r1 * r2)[:, None] * c
    return pts, face_idx.astype(np.int64)


__all__ = ["farthest_point_sampling", "sample_triangle_surface"]
