"""Fixtures shared by the evaluation tests."""

from __future__ import annotations

import pytest

from graspsmith.rigid.optimize.mala_cfg import MalaCfg
from graspsmith.rigid.optimize.refine_cfg import RefineCfg
from graspsmith.rigid.synthesize import synthesize
from graspsmith.rigid.synthesize_cfg import SynthesisCfg


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """A finished run directory: three Robotiq 2F-85 grasps on a box after 30 sampler steps
    (made once per session; tests copy it before changing it)."""
    out = tmp_path_factory.mktemp("runs") / "gripper"
    cfg = SynthesisCfg(hand="robotiq_2f85", object="primitive:box:x=0.05,y=0.04,z=0.06", num_grasps=3,
                       batch_size=3, n_contacts=4, mala=MalaCfg(n_steps=30, reset_period=10, no_reset_window=10),
                       refine=RefineCfg(n_steps=5))
    synthesize(cfg, out=out)
    return out
