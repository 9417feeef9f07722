"""Per-link geometry of a hand: convex pieces, contact candidates, spheres, surface points.

Every collision (or visual) geom of a link becomes one convex piece in the link frame: a
mesh geom becomes the convex hull of its vertices (what MuJoCo collides with), a primitive
is tessellated. A link's surface is the union of its pieces' surfaces minus the parts lying
inside another piece of the same link (by more than :data:`INSIDE_MARGIN`).

* Contact candidates: farthest-point sampling of a dense surface sample, with the piece's
  outward face normal.
* Collision spheres: centres inside a piece, radius = distance to that piece's boundary
  (so each sphere lies inside the link), chosen greedily to minimise the summed gap between
  surface samples and the nearest sphere.
* Surface points: farthest-point samples of the surface (for hand->object penetration).

All outputs are numpy, in the link frame, in metres. Deterministic given the seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh

from graspsmith.errors import HandModelError
from graspsmith.geometry.sampling import farthest_point_sampling, sample_triangle_surface

INSIDE_MARGIN = 1e-3  # [m] a surface sample must be this far outside the link's other pieces
DENSE_SAMPLES = 3000  # surface samples per link before FPS
SPHERE_CANDIDATES = 600  # interior sphere-centre candidates per link
MAX_TEST_VERTICES = 120  # hull vertices kept for the inside/outside plane tests
EDGE_MARGIN = 2e-3  # [m] contact candidates keep this far from sharp edges when possible
SHARP_COS = 0.866  # an edge whose faces turn by more than 30 degrees is sharp


@dataclass(frozen=True)
class ConvexPiece:
    """A convex polytope in the link frame.

    Attributes:
        vertices: (V, 3) [m]; faces: (F, 3) int; normals: (F, 3) outward unit face normals
            (the full hull, used for sampling).
        plane_normals, plane_offsets: (P, 3), (P,) bounding planes of a simplified inner
            hull (at most :data:`MAX_TEST_VERTICES` hull vertices): ``inside <=> n @ x - d <= 0``.
            Being inside the full hull, it is used for the inside/outside tests and the
            sphere radii (so spheres stay inside the link).
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    plane_normals: np.ndarray
    plane_offsets: np.ndarray
    has_sharp_edges: bool = False  # a box or cylinder (a mesh hull is treated as smooth)

    def plane_distance(self, x: np.ndarray) -> np.ndarray:
        """(N, 3) -> (N,) max over planes of the signed plane distance (exact inside, <= outside)."""
        return (x @ self.plane_normals.T - self.plane_offsets).max(axis=1)


@dataclass(frozen=True)
class LinkGeometry:
    """Sampled geometry of one link (link frame, metres)."""

    pieces: tuple[ConvexPiece, ...]
    surface: np.ndarray  # (N, 3) dense surface samples
    surface_normals: np.ndarray  # (N, 3)
    surface_piece: np.ndarray  # (N,) int, piece of each sample

    def signed_distance(self, x: np.ndarray) -> np.ndarray:
        """(N, 3) -> (N,) min over pieces of the piece plane distance (<0 inside the link)."""
        return np.min(np.stack([p.plane_distance(x) for p in self.pieces]), axis=0)


def _mat(quat: np.ndarray) -> np.ndarray:
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, dtype=np.float64))
    return out.reshape(3, 3)


def _geom_mesh(m: mujoco.MjModel, g: int) -> trimesh.Trimesh | None:
    gt = m.geom_type[g]
    size = m.geom_size[g]
    if gt == mujoco.mjtGeom.mjGEOM_MESH:
        mid = int(m.geom_dataid[g])
        a, n = int(m.mesh_vertadr[mid]), int(m.mesh_vertnum[mid])
        return trimesh.Trimesh(vertices=np.asarray(m.mesh_vert[a:a + n], dtype=np.float64)).convex_hull
    if gt == mujoco.mjtGeom.mjGEOM_BOX:
        return trimesh.creation.box(extents=2 * size)
    if gt == mujoco.mjtGeom.mjGEOM_SPHERE:
        return trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    if gt == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return trimesh.creation.capsule(height=2 * size[1], radius=size[0], count=[12, 12])
    if gt == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return trimesh.creation.cylinder(radius=size[0], height=2 * size[1], sections=24)
    if gt == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        s = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        s.apply_scale(size)
        return s
    return None  # planes, height fields, sdf: not part of a hand


