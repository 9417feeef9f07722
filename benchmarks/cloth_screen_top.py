"""How many nodes should a screened GNN prediction try? Proposal quality and cost, no stretch.

    python benchmarks/cloth_screen_top.py --data runs/heldout_towel_large \
        --model runs/models_ltowel/mesh/model.pt --pair adjacent --tops 30 100 300 --num 40

For the first ``--num`` samples: ``predict_grasps`` with the grasp screen (mesh models: the
grasp checker on the input mesh; point-cloud models: the camera screen) for each
``screen_top``, then the evaluator's grasp checker on the simulator's mesh. Prints the
fraction of states where both proposed grasps pass the checker, the fraction where they
also hold two corners that share an edge (a stretch pair), and the CPU time per
prediction. This is what :data:`graspsmith.cloth.estimate.gnn.SCREEN_TOP` was chosen from.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--pair", default="separation", choices=("separation", "adjacent"))
    ap.add_argument("--tops", type=int, nargs="+", default=[30, 100])
    ap.add_argument("--num", type=int, default=40)
    args = ap.parse_args()

    import torch

    from graspsmith.cloth.estimate.gnn import load_model, predict_grasps
    from graspsmith.cloth.evaluate.grasp import check_grasp
    from graspsmith.cloth.evaluate.gripper import ParallelJawGripper
    from graspsmith.cloth.evaluate.samples import iter_samples
    from graspsmith.cloth.methods import STRETCH_PAIRS

    torch.set_num_threads(1)
    est = load_model(args.model)
    grip = ParallelJawGripper()
    samples = [s for s, _ in zip(iter_samples(args.data), range(args.num), strict=False)
               if s.state is not None]
    print(f"{args.model} ({est.input_mode}), pair={args.pair}, {len(samples)} samples of {args.data}")
    print("| screen_top | both grasps pass | both pass, on a stretch pair | CPU ms / prediction |")
    print("|---|---|---|---|")
    for top in args.tops:
        both = adj = 0
        cpu = 0.0
        for s in samples:
            st = s.state
            where = {int(v): k for k, ids in st.asset.clusters.items() for v in np.asarray(ids)}
            pairs = {frozenset(q) for q in STRETCH_PAIRS.get(st.asset.cloth_type, ())}
            pc = s.point_cloud if est.input_mode == "pointcloud" else None
            c0 = time.process_time()
            r = predict_grasps(est, state=st, point_cloud=pc, screen_gripper=grip, screen_top=top,
                               pair=args.pair)
            cpu += time.process_time() - c0
            ok = all(check_grasp(st, p, grip, 0.0).success for p in r.poses)
            names = frozenset(where.get(int(v)) for v in r.target_vertices) - {None}
            both += ok
            adj += ok and len(names) == 2 and names in pairs
        n = max(len(samples), 1)
        print(f"| {top} | {both / n:.2f} | {adj / n:.2f} | {1000 * cpu / n:.0f} |")


if __name__ == "__main__":
    main()
