"""``graspsmith cloth simulate``: batches of simulated crumpled / hanging cloth samples."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate", help="simulate crumpled or hanging cloth samples (HDF5, resumable)",
        description="Simulate cloth samples into --out (one HDF5 per sample, FORMAT.md beside "
                    "them). Rerunning the same command resumes; finished samples are kept.",
    )
    p.add_argument("--cloth", choices=("towel", "towel_large", "tshirt"), default="towel")
    p.add_argument("--num", type=int, required=True, help="number of samples in total")
    p.add_argument("--seed", type=int, default=0, help="batch seed; sample i uses (seed, i)")
    p.add_argument("--out", required=True, help="output run directory")
    p.add_argument("--state", choices=("crumpled", "hanging"), default="crumpled")
    p.add_argument("--engine", choices=("blender", "mujoco"), default="blender")
    p.add_argument("--workers", type=int, default=1, help="parallel worker processes (0: in-process)")
    p.add_argument("--resolution", type=int, default=30, help="vertices along a 0.7 m side")
    p.add_argument("--hang-height", type=float, default=1.0, help="held vertex height [m]")
    p.add_argument("--hold", choices=("uniform", "key", "lowest"), default="uniform",
                   help="hanging: the held vertex - any vertex, a key cluster's key vertex "
                        "(towel corner; T-shirt shoulder, hem corner, sleeve), or the lowest "
                        "point of the cloth hung by a uniform vertex (regrasp)")
    p.add_argument("--no-recentre", action="store_true",
                   help="crumpled: leave the settled cloth where it fell instead of moving its "
                        "centroid under the camera (batches made before this option were not "
                        "recentred: resume them with this flag)")
    p.add_argument("--depth-noise", type=float, default=0.002, help="depth noise std [m]")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import sys

    from graspsmith.cloth.camera import DepthCamera
    from graspsmith.cloth.simulate.batch import SimBatchCfg, run_batch
    from graspsmith.cloth.simulate.params import CrumpleParams

    cfg = SimBatchCfg(
        cloth_type=args.cloth, seed=args.seed, state=args.state, engine=args.engine,
        resolution=args.resolution, hang_height=args.hang_height, hold=args.hold,
        camera=DepthCamera(depth_noise_std=args.depth_noise),
        crumple=CrumpleParams(recentre=not args.no_recentre),
    )
    res = run_batch(cfg, args.out, args.num, workers=args.workers, progress=not args.no_progress)
    print(
        f"{res.out}: {len(res.computed)} simulated, {len(res.failed)} failed, "
        f"{len(res.skipped)} already done, {res.wall_time:.1f} s",
        file=sys.stdout,
    )
    return 1 if res.failed else 0
