"""Coverage (unfolded-area ratio) by exact rasterisation."""

from __future__ import annotations

import numpy as np
import pytest

from graspsmith.cloth.assets import make_cloth
from graspsmith.cloth.evaluate.analytic import flat_state, folded_in_half
from graspsmith.cloth.evaluate.coverage import (
    plane_basis,
    projected_area,
    rasterize_triangles,
    stretch_plane_normal,
    unfolded_area_ratio,
)
from graspsmith.errors import ConfigError, ShapeError

RES = 0.005


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _perimeter_bound(perimeter, area):
    return perimeter * RES / 2 / area  # max relative rasterisation error


@pytest.mark.parametrize("cloth_type", ["towel", "towel_large", "tshirt"])
def test_flat_cloth_is_one(cloth_type):
    asset = make_cloth(cloth_type, 30)
    st = flat_state(asset)
    # rotate off the pixel grid so the outline cuts pixels generically
    v = st.vertices @ _rot_z(0.37).T + np.array([0.013, -0.021, 0.0])
    r = unfolded_area_ratio(v, asset.faces, asset.flat_area, resolution=RES)
    tol = _perimeter_bound(4.0, asset.flat_area)  # all three outlines are < 4 m long
    assert abs(r - 1.0) <= tol


def test_flat_towel_axis_aligned_exact():
    asset = make_cloth("towel", 30)
    # 0.7 m = 140 pixels; shift by a quarter pixel so no centre lies on the outline
    v = asset.rest_vertices + np.array([RES / 4, RES / 4, 0])
    r = unfolded_area_ratio(v, asset.faces, asset.flat_area, resolution=RES)
    assert r == pytest.approx(1.0, abs=1e-9)


def test_folded_in_half_is_half():
    asset = make_cloth("towel", 30)
    st = folded_in_half(asset)
    r = unfolded_area_ratio(st.vertices, asset.faces, asset.flat_area, resolution=RES)
    info = st.info
    expected = ((0.35 + info["radius"] * (1 - np.pi / 2) + info["overhang"] / 2) * 0.7
                + info["slip"] * 0.35) / asset.flat_area
    assert abs(r - 0.5) < 0.02
    assert r == pytest.approx(expected, abs=_perimeter_bound(2.8, asset.flat_area))


def test_union_counts_overlap_once():
    tri = np.array([[[0, 0], [0.1, 0], [0, 0.1]]], dtype=float)
    one, _ = rasterize_triangles(tri, RES)
    two, _ = rasterize_triangles(np.concatenate([tri, tri[:, [0, 2, 1]]]), RES)
    assert one.sum() == two.sum()
    assert one.sum() * RES**2 == pytest.approx(0.005, rel=0.1)


def test_vertical_plane_of_a_hanging_cloth():
    """A towel hanging in the xz-plane covers itself seen along y, nothing seen from above."""
    asset = make_cloth("towel", 20)
    v = asset.rest_vertices[:, [0, 2, 1]] + np.array([0, 0, 0.8])  # y -> z
    n = stretch_plane_normal(np.array([-0.35, 0, 1.15]), np.array([0.35, 0, 1.15]))
    np.testing.assert_allclose(n, [0, 1, 0], atol=1e-12)
    r = unfolded_area_ratio(v, asset.faces, asset.flat_area, plane_normal=n, resolution=RES)
    assert abs(r - 1.0) <= _perimeter_bound(2.8, asset.flat_area)
    top = unfolded_area_ratio(v, asset.faces, asset.flat_area, plane_normal=(0, 0, 1))
    assert top == 0.0


def test_plane_basis_orthonormal():
    for n in ([0, 0, 1], [0, 0, -2], [1, 1, 0], [0.3, -0.2, 0.9]):
        b = plane_basis(np.array(n, float))
        np.testing.assert_allclose(b @ b.T, np.eye(2), atol=1e-12)
        np.testing.assert_allclose(b @ (np.array(n) / np.linalg.norm(n)), [0, 0], atol=1e-12)


def test_errors():
    asset = make_cloth("towel", 8)
    with pytest.raises(ConfigError, match="resolution"):
        projected_area(asset.rest_vertices, asset.faces, (0, 0, 1), resolution=0.0)
    with pytest.raises(ConfigError, match="flat_area"):
        unfolded_area_ratio(asset.rest_vertices, asset.faces, -1.0)
    with pytest.raises(ShapeError, match="plane_normal"):
        projected_area(asset.rest_vertices, asset.faces, (0, 0, 0))


def test_float32_matches_float64():
    asset = make_cloth("towel", 30)
    st = folded_in_half(asset)
    r64 = unfolded_area_ratio(st.vertices, asset.faces, asset.flat_area)
    r32 = unfolded_area_ratio(st.vertices.astype(np.float32), asset.faces, asset.flat_area)
    assert abs(r32 - r64) < 0.002
