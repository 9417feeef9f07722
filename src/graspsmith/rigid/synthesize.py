"""Config -> grasp set: load hand and object, run MALA* batch by batch, store the result.

Run directory layout (all writes atomic; a killed run resumes where it stopped)::

    OUT/run.json                 fingerprint of the configuration (guards resume)
    OUT/checkpoints/batch_K.pt   optimiser state of the batch in progress
    OUT/shards/batch_K.h5        finished batches (graspsmith.grasps format)
    OUT/history/batch_K.csv      the batch's energy statistics every 10 steps
    OUT/hand_spec.yaml           the hand's YAML spec, byte for byte (graspsmith.rigid.run_hand)
    OUT/hand_model.xml           the reduced hand MJCF that mujoco_qpos refers to
    OUT/hand_assets/             copies of its meshes (meshdir is relative: OUT is portable)
    OUT/grasps.h5, OUT/meta.json the merged result (written last)
    OUT/MANIFEST.sha256          SHA-256 of every file above (graspsmith.data.manifest)
    OUT/.graspsmith.lock         the running writer's PID and host (graspsmith.data.run_lock)
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from graspsmith.data import run_lock
from graspsmith.data.atomic import atomic_path, prepare_run_dir
from graspsmith.data.grasp_io import meta_path_for, read_grasp_set, write_grasp_set
from graspsmith.data.grasp_set import GraspSet, concat_grasp_sets
from graspsmith.data.integrity import (
    checksum_path,
    sha256_file,
    verify_checksum_file,
    write_checksum_file,
)
from graspsmith.data.manifest import remove_file, trust_unverified, verify_file
from graspsmith.errors import ConfigError, GraspsmithError, StoreError
from graspsmith.geometry.rotations import matrix_to_quat
from graspsmith.rigid.energy.total import GraspEnergy
from graspsmith.rigid.optimize.init import GraspInitializer
from graspsmith.rigid.optimize.mala import MalaStar, StepStats
from graspsmith.rigid.optimize.refine import refine
from graspsmith.rigid.penetration_depth import PenetrationGauge
from graspsmith.rigid.pose import HandPose
from graspsmith.rigid.run_hand import spec_record, store_hand_spec
from graspsmith.rigid.self_contact_gauge import SelfContactGauge
from graspsmith.rigid.stages import grasp_stages
from graspsmith.rigid.synthesize_cfg import SynthesisCfg
from graspsmith.tensor_cfg import TensorCfg

log = logging.getLogger(__name__)

ProgressFn = Callable[[int, StepStats], None]

#: Name of the reduced hand MJCF written into every run directory (``hand_model_file``
#: of the stored grasps is this name, relative to the run directory).
HAND_MODEL_FILE = "hand_model.xml"
#: Folder (next to ``HAND_MODEL_FILE``) with copies of the meshes the hand model loads.
HAND_ASSETS_DIR = "hand_assets"


@dataclass
class SynthesisResult:
    """Outcome of :func:`synthesize`.

    Attributes:
        grasps: all generated grasps (N = cfg.num_grasps).
        out_dir: the run directory, or None for an in-memory run.
        batches_computed: batches optimised by this call.
        batches_reused: finished batches found on disk (resume).
        seconds: wall time of this call [s].
    """

    grasps: GraspSet
    out_dir: Path | None
    batches_computed: int
    batches_reused: int
    seconds: float


class GraspSynthesizer:
    """Holds the loaded hand, object and energy for one configuration."""

    def __init__(self, cfg: SynthesisCfg) -> None:
        from graspsmith.hands import hand_from_spec, hand_spec
        from graspsmith.objects import load_object

        self.cfg = cfg
        self.tcfg = TensorCfg(dtype=torch.float64 if cfg.dtype == "float64" else torch.float32)
        self.spec = spec = hand_spec(cfg.hand)  # the file stored in the run (the hand's may be a copy)
        spec.check_grasp_type(cfg.grasp_type)  # before anything is built
        self.hand = hand_from_spec(spec, tensor_cfg=self.tcfg)
        self.obj = load_object(cfg.object, scale=cfg.scale, tensor_cfg=self.tcfg)
        self.energy = GraspEnergy(self.hand, self.obj, cfg.energy)
        self.init = GraspInitializer(self.hand, self.obj, self.hand.grasp_mask(cfg.grasp_type), cfg.n_contacts,
                                     cfg.init)
        self.frozen_q = self.init.frozen  # (D,) joints the grasp type keeps at the open pose
        self.frozen_dims = HandPose.frozen_dims(self.frozen_q)
        self.gauge = PenetrationGauge(self.hand, self.obj)
        self.self_gauge = SelfContactGauge(self.hand)
        self.last_history: list[StepStats] = []

    def batch_sizes(self) -> list[int]:
        cfg = self.cfg
        sizes = [cfg.batch_size] * (cfg.num_grasps // cfg.batch_size)
        rest = cfg.num_grasps - sum(sizes)
        if rest:
            sizes.append(max(rest, 2))
        return sizes

    def sampler(self, k: int, batch_size: int) -> MalaStar:
        gen = torch.Generator(device=self.tcfg.device).manual_seed(self.cfg.seed + k)
        return MalaStar(
            energy_fn=self.energy,
            init_fn=self.init.sample,
            allowed_candidates=self.init.allowed,
            frozen_dims=self.frozen_dims,
            batch_size=batch_size,
            cfg=self.cfg.mala,
            generator=gen,
            joint_limits=(self.hand.lower, self.hand.upper),
        )

    def run_batch(
        self, k: int, batch_size: int, checkpoint: Path | None = None, progress: ProgressFn | None = None,
        hand_model_file: str | None = None,
    ) -> GraspSet:
        """Optimise batch ``k`` (resuming from ``checkpoint`` if it exists)."""
        cfg = self.cfg
        sampler = self.sampler(k, batch_size)
        if checkpoint is not None and checkpoint.exists():
            try:
                sampler.load_state_dict(load_checkpoint(checkpoint))
                log.info("batch %d resumed at step %d", k, sampler.step_count)
            except Exception as exc:  # torch.load raises many types for a bad file
                log.warning("checkpoint %s is unreadable (%s); batch %d restarts from scratch",
                            checkpoint, _one_line(exc), k)
                _remove_with_checksum(checkpoint)
                sampler = self.sampler(k, batch_size)
        while sampler.step_count < cfg.mala.n_steps:
            stats = sampler.step()
            if progress is not None:
                progress(k, stats)
            if checkpoint is not None and cfg.checkpoint_every and stats.step % cfg.checkpoint_every == 0:
                save_checkpoint(checkpoint, sampler.state_dict())
        if cfg.refine.n_steps:
            def refine_progress(i: int) -> None:
                if progress is not None:
                    progress(k, dataclasses.replace(stats_end, step=cfg.mala.n_steps + i, resets=0))

            nan = float("nan")
            stats_end = sampler.history[-1] if sampler.history else StepStats(cfg.mala.n_steps, nan, nan, nan, 0, nan, nan)
            refined = refine(self.energy, sampler.pose, sampler.idx, self.frozen_dims, cfg.refine, refine_progress,
                             gauge=self.gauge, self_gauge=self.self_gauge)
            sampler.set_pose(refined)
        self.last_history = list(sampler.history)
        return self.to_grasp_set(sampler, first_id=k * cfg.batch_size, seed=cfg.seed + k,
                                 hand_model_file=hand_model_file)

    def to_grasp_set(self, sampler: MalaStar, first_id: int, seed: int,
                     hand_model_file: str | None = None) -> GraspSet:
        hand, obj, cfg = self.hand, self.obj, self.cfg
        pose = sampler.pose
        terms = sampler.terms
        q = pose.q.detach()
        src = dict(hand.source)
        stages = grasp_stages(hand, pose.translation, pose.rotation, q, sampler.idx,
                              terms.contact_normals, self.frozen_q, cfg.stages)
        for stage, qs in (("grasp", q), ("pregrasp", stages.pregrasp), ("squeeze", stages.squeeze)):
            over = hand.limit_violation(qs)
            if bool((over > 0).any()):  # the sampler and refinement project, so this is a bug
                i = int(over.argmax())
                raise GraspsmithError(f"{hand.name}: {stage} joints of grasp {first_id + i} lie "
                                      f"{float(over[i]):.4g} outside the joint limits; not written")
        return GraspSet(
            hand_name=hand.name,
            hand_model_file=hand_model_file or str(hand.model_path),
            hand_source=src,
            object_id=obj.object_id,
            object_scale=float(obj.scale),
            object_source=obj.source_path,
            grasp_type=cfg.grasp_type,
            joint_names=tuple(hand.joint_names),
            translation=_np(pose.translation),
            quaternion_wxyz=_np(matrix_to_quat(pose.rotation)),
            joint_values=_np(q),
            mujoco_joint_names=tuple(hand.all_joint_names),
            mujoco_qpos=np.asarray(hand.to_mujoco_qpos(q), dtype=np.float64),
            contact_points=_np(terms.contact_points),
            contact_normals=_np(terms.contact_normals),
            contact_indices=sampler.idx.detach().cpu().numpy().astype(np.int64),
            energies=terms.as_numpy(),
            seed=int(seed),
            grasp_ids=np.arange(first_id, first_id + pose.batch_size, dtype=np.int64),
            pregrasp_joint_values=_np(stages.pregrasp),
            squeeze_joint_values=_np(stages.squeeze),
            pregrasp_mujoco_qpos=np.asarray(hand.to_mujoco_qpos(stages.pregrasp), dtype=np.float64),
            squeeze_mujoco_qpos=np.asarray(hand.to_mujoco_qpos(stages.squeeze), dtype=np.float64),
            max_penetration=self.gauge(pose.translation.detach(), pose.rotation.detach(), q),
        )

    def inputs(self) -> dict:
        """SHA-256 of every input file's content (object mesh, hand spec, hand model and its
        meshes): part of the run fingerprint, so a file replaced at the same path is refused."""
        out: dict = {}
        if self.obj.source_path is not None:
            out["object"] = _file_input(self.obj.source_path)
        out["hand_spec"] = spec_record(self.spec)
        out["hand_model"] = _file_input(self.hand.model_path)
        assets = self.hand.export.asset_files()
        h = hashlib.sha256()
        for name, path in assets:
            h.update(f"{name}\0{sha256_file(path)}\n".encode())
        out["hand_assets"] = {"files": len(assets), "sha256": h.hexdigest()}
        return out

    def meta(self) -> dict:
        """The run configuration, stored as ``meta.json["config"]`` (the writer adds versions,
        hand/object ids and conventions)."""
        return self.cfg.to_dict()


def _first(gs: GraspSet, n: int) -> GraspSet:
    """The first ``n`` grasps of ``gs`` (the last batch may be padded to size 2)."""
    per_grasp = {
        f.name: getattr(gs, f.name)[:n]
        for f in dataclasses.fields(gs)
        if isinstance(getattr(gs, f.name), np.ndarray)
    }
    return dataclasses.replace(gs, energies={k: v[:n] for k, v in gs.energies.items()}, **per_grasp)


#: Columns of ``OUT/history/batch_KKKK.csv`` (one row every ``HISTORY_EVERY`` steps).
HISTORY_COLUMNS = tuple(f.name for f in dataclasses.fields(StepStats))


def write_history(path: Path, history: list[StepStats]) -> None:
    """Write a batch's sampler history as CSV (:data:`HISTORY_COLUMNS`), atomically."""
    from graspsmith.data.atomic import atomic_write_bytes

    lines = [",".join(HISTORY_COLUMNS)]
    lines += [",".join(repr(v) for v in dataclasses.astuple(h)) for h in history]
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())


