"""GNN estimator: graphs, labels, overfitting a tiny dataset, model files, predict CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("torch_geometric")

from graspsmith.cli.main import main as cli_main  # noqa: E402
from graspsmith.cloth.assets import make_cloth  # noqa: E402
from graspsmith.cloth.camera import DepthCamera, render_point_cloud  # noqa: E402
from graspsmith.cloth.estimate.gnn import (  # noqa: E402
    load_model,
    predict_grasps,
)
from graspsmith.cloth.estimate.graph import cloud_graph, mesh_graph, vertex_labels  # noqa: E402
from graspsmith.cloth.estimate.train import TrainCfg, train  # noqa: E402
from graspsmith.cloth.evaluate.analytic import flat_state  # noqa: E402
from graspsmith.cloth.sample_format import compute_scores, read_sample, write_sample  # noqa: E402
from graspsmith.cloth.types import ClothState  # noqa: E402
from graspsmith.errors import EstimateInputError, ModelFileError  # noqa: E402

CAM = DepthCamera(position=(0.0, -0.6, 1.2))


def _states() -> list[ClothState]:
    a = make_cloth("towel")
    out = [flat_state(a)]
    v = a.rest_vertices.copy()
    v[:, 2] = 0.04 * np.clip(1 - np.abs(v[:, 0]) / 0.1, 0, None)  # a ridge
    out.append(ClothState(asset=a, vertices=v))
    return out


def _write(tmp_path, states, name="data"):
    d = tmp_path / name
    d.mkdir()
    for i, st in enumerate(states):
        st = ClothState(asset=st.asset, vertices=st.vertices,
                        info={"engine": "analytic", "state": "crumpled"})
        pc = render_point_cloud(st.vertices, st.asset.faces, CAM)
        write_sample(d / f"sample_{i:06d}.h5", st, pc, seed=i, sample_index=i,
                     scores=compute_scores(st))
    return d


def test_flat_towel_labels_are_the_corners():
    st = _states()[0]
    lab = vertex_labels(st)
    corners = np.concatenate(list(st.asset.clusters.values()))
    assert set(np.flatnonzero(lab.group > 0)) == set(corners.tolist())
    assert lab.direction_mask.any()
    d = lab.direction[lab.direction_mask]
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-6)


def test_graphs_and_bad_mesh():
    st = _states()[1]
    g = mesh_graph(st.vertices, st.asset.faces)
    assert g.features.shape == (len(st.vertices), 7) and g.edge_index.shape[0] == 2
    assert g.features[:, 6].min() < g.features[:, 6].max()  # border vertices have fewer neighbours
    pc = render_point_cloud(st.vertices, st.asset.faces, CAM)
    cg = cloud_graph(pc.points, pc.vertex_index, CAM.position, k_graph=6, max_nodes=500)
    assert len(cg.positions) == min(500, len(pc.points))
    assert (cg.edge_index[0] != cg.edge_index[1]).all()
    v = np.r_[st.vertices, [[5.0, 5.0, 0.0]]]  # one vertex on no face
    with pytest.raises(EstimateInputError, match="isolated"):
        mesh_graph(v, st.asset.faces)


def test_augmentation_is_a_rigid_motion_about_z():
    import torch

    from graspsmith.cloth.estimate.train import augment_graph, sample_to_graph

    st = _states()[1]
    from graspsmith.cloth.sample_format import ClothSample

    pc = render_point_cloud(st.vertices, st.asset.faces, CAM)
    s = ClothSample(state=st, point_cloud=pc, seed=0, sample_index=0, engine="", state_kind="crumpled",
                    scores={}, format_version=1)
    g, _, _ = sample_to_graph(None, TrainCfg(), s)
    h = augment_graph(g, np.random.default_rng(3))
    torch.testing.assert_close(h.x[:, :3].norm(dim=1), g.x[:, :3].norm(dim=1))
    torch.testing.assert_close(h.x[:, 2], g.x[:, 2])  # heights unchanged
    torch.testing.assert_close(h.x[:, 3:6].norm(dim=1), g.x[:, 3:6].norm(dim=1))
    torch.testing.assert_close(h.x[:, 6:], g.x[:, 6:])  # degree unchanged
    torch.testing.assert_close(h.y_dir.norm(dim=1), g.y_dir.norm(dim=1))
    assert torch.equal(h.edge_index, g.edge_index) and torch.equal(h.y_group, g.y_group)
    # pairwise distances are kept (a rigid motion, possibly mirrored)
    def dist(x):
        x = x[:50, :3].double()
        return (x[:, None, :] - x[None, :, :]).norm(dim=-1)

    torch.testing.assert_close(dist(h.x), dist(g.x), atol=1e-6, rtol=1e-5)


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("gnn")
    states = _states()
    samples_dir = _write(tmp, states)
    samples = [read_sample(p) for p in sorted(samples_dir.glob("sample_*.h5"))]
    cfg = TrainCfg(epochs=150, lr=3e-3, hidden=64, layers=4, batch_graphs=2, checkpoint_every=50,
                   augment=False)  # memorise the two states
    res = train(samples_dir, tmp / "model", cfg, samples=(samples, []))
    return tmp, samples_dir, res, cfg, samples


def test_gnn_overfits_a_tiny_dataset(tiny_model):
    _, _, res, _, _ = tiny_model
    first = res.history[0]["train_loss"]
    last = min(h["train_loss"] for h in res.history[-10:])
    # the stated factor: 4x in 150 epochs (group and score fit; the closing-axis term plateaus
    # where neighbouring corner vertices got different accepted closings)
    assert last < first / 4, (first, last)
    assert (res.out / "loss.png").is_file() and (res.out / "checkpoint.pt").is_file()


def test_flat_towel_grasps_land_on_corners(tiny_model):
    _, _, res, _, samples = tiny_model
    est = load_model(res.model, cloth_type="towel")
    st = samples[0].state
    g = predict_grasps(est, state=st)
    corners = np.array([[-0.35, -0.35], [0.35, -0.35], [0.35, 0.35], [-0.35, 0.35]])
    for p in g.poses:  # each grasp within 8 cm of a towel corner (key clusters: 5 cm)
        assert np.linalg.norm(corners - p.position[:2], axis=1).min() < 0.08, p.position
    a, b = (p.position for p in g.poses)
    assert np.linalg.norm(a[:2] - b[:2]) >= 0.2


def test_training_is_deterministic_and_resumes(tiny_model, tmp_path):
    _, _, res, cfg, samples = tiny_model
    from dataclasses import replace

    short = replace(cfg, epochs=6, checkpoint_every=3)
    r1 = train("mem", tmp_path / "a", short, samples=(samples, []))
    r2 = train("mem", tmp_path / "b", replace(short, epochs=3), samples=(samples, []))
    r2 = train("mem", tmp_path / "b", short, samples=(samples, []))  # resumes after epoch 3
    assert r2.resumed_from == 3
    np.testing.assert_allclose([h["train_loss"] for h in r1.history],
                               [h["train_loss"] for h in r2.history], rtol=1e-5)


def test_model_round_trips_through_predict_cli(tiny_model, capsys):
    tmp, samples_dir, res, _, samples = tiny_model
    sample = sorted(samples_dir.glob("sample_*.h5"))[0]
    png = tmp / "pred.png"
    assert cli_main(["cloth", "predict", "--model", str(res.model), "--sample", str(sample),
                     "--draw", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    direct = predict_grasps(load_model(res.model), state=samples[0].state)
    assert len(out["grasps"]) == 2 and png.is_file()
    for gj, pose in zip(out["grasps"], direct.poses, strict=True):
        np.testing.assert_allclose(gj["position"], pose.position)
        R = np.array(gj["R_thesis"])
        np.testing.assert_allclose(R[:, 0], pose.approach)  # r_x = approach
        assert np.linalg.det(R) == pytest.approx(1.0)
    from graspsmith.cloth.evaluate.gripper import ParallelJawGripper

    sample = sorted(samples_dir.glob("sample_*.h5"))[1]
    assert cli_main(["cloth", "predict", "--model", str(res.model), "--sample", str(sample),
                     "--screen"]) == 0
    out = json.loads(capsys.readouterr().out)
    screened = predict_grasps(load_model(res.model), state=samples[1].state,
                              screen_gripper=ParallelJawGripper())
    assert out["settings"]["screen"] is True and out["method"] == "gnn"
    for gj, pose in zip(out["grasps"], screened.poses, strict=True):
        np.testing.assert_allclose(gj["position"], pose.position)


def test_other_version_or_cloth_type_is_refused(tiny_model, tmp_path, capsys):
    import torch

    from graspsmith.data.integrity import sha256_file, write_checksum_file

    _, _, res, _, _ = tiny_model
    blob = torch.load(res.model, weights_only=True)
    blob["format_version"] = 99
    bad = tmp_path / "v99.pt"
    torch.save(blob, bad)
    write_checksum_file(bad, sha256_file(bad))  # a verifiable file, refused for its content
    with pytest.raises(ModelFileError, match="version 99"):
        load_model(bad)
    with pytest.raises(ModelFileError, match="tshirt"):
        load_model(res.model, cloth_type="tshirt")
    ts = make_cloth("tshirt")
    st = ClothState(asset=ts, vertices=ts.rest_vertices.copy(), info={"engine": "analytic", "state": "crumpled"})
    d = tmp_path / "ts"
    d.mkdir()
    write_sample(d / "sample_000000.h5", st, render_point_cloud(st.vertices, ts.faces, CAM),
                 seed=0, sample_index=0, scores=None)
    capsys.readouterr()
    rc = cli_main(["cloth", "predict", "--model", str(bad), "--sample", str(d / "sample_000000.h5")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "version" in err[0]
    rc = cli_main(["cloth", "predict", "--model", str(res.model), "--sample", str(d / "sample_000000.h5")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "tshirt" in err[0]
    (tmp_path / "junk.pt").write_bytes(b"not a model")
    write_checksum_file(tmp_path / "junk.pt", sha256_file(tmp_path / "junk.pt"))
    with pytest.raises(ModelFileError, match="not a readable"):
        load_model(tmp_path / "junk.pt")


def test_sample_without_points_is_skipped_in_pointcloud_training(tiny_model, tmp_path):
    import json
    from dataclasses import replace

    from graspsmith.cloth.camera import PointCloud

    _, _, _, cfg, samples = tiny_model
    empty = PointCloud(points=np.zeros((0, 3)), face_index=np.zeros(0, np.int64),
                       vertex_index=np.zeros(0, np.int64), pixels=np.zeros((0, 2), np.int64),
                       depth=np.zeros(0), camera=CAM)
    blind = replace(samples[1], point_cloud=empty, seed=99)
    short = replace(cfg, input_mode="pointcloud", epochs=2, max_nodes=300)
    res = train("mem", tmp_path / "pc", short, samples=([samples[0], blind], []))
    info = json.loads((res.out / "train.json").read_text())
    assert info["n_train"] == 1 and len(info["skipped"]) == 1
    assert "0 points" in info["skipped"][0]["reason"]


def test_screened_choice_passes_the_checker_on_its_mesh(tiny_model):
    from graspsmith.cloth.evaluate.grasp import check_grasp
    from graspsmith.cloth.evaluate.gripper import ParallelJawGripper
    from graspsmith.errors import ConfigError

    _, _, res, _, samples = tiny_model
    est = load_model(res.model)
    st = samples[1].state
    g = predict_grasps(est, state=st, screen_gripper=ParallelJawGripper())
    assert all(check_grasp(st, p, ParallelJawGripper()).success for p in g.poses)
    a, b = (p.position for p in g.poses)
    assert np.linalg.norm(a[:2] - b[:2]) >= 0.2
    with pytest.raises(ConfigError, match="mesh-mode"):
        predict_grasps(est, state=None, screen_gripper=ParallelJawGripper())


def test_adjacent_pairing_takes_corners_that_share_an_edge(tiny_model):
    _, _, res, _, samples = tiny_model
    est = load_model(res.model)
    st = samples[0].state  # flat towel: corners 0.7 m apart along an edge, 0.99 m across
    g = predict_grasps(est, state=st, pair="adjacent")
    a, b = (p.position[:2] for p in g.poses)
    assert 0.45 <= np.linalg.norm(a - b) <= 0.85, (a, b)


def _flat_towel_pairing(cand_vertices, gr_of):
    """adjacent_pair on a flat towel whose network calls exactly the corner clusters key."""
    from graspsmith.cloth.estimate.pairing import ADJACENT_GEODESIC, adjacent_pair

    st = flat_state(make_cloth("towel", resolution=15))
    g = mesh_graph(st.vertices, st.asset.faces)
    key = np.zeros(len(st.vertices))
    for ids in st.asset.clusters.values():
        key[np.asarray(ids)] = 1.0
    gr = np.zeros(len(st.vertices))
    for v, x in gr_of.items():
        gr[v] = x
    cands = [(int(v), None) for v in cand_vertices]
    return st, adjacent_pair(st, g, cands, gr, key, ADJACENT_GEODESIC["towel"], 0.2)


def test_adjacent_pair_prefers_a_grasp_near_the_adjacent_corner_to_the_diagonal_one():
    """Corner C1 and the diagonal corner are graspable, the corners next to C1 are not: arm 1
    goes to the accepted node nearest an adjacent corner, not to the diagonal corner (a
    diagonal pull folds the towel in two) nor to a node elsewhere in the geodesic band."""
    st0 = flat_state(make_cloth("towel", resolution=15))
    rv, cl = st0.asset.rest_vertices, st0.asset.clusters
    corner = {k: int(np.asarray(v)[np.argmax(np.linalg.norm(rv[np.asarray(v), :2], axis=1))])
              for k, v in cl.items()}
    a, c = corner["C1"], corner["C3"]  # diagonal
    b = corner["C2"]
    inside = (rv[a, :2] + rv[b, :2]) / 2 + 0.3 * (rv[c, :2] - rv[a, :2]) / np.linalg.norm(rv[c, :2] - rv[a, :2])
    far_in_band = int(np.argmin(np.linalg.norm(rv[:, :2] - inside, axis=1)))  # ~0.5 m from C1
    toward_b = rv[b, :2] + 0.08 * (rv[a, :2] - rv[b, :2]) / 0.7  # on the edge, 8 cm from C2
    near_b = int(np.argmin(np.linalg.norm(rv[:, :2] - toward_b, axis=1)))
    cands = [a, c, far_in_band, near_b]
    st, ab = _flat_towel_pairing(cands, {a: 1.0, c: 0.95, far_in_band: 0.3, near_b: 0.05})
    assert ab is not None
    assert {cands[ab[0]], cands[ab[1]]} == {a, near_b}
    # once C2 itself is accepted, it is the partner
    st, ab = _flat_towel_pairing(cands + [b], {a: 1.0, c: 0.95, near_b: 0.05, b: 0.9})
    assert {(cands + [b])[ab[0]], (cands + [b])[ab[1]]} == {a, b}


def test_camera_adjacent_pair_avoids_the_diagonal_by_straight_distance():
    """Camera only (``state`` None): straight distances between the nodes, band (0, 0.85 m).
    C1 and its diagonal corner C3 (0.99 m apart) are the two best nodes; arm 1 goes to the
    accepted node near the adjacent corner C2 instead, as along the mesh."""
    from graspsmith.cloth.estimate.pairing import ADJACENT_GEODESIC, adjacent_pair

    st = flat_state(make_cloth("towel", resolution=15))
    rv, cl = st.asset.rest_vertices, st.asset.clusters
    corner = {k: int(np.asarray(v)[np.argmax(np.linalg.norm(rv[np.asarray(v), :2], axis=1))])
              for k, v in cl.items()}
    a, b, c = corner["C1"], corner["C2"], corner["C3"]
    near_b = int(np.argmin(np.linalg.norm(rv[:, :2] - (rv[b, :2] + 0.08 * (rv[a, :2] - rv[b, :2])
                                                        / 0.7), axis=1)))
    g = mesh_graph(st.vertices, st.asset.faces)  # positions only: nothing along the mesh is used
    key = np.zeros(len(rv))
    for ids in cl.values():
        key[np.asarray(ids)] = 1.0
    gr = np.zeros(len(rv))
    gr[[a, c, near_b]] = [1.0, 0.95, 0.05]
    cands = [(a, None), (c, None), (near_b, None)]
    ab = adjacent_pair(None, g, cands, gr, key, ADJACENT_GEODESIC["towel"], 0.2)
    assert ab is not None and {cands[ab[0]][0], cands[ab[1]][0]} == {a, near_b}
    # with the suppressed calls only (one per corner), the same pair
    calls = np.array([corner[k] for k in sorted(corner)])
    ab = adjacent_pair(None, g, cands, gr, key, ADJACENT_GEODESIC["towel"], 0.2, calls=calls)
    assert ab is not None and {cands[ab[0]][0], cands[ab[1]][0]} == {a, near_b}


def test_adjacent_pair_is_none_without_a_key_vertex_in_the_band():
    """Only C1's own cluster is called key: nothing lies 0.45-0.85 m from a candidate."""
    from graspsmith.cloth.estimate.pairing import ADJACENT_GEODESIC, adjacent_pair

    st = flat_state(make_cloth("towel", resolution=15))
    g = mesh_graph(st.vertices, st.asset.faces)
    c1 = np.asarray(st.asset.clusters["C1"])
    key = np.zeros(len(st.vertices))
    key[c1] = 1.0
    cands = [(int(c1[0]), None), (int(np.asarray(st.asset.clusters["C3"])[0]), None)]
    assert adjacent_pair(st, g, cands, np.ones(len(key)), key, ADJACENT_GEODESIC["towel"], 0.2) is None


