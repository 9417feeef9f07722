"""Key-vertex calls: precision / recall against hand-built clusters, non-maximum suppression
on known layouts, mesh distances of the calls, and the measurement script on a bundled sample."""

from __future__ import annotations

import importlib.util
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from torch.testing import assert_close

from graspsmith.cloth.assets import cluster_key_points, make_cloth
from graspsmith.cloth.estimate.graph import NodeGraph
from graspsmith.cloth.estimate.key_calls import (
    call_distances,
    key_call_stats,
    key_calls,
    key_probability,
    suppress_calls,
)
from graspsmith.cloth.types import ClothState
from graspsmith.errors import ConfigError, ShapeError

ROOT = Path(__file__).resolve().parents[2]


def _graph(pos: np.ndarray, vertex_ids: np.ndarray | None = None) -> NodeGraph:
    n = len(pos)
    return NodeGraph(features=np.zeros((n, 7), np.float32), edge_index=np.zeros((2, 0), np.int64),
                     positions=np.asarray(pos, np.float64),
                     vertex_ids=np.arange(n) if vertex_ids is None else np.asarray(vertex_ids))


def test_precision_and_recall_of_a_hand_built_case():
    clusters = {"C1": np.array([0, 1]), "C2": np.array([5, 6]), "C3": np.array([8])}
    st = key_call_stats(np.array([0, 1, 3]), clusters, graph_vertices=np.arange(5))
    assert (st.n_calls, st.n_true) == (3, 2)
    assert st.precision == pytest.approx(2 / 3)
    assert st.clusters_hit == ("C1",)
    assert st.recall == pytest.approx(1 / 3)
    assert st.n_clusters_seen == 1 and st.recall_seen == 1.0  # only C1 is in the graph
    # a vertex called through two nodes counts twice; -1 (unknown vertex) is never true
    st = key_call_stats(np.array([5, 5, 8, -1]), clusters)
    assert (st.n_true, st.precision, st.recall, st.n_clusters_seen) == (3, 0.75, 2 / 3, 3)
    none = key_call_stats(np.zeros(0, np.int64), clusters)
    assert math.isnan(none.precision) and none.recall == 0.0 and none.n_calls == 0


def test_key_probability_and_calls():
    prob = np.array([[0.9, 0.1, 0.0, 0.0], [0.2, 0.5, 0.3, 0.0], [0.05, 0.0, 0.0, 0.95],
                     [0.5, 0.5, 0.0, 0.0]])
    key = key_probability(("G_none", "G1", "G2", "G3"), prob)
    assert_close(key, np.array([0.1, 0.8, 0.95, 0.5]))
    assert key_calls(key).tolist() == [2, 1]  # best first; 0.5 is not above the threshold
    assert key_calls(key, 0.9).tolist() == [2]
    with pytest.raises(ShapeError, match=r"\(N, 3\)"):
        key_probability(("G_none", "G1", "G2"), prob)
    with pytest.raises(ConfigError, match="1.5"):
        key_calls(key, 1.5)


def test_non_maximum_suppression_keeps_the_best_call_of_each_neighbourhood():
    pos = np.array([[0.0, 0, 0], [0.01, 0, 0], [0.02, 0, 0], [0.2, 0, 0], [0.21, 0, 0]])
    key = np.array([0.9, 0.95, 0.6, 0.7, 0.8])
    calls = key_calls(key)
    d = call_distances(_graph(pos), calls)
    assert_close(d[0, 1], 0.01)  # calls[0] = node 1, calls[1] = node 0
    assert suppress_calls(key, calls, d, 0.05).tolist() == [1, 4]
    assert suppress_calls(key, calls, d, 0.05, top_k=1).tolist() == [1]
    assert sorted(suppress_calls(key, calls, d, 0.0).tolist()) == [0, 1, 2, 3, 4]
    assert suppress_calls(key, calls[:0], d[:0, :0], 0.05).tolist() == []
    with pytest.raises(ShapeError):
        suppress_calls(key, calls, d[:2], 0.05)


