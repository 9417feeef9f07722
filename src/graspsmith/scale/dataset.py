"""Whole-dataset generation on Ray: work units, a catalog, resume, bounded retries.

Dataset directory layout::

    DATASET/run.json            fingerprint of the :class:`DatasetCfg` (a different one is refused)
    DATASET/catalog.sqlite      one row per unit (graspsmith.data.catalog), written by the driver
    DATASET/units/<key>/        each unit's ``rigid generate`` run directory (its atomic output)
    DATASET/evaluations/<key>/  each unit's ``rigid evaluate`` report (with ``evaluate=True``)
    DATASET/assets/             the hand meshes, once per content; the units' ``hand_assets``
                                files are hard links to them (:func:`share_hand_assets`)

Each unit is one Ray task (``num_cpus=1``) that calls :func:`graspsmith.rigid.synthesize`
into the unit's run directory, so a unit interrupted mid-way resumes from its shards and
checkpoints, and a finished one is a present ``grasps.h5``. The driver records the result in
the catalog in one transaction; a rerun skips ``done`` units and submits the rest again.

Retries: a worker process that dies (killed, out of memory) is retried by Ray up to
``max_retries`` times, then the unit is recorded ``failed`` with Ray's reason. An error raised
by the synthesis itself (a bad object, a changed input file) is deterministic and is recorded
``failed`` at once. A rerun of the same command submits failed units again.

Orphans: a Ray worker's parent is its node's raylet, not this driver. With no ``address`` the
driver starts a local Ray instance and, before it, a reaper process
(:mod:`graspsmith.scale.reaper`) that SIGKILLs the instance's processes (agents included,
which Ray itself leaves running for tens of seconds) once the driver is gone however it
died; :func:`run_dataset` shuts the instance down on any exit it sees, and each worker
calls :func:`graspsmith.process.lifetime.die_with_parent` on its raylet, so once the raylet
goes the worker stops at once, mid-step. On a cluster (``address``) the raylets outlive the
driver; there Ray itself ends a job's (non-detached) tasks when their owner, the driver,
disconnects. Either way a killed worker leaves at most ``.tmp-*`` files, removed on resume.

On a cluster the DATASET directory must be one shared file system mounted at the same path
on every node: a task writes its unit under the absolute path the driver resolved, and the
driver reads it back. A task that cannot see the driver's ``run.json`` there fails its unit
with that message, and a unit whose ``grasps.h5`` the driver cannot see is recorded failed.
The catalog records the host and Ray node that computed each unit.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from graspsmith.data.atomic import prepare_run_dir
from graspsmith.data.catalog import UNITS_DIR, Catalog, CatalogSummary
from graspsmith.data.dataset import EVALUATIONS_DIR
from graspsmith.data.manifest import record
from graspsmith.errors import ConfigError, GraspsmithError
from graspsmith.scale.cluster import join_cluster
from graspsmith.scale.dataset_cfg import DatasetCfg, UnitSpec
from graspsmith.scale.reaper import Reaper, start_reaper

log = logging.getLogger(__name__)

#: Content-addressed store of the units' hand meshes (each unit's copies become hard links).
SHARED_ASSETS_DIR = "assets"
#: Ray retries of a unit whose worker process died.
DEFAULT_MAX_RETRIES = 2

UnitProgressFn = Callable[[str, str], None]


@dataclass
class DatasetResult:
    """Outcome of :func:`run_dataset`.

    Attributes:
        out_dir: the dataset directory.
        units_computed: units that finished (done) in this call.
        units_failed: units recorded failed in this call.
        units_skipped: units already done before this call.
        seconds: wall time of this call [s].
        ray_init_seconds: time to start or join Ray [s].
        summary: the catalog's counts after this call.
    """

    out_dir: Path
    units_computed: int
    units_failed: int
    units_skipped: int
    seconds: float
    ray_init_seconds: float
    summary: CatalogSummary


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise ConfigError("the dataset command needs Ray: pip install 'graspsmith[cluster]'") from exc
    return ray


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text[:500]}"


def run_unit(unit: UnitSpec, dataset: str, evaluation: Any | None, threads: int = 1,
             generated: bool = False) -> dict:
    """Compute one unit in this process (the body of the Ray task).

    With ``generated`` (the catalog has the unit done; only its evaluation is missing) the
    unit's ``grasps.h5`` is evaluated as it is, not synthesized (rewritten) again.

    Returns ``{"ok": True, "n_grasps", "seconds", "eval_success", "eval_ugr"}`` (``seconds``
    None when nothing was generated) or, for an error of the synthesis or evaluation,
    ``{"ok": False, "error"}``.
    """
    import torch

    from graspsmith.rigid.synthesize import synthesize

    torch.set_num_threads(threads)
    t0 = time.perf_counter()
    run_dir = Path(dataset) / UNITS_DIR / unit.key
    try:
        if generated:
            from graspsmith.data.grasp_io import read_grasp_set

            n_grasps = read_grasp_set(run_dir / "grasps.h5", require_checksum=True).n_grasps
        else:
            n_grasps = synthesize(unit.cfg, out=run_dir).grasps.n_grasps
        out: dict = {"ok": True, "n_grasps": n_grasps, "eval_success": None, "eval_ugr": None}
        if evaluation is not None:
            from graspsmith.rigid.evaluate.runner import evaluate_runs

            rep = evaluate_runs([run_dir], Path(dataset) / EVALUATIONS_DIR / unit.key, evaluation)
            overall = rep.metrics["protocols"][evaluation.protocols[0].name]["overall"]
            out["eval_success"], out["eval_ugr"] = overall["success_rate"], overall["ugr"]
    except GraspsmithError as exc:
        return {"ok": False, "error": _one_line(exc)}
    out["seconds"] = None if generated else time.perf_counter() - t0
    return out


def _ray_unit(unit: UnitSpec, dataset: str, evaluation: Any | None, generated: bool) -> dict:
    import socket

    import ray

    from graspsmith.process.lifetime import die_with_parent

    die_with_parent(os.getppid())  # the raylet: its death ends this worker at once
    where = {"host": socket.gethostname(), "ray_node": ray.get_runtime_context().get_node_id()}
    if not (Path(dataset) / "run.json").is_file():  # written by the driver before any task
        return {"ok": False, **where,
                "error": f"the dataset directory {dataset} is not visible on node {where['host']} "
                         f"({where['ray_node'][:12]}): it must be on a file system that every "
                         "node mounts at the same path"}
    return {**run_unit(unit, dataset, evaluation, generated=generated), **where}


def share_hand_assets(dataset: Path, run_dir: Path) -> int:
    """Replace the unit's copies of its hand meshes (``run_dir/hand_assets``) by hard links
    to one file per content under ``dataset/assets``; returns the bytes saved.

    Every unit of a hand holds the same meshes (3.4 MB of a 3.6 MB Shadow unit), so a
    dataset stores them once per hand. Where hard links are not possible (some network file
    systems) the copies stay. Atomic per file: a killed driver leaves a copy or a link.
    """
    import hashlib

    from graspsmith.rigid.synthesize import HAND_ASSETS_DIR

    src_dir = run_dir / HAND_ASSETS_DIR
    if not src_dir.is_dir():
        return 0
    store = dataset / SHARED_ASSETS_DIR
    store.mkdir(exist_ok=True)
    saved = 0
    for f in sorted(p for p in src_dir.rglob("*") if p.is_file() and not p.name.startswith(".tmp-")):
        digest = hashlib.sha256(f.read_bytes()).hexdigest()
        shared = store / (digest[:32] + f.suffix)
        try:
            if not shared.exists():
                tmp = store / f".tmp-{shared.name}"
                tmp.unlink(missing_ok=True)
                os.link(f, tmp)
                record(shared, digest)  # the dataset's manifest lists it before it appears
                os.replace(tmp, shared)
                continue
            if os.path.samefile(f, shared):
                continue
            tmp = f.with_name(f".tmp-{f.name}")
            tmp.unlink(missing_ok=True)
            os.link(shared, tmp)
            os.replace(tmp, f)
            saved += f.stat().st_size
        except OSError as exc:  # no hard links here: keep the copies
            log.info("hand meshes of %s not shared (%s)", run_dir.name, exc)
            return saved
    return saved


def check_hands(cfg: DatasetCfg) -> None:
    """Every hand of ``cfg`` exists and its spec supports every grasp type (before any unit).

    Raises:
        UnknownHandError, HandModelError: a hand that is not registered or has an invalid
            spec. ConfigError: a grasp type the hand's spec does not list.
    """
    from graspsmith.hands.registry import hand_spec

    for hand in cfg.hands:
        spec = hand_spec(hand)
        for gt in cfg.grasp_types:
            spec.check_grasp_type(gt)


def open_or_create(out: str | os.PathLike, cfg: DatasetCfg) -> tuple[Path, Catalog]:
    """Create ``out`` (or re-open it for the same ``cfg``) and plan its units in the catalog.

    Raises:
        ResumeConflictError: ``out`` holds a dataset of another configuration.
    """
    path, _ = prepare_run_dir(out, cfg.to_dict(), "rigid.dataset")
    cat = Catalog.open(path, create=True)
    cat.add_units({"key": u.key, "object": u.object, "hand": u.hand, "grasp_type": u.grasp_type,
                   "chunk": u.chunk, "seed": u.cfg.seed, "num_grasps": u.cfg.num_grasps,
                   "run_dir": f"{UNITS_DIR}/{u.key}"} for u in cfg.units())
    return path, cat


def run_dataset(cfg: DatasetCfg, out: str | os.PathLike, *, workers: int | None = None,
                ray_address: str | None = None, evaluate: bool = False,
                max_retries: int = DEFAULT_MAX_RETRIES,
                on_total: Callable[[int], None] | None = None,
                on_unit: UnitProgressFn | None = None) -> DatasetResult:
    """Generate (and with ``evaluate`` evaluate) every unit of ``cfg`` into ``out`` on Ray.

    Args:
        cfg: the dataset.
        out: the dataset directory (an existing one of the same ``cfg`` resumes).
        workers: CPUs of the local Ray instance (None: all); ignored with ``ray_address``.
        ray_address: join this Ray cluster instead of starting a local instance:
            ``HOST:PORT`` of its head (``ray start --head`` prints it), ``auto`` or
            ``ray://HOST:PORT`` (:func:`graspsmith.scale.cluster.join_cluster`). None: a new
            local instance, whatever ``RAY_ADDRESS`` says.
        evaluate: also run the physics evaluation of each unit (done units lacking one are
            evaluated too).
        max_retries: Ray retries of a unit whose worker process died.
        on_total: called once with the number of units submitted.
        on_unit: called as ``on_unit(key, status)`` when a unit ends (``done``/``failed``).
    """
    if workers is not None and workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    if max_retries < 0:
        raise ConfigError(f"max_retries must be >= 0, got {max_retries}")
    t0 = time.perf_counter()
    check_hands(cfg)
    path, cat = open_or_create(out, cfg)
    with cat:
        specs = {u.key: u for u in cfg.units()}
        rows = cat.units()
        todo = [r.key for r in rows if r.status != "done" or (evaluate and r.eval_success is None)]
        generated = {r.key for r in rows if r.status == "done"}
        skipped = len(rows) - len(todo)
        if on_total is not None:
            on_total(len(todo))
        done = failed = 0
        init_s = 0.0
        if todo:
            ray = _import_ray()
            t_init = time.perf_counter()
            started_here = not ray.is_initialized()
            reaper = Reaper(None)
            if started_here:
                if ray_address is None:
                    reaper = start_reaper()  # the local instance dies with this driver
                    try:  # "local": a new instance even where RAY_ADDRESS or a `ray start` is
                        # worker_niceness 0: the units run at this driver's own priority
                        # (Ray's default adds 15, so on a shared machine they lost to everything)
                        ray.init(address="local", num_cpus=workers, include_dashboard=False,
                                 log_to_driver=False, _system_config={"worker_niceness": 0})
                    except BaseException:
                        reaper.stop()
                        raise
                else:
                    join_cluster(ray, ray_address)
            init_s = time.perf_counter() - t_init
            try:
                task = ray.remote(num_cpus=1, max_retries=max_retries,
                                  retry_exceptions=False)(_ray_unit)
                evaluation = cfg.evaluation if evaluate else None
                cat.mark_submitted(todo)
                refs = {task.remote(specs[k], str(path.resolve()), evaluation, k in generated): k
                        for k in todo}
                while refs:
                    ready, _ = ray.wait(list(refs), num_returns=1)
                    for ref in ready:
                        key = refs.pop(ref)
                        try:
                            res = ray.get(ref)
                        except Exception as exc:  # Ray's: worker died beyond its retries
                            res = {"ok": False, "error": f"after {max_retries} retries: {_one_line(exc)}"}
                        if res["ok"] and not (path / UNITS_DIR / key / "grasps.h5").is_file():
                            res = {**res, "ok": False, "error": (
                                f"the unit reports success on node {res.get('host')}, but its "
                                f"grasps.h5 is not in {path / UNITS_DIR / key} here: the dataset "
                                "directory must be one shared file system at the same path on "
                                "every node")}
                        if res["ok"]:
                            share_hand_assets(path, path / UNITS_DIR / key)
                            cat.mark_done(key, res["n_grasps"], res["seconds"], res["eval_success"],
                                          res["eval_ugr"], host=res.get("host"),
                                          ray_node=res.get("ray_node"))
                            done += 1
                        else:
                            log.warning("unit %s failed: %s", key, res["error"])
                            cat.mark_failed(key, res["error"])
                            failed += 1
                        if on_unit is not None:
                            on_unit(key, "done" if res["ok"] else "failed")
            finally:
                if started_here:
                    ray.shutdown()
                reaper.stop()
        summary = cat.summary()
    return DatasetResult(path, done, failed, skipped, time.perf_counter() - t0, init_s, summary)


def dataset_summary(out: str | os.PathLike) -> CatalogSummary:
    """The catalog counts of an existing dataset directory."""
    with Catalog.open(out) as cat:
        return cat.summary()


__all__ = ["DEFAULT_MAX_RETRIES", "SHARED_ASSETS_DIR", "DatasetResult", "check_hands", "dataset_summary",
           "open_or_create", "run_dataset", "run_unit", "share_hand_assets"]