def test_tshirt_adjacent_band_pairs_the_mirror_shoulder_not_the_sleeve_or_the_hem():
    """On a flat T-shirt whose network calls every key cluster key, a shoulder is paired with
    the other shoulder, though its own sleeve end and its own hem corner score higher; every
    vertex of one hem corner has a partner in the band on the other, and no sleeve-end vertex
    has a key vertex in the band of its own shoulder."""
    from graspsmith.cloth.assets import cluster_key_points
    from graspsmith.cloth.estimate.pairing import ADJACENT_GEODESIC, adjacent_pair, mesh_geodesics

    st = flat_state(make_cloth("tshirt"))
    g = mesh_graph(st.vertices, st.asset.faces)
    rv, cl = st.asset.rest_vertices, {k: np.asarray(v) for k, v in st.asset.clusters.items()}
    kp = cluster_key_points("tshirt")
    at = {k: int(cl[k][np.argmin(np.linalg.norm(rv[cl[k], :2] - kp[k][:2], axis=1))]) for k in cl}
    key = np.zeros(len(st.vertices))
    for ids in cl.values():
        key[ids] = 1.0
    band = ADJACENT_GEODESIC["tshirt"]
    cands = [at["C5"], at["C9"], at["C7"], at["C6"]]  # shoulder, its sleeve, its hem, mirror
    gr = np.zeros(len(st.vertices))
    gr[cands] = [0.5, 1.0, 1.0, 0.4]
    ab = adjacent_pair(st, g, [(v, None) for v in cands], gr, key, band, 0.2)
    assert ab is not None and {cands[ab[0]], cands[ab[1]]} == {at["C5"], at["C6"]}
    hem = mesh_geodesics(st, cl["C7"])[:, cl["C8"]]
    assert (((hem >= band[0]) & (hem <= band[1])).any(axis=1)).all()
    for shoulder, sleeve in (("C5", "C9"), ("C6", "C10")):
        d = mesh_geodesics(st, cl[sleeve])[:, cl[shoulder]]
        assert not ((d >= band[0]) & (d <= band[1])).any()


