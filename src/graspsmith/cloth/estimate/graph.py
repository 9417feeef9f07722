"""Graphs for the GNN estimator and their per-node training labels (numpy only; no torch).

Two input modes:

* ``"mesh"`` (the thesis): nodes are the simulated mesh vertices, features position and
  vertex normal (Algorithm 1's normal, turned up), edges the mesh edges. A vertex on no edge
  is refused (:class:`EstimateInputError`): it has no neighbourhood to learn from.
* ``"pointcloud"`` (ours): nodes are the depth camera's points (at most ``max_nodes``,
  a seeded uniform subset), features position and the local-PCA normal (turned towards the
  camera), edges the ``k_graph`` nearest neighbours (exact grid search,
  :func:`~graspsmith.cloth.estimate.knn_kernels.knn`; symmetrised). The
  mesh vertex each point recorded (``/point_cloud/vertex_index``) carries its label.

Node features (F = 7): ``(x - x_mean, y - y_mean, z - table_z, n_x, n_y, n_z, deg / 8)``
[m, -, -]: the horizontal position is centred on the graph (a cloth shifted on the table is
the same problem), the height is kept; ``deg`` is the node's number of graph neighbours
(SAGEConv's mean aggregation cannot count them, and a cloth's border and corners have
fewer: mesh vertices 2-4 against 6 inside, and border points are picked as a neighbour
less often in the symmetrised k-NN graph).

Point-cloud graphs add 4 (F = 11, :data:`N_FEATURES_BY_MODE`): the **border offset**
``(c - p) / r`` (3, a vector that rotates with the cloth), where ``c`` is the centroid of
the point's ``k_pca`` nearest neighbours and ``r`` their mean distance [-] (about 0 inside
the cloth, large at its outline and largest at a corner: the degree of a symmetrised k-NN
graph hardly tells a border point, on 40 held-out towel clouds it separates key-cluster
points at ROC AUC 0.51 against 0.79 for the offset), and ``3 sigma``, the surface
variation scaled to [0, 1].

**Labels** (:func:`vertex_labels`), from the simulator's key clusters, their Algorithm 1
scores (``normal_mode="up"``) and the grasp checker. Per key-cluster vertex a top-down grasp
is tried with the jaws closing across the cloth edge (the horizontal direction into the
cloth, as the oracle does) and, if that fails, straddling it (perpendicular); the vertex is
*feasible* when one is accepted by :func:`~graspsmith.cloth.evaluate.grasp.check_grasp`.

* **group** (our reading of the thesis's graspable groups; class 0 is G_none):
  towels (G1, G2, G3): G1 = feasible and exposed (S >= 2/3), G2 = feasible and more
  occluded (S < 2/3), G3 = key-cluster vertex with no feasible grasp. T-shirt (G4..G7):
  G4 = feasible, S >= 2/3; G5 = feasible, 1/3 <= S < 2/3; G6 = feasible, S < 1/3;
  G7 = key-cluster vertex, no feasible grasp. Every other vertex is G_none.
* **score**: ``S`` of the vertex's cluster if feasible, else 0 (in [0, 1]).
* **direction**: the accepted closing axis (unit, horizontal; its sign is meaningless),
  with ``direction_mask`` True only for feasible vertices.

**Hanging labels** (:func:`hanging_vertex_labels`; a cloth held up by one gripper, the
competition's second grasp, :mod:`~graspsmith.cloth.evaluate.hanging`). The grasp tried is
the kind the ``gnn`` method executes there, built from the mesh vertices near the vertex:
into the sheet from its edge, the jaws closing across it
(:func:`~graspsmith.cloth.evaluate.hanging.edge_pose`: the first of its candidates that
clears the table; along the camera ray inside the cloth). A key-cluster vertex is *feasible* when it lies at least
``min_separation`` from the held vertex, its cluster does not hold the held vertex, and the
grasp checker accepts that grasp. The score is a cluster's **rest-shape distance** from the
held vertex over the largest such distance among the free clusters (in (0, 1]): the far
corners are the ones that spread the cloth when both arms pull, as the hanging oracle
ranks them. Groups are then set from feasibility and this score with the thresholds above.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from graspsmith.errors import ConfigError, EstimateInputError

INPUT_MODES: tuple[str, ...] = ("mesh", "pointcloud")
#: Group names per cloth type; index = class id (0 = G_none).
GROUPS: dict[str, tuple[str, ...]] = {
    "towel": ("G_none", "G1", "G2", "G3"),
    "towel_large": ("G_none", "G1", "G2", "G3"),
    "tshirt": ("G_none", "G4", "G5", "G6", "G7"),
}
#: The groups whose vertices have a grasp the checker accepts.
FEASIBLE_GROUPS: frozenset[str] = frozenset({"G1", "G2", "G4", "G5", "G6"})
N_FEATURES = 7
#: Node features per input mode (the point cloud adds the border offset and sigma).
N_FEATURES_BY_MODE: dict[str, int] = {"mesh": N_FEATURES, "pointcloud": N_FEATURES + 4}
_DEG_SCALE = 8.0


@dataclass(frozen=True)
class NodeGraph:
    """One input graph (numpy).

    Attributes:
        features: (N, F) float32 node features (module docstring; F = 7 on a mesh, 11 on a
            point cloud).
        edge_index: (2, E) int64 directed edges, both directions present.
        positions: (N, 3) float64 world positions of the nodes [m].
        vertex_ids: (N,) int64 mesh vertex of each node (the node itself in mesh mode; the
            recorded vertex of the point in point-cloud mode).
    """

    features: np.ndarray
    edge_index: np.ndarray
    positions: np.ndarray
    vertex_ids: np.ndarray


@dataclass(frozen=True)
class VertexLabels:
    """Per-mesh-vertex labels (module docstring).

    Attributes:
        group: (V,) int64 class id into ``GROUPS[cloth_type]``.
        score: (V,) float32 in [0, 1].
        direction: (V, 3) float32 unit closing axis (zero where not feasible).
        direction_mask: (V,) bool.
    """

    group: np.ndarray
    score: np.ndarray
    direction: np.ndarray
    direction_mask: np.ndarray


def _features(pos: np.ndarray, normals: np.ndarray, table_z: float,
              edge_index: np.ndarray) -> np.ndarray:
    f = np.empty((len(pos), N_FEATURES), np.float32)
    f[:, :2] = pos[:, :2] - pos[:, :2].mean(axis=0)
    f[:, 2] = pos[:, 2] - table_z
    f[:, 3:6] = normals
    f[:, 6] = np.bincount(edge_index[1], minlength=len(pos)) / _DEG_SCALE
    return f


def mesh_graph(vertices: np.ndarray, faces: np.ndarray, table_z: float = 0.0) -> NodeGraph:
    """The thesis's graph: mesh vertices with position + up-turned normal, mesh edges.

    Raises:
        EstimateInputError: NaN vertices, or a vertex on no edge (isolated).
    """
    from graspsmith.cloth.assets import mesh_edges
    from graspsmith.cloth.scoring import orient_normals, vertex_normals

    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0:
        raise EstimateInputError(f"mesh vertices must be (V, 3) with V > 0, got shape {v.shape}")
    if not np.isfinite(v).all():
        raise EstimateInputError(f"mesh has {int((~np.isfinite(v).all(axis=1)).sum())} non-finite vertices")
    e = mesh_edges(f) if len(f) else np.zeros((0, 2), np.int64)
    deg = np.bincount(e.reshape(-1), minlength=len(v))
    if (deg == 0).any():
        iso = np.flatnonzero(deg == 0)
        raise EstimateInputError(f"mesh has {len(iso)} isolated vertices (on no edge), first "
                                 f"{iso[:5].tolist()}")
    n = orient_normals(vertex_normals(v, f))
    ei = np.concatenate([e.T, e.T[::-1]], axis=1).astype(np.int64)
    return NodeGraph(features=_features(v, n, table_z, ei), edge_index=ei, positions=v,
                     vertex_ids=np.arange(len(v), dtype=np.int64))


def cloud_graph(points: np.ndarray, vertex_index: np.ndarray | None, view_point: npt.ArrayLike,
                k_graph: int = 8, max_nodes: int = 2048, seed: int = 0,
                table_z: float = 0.0, k_pca: int = 30) -> NodeGraph:
    """A graph from a partial point cloud alone (module docstring).

    Args:
        points: (N, 3) float world frame [m].
        vertex_index: (N,) int recorded mesh vertex per point (labels only; None: -1).
        view_point: (3,) camera centre [m] (normals turn towards it).
        k_graph: neighbours per node.
        max_nodes: keep at most this many points (seeded uniform subset).
        seed: seed of the subset.
        table_z: table height [m].
        k_pca: neighbours of the normal estimate.
    Raises:
        ShapeError, NonFiniteError, EstimateInputError: unusable cloud.
    """
    from graspsmith.cloth.estimate.knn_kernels import knn
    from graspsmith.cloth.estimate.pca import check_points, local_pca

    p = check_points(points, max(k_graph + 1, k_pca))
    vid = (np.full(len(p), -1, np.int64) if vertex_index is None
           else np.asarray(vertex_index, np.int64).reshape(-1))
    if len(vid) != len(p):
        raise EstimateInputError(f"vertex_index has {len(vid)} entries for {len(p)} points")
    if len(p) > max_nodes:
        keep = np.sort(np.random.default_rng(seed).choice(len(p), max_nodes, replace=False))
        p, vid = p[keep], vid[keep]
    lp = local_pca(p, min(k_pca, len(p)), with_distances=True)
    n = lp.normals()
    towards = np.asarray(view_point, np.float64).reshape(1, 3) - p
    n = n * np.where(np.einsum("ij,ij->i", n, towards) < 0, -1.0, 1.0)[:, None]
    # (N, k+1) nearest, self first (but for repeated points); rows are ordered by
    # (distance, index), so the first k+1 of the PCA's neighbours are exactly these
    if lp.neighbours.shape[1] > k_graph:
        nn = lp.neighbours[:, : k_graph + 1]
    else:
        nn, _ = knn(p, k_graph + 1)
    m = len(p)
    src = np.repeat(np.arange(m, dtype=np.int64), k_graph)
    dst = nn[:, 1:].reshape(-1)
    key = np.unique(np.minimum(src, dst) * m + np.maximum(src, dst))  # sorted (i <= j) pairs
    e = np.stack([key // m, key % m], axis=1)  # (E, 2), rows sorted as np.unique(axis=0)
    e = e[e[:, 0] != e[:, 1]]
    ei = np.concatenate([e.T, e.T[::-1]], axis=1).astype(np.int64)
    # border offset over the neighbours but the first (the point itself), from the PCA's
    # sums: centroid = (k mean - first) / (k - 1); r = mean distance (no (M, k, 3) gather)
    kp = lp.neighbours.shape[1]
    centroid = (kp * lp.means - p[lp.neighbours[:, 0]]) / (kp - 1)
    assert lp.sq_distances is not None
    r = np.sqrt(lp.sq_distances[:, 1:]).mean(axis=1)
    offset = (centroid - p) / np.maximum(r, 1e-9)[:, None]
    extra = np.concatenate([offset, 3.0 * lp.sigma[:, None]], axis=1).astype(np.float32)
    feats = np.concatenate([_features(p, n, table_z, ei), extra], axis=1)
    return NodeGraph(features=feats, edge_index=ei, positions=p, vertex_ids=vid)


def _inward(v: np.ndarray, vid: int, cluster: np.ndarray, nb: np.ndarray) -> np.ndarray:
    for g in (cluster, nb):
        g = g[g != vid]
        if len(g):
            d = v[g, :2].mean(axis=0) - v[vid, :2]
            if np.linalg.norm(d) > 1e-4:
                return np.append(d / np.linalg.norm(d), 0.0)
    return np.array([1.0, 0.0, 0.0])


def vertex_labels(state, scores: dict[str, float] | None = None, gripper=None,
                  table_z: float = 0.0, grasp_depth: float = 0.003) -> VertexLabels:
    """Per-vertex group / score / direction labels of a simulated state (module docstring).

    Args:
        state: :class:`~graspsmith.cloth.types.ClothState` with key clusters.
        scores: cluster -> Algorithm 1 score S (``"up"`` mode); computed when None.
        gripper: the evaluator's gripper (default :class:`ParallelJawGripper`).
        table_z: table height [m].
        grasp_depth: fingertips this far below the vertex [m] (as the oracle).
    """
    from graspsmith.cloth.evaluate.grasp import check_grasp
    from graspsmith.cloth.evaluate.gripper import GraspPose, ParallelJawGripper
    from graspsmith.cloth.scoring import score_clusters

    asset = state.asset
    if asset.cloth_type not in GROUPS:
        raise ConfigError(f"no graspable groups for cloth type {asset.cloth_type!r}")
    g = gripper if gripper is not None else ParallelJawGripper()
    v = np.asarray(state.vertices, np.float64)
    faces = np.asarray(asset.faces, np.int64)
    if scores is None:
        scores = score_clusters(v, faces, asset.clusters, normal_mode="up").score
    nv = len(v)
    group = np.zeros(nv, np.int64)
    score = np.zeros(nv, np.float32)
    direction = np.zeros((nv, 3), np.float32)
    mask = np.zeros(nv, bool)
    tshirt = asset.cloth_type == "tshirt"
    for name, ids in asset.clusters.items():
        ids = np.asarray(ids, np.int64)
        s = float(scores.get(name, 0.0))
        for vid in ids:
            vid = int(vid)
            nb = np.unique(faces[np.any(faces == vid, axis=1)])
            inward = _inward(v, vid, ids, nb)
            side = np.cross(inward, [0.0, 0.0, 1.0])
            tip = v[vid].copy()
            tip[2] = max(tip[2] - grasp_depth, table_z)
            ok_dir = None
            for c in (inward, side):
                if check_grasp(state, GraspPose.from_axes(tip, [0.0, 0.0, -1.0], c), g, table_z).success:
                    ok_dir = c
                    break
            if ok_dir is None:
                group[vid] = 4 if tshirt else 3
                continue
            _set_feasible(group, score, direction, mask, vid, s, ok_dir, tshirt)
    return VertexLabels(group=group, score=score, direction=direction, direction_mask=mask)


def _set_feasible(group, score, direction, mask, vid: int, s: float, closing, tshirt: bool) -> None:
    """Label vertex ``vid`` feasible with score ``s`` and closing axis ``closing`` (its group
    from ``s``: module docstring)."""
    if tshirt:
        group[vid] = 1 if s >= 2 / 3 else (2 if s >= 1 / 3 else 3)
    else:
        group[vid] = 1 if s >= 2 / 3 else 2
    score[vid] = s
    direction[vid] = closing
    mask[vid] = True


def hanging_vertex_labels(state, camera_position: npt.ArrayLike, gripper=None, table_z: float = 0.0,
                          grasp_depth: float = 0.003, min_separation: float = 0.2) -> VertexLabels:
    """Per-vertex labels of a hanging state (module docstring, "Hanging labels").

    Args:
        state: :class:`~graspsmith.cloth.types.ClothState` with key clusters and
            ``info["held_vertex"]``.
        camera_position: (3,) camera centre, world frame [m].
        gripper: the evaluator's gripper (default :class:`ParallelJawGripper`).
        table_z: table height [m].
        grasp_depth: fingertips this far beyond the vertex [m].
        min_separation: feasible vertices lie at least this far from the held vertex [m].
    Raises:
        ConfigError: no valid held vertex, or a cloth type without groups.
    """
    from graspsmith.cloth.evaluate.grasp import check_grasp
    from graspsmith.cloth.evaluate.gripper import ParallelJawGripper
    from graspsmith.cloth.evaluate.hanging import edge_pose, held_vertex

    asset = state.asset
    if asset.cloth_type not in GROUPS:
        raise ConfigError(f"no graspable groups for cloth type {asset.cloth_type!r}")
    g = gripper if gripper is not None else ParallelJawGripper()
    h = held_vertex(state)
    cam = np.asarray(camera_position, np.float64).reshape(3)
    v = np.asarray(state.vertices, np.float64)
    rest = np.asarray(asset.rest_vertices, np.float64)
    free = {n: np.asarray(ids, np.int64) for n, ids in asset.clusters.items() if h not in set(np.asarray(ids).tolist())}
    dist = {n: float(np.linalg.norm(rest[ids].mean(axis=0) - rest[h])) for n, ids in free.items()}
    far = max(dist.values(), default=0.0)
    nv = len(v)
    tshirt = asset.cloth_type == "tshirt"
    infeasible = 4 if tshirt else 3
    group = np.zeros(nv, np.int64)
    score = np.zeros(nv, np.float32)
    direction = np.zeros((nv, 3), np.float32)
    mask = np.zeros(nv, bool)
    for ids in asset.clusters.values():
        group[np.asarray(ids, np.int64)] = infeasible
    for name, ids in free.items():
        s = dist[name] / far if far > 0 else 0.0
        for vid in ids.tolist():
            if np.linalg.norm(v[vid] - v[h]) < min_separation:
                continue
            pose = edge_pose(v, v[vid], grasp_depth, cam, g, table_z)
            if pose is None or not check_grasp(state, pose, g, table_z).success:
                continue
            _set_feasible(group, score, direction, mask, vid, s, pose.closing, tshirt)
    return VertexLabels(group=group, score=score, direction=direction, direction_mask=mask)


__all__ = ["FEASIBLE_GROUPS", "GROUPS", "INPUT_MODES", "N_FEATURES", "N_FEATURES_BY_MODE", "NodeGraph", "VertexLabels", "cloud_graph",
           "hanging_vertex_labels", "mesh_graph", "vertex_labels"]
