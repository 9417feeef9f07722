"""How well does the camera free-space screen predict the simulator's grasp checker?

For every stored sample of ``--data``, the point-cloud GNN's ``--top`` best nodes are tried
with the predicted closing axis and the one perpendicular to it (as ``predict_grasps`` does
when screening). Each grasp is judged twice: by
:func:`graspsmith.cloth.estimate.free_space.camera_screen` on the sample's depth view (what
the robot can know) and by :func:`graspsmith.cloth.evaluate.grasp.check_grasp` on the
simulator's mesh (the evaluator's verdict). Prints the confusion counts, the screen's
precision and recall, and how often the first grasp per sample that the screen passes is
accepted by the checker.

    python benchmarks/cloth_camera_screen.py --model MODEL.pt --data HELDOUT_DIR [--top 30]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True, help="a point-cloud GNN model file")
    ap.add_argument("--data", required=True, help="directory of stored samples")
    ap.add_argument("--top", type=int, default=30, help="best nodes tried per sample")
    args = ap.parse_args()

    from graspsmith.cloth.estimate.free_space import DepthView, camera_screen, swept_samples
    from graspsmith.cloth.estimate.gnn import (
        graph_for,
        graspability,
        load_model,
        node_poses,
        run_network,
    )
    from graspsmith.cloth.evaluate.grasp import check_grasp
    from graspsmith.cloth.evaluate.gripper import ParallelJawGripper
    from graspsmith.cloth.evaluate.samples import iter_samples
    from graspsmith.errors import GraspsmithError

    est = load_model(args.model)
    if est.input_mode != "pointcloud":
        raise SystemExit(f"{args.model}: a {est.input_mode} model; the screen is for point-cloud models")
    grip = ParallelJawGripper()
    samples_ = swept_samples(grip)
    conf = np.zeros((2, 2), np.int64)  # [checker accepts][screen passes]
    first_n = first_ok = skipped = n = 0
    t0 = time.perf_counter()
    for s in iter_samples(args.data):
        if s.state is None:
            skipped += 1
            continue
        try:
            g = graph_for(est, None, s.point_cloud, 0.0)
        except GraspsmithError:
            skipped += 1
            continue
        n += 1
        prob, score, d = run_network(est, g)
        gr = graspability(est, prob, score)
        view = DepthView.from_cloud(s.point_cloud)
        first = True
        for i in np.argsort(-gr, kind="stable")[: args.top]:
            for pose in node_poses(g, int(i), d[i]):
                ok = check_grasp(s.state, pose, grip, 0.0).success
                passed = camera_screen(view, pose, grip, 0.0, samples_) == ""
                conf[int(ok), int(passed)] += 1
                if passed and first:
                    first, first_n, first_ok = False, first_n + 1, first_ok + int(ok)
    print(f"{n} samples ({skipped} without a usable cloud), {conf.sum()} grasps, "
          f"{time.perf_counter() - t0:.0f} s")
    print(f"checker accepts {conf[1].sum()}, screen passes {conf[:, 1].sum()}; "
          f"both {conf[1, 1]}, screen only {conf[0, 1]}, checker only {conf[1, 0]}")
    print(f"precision {conf[1, 1] / max(1, conf[:, 1].sum()):.3f}, "
          f"recall {conf[1, 1] / max(1, conf[1].sum()):.3f}; "
          f"first passed grasp accepted on {first_ok} of {first_n} samples")


if __name__ == "__main__":
    main()
