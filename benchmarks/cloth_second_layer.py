"""Which stretches were stopped by a second layer of cloth caught in the jaws?

    python benchmarks/cloth_second_layer.py --data runs/heldout_towel runs/eval/oracle ...

For every stretched trial of each ``cloth evaluate`` report, the grasps are checked again on
the sample (the captured vertices), the stretch is planned as the engine plans it
(:func:`graspsmith.cloth.simulate.shared.plan_stretch`), and the trial counts as stopped by
a second layer when the held pair that goes taut first is less than 0.8 x as far apart at
rest as the two target vertices: the pull then stopped because of cloth from elsewhere held
in a gripper, not because the targets were taut. Also printed: how many stretched trials
ended below their coverage on the table, and how many of those were stopped so.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="the samples the reports evaluated")
    ap.add_argument("--ratio", type=float, default=0.8)
    ap.add_argument("reports", nargs="+")
    args = ap.parse_args()

    from graspsmith.cloth.evaluate.eval_cfg import ClothEvalCfg
    from graspsmith.cloth.evaluate.grasp import check_grasp
    from graspsmith.cloth.evaluate.gripper import GraspPose, ParallelJawGripper
    from graspsmith.cloth.evaluate.samples import iter_samples
    from graspsmith.cloth.simulate.shared import plan_stretch, rest_geodesic

    samples = {s.sample_id: s for s in iter_samples(args.data) if s.state is not None}
    print("| report | stretched | stopped by a second layer | ended below start | of them, second layer |")
    print("|---|---|---|---|---|")
    for rep in map(Path, args.reports):
        run = json.loads((rep / "run.json").read_text())
        c = run["config"]
        cfg = ClothEvalCfg(**{k: v for k, v in c.items() if k in ClothEvalCfg.__dataclass_fields__ and k != "gripper"},
                      gripper=ParallelJawGripper(**c["gripper"]))
        n = second = below = below_second = 0
        for f in sorted((rep / "trials").glob("*.json")):
            r = json.loads(f.read_text())
            if not r.get("stretched") or r.get("setting", "table") != "table":
                continue
            st = samples[r["sample_id"]].state
            poses = [GraspPose(position=np.array(p["position"]), rotation=np.array(p["rotation"]))
                     for p in r["proposal"]["poses"]]
            pins = [check_grasp(st, p, cfg.gripper, cfg.table_z).captured for p in poses]
            plan = plan_stretch(st, pins, np.stack([p.position for p in poses]), cfg.lift_height,
                                cfg.stretch_width, cfg.settle_time, cfg.max_tension_strain)
            tv = r["target_vertices"]
            layered = plan.rest_length < args.ratio * rest_geodesic(st.asset, int(tv[0]), int(tv[1]))
            n += 1
            second += layered
            if r["coverage"] < r["coverage_before"]:
                below += 1
                below_second += layered
        print(f"| {rep.name} | {n} | {second} | {below} | {below_second} |")


if __name__ == "__main__":
    main()
