"""Compile the Numba kernels once, so that later processes load them from Numba's cache.

Every compiled kernel (``numba.njit(cache=True)``) is compiled on its first call in a
process that finds no cache for it, and the cache (``__pycache__/*.nbi``, ``*.nbc`` next to
the source) is written then. On a fresh clone none exists, and every process that starts
before the first one has written it compiles all of them again: the two test workers, the
CLI subprocesses of the tests and the Ray workers of the dataset tests, on the same two
cores. Compiling the rigid pipeline's kernels took ~40 s of one core here (2026-12-21;
docs/benchmarks.md, "The test suite").

``python -m graspsmith.scale.warm [rigid] [cloth]`` calls each kernel once on tiny inputs
(a 3-step synthesis on a primitive, a neighbour search on random points). The test suite's
controller runs the two parts in parallel before its workers start (tests/conftest.py);
a user can run it after installing. A warm cache makes it a no-op apart from the imports.
"""

from __future__ import annotations

import re
import sys
import time

PARTS = ("rigid", "cloth")
_KERNEL = re.compile(r"^@numba\.njit", re.MULTILINE)


def warm_rigid() -> None:
    """Hand kinematics, SDF grid and mesh kernels, penetration searches, force closure and
    the QP: one short synthesis (3 MALA* steps, 2 + 2 refinement steps) of 2 Allegro grasps
    on a box."""
    from graspsmith.rigid.optimize.mala_cfg import MalaCfg
    from graspsmith.rigid.optimize.refine_cfg import RefineCfg
    from graspsmith.rigid.synthesize import synthesize
    from graspsmith.rigid.synthesize_cfg import SynthesisCfg

    synthesize(SynthesisCfg(hand="allegro", object="primitive:box", num_grasps=2, batch_size=2, seed=0,
                            mala=MalaCfg().for_steps(3), checkpoint_every=0,
                            refine=RefineCfg(n_steps=2, dense_steps=2, target_depth=0.0)))
    # the sphere penetration model's search (an ablation, not on the default path)
    import numpy as np
    import torch

    from graspsmith.geometry.point_clusters import PointClusters
    from graspsmith.rigid.energy.penetration import object_in_hand_energy

    clusters = PointClusters.build(np.random.default_rng(0).uniform(-0.05, 0.05, size=(64, 3)), 8)
    pts = torch.as_tensor(clusters.points)
    object_in_hand_energy(pts, torch.zeros(1, 2, 3, dtype=pts.dtype), torch.full((2,), 0.02, dtype=pts.dtype),
                          clusters)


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


def warm_cloth() -> None:
    """The cloth estimators' neighbour search and neighbour means."""
    import numpy as np

    from graspsmith.cloth.estimate.knn_kernels import knn, neighbour_means

    pts = np.random.default_rng(0).uniform(size=(400, 3))
    idx, _ = knn(pts, 8, with_distances=True)
    neighbour_means(idx, pts, np.empty_like(pts))


def main(argv: list[str] | None = None) -> int:
    parts = (argv if argv is not None else sys.argv[1:]) or list(PARTS)
    for p in parts:
        if p not in PARTS:
            print(f"graspsmith.scale.warm: unknown part {p!r}; parts: {', '.join(PARTS)}", file=sys.stderr)  # noqa: T201
            return 2
    for p in parts:
        t0 = time.perf_counter()
        {"rigid": warm_rigid, "cloth": warm_cloth}[p]()
        print(f"graspsmith.scale.warm: {p} kernels ready in {time.perf_counter() - t0:.1f} s", file=sys.stderr)  # noqa: T201
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = ["PARTS", "is_warm", "kernel_modules", "main", "warm_cloth", "warm_rigid"]
