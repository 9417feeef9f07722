"""GraphSAGE grasp estimator (thesis Method 2; PyTorch Geometric ``SAGEConv``, CPU).

Network (:class:`GraspSAGE`): a linear embedding of the node features (7 on a mesh, 11 on a
point cloud: :data:`~graspsmith.cloth.estimate.graph.N_FEATURES_BY_MODE`), ``layers`` residual
``SAGEConv`` (mean aggregation) blocks with ReLU, and three per-node heads:

* ``group``: logits over ``GROUPS[cloth_type]`` (class 0 = G_none);
* ``score``: the grasp score in [0, 1] (sigmoid);
* ``direction``: the closing axis (3-vector, normalised at use; sign-free loss).

**Prediction** (:func:`predict_grasps`): node graspability = P(a feasible group) x
(1 + score) / 2, the feasible groups being those with an accepted grasp (towel G1, G2;
T-shirt G4, G5, G6; :data:`~graspsmith.cloth.estimate.graph.FEASIBLE_GROUPS`); the
best node is arm 0's target, the best node at least ``min_separation`` away horizontally is
arm 1's. Each grasp is top-down (``r_x`` = -z, the cloth lies on a table) with the jaws
closing along the predicted direction (``v`` of the Gram-Schmidt frame,
:func:`~graspsmith.cloth.estimate.frame.gram_schmidt_frame`); the fingertips sit
``grasp_depth`` below the node (never below the table).

**Model file** (``torch.save`` of plain types and tensors, read with ``weights_only=True``)::

    format = "graspsmith.cloth_gnn", format_version = 1, graspsmith_version,
    cloth_type, input_mode ("mesh" | "pointcloud"), groups, n_features, model_cfg (GNNCfg fields),
    graph_cfg (k_graph, max_nodes), train_cfg, history, state_dict,
    state_kind ("crumpled" | "hanging": the states it was trained on; absent in files made
    before hanging models existed, which read as "crumpled")

A file of another format or a newer version, or one used on another cloth type, raises
:class:`~graspsmith.errors.ModelFileError` (one line).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from graspsmith.cloth.estimate.graph import (
    FEASIBLE_GROUPS,
    GROUPS,
    INPUT_MODES,
    N_FEATURES,
    N_FEATURES_BY_MODE,
    NodeGraph,
)
from graspsmith.cloth.estimate.model_card import (
    MODEL_FORMAT_VERSION,
    card_path,
    check_card,
    read_card,
)
from graspsmith.cloth.estimate.pairing import ADJACENT_GEODESIC, ADJACENT_SIGMA, adjacent_pair
from graspsmith.cloth.evaluate.grasp import SECOND_LAYER_DISTANCE
from graspsmith.cloth.evaluate.samples import STATE_KINDS
from graspsmith.errors import ConfigError, DependencyMissingError, ModelFileError, StoreError

MODEL_FORMAT = "graspsmith.cloth_gnn"


def _torch():
    try:
        import torch
        import torch_geometric  # noqa: F401
    except ImportError as exc:
        raise DependencyMissingError(
            f"the GNN estimator needs torch and torch-geometric ({exc}); install the [cloth] extra") from exc
    return torch


@dataclass(frozen=True)
class GNNCfg:
    """Network shape.

    Attributes:
        hidden: width of every layer [-].
        layers: SAGEConv blocks [-].
        n_groups: group classes incl. G_none (4 towel, 5 T-shirt).
        n_features: node features of the input graph (7 mesh, 11 point cloud).
    """

    hidden: int = 64
    layers: int = 4
    n_groups: int = 4
    n_features: int = N_FEATURES

    def __post_init__(self) -> None:
        for name in ("hidden", "layers", "n_groups", "n_features"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise ConfigError(f"GNNCfg.{name} must be an int >= 1, got {v!r}")


def build_network(cfg: GNNCfg):
    """A :class:`GraspSAGE` torch module for ``cfg``."""
    torch = _torch()
    from torch import nn
    from torch_geometric.nn import SAGEConv

    class GraspSAGE(nn.Module):
        """Residual GraphSAGE; ``forward(x (N, F), edge_index (2, E))`` ->
        ``(group logits (N, G), score (N,), direction (N, 3))``."""

        def __init__(self) -> None:
            super().__init__()
            self.embed = nn.Linear(cfg.n_features, cfg.hidden)
            self.convs = nn.ModuleList(SAGEConv(cfg.hidden, cfg.hidden) for _ in range(cfg.layers))
            self.group = nn.Linear(cfg.hidden, cfg.n_groups)
            self.score = nn.Linear(cfg.hidden, 1)
            self.direction = nn.Linear(cfg.hidden, 3)

        def forward(self, x, edge_index):
            h = torch.relu(self.embed(x))
            for conv in self.convs:
                h = h + torch.relu(conv(h, edge_index))
            return self.group(h), torch.sigmoid(self.score(h)).squeeze(-1), self.direction(h)

    return GraspSAGE()


@dataclass(frozen=True)
class GNNEstimator:
    """A loaded model.

    Attributes:
        network: the torch module (eval mode).
        cloth_type, input_mode, groups: what it was trained for.
        graph_cfg: ``{"k_graph", "max_nodes"}`` of point-cloud graphs.
        meta: the model file's other entries (train_cfg, history, version).
        state_kind: ``"crumpled"`` (cloth lying on the table) or ``"hanging"`` (held up by
            one gripper): the states it was trained on.
    """

    network: Any
    cloth_type: str
    input_mode: str
    groups: tuple[str, ...]
    graph_cfg: dict
    meta: dict
    state_kind: str = "crumpled"


def save_model(path: str | Path, network, cfg: GNNCfg, *, cloth_type: str, input_mode: str,
               graph_cfg: dict, train_cfg: dict, history: list, state_kind: str = "crumpled") -> Path:
    """Write a model file atomically (module docstring for the content)."""
    torch = _torch()
    from graspsmith import __version__
    from graspsmith.data.atomic import atomic_path
    from graspsmith.data.integrity import sha256_file, write_checksum_file

    if input_mode not in INPUT_MODES:
        raise ConfigError(f"input_mode must be one of {INPUT_MODES}, got {input_mode!r}")
    if state_kind not in STATE_KINDS:
        raise ConfigError(f"state_kind must be one of {STATE_KINDS}, got {state_kind!r}")
    if cfg.n_features != N_FEATURES_BY_MODE[input_mode]:
        raise ConfigError(f"GNNCfg.n_features is {cfg.n_features}; {input_mode} graphs have "
                          f"{N_FEATURES_BY_MODE[input_mode]} node features")
    path = Path(path)
    blob = {
        "format": MODEL_FORMAT, "format_version": MODEL_FORMAT_VERSION,
        "graspsmith_version": __version__, "cloth_type": cloth_type, "input_mode": input_mode,
        "groups": list(GROUPS[cloth_type]), "n_features": cfg.n_features,
        "model_cfg": asdict(cfg), "graph_cfg": dict(graph_cfg),
        "train_cfg": dict(train_cfg), "history": list(history), "state_kind": state_kind,
        "state_dict": {k: v.detach().cpu() for k, v in network.state_dict().items()},
    }
    with atomic_path(path) as tmp:
        torch.save(blob, tmp)
        write_checksum_file(path, sha256_file(tmp))
    return path


def load_model(path: str | Path, cloth_type: str | None = None, *,
               trust_unverified: bool = False) -> GNNEstimator:
    """Read a model file (bytes verified first by ``verify_stored_file``; ``trust_unverified``
    accepts one with no checksum, made by another tool).

    Args:
        path: the file (``cloth train --out DIR`` writes ``DIR/model.pt``).
        cloth_type: refuse a model trained for another cloth type (None: any).
    Raises:
        ModelFileError: missing, damaged, not a model, another format version, another cloth type.
    """
    from graspsmith.data.integrity import verify_stored_file

    torch = _torch()
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"{path}: no such model file")
    try:
        if card_path(path).is_file():  # a shipped model: its card holds the SHA-256
            check_card(path, read_card(path))
        else:
            verify_stored_file(path, trust_unverified=trust_unverified)
    except StoreError as exc:
        raise ModelFileError(f"model refused: {exc}") from exc
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many kinds for a foreign / damaged file
        raise ModelFileError(f"{path}: not a readable graspsmith GNN model "
                             f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]})") from exc
    if not isinstance(blob, dict) or blob.get("format") != MODEL_FORMAT:
        raise ModelFileError(f"{path}: not a graspsmith GNN model (format "
                             f"{blob.get('format') if isinstance(blob, dict) else type(blob).__name__!r})")
    ver = blob.get("format_version")
    if ver != MODEL_FORMAT_VERSION:
        raise ModelFileError(f"{path}: model format version {ver!r}, this graspsmith reads "
                             f"version {MODEL_FORMAT_VERSION}; retrain with `graspsmith cloth train`")
    ct = blob.get("cloth_type")
    if cloth_type is not None and ct != cloth_type:
        raise ModelFileError(f"{path}: model was trained for cloth type {ct!r}, not {cloth_type!r}")
    if blob.get("input_mode") not in INPUT_MODES:
        raise ModelFileError(f"{path}: unknown input mode {blob.get('input_mode')!r}")
    kind = blob.get("state_kind", "crumpled")
    if kind not in STATE_KINDS:
        raise ModelFileError(f"{path}: unknown state kind {kind!r} (one of {STATE_KINDS})")
    want = N_FEATURES_BY_MODE[blob["input_mode"]]
    if blob.get("n_features") != want:
        raise ModelFileError(f"{path}: model expects {blob.get('n_features')!r} node features, this "
                             f"graspsmith builds {want} for {blob['input_mode']} graphs; retrain with "
                             f"`graspsmith cloth train`")
    try:
        cfg = GNNCfg(**{"n_features": want, **blob["model_cfg"]})
        net = build_network(cfg)
        net.load_state_dict(blob["state_dict"])
    except (KeyError, TypeError, RuntimeError, ConfigError) as exc:
        raise ModelFileError(f"{path}: damaged model ({type(exc).__name__}: "
                             f"{' '.join(str(exc).split())[:200]})") from exc
    _zero_subnormal(net)
    net.eval()
    meta = {k: blob[k] for k in ("graspsmith_version", "train_cfg", "history", "model_cfg") if k in blob}
    return GNNEstimator(network=net, cloth_type=str(ct), input_mode=str(blob["input_mode"]),
                        groups=tuple(blob["groups"]), graph_cfg=dict(blob["graph_cfg"]), meta=meta,
                        state_kind=str(kind))


def _zero_subnormal(net) -> None:
    """Set the network's subnormal float weights to 0, in place.

    Weight decay leaves weights below float32's smallest normal number (1.2e-38). x86 CPUs
    compute with such values many times slower. The trained towel models ran 7-8x slower
    than untrained ones of the same shape (mesh 25 against 3 ms per graph), with outputs
    bitwise the same once they are zeroed.
    """
    torch = _torch()
    with torch.no_grad():
        for v in net.state_dict().values():
            if v.is_floating_point():
                v[v.abs() < torch.finfo(v.dtype).tiny] = 0.0


def mean_adjacency(edge_index: np.ndarray, n: int):
    """The graph as the sparse operand of ``SAGEConv``'s mean aggregation.

    A (N, N) torch CSR tensor ``A_t`` with ``A_t[i, j] = 1`` for each edge j -> i (row: the
    target, columns ascending), so that ``SAGEConv(x, A_t)`` averages over the incoming
    neighbours with one sparse-dense product instead of a gather and a scatter: the same
    numbers (bit for bit on the graphs of :mod:`~graspsmith.cloth.estimate.graph`, whose
    edges reach each node in ascending source order; tested to float tolerance), ~3x faster
    on a 2,048-node graph (``benchmarks/bench_cloth_gnn.py``).

    Args:
        edge_index: (2, E) int64 directed edges (source, target).
        n: number of nodes.
    """
    import warnings

    torch = _torch()
    src, dst = np.asarray(edge_index, np.int64)
    order = np.argsort(dst * n + src, kind="stable")  # by target, then source
    crow = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(dst, minlength=n), out=crow[1:])
    with warnings.catch_warnings():  # torch: "Sparse CSR tensor support is in beta state"
        warnings.filterwarnings("ignore", message="Sparse CSR tensor support")
        return torch.sparse_csr_tensor(torch.from_numpy(crow), torch.from_numpy(src[order]),
                                       torch.ones(len(order), dtype=torch.float32),
                                       size=(n, n), check_invariants=False)


def run_network(est: GNNEstimator, graph: NodeGraph) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-node outputs: group probabilities (N, G), score (N,), unit direction (N, 3).

    Inference only (``torch.inference_mode``), the graph as a sparse mean-aggregation
    matrix (:func:`mean_adjacency`); uses torch's current number of threads.
    """
    torch = _torch()
    with torch.inference_mode():
        x = torch.from_numpy(np.ascontiguousarray(graph.features, np.float32))
        adj = mean_adjacency(graph.edge_index, len(x))
        logits, score, d = est.network(x, adj)
        prob = torch.softmax(logits, dim=-1).numpy()
        d = torch.nn.functional.normalize(d, dim=-1).numpy()
    return prob, score.numpy(), d


