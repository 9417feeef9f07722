"""Latency of the GNN grasp estimator per cloth graph (target <= 20 ms on 2 CPU cores).

For each model and a stored sample: the graph construction (``graph_for``), the network
alone on the prepared graph (``run_network``), and the whole ``predict_grasps`` (graph
construction + network + choice of two grasps): median and minimum wall time and median
CPU time (all threads of the process; less sensitive to other load on a shared machine)
over ``--repeats`` runs, with ``--threads`` torch threads. Without ``--models``, untrained
networks of the default shape (``GNNCfg()``, as ``cloth train`` builds them) are timed in
both input modes: the latency does not depend on the weights.

    python benchmarks/bench_cloth_gnn.py --sample runs/test_towel/sample_000000.h5 \\
        --models runs/gnn_mesh/model.pt runs/gnn_pointcloud/model.pt

A sample whose camera saw more than 2,048 points gives the largest point-cloud graph.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np


def _untrained(out: Path, cloth_type: str) -> list[str]:
    import torch

    from graspsmith.cloth.estimate.gnn import GNNCfg, build_network, save_model
    from graspsmith.cloth.estimate.graph import GROUPS, N_FEATURES_BY_MODE

    torch.manual_seed(0)
    paths = []
    for mode in ("mesh", "pointcloud"):
        cfg = GNNCfg(n_features=N_FEATURES_BY_MODE[mode], n_groups=len(GROUPS[cloth_type]))
        path = out / mode / "model.pt"
        path.parent.mkdir(parents=True)
        save_model(path, build_network(cfg), cfg, cloth_type=cloth_type, input_mode=mode,
                   graph_cfg={"k_graph": 8, "max_nodes": 2048}, train_cfg={}, history=[])
        paths.append(str(path))
    return paths


def _timed(fn, repeats: int) -> tuple[list[float], list[float]]:
    wall, cpu = [], []
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return wall, cpu


def _ms(wall: list[float], cpu: list[float]) -> str:
    """``wall median / min | CPU median`` [ms]: two table cells."""
    return f"{1e3 * np.median(wall):.1f} / {1e3 * min(wall):.1f} | {1e3 * np.median(cpu):.1f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sample", required=True)
    ap.add_argument("--models", nargs="+", default=None,
                    help="model files (default: untrained default-shape models, both modes)")
    ap.add_argument("--repeats", type=int, default=50)
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    args = ap.parse_args()

    import torch

    from graspsmith.cloth.estimate.gnn import graph_for, load_model, predict_grasps, run_network
    from graspsmith.cloth.sample_format import read_sample

    torch.set_num_threads(args.threads)
    s = read_sample(args.sample)
    tmp = tempfile.TemporaryDirectory()
    models = args.models or _untrained(Path(tmp.name), s.state.asset.cloth_type)
    load0 = os.getloadavg()[0]
    print("| model | input | nodes | edges | graph wall median / min [ms] | graph CPU [ms] | "
          "network wall median / min [ms] | network CPU [ms] | "
          "predict_grasps wall median / min [ms] | predict_grasps CPU [ms] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for m in models:
        est = load_model(m)
        g = graph_for(est, s.state, s.point_cloud)
        predict_grasps(est, state=s.state, point_cloud=s.point_cloud)  # warm up
        graph = _timed(lambda est=est: graph_for(est, s.state, s.point_cloud), args.repeats)
        net = _timed(lambda est=est, g=g: run_network(est, g), args.repeats)
        full = _timed(lambda est=est: predict_grasps(est, state=s.state, point_cloud=s.point_cloud),
                      args.repeats)
        name = m if args.models else f"untrained {est.input_mode}"
        print(f"| {name} | {est.input_mode} | {len(g.positions)} | {g.edge_index.shape[1]} | "
              f"{_ms(*graph)} | {_ms(*net)} | {_ms(*full)} |")
    print(f"\n{os.cpu_count()} cores, {args.threads} torch thread(s), {args.repeats} repeats, "
          f"load average {load0:.2f} before / {os.getloadavg()[0]:.2f} after the run")
    tmp.cleanup()


if __name__ == "__main__":
    main()
