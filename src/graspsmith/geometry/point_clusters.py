"""A bounding-sphere index over a fixed point set, for fast "which points lie in this ball".

The points are grouped into clusters around farthest-point-sampled seeds (each point joins
its nearest seed); each cluster keeps its centre and the radius of the ball that holds all
its members. A query ball of radius r around c can only contain members of clusters with
``|c − centre| < r + radius``, so most points are never looked at. The points are stored
sorted by cluster (``points``; ``order`` maps back to the input order).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspsmith.errors import ConfigError, ShapeError
from graspsmith.geometry.sampling import farthest_point_sampling


@dataclass(frozen=True)
class PointClusters:
    """Points grouped into bounding-sphere clusters (all NumPy, float64).

    Attributes:
        points: (P, 3) the points, sorted by cluster, in the input frame [m].
        order: (P,) int64, ``points = input[order]``.
        offsets: (K + 1,) int64, cluster k holds ``points[offsets[k]:offsets[k + 1]]``.
        centers: (K, 3) cluster centres (the FPS seeds) [m].
        radii: (K,) radius of each cluster's bounding ball around its centre [m].
    """

    points: np.ndarray
    order: np.ndarray
    offsets: np.ndarray
    centers: np.ndarray
    radii: np.ndarray

    @classmethod
    def build(cls, points: np.ndarray, n_clusters: int, seed: int = 0) -> PointClusters:
        """Cluster ``points`` (P, 3) around ``min(n_clusters, P)`` farthest-point seeds."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] == 0:
            raise ShapeError(f"points must be a non-empty (P, 3) array, got {pts.shape}")
        if not np.isfinite(pts).all():
            raise ShapeError("points contain NaN or inf")
        if n_clusters < 1:
            raise ConfigError(f"n_clusters must be >= 1, got {n_clusters}")
        seeds = pts[farthest_point_sampling(pts, n_clusters, seed=seed)]
        d2 = ((pts[:, None, :] - seeds[None, :, :]) ** 2).sum(-1)  # (P, K)
        label = d2.argmin(1)
        order = np.argsort(label, kind="stable").astype(np.int64)
        counts = np.bincount(label, minlength=len(seeds))
        offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        radii = np.zeros(len(seeds))
        np.maximum.at(radii, label, np.sqrt(d2[np.arange(len(pts)), label]))
        return cls(points=pts[order], order=order, offsets=offsets, centers=seeds, radii=radii)

    @property
    def n_clusters(self) -> int:
        return int(self.centers.shape[0])


__all__ = ["PointClusters"]