def graph_for(est: GNNEstimator, state=None, point_cloud=None, table_z: float = 0.0) -> NodeGraph:
    """The input graph of ``est``'s mode: the mesh of ``state`` or the ``point_cloud``."""
    from graspsmith.cloth.estimate.graph import cloud_graph, mesh_graph

    if est.input_mode == "mesh":
        if state is None:
            raise ConfigError("a mesh-mode GNN needs the cloth state")
        return mesh_graph(state.vertices, state.asset.faces, table_z)
    if point_cloud is None:
        raise ConfigError("a point-cloud GNN needs the sample's point cloud")
    return cloud_graph(point_cloud.points, point_cloud.vertex_index, point_cloud.camera.position,
                       k_graph=int(est.graph_cfg.get("k_graph", 8)),
                       max_nodes=int(est.graph_cfg.get("max_nodes", 2048)), table_z=table_z)


@dataclass(frozen=True)
class GNNGrasp:
    """Result of :func:`predict_grasps`.

    Attributes:
        poses: two gripper poses (world frame).
        target_vertices: (2,) int mesh vertex of each grasped node (-1 unknown).
        nodes: (2,) int node index of each grasp.
        labels: predicted group name of each grasped node.
        graspability: (N,) float per-node P(feasible group) x (1 + score) / 2.
        positions: (N, 3) float the graph's node positions, world frame [m].
    """

    poses: tuple
    target_vertices: np.ndarray
    nodes: np.ndarray
    labels: tuple[str, str]
    graspability: np.ndarray
    positions: np.ndarray


