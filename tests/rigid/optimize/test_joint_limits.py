"""Grasps stay inside their hand's joint limits: the sampler and the refinement project the
joints onto ``[lower, upper]`` (the joint energy term alone is soft), and a grasp outside
them is never written. Found by an outside judge (MuJoCo enforces the joint range, so a
stored grasp outside it is one the simulated hand cannot take)."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from graspsmith.errors import GraspsmithError
from graspsmith.hands import load_hand
from graspsmith.rigid.optimize.mala_cfg import MalaCfg
from graspsmith.rigid.optimize.refine_cfg import RefineCfg
from graspsmith.rigid.synthesize import GraspSynthesizer
from graspsmith.rigid.synthesize_cfg import SynthesisCfg


def test_clamp_projects_onto_the_box_and_violation_measures_the_excess():
    hand = load_hand("shadow")
    lo, hi = hand.lower, hand.upper
    q = torch.stack([lo - 0.3, hi + 0.1, 0.5 * (lo + hi)])
    c = hand.clamp(q.double())
    assert c.dtype == torch.float64
    torch.testing.assert_close(c, torch.stack([lo, hi, 0.5 * (lo + hi)]).double())
    torch.testing.assert_close(hand.limit_violation(q), torch.tensor([0.3, 0.1, 0.0]), atol=1e-6, rtol=0)


@pytest.fixture(scope="module")
def shadow_run():
    # Large MALA* steps (the default step size x 20): the soft joint term cannot hold them,
    # so before the projection many grasps left the limits within a few steps.
    mala = replace(MalaCfg(n_steps=8), step_size=MalaCfg().step_size * 20, reset=False)
    cfg = SynthesisCfg(hand="shadow", object="ycb:006_mustard_bottle", num_grasps=6, batch_size=6, seed=3,
                       dtype="float32", checkpoint_every=0, mala=mala, refine=RefineCfg(n_steps=3, dense_steps=0))
    syn = GraspSynthesizer(cfg)
    return syn, syn.run_batch(0, cfg.batch_size)


def test_every_stored_grasp_pregrasp_and_squeeze_is_within_the_limits(shadow_run):
    syn, gs = shadow_run
    lo, hi = syn.hand.lower.double().numpy(), syn.hand.upper.double().numpy()
    for name in ("joint_values", "pregrasp_joint_values", "squeeze_joint_values"):
        v = getattr(gs, name)
        assert v.shape == (6, syn.hand.n_dof)
        assert (v >= lo).all() and (v <= hi).all(), (name, float((lo - v).max()), float((v - hi).max()))


def test_a_grasp_outside_the_limits_is_refused(shadow_run):
    syn, _ = shadow_run
    sampler = syn.sampler(0, 2)
    sampler.x[0, -1] = syn.hand.upper[-1] + 0.2  # as if a step had escaped the box
    with pytest.raises(GraspsmithError, match="outside the joint limits"):
        syn.to_grasp_set(sampler, first_id=0, seed=0)
