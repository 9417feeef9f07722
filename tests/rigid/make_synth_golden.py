"""Write the stored synthesis run ``tests/data/golden/synth_allegro_seed0.h5`` (+ ``.meta.json``).

The file pins the results of the whole rigid pipeline (hand points, SDF, energy, QP,
MALA* with resets): ``tests/rigid/test_synth_golden.py`` reruns the same configuration and
requires the same grasps. A refactor must leave it passing unchanged. Regenerate it only
for a deliberate change of results (a new energy term, a changed default, ...), from the
repository root, and commit the output together with that change:

    python tests/rigid/make_synth_golden.py
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import torch

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden" / "synth_allegro_seed0.h5"
STEPS = 20


def golden_cfg():
    from graspsmith.rigid.optimize.mala_cfg import MalaCfg
    from graspsmith.rigid.optimize.refine_cfg import RefineCfg
    from graspsmith.rigid.synthesize_cfg import SynthesisCfg

    # 20 steps with the reset schedule scaled as for a short run (a reset check every 2
    # steps, none in the last 3; = MalaCfg().for_steps(20)), so resets are pinned too.
    mala = replace(MalaCfg(n_steps=STEPS), reset_period=2, no_reset_window=3)
    return SynthesisCfg(hand="allegro", object="ycb:006_mustard_bottle", num_grasps=4, batch_size=4,
                        seed=0, dtype="float32", checkpoint_every=0, mala=mala,
                        refine=RefineCfg(n_steps=5))


def run():
    from graspsmith.rigid.synthesize import synthesize

    return synthesize(golden_cfg())


def main() -> int:
    from graspsmith.data.grasp_io import write_grasp_set

    torch.set_num_threads(2)  # as in the tests (tests/conftest.py)
    result = run()
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    write_grasp_set(GOLDEN, result.grasps, {"config": golden_cfg().to_dict()})
    print(f"wrote {GOLDEN}", file=sys.stderr)  # noqa: T201 - a script
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
