"""``graspsmith cloth evaluate``: dual-arm grasp-and-stretch evaluation of a grasp method.

``--method`` and the method flags come from the method registry
(:mod:`graspsmith.cloth.methods.registry`), so a registered method is evaluated the same way.
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    from graspsmith.cloth.methods import add_method_arguments

    p = sub.add_parser(
        "evaluate", help="grasp, lift and stretch stored cloth samples; coverage and grasp success",
        description="For every stored sample in --data the method proposes two grasps; each is "
                    "checked, the captured vertices are pinned, lifted and stretched in the "
                    "cloth simulator, and coverage is measured. A hanging sample (cloth "
                    "simulate --state hanging) is the competition setting: the first gripper "
                    "holds the sample's held vertex, the method proposes the second grasp "
                    "(pca, random, oracle), both grippers rise to one height and pull apart. "
                    "Writes metrics.json, trials.jsonl, trials/*.json|png and coverage.png into "
                    "--out. Rerunning the same command resumes. A stretch that explodes in "
                    "the simulator counts as a failed trial (the cloth as it lay).",
    )
    add_method_arguments(p)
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


def data_cloth_type(data: str) -> str | None:
    """The cloth type of the first readable sample in ``data`` (None: none is readable)."""
    from graspsmith.cloth.evaluate.samples import iter_samples

    return next((s.state.asset.cloth_type for s in iter_samples(data) if s.state is not None), None)


def data_state_kind(data: str) -> str | None:
    """``"hanging"`` when the first readable sample in ``data`` hangs, else ``"crumpled"``
    (None: none is readable)."""
    from graspsmith.cloth.evaluate.hanging import SETTING_HANGING, is_hanging
    from graspsmith.cloth.evaluate.samples import iter_samples

    return next((SETTING_HANGING if is_hanging(s.state, s.state_kind) else "crumpled"
                 for s in iter_samples(data) if s.state is not None), None)


def _run(args: argparse.Namespace) -> int:
    import sys

    import torch

    from graspsmith.cloth.evaluate.eval_cfg import ClothEvalCfg
    from graspsmith.cloth.evaluate.runner import evaluate
    from graspsmith.cloth.evaluate.samples import iter_samples, list_sample_files
    from graspsmith.cloth.methods import method_from_args, method_spec
    from graspsmith.errors import StoreError

    torch.set_num_threads(max(1, args.threads))

    cfg = ClothEvalCfg(engine=args.engine, lift_height=args.lift_height,
                       stretch_width=args.stretch_width, settle_time=args.settle_time,
                       coverage_resolution=args.resolution, seed=args.seed,
                       max_trials=args.max_trials, render=args.render)
    total = len(list_sample_files(args.data))
    if args.max_trials is not None:
        total = min(total, args.max_trials)
    context = {}
    if "cloth_type" in method_spec(args.method).context:
        context["cloth_type"] = data_cloth_type(args.data)
    if "state_kind" in method_spec(args.method).context:
        context["state_kind"] = data_state_kind(args.data)
    # a bad option, a missing or foreign model: one error line, before any trial
    method = method_from_args(args, **context)
    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        def progress(it):
            return tqdm(it, total=total, desc=f"cloth evaluate {args.method}", unit="trial")

    rep = evaluate(method, iter_samples(args.data), cfg, out=args.out, progress=progress)
    m = rep.metrics

    def fmt(x):
        return "n/a" if x is None else f"{x:.3f}"

    print(f"{rep.out}: {m['n_trials']} trials ({rep.n_new} new), grasp success "
          f"{fmt(m['grasp_success_rate'])}, coverage mean {fmt(m['coverage_mean'])} median "
          f"{fmt(m['coverage_median'])}; {m['n_sim_failed']} stretches failed in the simulator "
          f"(counted, coverage as the cloth lay; without them: coverage mean "
          f"{fmt(m['without_sim_failed']['coverage_mean'])}); {m['n_sample_errors']} unreadable "
          f"samples, {m['n_errors']} other errors", file=sys.stdout)
    if m["n_trials"] == 0:  # nothing could be evaluated: not a result
        bad = next((r for r in rep.records if r.status != "ok"), None)
        why = f"; first: {bad.sample_id}: {' '.join(bad.reason.split())}" if bad is not None else ""
        raise StoreError(f"no sample in --data {args.data!r} could be evaluated "
                         f"({len(rep.records)} tried{why})")
    return 0
