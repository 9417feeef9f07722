"""``graspsmith cloth train``: train the GraphSAGE grasp estimator on simulated samples."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train", help="train the GNN grasp estimator on simulated cloth samples (resumable)",
        description="Builds one graph per sample in --data (mesh graph or a graph of the depth "
                    "camera's point cloud), labels its nodes from the key clusters, their "
                    "Algorithm 1 scores and the grasp checker, and trains a GraphSAGE network. "
                    "Writes model.pt (lowest validation loss), checkpoint.pt, history.json, "
                    "loss.png and train.json into --out; rerunning resumes (a larger --epochs "
                    "continues the run).",
    )
    p.add_argument("--data", required=True, help="directory of sample_*.h5 (cloth simulate --out)")
    p.add_argument("--val", default=None, help="validation samples (default: hold out --val-fraction of --data)")
    p.add_argument("--out", required=True, help="model directory")
    p.add_argument("--input", dest="input_mode", choices=("mesh", "pointcloud"), default="mesh",
                   help="graph of the simulated mesh (thesis) or of the partial point cloud")
    p.add_argument("--epochs", type=int, default=None,
                   help="passes over the training graphs (default: those of the published "
                        "models, 80 for mesh and 50 for point-cloud graphs)")
    p.add_argument("--lr", type=float, default=3e-3)
    p.add_argument("--batch", type=int, default=8, help="graphs per optimiser step")
    p.add_argument("--hidden", type=int, default=64)
    p.add_argument("--layers", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--val-fraction", type=float, default=0.1,
                   help="held out of --data for validation when no --val is given (published "
                        "models: 0.1)")
    p.add_argument("--class-weight-power", type=float, default=1.0,
                   help="group class weights (1 / frequency)^POWER: 1 inverse frequency (the "
                        "published models, the shipped towel mesh models), 0.5 its square root "
                        "(the shipped camera and T-shirt models: sharper key calls), 0 unweighted")
    p.add_argument("--no-augment", action="store_true",
                   help="no random yaw / mirror of the training graphs")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import sys

    import torch

    from graspsmith.cloth.estimate.train import TrainCfg, train

    torch.set_num_threads(max(1, args.threads))
    cfg = TrainCfg(input_mode=args.input_mode, epochs=args.epochs, lr=args.lr,
                   batch_graphs=args.batch, hidden=args.hidden, layers=args.layers, seed=args.seed,
                   val_fraction=args.val_fraction, augment=not args.no_augment,
                   class_weight_power=args.class_weight_power)
    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        def progress(it):
            return tqdm(it, total=cfg.epochs, desc=f"cloth train {cfg.input_mode}", unit="epoch")

    res = train(args.data, args.out, cfg, val=args.val, progress=progress)
    last = res.history[-1] if res.history else {}
    print(f"{res.model}: {len(res.history)} epochs (resumed after {res.resumed_from}), best epoch "
          f"{res.best_epoch}, last train loss {last.get('train_loss', float('nan')):.4f}, val loss "
          f"{last.get('val_loss') if last.get('val_loss') is None else round(last['val_loss'], 4)}; "
          f"graphs {res.data_seconds:.1f} s, training {res.train_seconds:.1f} s", file=sys.stdout)
    return 0