def _pose_at(g: NodeGraph, i: int, v: np.ndarray, table_z: float, grasp_depth: float):
    from graspsmith.cloth.estimate.frame import gram_schmidt_frame, pose_from_thesis_frame

    v = np.asarray(v, np.float64).copy()
    v[2] = 0.0
    if np.linalg.norm(v) < 1e-6:
        v = np.array([1.0, 0.0, 0.0])
    tip = g.positions[i].copy()
    tip[2] = max(tip[2] - grasp_depth, table_z)
    return pose_from_thesis_frame(tip, gram_schmidt_frame([0.0, 0.0, -1.0], v))


PAIR_RULES: tuple[str, ...] = ("separation", "adjacent")
#: Default ``screen_top`` per input mode (``benchmarks/cloth_screen_top.py``, 40 held-out
#: large towels). Mesh model, adjacent pairing: with 30 nodes both grasps pass the checker in
#: 88 % of the states, with 100 in 100 % (113 -> 354 CPU ms per prediction). Point-cloud
#: model: 97 % with either (39 -> 82 ms), so it keeps 30.
SCREEN_TOP: dict[str, int] = {"mesh": 100, "pointcloud": 30}


def graspability(est: GNNEstimator, prob: np.ndarray, score: np.ndarray) -> np.ndarray:
    """(N,) node graspability: P(a feasible group) x (1 + score) / 2 (module docstring),
    from :func:`run_network`'s group probabilities (N, G) and scores (N,)."""
    feas = [i for i, name in enumerate(est.groups) if name in FEASIBLE_GROUPS]
    return prob[:, feas].sum(axis=1) * (1.0 + score) / 2.0


