"""Key-cluster occlusion scoring: Algorithm 1 of the thesis (Yu, Ewha Womans University).

For every key cluster ``C`` (towel corners C1..C4, T-shirt shoulders / hems / sleeves) a ray is
cast from each vertex ``v`` of ``C`` along its normal ``n_v`` (the normalised mean of the
normals of the faces that contain ``v``), and the triangles it crosses are counted. The raw
cluster score is ``s = IntersectionCount / |C|`` (mean layers on top of the cluster); across
clusters it is normalised to

    S = 1 - w * (s - s_min) / (s_max - s_min)

so that the most exposed cluster gets ``S = 1`` and the most buried ``S = 1 - w``.

Choices this implementation makes (the thesis leaves them open):

* **Self hits.** The thesis's ray starts *on* the vertex, so it touches the faces containing
  ``v`` at ``t = 0``; whether they count is a floating-point accident. Here the origin is moved
  ``eps`` [m] along the ray direction *and* hits on the faces adjacent to ``v`` are discarded,
  so a vertex lying flat and alone scores 0 and only *other* parts of the cloth count.
* **Normal orientation.** A single-layer cloth has no inside: its face normals follow the
  triangle winding and flip sign wherever the cloth folds over. ``normal_mode`` chooses:

  - ``"face"``: the thesis definition, the ray goes along ``+n_v`` as the winding gives it;
  - ``"up"`` (default): ``n_v`` is flipped where needed so that ``n_v . up >= 0``; ``up`` is the
    world z axis or the direction towards a camera, so the count is "layers between the vertex
    and the viewer" whatever the winding;
  - ``"two_sided"``: hits along ``+n_v`` and ``-n_v`` are added (every layer the normal line
    crosses; also winding-independent but it counts layers *under* an exposed vertex too).
* **Degenerate normalisation.** When every cluster has the same raw score
  (``s_max == s_min``, e.g. a flat cloth) no cluster is more occluded than another and all
  normalised scores are 1.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import scipy.sparse as sp

from graspsmith.errors import ConfigError, NonFiniteError, ShapeError
from graspsmith.geometry.raycast import RayCaster

NormalMode = Literal["face", "up", "two_sided"]
NORMAL_MODES: tuple[str, ...] = ("face", "up", "two_sided")
RAY_EPS = 1e-5  # [m] ray-origin offset along the ray direction


@dataclass(frozen=True)
class ClusterScores:
    """Result of :func:`score_clusters`.

    Attributes:
        raw: cluster name -> s = IntersectionCount / |C| (mean hits per cluster vertex).
        score: cluster name -> normalised S in [1 - w, 1]; 1 = most exposed.
        vertex_hits: cluster name -> (k,) int hit count of each cluster vertex, in the order
            of ``clusters[name]``.
        normal_mode: the orientation rule used (see module docstring).
        w: the normalisation weight.
    """

    raw: dict[str, float]
    score: dict[str, float]
    vertex_hits: dict[str, np.ndarray]
    normal_mode: str
    w: float
    degenerate: bool = field(default=False)

    def ranked(self) -> list[str]:
        """Cluster names, best (highest S, then lowest raw s) first; ties keep input order."""
        names = list(self.score)
        return sorted(names, key=lambda k: (-self.score[k], self.raw[k], names.index(k)))


def _check_mesh(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ShapeError(f"vertices must be (V, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer):
        raise ShapeError(f"faces must be (F, 3) int, got {f.shape} {f.dtype}")
    if not np.isfinite(v).all():
        raise NonFiniteError("vertices contain NaN or inf")
    if len(f) and (f.min() < 0 or f.max() >= len(v)):
        raise ShapeError(f"faces index outside [0, {len(v)}): min {f.min()}, max {f.max()}")
    return v, f.astype(np.int64)


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit face normals by the right-hand rule over (v0, v1, v2).

    Args:
        vertices: (V, 3) float [m].
        faces: (F, 3) int.
    Returns:
        (F, 3) float; zero rows for degenerate (zero-area) triangles.
    """
    v, f = _check_mesh(vertices, faces)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, norm, out=np.zeros_like(n), where=norm > 1e-20)


