"""The one tolerance object: frozen, documented, and what the kernels read."""

from __future__ import annotations

import dataclasses

import pytest

from graspsmith.tolerances import Tolerances, tol


def test_tol_is_frozen_and_every_field_is_documented():
    with pytest.raises(dataclasses.FrozenInstanceError):
        tol.zero_length = 1.0  # type: ignore[misc]
    doc = Tolerances.__doc__ or ""
    for f in dataclasses.fields(Tolerances):
        assert f"{f.name}:" in doc, f"Tolerances.{f.name} is not documented"
        assert 0 < getattr(tol, f.name) < 1


def test_modules_read_their_tolerances_from_tol():
    from graspsmith.data import grasp_set
    from graspsmith.geometry import closest_point, sdf_kernels
    from graspsmith.rigid.energy import force_closure, force_closure_kernels, qp_numba
    from graspsmith.rigid.evaluate import metrics

    assert closest_point.ZERO_DIST == tol.zero_length
    assert sdf_kernels._DIV_GUARD == qp_numba._DIV_GUARD == tol.div_guard
    assert sdf_kernels._DENORMAL_MIN == tol.denormal_min
    assert qp_numba._BOUND_REL == tol.box_bound_rel
    assert force_closure_kernels._DIV_GUARD_F32 == tol.div_guard_f32
    assert force_closure.REFERENCE_TANGENT_EPS == tol.reference_parallel
    assert force_closure.MIN_NORMAL_NORM == tol.zero_length
    assert grasp_set.QUAT_NORM_TOL == tol.quat_norm_store
    assert metrics.QUAT_NORM_TOL == tol.quat_norm_metrics
