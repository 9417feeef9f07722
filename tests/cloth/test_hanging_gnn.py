"""The GNN's second grasp on a hanging cloth: the edge grasp it executes, the labels a model
is trained on for it, and training on hanging states.

The hanging states are :func:`~graspsmith.cloth.simulate.shared.hang_start` sheets (the
flat towel turned into a vertical plane below the held vertex), so no simulation is needed.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from graspsmith.cloth.assets import make_cloth
from graspsmith.cloth.camera import DepthCamera, render_point_cloud
from graspsmith.cloth.estimate.graph import GROUPS, hanging_vertex_labels
from graspsmith.cloth.evaluate.grasp import REASON_TABLE, check_grasp, clears_table
from graspsmith.cloth.evaluate.gripper import ParallelJawGripper
from graspsmith.cloth.evaluate.hanging import edge_pose, hanging_plane_normal
from graspsmith.cloth.sample_format import ClothSample
from graspsmith.cloth.simulate.shared import hang_start
from graspsmith.cloth.types import ClothState
from graspsmith.errors import ConfigError, StoreError

G = ParallelJawGripper()
HEIGHT = 1.1  # [m]: the diamond's lowest corner stays about 0.11 m above the table
CAM = DepthCamera(position=(0.0, -0.8, 1.2))


def _key_vertex(asset, name):
    ids = np.asarray(asset.clusters[name])
    c = asset.rest_vertices.mean(axis=0)
    return int(ids[np.argmax(np.linalg.norm(asset.rest_vertices[ids] - c, axis=1))])


def _hanging(asset, vid, seed=0) -> ClothState:
    v = hang_start(asset, vid, HEIGHT, np.random.default_rng(seed))
    return ClothState(asset, v, {"state": "hanging", "held_vertex": vid, "height": HEIGHT})


@pytest.fixture(scope="module")
def towel():
    return make_cloth("towel")


@pytest.fixture(scope="module")
def diamond(towel):
    """The towel hanging from the key vertex of its first corner cluster."""
    first = sorted(towel.clusters)[0]
    return _hanging(towel, _key_vertex(towel, first)), first


def test_edge_grasp_at_the_bottom_corner_goes_up_into_the_sheet_and_holds(diamond):
    st, _ = diamond
    v = st.vertices
    low = int(np.argmin(v[:, 2]))
    pose = edge_pose(v, v[low], 0.003)
    n = hanging_plane_normal(v)
    assert pose.approach[2] > 0.9  # from below, within the sheet
    assert abs(pose.approach @ n) < 0.05
    assert abs(abs(pose.closing @ n) - 1.0) < 0.05  # one finger on each side of the sheet
    c = check_grasp(st, pose, G, table_z=-1.0)  # the cloth far above the table
    assert c.success and low in c.captured.tolist()
    assert check_grasp(st, pose, G).reason == REASON_TABLE  # 0.11 m above it: the fingers hit it
    cam = np.asarray(CAM.position)
    safe = edge_pose(v, v[low], 0.003, cam, G, 0.0)  # the first candidate that clears the table
    assert clears_table(safe, G, 0.0) and not clears_table(pose, G, 0.0)
    np.testing.assert_allclose(safe.approach, (v[low] - cam) / np.linalg.norm(v[low] - cam), atol=1e-9)


def test_inside_the_sheet_the_grasp_follows_the_camera_ray_or_there_is_none(diamond):
    st, _ = diamond
    v = st.vertices
    centre = int(np.argmin(np.linalg.norm(st.asset.rest_vertices, axis=1)))
    cam = np.asarray(CAM.position)
    pose = edge_pose(v, v[centre], 0.003, cam)
    ray = (v[centre] - cam) / np.linalg.norm(v[centre] - cam)
    np.testing.assert_allclose(pose.approach, ray, atol=1e-9)
    assert abs(pose.closing[2]) < 1e-9  # the jaws close horizontally
    assert edge_pose(v, v[centre], 0.003) is None


def test_hanging_labels_make_the_far_corner_the_best_and_the_held_one_infeasible(diamond):
    st, held_cluster = diamond
    a, v = st.asset, st.vertices
    h = st.info["held_vertex"]
    lab = hanging_vertex_labels(st, CAM.position)
    g = GROUPS["towel"]
    key = np.concatenate([np.asarray(i) for i in a.clusters.values()])
    assert (lab.group[np.setdiff1d(np.arange(len(v)), key)] == 0).all()  # G_none off the clusters
    assert (lab.group[a.clusters[held_cluster]] == g.index("G3")).all()  # arm 0 holds it
    far = {n: np.linalg.norm(a.rest_vertices[ids].mean(0) - a.rest_vertices[h]) for n, ids in a.clusters.items()
           if n != held_cluster}
    best = max(far, key=far.get)
    ids = np.asarray(a.clusters[best])
    assert lab.direction_mask[ids].any()  # the bottom corner can be grasped on its edge
    np.testing.assert_allclose(lab.score[ids][lab.direction_mask[ids]], 1.0)
    assert (lab.group[ids][lab.direction_mask[ids]] == g.index("G1")).all()
    for name in far:  # scores are rest-shape distances over the largest one
        m = lab.direction_mask[a.clusters[name]]
        np.testing.assert_allclose(lab.score[a.clusters[name]][m], far[name] / far[best], rtol=1e-6)
    for vid in np.flatnonzero(lab.direction_mask):  # every feasible vertex: far, and accepted
        assert np.linalg.norm(v[vid] - v[h]) >= 0.2
        pose = edge_pose(v, v[vid], 0.003, np.asarray(CAM.position), G, 0.0)
        assert check_grasp(st, pose, G).success
        np.testing.assert_allclose(lab.direction[vid], pose.closing, atol=1e-6)
    assert not lab.score[~lab.direction_mask].any()


def _sample(st, i, kind):
    pc = render_point_cloud(st.vertices, st.asset.faces, CAM)
    return ClothSample(state=st, point_cloud=pc, seed=i, sample_index=i, engine="analytic",
                       state_kind=kind, scores={}, format_version=1)


def test_a_model_trained_on_hanging_states_says_so_and_a_mix_is_refused(towel, tmp_path):
    pytest.importorskip("torch_geometric")
    from graspsmith.cloth.estimate.gnn import load_model
    from graspsmith.cloth.estimate.train import TrainCfg, train
    from graspsmith.cloth.evaluate.analytic import flat_state

    keys = [_key_vertex(towel, n) for n in sorted(towel.clusters)]
    hanging = [_sample(_hanging(towel, k, seed=i), i, "hanging") for i, k in enumerate(keys[:2])]
    cfg = TrainCfg(input_mode="pointcloud", epochs=2, max_nodes=300, checkpoint_every=1)
    res = train("mem", tmp_path / "hang", cfg, samples=(hanging, []))
    est = load_model(res.model)
    assert est.state_kind == "hanging"
    assert json.loads((res.out / "train.json").read_text())["state_kind"] == "hanging"
    lying = _sample(replace(flat_state(towel), info={"state": "crumpled"}), 9, "crumpled")
    with pytest.raises(StoreError, match="one state kind"):
        train("mem", tmp_path / "mix", cfg, samples=([hanging[0], lying], []))


def test_gnn_on_table_data_records_no_state_kind_and_without_a_hanging_model_uses_the_table_one():
    pytest.importorskip("torch_geometric")
    from graspsmith.cloth.estimate.shipped import MODELS_DIR
    from graspsmith.cloth.methods import method_settings
    from graspsmith.cloth.methods.gnn import GNNMethod

    table = GNNMethod(cloth_type="towel", state_kind="crumpled")
    assert "state_kind" not in method_settings(table)  # the reports made before keep their fingerprint
    assert table.model == str(MODELS_DIR / "towel_pointcloud.pt")
    mesh = GNNMethod(cloth_type="towel", input="mesh", state_kind="hanging")  # no hanging mesh model ships
    assert mesh.model == str(MODELS_DIR / "towel_mesh.pt")
    assert method_settings(mesh)["state_kind"] == "hanging"
    with pytest.raises(ConfigError, match="state_kind"):
        GNNMethod(cloth_type="towel", state_kind="folded")


def test_held_key_takes_the_best_key_call_that_shares_an_edge_not_the_diagonal():
    from graspsmith.cloth.methods.gnn import _partner_of_held

    # nodes: 0 near the held corner, 1 an adjacent corner (0.7 m), 2 the diagonal (0.95 m),
    # 3 a non-key node in reach with the highest graspability
    prob = np.array([[0.1, 0.9, 0, 0], [0.2, 0.8, 0, 0], [0.05, 0.95, 0, 0], [0.9, 0.1, 0, 0]])
    dist = np.array([0.05, 0.7, 0.95, 0.5])
    gr = np.array([0.9, 0.5, 0.9, 0.99])
    far = np.flatnonzero(dist >= 0.2)
    assert _partner_of_held(prob, dist, far, gr, reach=0.85) == 1
    assert _partner_of_held(prob, dist, far, gr, reach=0.6) is None  # only the diagonal is key


def test_held_key_is_recorded_only_when_given():
    pytest.importorskip("torch_geometric")
    from graspsmith.cloth.methods import method_settings
    from graspsmith.cloth.methods.gnn import GNNMethod

    assert "held_key" not in method_settings(GNNMethod(cloth_type="towel", state_kind="hanging"))
    assert method_settings(GNNMethod(cloth_type="towel", state_kind="hanging", held_key=True))["held_key"] is True
    with pytest.raises(ConfigError, match="--held-key is for hanging cloth"):
        GNNMethod(cloth_type="towel", state_kind="crumpled", held_key=True)
