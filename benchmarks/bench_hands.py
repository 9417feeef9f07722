"""FK timing of a hand: ``python benchmarks/bench_hands.py allegro shadow --threads 2``.

Times forward kinematics plus contact candidates (or link poses only, ``--fk-only``)
(forward), and the same followed by a backward pass to root pose and joints
(forward + backward): median and minimum of repeats, CPU.

``--hand-points`` instead times everything the grasp energy needs from the hand
(``HandModel.hand_points``: candidates, normals, link axes, spheres, surface points),
forward + backward, by the fused compiled CPU path and by the torch FK path, side by side.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import torch

from graspsmith.geometry.rotations import random_rotation
from graspsmith.hands.registry import load_hand
from graspsmith.tensor_cfg import TensorCfg


def time_fk(name: str, batch: int, dtype: torch.dtype = torch.float32, repeats: int = 30,
            backward: bool = False, candidates: bool = True) -> tuple[float, float]:
    """(median, min) wall time [ms] of one FK (+ candidates) call, optionally with backward.

    The minimum is the better estimate on a machine shared with other jobs.
    """
    hand = load_hand(name, TensorCfg(dtype=dtype))
    gen = torch.Generator().manual_seed(0)
    q0 = hand.lower + (hand.upper - hand.lower) * torch.rand(batch, hand.n_dof, generator=gen, dtype=dtype)
    R0 = random_rotation(batch, generator=gen, dtype=dtype)
    t0 = torch.randn(batch, 3, generator=gen, dtype=dtype)
    times = []
    for k in range(repeats + 3):
        q, R, t = (x.clone().requires_grad_(backward) for x in (q0, R0, t0))
        start = time.perf_counter()
        fk = hand.forward_kinematics(t, R, q)
        loss = fk.link_pos.sum() + fk.link_rot.sum()
        if candidates:
            pts, nrm = hand.contact_candidates(fk)
            loss = loss + pts.sum() + nrm.sum()
        if backward:
            loss.backward()
        if k >= 3:
            times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times), min(times)


def time_hand_points(name: str, batch: int, fused: bool, repeats: int = 30) -> tuple[float, float]:
    """(median, min) [ms] of ``hand_points`` forward + backward; fused kernel or torch FK."""
    hand = load_hand(name, TensorCfg(dtype=torch.float32))
    gen = torch.Generator().manual_seed(0)
    q0 = hand.lower + (hand.upper - hand.lower) * torch.rand(batch, hand.n_dof, generator=gen)
    R0 = random_rotation(batch, generator=gen)
    t0 = torch.randn(batch, 3, generator=gen)
    times = []
    for k in range(repeats + 3):
        q, R, t = (x.clone().requires_grad_(True) for x in (q0, R0, t0))
        start = time.perf_counter()
        if fused:
            hp = hand.hand_points(t, R, q)
            outs = list(vars(hp).values())
        else:
            fk = hand.forward_kinematics(t, R, q)
            cand, nrm = hand.contact_candidates(fk)
            xaxis = fk.link_rot.index_select(1, hand._cand_link)[..., :, 0]
            outs = [cand, nrm, xaxis, hand.collision_spheres(fk)[0], hand.surface_points(fk)]
        sum(o.sum() for o in outs).backward()
        if k >= 3:
            times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times), min(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("hands", nargs="+")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--batches", type=int, nargs="+", default=[32, 1024])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--fk-only", action="store_true", help="link poses only, no contact candidates")
    ap.add_argument("--hand-points", action="store_true",
                    help="time hand_points (fused CPU kernel vs torch FK path), forward + backward")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    rows = []
    if args.hand_points:
        for name in args.hands:
            for b in args.batches:
                fused = time_hand_points(name, b, True, args.repeats)
                ref = time_hand_points(name, b, False, args.repeats)
                rows.append({"hand": name, "batch": b, "threads": args.threads,
                             "fused_forward_backward_median_ms": round(fused[0], 2),
                             "torch_forward_backward_median_ms": round(ref[0], 2)})
        sys.stdout.write(json.dumps(rows, indent=1) + "\n")
        return 0
    for name in args.hands:
        for b in args.batches:
            cand = not args.fk_only
            fwd = time_fk(name, b, repeats=args.repeats, candidates=cand)
            bwd = time_fk(name, b, repeats=args.repeats, backward=True, candidates=cand)
            rows.append({
                "hand": name, "batch": b, "dtype": "float32", "threads": args.threads,
                "with_candidates": cand,
                "forward_median_ms": round(fwd[0], 2), "forward_min_ms": round(fwd[1], 2),
                "forward_backward_median_ms": round(bwd[0], 2), "forward_backward_min_ms": round(bwd[1], 2),
            })
    sys.stdout.write(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
