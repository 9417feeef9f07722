"""Batches of simulated cloth samples: resumable, parallel across processes, crash-isolated.

Each sample runs in its own spawned worker process (Blender's state is global, and a crash
of the simulator must not take the batch down). Sample ``i`` of a batch with seed ``K``
uses the seed ``SeedSequence([K, i])`` (so it does not depend on ``--num`` or the worker
count). Output directory::

    run.json                      config fingerprint (graspsmith.data.atomic.prepare_run_dir)
    FORMAT.md                     the sample file format (graspsmith.cloth.sample_format)
    sample_000000.h5 ...          finished samples
    sample_000007.failed.json     a failed sample: {"index", "seed", "reason"}
    failures.json                 all failures so far (rewritten after each batch)

A rerun skips finished and failed samples and never recomputes or duplicates them. A
sample counts as finished only when it matches its checksum file
(``sample_000000.h5.sha256``); a damaged, truncated or unverifiable one is removed and
simulated again (the same seed gives the same sample).
"""

from __future__ import annotations

import json
import logging
import multiprocessing as mp
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from graspsmith import validation as check
from graspsmith.cloth.camera import DepthCamera
from graspsmith.cloth.simulate.params import ClothPhysics, CrumpleParams
from graspsmith.cloth.simulate.registry import ENGINES
from graspsmith.cloth.simulate.shared import fail_reason
from graspsmith.cloth.types import CLOTH_TYPES
from graspsmith.data.atomic import atomic_write_bytes, atomic_write_json, prepare_run_dir
from graspsmith.errors import ConfigError, StoreError

log = logging.getLogger(__name__)

STATE_KINDS = ("crumpled", "hanging")
#: How the held vertex of a hanging sample is chosen (:class:`SimBatchCfg` ``hold``).
HOLDS = ("uniform", "key", "lowest")
RUN_KIND = "cloth.simulate"


@dataclass(frozen=True)
class SimBatchCfg:
    """What determines the samples of a batch (``num`` is not part of it: a rerun with a
    larger ``num`` extends the same batch).

    Attributes:
        cloth_type: one of ``CLOTH_TYPES``.
        seed: batch seed (>= 0).
        state: ``"crumpled"`` or ``"hanging"``.
        engine: ``"blender"`` or ``"mujoco"``.
        resolution: vertices along a 0.7 m side (see :func:`graspsmith.cloth.assets.make_cloth`).
        hang_height: height of the held vertex for ``"hanging"`` [m].
        hold: which vertex a hanging cloth is held by: ``"uniform"`` (any vertex, uniformly),
            ``"key"`` (the key vertex of a uniformly drawn key cluster: a towel corner, a
            T-shirt shoulder, hem corner or sleeve end) or ``"lowest"`` (the lowest point of
            the cloth hung by a uniform vertex: the cloth is hung by that vertex, then hung
            anew by its lowest vertex, the classic regrasp that tends to a corner; the
            handover itself is not simulated). Recorded in ``run.json`` only when not
            ``"uniform"``, so batches made before the setting existed resume.
        crumple: the crumple procedure. Its ``recentre`` is recorded in ``run.json`` only when
            True and the state is crumpled (a hanging sample is not crumpled), so batches made
            before the setting existed resume with ``recentre=False``.
        camera: the depth camera of the point cloud.
    """

    cloth_type: str = "towel"
    seed: int = 0
    state: str = "crumpled"
    engine: str = "blender"
    resolution: int = 30
    hang_height: float = 1.0
    hold: str = "uniform"
    crumple: CrumpleParams = field(default_factory=CrumpleParams)
    camera: DepthCamera = field(default_factory=lambda: DepthCamera(depth_noise_std=0.002))

    def __post_init__(self) -> None:
        check.one_of("cloth_type", self.cloth_type, CLOTH_TYPES)
        check.one_of("state", self.state, STATE_KINDS)
        check.one_of("engine", self.engine, ENGINES)
        if int(self.seed) != self.seed or self.seed < 0:
            raise ConfigError(f"seed must be a non-negative integer, got {self.seed!r}")
        if int(self.resolution) != self.resolution or self.resolution < 4:
            raise ConfigError(f"resolution must be an integer >= 4, got {self.resolution!r}")
        check.in_range("hang_height [m]", self.hang_height, 0.1, 3.0, lo_open=True, hi_open=True)
        check.one_of("hold", self.hold, HOLDS)
        if self.hold != "uniform" and self.state != "hanging":
            raise ConfigError(f"hold {self.hold!r} applies to hanging samples, not {self.state!r}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["camera"] = self.camera.to_dict()
        if self.hold == "uniform":  # the fingerprint of batches made before ``hold`` existed
            del d["hold"]
        # likewise ``recentre``: only when it applies (a crumple) and is on
        if not self.crumple.recentre or self.state == "hanging":
            del d["crumple"]["recentre"]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> SimBatchCfg:
        d = dict(d)
        cr = dict(d.pop("crumple"))
        cr["base"] = ClothPhysics(**cr["base"])
        cr.setdefault("recentre", False)  # written before the option existed (CrumpleParams)
        for k in ("lift_height_range", "mass_range", "tension_range", "bending_range"):
            cr[k] = tuple(cr[k])
        cam: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in d.pop("camera").items()}
        return cls(crumple=CrumpleParams(**cr), camera=DepthCamera(**cam), **d)


