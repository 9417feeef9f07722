"""Cloth engine: real Blender simulations on coarse cloths, the stretch plan, the batch runner."""

from __future__ import annotations

import json

import numpy as np
import pytest

from graspsmith.cloth.assets import make_cloth
from graspsmith.cloth.evaluate import coverage
from graspsmith.cloth.simulate import ClothEngine, ClothPhysics, CrumpleParams, get_engine
from graspsmith.cloth.simulate.batch import SimBatchCfg, run_batch, sample_seed
from graspsmith.cloth.simulate.shared import plan_stretch, rest_geodesic, rest_geodesics
from graspsmith.cloth.types import ClothState
from graspsmith.errors import ConfigError, ResumeConflictError, ShapeError


def projected_area(v: np.ndarray, faces: np.ndarray, axis: int) -> float:
    """Area [m^2] of the mesh's shadow along world ``axis`` (the evaluator's exact rasteriser)."""
    normal = np.zeros(3)
    normal[axis] = 1.0
    return coverage.projected_area(v, faces, normal)


@pytest.fixture(scope="module")
def engine():
    pytest.importorskip("bpy")
    return get_engine("blender")


# every engine runs the same physical checks; Blender needs the [cloth] extra, MuJoCo is
# ~10x slower (so its run is marked slow)
ENGINE_PARAMS = [pytest.param("blender", marks=pytest.mark.cloth),
                 pytest.param("mujoco", marks=pytest.mark.slow)]


@pytest.fixture(scope="module", params=ENGINE_PARAMS)
def any_engine(request):
    if request.param == "blender":
        pytest.importorskip("bpy")
    return get_engine(request.param)


@pytest.fixture(scope="module")
def towel12():
    return make_cloth("towel", resolution=12)


def test_engine_protocol_and_unknown_name(engine):
    assert isinstance(engine, ClothEngine)
    assert engine.version().startswith("blender 5.")
    with pytest.raises(ConfigError, match="unknown cloth engine"):
        get_engine("bullet")


def test_flat_area_projection_helper_is_exact_on_flat_towel(towel12):
    np.testing.assert_allclose(projected_area(towel12.rest_vertices, towel12.faces, 2), 0.49, rtol=0.03)


def test_crumple_rests_on_table_and_is_crumpled(any_engine, towel12):
    engine = any_engine
    s = engine.crumple(towel12, CrumpleParams(), seed=3)
    v = s.vertices
    assert np.isfinite(v).all()
    assert v[:, 2].min() >= -0.01
    assert v[:, 2].max() < 0.3  # fell back onto the table
    cover = projected_area(v, towel12.faces, axis=2)
    assert cover < 0.85 * towel12.flat_area
    assert {"engine", "physics", "picked_vertex", "lift_height", "seed", "yaw"} <= set(s.info)
    p = CrumpleParams()
    assert p.lift_height_range[0] <= s.info["lift_height"] <= p.lift_height_range[1]
    assert p.mass_range[0] <= s.info["physics"]["mass"] <= p.mass_range[1]
    assert s.info["engine"] == engine.version()
    # recentred under the camera (CrumpleParams.recentre, the default)
    np.testing.assert_allclose(v[:, :2].mean(axis=0), 0.0, atol=1e-9)
    assert len(s.info["recentred_by"]) == 2


@pytest.mark.cloth
def test_blender_crumple_is_deterministic(engine, towel12):
    # same seed, same state (the scene is reset for every simulation)
    p = CrumpleParams(settle_time=1.0)
    s1, s2 = engine.crumple(towel12, p, seed=4), engine.crumple(towel12, p, seed=4)
    np.testing.assert_allclose(s2.vertices, s1.vertices, atol=1e-6)
    s3 = engine.crumple(towel12, p, seed=5)
    assert np.abs(s3.vertices - s1.vertices).max() > 0.01
    # without recentring: the same resting state where it fell (the shift is exact)
    s4 = engine.crumple(towel12, CrumpleParams(settle_time=1.0, recentre=False), seed=4)
    assert "recentred_by" not in s4.info
    moved = s4.vertices + np.r_[s1.info["recentred_by"], 0.0]
    np.testing.assert_allclose(moved, s1.vertices, atol=1e-6)


