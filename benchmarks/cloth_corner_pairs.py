"""Does anything the camera sees tell two towel corners that share an edge from a diagonal pair?

    python benchmarks/cloth_corner_pairs.py --data runs/heldout_towel [--max-edge 0.015]

For every sample, each key cluster (towel corner) that the sample's depth camera saw is
represented by its first cloud point; for every pair of seen corners the script measures two
camera-only cues and prints how well each separates adjacent pairs (the cloth type's
:data:`~graspsmith.cloth.methods.oracle.STRETCH_PAIRS`) from the others:

* the **surface geodesic**: the shortest path over the cloud's 10-nearest-neighbour graph,
  edges no longer than ``--max-edge`` (a path within one visible sheet is a path in the
  cloth, so it bounds the cloth geodesic from above unless it jumps between touching layers);
* the **horizontal distance** between the two points.

Separation is the ROC AUC (0.5: no information; the fraction of adjacent pairs among all
seen pairs is the base rate a pairing rule has to beat). The cloud's ``vertex_index``
(simulator labels) is used only to know which points are corners, never as a cue.
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np


def _auc(pos: np.ndarray, neg: np.ndarray) -> float:
    """P(a random positive scores above a random negative), ties counted half."""
    from scipy.stats import mannwhitneyu

    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    return float(mannwhitneyu(pos, neg).statistic / (len(pos) * len(neg)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="a cloth simulate output directory")
    ap.add_argument("--max-edge", type=float, default=0.015, help="longest graph edge [m]")
    ap.add_argument("--max-points", type=int, default=4096, help="seeded subset of the cloud")
    args = ap.parse_args()

    import scipy.sparse as sp
    from scipy.sparse.csgraph import dijkstra
    from scipy.spatial import cKDTree

    from graspsmith.cloth.evaluate.samples import iter_samples
    from graspsmith.cloth.methods import STRETCH_PAIRS

    k = 10
    adj, geo, hor = [], [], []
    n_states = 0
    for s in iter_samples(args.data):
        if s.state is None or s.point_cloud is None:
            continue
        p = np.asarray(s.point_cloud.points, np.float64)
        vid = np.asarray(s.point_cloud.vertex_index, np.int64)
        if len(p) <= k:
            continue
        if len(p) > args.max_points:
            keep = np.sort(np.random.default_rng(0).choice(len(p), args.max_points, replace=False))
            p, vid = p[keep], vid[keep]
        d, nn = cKDTree(p).query(p, k + 1)
        src, dst, w = np.repeat(np.arange(len(p)), k), nn[:, 1:].ravel(), d[:, 1:].ravel()
        ok = w <= args.max_edge
        graph = sp.coo_matrix((w[ok], (src[ok], dst[ok])), shape=(len(p), len(p))).tocsr()
        rep = {}
        for name, ids in s.state.asset.clusters.items():
            hit = np.flatnonzero(np.isin(vid, np.asarray(ids)))
            if len(hit):
                rep[name] = int(hit[0])
        names = sorted(rep)
        if len(names) < 2:
            continue
        n_states += 1
        pairs = {frozenset(q) for q in STRETCH_PAIRS.get(s.state.asset.cloth_type, ())}
        dist = dijkstra(graph, directed=False, indices=[rep[n] for n in names])
        for (i, a), (_, b) in itertools.combinations(enumerate(names), 2):
            adj.append(frozenset((a, b)) in pairs)
            geo.append(dist[i, rep[b]])
            hor.append(float(np.linalg.norm(p[rep[a], :2] - p[rep[b], :2])))
    a, g, h = np.array(adj, bool), np.array(geo), np.array(hor)
    if len(a) == 0:
        raise SystemExit(f"no sample in {args.data} shows two corners")
    fin = np.isfinite(g)
    print(f"{args.data}: {n_states} states with two or more seen corners, {len(a)} pairs, "
          f"{a.mean():.2f} of them adjacent (the base rate)")
    print("| cue | adjacent pairs: median | other pairs: median | ROC AUC (shorter = adjacent) |")
    print("|---|---|---|---|")
    print(f"| surface geodesic, connected pairs only ({fin.sum()} of {len(a)}) | "
          f"{np.median(g[fin & a]):.3f} m | {np.median(g[fin & ~a]):.3f} m | "
          f"{_auc(-g[fin & a], -g[fin & ~a]):.2f} |")
    print(f"| horizontal distance | {np.median(h[a]):.3f} m | {np.median(h[~a]):.3f} m | "
          f"{_auc(-h[a], -h[~a]):.2f} |")


if __name__ == "__main__":
    main()
