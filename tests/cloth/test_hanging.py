"""The competition setting: a towel held up by one gripper, the method picks the second grasp.

The hanging states are :func:`~graspsmith.cloth.simulate.shared.hang_start` sheets (the
simulator's start of a hang: the flat towel turned into a vertical plane below the held
vertex), so no hang simulation is needed; the tests that stretch run Blender on a 12 x 12
towel and are marked ``cloth``.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field

import numpy as np
import pytest

from graspsmith.cloth.assets import make_cloth
from graspsmith.cloth.camera import DepthCamera, render_point_cloud
from graspsmith.cloth.evaluate.eval_cfg import ClothEvalCfg
from graspsmith.cloth.evaluate.grasp import REASON_EMPTY, check_grasp
from graspsmith.cloth.evaluate.gripper import GraspPose, ParallelJawGripper
from graspsmith.cloth.evaluate.hanging import (
    HELD_LABEL,
    REASON_SAME_CLOTH,
    HeldGrip,
    SecondGrasp,
    hanging_lift_height,
    hanging_plane_normal,
    held_grip,
    propose_second,
)
from graspsmith.cloth.evaluate.records import EvalSample
from graspsmith.cloth.evaluate.runner import evaluate
from graspsmith.cloth.methods import Observation, OracleMethod, PCAMethod, RandomMethod
from graspsmith.cloth.simulate.shared import hang_start
from graspsmith.cloth.types import ClothState
from graspsmith.errors import ConfigError

G = ParallelJawGripper()
HEIGHT = 1.1  # [m]: the diamond's lowest corner stays 0.11 m above the table


@pytest.fixture(scope="module")
def towel():
    return make_cloth("towel", 12)


def _key_vertex(asset, name):
    ids = np.asarray(asset.clusters[name])
    c = asset.rest_vertices.mean(axis=0)
    return int(ids[np.argmax(np.linalg.norm(asset.rest_vertices[ids] - c, axis=1))])


def _hanging(asset, vid, height=HEIGHT, **info) -> ClothState:
    v = hang_start(asset, vid, height, np.random.default_rng(0))
    return ClothState(asset, v, {"state": "hanging", "held_vertex": vid, "height": height, **info})


@pytest.fixture(scope="module")
def corner_state(towel):
    """The towel hanging from its C1 corner (a diamond in a vertical plane)."""
    return _hanging(towel, _key_vertex(towel, "C1"))


@dataclass(frozen=True)
class FixedSecond:
    """A method whose second grasp is given (a real implementation of the protocol)."""

    pose: GraspPose
    target: int = -1
    name: str = field(default="fixed", init=False)

    def propose(self, obs):  # table setting: not used here
        raise AssertionError("a hanging trial must not ask for two table grasps")

    def propose_second(self, obs, held) -> SecondGrasp:
        return SecondGrasp(pose=self.pose, target_vertex=self.target, label="fixed")


def test_held_grip_pins_the_held_vertex_and_closes_across_the_sheet(corner_state):
    st = corner_state
    h = held_grip(st, G)
    vid = st.info["held_vertex"]
    assert h.vertex == vid and vid in h.captured.tolist()
    np.testing.assert_allclose(st.vertices[vid], [0.0, 0.0, HEIGHT], atol=1e-9)
    # the sheet is a vertical plane: the jaws close along its normal, the approach is down
    n = hanging_plane_normal(st.vertices)
    assert abs(abs(h.pose.closing @ n) - 1.0) < 0.05
    np.testing.assert_allclose(h.pose.approach, [0.0, 0.0, -1.0], atol=1e-12)
    # what it pins is what the grasp checker would capture there
    c = check_grasp(st, h.pose, G, table_z=-1e3)
    assert set(c.captured.tolist()) <= set(h.captured.tolist())
    assert isinstance(h, HeldGrip) and h.check().success


def test_failed_second_grasp_keeps_the_hanging_coverage(corner_state):
    off = GraspPose.from_axes([0.5, 0.5, 0.5], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])  # no cloth there
    rep = evaluate(FixedSecond(off), [EvalSample("h0", corner_state, state_kind="hanging")],
                   ClothEvalCfg(render=0))
    r = rep.records[0]
    assert r.status == "ok" and r.setting == "hanging"
    assert r.grasp_success == [True, False]
    assert r.grasp_reasons == ["", REASON_EMPTY]
    assert r.labels == [HELD_LABEL, "fixed"]
    assert not r.stretched and r.sim_time == 0.0
    assert r.coverage == r.coverage_before
    assert 0.8 < r.coverage <= 1.02  # a flat sheet seen along its plane's normal
    np.testing.assert_allclose(r.plane_normal, hanging_plane_normal(corner_state.vertices))
    m = rep.metrics
    assert m["grasp_success_rate"] == 0.0  # only arm 1 was attempted
    assert m["grasp_failure_reasons"] == {REASON_EMPTY: 1}
    assert m["target_capture_rate"] == 0.0
    assert m["per_setting"]["hanging"]["n_trials"] == 1


def test_second_grasp_on_the_held_cloth_only_does_not_lift(corner_state):
    held = held_grip(corner_state, G)
    rep = evaluate(FixedSecond(held.pose), [EvalSample("h0", corner_state)], ClothEvalCfg(render=0))
    r = rep.records[0]
    assert r.setting == "hanging"  # from the state's info
    assert r.grasp_success == [True, False]
    assert r.grasp_reasons == ["", REASON_SAME_CLOTH]
    assert not r.stretched and r.coverage == r.coverage_before


@pytest.mark.parametrize("held, why", [(None, "no info\\['held_vertex'\\]"), (10_000, "held_vertex"),
                                       (True, "held_vertex")])
def test_bad_held_vertex_is_an_error_record_and_the_batch_goes_on(towel, corner_state, held, why):
    info = {k: v for k, v in corner_state.info.items() if k != "held_vertex"}
    if held is not None:
        info["held_vertex"] = held
    bad = ClothState(towel, corner_state.vertices, info)
    samples = [EvalSample("bad", bad, state_kind="hanging"),
               EvalSample("good", corner_state, state_kind="hanging")]
    off = GraspPose.from_axes([0.5, 0.5, 0.5], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    rep = evaluate(FixedSecond(off), samples, ClothEvalCfg(render=0))
    assert [r.status for r in rep.records] == ["error", "ok"]
    assert rep.records[0].reason.startswith("ConfigError") and rep.records[0].setting == "hanging"
    assert re.search(why, rep.records[0].reason)
    assert rep.metrics["n_errors"] == 1 and rep.metrics["n_trials"] == 1


def test_method_without_a_hanging_grasp_is_an_error_record(corner_state):
    @dataclass(frozen=True)
    class TableOnly:
        name: str = "table_only"

        def propose(self, obs):
            raise AssertionError("not asked")

    rep = evaluate(TableOnly(), [EvalSample("h0", corner_state, state_kind="hanging")],
                   ClothEvalCfg(render=0))
    assert rep.records[0].status == "error"
    assert "no second grasp for a hanging cloth" in rep.records[0].reason
    with pytest.raises(ConfigError, match="table_only"):
        propose_second(TableOnly(), Observation(corner_state, np.random.default_rng(0), G),
                       held_grip(corner_state, G))


def test_proposers_on_a_hanging_point_cloud(towel, corner_state):
    st = corner_state
    cam = DepthCamera(position=(0.0, -1.2, 0.7), look_at=(0.0, 0.0, 0.7))  # facing the sheet
    pc = render_point_cloud(st.vertices, towel.faces, cam)
    assert len(pc.points) > 100
    held = held_grip(st, G)
    rng = np.random.default_rng(0)
    for _ in range(5):
        r = propose_second(RandomMethod(), Observation(st, rng, G, point_cloud=pc), held)
        assert r.label == "cloud-point"
        assert np.linalg.norm(st.vertices[r.target_vertex] - st.vertices[held.vertex]) > 0.05
        z = r.pose.approach
        q = r.pose.position - RandomMethod().grasp_depth * z
        np.testing.assert_allclose(np.cross(z, q - np.asarray(cam.position)), 0.0, atol=1e-9)
        assert abs(r.pose.closing[2]) < 1e-9  # jaws horizontal
    p = propose_second(PCAMethod(threshold=0.16), Observation(st, rng, G, point_cloud=pc), held)
    assert 0 <= p.target_vertex < len(st.vertices)
    assert p.label in ("sharp-point", "sharpest-point")
    # the oracle aims at a corner adjacent to the held one, and the checker accepts it
    o = propose_second(OracleMethod(), Observation(st, rng, G, camera=cam), held)
    assert o.label in ("C2", "C4")
    assert check_grasp(st, o.pose, G).success


@pytest.mark.parametrize("input_mode", ["pointcloud", "mesh"])
def test_gnn_second_grasp_is_its_best_node_far_from_the_held_vertex(towel, corner_state, input_mode):
    """The shipped towel models on a hanging towel: the chosen node is at least
    ``min_separation`` from the held vertex and no node that far scores higher; the grasp
    is approached along the camera ray with the jaws horizontal."""
    from graspsmith.cloth.estimate.gnn import graph_for, graspability, run_network
    from graspsmith.cloth.methods import GNNMethod

    st = corner_state
    cam = DepthCamera(position=(0.0, -1.2, 0.7), look_at=(0.0, 0.0, 0.7))
    pc = render_point_cloud(st.vertices, towel.faces, cam)
    m = GNNMethod(cloth_type="towel", input=input_mode)
    held = held_grip(st, G)
    r = propose_second(m, Observation(st, np.random.default_rng(0), G, point_cloud=pc), held)
    g = graph_for(m.estimator, state=st, point_cloud=pc, table_z=0.0)
    prob, score, _ = run_network(m.estimator, g)
    gr = graspability(m.estimator, prob, score)
    z = r.pose.approach
    q = r.pose.position - m.grasp_depth * z  # the grasped node
    i = int(np.argmin(np.linalg.norm(g.positions - q, axis=1)))
    np.testing.assert_allclose(g.positions[i], q, atol=1e-9)
    assert g.vertex_ids[i] == r.target_vertex
    far = np.linalg.norm(g.positions - st.vertices[held.vertex], axis=1) >= m.min_separation
    assert far[i] and gr[i] == gr[far].max()
    assert r.label in m.estimator.groups[1:]
    np.testing.assert_allclose(np.cross(z, q - np.asarray(cam.position)), 0.0, atol=1e-9)
    assert abs(r.pose.closing[2]) < 1e-9


def test_lift_height_never_lowers_the_held_cloth():
    g = np.array([[0.0, 0.0, 1.4], [0.1, 0.0, 0.5]])
    assert hanging_lift_height(1.1, g) == pytest.approx(1.4)
    assert hanging_lift_height(1.1, g * [1, 1, 0.5]) == pytest.approx(1.1)


@pytest.mark.cloth
def test_hanging_trial_stretches_from_the_held_corner(tmp_path, corner_state):
    """End to end in Blender: the oracle's second grasp holds, both grippers rise to one
    height and pull apart, coverage on the vertical plane through them."""
    pytest.importorskip("bpy")
    cfg = ClothEvalCfg(render=1, settle_time=0.5)
    rep = evaluate(OracleMethod(), [EvalSample("h0", corner_state, state_kind="hanging")], cfg,
                   out=tmp_path / "rep")
    r = rep.records[0]
    assert r.status == "ok", r.reason
    assert r.setting == "hanging" and r.grasp_success == [True, True]
    assert r.stretched and r.sim_time > 0
    assert 0.0 <= r.coverage <= 1.0
    assert r.coverage > 0.7  # two adjacent corners of a towel held apart
    g = np.asarray(r.gripper_positions)
    np.testing.assert_allclose(g[:, 2], max(cfg.lift_height, HEIGHT))  # one common height
    assert np.linalg.norm(g[1] - g[0]) <= 0.7 * (1 + cfg.max_tension_strain) + 1e-6
    n = np.asarray(r.plane_normal)
    assert abs(n[2]) < 1e-12 and abs(n @ (g[1] - g[0])) < 1e-9
    assert rep.metrics["grasp_success_rate"] == 1.0 and rep.metrics["n_stretched"] == 1
    assert (tmp_path / "rep" / "trials" / "h0.png").stat().st_size > 1000
    stored = json.loads((tmp_path / "rep" / "trials" / "h0.json").read_text())
    assert stored["setting"] == "hanging" and stored["labels"][0] == HELD_LABEL


@pytest.mark.cloth
def test_cli_evaluates_stored_hanging_samples(tmp_path, towel):
    """A stored ``state_kind = "hanging"`` sample goes through ``cloth evaluate``."""
    pytest.importorskip("bpy")
    from graspsmith.cli.main import main
    from graspsmith.cloth.evaluate.samples import iter_samples
    from graspsmith.cloth.sample_format import write_sample

    data = tmp_path / "data"
    data.mkdir()
    st = _hanging(towel, _key_vertex(towel, "C2"), engine="analytic")
    pc = render_point_cloud(st.vertices, towel.faces, DepthCamera(width=60, height=45))
    write_sample(data / "sample_000000.h5", st, pc, seed=0, sample_index=0, scores=None)
    (s,) = list(iter_samples(data))
    assert s.state_kind == "hanging" and s.state is not None
    out = tmp_path / "report"
    argv = ["cloth", "evaluate", "--method", "oracle", "--data", str(data), "--out", str(out),
            "--no-progress", "--settle-time", "0.5", "--render", "0"]
    assert main(argv) == 0
    (rec,) = [json.loads(x) for x in (out / "trials.jsonl").read_text().splitlines()]
    assert rec["setting"] == "hanging" and rec["status"] == "ok", rec["reason"]
    assert rec["stretched"] and 0.0 <= rec["coverage"] <= 1.0
    m = json.loads((out / "metrics.json").read_text())
    assert m["per_setting"]["hanging"]["n_stretched"] == 1