def test_hang_holds_vertex_at_height_with_cloth_below(any_engine, towel12):
    engine = any_engine
    vid = int(towel12.clusters["C2"][0])
    s = engine.hang(towel12, vid, height=0.9, seed=1, settle_time=2.0)
    v = s.vertices
    assert np.isfinite(v).all()
    np.testing.assert_allclose(v[vid], [0.0, 0.0, 0.9], atol=2e-3)
    assert v[:, 2].max() <= 0.9 + 5e-3
    assert v[:, 2].mean() < 0.9 - 0.2
    assert v[:, 2].min() > -0.01
    # hanging, so narrow seen from above
    assert projected_area(v, towel12.faces, axis=2) < 0.5 * towel12.flat_area


def test_grasp_lift_stretch_two_adjacent_corners_spreads_flat_towel(any_engine, towel12):
    engine = any_engine
    flat = towel12.rest_vertices.copy()
    flat[:, 2] = 0.005
    state = ClothState(asset=towel12, vertices=flat)
    pins = [towel12.clusters["C1"], towel12.clusters["C2"]]
    grip = np.stack([flat[p].mean(axis=0) for p in pins])
    r = engine.grasp_lift_stretch(state, pins, grip, lift_height=0.9, settle_time=1.0)
    assert r.ok, r.reason
    v = r.vertices
    assert np.isfinite(v).all()
    np.testing.assert_allclose(r.gripper_positions[:, 2], 0.9)
    # grippers moved apart along x (their line) to the tension limit, y unchanged
    np.testing.assert_allclose(r.gripper_positions[:, 1], grip[:, 1])
    width = r.gripper_positions[1, 0] - r.gripper_positions[0, 0]
    assert grip[1, 0] - grip[0, 0] <= width <= 0.7 * 1.05 + 1e-9
    # pinned vertices travelled with their grippers (attached, offsets kept)
    for k in range(2):
        np.testing.assert_allclose(v[pins[k]] - v[pins[k]].mean(0),
                                   flat[pins[k]] - flat[pins[k]].mean(0), atol=5e-3)
        np.testing.assert_allclose(v[pins[k]].mean(0), r.gripper_positions[k], atol=5e-3)
    # hanging from two corners at 0.9 m: spread in the vertical plane, off the table
    assert projected_area(v, towel12.faces, axis=1) > 0.8 * towel12.flat_area
    assert v[:, 2].min() > 0.1


def test_grasp_lift_stretch_reports_explosion_instead_of_raising(any_engine, towel12):
    engine = any_engine
    broken = ClothState(asset=towel12, vertices=towel12.rest_vertices * 20.0)  # 7 m wide
    pins = [towel12.clusters["C1"], towel12.clusters["C3"]]
    grip = np.stack([broken.vertices[p].mean(axis=0) for p in pins])
    r = engine.grasp_lift_stretch(broken, pins, grip, lift_height=0.5, settle_time=0.3)
    assert not r.ok
    assert "exploded" in r.reason or "NaN" in r.reason


def test_missing_bpy_names_the_cloth_extra(monkeypatch):
    import sys

    from graspsmith.cloth.simulate.blender import BlenderEngine
    from graspsmith.errors import DependencyMissingError

    monkeypatch.setitem(sys.modules, "bpy", None)  # makes "import bpy" fail as if absent
    with pytest.raises(DependencyMissingError, match=r"graspsmith\[cloth\]"):
        BlenderEngine().version()