def _np(t: torch.Tensor) -> np.ndarray:
    return t.detach().double().cpu().numpy()


def _file_input(path: str | Path) -> dict:
    return {"path": str(path), "sha256": sha256_file(path)}


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text[:200]}"


def _remove_with_checksum(path: Path) -> None:
    """Delete a file and its ``.sha256`` checksum file (either may be missing), and drop
    both from the run's manifest."""
    for p in (path, checksum_path(path)):
        remove_file(p)


def save_checkpoint(path: Path, state: dict) -> None:
    """Write an optimiser state (tensors, numbers, tuples only) atomically, with its
    ``.sha256`` checksum file; the run's manifest lists both."""
    with atomic_path(path) as tmp:
        torch.save(state, tmp)
        write_checksum_file(path, sha256_file(tmp))


def load_checkpoint(path: Path) -> dict:
    """Read a checkpoint written by :func:`save_checkpoint`; nothing in it can run code.

    The bytes are checked against the run's manifest and the checksum file first, then
    unpickled with ``weights_only=True`` (tensors and plain containers only: a pickle that
    names any other object is refused, also under ``--trust-unverified``).

    Raises:
        IntegrityError: the file is not the one the run recorded.
        Exception: whatever ``torch.load`` raises for a foreign or damaged file.
    """
    verify_file(path, required=False)
    verify_checksum_file(path, required=not trust_unverified())
    state = torch.load(path, map_location="cpu", weights_only=True)
    if not isinstance(state, dict):
        raise StoreError(f"{path} holds no optimiser state ({type(state).__name__})")
    return state


