"""Unfolded-area ratio (coverage) by exact rasterisation of the projected triangles.

The cloth mesh is projected orthographically onto a plane (the table plane for a cloth lying
flat, the vertical stretching plane for a cloth held up by two grippers), every projected
triangle is rasterised on a square pixel grid of side ``resolution`` [m] (a pixel is covered
when its centre lies inside or on the triangle, tested with exact edge functions), and the
union of covered pixels times the pixel area is divided by the cloth's flat area. Overlapping
layers therefore count once.

Error: a pixel-centre rasteriser misclassifies at most the pixels cut by the outline, so the
area error is bounded by about ``perimeter * resolution / 2`` (for the 0.7 m towel at 5 mm:
<= 0.007 m^2, 1.4 % of 0.49 m^2).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from graspsmith.errors import ConfigError, NonFiniteError, ShapeError

#: Default raster pixel side [m].
DEFAULT_RESOLUTION = 0.005
_MAX_PAIRS = 2_000_000  # triangle-pixel candidate pairs per chunk (memory bound)


def plane_basis(plane_normal: npt.ArrayLike) -> np.ndarray:
    """Two orthonormal in-plane axes for a plane normal.

    Args:
        plane_normal: (3,) float, any non-zero length.
    Returns:
        (2, 3) float rows u, v with u x v parallel to the normal; for the table normal +z this
        is the world x and y axes, for a horizontal normal n the axes are (horizontal, z).
    """
    n = np.asarray(plane_normal, dtype=np.float64).reshape(-1)
    if n.shape != (3,) or not np.isfinite(n).all() or np.linalg.norm(n) < 1e-12:
        raise ShapeError(f"plane_normal must be a finite non-zero (3,), got {plane_normal!r}")
    n = n / np.linalg.norm(n)
    z = np.array([0.0, 0.0, 1.0])
    if abs(n @ z) > 1 - 1e-9:  # table plane: u = x, v = y (sign follows the normal)
        u = np.array([1.0, 0.0, 0.0])
    else:  # u horizontal in the plane, v = n x u (mostly z)
        u = np.cross(z, n)
        u /= np.linalg.norm(u)
    v = np.cross(n, u)
    return np.stack([u, v])


def rasterize_triangles(tri2d: np.ndarray, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """Union raster of 2D triangles.

    Args:
        tri2d: (F, 3, 2) float triangle corners in a plane [m].
        resolution: pixel side [m].
    Returns:
        ``(mask, origin)``: (H, W) bool covered pixels (row = second axis), and (2,) float
        plane coordinates of pixel (0, 0)'s lower-left corner [m].
    """
    t = np.asarray(tri2d, dtype=np.float64)
    if t.ndim != 3 or t.shape[1:] != (3, 2):
        raise ShapeError(f"tri2d must be (F, 3, 2), got {t.shape}")
    if len(t) == 0:
        return np.zeros((0, 0), bool), np.zeros(2)
    lo = t.reshape(-1, 2).min(axis=0)
    hi = t.reshape(-1, 2).max(axis=0)
    origin = lo - resolution  # one empty pixel border
    W, H = (np.ceil((hi - origin) / resolution).astype(np.int64) + 2).tolist()
    mask = np.zeros((H, W), dtype=bool)
    # twice the signed area; drop degenerate (edge-on) triangles, they cover no area
    a, b, c = t[:, 0], t[:, 1], t[:, 2]
    area2: np.ndarray = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    keep = np.abs(area2) > 1e-18
    t, area2 = t[keep], area2[keep]
    # flip clockwise triangles so every edge function is >= 0 inside
    cw = area2 < 0
    t[cw] = t[cw][:, [0, 2, 1]]
    # pixel index ranges whose centres may fall inside each triangle's bbox
    tl = (t.min(axis=1) - origin) / resolution - 0.5
    th = (t.max(axis=1) - origin) / resolution - 0.5
    i0 = np.ceil(tl).astype(np.int64)
    i1 = np.floor(th).astype(np.int64)
    nx = np.maximum(i1[:, 0] - i0[:, 0] + 1, 0)
    ny = np.maximum(i1[:, 1] - i0[:, 1] + 1, 0)
    npix = nx * ny
    start = 0
    while start < len(t):
        csum = np.cumsum(npix[start:])
        stop = start + max(1, int(np.searchsorted(csum, _MAX_PAIRS, side="right")))
        sl = slice(start, stop)
        counts = npix[sl]
        total = int(counts.sum())
        if total:
            tri_id = np.repeat(np.arange(start, stop), counts)
            local = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
            px = i0[tri_id, 0] + local % nx[tri_id]
            py = i0[tri_id, 1] + local // nx[tri_id]
            cx = origin[0] + (px + 0.5) * resolution
            cy = origin[1] + (py + 0.5) * resolution
            inside = np.ones(total, dtype=bool)
            for k in range(3):
                p0 = t[tri_id, k]
                p1 = t[tri_id, (k + 1) % 3]
                e = (p1[:, 0] - p0[:, 0]) * (cy - p0[:, 1]) - (p1[:, 1] - p0[:, 1]) * (cx - p0[:, 0])
                inside &= e >= 0.0
            mask[py[inside], px[inside]] = True
        start = stop
    return mask, origin


def projected_area(vertices: np.ndarray, faces: np.ndarray, plane_normal: npt.ArrayLike,
                   resolution: float = DEFAULT_RESOLUTION) -> float:
    """Area of the union of the mesh's triangles projected onto a plane [m^2].

    Args:
        vertices: (V, 3) float world frame [m].
        faces: (F, 3) int.
        plane_normal: (3,) normal of the projection plane (e.g. (0, 0, 1) for the table).
        resolution: pixel side [m], > 0.
    """
    if not (np.isfinite(resolution) and resolution > 0):
        raise ConfigError(f"resolution must be > 0 [m], got {resolution!r}")
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ShapeError(f"vertices must be (V, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3:
        raise ShapeError(f"faces must be (F, 3), got {f.shape}")
    if not np.isfinite(v).all():
        raise NonFiniteError("vertices contain NaN or inf")
    basis = plane_basis(plane_normal)
    p2 = v @ basis.T  # (V, 2)
    mask, _ = rasterize_triangles(p2[f], resolution)
    return float(mask.sum()) * resolution * resolution


def unfolded_area_ratio(vertices: np.ndarray, faces: np.ndarray, flat_area: float,
                        plane_normal: npt.ArrayLike = (0.0, 0.0, 1.0),
                        resolution: float = DEFAULT_RESOLUTION) -> float:
    """Coverage: projected area of the cloth / its flat area.

    Args:
        vertices: (V, 3) float cloth vertices, world frame [m].
        faces: (F, 3) int.
        flat_area: area of the flat cloth [m^2], > 0.
        plane_normal: (3,) normal of the projection plane: (0, 0, 1) for a cloth on the table,
            the horizontal normal of the vertical stretching plane for a lifted cloth.
        resolution: raster pixel side [m].
    Returns:
        The ratio, >= 0 (about 1 for a flat cloth; it may slightly exceed 1 by rasterisation
        error, never by overlap).
    """
    if not (np.isfinite(flat_area) and flat_area > 0):
        raise ConfigError(f"flat_area must be > 0 [m^2], got {flat_area!r}")
    return projected_area(vertices, faces, plane_normal, resolution) / float(flat_area)


def stretch_plane_normal(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Normal of the vertical plane through two gripper positions.

    Args:
        left, right: (3,) float gripper positions [m].
    Returns:
        (3,) unit horizontal normal (perpendicular to the horizontal line left -> right); the
        world y axis when the two positions coincide in xy.
    """
    d = np.asarray(right, np.float64) - np.asarray(left, np.float64)
    d[2] = 0.0
    if np.linalg.norm(d) < 1e-9:
        return np.array([0.0, 1.0, 0.0])
    d /= np.linalg.norm(d)
    return np.array([-d[1], d[0], 0.0])



def least_spread_horizontal(points: np.ndarray) -> np.ndarray:
    """The horizontal unit direction in which points spread least.

    Args:
        points: (N, 3) float world frame [m].
    Returns:
        (3,) float, z = 0: the normal of the best-fitting vertical plane (sign: +x or +y
        half first); world x when fewer than 3 points or no horizontal spread.
    """
    p = np.asarray(points, np.float64)
    if len(p) < 3:
        return np.array([1.0, 0.0, 0.0])
    xy = p[:, :2] - p[:, :2].mean(axis=0)
    w, vec = np.linalg.eigh(xy.T @ xy)  # ascending
    if w[1] < 1e-12:
        return np.array([1.0, 0.0, 0.0])
    n = vec[:, 0]
    if n[0] < -1e-12 or (abs(n[0]) <= 1e-12 and n[1] < 0):
        n = -n
    return np.array([n[0], n[1], 0.0])


__all__ = [
    "DEFAULT_RESOLUTION",
    "least_spread_horizontal",
    "plane_basis",
    "projected_area",
    "rasterize_triangles",
    "stretch_plane_normal",
    "unfolded_area_ratio",
]