def test_grasp_lift_stretch_rejects_bad_pins(towel12):
    from graspsmith.cloth.simulate.blender import BlenderEngine

    e = BlenderEngine()  # validation happens before bpy is touched
    st = ClothState(asset=towel12, vertices=towel12.rest_vertices.copy())
    with pytest.raises(ShapeError, match="grip_positions"):
        e.grasp_lift_stretch(st, [np.array([0]), np.array([1])], np.zeros((3, 3)))
    with pytest.raises(ShapeError, match="pins"):
        e.grasp_lift_stretch(st, [np.array([0]), np.array([10_000])], np.zeros((2, 3)))
    with pytest.raises(ShapeError, match="share"):
        e.grasp_lift_stretch(st, [np.array([0, 1]), np.array([1])], np.zeros((2, 3)))


def test_rest_geodesic_straight_and_around_the_armpit():
    t = make_cloth("towel")
    c1, c3 = t.clusters["C1"], t.clusters["C3"]
    i = int(c1[np.argmin(t.rest_vertices[c1].sum(1))])  # the corner (-0.35, -0.35)
    j = int(c3[np.argmax(t.rest_vertices[c3].sum(1))])  # the corner (0.35, 0.35)
    np.testing.assert_allclose(rest_geodesic(t, i, j), 0.7 * np.sqrt(2), rtol=1e-9)
    s = make_cloth("tshirt")
    hem = int(np.argmin(np.linalg.norm(s.rest_vertices[:, :2] - [-0.25, -0.35], axis=1)))
    slv = int(np.argmin(np.linalg.norm(s.rest_vertices[:, :2] - [-0.475, 0.135], axis=1)))
    around = np.hypot(0.0, 0.45) + np.hypot(0.225, 0.035)  # hem -> armpit -> sleeve end
    straight = np.linalg.norm(s.rest_vertices[hem] - s.rest_vertices[slv])
    g = rest_geodesic(s, hem, slv)
    assert g > straight * 1.1
    assert 0.97 * around < g < 1.1 * around


def test_plan_stretch_limits():
    t = make_cloth("towel", resolution=12)
    flat = t.rest_vertices.copy()
    st = ClothState(asset=t, vertices=flat)
    a, b = int(t.clusters["C1"][0]), int(t.clusters["C2"][0])
    grip = flat[[a, b]]
    plan = plan_stretch(st, [np.array([a]), np.array([b])], grip, 0.5, None, 1.0, 0.05)
    np.testing.assert_allclose(plan.rest_length, np.linalg.norm(flat[a] - flat[b]))
    np.testing.assert_allclose(plan.target_width, plan.rest_length * 1.05)
    np.testing.assert_allclose(np.linalg.norm(np.diff(plan.waypoints[-1], axis=0)), plan.target_width)
    np.testing.assert_allclose(plan.waypoints[1:, :, 2], 0.5)
    plan2 = plan_stretch(st, [np.array([a]), np.array([b])], grip, 0.5, 0.3, 1.0, 0.05)
    # already wider than stretch_width: no inward motion
    np.testing.assert_allclose(plan2.waypoints[-1], plan2.waypoints[1])
    with pytest.raises(ConfigError):
        plan_stretch(st, [np.array([a]), np.array([b])], grip, -1.0, None, 1.0, 0.05)


def _towel_corners():
    t = make_cloth("towel", resolution=12)
    flat = t.rest_vertices.copy()
    a, b = int(t.clusters["C1"][0]), int(t.clusters["C2"][0])
    others = np.delete(np.arange(len(flat)), [a, b])

    def nearest(x):
        return int(others[np.argmin(np.linalg.norm(flat[others, :2] - x, axis=1))])

    return t, flat, a, b, nearest


