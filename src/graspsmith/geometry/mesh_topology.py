"""Adjacency and normals of a triangle mesh (numpy), as the exact signed distance needs them."""

from __future__ import annotations

import numpy as np

from graspsmith.tolerances import tol


def edge_neighbours(f: np.ndarray) -> np.ndarray:
    """(F, 3) int64: the face across local edge (v0 v1), (v1 v2), (v2 v0) of each face; the
    face itself where that edge is a boundary or non-manifold edge."""
    n_f = len(f)
    e = np.stack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=1).reshape(-1, 2)
    key = np.sort(e, axis=1)
    _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    out = np.repeat(np.arange(n_f, dtype=np.int64), 3)
    order = np.argsort(inv, kind="stable")
    sorted_inv = inv[order]
    starts = np.searchsorted(sorted_inv, np.arange(len(counts)))
    pair = counts == 2
    first = order[starts[pair]]
    second = order[starts[pair] + 1]
    out[first] = second // 3
    out[second] = first // 3
    return out.reshape(n_f, 3)


def vertex_sharing_faces(f: np.ndarray, n_vertices: int) -> np.ndarray:
    """(F, K) int64: for each face, itself (column 0) and every face sharing a vertex with it,
    padded by repeating the face itself."""
    import scipy.sparse as sp

    n_f = len(f)
    inc = sp.csr_matrix(
        (np.ones(3 * n_f, dtype=np.int32), (np.repeat(np.arange(n_f), 3), f.reshape(-1))),
        shape=(n_f, n_vertices),
    )
    adj = (inc @ inc.T).tocsr()
    counts = np.diff(adj.indptr)
    k = int(counts.max())
    out = np.repeat(np.arange(n_f, dtype=np.int64)[:, None], k + 1, axis=1)
    rows = np.repeat(np.arange(n_f), counts)
    cols = np.arange(len(adj.indices)) - np.repeat(adj.indptr[:-1], counts) + 1
    out[rows, cols] = adj.indices
    return out


def angle_weighted_vertex_normals(v: np.ndarray, f: np.ndarray, fn: np.ndarray) -> np.ndarray:
    """(V, 3) unit vertex normals, each face normal weighted by its corner angle."""
    tri = v[f]
    acc = np.zeros_like(v)
    for k in range(3):
        e1 = tri[:, (k + 1) % 3] - tri[:, k]
        e2 = tri[:, (k + 2) % 3] - tri[:, k]
        cosang = np.einsum("ij,ij->i", e1, e2) / np.maximum(
            np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1), tol.div_guard
        )
        ang = np.arccos(np.clip(cosang, -1.0, 1.0))
        np.add.at(acc, f[:, k], fn * ang[:, None])
    return acc / np.maximum(np.linalg.norm(acc, axis=1, keepdims=True), tol.div_guard)


__all__ = ["angle_weighted_vertex_normals", "edge_neighbours", "vertex_sharing_faces"]
