"""The hand's collision geoms as the simulator sees them, for exact penetration tests.

Every collision geom of the hand's links (the geoms MuJoCo collides: ``contype`` or
``conaffinity`` non-zero) becomes one convex shape in its own geom frame, with an analytic
signed depth (positive inside):

* sphere (radius r): ``r - |x|``
* capsule (radius r, half-length h along z): ``r - |x - (0, 0, clamp(z, -h, h))|``
* box (half-extents a): ``min_i (a_i - |x_i|)``
* cylinder (radius r, half-length h): ``min(r - |x_xy|, h - |z|)``
* mesh: MuJoCo collides a mesh as its convex hull: ``min_f (d_f - n_f . x)`` over the hull's
  face planes (exact inside the hull). For the sampler's energy (the hand model's
  ``collision_geoms``), hulls with more than :data:`MAX_PLANES` planes are replaced by the
  hull of a farthest-point subset of their vertices (an inner hull, so the depth is under-
  rather than over-estimated: by up to 1.7 mm on the Robotiq 2F-140's palm and the Ability
  thumb base). ``max_planes=None`` keeps every plane: the exact hull MuJoCo collides, which
  the penetration gauge D and the final refinement use
  (:mod:`graspsmith.rigid.penetration_depth`).

Inside a convex shape these are the exact distances to its boundary. All arrays are NumPy
float64 in metres; the geom frame is given in its link's frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh

from graspsmith.geometry.sampling import farthest_point_sampling

SPHERE, CAPSULE, BOX, CYLINDER, HULL = 0, 1, 2, 3, 4
#: Most face planes kept per mesh hull.
MAX_PLANES = 256


@dataclass(frozen=True)
class CollisionGeoms:
    """G collision geoms of a hand.

    Attributes:
        link: (G,) int64 link index (into the hand's ``link_names``).
        kind: (G,) int64 shape code (:data:`SPHERE`, :data:`CAPSULE`, :data:`BOX`,
            :data:`CYLINDER`, :data:`HULL`).
        rotation: (G, 3, 3) geom axes in the link frame (columns).
        position: (G, 3) geom origin in the link frame [m].
        size: (G, 3) radius / half-lengths as in MuJoCo's ``geom_size`` [m].
        planes: (G, F, 4) hull face planes ``(n, d)`` in the geom frame, inside
            ``n . x <= d``; padded with ``(0, 0, 0, inf)``.
        bound_center: (G, 3) bounding-ball centre in the geom frame [m].
        bound_radius: (G,) bounding-ball radius [m].
        names: (G,) MuJoCo geom names (or ``geom<i>``).
    """

    link: np.ndarray
    kind: np.ndarray
    rotation: np.ndarray
    position: np.ndarray
    size: np.ndarray
    planes: np.ndarray
    bound_center: np.ndarray
    bound_radius: np.ndarray
    names: tuple[str, ...]

    @property
    def n_geoms(self) -> int:
        return int(self.link.shape[0])

    def depth(self, g: int, x: np.ndarray) -> np.ndarray:
        """(N,) signed depth of geom-frame points ``x`` (N, 3) inside geom ``g`` [m]
        (positive inside; outside it is a lower bound of minus the distance)."""
        return geom_depth_np(int(self.kind[g]), self.size[g], self.planes[g], x)


def geom_depth_np(kind: int, size: np.ndarray, planes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The analytic depth of the module docstring for one geom (NumPy reference)."""
    x = np.asarray(x, dtype=np.float64)
    if kind == SPHERE:
        return size[0] - np.linalg.norm(x, axis=1)
    if kind == CAPSULE:
        c = np.zeros_like(x)
        c[:, 2] = np.clip(x[:, 2], -size[1], size[1])
        return size[0] - np.linalg.norm(x - c, axis=1)
    if kind == BOX:
        return np.min(size[None, :3] - np.abs(x), axis=1)
    if kind == CYLINDER:
        return np.minimum(size[0] - np.linalg.norm(x[:, :2], axis=1), size[1] - np.abs(x[:, 2]))
    finite = np.isfinite(planes[:, 3])
    p = planes[finite]
    return np.min(p[None, :, 3] - x @ p[:, :3].T, axis=1)


def _mat(quat: np.ndarray) -> np.ndarray:
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, dtype=np.float64))
    return out.reshape(3, 3)


