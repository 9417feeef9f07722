"""Re-stage finished runs: new pregrasp/squeeze joint targets on the same grasps, no re-synthesis.

Every RUN directory is copied to ``--out/<its name>``; its grasps (poses, joints, contacts:
unchanged) get their pregrasp and squeeze recomputed with the stage rule given here
(:class:`graspsmith.rigid.stages.StageCfg`, e.g. ``--squeeze wrench --squeeze-force 2``) by
the hand of the run's own spec (float64), and ``grasps.h5`` is rewritten through the
project's writer (``write_grasp_set``: atomic, its sidecar's SHA-256 and the run's manifest
updated). The copy's ``meta.json`` config keeps the original and records the restaging
under ``restaged``. The originals are not touched; an existing copy is refused.

    python benchmarks/restage_squeeze.py /work/grid/power/units/KEY ... \\
        --out /work/squeeze/wrench --squeeze wrench --squeeze-force 2

Then ``graspsmith rigid evaluate --out EVAL /work/squeeze/wrench/KEY`` (and
``benchmarks/dexgraspbench_judge.py --runs ...``) measure the new stages on the same grasps.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np


def restage(run: Path, out_root: Path, cfg) -> dict:
    """Copy ``run`` under ``out_root`` and rewrite its stages with ``cfg``; a summary."""
    import torch

    from graspsmith.data.grasp_io import read_grasp_set, read_meta, write_grasp_set
    from graspsmith.data.manifest import verify_tree
    from graspsmith.geometry.rotations import quat_to_matrix
    from graspsmith.hands import hand_from_spec
    from graspsmith.rigid.run_hand import run_hand_spec
    from graspsmith.rigid.stages import grasp_stages
    from graspsmith.tensor_cfg import TensorCfg

    dst = out_root / run.name
    if dst.exists():
        raise SystemExit(f"{dst} exists; remove it or choose another --out")
    gs = read_grasp_set(run / "grasps.h5", require_checksum=True)
    spec = run_hand_spec(run, gs.hand_name)
    hand = hand_from_spec(spec, tensor_cfg=TensorCfg(dtype=torch.float64))
    f = torch.float64
    st = grasp_stages(hand, torch.tensor(gs.translation, dtype=f), quat_to_matrix(torch.tensor(gs.quaternion_wxyz, dtype=f)),
                      torch.tensor(gs.joint_values, dtype=f), torch.tensor(gs.contact_indices),
                      torch.tensor(gs.contact_normals, dtype=f), hand.grasp_mask(gs.grasp_type).frozen_joints, cfg)
    pre, sq = st.pregrasp.numpy(), st.squeeze.numpy()
    new = replace(gs, pregrasp_joint_values=pre, squeeze_joint_values=sq,
                  pregrasp_mujoco_qpos=np.asarray(hand.to_mujoco_qpos(st.pregrasp), dtype=np.float64),
                  squeeze_mujoco_qpos=np.asarray(hand.to_mujoco_qpos(st.squeeze), dtype=np.float64))
    meta = dict(read_meta(run / "grasps.h5")["config"])
    meta["restaged"] = {"from": str(run), "stages": asdict(cfg), "script": "benchmarks/restage_squeeze.py"}
    shutil.copytree(run, dst)
    write_grasp_set(dst / "grasps.h5", new, meta)
    verify_tree(dst)
    old = gs.squeeze_joint_values if gs.squeeze_joint_values is not None else gs.joint_values
    return {"run": str(run), "out": str(dst), "hand": gs.hand_name, "n": gs.n_grasps,
            "squeeze_offset_rad_median": float(np.median(np.abs(sq - gs.joint_values))),
            "old_squeeze_offset_rad_median": float(np.median(np.abs(old - gs.joint_values)))}


def main() -> None:
    from graspsmith.errors import GraspsmithError
    from graspsmith.rigid.stages import SQUEEZE_RULES, STIFFNESS_SOURCES, StageCfg

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path, help="finished rigid generate run directories")
    ap.add_argument("--out", required=True, type=Path, help="where the re-staged copies go")
    ap.add_argument("--squeeze", choices=SQUEEZE_RULES, default="wrench")
    ap.add_argument("--squeeze-depth", type=float, default=StageCfg.squeeze_depth, help="geometric [m]")
    ap.add_argument("--squeeze-force", type=float, default=StageCfg.squeeze_force, help="wrench: per contact [N]")
    ap.add_argument("--force-fraction", type=float, default=StageCfg.force_fraction,
                    help="wrench: share of each actuator's force range")
    ap.add_argument("--stiffness", choices=STIFFNESS_SOURCES, default=StageCfg.stiffness,
                    help="wrench: the model's actuators, or per joint the softer of those and the stated servo")
    ap.add_argument("--pregrasp-distance", type=float, default=StageCfg.pregrasp_distance, help="[m]")
    args = ap.parse_args()
    try:
        cfg = StageCfg(squeeze_depth=args.squeeze_depth, pregrasp_distance=args.pregrasp_distance,
                       squeeze=args.squeeze, squeeze_force=args.squeeze_force, force_fraction=args.force_fraction,
                       stiffness=args.stiffness)
        args.out.mkdir(parents=True, exist_ok=True)
        for run in args.runs:
            print(json.dumps(restage(run.resolve(), args.out.resolve(), cfg)), flush=True)
    except GraspsmithError as exc:
        sys.exit(f"error: {exc}")


if __name__ == "__main__":
    main()
