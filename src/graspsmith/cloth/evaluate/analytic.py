"""Analytic cloth configurations with known coverage and occlusion (reference states).

Used to test coverage and Algorithm 1 against geometry whose answer is known without a
simulator, and by the benchmarks. Frames: world, z up, table at z = 0 [m].
"""

from __future__ import annotations

import numpy as np

from graspsmith.cloth.types import ClothAsset, ClothState
from graspsmith.errors import ConfigError


def fold_vertices(rest_vertices: np.ndarray, fold_x: float, radius: float,
                  z0: float = 0.0) -> np.ndarray:
    """Fold a flat cloth over the line ``x = fold_x`` onto itself, towards -x.

    The part with ``x <= fold_x`` stays on the table (``z = z0``); the rest wraps around a
    half cylinder of ``radius`` (axis parallel to y, at height ``z0 + radius``) and lies on top
    at ``z = z0 + 2 radius``, reversed in x. Arc length is preserved (isometric fold).

    Args:
        rest_vertices: (V, 3) float flat cloth (z ignored) [m].
        fold_x: x of the fold line [m].
        radius: fold radius [m], > 0 (the two layers are ``2 radius`` apart).
        z0: table-layer height [m].
    Returns:
        (V, 3) float folded vertex positions [m].
    """
    if not radius > 0:
        raise ConfigError(f"fold radius must be > 0 [m], got {radius!r}")
    v = np.asarray(rest_vertices, dtype=np.float64)
    out = v.copy()
    out[:, 2] = z0
    a = v[:, 0] - fold_x  # arc length past the fold line
    arc = (a > 0) & (a <= np.pi * radius)
    theta = a[arc] / radius
    out[arc, 0] = fold_x + radius * np.sin(theta)
    out[arc, 2] = z0 + radius * (1.0 - np.cos(theta))
    top = a > np.pi * radius
    out[top, 0] = fold_x - (a[top] - np.pi * radius)
    out[top, 2] = z0 + 2.0 * radius
    return out


def folded_in_half(asset: ClothAsset, radius: float = 0.01, z0: float = 0.0,
                   overhang: float = 0.0071, slip: float = 0.0033) -> ClothState:
    """The asset folded in half across x so that the +x edge lands on (just past) the -x edge.

    The fold line is placed so that the folded layer sticks out ``overhang`` [m] beyond the -x
    edge (the arc uses ``pi * radius`` of length), and the folded layer has slipped by ``slip``
    [m] towards +y. Corner C3 (+x, +y) then lies on top of corner C4 (-x, +y) and covers it
    completely; the small default offsets keep the top layer's vertices and edges off the
    bottom layer's vertical grid lines, so vertical rays never graze an edge. For a rectangle
    of extents (X, Y) the projected area is about
    ``(X/2 + radius (1 - pi/2) + overhang/2) * Y + slip * X/2``.

    Returns:
        A :class:`ClothState` with ``info = {"analytic": "folded_in_half", ...}``.
    """
    x = asset.rest_vertices[:, 0]
    lo, hi = float(x.min()), float(x.max())
    fold_x = 0.5 * (lo - overhang + hi - np.pi * radius)
    verts = fold_vertices(asset.rest_vertices, fold_x, radius, z0)
    verts[x - fold_x > np.pi * radius, 1] += slip
    return ClothState(asset=asset, vertices=verts,
                      info={"analytic": "folded_in_half", "fold_x": fold_x, "radius": radius,
                            "overhang": overhang, "slip": slip})


def flat_state(asset: ClothAsset, z0: float = 0.0) -> ClothState:
    """The asset lying flat on the table at height ``z0`` [m]."""
    v = asset.rest_vertices.astype(np.float64).copy()
    v[:, 2] = z0
    return ClothState(asset=asset, vertices=v, info={"analytic": "flat", "z0": z0})


__all__ = ["flat_state", "fold_vertices", "folded_in_half"]