def _hull_planes(vertices: np.ndarray, max_planes: int | None = MAX_PLANES) -> np.ndarray:
    v = np.asarray(vertices, dtype=np.float64)
    hull = trimesh.Trimesh(vertices=v).convex_hull
    if max_planes is None:
        max_planes = 1 << 62
    for n_keep in (len(hull.vertices), 200, 120, 80):
        if n_keep < len(hull.vertices):
            hv = np.asarray(hull.vertices)
            hull = trimesh.Trimesh(vertices=hv[farthest_point_sampling(hv, n_keep, seed=0)]).convex_hull
        nrm = np.asarray(hull.face_normals, dtype=np.float64)
        off = np.einsum("fi,fi->f", nrm, np.asarray(hull.vertices)[hull.faces[:, 0]])
        key = np.round(np.concatenate([nrm, off[:, None]], axis=1), 6)
        _, first = np.unique(key, axis=0, return_index=True)  # merge coplanar triangles
        planes = np.concatenate([nrm, off[:, None]], axis=1)[np.sort(first)]
        if len(planes) <= max_planes:
            return planes
    return planes[:max_planes]


def build_collision_geoms(m: mujoco.MjModel, body_ids: list[int],
                          max_planes: int | None = MAX_PLANES) -> CollisionGeoms:
    """The collision geoms of the bodies ``body_ids`` (link index = position in the list).

    Planes, height fields and SDF geoms are skipped (a hand has none). ``max_planes``: most
    planes per mesh hull (an inner hull above it, see the module docstring); None: the exact
    hull.
    """
    rows = []
    for li, b in enumerate(body_ids):
        start, count = int(m.body_geomadr[b]), int(m.body_geomnum[b])
        if start < 0:
            continue
        for g in range(start, start + count):
            if not (m.geom_contype[g] or m.geom_conaffinity[g]):
                continue
            gt = int(m.geom_type[g])
            size = np.asarray(m.geom_size[g], dtype=np.float64).copy()
            planes = np.zeros((0, 4))
            if gt == mujoco.mjtGeom.mjGEOM_SPHERE:
                kind, bc, br = SPHERE, np.zeros(3), size[0]
            elif gt == mujoco.mjtGeom.mjGEOM_CAPSULE:
                kind, bc, br = CAPSULE, np.zeros(3), size[0] + size[1]
            elif gt == mujoco.mjtGeom.mjGEOM_BOX:
                kind, bc, br = BOX, np.zeros(3), float(np.linalg.norm(size))
            elif gt == mujoco.mjtGeom.mjGEOM_CYLINDER:
                kind, bc, br = CYLINDER, np.zeros(3), float(np.hypot(size[0], size[1]))
            elif gt in (mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_ELLIPSOID):
                if gt == mujoco.mjtGeom.mjGEOM_MESH:
                    mid = int(m.geom_dataid[g])
                    a, n = int(m.mesh_vertadr[mid]), int(m.mesh_vertnum[mid])
                    verts = np.asarray(m.mesh_vert[a:a + n], dtype=np.float64)
                else:
                    s = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
                    verts = np.asarray(s.vertices) * size
                kind = HULL
                planes = _hull_planes(verts, max_planes)
                lo, hi = verts.min(0), verts.max(0)
                bc = 0.5 * (lo + hi)
                br = float(np.linalg.norm(verts - bc, axis=1).max())
            else:
                continue
            name = m.geom(g).name or f"geom{g}"
            rows.append((li, kind, _mat(m.geom_quat[g]), np.asarray(m.geom_pos[g], dtype=np.float64),
                         size, planes, bc, br, name))
    F = max([1] + [len(r[5]) for r in rows])
    planes = np.zeros((len(rows), F, 4))
    planes[:, :, 3] = np.inf
    for i, r in enumerate(rows):
        planes[i, : len(r[5])] = r[5]
    return CollisionGeoms(
        link=np.asarray([r[0] for r in rows], dtype=np.int64),
        kind=np.asarray([r[1] for r in rows], dtype=np.int64),
        rotation=np.asarray([r[2] for r in rows], dtype=np.float64).reshape(-1, 3, 3),
        position=np.asarray([r[3] for r in rows], dtype=np.float64).reshape(-1, 3),
        size=np.asarray([r[4] for r in rows], dtype=np.float64).reshape(-1, 3),
        planes=planes,
        bound_center=np.asarray([r[6] for r in rows], dtype=np.float64).reshape(-1, 3),
        bound_radius=np.asarray([r[7] for r in rows], dtype=np.float64),
        names=tuple(r[8] for r in rows),
    )


def exact_collision_geoms(m: mujoco.MjModel, link_names: list[str]) -> CollisionGeoms:
    """The collision geoms of the links ``link_names`` of ``m`` with exact hulls (every
    plane of each mesh's convex hull: what MuJoCo collides); the same geoms, in the same
    order, as :func:`build_collision_geoms` of the same links."""
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in link_names]
    return build_collision_geoms(m, ids, max_planes=None)


__all__ = ["BOX", "CAPSULE", "CYLINDER", "HULL", "MAX_PLANES", "SPHERE", "CollisionGeoms",
           "build_collision_geoms", "exact_collision_geoms", "geom_depth_np"]