def test_plan_stretch_stops_when_a_second_layer_in_the_jaws_goes_taut():
    """A gripper that caught two layers (corner C1 and, under it, cloth from near C2) holds
    both: the pull stops when that pair is taut. The rule of the pair nearest the jaws
    pulled on and tore such cloths in Blender (an edge at 4-6x its rest length)."""
    t, flat, a, b, nearest = _towel_corners()
    near_b = nearest(flat[b, :2] + 0.15 * (flat[a, :2] - flat[b, :2]) / np.linalg.norm(flat[a, :2] - flat[b, :2]))
    folded = flat.copy()
    folded[near_b] = flat[a] + [0.0, 0.0, 0.004]  # folded under the corner, inside the jaws
    st = ClothState(asset=t, vertices=folded)
    grip = folded[[a, b]]
    plan = plan_stretch(st, [np.array([a, near_b]), np.array([b])], grip, 0.5, None, 1.0, 0.05)
    np.testing.assert_allclose(plan.rest_length, np.linalg.norm(flat[near_b] - flat[b]))
    # the pair (near_b, b) is ~0.55 m apart in the crumpled state, 0.105 m at rest: no pull
    np.testing.assert_allclose(plan.waypoints[-1], plan.waypoints[1])


def test_plan_stretch_is_not_shortened_by_neighbours_held_in_the_same_layer():
    """Vertices beside the targets in the same layer move with their gripper: the stop is
    where the inner pair reaches 1.05 x its own rest distance, not where the *grippers* are
    1.05 x that distance apart."""
    t, flat, a, b, nearest = _towel_corners()
    st = ClothState(asset=t, vertices=flat)
    grip = flat[[a, b]]
    one = plan_stretch(st, [np.array([a]), np.array([b])], grip, 0.5, None, 1.0, 0.05)
    toward = (flat[b, :2] - flat[a, :2]) / np.linalg.norm(flat[b, :2] - flat[a, :2])
    a2, b2 = nearest(flat[a, :2] + 0.03 * toward), nearest(flat[b, :2] - 0.03 * toward)
    two = plan_stretch(st, [np.array([a, a2]), np.array([b, b2])], grip, 0.5, None, 1.0, 0.05)
    sep = np.linalg.norm(flat[a2] - flat[b2])
    assert sep < np.linalg.norm(flat[a] - flat[b]) - 0.05
    w1, w2 = (np.linalg.norm(np.diff(p.waypoints[-1, :, :2], axis=0)) for p in (one, two))
    np.testing.assert_allclose(w1, 1.05 * np.linalg.norm(flat[a] - flat[b]))
    # the inner pair (on the same edge line) goes taut after 5 % of its own length, a few mm
    # before the corners would
    dab = np.linalg.norm(flat[a] - flat[b])
    np.testing.assert_allclose(w2, dab + 0.05 * sep, rtol=1e-9)
    assert w2 > 1.05 * sep + 0.1  # the shortest-rest-distance rule would stop 12 cm earlier


def test_rest_geodesics_match_the_single_pair_rule():
    s = make_cloth("tshirt")
    rng = np.random.default_rng(3)
    a, b = rng.choice(len(s.rest_vertices), 4, replace=False), rng.choice(len(s.rest_vertices), 3, replace=False)
    brute = np.array([[rest_geodesic(s, int(i), int(j)) for j in b] for i in a])
    np.testing.assert_allclose(rest_geodesics(s, a, b), brute)
    assert (rest_geodesics(s, a, b) > 0).all()


def test_sample_seed_is_deterministic_and_distinct():
    seeds = [sample_seed(7, i) for i in range(100)]
    assert seeds == [sample_seed(7, i) for i in range(100)]
    assert len(set(seeds)) == 100
    assert sample_seed(8, 0) != sample_seed(7, 0)


def _tiny_cfg(**kw) -> SimBatchCfg:
    fast = CrumpleParams(settle_time=1.0, hold_time=0.2, lift_height_range=(0.4, 0.5))
    return SimBatchCfg(cloth_type="towel", resolution=8, crumple=kw.pop("crumple", fast), **kw)