@dataclass(frozen=True)
class BatchResult:
    """Outcome of :func:`run_batch`.

    Attributes:
        out: the run directory.
        computed: indices simulated successfully by this call.
        failed: indices that failed in this call.
        skipped: indices already finished (or failed) before this call.
        wall_time: seconds this call took [s].
    """

    out: Path
    computed: list[int]
    failed: list[int]
    skipped: list[int]
    wall_time: float


def sample_seed(batch_seed: int, index: int) -> int:
    """Seed of sample ``index`` of a batch: ``SeedSequence([batch_seed, index])`` (uint32)."""
    return int(np.random.SeedSequence([int(batch_seed), int(index)]).generate_state(1)[0])


def sample_path(out: Path, index: int) -> Path:
    return Path(out) / f"sample_{index:06d}.h5"


def failure_path(out: Path, index: int) -> Path:
    return Path(out) / f"sample_{index:06d}.failed.json"


def simulate_sample(cfg: SimBatchCfg, index: int, out: Path) -> Path:
    """Simulate, observe, score and write sample ``index`` (in this process).

    Returns:
        The written ``.h5`` path.
    Raises:
        SimulationError (or any simulator error): the sample failed.
    """
    from graspsmith.cloth.assets import make_cloth
    from graspsmith.cloth.camera import render_point_cloud
    from graspsmith.cloth.sample_format import compute_scores, write_sample
    from graspsmith.cloth.simulate.registry import get_engine
    from graspsmith.cloth.types import ClothState

    seed = sample_seed(cfg.seed, index)
    rng = np.random.default_rng(seed)
    engine = get_engine(cfg.engine)
    asset = make_cloth(cfg.cloth_type, cfg.resolution)
    if cfg.state == "crumpled":
        state = engine.crumple(asset, cfg.crumple, seed)
    else:
        state = _hang(engine, asset, cfg, seed, rng)
    state = ClothState(asset=state.asset, vertices=state.vertices,
                       info={**state.info, "sample_index": int(index)})
    pc = render_point_cloud(state.vertices, asset.faces, cfg.camera, rng)
    scores = compute_scores(state)
    return write_sample(sample_path(out, index), state, pc, seed=seed, sample_index=index,
                        scores=scores)


def held_key_vertex(asset, rng: np.random.Generator) -> int:
    """The key vertex (farthest from the cloth centre in the rest shape) of a key cluster
    drawn uniformly (clusters in name order)."""
    names = sorted(asset.clusters)
    ids = np.asarray(asset.clusters[names[int(rng.integers(len(names)))]], np.int64)
    centre = asset.rest_vertices.mean(axis=0)
    return int(ids[int(np.argmax(np.linalg.norm(asset.rest_vertices[ids] - centre, axis=1)))])


def _hang(engine, asset, cfg: SimBatchCfg, seed: int, rng: np.random.Generator):
    """A hanging state held by the vertex ``cfg.hold`` chooses (:class:`SimBatchCfg`)."""
    from graspsmith.cloth.types import ClothState

    # the vertex is drawn before the physics, as before ``hold`` existed (same samples)
    vid = held_key_vertex(asset, rng) if cfg.hold == "key" else int(rng.integers(len(asset.rest_vertices)))
    physics = cfg.crumple.sample_physics(rng)
    state = engine.hang(asset, vid, cfg.hang_height, seed, physics=physics)
    if cfg.hold == "key":
        return ClothState(asset=state.asset, vertices=state.vertices, info={**state.info, "hold": "key"})
    if cfg.hold == "uniform":
        return state
    low = int(np.argmin(np.asarray(state.vertices)[:, 2]))
    again = engine.hang(asset, low, cfg.hang_height, seed, physics=physics)
    return ClothState(asset=again.asset, vertices=again.vertices,
                      info={**again.info, "hold": "lowest", "first_held_vertex": vid})


def _record_failure(out: Path, cfg: SimBatchCfg, index: int, reason: str) -> None:
    atomic_write_json(failure_path(out, index),
                      {"index": index, "seed": sample_seed(cfg.seed, index), "reason": reason})


def _worker(cfg_dict: dict, index: int, out: str, parent_pid: int | None = None) -> None:
    """Entry point of a worker process: one sample; failures go to its failure file.

    With ``parent_pid`` the worker dies with its driver (never simulating or writing on as
    an orphan; :func:`graspsmith.process.die_with_parent`).
    """
    if parent_pid is not None:
        from graspsmith.process.lifetime import die_with_parent

        die_with_parent(parent_pid)
    logging.basicConfig(level=logging.WARNING)
    cfg = SimBatchCfg.from_dict(cfg_dict)
    try:
        simulate_sample(cfg, index, Path(out))
    except Exception as exc:  # recorded, never lost: the batch goes on
        _record_failure(Path(out), cfg, index, fail_reason(exc))


