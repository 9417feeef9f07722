"""Pairing the two grasps of a GNN by key clusters that open the cloth
(``predict_grasps(pair="adjacent")``, :mod:`~graspsmith.cloth.estimate.gnn`).

A mesh-mode model measures distances along the deformed mesh (:func:`mesh_geodesics`). A
point-cloud model sees no mesh; it measures straight distances between its graph's nodes
(camera only), and since a straight distance is never longer than the distance along the
cloth, it keeps only the band's upper end: a pair of key calls farther apart than that
cannot share an edge (a towel's diagonal, 0.99 m when spread), a nearer one may.
"""

from __future__ import annotations

import numpy as np

from graspsmith.cloth.estimate.graph import NodeGraph

#: Geodesic distance band [m] along the mesh of two key clusters that open the cloth when
#: held apart, for ``pair="adjacent"``. Towels: two corners that share an edge (0.7 m on a
#: towel, 0.7 or 1.0 m on the large towel; a diagonal is 0.99 / 1.22 m). T-shirt: the two
#: shoulders or the two hem corners (:data:`~graspsmith.cloth.methods.oracle.STRETCH_PAIRS`).
#: On the flat T-shirt's mesh their vertices lie 0.34-0.52 and 0.41-0.52 m apart; a shoulder
#: and its own sleeve end 0.28-0.43 m, a shoulder and its own hem corner 0.61 m or more, a hem
#: corner and its own sleeve end 0.59 m or more. So the band starts above the sleeve and
#: ends below the rest: every hem-corner vertex and 7 of the 9 of each shoulder have a
#: partner vertex in it. Measured on 103 held-out T-shirts it changes nothing (coverage 0.62
#: with the screen, paired so or not): the T-shirt model calls a median of 258 vertices key,
#: 80 % of them outside every key cluster (``docs/results.md``).
ADJACENT_GEODESIC: dict[str, tuple[float, float]] = {
    "towel": (0.45, 0.85),
    "towel_large": (0.45, 1.1),
    "tshirt": (0.44, 0.58),
}


def mesh_geodesics(state, sources: np.ndarray) -> np.ndarray:
    """(S, V) shortest-path lengths [m] over the deformed mesh's edges from ``sources``
    (cloth barely stretches, so they approximate distances in the flat cloth)."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import dijkstra

    from graspsmith.cloth.assets import mesh_edges

    v = np.asarray(state.vertices, np.float64)
    e = mesh_edges(np.asarray(state.asset.faces, np.int64))
    w = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
    A = sp.coo_matrix((w, (e[:, 0], e[:, 1])), shape=(len(v), len(v))).tocsr()
    return dijkstra(A, directed=False, indices=sources)


#: Length scale [m] of "near the adjacent corner" in :func:`adjacent_pair`.
ADJACENT_SIGMA = 0.05


def adjacent_pair(state, g: NodeGraph, cands: list, gr: np.ndarray, key: np.ndarray,
                   band: tuple[float, float], min_separation: float,
                   calls: np.ndarray | None = None) -> tuple[int, int] | None:
    """Indices into ``cands`` of the pair for ``pair="adjacent"``, or None.

    Arm ``a`` should hold a corner and arm ``b`` a corner that shares an edge with it (T-shirt:
    a shoulder and the other shoulder, or a hem corner and the other one), or, when
    that corner has no accepted grasp (occluded, or under another layer), the accepted node
    nearest to it. So over ordered candidate pairs at least ``min_separation`` apart this
    maximises ``gr[a] + A(a, b)`` with ``A(a, b) = max_c key[c] exp(-geo(b, c) / sigma)``
    over the vertices ``c`` the network calls key-cluster vertices (``calls``; None: every
    node with ``key > 0.5``, occluded ones included; a sharper set:
    :func:`~graspsmith.cloth.estimate.key_calls.suppress_calls`) whose geodesic from ``a``
    lies in ``band``; ``geo`` is the distance along
    the deformed mesh, ``sigma`` :data:`ADJACENT_SIGMA`. ``A`` is 1 when ``b`` is on such a
    corner and falls off as it lies farther from it. None when no key vertex is in ``band``
    of any candidate. ``state`` None (a point-cloud graph, camera only): ``geo`` is the
    straight distance between the graph's nodes and the band is ``(0, band[1])`` (module
    docstring).
    """
    ids = np.array([i for i, _ in cands])
    kv = np.flatnonzero(key > 0.5) if calls is None else np.asarray(calls, np.int64)
    if len(kv) == 0:
        return None
    if state is not None:  # a mesh graph: node = vertex
        gk = mesh_geodesics(state, g.vertex_ids[ids])[:, g.vertex_ids[kv]]  # (C, K)
    else:
        p = np.asarray(g.positions, np.float64)
        gk = np.linalg.norm(p[ids, None, :] - p[None, kv, :], axis=-1)  # (C, K)
        band = (0.0, float(band[1]))
    in_band = (gk >= band[0]) & (gk <= band[1])  # key vertex k is adjacent-corner-like for a
    near = key[kv][None, :] * np.exp(-gk / ADJACENT_SIGMA)  # (C, K): b near key vertex k
    # A[a, b] = max_k in_band[a, k] * near[b, k]
    A = np.max(np.where(in_band[:, None, :], near[None, :, :], 0.0), axis=2)  # (C, C)
    hd = np.linalg.norm(g.positions[ids, None, :2] - g.positions[None, ids, :2], axis=-1)
    ok = (hd >= min_separation) & (A > 0.0)  # A > 0: some key vertex is in a's band
    if not ok.any():
        return None
    tot = np.where(ok, gr[ids][:, None] + A, -np.inf)
    ia, ib = np.unravel_index(int(np.argmax(tot)), tot.shape)
    return int(ia), int(ib)


__all__ = ["ADJACENT_GEODESIC", "ADJACENT_SIGMA", "adjacent_pair", "mesh_geodesics"]