def synthesize(
    cfg: SynthesisCfg, out: str | Path | None = None, progress: ProgressFn | None = None,
    workers: int = 1, check_size: bool = True,
) -> SynthesisResult:
    """Generate ``cfg.num_grasps`` grasps; with ``out``, store them resumably.

    Args:
        cfg: the run configuration.
        out: run directory (created; an existing run of the same configuration resumes,
            a different one raises :class:`~graspsmith.errors.ResumeConflictError`).
        progress: called as ``progress(batch_index, StepStats)`` after every step (with
            ``workers > 1``: every ``PROGRESS_EVERY`` steps, with the stats of that step).
        workers: batches optimised in parallel processes (each with
            ``max(1, torch threads // workers)`` threads). Results do not depend on it:
            batch k always uses seed ``cfg.seed + k``.
        check_size: refuse an object whose size is implausible for the hand
            (:func:`graspsmith.rigid.plausibility.check_object_size`; a unit error, mostly).
    Returns:
        A :class:`SynthesisResult` with exactly ``cfg.num_grasps`` grasps.
    """
    if workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    t0 = time.perf_counter()
    syn = GraspSynthesizer(cfg)
    if check_size:
        from graspsmith.rigid.plausibility import check_object_size

        check_object_size(syn.hand, syn.obj)
    run_dir: Path | None = None
    hand_file = None
    if out is not None:
        run_dir, _ = prepare_run_dir(out, cfg.to_dict(), "rigid.generate", inputs=syn.inputs())
        hand_file = HAND_MODEL_FILE
    try:
        if run_dir is not None:
            # The reduced hand model whose joint order ``mujoco_qpos`` follows (no arm, no
            # free joint, couplings as equalities), so a simulator needs no graspsmith code.
            hand_path = run_dir / HAND_MODEL_FILE
            if hand_path.exists():
                verify_file(hand_path)  # steers every result: a changed one is refused
            else:
                syn.hand.export.write_xml(hand_path, assets_dir=HAND_ASSETS_DIR)
            store_hand_spec(syn.spec, run_dir)  # evaluation rebuilds exactly this hand
        return _synthesize_batches(cfg, syn, run_dir, hand_file, progress, workers, t0)
    finally:
        if run_dir is not None:
            run_lock.release(run_dir)


