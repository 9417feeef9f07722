"""Physics evaluation: speed per grasp and the protocol's sensitivity to its settings.

For finished run directories, prints for the `graspqp` protocol (and `dexgraspbench` with
``--all-protocols``) the success rate, the share holding one direction of each axis pair,
and the evaluation time per grasp per core, at the default settings and under squeeze
x0 / x1 / x2, force 3 / 5 N and friction 0.5 / 1.0 (so the protocol is visibly not tuned
to flatter the grasps). One process, one core.

    python benchmarks/bench_evaluate.py runs/allegro runs/shadow
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from graspsmith.objects import load_object
from graspsmith.rigid.evaluate.evaluate_cfg import ProtocolCfg, servo_for
from graspsmith.rigid.evaluate.object_collision import convex_decomposition
from graspsmith.rigid.evaluate.runner import _object_spec, grasp_inputs, load_run
from graspsmith.rigid.evaluate.scene import build_scene
from graspsmith.rigid.evaluate.trial import run_trial
from graspsmith.rigid.run_hand import run_hand_spec

VARIANTS = {
    "default": {},
    "squeeze x0": {"squeeze_scale": 0.0},
    "squeeze x2": {"squeeze_scale": 2.0},
    "force 5 N": {"force": 5.0},
    "friction 0.5": {"friction": 0.5},
    "friction 1.0": {"friction": 1.0},  # graspqp's default; dexgraspbench's is 0.6
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--all-protocols", action="store_true")
    args = ap.parse_args()
    protocols = ["graspqp", "dexgraspbench"] if args.all_protocols else ["graspqp"]
    print(f"{'run':28s} {'protocol':14s} {'variant':14s} {'success':>8s} {'any-axis':>9s} {'s/grasp':>8s}")
    for path in args.runs:
        run = load_run(path, path)
        gs = run.grasps
        obj = load_object(_object_spec(gs), scale=gs.object_scale)
        dec = convex_decomposition(obj.mesh)
        spec = run_hand_spec(run.path, gs.hand_name)
        inputs = grasp_inputs(gs, spec)
        for pname in protocols:
            for label, kw in VARIANTS.items():
                if pname == "dexgraspbench" and "force" in kw:
                    continue  # its force is 10 x mass
                proto = ProtocolCfg.named(pname, **kw)
                scene = build_scene(run.hand_xml, gs.joint_names, dec, proto, servo_for(spec))
                t0 = time.perf_counter()
                res = [run_trial(scene, g, proto) for g in inputs]
                dt = (time.perf_counter() - t0) / len(inputs)
                ok = np.mean([r.success for r in res])
                pair = np.mean([r.success_any_axis for r in res])
                print(f"{str(path)[-28:]:28s} {pname:14s} {label:14s} {ok:8.3f} {pair:9.3f} {dt:8.3f}", flush=True)


if __name__ == "__main__":
    main()
