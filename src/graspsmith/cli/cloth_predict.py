"""``graspsmith cloth predict``: two grasp poses for one stored sample from a trained GNN."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "predict", help="two grasp poses (JSON) for a stored cloth sample from a trained GNN",
        description="Runs the model on the sample's mesh graph or point-cloud graph (as it was "
                    "trained) and prints the two grasp poses as JSON: position [m], rotation "
                    "(columns: closing x, width y, approach z), the thesis frame R = [r_x r_y r_z], "
                    "the targeted mesh vertex and the predicted group.",
    )
    p.add_argument("--model", required=True, help="model file (cloth train --out DIR: DIR/model.pt)")
    p.add_argument("--sample", required=True, help="a sample_*.h5 file")
    p.add_argument("--draw", default=None, help="also draw the graph scores and grasps into this PNG")
    p.add_argument("--min-separation", type=float, default=0.2, help="between the two grasps [m]")
    p.add_argument("--screen", action="store_true",
                   help="collision-aware choice on the model's own input (point-cloud models: the "
                        "free space the camera saw; mesh models: the grasp checker on the mesh)")
    p.add_argument("--threads", type=int, default=1,
                   help="torch CPU threads for the GNN (one graph at a time: 1 is fastest)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import json
    import sys

    import torch

    from graspsmith.cloth.estimate.gnn import graph_for, load_model, predict_grasps
    from graspsmith.cloth.evaluate.gripper import ParallelJawGripper
    from graspsmith.cloth.sample_format import read_sample

    torch.set_num_threads(max(1, args.threads))

    s = read_sample(args.sample)
    est = load_model(args.model, cloth_type=s.state.asset.cloth_type)
    res = predict_grasps(est, state=s.state, point_cloud=s.point_cloud,
                         min_separation=args.min_separation,
                         screen_gripper=ParallelJawGripper() if args.screen else None)
    out = {
        "sample": str(args.sample), "model": str(args.model), "cloth_type": est.cloth_type,
        "input_mode": est.input_mode, "screen": bool(args.screen),
        "grasps": [{**p.to_dict(), "R_thesis": p.rotation[:, [2, 0, 1]].tolist(),
                    "target_vertex": int(v), "group": lab}
                   for p, v, lab in zip(res.poses, res.target_vertices, res.labels, strict=True)],
    }
    if args.draw:
        from graspsmith.cloth.estimate.draw import draw_prediction

        draw_prediction(args.draw, graph_for(est, s.state, s.point_cloud), res)
        out["drawing"] = str(args.draw)
    print(json.dumps(out, indent=2), file=sys.stdout)
    return 0
