"""Did the estimators aim at key clusters, and which pairs did the stretched trials hold?

    python benchmarks/cloth_target_clusters.py --data runs/heldout_towel runs/eval/gnn_mesh ...

For every ``ok`` trial of each ``cloth evaluate`` report: how many arms' target vertices lie
in a key cluster of the sample's cloth (towel: the corners), and, among the stretched
trials, how many held a *stretch pair* against any other pair, with the mean coverage of
each kind. A stretch pair is one of the cloth type's
:data:`~graspsmith.cloth.methods.oracle.STRETCH_PAIRS` (two towel corners sharing an
edge; the T-shirt's two shoulders or two hem corners).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def _cluster_of(asset) -> dict[int, str]:
    return {int(v): name for name, ids in asset.clusters.items() for v in np.asarray(ids)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="the samples the reports evaluated")
    ap.add_argument("reports", nargs="+")
    args = ap.parse_args()

    from graspsmith.cloth.evaluate.samples import iter_samples
    from graspsmith.cloth.methods import STRETCH_PAIRS

    assets = {s.sample_id: s.state.asset for s in iter_samples(args.data) if s.state is not None}
    print("| report | arms on a key cluster | stretched | stretch pair | coverage | other pair | coverage |")
    print("|---|---|---|---|---|---|---|")
    for r in map(Path, args.reports):
        recs = [json.loads(x) for x in (r / "trials.jsonl").read_text().splitlines() if x.strip()]
        recs = [x for x in recs if x["status"] == "ok" and x["sample_id"] in assets]
        on, arms, adj, other = 0, 0, [], []
        for x in recs:
            asset = assets[x["sample_id"]]
            where = _cluster_of(asset)
            names = [where.get(int(v)) for v in x["target_vertices"]]
            on += sum(n is not None for n in names)
            arms += len(names)
            if not x["stretched"]:
                continue
            pairs = {frozenset(q) for q in STRETCH_PAIRS.get(asset.cloth_type, ())}
            held = frozenset(n for n in names[:2] if n is not None)
            (adj if len(held) == 2 and held in pairs else other).append(x["coverage"])

        def m(v):
            return f"{np.mean(v):.2f}" if v else "n/a"

        print(f"| {r.name} | {on} / {arms} | {len(adj) + len(other)} | {len(adj)} | {m(adj)} | "
              f"{len(other)} | {m(other)} |")


if __name__ == "__main__":
    main()
