"""The dual-arm cloth evaluator: methods, trial runner, resume, metrics, CLI.

Fast tests use trials whose grasps fail (no simulator needed: a failed grasp means no lift).
Tests that lift and stretch in Blender are marked ``cloth``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
import pytest

from graspsmith.cloth.assets import make_cloth
from graspsmith.cloth.evaluate.analytic import flat_state, folded_in_half
from graspsmith.cloth.evaluate.coverage import unfolded_area_ratio
from graspsmith.cloth.evaluate.eval_cfg import ClothEvalCfg
from graspsmith.cloth.evaluate.grasp import REASON_EMPTY, check_grasp
from graspsmith.cloth.evaluate.gripper import GraspPose, ParallelJawGripper
from graspsmith.cloth.evaluate.metrics import compute_metrics
from graspsmith.cloth.evaluate.records import EvalSample, TrialRecord
from graspsmith.cloth.evaluate.runner import evaluate
from graspsmith.cloth.methods import (
    GraspMethod,
    GraspProposal,
    Observation,
    OracleMethod,
    RandomMethod,
    visible_vertices,
)
from graspsmith.cloth.types import ClothState
from graspsmith.errors import ConfigError, ResumeConflictError

G = ParallelJawGripper()


@dataclass(frozen=True)
class OffClothMethod:
    """A (bad) method that grasps 10 cm beyond the cloth's -x edge with ``n_off`` arms and at
    the -x,-y corner with the others (a real method implementation, just a poor one)."""

    n_off: int = 2
    name: str = field(default="off_cloth", init=False)

    def propose(self, obs: Observation) -> GraspProposal:
        v, table_z = obs.state.vertices, obs.table_z
        lo = v.min(axis=0)
        off = GraspPose.top_down(np.array([lo[0] - 0.10, v[:, 1].mean(), table_z]), 0.0)
        corner = int(np.argmin(v[:, 0] + v[:, 1]))
        on = GraspPose.from_axes(v[corner], [0, 0, -1.0], [1.0, -1.0, 0.0])
        poses = [off, off] if self.n_off == 2 else [on, off]
        return GraspProposal(poses=tuple(poses), target_vertices=np.array([-1, -1]),
                             labels=("off", "off"))


@pytest.fixture(scope="module")
def towel():
    return make_cloth("towel", 20)


def _samples(towel, n=3):
    st = folded_in_half(towel)
    return [EvalSample(f"folded_{i}", st) for i in range(n)]


def test_methods_satisfy_protocol():
    assert isinstance(RandomMethod(), GraspMethod)
    assert isinstance(OracleMethod(), GraspMethod)
    assert isinstance(OffClothMethod(), GraspMethod)


def test_failed_grasps_give_unstretched_coverage(towel):
    rep = evaluate(OffClothMethod(), _samples(towel, 2), ClothEvalCfg(render=0))
    assert rep.n_new == 2
    for r in rep.records:
        assert r.status == "ok"
        assert r.grasp_success == [False, False]
        assert r.grasp_reasons == [REASON_EMPTY, REASON_EMPTY]
        assert not r.stretched
        assert r.coverage == r.coverage_before
        assert abs(r.coverage - 0.5) < 0.03
    m = rep.metrics
    assert m["n_trials"] == 2
    assert m["grasp_success_rate"] == 0.0
    assert m["n_stretched"] == 0
    assert m["grasp_failure_reasons"] == {REASON_EMPTY: 4}


def test_one_failed_arm_does_not_lift(towel):
    rep = evaluate(OffClothMethod(n_off=1), [EvalSample("flat", flat_state(towel))], ClothEvalCfg(render=0))
    r = rep.records[0]
    assert r.grasp_success == [True, False]
    assert not r.stretched
    assert r.coverage == pytest.approx(1.0, abs=0.02)
    assert rep.metrics["grasp_success_rate"] == 0.5
    assert rep.metrics["both_grasps_success_rate"] == 0.0


def test_bad_sample_is_recorded_and_batch_goes_on(towel):
    samples = [EvalSample("broken", None, "StoreError: truncated"), *_samples(towel, 1)]
    rep = evaluate(OffClothMethod(), samples, ClothEvalCfg(render=0))
    assert [r.status for r in rep.records] == ["sample_error", "ok"]
    assert rep.records[0].reason == "StoreError: truncated"
    assert rep.metrics["n_sample_errors"] == 1
    assert rep.metrics["n_trials"] == 1


def test_resume_without_duplicates(tmp_path, towel):
    out = tmp_path / "rep"
    samples = _samples(towel, 3)
    first = evaluate(OffClothMethod(), samples, ClothEvalCfg(render=1, max_trials=2), out=out)
    assert first.n_new == 2
    assert (out / "trials" / "folded_0.png").exists()
    # corrupt one finished trial file: it is rerun, the others are kept
    (out / "trials" / "folded_1.json").write_text("{not json")
    second = evaluate(OffClothMethod(), samples, ClothEvalCfg(render=0), out=out)
    assert second.n_new == 2  # folded_1 (corrupt) and folded_2 (new)
    lines = (out / "trials.jsonl").read_text().splitlines()
    ids = [json.loads(x)["sample_id"] for x in lines]
    assert ids == ["folded_0", "folded_1", "folded_2"]
    third = evaluate(OffClothMethod(), samples, ClothEvalCfg(render=0), out=out)
    assert third.n_new == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["n_trials"] == 3
    assert metrics["method"] == "off_cloth"
    assert metrics["config"]["lift_height"] == ClothEvalCfg().lift_height
    assert "version" in metrics
    assert (out / "coverage.png").stat().st_size > 1000
    with pytest.raises(ResumeConflictError):
        evaluate(OffClothMethod(), samples, ClothEvalCfg(lift_height=0.8), out=out)


def test_metrics_per_cloth_type():
    recs = [
        TrialRecord("a", "towel", "m", "ok", grasp_success=[True, True], grasp_reasons=["", ""],
                    coverage_before=0.3, coverage=0.9, stretched=True, wall_time=2.0),
        TrialRecord("b", "towel", "m", "ok", grasp_success=[True, False], grasp_reasons=["", "x"],
                    coverage_before=0.4, coverage=0.4, wall_time=1.0),
        TrialRecord("c", "tshirt", "m", "ok", grasp_success=[False, False], grasp_reasons=["x", "y"],
                    coverage_before=0.2, coverage=0.2, wall_time=1.0),
        TrialRecord("d", "tshirt", "m", "sim_error", reason="boom"),
    ]
    m = compute_metrics(recs)
    assert m["n_trials"] == 3
    assert m["n_sim_errors"] == 1
    assert m["grasp_success_rate"] == pytest.approx(3 / 6)
    assert m["coverage_mean"] == pytest.approx(0.5)
    assert m["coverage_median"] == pytest.approx(0.4)
    assert m["per_cloth_type"]["towel"]["coverage_mean"] == pytest.approx(0.65)
    assert m["per_cloth_type"]["towel"]["both_grasps_success_rate"] == 0.5
    assert m["per_cloth_type"]["tshirt"]["n_trials"] == 1
    assert m["per_cloth_type"]["tshirt"]["coverage_stretched_mean"] is None


def test_oracle_takes_the_exposed_corners(towel):
    st = folded_in_half(towel)  # C2, C3 on top; C4 under C3
    prop = OracleMethod().propose(Observation(st, np.random.default_rng(0), G))
    assert set(prop.labels) == {"C2", "C3"}
    for pose, vid, lab in zip(prop.poses, prop.target_vertices, prop.labels, strict=True):
        assert vid in towel.clusters[lab]
        chk = check_grasp(st, pose, G)
        assert chk.success
        np.testing.assert_allclose(pose.approach, [0, 0, -1], atol=1e-12)


def test_random_picks_visible_separated_vertices(towel):
    st = folded_in_half(towel)
    vis = visible_vertices(st.vertices, towel.faces)
    assert 0.3 * len(vis) < vis.sum() < 0.7 * len(vis)  # about half is covered
    m = RandomMethod(min_separation=0.2)
    for seed in range(5):
        prop = m.propose(Observation(st, np.random.default_rng(seed), G))
        a, b = prop.target_vertices
        assert vis[a] and vis[b]
        assert np.linalg.norm(st.vertices[a, :2] - st.vertices[b, :2]) >= 0.2


def test_visibility_from_camera_differs_from_top(towel):
    from graspsmith.cloth.camera import DepthCamera

    st = folded_in_half(towel)
    side = DepthCamera(position=(-2.0, 0.0, 0.03), look_at=(0.0, 0.0, 0.0))
    top = visible_vertices(st.vertices, towel.faces)
    cam = visible_vertices(st.vertices, towel.faces, camera=side)
    assert (top != cam).any()


def test_bad_config():
    with pytest.raises(ConfigError, match="lift_height"):
        ClothEvalCfg(lift_height=-1.0)
    with pytest.raises(ConfigError, match="engine"):
        ClothEvalCfg(engine="bullet")
    with pytest.raises(ConfigError, match="max_trials"):
        ClothEvalCfg(max_trials=0)


def _flat_samples(asset, n):
    st = flat_state(asset, z0=0.005)
    return [EvalSample(f"flat_{i}", st) for i in range(n)]


@pytest.mark.cloth
def test_end_to_end_flat_towel_oracle_beats_random(tmp_path, towel):
    """Two adjacent corners of a flat towel, lifted and stretched, vs random visible points."""
    pytest.importorskip("bpy")
    cfg = ClothEvalCfg(render=0, settle_time=0.5)
    oracle = evaluate(OracleMethod(), _flat_samples(towel, 1), cfg)
    r = oracle.records[0]
    assert r.status == "ok", r.reason
    assert r.stretched
    assert r.target_captured == [True, True]
    assert {tuple(sorted(r.labels))} <= {("C1", "C2"), ("C2", "C3"), ("C3", "C4"), ("C1", "C4")}
    rnd = evaluate(RandomMethod(), _flat_samples(towel, 3), cfg)
    rnd_cov = [x.coverage for x in rnd.records if x.status == "ok"]
    assert len(rnd_cov) == 3
    assert r.coverage > 0.85
    assert r.coverage > np.mean(rnd_cov) + 0.2
    # coverage is measured on the vertical plane through the grippers
    np.testing.assert_allclose(np.abs(r.plane_normal), [0, 1, 0], atol=1e-6)


@pytest.mark.cloth
def test_cli_on_stored_samples(tmp_path, towel):
    pytest.importorskip("bpy")
    from graspsmith.cli.main import main
    from graspsmith.cloth.camera import DepthCamera, render_point_cloud
    from graspsmith.cloth.sample_format import compute_scores, write_sample

    data = tmp_path / "data"
    data.mkdir()
    st = flat_state(towel, z0=0.005)
    st = ClothState(st.asset, st.vertices, {"engine": "analytic", "state": "crumpled"})
    pc = render_point_cloud(st.vertices, towel.faces, DepthCamera())
    write_sample(data / "sample_000000.h5", st, pc, seed=0, sample_index=0, scores=compute_scores(st))
    (data / "sample_000001.h5").write_bytes(b"not hdf5")
    out = tmp_path / "report"
    argv = ["cloth", "evaluate", "--method", "oracle", "--data", str(data), "--out", str(out),
            "--no-progress", "--settle-time", "0.5"]
    assert main(argv) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["n_trials"] == 1
    assert m["n_sample_errors"] == 1
    assert m["coverage_mean"] > 0.85
    assert m["per_cloth_type"]["towel"]["grasp_success_rate"] == 1.0
    assert (out / "trials" / "sample_000000.png").exists()
    assert main(argv) == 0  # resume: nothing new, same metrics
    assert json.loads((out / "metrics.json").read_text())["coverage_mean"] == m["coverage_mean"]
    assert len((out / "trials.jsonl").read_text().splitlines()) == 2
    assert unfolded_area_ratio(st.vertices, towel.faces, towel.flat_area) == pytest.approx(1.0, abs=0.02)


def test_safe_ids_are_file_names_and_distinct():
    from graspsmith.cloth.evaluate.trial_io import safe_id

    assert safe_id("sample_000001") == "sample_000001"
    a, b = safe_id("towel/sample_1"), safe_id("towel_sample_1")
    assert a != b
    assert "/" not in a and a.startswith("towel_sample_1-")


def _stored_sample(data, towel, index=0):
    from graspsmith.cloth.camera import DepthCamera, render_point_cloud
    from graspsmith.cloth.sample_format import write_sample

    st = flat_state(towel, z0=0.005)
    st = ClothState(st.asset, st.vertices, {"engine": "analytic", "state": "crumpled"})
    pc = render_point_cloud(st.vertices, towel.faces, DepthCamera(width=40, height=30))
    return write_sample(data / f"sample_{index:06d}.h5", st, pc, seed=0, sample_index=index, scores=None)


def test_unreadable_sample_is_not_cached_and_is_evaluated_once_restored(tmp_path, towel):
    from graspsmith.cloth.evaluate.samples import iter_samples

    data = tmp_path / "data"
    good = _stored_sample(data, towel).read_bytes()
    path = data / "sample_000000.h5"
    path.write_bytes(good[: len(good) // 2])  # truncated
    out = tmp_path / "rep"
    rep = evaluate(OffClothMethod(), iter_samples(data), ClothEvalCfg(render=0), out=out)
    assert [r.status for r in rep.records] == ["sample_error"]
    assert "sample_000000.h5" in rep.records[0].reason
    assert list((out / "trials").glob("*.json")) == []  # the failure is not cached
    path.write_bytes(good)  # restored
    rep = evaluate(OffClothMethod(), iter_samples(data), ClothEvalCfg(render=0), out=out)
    assert [r.status for r in rep.records] == ["ok"] and rep.n_new == 1
    assert rep.metrics["n_trials"] == 1 and rep.metrics["n_sample_errors"] == 0


def test_cli_fails_when_nothing_could_be_evaluated(tmp_path, towel, capsys):
    from graspsmith.cli.main import main

    data = tmp_path / "data"
    p = _stored_sample(data, towel)
    damaged = bytearray(p.read_bytes())
    damaged[len(damaged) // 3] ^= 0xFF  # one flipped byte: refused by the checksum
    p.write_bytes(bytes(damaged))
    argv = ["cloth", "evaluate", "--method", "oracle", "--data", str(data), "--out",
            str(tmp_path / "report"), "--no-progress"]
    assert main(argv) == 2
    cap = capsys.readouterr()
    err = cap.err.strip()
    assert len(err.splitlines()) == 1 and "could be evaluated" in err and "is damaged" in err
    assert "0 trials" in cap.out and "1 unreadable" in cap.out