def vertex_face_adjacency(n_vertices: int, faces: np.ndarray) -> sp.csr_matrix:
    """(V, F) sparse boolean incidence: entry (v, f) is True when face f contains vertex v."""
    f = np.asarray(faces, dtype=np.int64)
    rows = f.reshape(-1)
    cols = np.repeat(np.arange(len(f)), 3)
    data = np.ones(len(rows), dtype=bool)
    return sp.csr_matrix((data, (rows, cols)), shape=(n_vertices, len(f)))


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Algorithm 1's vertex normal: the normalised mean of the unit normals of adjacent faces.

    Args:
        vertices: (V, 3) float [m].
        faces: (F, 3) int.
    Returns:
        (V, 3) float unit normals; zero rows for isolated vertices or where the adjacent
        normals cancel.
    """
    v, f = _check_mesh(vertices, faces)
    fn = face_normals(v, f)
    acc = np.zeros_like(v)
    for k in range(3):
        np.add.at(acc, f[:, k], fn)
    norm = np.linalg.norm(acc, axis=1, keepdims=True)
    return np.divide(acc, norm, out=np.zeros_like(acc), where=norm > 1e-12)


def orient_normals(normals: np.ndarray, up: np.ndarray | None = None,
                   positions: np.ndarray | None = None,
                   view_point: np.ndarray | None = None) -> np.ndarray:
    """Flip normals so they face the viewer.

    Args:
        normals: (N, 3) float.
        up: (3,) direction towards the viewer (default world +z); ignored when
            ``view_point`` is given.
        positions: (N, 3) vertex positions [m], needed with ``view_point``.
        view_point: (3,) camera position [m]; each normal is turned towards it.
    Returns:
        (N, 3) float with ``n . towards >= 0`` for every row.
    """
    n = np.asarray(normals, dtype=np.float64)
    if view_point is not None:
        if positions is None:
            raise ShapeError("orient_normals: view_point needs positions")
        towards = np.asarray(view_point, np.float64)[None, :] - np.asarray(positions, np.float64)
    else:
        u = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, np.float64)
        if u.shape != (3,):
            raise ShapeError(f"up must be (3,), got {u.shape}")
        towards = np.broadcast_to(u, n.shape)
    sign = np.where(np.einsum("ij,ij->i", n, towards) < 0.0, -1.0, 1.0)
    return n * sign[:, None]


def _count_excluding_adjacent(caster: RayCaster, adj: sp.csr_matrix, vids: np.ndarray,
                              origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    face, ray, _ = caster.all_hits(origins, dirs)
    if len(ray):
        own = np.asarray(adj[vids[ray], face]).reshape(-1).astype(bool)
        ray = ray[~own]
    return np.bincount(ray, minlength=len(vids))


def ray_hit_counts(vertices: np.ndarray, faces: np.ndarray, vertex_ids: np.ndarray,
                   normal_mode: NormalMode = "up", up: np.ndarray | None = None,
                   view_point: np.ndarray | None = None, eps: float = RAY_EPS,
                   caster: RayCaster | None = None) -> np.ndarray:
    """Number of mesh triangles crossed by the normal ray of each listed vertex.

    Args:
        vertices: (V, 3) float world frame [m].
        faces: (F, 3) int.
        vertex_ids: (K,) int vertices to cast from.
        normal_mode: ``"face"``, ``"up"`` or ``"two_sided"`` (module docstring).
        up: (3,) viewer direction for ``"up"`` (default +z).
        view_point: (3,) camera position [m] for ``"up"`` (overrides ``up``).
        eps: origin offset along the ray [m].
        caster: a prebuilt :class:`RayCaster` over the same mesh (optional).
    Returns:
        (K,) int hit counts; faces containing the vertex never count. A vertex whose normal
        is undefined (isolated / cancelling) gets 0.
    """
    if normal_mode not in NORMAL_MODES:
        raise ConfigError(f"normal_mode must be one of {NORMAL_MODES}, got {normal_mode!r}")
    if not eps > 0:
        raise ConfigError(f"eps must be > 0 [m], got {eps}")
    v, f = _check_mesh(vertices, faces)
    vids = np.asarray(vertex_ids, dtype=np.int64).reshape(-1)
    if len(vids) and (vids.min() < 0 or vids.max() >= len(v)):
        raise ShapeError(f"vertex ids outside [0, {len(v)}): {vids.min()}..{vids.max()}")
    counts = np.zeros(len(vids), dtype=np.int64)
    n = vertex_normals(v, f)[vids]
    valid = np.linalg.norm(n, axis=1) > 0.5
    if not valid.any() or len(f) == 0:
        return counts
    if normal_mode == "up":
        n = orient_normals(n, up=up, positions=v[vids], view_point=view_point)
    caster = caster if caster is not None else RayCaster(v, f)
    adj = vertex_face_adjacency(len(v), f)
    idx = np.flatnonzero(valid)
    p, d = v[vids[idx]], n[idx]
    signs = (1.0, -1.0) if normal_mode == "two_sided" else (1.0,)
    for s in signs:
        counts[idx] += _count_excluding_adjacent(caster, adj, vids[idx], p + s * eps * d, s * d)
    return counts


def normalise_scores(raw: dict[str, float], w: float = 1.0) -> tuple[dict[str, float], bool]:
    """``S = 1 - w (s - s_min) / (s_max - s_min)``; all ones when ``s_max == s_min``.

    Returns:
        (normalised scores, degenerate flag).
    """
    if not raw:
        return {}, True
    vals = np.array(list(raw.values()), dtype=np.float64)
    lo, hi = float(vals.min()), float(vals.max())
    if hi - lo <= 1e-12:
        return {k: 1.0 for k in raw}, True
    return {k: float(1.0 - w * (s - lo) / (hi - lo)) for k, s in raw.items()}, False


def score_clusters(vertices: np.ndarray, faces: np.ndarray, clusters: dict[str, np.ndarray],
                   w: float = 1.0, normal_mode: NormalMode = "up",
                   up: np.ndarray | None = None, view_point: np.ndarray | None = None,
                   eps: float = RAY_EPS) -> ClusterScores:
    """Algorithm 1: occlusion score of each key cluster of a cloth mesh.

    Args:
        vertices: (V, 3) float cloth vertex positions, world frame [m].
        faces: (F, 3) int triangles.
        clusters: name -> (k,) int vertex ids (k >= 1).
        w: normalisation weight, > 0 (the thesis's ``w``; 1 maps scores onto [0, 1]).
        normal_mode: ray orientation rule (module docstring); ``"face"`` is the thesis's.
        up: (3,) viewer direction for ``"up"`` (default world +z).
        view_point: (3,) camera position [m] for ``"up"`` (overrides ``up``).
        eps: ray origin offset [m].
    Returns:
        :class:`ClusterScores`.
    """
    if not (np.isfinite(w) and w > 0):
        raise ConfigError(f"w must be a positive finite number, got {w}")
    if not clusters:
        raise ConfigError("score_clusters needs at least one cluster, got none")
    v, f = _check_mesh(vertices, faces)
    names = list(clusters)
    ids = [np.asarray(clusters[k], dtype=np.int64).reshape(-1) for k in names]
    for k, c in zip(names, ids, strict=True):
        if len(c) == 0:
            raise ConfigError(f"cluster {k!r} is empty")
    caster = RayCaster(v, f) if len(f) else None
    hits = ray_hit_counts(v, f, np.concatenate(ids), normal_mode=normal_mode, up=up,
                          view_point=view_point, eps=eps, caster=caster)
    splits = np.cumsum([len(c) for c in ids])[:-1]
    per = dict(zip(names, np.split(hits, splits), strict=True))
    raw = {k: float(h.sum()) / len(h) for k, h in per.items()}
    score, degenerate = normalise_scores(raw, w)
    return ClusterScores(raw=raw, score=score, vertex_hits=per, normal_mode=normal_mode, w=float(w),
                         degenerate=degenerate)


__all__ = [
    "NORMAL_MODES",
    "ClusterScores",
    "face_normals",
    "normalise_scores",
    "orient_normals",
    "ray_hit_counts",
    "score_clusters",
    "vertex_face_adjacency",
    "vertex_normals",
]