def node_poses(g: NodeGraph, i: int, direction: np.ndarray, table_z: float = 0.0,
               grasp_depth: float = 0.003) -> tuple:
    """The two top-down grasps a screen tries at node ``i``: jaws closing along the predicted
    ``direction`` (3,), then along the horizontal axis perpendicular to it."""
    return tuple(_pose_at(g, i, v, table_z, grasp_depth)
                 for v in (direction, np.cross([0.0, 0.0, 1.0], direction)))


def _screen(est: GNNEstimator, state, point_cloud, gripper, table_z: float):
    """(pose, vertex) -> bool: the screen of ``predict_grasps`` on the model's own input."""
    if est.input_mode == "mesh":
        from graspsmith.cloth.evaluate.grasp import check_grasp, holds_one_layer

        def mesh_passes(pose, vertex: int) -> bool:  # accepted, and one layer held
            c = check_grasp(state, pose, gripper, table_z)
            return c.success and holds_one_layer(state, c.captured, vertex)

        return mesh_passes
    from graspsmith.cloth.estimate.free_space import DepthView, camera_screen, swept_samples

    view, samples = DepthView.from_cloud(point_cloud), swept_samples(gripper)
    return lambda pose, vertex: camera_screen(view, pose, gripper, table_z, samples) == ""