def test_mesh_distances_of_calls_run_along_the_cloth():
    asset = make_cloth("towel", 8)
    # fold the towel in half over x = 0 (layers 2 cm apart; vertex columns at x = +-0.05,
    # ..., +-0.35): the corners C1 and C2 lie on top of each other, 0.02 m apart straight,
    # 0.3 + 0.02 + 0.3 m along the mesh (to the crease, across it, back)
    v = asset.rest_vertices.copy()
    right = v[:, 0] > 1e-9
    v[right, 0] *= -1.0
    v[right, 2] = 0.02
    state = ClothState(asset=asset, vertices=v)
    kp = cluster_key_points("towel")
    c1, c2 = (int(np.argmin(np.linalg.norm(asset.rest_vertices - kp[c], axis=1))) for c in ("C1", "C2"))
    g = _graph(v)
    straight = call_distances(g, np.array([c1, c2]))
    along = call_distances(g, np.array([c1, c2]), state)
    assert_close(straight[0, 1], 0.02)
    assert_close(along[0, 1], 0.62)
    assert_close(np.diag(along).copy(), np.zeros(2))


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_measurement_script_on_the_bundled_sample(tmp_path):
    pytest.importorskip("torch_geometric")
    from graspsmith.cloth.estimate.shipped import shipped_model
    from graspsmith.cloth.sample_format import BUNDLED_DIR
    from graspsmith.data.integrity import sha256_file, write_checksum_file

    dst = tmp_path / "sample_000000.h5"
    shutil.copy(BUNDLED_DIR / "towel.h5", dst)
    write_checksum_file(dst, sha256_file(dst))
    kp = _script("cloth_key_precision")
    res = kp.measure(tmp_path, shipped_model("towel", "mesh"), rules=("t0.5", "t0.9", "topk"))
    (a,), (b,), (c,) = res["t0.5"], res["t0.9"], res["topk"]
    assert a["n_calls"] >= b["n_calls"] >= 1 and c["n_calls"] <= 4
    for r in (a, b, c):
        assert 0.0 <= r["precision"] <= 1.0 and 0.0 <= r["recall"] <= 1.0
        assert r["n_true"] <= r["n_calls"] and len(r["clusters_hit"]) == round(4 * r["recall"])
    assert "| topk | 1 |" in kp.table("m", res)


def test_adjacent_pairing_on_suppressed_calls_gives_valid_grasps():
    pytest.importorskip("torch_geometric")
    from graspsmith.cloth.estimate.gnn import load_model, predict_grasps
    from graspsmith.cloth.estimate.shipped import shipped_model
    from graspsmith.cloth.sample_format import read_sample, resolve_sample

    s = read_sample(resolve_sample("towel"))
    est = load_model(shipped_model("towel", "mesh"))
    for nms in (None, 0.1):
        r = predict_grasps(est, state=s.state, pair="adjacent", key_nms=nms)
        assert len(r.poses) == 2 and (r.target_vertices >= 0).all()
        d = np.linalg.norm(r.positions[r.nodes[0], :2] - r.positions[r.nodes[1], :2])
        assert d >= 0.2 - 1e-9


def test_the_shipped_tshirt_mesh_model_calls_each_key_cluster_once(tmp_path):
    """The bundled T-shirt (held out from the shipped models): the mesh model's calls are
    mostly key vertices, and suppression with a cap at the cluster count keeps exactly one
    vertex of each of the 6 clusters (docs/results.md, "Full-size T-shirt models"; the
    1 / frequency-weighted model of the same data kept 2-3)."""
    pytest.importorskip("torch_geometric")
    from graspsmith.cloth.estimate.shipped import shipped_model
    from graspsmith.cloth.sample_format import BUNDLED_DIR
    from graspsmith.data.integrity import sha256_file, write_checksum_file

    dst = tmp_path / "sample_000011.h5"
    shutil.copy(BUNDLED_DIR / "tshirt.h5", dst)
    write_checksum_file(dst, sha256_file(dst))
    kp = _script("cloth_key_precision")
    res = kp.measure(tmp_path, shipped_model("tshirt", "mesh"), rules=("t0.5", "topk"))
    (a,), (c,) = res["t0.5"], res["topk"]
    assert a["precision"] >= 0.6 and a["recall"] == 1.0
    assert c["n_calls"] == 6 and c["precision"] == 1.0 and c["recall"] == 1.0
    km = _script("cloth_key_map")
    out = tmp_path / "map.png"
    assert km.main(["--data", str(tmp_path), "--model", str(shipped_model("tshirt", "mesh")),
                    "--n", "1", "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000
