"""Golden proposals of the built-in methods (random, pca, oracle, the oracle without the
second-layer check) on analytic towel states, table and hanging setting.

The records in ``golden/methods.json`` were written by this module's ``_compute`` (run it
as a script to rewrite them, only when a change of results is intended). The trial records of
the refactor that brought the method registry were checked bit for bit against the code
before it (every method, both settings, Blender stretches included)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from graspsmith.cloth.assets import make_cloth
from graspsmith.cloth.camera import DepthCamera, render_point_cloud
from graspsmith.cloth.evaluate.analytic import flat_state, folded_in_half
from graspsmith.cloth.evaluate.gripper import ParallelJawGripper
from graspsmith.cloth.evaluate.hanging import held_grip
from graspsmith.cloth.methods import Observation, make_method
from graspsmith.cloth.simulate.shared import hang_start
from graspsmith.cloth.types import ClothState

GOLDEN = Path(__file__).parent / "golden" / "methods.json"
CAM = DepthCamera(width=80, height=60)
METHODS = {"random": {}, "pca": {"threshold": 0.16}, "oracle": {},
           "oracle_any_layer": {"any_layer": True}}
STATES = ("folded", "ridge", "flat", "hanging")


def _states() -> dict[str, ClothState]:
    towel = make_cloth("towel", 20)
    v = towel.rest_vertices.copy()
    v[:, 2] = 0.04 * np.clip(1 - np.abs(v[:, 0]) / 0.1, 0, None) + 0.002  # a ridge
    corner = int(np.asarray(towel.clusters["C1"])[0])
    hang = hang_start(towel, corner, 1.1, np.random.default_rng(0))
    return {"folded": folded_in_half(towel), "ridge": ClothState(towel, v),
            "flat": flat_state(towel, z0=0.005),
            "hanging": ClothState(towel, hang, {"state": "hanging", "held_vertex": corner})}


def _compute() -> dict:
    g = ParallelJawGripper()
    out = {}
    for sname, st in _states().items():
        pc = render_point_cloud(st.vertices, st.asset.faces, CAM, np.random.default_rng(1))
        for mname, kw in METHODS.items():
            m = make_method(mname.split("_")[0], **kw)
            obs = Observation(st, np.random.default_rng(7), g, point_cloud=pc, camera=CAM)
            if sname == "hanging":
                s = m.propose_second(obs, held_grip(st, g))
                poses, targets, labels = [s.pose], [s.target_vertex], [s.label]
            else:
                p = m.propose(obs)
                poses, targets, labels = list(p.poses), list(p.target_vertices), list(p.labels)
            out[f"{sname}/{mname}"] = {"poses": [q.to_dict() for q in poses],
                                       "targets": [int(t) for t in targets], "labels": labels}
    return out


@pytest.fixture(scope="module")
def computed():
    return _compute()


@pytest.mark.parametrize("key", [f"{s}/{m}" for s in STATES for m in METHODS])
def test_proposals_match_the_golden_records(computed, key):
    want = json.loads(GOLDEN.read_text())[key]
    got = computed[key]
    assert got["targets"] == want["targets"] and got["labels"] == want["labels"]
    for a, b in zip(got["poses"], want["poses"], strict=True):
        torch.testing.assert_close(torch.tensor(a["position"]), torch.tensor(b["position"]),
                                   rtol=0, atol=1e-9)
        torch.testing.assert_close(torch.tensor(a["rotation"]), torch.tensor(b["rotation"]),
                                   rtol=0, atol=1e-9)


if __name__ == "__main__":
    GOLDEN.write_text(json.dumps(_compute(), indent=1, sort_keys=True) + "\n")