def test_train_cli_writes_a_model_resumes_and_refuses_other_settings(tiny_model, tmp_path, capsys):
    _, samples_dir, _, _, _ = tiny_model
    out = tmp_path / "cli_model"
    base = ["cloth", "train", "--data", str(samples_dir), "--out", str(out), "--hidden", "16",
            "--layers", "2", "--val-fraction", "0.5", "--no-progress"]
    assert cli_main(base + ["--epochs", "2"]) == 0
    for name in ("model.pt", "checkpoint.pt", "history.json", "loss.png", "train.json", "run.json"):
        assert (out / name).is_file(), name
    info = json.loads((out / "train.json").read_text())
    assert info["n_train"] == 1 and info["n_val"] == 1  # the seeded split of two files
    assert info["config"]["seed"] == 0 and info["config"]["epochs"] == 2
    assert cli_main(base + ["--epochs", "3"]) == 0  # continues after epoch 2
    assert "resumed after 2" in capsys.readouterr().out
    assert len(json.loads((out / "history.json").read_text())) == 3
    rc = cli_main(base + ["--epochs", "3", "--lr", "0.1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "lr" in err[0]
    assert load_model(out / "model.pt").meta["train_cfg"]["hidden"] == 16


def _noisy_cloud(n: int = 3000) -> np.ndarray:
    rng = np.random.default_rng(7)
    xy = rng.uniform(-0.35, 0.35, size=(n, 2))
    return np.c_[xy, 0.03 * (1 + np.sin(9 * xy[:, 0])) + rng.normal(0, 0.002, n)]


def test_cloud_graph_edges_are_the_symmetrised_knn_of_scipy():
    """The grid search and 1-D pair keys give the graph of cKDTree + np.unique(axis=0)."""
    from scipy.spatial import cKDTree

    p = _noisy_cloud()
    g = cloud_graph(p, None, (0.0, -0.6, 1.2), k_graph=8, max_nodes=2048)
    q = g.positions
    _, idx = cKDTree(q).query(q, k=9)
    src = np.repeat(np.arange(len(q)), 8)
    e = np.unique(np.sort(np.stack([src, idx[:, 1:].reshape(-1)], axis=1), axis=1), axis=0)
    e = e[e[:, 0] != e[:, 1]]
    np.testing.assert_array_equal(g.edge_index, np.concatenate([e.T, e.T[::-1]], axis=1))
    # the border offset from the PCA's sums equals the explicit gather over k_pca - 1 = 29
    _, nb = cKDTree(q).query(q, k=30)
    nq = q[nb[:, 1:]]
    r = np.linalg.norm(nq - q[:, None], axis=2).mean(axis=1)
    np.testing.assert_allclose(g.features[:, 7:10], (nq.mean(axis=1) - q) / r[:, None], atol=1e-5)


@pytest.mark.parametrize("mode", ["mesh", "pointcloud"])
def test_sparse_mean_aggregation_equals_edge_index_message_passing(mode):
    import torch

    from graspsmith.cloth.estimate.gnn import GNNCfg, build_network, mean_adjacency

    if mode == "mesh":
        st = _states()[1]
        g = mesh_graph(st.vertices, st.asset.faces)
    else:
        g = cloud_graph(_noisy_cloud(), None, (0.0, -0.6, 1.2), k_graph=8, max_nodes=2048)
    from graspsmith.cloth.estimate.graph import N_FEATURES_BY_MODE

    net = build_network(GNNCfg(n_features=N_FEATURES_BY_MODE[mode])).eval()
    x = torch.from_numpy(g.features)
    with torch.inference_mode():
        ref = net(x, torch.from_numpy(g.edge_index))
        got = net(x, mean_adjacency(g.edge_index, len(x)))
    for a, b in zip(got, ref, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)


def test_point_cloud_model_screens_on_the_camera_view(tiny_model, tmp_path):
    from dataclasses import replace

    from graspsmith.cloth.estimate.free_space import DepthView, camera_screen
    from graspsmith.cloth.evaluate.gripper import ParallelJawGripper
    from graspsmith.errors import ConfigError

    _, _, _, cfg, samples = tiny_model
    res = train("mem", tmp_path / "pc", replace(cfg, input_mode="pointcloud", epochs=3, max_nodes=600),
                samples=(samples, []))
    est = load_model(res.model)
    assert est.meta["model_cfg"]["n_features"] == 11
    s = samples[1]
    grip = ParallelJawGripper()
    g = predict_grasps(est, state=s.state, point_cloud=s.point_cloud, screen_gripper=grip)
    view = DepthView.from_cloud(s.point_cloud)
    assert [camera_screen(view, p, grip) for p in g.poses] == ["", ""]
    for nms in (None, 0.1):  # camera-only adjacent pairing: no mesh needed
        r = predict_grasps(est, point_cloud=s.point_cloud, pair="adjacent", key_nms=nms)
        d = np.linalg.norm(r.positions[r.nodes[0], :2] - r.positions[r.nodes[1], :2])
        assert d >= 0.2 - 1e-9
    with pytest.raises(ConfigError, match="key_nms"):
        predict_grasps(est, point_cloud=s.point_cloud, key_nms=0.1)


def test_point_cloud_model_of_the_old_feature_set_is_refused(tiny_model, tmp_path):
    import torch

    from graspsmith.cloth.estimate.gnn import GNNCfg, build_network, save_model
    from graspsmith.errors import ConfigError

    _, _, res, _, _ = tiny_model
    blob = torch.load(res.model, weights_only=True)  # a mesh model (7 features)
    blob["input_mode"] = "pointcloud"  # as a point-cloud model written before the 11 features
    torch.save(blob, tmp_path / "old.pt")
    with pytest.raises(ModelFileError, match="retrain"):
        load_model(tmp_path / "old.pt", trust_unverified=True)  # hand-made: no checksum
    with pytest.raises(ConfigError, match="11 node features"):
        save_model(tmp_path / "x.pt", build_network(GNNCfg()), GNNCfg(), cloth_type="towel",
                   input_mode="pointcloud", graph_cfg={}, train_cfg={}, history=[])


def test_subnormal_weights_are_zeroed_on_load(tiny_model, tmp_path):
    import torch

    _, _, res, _, samples = tiny_model
    blob = torch.load(res.model, weights_only=True)
    key = next(k for k, v in blob["state_dict"].items() if v.is_floating_point() and v.numel() > 1)
    blob["state_dict"][key].view(-1)[0] = 1e-40  # subnormal in float32
    torch.save(blob, tmp_path / "sub.pt")
    est = load_model(tmp_path / "sub.pt", trust_unverified=True)  # hand-made: no checksum
    w = est.network.state_dict()[key].view(-1)[0]
    assert float(w) == 0.0
    tiny = torch.finfo(torch.float32).tiny
    assert all(not bool(((v.abs() < tiny) & (v != 0)).any()) for v in est.network.state_dict().values())


def test_mesh_screen_refuses_a_grasp_that_also_holds_another_layer():
    """A corner grasp passes the mesh screen on a flat towel; with a vertex from 0.4 m away
    folded in under the corner, the same grasp still holds but would hold two layers (the
    pull would stop when the second goes taut), so the screen refuses it."""
    from types import SimpleNamespace

    from graspsmith.cloth.estimate.gnn import SECOND_LAYER_DISTANCE, _screen, node_poses
    from graspsmith.cloth.evaluate.grasp import check_grasp
    from graspsmith.cloth.evaluate.gripper import ParallelJawGripper

    st = flat_state(make_cloth("towel", resolution=15))
    rv = st.asset.rest_vertices
    ids = np.asarray(st.asset.clusters["C1"])
    c = int(ids[np.argmax(np.linalg.norm(rv[ids, :2], axis=1))])  # the corner itself
    g = mesh_graph(st.vertices, st.asset.faces)
    inward = -rv[c].copy()
    inward[2] = 0.0
    grip = ParallelJawGripper()
    est = SimpleNamespace(input_mode="mesh")
    pose = next(p for p in node_poses(g, c, inward / np.linalg.norm(inward))
                if check_grasp(st, p, grip).success)
    assert _screen(est, st, None, grip, 0.0)(pose, c)
    far = int(np.argmin(np.abs(np.linalg.norm(rv[:, :2] - rv[c, :2], axis=1) - 0.4)))
    v = st.vertices.copy()
    v[far] = v[c] - [0.0, 0.0, 0.002]  # under the corner, inside the jaws
    folded = ClothState(asset=st.asset, vertices=v)
    held = check_grasp(folded, pose, grip)
    assert held.success and far in held.captured
    assert np.linalg.norm(rv[far] - rv[c]) > SECOND_LAYER_DISTANCE
    assert not _screen(est, folded, None, grip, 0.0)(pose, c)


def test_class_weight_power_scales_the_inverse_frequency():
    import torch

    from graspsmith.cloth.estimate.train import class_weights
    from graspsmith.errors import ConfigError

    class G:  # a graph's labels are all class_weights reads
        def __init__(self, y):
            self.y_group = torch.tensor(y)

    graphs = [G([0] * 90 + [1] * 9 + [2] * 1)]  # frequencies 0.9, 0.09, 0.01; class 3 absent
    inv = np.array([100 / 90, 100 / 9, 100 / 1]) / 4
    for power in (1.0, 0.5, 0.0):
        w = class_weights(graphs, 4, max_weight=50.0, power=power).numpy()
        want = inv ** power / (inv ** power).mean()
        np.testing.assert_allclose(w[:3], want, rtol=1e-6)
        assert w[3] == 0.0  # absent
    np.testing.assert_allclose(class_weights(graphs, 4, 50.0, 0.0).numpy()[:3], 1.0)
    assert class_weights(graphs, 4, 1.5).numpy().max() == pytest.approx(1.5)  # the cap
    for bad in (-0.5, 2.5, float("nan"), "0.5", True):
        with pytest.raises(ConfigError, match="class_weight_power"):
            TrainCfg(class_weight_power=bad)


def test_class_weight_power_is_a_run_setting_but_its_default_keeps_old_runs(tiny_model, tmp_path, capsys):
    _, samples_dir, _, _, _ = tiny_model
    out = tmp_path / "cw_model"
    base = ["cloth", "train", "--data", str(samples_dir), "--out", str(out), "--hidden", "16",
            "--layers", "2", "--val-fraction", "0.5", "--no-progress", "--epochs", "1"]
    assert cli_main(base) == 0
    run = json.loads((out / "run.json").read_text())
    assert "class_weight_power" not in json.dumps(run)  # the default: a run made before it resumes
    rc = cli_main(base + ["--class-weight-power", "0.5"])  # another weighting: another run
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    out2 = tmp_path / "cw_model_half"
    assert cli_main([*base[:5], str(out2), *base[6:], "--class-weight-power", "0.5"]) == 0
    assert load_model(out2 / "model.pt").meta["train_cfg"]["class_weight_power"] == 0.5