@pytest.mark.cloth
def test_batch_resume_computes_only_new_samples(tmp_path):
    pytest.importorskip("bpy")
    cfg = _tiny_cfg(seed=5)
    r1 = run_batch(cfg, tmp_path / "run", num=2, workers=0, progress=False)
    assert r1.computed == [0, 1] and r1.failed == [] and r1.skipped == []
    files = sorted((tmp_path / "run").glob("sample_*.h5"))
    mtimes = [f.stat().st_mtime_ns for f in files]
    r2 = run_batch(cfg, tmp_path / "run", num=3, workers=0, progress=False)
    assert r2.computed == [2] and r2.skipped == [0, 1]
    assert [f.stat().st_mtime_ns for f in files] == mtimes
    assert len(list((tmp_path / "run").glob("sample_*.h5"))) == 3
    r3 = run_batch(cfg, tmp_path / "run", num=3, workers=0, progress=False)
    assert r3.computed == [] and r3.skipped == [0, 1, 2]
    with pytest.raises(ResumeConflictError):
        run_batch(_tiny_cfg(seed=6), tmp_path / "run", num=1, workers=0, progress=False)


@pytest.mark.cloth
@pytest.mark.slow
def test_cli_parallel_workers_record_exploding_sample(tmp_path, capsys):
    """Two worker processes; an exploding material is recorded, the batch survives."""
    pytest.importorskip("bpy")
    from graspsmith.cli.main import main

    out = tmp_path / "cli"
    rc = main(["cloth", "simulate", "--cloth", "towel", "--num", "2", "--seed", "1", "--out", str(out),
               "--resolution", "8", "--workers", "2", "--no-progress"])
    assert rc == 0
    assert len(list(out.glob("sample_*.h5"))) == 2
    assert "2 simulated, 0 failed" in capsys.readouterr().out
    # the same samples in-process: sample i depends on (seed, i) only, not on the workers
    from graspsmith.cloth.camera import DepthCamera
    from graspsmith.cloth.sample_format import read_sample

    same = SimBatchCfg(cloth_type="towel", seed=1, resolution=8,
                          camera=DepthCamera(depth_noise_std=0.002))
    run_batch(same, tmp_path / "inproc", num=2, workers=0, progress=False)
    for i in range(2):
        a = read_sample(out / f"sample_{i:06d}.h5")
        b = read_sample(tmp_path / "inproc" / f"sample_{i:06d}.h5")
        assert a.seed == b.seed == sample_seed(1, i)
        np.testing.assert_allclose(a.state.vertices, b.state.vertices, atol=1e-6)
        np.testing.assert_allclose(a.point_cloud.points, b.point_cloud.points, atol=1e-6)
    # an exploding material (huge bending stiffness, 1 substep at 10 fps), in workers
    boom = CrumpleParams(settle_time=1.0, hold_time=0.2, lift_height_range=(0.4, 0.5),
                         bending_range=(1e4, 1e4), base=ClothPhysics(quality=1, fps=10))
    cfg = _tiny_cfg(seed=1, crumple=boom)
    r = run_batch(cfg, tmp_path / "boom", num=2, workers=2, progress=False)
    assert r.failed == [0, 1] and r.computed == []
    fails = json.loads((tmp_path / "boom" / "failures.json").read_text())
    assert [f["index"] for f in fails] == [0, 1]
    assert all("diverged" in f["reason"] for f in fails)
    # a rerun does not retry or duplicate recorded failures
    r2 = run_batch(cfg, tmp_path / "boom", num=2, workers=2, progress=False)
    assert r2.computed == [] and r2.failed == [] and r2.skipped == [0, 1]


def test_hang_start_keeps_cloth_at_or_below_held_vertex_and_edge_lengths():
    from graspsmith.cloth.assets import mesh_edges
    from graspsmith.cloth.simulate.shared import hang_start

    for cloth, vid in (("towel", 0), ("tshirt", 400), ("towel_large", 630)):
        a = make_cloth(cloth, resolution=16 if cloth != "tshirt" else 30)
        vid = min(vid, len(a.rest_vertices) - 1)
        v = hang_start(a, vid, 0.6, np.random.default_rng(0))
        np.testing.assert_allclose(v[vid], [0.0, 0.0, 0.6], atol=1e-12)
        assert v[:, 2].max() <= 0.6 + 1e-12 and v[:, 2].min() >= 0.02 - 1e-12
        e = mesh_edges(a.faces)
        rest = np.linalg.norm(a.rest_vertices[e[:, 0]] - a.rest_vertices[e[:, 1]], axis=1)
        cur = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
        assert (cur / rest).max() < 1.6  # folds and ripple only mildly strain the start


