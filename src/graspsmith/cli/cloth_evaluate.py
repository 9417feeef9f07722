"""``graspsmith cloth evaluate``: dual-arm grasp-and-stretch evaluation of a grasp method."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate", help="grasp, lift and stretch stored cloth samples; coverage and grasp success",
        description="For every stored sample in --data the method proposes two grasps; each is "
                    "checked, the captured vertices are pinned, lifted and stretched in the "
                    "cloth simulator, and coverage is measured. A hanging sample (cloth "
                    "simulate --state hanging) is the competition setting: the first gripper "
                    "holds the sample's held vertex, the method proposes the second grasp "
                    "(pca, random, oracle), both grippers rise to one height and pull apart. "
                    "Writes metrics.json, "
                    "trials.jsonl, trials/*.json|png and coverage.png into --out. Rerunning "
                    "the same command resumes.",
    )
    p.add_argument("--method", choices=("random", "oracle", "pca", "gnn"), required=True)
    p.add_argument("--threshold", type=float, default=0.20,
                   help="pca: surface-variation threshold (thesis: 0.16, 0.20, 0.24, 0.28)")
    p.add_argument("--model", default=None, help="gnn: model file (cloth train --out DIR/model.pt)")
    p.add_argument("--screen", action="store_true",
                   help="gnn: collision-aware choice among the best nodes on the model's own "
                        "input (mesh models: the grasp checker on the mesh; point-cloud models: "
                        "free space seen by the camera); a variant, the plain estimator is the "
                        "default")
    p.add_argument("--pair", choices=("separation", "adjacent"), default="separation",
                   help="gnn (mesh models): pair the two grasps by horizontal separation, or "
                        "prefer two key clusters that open the cloth: towel corners sharing an edge, "
                        "the T-shirt's two shoulders or two hem corners (distance along the mesh)")
    p.add_argument("--data", required=True, help="directory of sample_*.h5 (cloth simulate --out)")
    p.add_argument("--out", required=True, help="report directory")
    p.add_argument("--seed", type=int, default=0, help="seed of the method's randomness")
    p.add_argument("--max-trials", type=int, default=None, help="evaluate at most this many samples")
    p.add_argument("--engine", choices=("blender", "mujoco"), default="blender")
    p.add_argument("--lift-height", type=float, default=1.1,
                   help="gripper height after lifting [m] (hanging samples: at least the held "
                        "vertex's height)")
    p.add_argument("--stretch-width", type=float, default=1.0,
                   help="max gripper distance when pulling apart [m] (capped by the cloth's rest length x 1.05)")
    p.add_argument("--settle-time", type=float, default=1.0, help="hold time after stretching [s]")
    p.add_argument("--resolution", type=float, default=0.005, help="coverage raster pixel [m]")
    p.add_argument("--render", type=int, default=10, help="draw the first N trials as PNG")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--threads", type=int, default=1,
                   help="torch CPU threads for the GNN (one graph at a time: 1 is fastest)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import sys

    import torch

    from graspsmith.cloth.evaluate.eval_cfg import EvalCfg
    from graspsmith.cloth.evaluate.methods import make_method
    from graspsmith.cloth.evaluate.runner import evaluate
    from graspsmith.cloth.evaluate.samples import iter_samples, list_sample_files
    from graspsmith.errors import ConfigError, StoreError

    torch.set_num_threads(max(1, args.threads))

    cfg = EvalCfg(engine=args.engine, lift_height=args.lift_height,
                  stretch_width=args.stretch_width, settle_time=args.settle_time,
                  coverage_resolution=args.resolution, seed=args.seed,
                  max_trials=args.max_trials, render=args.render)
    total = len(list_sample_files(args.data))
    if args.max_trials is not None:
        total = min(total, args.max_trials)
    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        def progress(it):
            return tqdm(it, total=total, desc=f"cloth evaluate {args.method}", unit="trial")

    kwargs: dict = {}
    if args.method == "pca":
        kwargs["threshold"] = args.threshold
    elif args.method == "gnn":
        if not args.model:
            raise ConfigError("--method gnn needs --model (cloth train --out DIR: DIR/model.pt)")
        from graspsmith.cloth.estimate.gnn import load_model

        load_model(args.model)  # a missing or foreign model file: one error line, before any trial
        kwargs["model"] = args.model
        kwargs["screen"] = bool(args.screen)
        kwargs["pair"] = args.pair
    rep = evaluate(make_method(args.method, **kwargs), iter_samples(args.data), cfg, out=args.out,
                   progress=progress)
    m = rep.metrics

    def fmt(x):
        return "n/a" if x is None else f"{x:.3f}"

    print(f"{rep.out}: {m['n_trials']} trials ({rep.n_new} new), grasp success "
          f"{fmt(m['grasp_success_rate'])}, coverage mean {fmt(m['coverage_mean'])} median "
          f"{fmt(m['coverage_median'])}; {m['n_sample_errors']} unreadable samples, "
          f"{m['n_sim_errors']} simulation failures, {m['n_errors']} other errors", file=sys.stdout)
    if m["n_trials"] == 0:  # nothing could be evaluated: not a result
        bad = next((r for r in rep.records if r.status != "ok"), None)
        why = f"; first: {bad.sample_id}: {' '.join(bad.reason.split())}" if bad is not None else ""
        raise StoreError(f"no sample in --data {args.data!r} could be evaluated "
                         f"({len(rep.records)} tried{why})")
    return 0
