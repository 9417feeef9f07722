"""``graspsmith cloth predict``: two grasp poses for one stored sample, by any registered
method (default: the shipped GNN for the sample's cloth type)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    from graspsmith.cloth.methods import add_method_arguments

    p = sub.add_parser(
        "predict", help="two grasp poses (JSON) for a stored cloth sample, by any method",
        description="Runs the method on one sample as the evaluator would (the sample's "
                    "recorded point cloud and camera; a hanging sample: arm 0 holds the "
                    "held vertex, the method proposes arm 1's grasp) and prints the two "
                    "grasp poses as JSON: position [m], rotation (columns: closing x, width "
                    "y, approach z), the thesis frame R = [r_x r_y r_z], the targeted mesh "
                    "vertex and the label. --method gnn without --model uses the model "
                    "shipped for the sample's cloth type.",
    )
    add_method_arguments(p, default="gnn")
    p.add_argument("--sample", required=True,
                   help="a sample_*.h5 file, or the name of a bundled sample "
                        "(graspsmith/cloth/samples/: towel)")
    p.add_argument("--draw", default=None, help="also draw the input and the two grasps (top "
                                                "view) into this PNG")
    p.add_argument("--seed", type=int, default=0, help="seed of the method's randomness")
    p.add_argument("--threads", type=int, default=1,
                   help="torch CPU threads for the GNN (one graph at a time: 1 is fastest)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import json
    import sys

    import numpy as np
    import torch

    from graspsmith.cloth.evaluate.gripper import ParallelJawGripper
    from graspsmith.cloth.evaluate.hanging import (
        HELD_LABEL,
        hanging_plane_normal,
        held_grip,
        is_hanging,
        propose_second,
    )
    from graspsmith.cloth.methods import (
        Observation,
        method_from_args,
        method_settings,
        method_spec,
    )
    from graspsmith.cloth.methods.draw import draw_grasps
    from graspsmith.cloth.sample_format import read_sample, resolve_sample

    torch.set_num_threads(max(1, args.threads))

    path = resolve_sample(args.sample)
    s = read_sample(path)
    ct = s.state.asset.cloth_type
    kind = "hanging" if is_hanging(s.state, s.state_kind) else "crumpled"
    context = {k: v for k, v in (("cloth_type", ct), ("state_kind", kind))
               if k in method_spec(args.method).context}
    method = method_from_args(args, **context)
    obs = Observation(state=s.state, rng=np.random.default_rng(args.seed),
                      gripper=ParallelJawGripper(), point_cloud=s.point_cloud,
                      camera=s.point_cloud.camera)
    heat = None
    if is_hanging(s.state, s.state_kind):
        held = held_grip(s.state, obs.gripper)
        second = propose_second(method, obs, held)
        poses, targets = (held.pose, second.pose), (held.vertex, second.target_vertex)
        labels = (HELD_LABEL, second.label)
    else:
        prop = method.propose(obs)
        poses, targets, labels, heat = prop.poses, prop.target_vertices, prop.labels, prop.heat
    settings = method_settings(method)
    out = {
        "sample": str(path), "cloth_type": ct, "method": method.name, "settings": settings,
        "setting": "hanging" if is_hanging(s.state, s.state_kind) else "table",
        "grasps": [{**p.to_dict(), "R_thesis": p.rotation[:, [2, 0, 1]].tolist(),
                    "target_vertex": int(v), "label": lab}
                   for p, v, lab in zip(poses, targets, labels, strict=True)],
    }
    est = getattr(method, "estimator", None)
    if est is not None:
        out["input_mode"] = est.input_mode
    if args.draw:
        normal = hanging_plane_normal(s.point_cloud.points) if is_hanging(s.state, s.state_kind) else None
        draw_grasps(args.draw, s.point_cloud.points, poses, labels, heat=heat,
                    title=f"{method.name} on {path.name}", plane_normal=normal)
        out["drawing"] = str(args.draw)
    print(json.dumps(out, indent=2), file=sys.stdout)
    return 0
