"""Cost and effect of the refinement's self-contact phase on a run's grasps.

Usage::

    python benchmarks/bench_self_contact.py RUN [--threads 1]

``RUN`` is a ``rigid generate`` run directory. Its stored grasps are the state after the
whole refinement; to time the phase on grasps that need it, make the run with
``--self-contact-steps 0`` (the phase switched off), e.g.::

    python -m graspsmith rigid generate --hand leap --object ycb:011_banana --num-grasps 16 \
        --batch-size 16 --self-contact-steps 0 --out runs/leap_banana_nophase

Prints the grasps in which MuJoCo finds a hand-hand contact over the phase's threshold, the
phase's wall time (one call on all of them, as the refinement runs it), seconds per grasp
that needed it, and MuJoCo's deepest self-contact and D before and after, per grasp.
"""

from __future__ import annotations

import argparse
import time

import h5py
import numpy as np
import torch


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)

    from graspsmith.geometry.rotations import matrix_to_rot6d, quat_to_matrix
    from graspsmith.rigid.optimize.refine import _self_contact_phase, refinement_energy
    from graspsmith.rigid.pose import HandPose
    from graspsmith.rigid.synthesize import GraspSynthesizer
    from graspsmith.rigid.synthesize_cfg import SynthesisCfg

    with h5py.File(f"{args.run}/grasps.h5") as f:
        a = dict(f.attrs)
        n = int(a["n_grasps"])
        cfg = SynthesisCfg(hand=str(a["hand_name"]), object=str(a["object_id"]), scale=float(a["object_scale"]),
                           grasp_type=str(a["grasp_type"]), num_grasps=n, batch_size=max(n, 2))
        s = GraspSynthesizer(cfg)
        kw = s.hand.cfg.kw
        rot = quat_to_matrix(torch.as_tensor(f["quaternion_wxyz"][()], **kw))
        pose = HandPose(torch.as_tensor(f["translation"][()], **kw), matrix_to_rot6d(rot),
                        torch.as_tensor(f["joint_values"][()], **kw))
        idx = torch.as_tensor(f["contact_indices"][()], dtype=torch.long)
    rc = cfg.refine
    before_self = s.self_gauge(pose.q)
    before_d = s.gauge(pose.translation, pose.rotation, pose.q)
    need = int((before_self > rc.self_target).sum())
    t0 = time.perf_counter()
    x = _self_contact_phase(s.energy, refinement_energy(s.energy, rc), pose.flat().detach(), idx, s.frozen_dims,
                            rc, s.gauge, s.self_gauge)
    dt = time.perf_counter() - t0
    p = HandPose.from_flat(x)
    after_self = s.self_gauge(p.q)
    after_d = s.gauge(p.translation, p.rotation, p.q)
    print(f"{cfg.hand} on {cfg.object}: {n} grasps, {need} with a self-contact over "
          f"{rc.self_target * 1e3:.1f} mm; phase {dt:.1f} s wall ({args.threads} thread(s)), "
          f"{dt / max(need, 1):.2f} s per grasp that needed it ({rc.self_steps} steps)")
    print(f"self-contact > 1 mm: {int((before_self > 1e-3).sum())} -> {int((after_self > 1e-3).sum())}; "
          f"max {before_self.max() * 1e3:.1f} -> {after_self.max() * 1e3:.1f} mm; "
          f"D max {before_d.max() * 1e3:.2f} -> {after_d.max() * 1e3:.2f} mm")
    for i in np.nonzero(before_self > rc.self_target)[0]:
        print(f"  grasp {i}: self {before_self[i] * 1e3:5.1f} -> {after_self[i] * 1e3:5.1f} mm, "
              f"D {before_d[i] * 1e3:.2f} -> {after_d[i] * 1e3:.2f} mm")


if __name__ == "__main__":
    main()