def predict_grasps(est: GNNEstimator, state=None, point_cloud=None, table_z: float = 0.0,
                   min_separation: float = 0.2, grasp_depth: float = 0.003,
                   screen_gripper=None, screen_top: int | None = None,
                   pair: str = "separation", key_nms: float | None = None) -> GNNGrasp:
    """Two grasp poses from a model (module docstring).

    Args:
        est: the model.
        state: the cloth state (mesh mode: its mesh is the input; always: cloth-type check).
        point_cloud: the sample's point cloud (point-cloud mode input).
        table_z: table height [m].
        min_separation: horizontal distance between the two grasps [m].
        grasp_depth: fingertips this far below the node [m].
        screen_gripper: a :class:`ParallelJawGripper` to make the choice collision-aware on
            the model's own input: the ``screen_top`` best nodes are tried, each with the
            predicted closing axis and the axis perpendicular to it, and only grasps that pass
            are candidates (none passes: the unscreened choice). A mesh model screens with
            the grasp checker on its input mesh, and refuses a grasp that would also hold
            another layer (:data:`SECOND_LAYER_DISTANCE`); a point-cloud model with
            :func:`~graspsmith.cloth.estimate.free_space.camera_screen` on the camera's depth
            (camera only). None: the plain estimator.
        screen_top: nodes considered by screening and pairing (None:
            :data:`SCREEN_TOP` of the model's input mode).
        pair: ``"separation"``: arm 0 the best node, arm 1 the best node at least
            ``min_separation`` away; ``"adjacent"``: arm 0 on a key cluster,
            arm 1 on one at a distance along the mesh in :data:`ADJACENT_GEODESIC` (towels:
            two corners sharing an edge, since pulling them apart opens the towel and a
            diagonal pair does not; T-shirt: the two shoulders or the two hem corners), or
            as near it as an accepted grasp gets (:func:`~graspsmith.cloth.estimate.pairing.adjacent_pair`), among the
            ``screen_top`` best nodes; else as ``"separation"``. A point-cloud model
            (camera only) measures straight distances between its nodes and keeps only
            the band's upper end (:mod:`~graspsmith.cloth.estimate.pairing`).
        key_nms: adjacent pairing only: pair on the key calls left by non-maximum
            suppression within this radius [m] (along the mesh for a mesh model, straight
            for a point-cloud one), at most as many as the cloth type
            has key clusters (4 towel, 6 T-shirt; the rule ``topk`` of
            ``benchmarks/cloth_key_precision.py`` with 0.1 m,
            :func:`~graspsmith.cloth.estimate.key_calls.suppress_calls`); None: on every
            node with ``key > 0.5``.
    Raises:
        ModelFileError: the state is of another cloth type than the model's.
        ConfigError: adjacent pairing of a mesh-mode model without the state, ``key_nms``
            without adjacent pairing or negative, mesh screening without the state.
        EstimateInputError and friends: unusable mesh / cloud.
    """
    if state is not None and state.asset.cloth_type != est.cloth_type:
        raise ModelFileError(f"model was trained for cloth type {est.cloth_type!r}, the sample is "
                             f"{state.asset.cloth_type!r}")
    if pair not in PAIR_RULES:
        raise ConfigError(f"pair must be one of {PAIR_RULES}, got {pair!r}")
    if pair == "adjacent" and est.input_mode == "mesh" and state is None:
        raise ConfigError("adjacent pairing of a mesh-mode model needs the cloth state")
    if key_nms is not None and (pair != "adjacent" or not key_nms >= 0):
        raise ConfigError(f"key_nms needs pair='adjacent' and a radius >= 0 [m], got "
                          f"key_nms={key_nms!r} with pair={pair!r}")
    if screen_gripper is not None and est.input_mode == "mesh" and state is None:
        raise ConfigError("collision screening of a mesh-mode model needs the cloth state")
    if screen_top is None:
        screen_top = SCREEN_TOP[est.input_mode]
    if int(screen_top) < 1:
        raise ConfigError(f"screen_top must be >= 1, got {screen_top!r}")
    g = graph_for(est, state, point_cloud, table_z)
    prob, score, d = run_network(est, g)
    gr = graspability(est, prob, score)

    def best_far(i0: int, among: np.ndarray | None = None) -> int:
        idx = np.arange(len(gr)) if among is None else among
        dist = np.linalg.norm(g.positions[idx, :2] - g.positions[i0, :2], axis=1)
        far = idx[dist >= min_separation]
        return int(far[np.argmax(gr[far])]) if len(far) else int(idx[np.argmax(dist)])

    a = int(np.argmax(gr))
    nodes = [a, best_far(a)]
    poses = [_pose_at(g, i, d[i], table_z, grasp_depth) for i in nodes]
    order = [int(i) for i in np.argsort(-gr, kind="stable")[:screen_top]]
    cands: list[tuple[int, object]] = []  # (node, pose) of the pairing / screening choice
    if screen_gripper is None and pair == "adjacent":
        cands = [(i, _pose_at(g, i, d[i], table_z, grasp_depth)) for i in order]
    if screen_gripper is not None:
        passes = _screen(est, state, point_cloud, screen_gripper, table_z)
        cands = []
        for i in order:
            for pose in node_poses(g, i, d[i], table_z, grasp_depth):
                if passes(pose, int(g.vertex_ids[i])):
                    cands.append((i, pose))
                    break
        if cands:  # the best accepted node, then the best accepted one far enough from it
            i0, p0 = cands[0]
            rest = [(i, p) for i, p in cands[1:]
                    if np.linalg.norm(g.positions[i, :2] - g.positions[i0, :2]) >= min_separation]
            if rest:
                nodes, poses = [i0, rest[0][0]], [p0, rest[0][1]]
            else:  # arm 1: the best node far enough from arm 0, unscreened
                i1 = best_far(i0)
                nodes, poses = [i0, i1], [p0, _pose_at(g, i1, d[i1], table_z, grasp_depth)]
    band = ADJACENT_GEODESIC.get(est.cloth_type)
    if pair == "adjacent" and band is not None and len(cands) >= 2:
        key = 1.0 - prob[:, est.groups.index("G_none")]  # (N,) P(key-cluster node)
        on_mesh = state if est.input_mode == "mesh" else None  # None: camera only
        calls = None
        if key_nms is not None:
            from graspsmith.cloth.assets import cluster_key_points
            from graspsmith.cloth.estimate.key_calls import (
                call_distances,
                key_calls,
                suppress_calls,
            )

            c = key_calls(key)
            calls = suppress_calls(key, c, call_distances(g, c, on_mesh), key_nms,
                                   top_k=len(cluster_key_points(est.cloth_type)))
        ab = adjacent_pair(on_mesh, g, cands, gr, key, band, min_separation, calls=calls)
        if ab is not None:
            ia, ib = ab
            nodes, poses = [int(cands[ia][0]), int(cands[ib][0])], [cands[ia][1], cands[ib][1]]
    labels = tuple(est.groups[int(np.argmax(prob[i, 1:])) + 1] for i in nodes)
    return GNNGrasp(poses=(poses[0], poses[1]), target_vertices=g.vertex_ids[nodes].copy(),
                    nodes=np.array(nodes), labels=(labels[0], labels[1]), graspability=gr,
                    positions=g.positions)


__all__ = [
    "ADJACENT_GEODESIC",
    "ADJACENT_SIGMA",
    "MODEL_FORMAT",
    "MODEL_FORMAT_VERSION",
    "PAIR_RULES",
    "SCREEN_TOP",
    "SECOND_LAYER_DISTANCE",
    "GNNCfg",
    "GNNEstimator",
    "GNNGrasp",
    "build_network",
    "graph_for",
    "graspability",
    "load_model",
    "mean_adjacency",
    "node_poses",
    "predict_grasps",
    "run_network",
    "save_model",
]
