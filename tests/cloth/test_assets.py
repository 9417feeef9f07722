"""Generated cloth assets: sizes, areas, clusters."""

from __future__ import annotations

import numpy as np
import pytest

from graspsmith.cloth.assets import (
    cluster_key_points,
    make_cloth,
    mesh_edges,
    triangle_areas,
    tshirt_outline,
)
from graspsmith.errors import ConfigError


@pytest.mark.parametrize("cloth_type, area, extent", [("towel", 0.49, (0.7, 0.7)),
                                                      ("towel_large", 0.70, (0.7, 1.0))])
def test_towel_area_and_extent(cloth_type, area, extent):
    a = make_cloth(cloth_type)
    np.testing.assert_allclose(a.flat_area, area, rtol=1e-9)
    np.testing.assert_allclose(np.ptp(a.rest_vertices[:, :2], axis=0), extent, rtol=1e-9)
    np.testing.assert_allclose(a.rest_vertices[:, 2], 0.0)
    assert a.rest_vertices.shape[0] >= 900


def test_default_towel_is_30_by_30():
    a = make_cloth("towel")
    assert a.rest_vertices.shape == (900, 3)
    assert a.faces.shape == (2 * 29 * 29, 3)


def test_tshirt_area_matches_outline_polygon():
    a = make_cloth("tshirt")
    poly = tshirt_outline()
    x, y = poly[:, 0], poly[:, 1]
    shoelace = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert shoelace > 0  # counter-clockwise
    np.testing.assert_allclose(a.flat_area, shoelace, rtol=1e-3)
    assert 0.3 < a.flat_area < 0.6  # an adult T-shirt's front panel
    # sleeves: the mesh reaches beyond the 0.5 m wide body
    assert np.ptp(a.rest_vertices[:, 0]) > 0.9


@pytest.mark.parametrize("cloth_type", ["towel", "towel_large", "tshirt"])
def test_faces_face_up_and_are_not_degenerate(cloth_type):
    a = make_cloth(cloth_type)
    v = a.rest_vertices[a.faces]
    nz = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])[:, 2]
    assert (nz > 0).all()
    areas = triangle_areas(a.rest_vertices, a.faces)
    assert areas.min() > 0.2 * areas.mean()
    np.testing.assert_allclose(areas.sum(), a.flat_area)
    assert len(np.unique(a.faces)) == len(a.rest_vertices)  # no unused vertex
    # a manifold sheet: every edge in at most 2 triangles
    e = np.sort(np.concatenate([a.faces[:, [0, 1]], a.faces[:, [1, 2]], a.faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    assert counts.max() == 2
    assert len(mesh_edges(a.faces)) == len(counts)


@pytest.mark.parametrize("cloth_type, names", [
    ("towel", ["C1", "C2", "C3", "C4"]), ("towel_large", ["C1", "C2", "C3", "C4"]),
    ("tshirt", ["C5", "C6", "C7", "C8", "C9", "C10"]),
])
def test_clusters_at_key_points_and_disjoint(cloth_type, names):
    a = make_cloth(cloth_type, cluster_radius=0.05)
    assert list(a.clusters) == names
    keys = cluster_key_points(cloth_type)
    allids = np.concatenate(list(a.clusters.values()))
    assert len(np.unique(allids)) == len(allids)
    for name, ids in a.clusters.items():
        assert len(ids) >= 3
        d = np.linalg.norm(a.rest_vertices[ids] - keys[name], axis=1)
        assert d.max() <= 0.05 + 1e-9
        # no vertex outside the cluster is within the radius
        others = np.setdiff1d(np.arange(len(a.rest_vertices)), ids)
        assert np.linalg.norm(a.rest_vertices[others] - keys[name], axis=1).min() > 0.05


def test_towel_corners_are_where_stated():
    a = make_cloth("towel")
    signs = {"C1": (-1, -1), "C2": (1, -1), "C3": (1, 1), "C4": (-1, 1)}
    for name, (sx, sy) in signs.items():
        c = a.rest_vertices[a.clusters[name]].mean(axis=0)
        assert np.sign(c[0]) == sx and np.sign(c[1]) == sy
        assert np.abs(c[:2]).min() > 0.3


def test_tshirt_clusters_left_right_mirror():
    a = make_cloth("tshirt")
    for left, right in (("C5", "C6"), ("C7", "C8"), ("C9", "C10")):
        cl = a.rest_vertices[a.clusters[left]].mean(axis=0)
        cr = a.rest_vertices[a.clusters[right]].mean(axis=0)
        assert cl[0] < 0 < cr[0]
        np.testing.assert_allclose(cl[[0]], -cr[[0]], atol=0.02)
        np.testing.assert_allclose(cl[1], cr[1], atol=0.02)
    # shoulders above the sleeve ends above the hem
    y = {k: a.rest_vertices[v, 1].mean() for k, v in a.clusters.items()}
    assert y["C5"] > y["C9"] > y["C7"]


def test_resolution_controls_spacing():
    a = make_cloth("towel", resolution=12)
    assert a.rest_vertices.shape == (144, 3)
    np.testing.assert_allclose(a.flat_area, 0.49)


@pytest.mark.parametrize("kwargs", [{"cloth_type": "sock"}, {"cloth_type": "towel", "resolution": 2},
                                    {"cloth_type": "towel", "cluster_radius": 0.5}])
def test_bad_configs_raise(kwargs):
    with pytest.raises(ConfigError):
        make_cloth(**kwargs)
