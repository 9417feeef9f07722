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


def _median_ms(fn, reps: int) -> float:
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1e3 * sorted(times)[len(times) // 2]


def profile_energy(syn: GraspSynthesizer, batch: int, reps: int = 20) -> dict:
    """Median forward+backward time [ms] of each energy part, in isolation, for one batch."""
    from graspsmith.rigid.energy.force_closure import force_closure_energy
    from graspsmith.rigid.energy.penetration import object_in_hand_energy, self_penetration_energy
    from graspsmith.rigid.pose import HandPose

    gen = torch.Generator().manual_seed(0)
    pose, idx = syn.init.sample(batch, gen)
    hand, obj = syn.hand, syn.obj
    x0 = pose.flat().detach()
    with torch.no_grad():
        p0 = HandPose.from_flat(x0)
        fk0 = hand.forward_kinematics(p0.translation, p0.rotation, p0.q)
        cp0 = hand.contact_candidates(fk0)[0].gather(1, idx.unsqueeze(-1).expand(-1, -1, 3))
        nrm0 = obj.signed_distance(cp0).normal
        surf0 = hand.surface_points(fk0)
        hp0 = hand.hand_points(p0.translation, p0.rotation, p0.q)

    def fk_part():
        x = x0.clone().requires_grad_(True)
        p = HandPose.from_flat(x)
        hp = hand.hand_points(p.translation, p.rotation, p.q)
        sum(v.sum() for v in vars(hp).values()).backward()

    def penetration():
        c = hp0.sphere_centers.clone().requires_grad_(True)
        e = object_in_hand_energy(syn.energy.object_points, c, hand.sphere_radii, syn.energy.object_clusters)
        (e + self_penetration_energy(c, hand.sphere_radii, hand.self_collision_pairs)).sum().backward()

    def sdf_exact():
        q = cp0.clone().requires_grad_(True)
        obj.signed_distance(q).distance.sum().backward()

    def sdf_grid():
        q = surf0.clone().requires_grad_(True)
        obj.signed_distance_grid(q).sum().backward()

    def fc():
        q = cp0.clone().requires_grad_(True)
        n = nrm0.clone().requires_grad_(True)
        force_closure_energy(q, n, obj.center, syn.cfg.energy.force_closure).energy.sum().backward()

    def total():
        x = x0.clone().requires_grad_(True)
        syn.energy(HandPose.from_flat(x), idx).total.sum().backward()

    return {name: _median_ms(fn, reps) for name, fn in
            [("fk+points", fk_part), ("sdf_exact", sdf_exact), ("sdf_grid", sdf_grid),
             ("penetration", penetration), ("force_closure", fc), ("energy_total", total)]}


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
        print(f"\n[{hand}] forward+backward (ms, median, batch {args.batch}): "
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
