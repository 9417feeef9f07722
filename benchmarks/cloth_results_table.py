"""Markdown table of ``cloth evaluate`` reports: one row per report directory.

    python benchmarks/cloth_results_table.py runs/eval/random runs/eval/pca_0.16 ...

Columns: trials, grasp success (per arm), both arms, unfolded-area ratio mean / median /
std / min-max, stretched trials, seconds per trial, and the stretches that failed in the
simulator (exploded): they count as failed trials (the cloth as it lay); the last two columns
give the old reading, with them left out. The metrics are recomputed from each report's
``trials.jsonl`` (:func:`graspsmith.cloth.evaluate.metrics.compute_metrics`), so reports made
before the failures were counted show the new reading too.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("reports", nargs="+", help="cloth evaluate --out directories")
    args = ap.parse_args()
    from graspsmith.cloth.evaluate.metrics import compute_metrics
    from graspsmith.cloth.evaluate.records import TrialRecord

    print("| report | method | trials | grasp success (per arm) | both arms | coverage mean | median | "
          "std | min-max | stretched | s / trial | sim failed (counted) | without them: trials, "
          "coverage mean |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in args.reports:
        recs = [TrialRecord(**json.loads(x)) for x in (Path(r) / "trials.jsonl").read_text().splitlines()]
        m = {"method": json.loads((Path(r) / "metrics.json").read_text())["method"],
             **compute_metrics(recs)}
        cfg = json.loads((Path(r) / "run.json").read_text()).get("config", {})
        mc = cfg.get("method_config", {})
        name = m["method"]
        if name == "pca":
            name = f"pca (threshold {mc.get('threshold')})"
        elif name == "gnn" and recs and all(getattr(x, "setting", "table") == "hanging" for x in recs):
            # the second grasp on a hanging cloth: the table settings (screen, pairing) do not apply
            name = (f"gnn {mc.get('model', '')}, second grasp on hanging cloth"
                    + (" + held key point" if mc.get("held_key") else ""))
        elif name == "gnn":
            name = (f"gnn {mc.get('model', '')}" + (" + screen" if mc.get("screen") else "")
                    + (" + adjacent pairing" if mc.get("pair") == "adjacent" else "")
                    + (f" on key calls (NMS {mc['key_nms']} m)" if mc.get("key_nms") is not None
                       else ""))

        def f(x):
            return "n/a" if x is None else f"{x:.2f}"

        print(f"| {Path(r).name} | {name} | {m['n_trials']} | {f(m['grasp_success_rate'])} | "
              f"{f(m.get('both_grasps_success_rate'))} | {f(m['coverage_mean'])} | "
              f"{f(m['coverage_median'])} | {f(m.get('coverage_std'))} | "
              f"{f(m.get('coverage_min'))}-{f(m.get('coverage_max'))} | {m.get('n_stretched')} | "
              f"{m.get('seconds_per_trial_mean', 0):.1f} | {m['n_sim_failed']} | "
              f"{m['without_sim_failed']['n_trials']}, "
              f"{f(m['without_sim_failed']['coverage_mean'])} |")


if __name__ == "__main__":
    main()
