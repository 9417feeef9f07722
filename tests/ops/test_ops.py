"""Every registered op: its compiled kernel against its torch twin (values and gradients),
through the one dispatch of :mod:`graspsmith.backend`; and an op added from outside the
package goes through the same check."""

from __future__ import annotations

import ast
import importlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

import graspsmith
from graspsmith.backend import dispatch
from graspsmith.errors import ConfigError
from graspsmith.ops import Op, get_op, register_op, registered_ops, unregister_op
from graspsmith.ops.agreement import assert_twins_agree

F64 = torch.float64
SRC = Path(graspsmith.__file__).parent


def _modules_that_register_ops() -> list[str]:
    """Every module of the package that calls ``register_op`` (found with ``ast``)."""
    out = []
    for path in sorted(SRC.rglob("*.py")):
        if path.parent.name == "ops":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        if any(isinstance(n, ast.Call) and getattr(n.func, "id", None) == "register_op"
               for n in ast.walk(tree)):
            rel = path.relative_to(SRC.parent).with_suffix("")
            out.append(".".join(rel.parts))
    return out


for _m in _modules_that_register_ops():
    importlib.import_module(_m)
PACKAGE_OPS = sorted(registered_ops())


def _gen(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def _grid_case():
    from graspsmith.geometry.sdf_cfg import SdfGridCfg
    from graspsmith.objects import load_object

    grid = load_object("primitive:sphere:r=0.05", cfg=None).sdf_grid(SdfGridCfg(resolution=16, padding=0.01))
    p = (torch.rand(300, 3, generator=_gen(0), dtype=F64) - 0.5) * 0.2  # some outside the box

    def make():
        return (grid, p.clone().requires_grad_(True)), {}
    return make


def _closest_features_case():
    from graspsmith.objects import load_object

    sdf = load_object("primitive:box:x=0.1,y=0.06,z=0.04", cfg=None).sdf
    pts = (torch.rand(200, 3, generator=_gen(1), dtype=F64) - 0.5) * 0.16

    def make():
        x = pts.clone().requires_grad_(True)
        face, wsign = sdf.closest_faces(pts)
        return (sdf, x, pts, face, wsign), {}
    return make


def _hits_key(out):
    """(b, p, s) as one sorted key per hit: the twins list the same hits in any order."""
    b, p, s = (t.long() for t in out)
    return torch.sort((b * 100_000 + p) * 1000 + s).values


def _deepest_hits_case():
    from graspsmith.geometry.point_clusters import PointClusters

    clusters = PointClusters.build(torch.rand(300, 3, generator=_gen(2), dtype=F64).numpy() * 0.1, 7)
    pts = torch.as_tensor(clusters.points)
    c = torch.rand(6, 25, 3, generator=_gen(3), dtype=F64) * 0.1
    r = torch.rand(25, generator=_gen(4), dtype=F64) * 0.02 + 0.005

    def make():
        return (pts, c, r, clusters), {}
    return make


def _overlap_case():
    c = torch.rand(5, 12, 3, generator=_gen(5), dtype=F64) * 0.05
    r = torch.full((12,), 0.01, dtype=F64)
    pairs = torch.combinations(torch.arange(12), 2)

    def make():
        return (c, r, pairs), {}
    return make


def _box_lsq_case():
    W = torch.randn(16, 6, 48, generator=_gen(6), dtype=F64) / 48
    W[:8, 0, :] += 0.05  # half the problems without force closure
    lo, hi = torch.full((16, 48), 0.5, dtype=F64), torch.full((16, 48), 2.0, dtype=F64)
    finite = torch.ones(16, dtype=torch.bool)

    def make():
        return (W, lo, hi, finite), dict(tol_rel=1e-9, tol_abs=1e-12, max_iter=100, polish=False)
    return make


def _cone_wrench_case():
    n = torch.nn.functional.normalize(torch.randn(4, 6, 3, generator=_gen(7), dtype=F64), dim=-1)
    a = 0.05 * torch.randn(4, 6, 3, generator=_gen(8), dtype=F64)
    r = torch.randn(4, 6, 3, generator=_gen(9), dtype=F64)

    def make():
        return tuple(t.clone().requires_grad_(True) for t in (n, a, r)) + (0.2, 4, True, 5.0, 1e-6), {}
    return make


#: op name -> (case factory, agreement options). Every registered op must have one.
CASES: dict[str, tuple[Callable[[], Callable], dict[str, Any]]] = {
    "grid_sdf.trilinear": (_grid_case, dict(rtol=1e-9, atol=1e-12)),
    "mesh_sdf.closest_features": (_closest_features_case, dict(rtol=1e-9, atol=1e-12)),
    "penetration.deepest_sphere_hits": (_deepest_hits_case, dict(outputs=_hits_key, rtol=0, atol=0)),
    "penetration.overlapping_pairs": (_overlap_case, dict(outputs=_hits_key, rtol=0, atol=0)),
    # different algorithms (see qp.py): the same certified optimum, not the same iterates
    "qp.box_lsq": (_box_lsq_case, dict(outputs=lambda r: (r.value, r.converged, r.finite),
                                       rtol=1e-9, atol=1e-12)),
    "force_closure.cone_wrench": (_cone_wrench_case, dict(rtol=1e-12, atol=1e-14)),
}


def check_op(name: str) -> None:
    """The agreement test of the registered op ``name``, with its case from :data:`CASES`."""
    factory, opts = CASES[name]
    assert_twins_agree(get_op(name), factory(), **opts)


def test_the_package_registers_its_kernels_and_each_has_a_case():
    assert len(PACKAGE_OPS) >= 6, PACKAGE_OPS
    missing = sorted(set(PACKAGE_OPS) - set(CASES))
    assert not missing, f"registered ops without an agreement case in tests/ops/test_ops.py: {missing}"


@pytest.mark.parametrize("name", PACKAGE_OPS)
def test_compiled_kernel_agrees_with_its_torch_twin(name):
    check_op(name)


@pytest.mark.parametrize("name", PACKAGE_OPS)
def test_dispatch_picks_one_twin(name):
    op = get_op(name)
    cpu = torch.device("cpu")
    assert dispatch(op, "compiled", cpu) is op.compiled
    assert dispatch(op, "torch", cpu) is op.reference
    assert dispatch(op, "auto", cpu) is op.compiled
    assert dispatch(op, "auto", torch.device("meta")) is op.reference
    with pytest.raises(ConfigError, match="meta"):
        dispatch(op, "compiled", torch.device("meta"))


# --- an op from outside the package ------------------------------------------------------------


class _NumpyCumsum(torch.autograd.Function):
    """Prefix sums along the last axis in numpy, with the reverse prefix sum as backward."""

    @staticmethod
    def forward(ctx, x):  # type: ignore[override]
        return torch.from_numpy(np.cumsum(x.detach().numpy(), axis=-1))

    @staticmethod
    def backward(ctx, g):  # type: ignore[override]
        return torch.from_numpy(np.ascontiguousarray(np.cumsum(g.numpy()[..., ::-1], axis=-1)[..., ::-1]))


def _cumsum_compiled(x):
    return _NumpyCumsum.apply(x)


def _cumsum_torch(x):
    return torch.cumsum(x, dim=-1)


def _cumsum_case():
    x = torch.randn(3, 17, generator=_gen(10), dtype=F64)

    def make():
        return (x.clone().requires_grad_(True),), {}
    return make


def test_an_op_registered_from_outside_runs_the_same_agreement_test(monkeypatch):
    op = register_op(Op("tests.cumsum", compiled=_cumsum_compiled, reference=_cumsum_torch,
                        doc="(..., n) -> (..., n) prefix sums"))
    try:
        assert registered_ops()["tests.cumsum"] is op
        monkeypatch.setitem(CASES, "tests.cumsum", (_cumsum_case, dict(rtol=1e-12, atol=1e-12)))
        check_op("tests.cumsum")
        assert dispatch(op, "auto", torch.device("cpu")) is _cumsum_compiled
        with pytest.raises(ConfigError, match="already registered"):
            register_op(Op("tests.cumsum", compiled=_cumsum_torch, reference=_cumsum_torch))
        # the check fails on twins that disagree, in value or in gradient
        wrong = Op("tests.cumsum_wrong", compiled=lambda x: torch.cumsum(x, -1) * (1 + 1e-6),
                   reference=_cumsum_torch)
        with pytest.raises(AssertionError, match="cumsum_wrong.*output 0"):
            assert_twins_agree(wrong, _cumsum_case(), rtol=1e-12, atol=1e-12)
        detached = Op("tests.cumsum_nograd", compiled=lambda x: torch.cumsum(x.detach(), -1),
                      reference=_cumsum_torch)
        with pytest.raises(AssertionError, match="only one twin is differentiable"):
            assert_twins_agree(detached, _cumsum_case())
    finally:
        unregister_op("tests.cumsum")
    assert "tests.cumsum" not in registered_ops()


def test_bad_ops_are_refused():
    with pytest.raises(ConfigError, match="name"):
        Op("", compiled=_cumsum_torch, reference=_cumsum_torch)
    with pytest.raises(ConfigError, match="reference must be callable"):
        Op("x", compiled=_cumsum_torch, reference=None)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="no op named 'nope'"):
        get_op("nope")
