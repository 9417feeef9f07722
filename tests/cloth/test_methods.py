"""The cloth-method registry: a method added from outside the package in one line, the CLI
built from the registry, ``cloth predict`` for every method, and exploded stretches counted
as failed trials."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
import pytest

from graspsmith.cli.main import main as cli_main
from graspsmith.cloth.assets import make_cloth
from graspsmith.cloth.camera import DepthCamera, render_point_cloud
from graspsmith.cloth.evaluate.analytic import flat_state, folded_in_half
from graspsmith.cloth.evaluate.grasp import REASON_EMPTY, check_grasp, holds_one_layer
from graspsmith.cloth.evaluate.gripper import GraspPose, ParallelJawGripper
from graspsmith.cloth.evaluate.metrics import compute_metrics
from graspsmith.cloth.evaluate.records import TrialRecord
from graspsmith.cloth.methods import (
    GraspProposal,
    MethodOption,
    Observation,
    OracleMethod,
    method_names,
    register_method,
    unregister_method,
)
from graspsmith.cloth.sample_format import write_sample
from graspsmith.cloth.types import ClothState
from graspsmith.errors import ConfigError

CAM = DepthCamera(width=80, height=60)


@dataclass(frozen=True)
class BesideTheCloth:
    """A tiny method from outside the package: both grasps ``gap`` beyond the cloth's -x edge
    (the checker finds no cloth between the jaws, so no simulator is needed)."""

    gap: float = 0.1
    name: str = field(default="beside", init=False)

    def propose(self, obs: Observation) -> GraspProposal:
        v = obs.state.vertices
        p = np.array([v[:, 0].min() - self.gap, v[:, 1].mean(), obs.table_z])
        pose = GraspPose.top_down(p, float(obs.rng.uniform(0.0, np.pi)))
        return GraspProposal(poses=(pose, pose), target_vertices=np.array([-1, -1]),
                             labels=("beside", "beside"))


@pytest.fixture
def beside():
    register_method("beside", BesideTheCloth, "grasps beside the cloth", options=(MethodOption("--gap", "gap", float, "beside: distance from the edge [m]"),))  # noqa: E501 - the one registration line
    yield
    unregister_method("beside")


def _data(tmp_path, states, name="data"):
    d = tmp_path / name
    d.mkdir()
    for i, st in enumerate(states):
        st = ClothState(st.asset, st.vertices, {"engine": "analytic", "state": "crumpled"})
        write_sample(d / f"sample_{i:06d}.h5", st, render_point_cloud(st.vertices, st.asset.faces, CAM),
                     seed=0, sample_index=i, scores=None)
    return d


@pytest.fixture(scope="module")
def towel():
    return make_cloth("towel", 20)


def test_a_method_registered_outside_the_package_is_evaluated_by_the_cli(tmp_path, towel, beside, capsys):
    assert "beside" in method_names()
    data = _data(tmp_path, [flat_state(towel, z0=0.005), folded_in_half(towel)])
    out = tmp_path / "rep"
    argv = ["cloth", "evaluate", "--method", "beside", "--gap", "0.2", "--data", str(data),
            "--out", str(out), "--no-progress", "--render", "0"]
    assert cli_main(argv) == 0
    recs = [json.loads(x) for x in (out / "trials.jsonl").read_text().splitlines()]
    assert [r["method"] for r in recs] == ["beside", "beside"]
    assert all(r["grasp_reasons"] == [REASON_EMPTY, REASON_EMPTY] for r in recs)
    assert json.loads((out / "run.json").read_text())["config"]["method_config"]["gap"] == 0.2
    # an option of another method is refused with one line
    capsys.readouterr()
    assert cli_main([*argv[:4], "--threshold", "0.16", *argv[4:]]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--threshold is an option of --method pca" in err[0]


def test_registry_refuses_a_taken_name_or_a_clashing_flag(beside):
    with pytest.raises(ConfigError, match="already registered"):
        register_method("beside", BesideTheCloth)
    with pytest.raises(ConfigError, match="--threshold"):
        register_method("other", BesideTheCloth, options=(MethodOption("--threshold", "gap", int),))
    assert "other" not in method_names()


@pytest.mark.parametrize("method", ["pca", "random", "oracle"])
def test_predict_prints_and_draws_two_grasps(tmp_path, method, capsys):
    from graspsmith.cloth.methods import make_method

    st = folded_in_half(make_cloth("towel"))
    data = _data(tmp_path, [st])
    png = tmp_path / "grasps.png"
    assert cli_main(["cloth", "predict", "--method", method, "--sample",
                     str(data / "sample_000000.h5"), "--draw", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == method and out["cloth_type"] == "towel" and out["setting"] == "table"
    assert len(out["grasps"]) == 2 and png.stat().st_size > 1000
    for g in out["grasps"]:
        R = np.array(g["rotation"])
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
        np.testing.assert_allclose(np.array(g["R_thesis"])[:, 0], R[:, 2])  # r_x = approach
        assert 0 <= g["target_vertex"] < len(st.vertices)
    # the same grasps as the method on the same observation
    from graspsmith.cloth.sample_format import read_sample

    s = read_sample(data / "sample_000000.h5")
    prop = make_method(method).propose(Observation(s.state, np.random.default_rng(0),
                                                   ParallelJawGripper(), point_cloud=s.point_cloud,
                                                   camera=s.point_cloud.camera))
    for g, pose in zip(out["grasps"], prop.poses, strict=True):
        np.testing.assert_allclose(g["position"], pose.position)


def test_oracle_grasps_hold_one_layer(towel):
    """On a towel folded in half the oracle's grasps pass the checker and hold one layer."""
    st = folded_in_half(towel)
    g = ParallelJawGripper()
    prop = OracleMethod().propose(Observation(st, np.random.default_rng(0), g))
    for pose, vid in zip(prop.poses, prop.target_vertices, strict=True):
        c = check_grasp(st, pose, g)
        assert c.success and holds_one_layer(st, c.captured, int(vid))


def test_exploded_stretches_are_failed_trials_in_the_means():
    common = dict(grasp_success=[True, True], grasp_reasons=["", ""], target_captured=[True, True],
                  coverage_before=0.3)
    recs = [
        TrialRecord("a", "towel", "m", "ok", coverage=0.9, stretched=True, **common),
        TrialRecord("b", "towel", "m", "sim_error",
                    reason="exploded: an edge stretched to 3.1x its rest length", **common),
        TrialRecord("c", "towel", "m", "sim_error", reason="SimulationError: no engine"),
    ]
    m = compute_metrics(recs)
    assert m["n_trials"] == 2 and m["n_sim_failed"] == 1 and m["n_sim_errors"] == 2
    assert m["trial_failure_reasons"] == {"sim_exploded": 1}
    assert m["coverage_mean"] == pytest.approx((0.9 + 0.3) / 2)  # counted as the cloth lay
    assert m["n_stretched"] == 1 and m["grasp_success_rate"] == 1.0
    assert m["without_sim_failed"] == {"n_trials": 1, "grasp_success_rate": 1.0,
                                       "coverage_mean": 0.9, "coverage_median": 0.9}
