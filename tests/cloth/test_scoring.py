"""Algorithm 1 (key-cluster occlusion scoring) against analytic folds and brute force."""

from __future__ import annotations

import numpy as np
import pytest

from graspsmith.cloth.assets import make_cloth
from graspsmith.cloth.evaluate.analytic import flat_state, folded_in_half
from graspsmith.cloth.scoring import (
    normalise_scores,
    ray_hit_counts,
    score_clusters,
    vertex_normals,
)
from graspsmith.errors import ConfigError, ShapeError


def _moller_trumbore_count(origin, direction, tri, eps=1e-12):
    """Brute force: number of triangles (F, 3, 3) the ray origin + t d, t > 0, crosses."""
    e1 = tri[:, 1] - tri[:, 0]
    e2 = tri[:, 2] - tri[:, 0]
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > eps
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - tri[:, 0]
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return int(hit.sum())


def _brute_counts(verts, faces, vids, mode, eps=1e-5):
    n = vertex_normals(verts, faces)
    out = []
    for vid in vids:
        d = n[vid]
        if mode == "up" and d[2] < 0:
            d = -d
        others = ~np.any(faces == vid, axis=1)  # faces containing the vertex never count
        tri = verts[faces[others]]
        c = _moller_trumbore_count(verts[vid] + eps * d, d, tri)
        if mode == "two_sided":
            c += _moller_trumbore_count(verts[vid] - eps * d, -d, tri)
        out.append(c)
    return np.array(out)


def _crumpled_two_layer(rng, res=12):
    """A noisy towel folded over itself: random, generic (no grazing rays)."""
    asset = make_cloth("towel", res)
    state = folded_in_half(asset, radius=0.03)
    v = state.vertices + rng.normal(scale=0.006, size=state.vertices.shape)
    return v, asset.faces


@pytest.mark.parametrize("mode", ["face", "up", "two_sided"])
def test_embree_counts_match_brute_force(mode):
    rng = np.random.default_rng(3)
    for _ in range(3):
        v, f = _crumpled_two_layer(rng)
        vids = np.arange(len(v))
        fast = ray_hit_counts(v, f, vids, normal_mode=mode)
        slow = _brute_counts(v, f, vids, mode)
        np.testing.assert_array_equal(fast, slow)
        assert slow.sum() > 10  # the layers really occlude each other


def test_random_triangle_soup_matches_brute_force():
    rng = np.random.default_rng(7)
    v = rng.uniform(-0.2, 0.2, size=(90, 3))
    f = rng.permutation(90).reshape(30, 3)
    vids = np.arange(90)
    fast = ray_hit_counts(v, f, vids, normal_mode="face")
    slow = _brute_counts(v, f, vids, "face")
    np.testing.assert_array_equal(fast, slow)
    assert slow.sum() > 0


def test_exposed_corner_beats_buried_corner():
    asset = make_cloth("towel", 30)
    state = folded_in_half(asset)  # C3 (+x, +y) lies on top of C4 (-x, +y)
    sc = score_clusters(state.vertices, asset.faces, asset.clusters)
    assert sc.raw["C4"] == pytest.approx(1.0)  # every C4 vertex under one layer
    assert sc.raw["C3"] == pytest.approx(0.0)
    assert sc.raw["C2"] == pytest.approx(0.0)
    assert sc.score["C3"] > sc.score["C4"]
    assert sc.score["C3"] == pytest.approx(1.0)
    assert sc.score["C4"] == pytest.approx(0.0)
    assert sc.ranked()[-1] == "C4"
    np.testing.assert_array_equal(sc.vertex_hits["C4"], np.ones(len(asset.clusters["C4"]), int))


def test_face_mode_shows_the_winding_problem_and_up_mode_fixes_it():
    """With the thesis's raw normals the folded (upside-down) top layer looks down through the
    bottom layer, so an exposed corner on top is counted as occluded."""
    asset = make_cloth("towel", 30)
    state = folded_in_half(asset)
    face = score_clusters(state.vertices, asset.faces, asset.clusters, normal_mode="face")
    up = score_clusters(state.vertices, asset.faces, asset.clusters, normal_mode="up")
    assert face.raw["C2"] > 0.0  # C2 lies on top, yet its -z normal ray hits the layer below
    assert up.raw["C2"] == 0.0
    # flipping every face's winding changes "face" but not "up"
    flipped = asset.faces[:, [0, 2, 1]]
    up2 = score_clusters(state.vertices, flipped, asset.clusters, normal_mode="up")
    assert up2.raw == up.raw
    face2 = score_clusters(state.vertices, flipped, asset.clusters, normal_mode="face")
    assert face2.raw != face.raw


def test_flat_cloth_is_degenerate_all_ones():
    asset = make_cloth("towel", 12)
    st = flat_state(asset)
    sc = score_clusters(st.vertices, asset.faces, asset.clusters)
    assert sc.degenerate
    assert sc.score == {k: 1.0 for k in asset.clusters}
    assert all(v == 0.0 for v in sc.raw.values())


def test_normalisation_formula_and_weight():
    s, deg = normalise_scores({"a": 0.0, "b": 1.0, "c": 0.25}, w=0.8)
    assert not deg
    assert s["a"] == pytest.approx(1.0)
    assert s["b"] == pytest.approx(1.0 - 0.8)
    assert s["c"] == pytest.approx(1.0 - 0.8 * 0.25)


def test_vertex_normals_are_mean_of_adjacent_face_normals():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    f = np.array([[0, 1, 2], [0, 3, 1]])  # normals +z and +y... (0,3,1): (0,0,1)x(1,0,0)=+y
    n = vertex_normals(v, f)
    np.testing.assert_allclose(n[0], np.array([0, 1, 1]) / np.sqrt(2), atol=1e-12)
    np.testing.assert_allclose(n[2], [0, 0, 1], atol=1e-12)


def test_bad_inputs_raise():
    asset = make_cloth("towel", 8)
    with pytest.raises(ConfigError, match="w must be"):
        score_clusters(asset.rest_vertices, asset.faces, asset.clusters, w=0.0)
    with pytest.raises(ConfigError, match="normal_mode"):
        score_clusters(asset.rest_vertices, asset.faces, asset.clusters, normal_mode="down")
    with pytest.raises(ConfigError, match="empty"):
        score_clusters(asset.rest_vertices, asset.faces, {"C1": np.array([], int)})
    with pytest.raises(ShapeError, match=r"\(V, 3\)"):
        score_clusters(asset.rest_vertices[:, :2], asset.faces, asset.clusters)


def test_view_point_far_above_equals_up_and_float32_input():
    asset = make_cloth("towel", 30)
    st = folded_in_half(asset)
    up = score_clusters(st.vertices, asset.faces, asset.clusters, normal_mode="up")
    cam = score_clusters(st.vertices, asset.faces, asset.clusters, normal_mode="up",
                         view_point=np.array([0.0, 0.0, 50.0]))
    assert cam.raw == up.raw
    f32 = score_clusters(st.vertices.astype(np.float32), asset.faces, asset.clusters)
    assert f32.raw == up.raw
