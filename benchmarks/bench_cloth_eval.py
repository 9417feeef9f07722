"""Seconds per dual-arm cloth-evaluation trial, per cloth type and reference method.

Simulates ``--num`` crumpled samples per cloth type with Blender (``cloth simulate``'s batch
runner, reused when already there), then evaluates the ``oracle`` and ``random`` methods on
them (grasp check, lift-and-stretch in Blender, coverage) into fresh report directories, and
prints a Markdown table: trials, wall seconds per trial (mean / median), of which
simulation, CPU seconds per trial (all threads of this process), grasp success rate and
mean coverage.

    python benchmarks/bench_cloth_eval.py --num 4 --work /tmp/bench_cloth_eval
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import time
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--num", type=int, default=4, help="crumpled samples per cloth type")
    ap.add_argument("--types", nargs="+", default=["towel", "towel_large", "tshirt"])
    ap.add_argument("--methods", nargs="+", default=["oracle", "random"])
    ap.add_argument("--resolution", type=int, default=30)
    ap.add_argument("--work", default="/tmp/bench_cloth_eval", help="data + report scratch dir")
    args = ap.parse_args()

    from graspsmith.cloth.evaluate.eval_cfg import ClothEvalCfg
    from graspsmith.cloth.evaluate.runner import evaluate
    from graspsmith.cloth.evaluate.samples import iter_samples
    from graspsmith.cloth.methods import make_method
    from graspsmith.cloth.simulate.batch import SimBatchCfg, run_batch

    work = Path(args.work)
    rows = []
    for ct in args.types:
        data = work / "data" / ct
        t0 = time.perf_counter()
        res = run_batch(SimBatchCfg(cloth_type=ct, resolution=args.resolution), data, args.num,
                        workers=1, progress=False)
        sim_s = time.perf_counter() - t0
        print(f"{ct}: {len(res.computed)} samples simulated in {sim_s:.1f} s "
              f"({len(res.skipped)} reused, {len(res.failed)} failed)", flush=True)
        for name in args.methods:
            out = work / "reports" / f"{ct}_{name}"
            shutil.rmtree(out, ignore_errors=True)
            rep = evaluate(make_method(name), iter_samples(data), ClothEvalCfg(render=0), out=out)
            ok = [r for r in rep.records if r.status == "ok"]
            wall = np.array([r.wall_time for r in ok])
            sim = np.array([r.sim_time for r in ok])
            cpu = np.array([r.cpu_time for r in ok])
            m = rep.metrics
            rows.append((ct, name, len(ok), wall.mean(), np.median(wall), sim.mean(), cpu.mean(),
                         m["n_stretched"], m["grasp_success_rate"], m["coverage_mean"],
                         m["n_sim_errors"] + m["n_errors"]))
            print(f"  {name}: {len(ok)} trials, {wall.mean():.2f} s/trial", flush=True)
    print()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"resolution {args.resolution}, {args.num} samples per type")
    print()
    print("| cloth | method | trials | s/trial mean | s/trial median | of which sim [s] | "
          "CPU s/trial | stretched | grasp success | coverage mean | failures |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]:.2f} | {r[4]:.2f} | {r[5]:.2f} | {r[6]:.2f} | "
              f"{r[7]} | {r[8]:.2f} | {r[9]:.3f} | {r[10]} |")


if __name__ == "__main__":
    main()