def _synthesize_batches(cfg: SynthesisCfg, syn: GraspSynthesizer, run_dir: Path | None,
                        hand_file: str | None, progress: ProgressFn | None, workers: int,
                        t0: float) -> SynthesisResult:
    done: dict[int, GraspSet] = {}
    todo: list[_BatchJob] = []
    for k, bsize in enumerate(syn.batch_sizes()):
        shard = ckpt = None
        if run_dir is not None:
            shard = run_dir / "shards" / f"batch_{k:04d}.h5"
            ckpt = run_dir / "checkpoints" / f"batch_{k:04d}.pt"
            if shard.exists():
                try:
                    verify_file(meta_path_for(shard), required=False)
                    verify_file(shard, required=False)
                    done[k] = read_grasp_set(shard, require_checksum=True)
                    continue
                except StoreError as exc:  # damaged: compute the batch again
                    log.warning("%s; batch %d is computed again", exc, k)
                    remove_file(shard)
        todo.append(_BatchJob(k, bsize, shard, ckpt, hand_file))
    reused = len(done)
    if workers > 1 and len(todo) > 1:
        done.update(_run_parallel(cfg, todo, min(workers, len(todo)), progress))
    else:
        for job in todo:
            done[job.k] = _run_job(syn, job, progress)
    sets = [done[k] for k in sorted(done)]
    merged = concat_grasp_sets(sets, seed=cfg.seed) if len(sets) > 1 else sets[0]
    if merged.n_grasps > cfg.num_grasps:
        merged = _first(merged, cfg.num_grasps)
    if run_dir is not None and (todo or not _merged_on_disk(run_dir / "grasps.h5", merged)):
        write_grasp_set(run_dir / "grasps.h5", merged, syn.meta())
    return SynthesisResult(merged, run_dir, len(todo), reused, time.perf_counter() - t0)