@pytest.mark.cloth
def test_damaged_sample_is_simulated_again(tmp_path, caplog):
    pytest.importorskip("bpy")
    from graspsmith.cloth.sample_format import read_sample

    cfg = _tiny_cfg(seed=3)
    out = tmp_path / "run"
    run_batch(cfg, out, num=2, workers=0, progress=False)
    ref = read_sample(out / "sample_000001.h5").state.vertices
    p = out / "sample_000001.h5"
    p.write_bytes(p.read_bytes()[:2000])  # truncated (as by a full disk or a bad copy)
    r = run_batch(cfg, out, num=2, workers=0, progress=False)
    assert r.skipped == [0] and r.computed == [1]
    assert "sample_000001.h5 is damaged" in caplog.text
    np.testing.assert_array_equal(read_sample(p, require_checksum=True).state.vertices, ref)
    (out / "sample_000000.h5.sha256").unlink()  # unverifiable: never counted as done
    assert run_batch(cfg, out, num=2, workers=0, progress=False).computed == [0]


def test_hold_setting_is_validated_and_only_fingerprinted_when_set():
    assert "hold" not in SimBatchCfg(state="hanging").to_dict()  # old batches keep resuming
    assert SimBatchCfg(state="hanging", hold="key").to_dict()["hold"] == "key"
    assert SimBatchCfg.from_dict(SimBatchCfg(state="hanging", hold="lowest").to_dict()).hold == "lowest"
    with pytest.raises(ConfigError, match="hanging"):
        SimBatchCfg(hold="key")
    with pytest.raises(ConfigError, match="hold"):
        SimBatchCfg(state="hanging", hold="corner")


def test_recentre_setting_keeps_old_batches_resumable():
    assert SimBatchCfg().crumple.recentre and SimBatchCfg().to_dict()["crumple"]["recentre"] is True
    old = SimBatchCfg(crumple=CrumpleParams(recentre=False)).to_dict()
    assert "recentre" not in old["crumple"]  # as written before the option existed
    assert SimBatchCfg.from_dict(old).crumple.recentre is False
    assert SimBatchCfg.from_dict(SimBatchCfg().to_dict()) == SimBatchCfg()
    # a hanging batch is not crumpled: its fingerprint is the one from before the option
    assert "recentre" not in SimBatchCfg(state="hanging").to_dict()["crumple"]
    with pytest.raises(ConfigError, match="recentre"):
        CrumpleParams(recentre="yes")  # type: ignore[arg-type]


@pytest.mark.cloth
def test_hanging_by_a_key_vertex_and_by_the_lowest_point(tmp_path):
    pytest.importorskip("bpy")
    from graspsmith.cloth.sample_format import read_sample

    for hold in ("key", "lowest"):
        cfg = _tiny_cfg(seed=3, state="hanging", hold=hold)
        r = run_batch(cfg, tmp_path / hold, num=2, workers=0, progress=False)
        assert r.computed == [0, 1], r
        for f in sorted((tmp_path / hold).glob("sample_*.h5")):
            st = read_sample(f).state
            held = int(st.info["held_vertex"])
            assert st.info["hold"] == hold
            np.testing.assert_allclose(st.vertices[held], [0.0, 0.0, cfg.hang_height], atol=0.02)
            rest = st.asset.rest_vertices
            if hold == "key":  # a towel corner
                assert np.abs(rest[held, :2]).min() > 0.34, rest[held]
            else:  # the lowest point hangs far from the first held vertex
                first = int(st.info["first_held_vertex"])
                assert np.linalg.norm(rest[held] - rest[first]) > 0.3, (held, first)
