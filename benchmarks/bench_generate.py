"""End-to-end grasp synthesis speed: seconds per generated grasp.

Runs `synthesize` for each hand at the reference schedule (batch 32, 7000 steps by
default) on one object, with 2 torch threads, and prints seconds per step and per grasp,
plus the share of time in each part of one energy evaluation.

    python benchmarks/bench_generate.py --hands allegro shadow --steps 7000
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import torch

from graspsmith.rigid.optimize.mala_cfg import MalaCfg
from graspsmith.rigid.synthesize import GraspSynthesizer
from graspsmith.rigid.synthesize_cfg import SynthesisCfg


def profile_energy(syn: GraspSynthesizer, batch: int, reps: int = 20) -> dict:
    """Median time of the energy's parts for one batch (forward + backward)."""
    gen = torch.Generator().manual_seed(0)
    pose, idx = syn.init.sample(batch, gen)
    hand, obj = syn.hand, syn.obj
    from graspsmith.rigid.energy.force_closure import force_closure_energy

    x = pose.flat().detach().requires_grad_(True)
    parts: dict[str, list[float]] = {}

    def timed(name, fn):
        t = time.perf_counter()
        r = fn()
        parts.setdefault(name, []).append(time.perf_counter() - t)
        return r

    from graspsmith.rigid.pose import HandPose

    for _ in range(reps):
        p = HandPose.from_flat(x)
        fk = timed("fk", lambda: hand.forward_kinematics(p.translation, p.rotation, p.q))
        cp, cn = timed("contacts", lambda: hand.contact_candidates(fk))
        g = idx.unsqueeze(-1).expand(-1, -1, 3)
        pts = cp.gather(1, g)
        sd = timed("sdf_exact", lambda: obj.signed_distance(pts))
        timed("force_closure", lambda: force_closure_energy(pts, sd.normal, obj.center, syn.cfg.energy.force_closure))
        c, r = timed("spheres", lambda: hand.collision_spheres(fk))
        surf = timed("surface_pts", lambda: hand.surface_points(fk))
        timed("sdf_grid", lambda: obj.signed_distance_grid(surf))
        t = time.perf_counter()
        e = syn.energy(p, idx).total.sum()
        parts.setdefault("energy_total_fwd", []).append(time.perf_counter() - t)
        t = time.perf_counter()
        e.backward()
        parts.setdefault("energy_total_bwd", []).append(time.perf_counter() - t)
        x.grad = None
    return {k: sorted(v)[len(v) // 2] * 1e3 for k, v in parts.items()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hands", nargs="+", default=["allegro", "shadow"])
    ap.add_argument("--object", default="ycb:006_mustard_bottle")
    ap.add_argument("--steps", type=int, default=7000)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, object {args.object}, "
          f"batch {args.batch}, steps {args.steps}")
    for hand in args.hands:
        cfg = SynthesisCfg(hand=hand, object=args.object, num_grasps=args.batch, batch_size=args.batch,
                           mala=replace(MalaCfg(), n_steps=args.steps), checkpoint_every=0)
        syn = GraspSynthesizer(cfg)
        prof = profile_energy(syn, args.batch)
        print(f"\n[{hand}] energy parts (ms, median, batch {args.batch}): "
              + ", ".join(f"{k} {v:.2f}" for k, v in prof.items()))
        t = time.perf_counter()
        gs = syn.run_batch(0, args.batch)
        dt = time.perf_counter() - t
        e = gs.energies
        print(f"[{hand}] {args.steps} steps: {dt:.1f} s total, {1e3 * dt / max(args.steps, 1):.2f} ms/step, "
              f"{dt / args.batch:.2f} s/grasp; median E_total {float(sorted(e['total'])[len(e['total']) // 2]):.3f}, "
              f"median E_qp {float(sorted(e['qp'])[len(e['qp']) // 2]):.4f}, "
              f"median E_dis {float(sorted(e['dis'])[len(e['dis']) // 2]):.4f}")


if __name__ == "__main__":
    main()
