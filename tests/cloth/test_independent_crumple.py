"""The independent crumple script (benchmarks/cloth_independent_crumple.py): its start poses
are isometric, its material is one the evaluator reads, and a settled mesh converted by it
is a project sample that passes the project's own validation."""

from __future__ import annotations

import ast
import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from torch.testing import assert_close

from graspsmith.cloth.assets import make_cloth, mesh_edges
from graspsmith.cloth.sample_format import read_sample, verify_sample
from graspsmith.data.integrity import checksum_path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "benchmarks" / "cloth_independent_crumple.py"


def _load():
    spec = importlib.util.spec_from_file_location("cloth_independent_crumple", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up while the class is made
    spec.loader.exec_module(mod)
    return mod


crumple = _load()


def _edge_ratio(asset, v):
    e = mesh_edges(asset.faces)
    r = asset.rest_vertices
    return np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1) / np.linalg.norm(r[e[:, 0]] - r[e[:, 1]], axis=1)


def test_the_script_shares_no_code_with_the_project_crumple():
    tree = ast.parse(SCRIPT.read_text())
    names = [a.name if isinstance(n, ast.Import) else n.module
             for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))
             for a in (n.names if isinstance(n, ast.Import) else [n])]
    assert not [m for m in names if m and m.startswith("graspsmith.cloth.simulate")]
    assert "bpy" in names


def test_fold_over_a_single_layer_is_exact():
    # a point at distance s > pi r past the line lands mirrored, s - pi r back, 2 r up
    v = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [-0.2, 0.3, 0.0]])
    r = 0.02
    out = crumple.fold_over(v, np.array([0.1, 0.0]), np.array([1.0, 0.0]), r)
    assert_close(out[0], v[0])
    assert_close(out[2], v[2])
    assert_close(out[1], np.array([0.1 - (0.4 - math.pi * r), 0.0, 2 * r]))


def test_folds_and_waves_keep_the_cloth_isometric():
    asset = make_cloth("towel")
    v = asset.rest_vertices.copy()
    folded = crumple.fold_over(v, np.array([0.05, 0.0]), np.array([0.6, 0.8]), 0.025)
    ratio = _edge_ratio(asset, folded)
    assert ratio.max() <= 1.0 + 1e-9 and ratio.min() >= crumple.FOLD_STRAIN[0]
    assert folded[:, 2].max() == pytest.approx(0.05)  # the folded layer lies 2 r up
    wave = crumple.corrugate(v, np.array([1.0, 1.0]), 1.0, 0.25, 0.3)
    ratio = _edge_ratio(asset, wave)
    assert ratio.max() <= 1.0 + 1e-3 and ratio.min() >= 0.95  # chords of a curved sheet


def test_start_poses_are_seeded_and_use_the_evaluators_material():
    from graspsmith.cloth.simulate.params import ClothPhysics

    asset = make_cloth("towel")
    cfg = crumple.CrumpleCfg()
    seed = crumple.sample_seed(cfg.seed, 3)
    a = crumple.draw_start(asset.rest_vertices, asset.faces, cfg, np.random.default_rng(seed))
    b = crumple.draw_start(asset.rest_vertices, asset.faces, cfg, np.random.default_rng(seed))
    assert_close(a.vertices, b.vertices)
    assert ClothPhysics(**a.physics).to_dict() == a.physics  # exactly the evaluator's fields
    assert a.vertices[:, 2].min() == pytest.approx(a.drop_height)
    ratio = _edge_ratio(asset, a.vertices)
    assert crumple.FOLD_STRAIN[0] <= ratio.min() and ratio.max() <= crumple.FOLD_STRAIN[1]
    # seeds of its own: none of the first samples meets a `cloth simulate` seed of batch 200/900
    from graspsmith.cloth.simulate.batch import sample_seed

    ours = {crumple.sample_seed(cfg.seed, i) for i in range(200)}
    theirs = {sample_seed(k, i) for k in (200, 900) for i in range(600)}
    assert not ours & theirs


def test_a_converted_mesh_is_a_valid_project_sample(tmp_path):
    from graspsmith.cloth.simulate.batch import SimBatchCfg

    asset = make_cloth("towel")
    v = crumple.fold_over(asset.rest_vertices.copy(), np.array([0.0, 0.1]), np.array([0.0, 1.0]), 0.02)
    v[:, 2] += 0.004  # resting on the table
    start = crumple.draw_start(asset.rest_vertices, asset.faces, crumple.CrumpleCfg(),
                               np.random.default_rng(0))
    info = {"engine": "test", "physics": start.physics, "procedure": "a hand-built fold"}
    path = crumple.convert(tmp_path, asset, v, info, seed=11, index=4)
    assert path == tmp_path / "sample_000004.h5"
    assert verify_sample(path, required=True)
    s = read_sample(path, require_checksum=True)
    assert (s.state_kind, s.seed, s.sample_index) == ("crumpled", 11, 4)
    assert s.state.asset.cloth_type == "towel"
    assert_close(s.state.vertices, v)
    assert list(s.state.asset.clusters) == list(asset.clusters)
    for k, ids in asset.clusters.items():
        assert_close(s.state.asset.clusters[k], ids)
    assert s.point_cloud.camera == SimBatchCfg().camera  # the camera of `cloth simulate`
    assert len(s.point_cloud.points) > 1000 and set(s.scores) == {"face", "up"}
    assert s.state.info["physics"] == start.physics

    # resuming: a verified sample and a recorded failure count as finished; a damaged
    # sample is removed so that it is made again
    assert crumple._finished(tmp_path, 4)
    (tmp_path / "sample_000005.failed.json").write_text(json.dumps({"reason": "x"}))
    assert crumple._finished(tmp_path, 5) and not crumple._finished(tmp_path, 6)
    with open(path, "r+b") as f:
        f.seek(2000)
        f.write(b"\0damaged\0")
    assert not crumple._finished(tmp_path, 4)
    assert not path.exists() and not checksum_path(path).exists()


def test_bad_settings_are_refused():
    from graspsmith.errors import ConfigError

    with pytest.raises(ConfigError, match="shirt"):
        crumple.CrumpleCfg(cloth_type="shirt")
    with pytest.raises(ConfigError, match="fold_probs"):
        crumple.CrumpleCfg(fold_probs=(0.5, 0.5, 0.5))
    with pytest.raises(ConfigError, match="tilt_deg"):
        crumple.CrumpleCfg(tilt_deg=(50.0, 10.0))
