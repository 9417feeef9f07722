"""Rotation conversions: round trips and group properties."""

from __future__ import annotations

import math

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from graspsmith.geometry.rotations import (
    axis_angle_to_matrix,
    matrix_to_quat,
    matrix_to_rot6d,
    quat_to_matrix,
    random_rotation,
    rot6d_to_matrix,
)


def test_random_rotations_are_orthonormal():
    R = random_rotation(64, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    eye = torch.eye(3, dtype=torch.float64).expand(64, 3, 3)
    torch.testing.assert_close(R @ R.transpose(-1, -2), eye)
    torch.testing.assert_close(torch.linalg.det(R), torch.ones(64, dtype=torch.float64))


def test_quat_matrix_round_trip_including_near_180_degrees():
    R = random_rotation(256, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    flips = axis_angle_to_matrix(
        torch.nn.functional.normalize(torch.randn(8, 3, dtype=torch.float64), dim=-1),
        torch.full((8,), math.pi - 1e-9, dtype=torch.float64),
    )
    R = torch.cat([R, flips])
    q = matrix_to_quat(R)
    assert (q[:, 0] >= 0).all()
    torch.testing.assert_close(quat_to_matrix(q), R, atol=1e-9, rtol=0)


def test_rot6d_round_trip():
    R = random_rotation(32, generator=torch.Generator().manual_seed(2), dtype=torch.float64)
    torch.testing.assert_close(rot6d_to_matrix(matrix_to_rot6d(R)), R)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-10, 10), min_size=6, max_size=6).filter(
    lambda v: math.hypot(*v[:3]) > 1e-3 and math.hypot(*v[3:]) > 1e-3))
def test_rot6d_always_gives_a_rotation(v):
    r6 = torch.tensor(v, dtype=torch.float64)
    a, b = r6[:3], r6[3:]
    if torch.linalg.norm(torch.linalg.cross(a, b)) < 1e-3 * a.norm() * b.norm():
        return  # (nearly) parallel columns have no defined Gram-Schmidt frame
    R = rot6d_to_matrix(r6)
    torch.testing.assert_close(R @ R.T, torch.eye(3, dtype=torch.float64), atol=1e-9, rtol=0)
    torch.testing.assert_close(torch.linalg.det(R), torch.tensor(1.0, dtype=torch.float64))


def test_axis_angle_matches_known_rotation():
    R = axis_angle_to_matrix(torch.tensor([0.0, 0.0, 1.0]), torch.tensor(math.pi / 2))
    torch.testing.assert_close(R @ torch.tensor([1.0, 0.0, 0.0]), torch.tensor([0.0, 1.0, 0.0]), atol=1e-6, rtol=0)
