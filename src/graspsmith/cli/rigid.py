"""``graspsmith rigid ...``: grasp synthesis for rigid objects (GraspQP + MALA*)."""

from __future__ import annotations

import argparse
import json

#: Batches up to this size run with one torch thread per process unless ``--threads`` is
#: given. Measured (docs/benchmarks.md): Shadow, batch 32, one process: 11.3 ms / step with
#: 1 thread vs 14.2 ms with 2 (the same grasps either way).
SMALL_BATCH = 64


def register(sub: argparse._SubParsersAction) -> None:
    from graspsmith.cli.inputs import add_energy_args, add_refine_args, add_squeeze_args

    parser = sub.add_parser("rigid", help="rigid-object grasp synthesis (GraspQP)")
    rsub = parser.add_subparsers(dest="rigid_command", required=True, metavar="RIGID_COMMAND")

    g = rsub.add_parser(
        "generate",
        help="generate grasps of one hand on one object",
        description="Optimise a batch of grasps with the GraspQP energy and MALA*, and store "
        "them in OUT (grasps.h5 + meta.json). Rerunning the same command resumes.",
    )
    g.add_argument("--hand", required=True, help="hand name (see `graspsmith hands`) or a hand YAML path")
    g.add_argument("--object", required=True, help="mesh path, ycb:<name> or primitive:<shape>")
    g.add_argument("--scale", type=float, default=1.0, help="uniform object scale (default 1)")
    g.add_argument("--grasp-type", default=None,
                   help="power | precision | pinch, one the hand's spec lists (default: power if "
                        "supported, else the spec's first type; `graspsmith hands` lists them)")
    g.add_argument("--num-grasps", type=int, default=32, help="grasps to generate (default 32)")
    g.add_argument("--batch-size", type=int, default=32, help="grasps optimised together (default 32)")
    g.add_argument("--steps", type=int, default=7000, help="MALA* steps per batch (default 7000)")
    g.add_argument("--contacts", type=int, default=12, help="contacts per grasp (default 12)")
    add_refine_args(g)
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--optimizer", default="mala_star", choices=["mala_star", "mala"],
                   help="mala = no adaptive temperature, no resets (ablation)")
    add_energy_args(g)
    add_squeeze_args(g)
    g.add_argument("--dtype", default="float32", choices=["float32", "float64"])
    g.add_argument("--threads", type=int, default=None,
                   help="torch CPU threads in all (split between worker processes); default: 1 "
                        f"for batches of at most {SMALL_BATCH} grasps (faster: their tensors are "
                        "too small for intra-op threads), torch's default otherwise")
    g.add_argument("--workers", default="auto",
                   help="batches optimised in parallel processes, or 'auto' (default): one per "
                        "usable CPU core, at most one per batch; threads are split between them "
                        "and results do not depend on it")
    g.add_argument("--no-size-check", action="store_true",
                   help="accept an object whose size is implausible for the hand (by default "
                        "it must be 1/40 to 3 hand spans across; see docs/formats.md)")
    g.add_argument("--out", required=True, help="output run directory")
    g.add_argument("--no-progress", action="store_true", help="no progress bar")
    g.set_defaults(func=_generate)

    from graspsmith.cli import rigid_dataset, rigid_evaluate, rigid_view

    rigid_evaluate.register(rsub)
    rigid_dataset.register(rsub)
    rigid_view.register(rsub)


def _generate(args: argparse.Namespace) -> int:
    from graspsmith.cli.inputs import (
        check_hand,
        check_object,
        check_out_dir,
        grasp_type_for,
        stage_cfg,
        workers_arg,
    )
    from graspsmith.errors import ConfigError

    # every input first, in milliseconds: no torch, no model, no progress bar yet
    spec = check_hand(args.hand)
    grasp_type = grasp_type_for(spec, args.grasp_type)
    check_object(args.object)
    check_out_dir(args.out)
    workers = workers_arg(args.workers)
    if args.steps < 0:
        raise ConfigError(f"--steps must be >= 0, got {args.steps}")
    if args.threads is not None and args.threads < 1:
        raise ConfigError(f"--threads must be >= 1, got {args.threads}")
    stages = stage_cfg(args)

    import torch

    from graspsmith.cli.inputs import energy_cfg, refine_cfg
    from graspsmith.cli.progress import SynthesisBar
    from graspsmith.rigid.optimize.mala_cfg import MalaCfg
    from graspsmith.rigid.synthesize import synthesize
    from graspsmith.rigid.synthesize_cfg import SynthesisCfg

    if args.threads is not None:
        torch.set_num_threads(args.threads)
    elif args.batch_size <= SMALL_BATCH:
        torch.set_num_threads(1)
    mala = (MalaCfg.plain_mala() if args.optimizer == "mala" else MalaCfg()).for_steps(args.steps)
    cfg = SynthesisCfg(
        hand=args.hand,
        object=args.object,
        scale=args.scale,
        grasp_type=grasp_type,
        num_grasps=args.num_grasps,
        batch_size=min(args.batch_size, max(args.num_grasps, 2)),
        n_contacts=args.contacts,
        seed=args.seed,
        dtype=args.dtype,
        mala=mala,
        energy=energy_cfg(args),
        refine=refine_cfg(args),
        stages=stages,
    )
    bar = SynthesisBar(cfg.n_batches, cfg.mala.n_steps, cfg.refine.progress_phases(), disable=args.no_progress,
                       sampler="MALA" if args.optimizer == "mala" else "MALA*")
    try:
        result = synthesize(cfg, out=args.out, progress=bar.update, workers=workers,
                            check_size=not args.no_size_check)
    finally:
        bar.close()
    gs = result.grasps
    e = gs.energies
    summary = {
        "out": str(result.out_dir),
        "grasps": int(gs.translation.shape[0]),
        "batches_computed": result.batches_computed,
        "batches_resumed": result.batches_reused,
        "seconds": round(result.seconds, 2),
        "energy_median": {k: float(f"{float(_median(v)):.4g}") for k, v in e.items()},
        # D: mean over grasps of the deepest hand/object penetration on the collision geometry
        "penetration_D_mm": None if gs.max_penetration is None else round(1e3 * float(gs.max_penetration.mean()), 3),
        "penetration_max_mm": None if gs.max_penetration is None else round(1e3 * float(gs.max_penetration.max()), 3),
    }
    print(json.dumps(summary, indent=2))
    return 0


def _median(v):
    import numpy as np

    v = np.asarray(v, dtype=float)
    v = v[np.isfinite(v)]
    return np.median(v) if v.size else float("nan")
