"""Compile the Numba kernels once, so that later processes load them from Numba's cache.

Every compiled kernel (``numba.njit(cache=True)``) is compiled on its first call in a
process that finds no cache for it, and the cache (``__pycache__/*.nbi``, ``*.nbc`` next to
the source) is written then. On a fresh clone none exists, and every process that starts
before the first one has written it compiles all of them again: the two test workers, the
CLI subprocesses of the tests and the Ray workers of the dataset tests, on the same two
cores. Compiling the rigid pipeline's kernels took ~67 s of one core here (2026-12-21;
docs/benchmarks.md, "The test suite").

``python -m graspsmith.scale.warm [qp] [rigid] [cloth]`` calls each kernel once on tiny
inputs (the force-closure QP; the rest of the rigid energy on Allegro poses around a box;
a neighbour search on random points). The parts compile disjoint kernels, so the test
suite's controller runs them in parallel before its workers start (tests/conftest.py); a
user can run it after installing. ``is_warm`` tells whether anything is left to compile.
"""

from __future__ import annotations

import re
import sys
import time

PARTS = ("qp", "rigid", "cloth")
_KERNEL = re.compile(r"^@numba\.njit", re.MULTILINE)


def warm_qp() -> None:
    """The force-closure energy and its QP (the largest part: ~43 s of one core here), with
    gradients, on random contacts."""
    import torch

    from graspsmith.rigid.energy.force_closure import force_closure_energy

    g = torch.Generator().manual_seed(0)
    p = torch.randn(2, 12, 3, generator=g).requires_grad_(True)
    n = torch.nn.functional.normalize(torch.randn(2, 12, 3, generator=g), dim=-1)
    ref = torch.nn.functional.normalize(torch.randn(2, 12, 3, generator=g), dim=-1)
    force_closure_energy(p, n, torch.zeros(3), tangent_reference=ref).energy.sum().backward()


def warm_rigid() -> None:
    """Everything of the rigid pipeline but the QP (:func:`warm_qp`, run beside it): hand
    kinematics with its backward, the exact and grid signed distances, the penetration
    searches (hand geoms, spheres, self-penetration) and the dense gauge D, on Allegro
    poses around a box."""
    import torch

    from graspsmith.geometry.point_clusters import PointClusters
    from graspsmith.hands import load_hand
    from graspsmith.objects import load_object
    from graspsmith.rigid.energy.penetration import (
        hand_in_hand_energy,
        object_in_geoms_energy,
        object_in_hand_energy,
        self_penetration_energy,
    )
    from graspsmith.rigid.penetration_depth import PenetrationGauge

    hand = load_hand("allegro")
    obj = load_object("primitive:box")
    g = torch.Generator().manual_seed(0)
    B = 2
    dt = hand.lower.dtype
    q = (hand.lower + torch.rand(B, hand.n_dof, generator=g, dtype=dt) * (hand.upper - hand.lower)).requires_grad_(True)
    t = (0.05 * torch.randn(B, 3, generator=g, dtype=dt)).requires_grad_(True)
    R = torch.eye(3, dtype=dt).expand(B, 3, 3).contiguous()
    hp = hand.hand_points(t, R, q)
    pts = obj.surface_points[:256].detach().cpu().to(torch.float64).numpy()
    clusters = PointClusters.build(pts, 16)
    opts = torch.as_tensor(clusters.points, dtype=dt)
    total = (obj.signed_distance(hp.candidates).distance.sum()
             + obj.signed_distance_grid(hp.surface_points).sum()
             + object_in_geoms_energy(opts, hp.geom_origin, hp.geom_axes, hand.collision_geoms, clusters).sum()
             + object_in_hand_energy(opts, hp.sphere_centers, hand.sphere_radii, clusters).sum()
             + self_penetration_energy(hp.sphere_centers, hand.sphere_radii, hand.self_collision_pairs).sum()
             + hand_in_hand_energy(hp.surface_points, hp.geom_origin, hp.geom_axes, hand).sum())
    gauge = PenetrationGauge(hand, obj)
    total = total + gauge.energy(t, R, q).sum()
    total.backward()
    gauge(t.detach(), R, q.detach())


def warm_cloth() -> None:
    """The cloth estimators' neighbour search and neighbour means."""
    import numpy as np

    from graspsmith.cloth.estimate.knn_kernels import knn, neighbour_means

    pts = np.random.default_rng(0).uniform(size=(400, 3))
    idx, _ = knn(pts, 8, with_distances=True)
    neighbour_means(idx, pts, np.empty_like(pts))


def kernel_modules() -> list:
    """The source files holding Numba kernels (``graspsmith/**.py`` with a line starting
    ``@numba.njit``)."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    return sorted(p for p in root.rglob("*.py") if _KERNEL.search(p.read_text(encoding="utf-8")))


def is_warm() -> bool:
    """Every kernel has a cache index newer than its source (Numba's own check is the
    source's stamp; this is the same test without importing anything)."""
    for src in kernel_modules():
        n = len(_KERNEL.findall(src.read_text(encoding="utf-8")))
        mtime = src.stat().st_mtime
        fresh = [f for f in (src.parent / "__pycache__").glob(f"{src.stem}.*.nbi") if f.stat().st_mtime >= mtime]
        if len(fresh) < n:
            return False
    return True


def main(argv: list[str] | None = None) -> int:
    parts = (argv if argv is not None else sys.argv[1:]) or list(PARTS)
    for p in parts:
        if p not in PARTS:
            print(f"graspsmith.scale.warm: unknown part {p!r}; parts: {', '.join(PARTS)}", file=sys.stderr)  # noqa: T201
            return 2
    for p in parts:
        t0 = time.perf_counter()
        {"qp": warm_qp, "rigid": warm_rigid, "cloth": warm_cloth}[p]()
        print(f"graspsmith.scale.warm: {p} kernels ready in {time.perf_counter() - t0:.1f} s", file=sys.stderr)  # noqa: T201
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = ["PARTS", "is_warm", "kernel_modules", "main", "warm_cloth", "warm_qp", "warm_rigid"]
