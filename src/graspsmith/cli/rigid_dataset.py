"""``graspsmith rigid dataset`` and ``rigid dataset-status``: whole datasets on Ray."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

#: File suffixes taken as meshes when ``--objects`` is a directory.
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb", ".gltf")


def register(rsub: argparse._SubParsersAction) -> None:
    from graspsmith.cli.inputs import add_energy_args, add_refine_args, add_squeeze_args

    d = rsub.add_parser(
        "dataset",
        help="generate grasps for objects x hands x grasp types on Ray (resumable)",
        description="Split objects x hands x grasp types x seed chunks into work units and run "
        "them as Ray tasks (a local Ray instance, or --ray-address). Each unit is a `rigid "
        "generate` run directory under OUT/units; OUT/catalog.sqlite records them. Rerunning "
        "the same command resumes; a different configuration for OUT is refused.",
    )
    d.add_argument("--objects", required=True,
                   help="a directory of meshes, or a text file with one object spec per line")
    d.add_argument("--hands", required=True, help="comma-separated hands, e.g. allegro,shadow")
    d.add_argument("--grasp-types", default=None,
                   help="comma-separated: power,precision,pinch; each must be listed by every "
                        "hand's spec (default: each hand's default type, power where supported)")
    d.add_argument("--grasps-per-object", type=int, default=32,
                   help="grasps per object, hand and grasp type (default 32)")
    d.add_argument("--grasps-per-unit", type=int, default=32,
                   help="grasps per work unit (seed chunk; default 32)")
    d.add_argument("--batch-size", type=int, default=32, help="grasps optimised together (default 32)")
    d.add_argument("--steps", type=int, default=7000, help="MALA* steps per batch (default 7000)")
    add_refine_args(d)
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--optimizer", default="mala_star", choices=["mala_star", "mala"],
                   help="mala = no adaptive temperature, no resets (ablation)")
    add_energy_args(d)
    add_squeeze_args(d)
    d.add_argument("--protocols", default="graspqp",
                   help="with --evaluate: comma-separated protocols, graspqp and/or dexgraspbench "
                        "(default graspqp)")
    d.add_argument("--out", required=True, help="dataset directory")
    d.add_argument("--workers", default="auto",
                   help="CPUs of the local Ray instance, or 'auto' (default): one per usable CPU "
                        "core; ignored with --ray-address")
    d.add_argument("--ray-address", default=None,
                   help="join this Ray cluster instead of starting a local instance: HOST:PORT "
                   "of its head (ray start --head --port PORT), 'auto', or ray://HOST:10001; "
                   "OUT must then be on a file system every node mounts at the same path")
    d.add_argument("--evaluate", action="store_true", help="also test each unit's grasps in MuJoCo")
    d.add_argument("--max-retries", type=int, default=2,
                   help="retries of a unit whose worker process died (default 2)")
    d.add_argument("--no-progress", action="store_true", help="no progress bar")
    d.set_defaults(func=_dataset)

    s = rsub.add_parser("dataset-status", help="units done / failed / pending of a dataset",
                        description="Print a dataset's progress from its catalog (JSON).")
    s.add_argument("dataset", metavar="DATASET")
    s.add_argument("--failed", action="store_true", help="also list the failed units and why")
    s.add_argument("--workers", default="1",
                   help="workers the rest will run on, for the estimated wall time: an int or "
                        "'auto' (default 1)")
    s.set_defaults(func=_status)


def read_objects(spec: str) -> tuple[str, ...]:
    """``--objects``: the meshes of a directory (sorted), or the lines of a list file
    (``#`` comments and blank lines skipped; relative paths are taken from the file's folder)."""
    from graspsmith.errors import ConfigError

    p = Path(spec)
    if p.is_dir():
        objs = tuple(str(f.resolve()) for f in sorted(p.iterdir()) if f.suffix.lower() in MESH_SUFFIXES)
        if not objs:
            raise ConfigError(f"--objects {spec!r}: no mesh ({', '.join(MESH_SUFFIXES)}) in the directory")
        return objs
    if not p.is_file():
        raise ConfigError(f"--objects {spec!r} is neither a directory nor a list file")
    out = []
    for line in p.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        if ":" not in line and not Path(line).is_absolute() and (p.parent / line).exists():
            line = str((p.parent / line).resolve())
        out.append(line)
    if not out:
        raise ConfigError(f"--objects {spec!r}: the list file names no object")
    return tuple(out)


def _split(value: str) -> tuple[str, ...]:
    return tuple(v.strip() for v in value.split(",") if v.strip())


def _checked_inputs(args: argparse.Namespace) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    """Objects, hands and grasp types, every one checked (no torch, no model, no Ray yet)."""
    from graspsmith.cli.inputs import check_hand, check_object, check_out_dir, grasp_type_for

    objects = read_objects(args.objects)
    for obj in objects:
        check_object(obj)
    hands = _split(args.hands)
    specs = [check_hand(h) for h in hands]
    if args.grasp_types is None:
        types = tuple(dict.fromkeys(grasp_type_for(s, None) for s in specs))
    else:
        types = _split(args.grasp_types)
    for s in specs:
        for gt in types:
            s.check_grasp_type(gt)
    check_out_dir(args.out)
    return objects, hands, types


def _dataset(args: argparse.Namespace) -> int:
    from graspsmith.cli.inputs import stage_cfg, workers_arg
    from graspsmith.errors import ConfigError

    objects, hands, grasp_types = _checked_inputs(args)
    stages = stage_cfg(args)
    workers = None if args.ray_address else workers_arg(args.workers)
    if args.steps < 0:
        raise ConfigError(f"--steps must be >= 0, got {args.steps}")
    from graspsmith.rigid.evaluate.evaluate_cfg import PROTOCOLS

    names = _split(args.protocols)
    if not names or any(n not in PROTOCOLS for n in names) or len(set(names)) != len(names):
        raise ConfigError(f"--protocols must name some of {PROTOCOLS} once each, got {args.protocols!r}")

    from tqdm import tqdm

    from graspsmith.cli.inputs import energy_cfg, refine_cfg
    from graspsmith.rigid.evaluate.evaluate_cfg import EvaluateCfg, ProtocolCfg
    from graspsmith.rigid.optimize.mala_cfg import MalaCfg
    from graspsmith.rigid.synthesize_cfg import SynthesisCfg
    from graspsmith.scale.dataset import run_dataset
    from graspsmith.scale.dataset_cfg import DatasetCfg

    protocols = tuple(ProtocolCfg.named(n) for n in names)
    mala = (MalaCfg.plain_mala() if args.optimizer == "mala" else MalaCfg()).for_steps(args.steps)
    cfg = DatasetCfg(
        objects=objects, hands=hands,
        grasp_types=grasp_types, grasps_per_object=args.grasps_per_object,
        grasps_per_unit=args.grasps_per_unit,
        base=SynthesisCfg(batch_size=args.batch_size, seed=args.seed, mala=mala,
                          energy=energy_cfg(args),
                          refine=refine_cfg(args), stages=stages),
        evaluation=EvaluateCfg(protocols=protocols))
    bar = tqdm(total=0, desc="units", unit="unit", disable=args.no_progress, file=sys.stderr)
    failed = [0]

    def on_total(n: int) -> None:
        bar.total = n
        bar.refresh()

    def on_unit(key: str, status: str) -> None:
        failed[0] += status == "failed"
        bar.set_postfix(failed=failed[0], refresh=False)
        bar.update(1)

    try:
        res = run_dataset(cfg, args.out, workers=workers, ray_address=args.ray_address,
                          evaluate=args.evaluate, max_retries=args.max_retries,
                          on_total=on_total, on_unit=on_unit)
    finally:
        bar.close()
    out = {"out": str(res.out_dir), "units_computed": res.units_computed,
           "units_failed": res.units_failed, "units_skipped": res.units_skipped,
           "seconds": round(res.seconds, 2), "ray_init_seconds": round(res.ray_init_seconds, 2),
           **_summary_dict(res.summary)}
    print(json.dumps(out, indent=2))
    return 0 if res.summary.failed == 0 else 1


def _summary_dict(s, workers: int = 1) -> dict:
    left = None if s.seconds_left is None else s.seconds_left / workers
    return {"done": s.done, "failed": s.failed, "pending": s.pending, "grasps": s.n_grasps,
            "unit_seconds": round(s.seconds, 2), "evaluated_units": s.evaluated,
            "success_rate": None if s.success_rate is None else round(s.success_rate, 4),
            "ugr": None if s.ugr is None else round(s.ugr, 4),
            "estimated_seconds_left": None if left is None else round(left, 1),
            "estimated_time_left": None if left is None else _hms(left)}


def _hms(seconds: float) -> str:
    m, sec = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{sec:02d}"


def _status(args: argparse.Namespace) -> int:
    from graspsmith.cli.inputs import workers_arg
    from graspsmith.data.catalog import Catalog

    workers = workers_arg(args.workers)
    with Catalog.open(args.dataset) as cat:
        out = _summary_dict(cat.summary(), workers)
        if args.failed:
            out["failed_units"] = {u.key: u.error for u in cat.units("failed")}
    print(json.dumps(out, indent=2))
    return 0