def _merged_on_disk(path: Path, merged: GraspSet) -> bool:
    """Whether ``path`` already holds the intact merged result of these batches.

    A finished run resumed again (e.g. a dataset unit killed during its evaluation) leaves
    its ``grasps.h5`` as it is: rewriting it would change its bytes (``created_utc``) and so
    the SHA-256 that the unit's evaluation report was recorded against.
    """
    if not path.exists():
        return False
    try:
        verify_file(meta_path_for(path), required=False)
        verify_file(path, required=False)
        stored = read_grasp_set(path, require_checksum=True)
    except StoreError as exc:
        log.warning("%s; the merged grasps are written again", exc)
        return False
    return (stored.n_grasps == merged.n_grasps
            and np.array_equal(stored.grasp_ids, merged.grasp_ids)
            and np.array_equal(stored.joint_values, merged.joint_values)
            and np.array_equal(stored.translation, merged.translation))


#: With ``workers > 1``, workers report progress every this many steps.
PROGRESS_EVERY = 10


@dataclass(frozen=True)
class _BatchJob:
    k: int
    batch_size: int
    shard: Path | None
    checkpoint: Path | None
    hand_file: str | None


def _run_job(syn: GraspSynthesizer, job: _BatchJob, progress: ProgressFn | None) -> GraspSet:
    """Optimise one batch, write its shard, drop its checkpoint."""
    gs = syn.run_batch(job.k, job.batch_size, checkpoint=job.checkpoint, progress=progress,
                       hand_model_file=job.hand_file)
    if job.shard is not None:
        # the energy history first: a present shard marks the batch (and its history) done
        write_history(job.shard.parent.parent / "history" / f"{job.shard.stem}.csv", syn.last_history)
        write_grasp_set(job.shard, gs, syn.meta())
    if job.checkpoint is not None:
        _remove_with_checksum(job.checkpoint)
    return gs


_WORKER: dict = {}


def _worker_init(cfg: SynthesisCfg, threads: int, queue, parent_pid: int) -> None:
    from graspsmith.process.lifetime import die_with_parent

    die_with_parent(parent_pid)  # a killed driver leaves no worker computing or writing
    torch.set_num_threads(threads)
    _WORKER["syn"] = GraspSynthesizer(cfg)
    _WORKER["queue"] = queue


def _worker_run(job: _BatchJob) -> GraspSet:
    queue = _WORKER["queue"]
    since = {"steps": 0, "resets": 0}  # since the last report

    def report(k: int, st: StepStats) -> None:
        since["steps"] += 1
        since["resets"] += st.resets
        c = _WORKER["syn"].cfg
        if st.step % PROGRESS_EVERY == 0 or st.step == c.mala.n_steps + c.refine.progress_steps:
            queue.put((k, dataclasses.replace(st, resets=since["resets"]), since["steps"]))
            since["steps"] = since["resets"] = 0

    return _run_job(_WORKER["syn"], job, report)


def _run_parallel(
    cfg: SynthesisCfg, jobs: list[_BatchJob], workers: int, progress: ProgressFn | None
) -> dict[int, GraspSet]:
    """Run batch jobs in ``workers`` spawned processes; forward their progress.

    The workers die with this process (:func:`graspsmith.process.die_with_parent`). Progress
    travels through a plain pipe (no manager process that could outlive us) written
    synchronously, so a batch's messages are all readable once its result is.
    """
    import multiprocessing as mp
    import os

    ctx = mp.get_context("spawn")
    threads = max(1, torch.get_num_threads() // workers)
    out: dict[int, GraspSet] = {}
    q = ctx.SimpleQueue()

    def drain() -> bool:
        got = False
        while not q.empty():
            k, st, n_steps = q.get()
            got = True
            if progress is not None:
                # Replay the unreported steps so a per-step progress bar stays exact (also
                # for a batch resumed mid-way); resets are reported once.
                for i in range(n_steps):
                    progress(k, st if i == 0 else dataclasses.replace(st, resets=0))
        return got

    try:
        with ctx.Pool(workers, initializer=_worker_init,
                      initargs=(cfg, threads, q, os.getpid())) as pool:
            pending = {job.k: pool.apply_async(_worker_run, (job,)) for job in jobs}
            while pending:
                if not drain():
                    time.sleep(0.05)
                for k in [k for k, r in pending.items() if r.ready()]:
                    drain()  # the batch's last progress messages precede its result
                    out[k] = pending.pop(k).get()  # re-raises a worker's error here
    finally:
        q.close()
    return out


__all__ = ["GraspSynthesizer", "SynthesisResult", "synthesize"]
