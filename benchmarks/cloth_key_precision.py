"""Precision and recall of a GNN's key-vertex calls against the key clusters, per state.

    python benchmarks/cloth_key_precision.py --data runs/heldout_tshirt \\
        --model models_tshirt/mesh/model.pt --model models_tshirt/pc/model.pt [--json out.json]

For every sample and every model, the model's graph of the sample (its mesh or the camera's
point cloud) goes through the network; a node is called key when ``P(not G_none) > 0.5``
(the adjacent pairing's rule), and :func:`graspsmith.cloth.estimate.key_calls.key_call_stats`
gives the number of calls, the precision (fraction of calls inside a key cluster) and the
recall (fraction of key clusters with a call; also over the clusters the graph holds). The
same is measured for sharper rules (``--rules``):

* ``t0.5``, ``t0.7``, ``t0.9``: a higher threshold;
* ``nms0.05``, ``nms0.10``: threshold 0.5, then non-maximum suppression within 5 / 10 cm
  (along the mesh for mesh models, straight for camera models;
  :func:`~graspsmith.cloth.estimate.key_calls.suppress_calls`);
* ``topk``: ``nms0.10`` keeping at most as many calls as the cloth has key clusters.

It prints, per model and rule, the median and quartiles over states of each number, the
mean recall, and how many states had no call at all (their precision is undefined and left
out of its quartiles). Without ``--model`` the models shipped for the data's cloth type are
measured.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

RULES = ("t0.5", "t0.7", "t0.9", "nms0.05", "nms0.10", "topk")


def rule_calls(rule: str, key: np.ndarray, graph, state, n_clusters: int) -> np.ndarray:
    """Node indices called key by ``rule`` (module docstring)."""
    from graspsmith.cloth.estimate.key_calls import call_distances, key_calls, suppress_calls

    if rule.startswith("t0"):
        return key_calls(key, float(rule[1:]))
    calls = key_calls(key)
    radius = 0.10 if rule == "topk" else float(rule[3:])
    dist = call_distances(graph, calls, state)
    return suppress_calls(key, calls, dist, radius, top_k=n_clusters if rule == "topk" else None)


def measure(data: str | Path, model: str | Path, rules=RULES) -> dict[str, list[dict]]:
    """rule -> one record per state: ``n_calls``, ``precision``, ``recall``, ``recall_seen``."""
    from dataclasses import asdict

    from graspsmith.cloth.estimate.gnn import graph_for, load_model, run_network
    from graspsmith.cloth.estimate.key_calls import key_call_stats, key_probability
    from graspsmith.cloth.evaluate.samples import iter_samples

    est = None
    out: dict[str, list[dict]] = {r: [] for r in rules}
    for s in iter_samples(data):
        if s.state is None:
            print(f"skipped {s.sample_id}: {s.error}", file=sys.stderr)
            continue
        if est is None:
            est = load_model(model, cloth_type=s.state.asset.cloth_type)
        g = graph_for(est, s.state, s.point_cloud)
        prob, _, _ = run_network(est, g)
        key = key_probability(est.groups, prob)
        mesh_state = s.state if est.input_mode == "mesh" else None
        clusters = s.state.asset.clusters
        for r in rules:
            calls = rule_calls(r, key, g, mesh_state, len(clusters))
            st = key_call_stats(g.vertex_ids[calls], clusters, g.vertex_ids)
            out[r].append({"sample": s.sample_id, **asdict(st)})
    return out


def _q(x: list[float]) -> str:
    a = np.asarray([v for v in x if np.isfinite(v)], np.float64)
    if len(a) == 0:
        return "-"
    q1, m, q3 = np.percentile(a, [25, 50, 75])
    fmt = "{:.0f}" if np.all(a == np.round(a)) and a.max() > 1 else "{:.2f}"
    return f"{fmt.format(m)} [{fmt.format(q1)}-{fmt.format(q3)}]"


def table(name: str, res: dict[str, list[dict]]) -> str:
    rows = [f"model: {name}",
            "| rule | states | calls per state | precision | recall | recall mean | recall (seen) mean | states without a call |",
            "|---|---|---|---|---|---|---|---|"]
    for r, recs in res.items():
        if not recs:
            continue
        rows.append("| {} | {} | {} | {} | {} | {:.2f} | {:.2f} | {} |".format(
            r, len(recs), _q([x["n_calls"] for x in recs]), _q([x["precision"] for x in recs]),
            _q([x["recall"] for x in recs]), np.mean([x["recall"] for x in recs]),
            np.nanmean([x["recall_seen"] for x in recs]) if any(np.isfinite(x["recall_seen"]) for x in recs) else float("nan"),
            sum(x["n_calls"] == 0 for x in recs)))
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="a cloth simulate output directory")
    ap.add_argument("--model", action="append", default=[], help="a GNN model file (repeat); "
                    "default: the shipped models of the data's cloth type")
    ap.add_argument("--rules", default=",".join(RULES), help=f"comma-separated, of {RULES}")
    ap.add_argument("--json", help="write every per-state record here")
    args = ap.parse_args(argv)
    rules = tuple(r for r in args.rules.split(",") if r)
    bad = [r for r in rules if r not in RULES]
    if bad:
        ap.error(f"unknown rules {bad}; known: {RULES}")
    models = list(args.model)
    if not models:
        from graspsmith.cloth.estimate.graph import INPUT_MODES
        from graspsmith.cloth.estimate.shipped import shipped_model
        from graspsmith.cloth.evaluate.samples import list_sample_files
        from graspsmith.cloth.sample_format import read_sample
        from graspsmith.errors import ModelFileError

        ct = read_sample(list_sample_files(args.data)[0]).state.asset.cloth_type
        for mode in INPUT_MODES:
            try:
                models.append(str(shipped_model(ct, mode)))
            except ModelFileError as exc:
                print(f"skipped: {exc}")
    allres = {}
    for m in models:
        res = measure(args.data, m, rules)
        allres[m] = res
        print(table(m, res), "\n")
    if args.json:
        from graspsmith.data.atomic import atomic_write_json

        atomic_write_json(args.json, allres)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