def _planes(hull: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(hull.vertices, dtype=np.float64)
    f = np.asarray(hull.faces, dtype=np.int64)
    nrm = np.asarray(hull.face_normals, dtype=np.float64)
    off = np.einsum("fi,fi->f", nrm, v[f[:, 0]])
    key = np.round(np.concatenate([nrm, off[:, None]], axis=1), 6)
    _, first = np.unique(key, axis=0, return_index=True)  # merge coplanar triangles
    return nrm[np.sort(first)], off[np.sort(first)]


def _piece(mesh: trimesh.Trimesh, has_sharp_edges: bool = False) -> ConvexPiece:
    hull = mesh if mesh.is_convex else mesh.convex_hull
    v = np.asarray(hull.vertices, dtype=np.float64)
    f = np.asarray(hull.faces, dtype=np.int64)
    nrm = np.asarray(hull.face_normals, dtype=np.float64)
    test = hull
    if len(v) > MAX_TEST_VERTICES:
        keep = farthest_point_sampling(v, MAX_TEST_VERTICES, seed=0)
        test = trimesh.Trimesh(vertices=v[keep]).convex_hull
    pn, po = _planes(test)
    return ConvexPiece(v, f, nrm, pn, po, has_sharp_edges)


def _project_primitive(pts: np.ndarray, nrm: np.ndarray, gtype: int, size: np.ndarray,
                       R: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Move samples of a tessellated sphere/capsule/cylinder onto the exact surface.

    Args:
        pts, nrm: (N, 3) samples and face normals in the link frame.
        gtype, size, R, p: the MuJoCo geom type, size and pose in the link frame.
    Returns:
        (N, 3) points on the exact primitive surface and (N, 3) exact outward normals.
    """
    if gtype not in (int(mujoco.mjtGeom.mjGEOM_SPHERE), int(mujoco.mjtGeom.mjGEOM_CAPSULE),
                     int(mujoco.mjtGeom.mjGEOM_CYLINDER)):
        return pts, nrm
    x = (pts - p) @ R  # geom frame
    n = nrm @ R
    r = size[0]
    if gtype == int(mujoco.mjtGeom.mjGEOM_SPHERE):
        n = x / np.linalg.norm(x, axis=1, keepdims=True)
        x = r * n
    elif gtype == int(mujoco.mjtGeom.mjGEOM_CAPSULE):
        c = np.zeros_like(x)
        c[:, 2] = np.clip(x[:, 2], -size[1], size[1])
        n = x - c
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        x = c + r * n
    else:  # cylinder: side samples onto the circle, cap samples stay on the flat caps
        side = np.abs(n[:, 2]) < 0.5
        radial = x[side, :2] / np.linalg.norm(x[side, :2], axis=1, keepdims=True)
        x[side, :2] = r * radial
        n[side] = np.concatenate([radial, np.zeros((side.sum(), 1))], axis=1)
        cap = ~side
        rho = np.linalg.norm(x[cap, :2], axis=1, keepdims=True)
        x[cap, :2] *= np.minimum(1.0, r / np.maximum(rho, 1e-12))
    return x @ R.T + p, n @ R.T


def link_geoms(m: mujoco.MjModel, body: int, source: str) -> list[int]:
    """Geoms of ``body`` of the requested kind (collision: contype|conaffinity != 0)."""
    out = []
    for g in range(int(m.body_geomadr[body]), int(m.body_geomadr[body] + m.body_geomnum[body])):
        if int(m.body_geomadr[body]) < 0:
            break
        collides = bool(m.geom_contype[g] or m.geom_conaffinity[g])
        if (source == "collision") == collides:
            out.append(g)
    return out


def build_link_geometry(m: mujoco.MjModel, body: int, source: str, seed: int) -> LinkGeometry | None:
    """Convex pieces and dense surface samples of one link, or ``None`` if it has no geoms.

    Args:
        m: compiled model.
        body: MuJoCo body id.
        source: ``"collision"`` or ``"visual"``.
        seed: sampling seed.
    """
    pieces = []
    frames = []
    for g in link_geoms(m, body, source):
        mesh = _geom_mesh(m, g)
        if mesh is None or len(mesh.faces) == 0:
            continue
        R, p = _mat(m.geom_quat[g]), np.asarray(m.geom_pos[g], dtype=np.float64)
        mesh = trimesh.Trimesh(vertices=np.asarray(mesh.vertices) @ R.T + p, faces=mesh.faces)
        sharp = int(m.geom_type[g]) in (int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_CYLINDER))
        pieces.append(_piece(mesh, sharp))
        frames.append((int(m.geom_type[g]), np.asarray(m.geom_size[g], dtype=np.float64), R, p))
    if not pieces:
        return None
    areas = np.array([trimesh.Trimesh(p.vertices, p.faces, process=False).area for p in pieces])
    counts = np.maximum(8, np.round(DENSE_SAMPLES * areas / areas.sum()).astype(int))
    pts_all, nrm_all, piece_all = [], [], []
    for k, (pc, n) in enumerate(zip(pieces, counts, strict=True)):
        pts, fidx = sample_triangle_surface(pc.vertices, pc.faces, int(n), seed=seed + k)
        nrm = pc.normals[fidx]
        pts, nrm = _project_primitive(pts, nrm, *frames[k])
        others = [o for i, o in enumerate(pieces) if i != k]
        if others:
            d_other = np.min(np.stack([o.plane_distance(pts) for o in others]), axis=0)
            keep = d_other > INSIDE_MARGIN
            pts, nrm = pts[keep], nrm[keep]
        pts_all.append(pts)
        nrm_all.append(nrm)
        piece_all.append(np.full(len(pts), k, dtype=np.int64))
    surface = np.concatenate(pts_all)
    if len(surface) == 0:
        raise HandModelError(f"link {m.body(body).name!r}: every surface sample lies inside another geom")
    return LinkGeometry(tuple(pieces), surface, np.concatenate(nrm_all), np.concatenate(piece_all))


def away_from_sharp_edges(geo: LinkGeometry, margin: float = EDGE_MARGIN,
                          sharp_cos: float = SHARP_COS) -> np.ndarray:
    """(N,) bool: surface samples farther than ``margin`` [m] from a sharp edge of their piece.

    An edge is sharp where the neighbouring face normal turns by more than
    ``acos(sharp_cos)``. Only box and cylinder pieces are tested (their edges and rims);
    a mesh hull is treated as smooth.
    """
    keep = np.ones(len(geo.surface), dtype=bool)
    for k, pc in enumerate(geo.pieces):
        sel = np.flatnonzero(geo.surface_piece == k)
        if len(sel) == 0 or not pc.has_sharp_edges:
            continue
        x, n = geo.surface[sel], geo.surface_normals[sel]
        d = x @ pc.plane_normals.T - pc.plane_offsets  # (n, P), about <= 0
        turned = (n @ pc.plane_normals.T) < sharp_cos
        d = np.where(turned, d, -np.inf)
        keep[sel] = d.max(axis=1) < -margin
    return keep


def sample_candidates(geo: LinkGeometry, k: int, seed: int,
                      exclude: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """k farthest-point contact candidates: points (k, 3) and outward normals (k, 3).

    Samples near sharp edges (ill-defined normal) and samples flagged in ``exclude`` (N,)
    bool (e.g. hidden by a neighbouring link) are skipped, each filter only if it leaves
    at least ``4 k`` samples.
    """
    pool = np.arange(len(geo.surface))
    for mask in (away_from_sharp_edges(geo), None if exclude is None else ~exclude):
        if mask is not None and mask[pool].sum() >= 4 * k:
            pool = pool[mask[pool]]
    idx = pool[farthest_point_sampling(geo.surface[pool], k, seed=seed)]
    return geo.surface[idx], geo.surface_normals[idx]


def sample_surface_points(geo: LinkGeometry, k: int, seed: int) -> np.ndarray:
    """k farthest-point surface samples (k, 3)."""
    return geo.surface[farthest_point_sampling(geo.surface, k, seed=seed)]


def fit_spheres(geo: LinkGeometry, n_max: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Greedy inner spheres covering the link surface.

    Args:
        geo: the link geometry.
        n_max: number of spheres.
        seed: RNG seed of the interior candidates.
    Returns:
        centres (S, 3) [m] and radii (S,) [m], S <= n_max, each sphere inside one piece.
    """
    rng = np.random.default_rng(seed)
    cands, radii = [], []
    vols = np.array([np.prod(p.vertices.max(0) - p.vertices.min(0)) for p in geo.pieces]) + 1e-12
    per_piece = np.maximum(20, np.round(SPHERE_CANDIDATES * vols / vols.sum()).astype(int))
    for pc, n in zip(geo.pieces, per_piece, strict=True):
        lo, hi = pc.vertices.min(0), pc.vertices.max(0)
        x = rng.uniform(lo, hi, size=(int(n) * 8, 3))
        d = pc.plane_distance(x)
        x, d = x[d < 0], d[d < 0]
        # always include the vertex centroid (inside a convex piece)
        c = pc.vertices.mean(0, keepdims=True)
        x = np.concatenate([c, x[: int(n)]])
        d = np.concatenate([pc.plane_distance(c), d[: int(n)]])
        cands.append(x)
        radii.append(-d)
    C = np.concatenate(cands)
    r = np.concatenate(radii)
    ok = r > 1e-4
    C, r = C[ok], r[ok]
    targets = geo.surface[farthest_point_sampling(geo.surface, min(200, len(geo.surface)), seed=seed)]
    gap = np.maximum(np.linalg.norm(targets[:, None] - C[None], axis=-1) - r[None], 0.0)  # (T, C)
    chosen: list[int] = []
    current = np.full(len(targets), np.inf)
    for _ in range(min(n_max, len(C))):
        score = np.minimum(current[:, None], gap).sum(0)
        score[chosen] = np.inf
        best = int(np.argmin(score))
        if chosen and score[best] >= current.sum() - 1e-9:
            break
        chosen.append(best)
        current = np.minimum(current, gap[:, best])
    return C[chosen], r[chosen]


__all__ = [
    "ConvexPiece",
    "LinkGeometry",
    "build_link_geometry",
    "fit_spheres",
    "link_geoms",
    "sample_candidates",
    "sample_surface_points",
]
