"""Where a GNN calls key vertices, drawn on the flat cloth: one panel per model.

    python benchmarks/cloth_key_map.py --data heldout_tshirt --model a/model.pt --model b/model.pt \\
        [--n 20] --out key_map.png

For each model and each of the first ``--n`` samples of ``--data``, the model's graph of the
sample goes through the network and a node is called key when ``P(not G_none) > 0.5`` (the
rule of ``--pair adjacent`` and of ``cloth_key_precision.py``). Each mesh vertex is drawn at
its place on the flat cloth (the asset's rest positions, x / y in metres), coloured by the
fraction of the samples in which it was called (for a camera model: of the samples in which
the camera saw it); the key clusters' vertices are ringed in red and named. It prints, per
model, the mean number of calls per sample and the fraction of them inside a key cluster.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def call_fractions(model: str | Path, data: str | Path, n: int):
    """(V,) fraction of the samples that called each vertex key, (V,) samples that saw it, the
    last sample's state, the mean calls per sample and the fraction of calls in a cluster."""
    from graspsmith.cloth.estimate.gnn import graph_for, load_model, run_network
    from graspsmith.cloth.estimate.key_calls import key_probability
    from graspsmith.cloth.evaluate.samples import iter_samples

    est, called, seen, state = None, None, None, None
    n_calls, n_in = [], []
    for k, s in enumerate(iter_samples(data)):
        if k >= n:
            break
        if s.state is None:
            continue
        state = s.state
        if est is None:
            est = load_model(model, cloth_type=state.asset.cloth_type)
            called = np.zeros(len(state.vertices))
            seen = np.zeros(len(state.vertices))
        g = graph_for(est, state, s.point_cloud)
        prob, _, _ = run_network(est, g)
        key = key_probability(est.groups, prob) > 0.5
        vids = np.unique(g.vertex_ids)
        seen[vids] += 1
        cv = np.unique(g.vertex_ids[key])
        called[cv] += 1
        incl = np.zeros(len(state.vertices), bool)
        for ids in state.asset.clusters.values():
            incl[np.asarray(ids, np.int64)] = True
        n_calls.append(int(key.sum()))
        n_in.append(int(incl[g.vertex_ids[key]].sum()))
    if state is None:
        raise SystemExit(f"no readable sample in {data}")
    frac = np.divide(called, seen, out=np.zeros_like(called), where=seen > 0)
    return frac, seen, state, float(np.mean(n_calls)), float(np.sum(n_in) / max(1, np.sum(n_calls)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="a cloth simulate output directory")
    ap.add_argument("--model", action="append", required=True, help="a GNN model file (repeat)")
    ap.add_argument("--label", action="append", default=[], help="a panel title per --model")
    ap.add_argument("--n", type=int, default=20, help="samples (the first N)")
    ap.add_argument("--out", required=True, help="PNG to write")
    a = ap.parse_args(argv)
    if len(a.label) > len(a.model):
        ap.error(f"{len(a.label)} --label for {len(a.model)} --model")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = a.label + [Path(m).parent.name or m for m in a.model[len(a.label):]]
    fig, axes = plt.subplots(1, len(a.model), figsize=(6.5 * len(a.model), 5.2), squeeze=False)
    for ax, m, lab in zip(axes[0], a.model, labels, strict=True):
        frac, seen, st, calls, prec = call_fractions(m, a.data, a.n)
        r = np.asarray(st.asset.rest_vertices)
        sc = ax.scatter(r[:, 0], r[:, 1], c=frac, s=12, cmap="viridis", vmin=0, vmax=1)
        for name, ids in st.asset.clusters.items():
            ids = np.asarray(ids, np.int64)
            ax.scatter(r[ids, 0], r[ids, 1], facecolors="none", edgecolors="r", s=36, lw=0.8)
            ax.annotate(name, r[ids, :2].mean(axis=0), color="r", fontsize=8,
                        xytext=(0, 9), textcoords="offset points", ha="center")
        ax.set_aspect("equal")
        ax.set_xlabel("x on the flat cloth [m]")
        ax.set_title(f"{lab}\n{calls:.0f} calls per state, {prec:.0%} in a key cluster", fontsize=10)
        print(f"{m}: {calls:.1f} calls per state, precision {prec:.3f} (first {a.n} samples)")  # noqa: T201
    fig.colorbar(sc, ax=axes[0].tolist(), label="fraction of states called key (P > 0.5)")
    fig.savefig(a.out, dpi=80, bbox_inches="tight")
    print(f"wrote {a.out}")  # noqa: T201
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
