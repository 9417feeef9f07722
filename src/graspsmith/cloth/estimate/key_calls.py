"""Key-vertex calls of a GNN and how well they match the key clusters.

A GNN node is *called key* when the network gives it ``P(not G_none) > threshold``
(:func:`key_probability`; the adjacent pairing of
:func:`~graspsmith.cloth.estimate.pairing.adjacent_pair` uses ``threshold = 0.5``). Against
the simulator's key clusters (towel corners, T-shirt shoulders, hem corners, sleeve ends):

* **precision**: the fraction of the calls whose mesh vertex lies in a key cluster;
* **recall**: the fraction of the key clusters with at least one call in them (also over
  the clusters the graph holds at all: a camera graph holds only what the camera saw).

A sharper rule (:func:`suppress_calls`): greedy non-maximum suppression, best call first,
dropping every call within ``radius`` of a call already kept (along the mesh for mesh
graphs, straight for camera graphs, :func:`call_distances`), optionally keeping at most
``top_k``. A key cluster is a 5 cm disc, so a radius of a few cm leaves about one call per
cluster and drops the scattered false calls near a true one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspsmith.errors import ConfigError, ShapeError

#: The threshold of a key call in the adjacent pairing.
KEY_THRESHOLD = 0.5


def key_probability(groups: tuple[str, ...], prob: np.ndarray) -> np.ndarray:
    """(N,) P(a key-cluster group) = 1 - P(G_none) from the network's group probabilities
    ``prob`` (N, G) over ``groups`` (class names, ``"G_none"`` among them)."""
    p = np.asarray(prob, np.float64)
    if p.ndim != 2 or p.shape[1] != len(groups):
        raise ShapeError(f"prob must be (N, {len(groups)}), got shape {p.shape}")
    return 1.0 - p[:, list(groups).index("G_none")]


def key_calls(key: np.ndarray, threshold: float = KEY_THRESHOLD) -> np.ndarray:
    """Nodes called key (``key > threshold``), best first: (C,) int64 node indices."""
    k = np.asarray(key, np.float64).reshape(-1)
    if not (0.0 <= threshold < 1.0):
        raise ConfigError(f"key threshold must be in [0, 1), got {threshold!r}")
    idx = np.flatnonzero(k > threshold)
    return idx[np.argsort(-k[idx], kind="stable")].astype(np.int64)


def suppress_calls(key: np.ndarray, calls: np.ndarray, dist: np.ndarray, radius: float,
                   top_k: int | None = None) -> np.ndarray:
    """Greedy non-maximum suppression of key calls (module docstring).

    Args:
        key: (N,) key probability per node.
        calls: (C,) node indices called key.
        dist: (C, C) distances between the calls [m] (:func:`call_distances`).
        radius: a call within this distance of a kept, better one is dropped [m] (>= 0).
        top_k: keep at most this many (None: no limit).
    Returns:
        (M,) int64 kept node indices, best first (M <= C).
    """
    calls = np.asarray(calls, np.int64).reshape(-1)
    d = np.asarray(dist, np.float64)
    if d.shape != (len(calls), len(calls)):
        raise ShapeError(f"dist must be ({len(calls)}, {len(calls)}), got shape {d.shape}")
    if not radius >= 0:
        raise ConfigError(f"suppression radius must be >= 0 [m], got {radius!r}")
    if top_k is not None and int(top_k) < 1:
        raise ConfigError(f"top_k must be >= 1 or None, got {top_k!r}")
    order = np.argsort(-np.asarray(key, np.float64)[calls], kind="stable")
    kept: list[int] = []
    for j in order:
        if all(d[j, i] > radius for i in kept):
            kept.append(int(j))
            if top_k is not None and len(kept) >= top_k:
                break
    return calls[np.array(kept, np.int64)] if kept else np.zeros(0, np.int64)


def call_distances(graph, calls: np.ndarray, state=None) -> np.ndarray:
    """(C, C) distances between called nodes [m]: along the deformed mesh when ``state`` is
    given (mesh graphs: :func:`~graspsmith.cloth.estimate.pairing.mesh_geodesics`), else
    straight between the node positions (camera graphs)."""
    calls = np.asarray(calls, np.int64).reshape(-1)
    if len(calls) == 0:
        return np.zeros((0, 0))
    if state is not None:
        from graspsmith.cloth.estimate.pairing import mesh_geodesics

        vid = graph.vertex_ids[calls]
        return mesh_geodesics(state, vid)[:, vid]
    p = np.asarray(graph.positions, np.float64)[calls]
    return np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)


@dataclass(frozen=True)
class KeyCallStats:
    """Key calls of one state against its key clusters (module docstring).

    Attributes:
        n_calls: nodes called key.
        n_true: calls whose mesh vertex lies in a key cluster.
        precision: ``n_true / n_calls`` (NaN with no call).
        clusters_hit: names of the clusters with at least one call.
        n_clusters: key clusters of the cloth.
        recall: ``len(clusters_hit) / n_clusters``.
        n_clusters_seen: clusters with at least one node in the graph.
        recall_seen: ``len(clusters_hit) / n_clusters_seen`` (NaN when none is seen).
    """

    n_calls: int
    n_true: int
    precision: float
    clusters_hit: tuple[str, ...]
    n_clusters: int
    recall: float
    n_clusters_seen: int
    recall_seen: float


def key_call_stats(called_vertices: np.ndarray, clusters: dict[str, np.ndarray],
                   graph_vertices: np.ndarray | None = None) -> KeyCallStats:
    """Precision and recall of key calls (module docstring).

    Args:
        called_vertices: (C,) int mesh vertex of each called node (a vertex called through
            two nodes counts twice; -1: unknown, never in a cluster).
        clusters: cluster name -> (k,) int vertex ids.
        graph_vertices: (N,) int mesh vertex of every graph node, for the clusters seen
            (None: every cluster counts as seen).
    """
    cv = np.asarray(called_vertices, np.int64).reshape(-1)
    if not clusters:
        raise ConfigError("key_call_stats needs at least one key cluster")
    member = {name: np.asarray(ids, np.int64).reshape(-1) for name, ids in clusters.items()}
    allc = np.concatenate(list(member.values()))
    n_true = int(np.isin(cv, allc).sum())
    hit = tuple(n for n, ids in member.items() if np.isin(ids, cv).any())
    if graph_vertices is None:
        seen = len(member)
    else:
        gv = np.asarray(graph_vertices, np.int64).reshape(-1)
        seen = sum(bool(np.isin(ids, gv).any()) for ids in member.values())
    return KeyCallStats(
        n_calls=len(cv), n_true=n_true, precision=n_true / len(cv) if len(cv) else float("nan"),
        clusters_hit=hit, n_clusters=len(member), recall=len(hit) / len(member),
        n_clusters_seen=seen, recall_seen=len(hit) / seen if seen else float("nan"),
    )


__all__ = ["KEY_THRESHOLD", "KeyCallStats", "call_distances", "key_call_stats", "key_calls",
           "key_probability", "suppress_calls"]