def run_batch(cfg: SimBatchCfg, out: str | Path, num: int, workers: int = 1,
              progress: bool = True) -> BatchResult:
    """Simulate samples ``0..num-1`` into ``out``, skipping finished/failed ones.

    Args:
        cfg: the batch config (its fingerprint guards ``out``).
        out: run directory (created; resumed when it holds the same config).
        num: number of samples wanted in total (>= 1).
        workers: parallel worker processes; 0 runs in this process (no crash isolation).
        progress: show a tqdm progress bar (stderr).
    Raises:
        ResumeConflictError / StoreError: ``out`` holds another run or foreign files.
    """
    from tqdm import tqdm

    from graspsmith.cloth import sample_format

    if int(num) != num or num < 1:
        raise ConfigError(f"num must be an integer >= 1, got {num!r}")
    if int(workers) != workers or workers < 0:
        raise ConfigError(f"workers must be an integer >= 0, got {workers!r}")
    t0 = time.perf_counter()
    path, _ = prepare_run_dir(out, cfg.to_dict(), RUN_KIND)
    fmt = path / "FORMAT.md"
    if not fmt.exists():
        atomic_write_bytes(fmt, (sample_format.__doc__ or "").encode())
    for i in range(num):
        if sample_path(path, i).exists() and not failure_path(path, i).exists():
            _drop_if_damaged(sample_path(path, i))
    skipped = [i for i in range(num) if sample_path(path, i).exists() or failure_path(path, i).exists()]
    todo = [i for i in range(num) if i not in set(skipped)]
    computed: list[int] = []
    failed: list[int] = []

    def finish(i: int, exitcode: int | None = 0) -> None:
        if sample_path(path, i).exists():
            computed.append(i)
            return
        if not failure_path(path, i).exists():
            _record_failure(path, cfg, i, f"worker process died (exit code {exitcode})")
        failed.append(i)
        log.warning("cloth sample %d failed: %s", i,
                    json.loads(failure_path(path, i).read_text())["reason"])

    bar = tqdm(total=len(todo), desc=f"cloth simulate {cfg.cloth_type}", unit="sample",
               disable=not progress)
    try:
        if workers == 0:
            for i in todo:
                try:
                    simulate_sample(cfg, i, path)
                except Exception as exc:
                    _record_failure(path, cfg, i, fail_reason(exc))
                finish(i)
                bar.update(1)
        else:
            ctx = mp.get_context("spawn")
            # bpy prepends its own scripts/modules (holding another "bpy") to sys.path; a
            # spawned child inherits sys.path and would fail "No module named '_bpy'".
            from graspsmith.cloth.simulate.blender import spawn_safe_sys_path

            child_path = spawn_safe_sys_path()
            running: dict[int, mp.process.BaseProcess] = {}
            queue = list(todo)
            cfg_dict = cfg.to_dict()
            try:
                while queue or running:
                    while queue and len(running) < workers:
                        i = queue.pop(0)
                        p: mp.process.BaseProcess = ctx.Process(
                            target=_worker, args=(cfg_dict, i, str(path), os.getpid()), daemon=True)
                        saved, sys.path[:] = list(sys.path), child_path
                        try:
                            p.start()
                        finally:
                            sys.path[:] = saved
                        running[i] = p
                    for i, p in list(running.items()):
                        if not p.is_alive():
                            p.join()
                            del running[i]
                            finish(i, p.exitcode)
                            bar.update(1)
                    time.sleep(0.05)
            finally:
                for p in running.values():  # interrupted: stop only our own workers
                    p.terminate()
                    p.join()
    finally:
        bar.close()
        _write_failures_summary(path)
    return BatchResult(out=path, computed=sorted(computed), failed=sorted(failed),
                       skipped=skipped, wall_time=time.perf_counter() - t0)


def _drop_if_damaged(sample: Path) -> None:
    """Remove a sample file (and its checksum file) that does not verify, so it is redone."""
    from graspsmith.cloth.sample_format import verify_sample
    from graspsmith.data.integrity import checksum_path

    try:
        verify_sample(sample, required=True)
    except StoreError as exc:
        log.warning("%s; the sample is simulated again", exc)
        for p in (sample, checksum_path(sample)):
            p.unlink(missing_ok=True)


def _write_failures_summary(path: Path) -> None:
    items = []
    for p in sorted(path.glob("sample_*.failed.json")):
        try:
            items.append(json.loads(p.read_text()))
        except (OSError, json.JSONDecodeError):
            continue
    atomic_write_json(path / "failures.json", items)


__all__ = ["STATE_KINDS", "BatchResult", "SimBatchCfg", "failure_path", "run_batch",
           "sample_path", "sample_seed", "simulate_sample"]
