"""``rigid evaluate``: run directories in, a physics report out (resumable, parallel).

Report directory layout (all writes atomic)::

    REPORT/run.json                       fingerprint of the evaluation (guards resume)
    REPORT/trials/<run>__<protocol>.json  per-grasp results of one run under one protocol
    REPORT/per_grasp.csv                  every grasp x protocol, one row each
    REPORT/metrics.json                   the metrics (written last: its presence marks
                                          a complete report, ``"complete": true``)

Work is split into units (run x protocol); each finished unit is one file under
``trials/``, so a killed evaluation resumes without redoing or duplicating finished units.
Each unit's grasps are split across worker processes, which die with the driver.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from graspsmith.data import run_lock
from graspsmith.data.atomic import atomic_write_bytes, atomic_write_json, prepare_run_dir
from graspsmith.data.grasp_io import read_grasp_set
from graspsmith.data.grasp_set import GraspSet
from graspsmith.data.manifest import remove_file, trust_unverified, verify_file, verify_tree
from graspsmith.data.paths import check_hand_model_paths
from graspsmith.errors import GraspsmithError, StoreError
from graspsmith.rigid.evaluate.evaluate_cfg import EvaluateCfg, ProtocolCfg, ServoCfg, servo_for
from graspsmith.rigid.evaluate.trial import DIRECTIONS, GraspInput, TrialResult
from graspsmith.rigid.run_hand import run_hand_spec

if TYPE_CHECKING:
    from graspsmith.hands.spec import HandSpec

log = logging.getLogger(__name__)

#: ``metrics.json["format"]`` and its version.
REPORT_FORMAT = "graspsmith.evaluation"
REPORT_VERSION = 1
HAND_MODEL_FILE = "hand_model.xml"
HAND_ASSETS_DIR = "hand_assets"

ProgressFn = Callable[[int], None]


@dataclass
class RunInput:
    """One run directory to evaluate.

    Attributes:
        path: the run directory.
        key: a short unique name of the run in the report.
        grasps: its grasp set.
        hand_xml: its ``hand_model.xml``.
        digest: SHA-256 (hex, 16 digits) of ``grasps.h5`` (fingerprints the report).
    """

    path: Path
    key: str
    grasps: GraspSet
    hand_xml: Path
    digest: str


def load_run(path: str | os.PathLike, key: str) -> RunInput:
    """Read and check a run directory.

    Every file in it is checked against its ``MANIFEST.sha256`` first
    (:func:`graspsmith.data.manifest.verify_tree`), ``grasps.h5`` must have its sidecar, and
    ``hand_model.xml`` may read files only from ``hand_assets/``
    (:func:`graspsmith.data.paths.check_hand_model_paths`). ``--trust-unverified`` skips the
    manifest and sidecar checks, never the path check.

    Raises:
        StoreError: not a run directory, or its grasps or hand model are missing or damaged
            (:class:`~graspsmith.errors.IntegrityError`: a file differs from its manifest).
    """
    p = Path(path)
    if not p.is_dir():
        raise StoreError(f"{p} is not a run directory (no such directory)")
    h5 = p / "grasps.h5"
    if not h5.is_file():
        raise StoreError(f"{p} is not a finished run directory: no grasps.h5 (run `graspsmith rigid "
                         "generate ... --out DIR` to completion first)")
    xml = p / HAND_MODEL_FILE
    if not xml.is_file():
        raise StoreError(f"{p}: the hand model {HAND_MODEL_FILE} is missing; the grasps cannot be replayed")
    verify_tree(p)
    check_hand_model_paths(xml, HAND_ASSETS_DIR)
    gs = read_grasp_set(h5, require_checksum=not trust_unverified())
    digest = hashlib.sha256(h5.read_bytes()).hexdigest()[:16]
    return RunInput(p, key, gs, xml, digest)


def _object_spec(gs: GraspSet) -> str:
    """What ``load_object`` needs to rebuild the object of a grasp set."""
    if gs.object_id.startswith(("ycb:", "primitive:")) or gs.object_source is None:
        return gs.object_id
    return gs.object_source


def grasp_inputs(gs: GraspSet, spec: HandSpec | None = None) -> list[GraspInput]:
    """The trial inputs of every grasp; the stored pregrasp and squeeze, or, for older
    files, computed now with the hand of ``spec`` (the run's stored spec).

    Raises:
        StoreError: the stages are not stored and no spec is given or it cannot be built.
    """
    names = gs.mujoco_joint_names
    pre, sq = gs.pregrasp_joint_values, gs.squeeze_joint_values
    pre_qpos = gs.pregrasp_mujoco_qpos
    if pre is None or sq is None or pre_qpos is None:
        if spec is None:
            raise StoreError(f"the grasps of hand {gs.hand_name!r} store no pregrasp/squeeze; the hand's "
                             "spec is needed to compute them")
        pre, sq, pre_qpos = _compute_stages(gs, spec)
    return [
        GraspInput(int(gs.grasp_ids[i]), np.asarray(gs.translation[i], dtype=np.float64),
                   np.asarray(gs.quaternion_wxyz[i], dtype=np.float64),
                   dict(zip(names, map(float, gs.mujoco_qpos[i]), strict=True)),
                   np.asarray(pre[i], dtype=np.float64), np.asarray(gs.joint_values[i], dtype=np.float64),
                   np.asarray(sq[i], dtype=np.float64),
                   dict(zip(names, map(float, pre_qpos[i]), strict=True)))
        for i in range(gs.n_grasps)
    ]


def _run_hand(spec: HandSpec, what: str):
    """The hand of a run's stored spec, in float64 (errors say what it was needed for)."""
    from graspsmith.hands import hand_from_spec

    try:
        return hand_from_spec(spec, tensor_cfg=_cfg64())
    except GraspsmithError as exc:
        raise StoreError(f"hand {spec.name!r} ({spec.yaml_path}) cannot be built to {what}: {exc}") from exc


def _compute_stages(gs: GraspSet, spec: HandSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    import torch

    from graspsmith.geometry.rotations import quat_to_matrix
    from graspsmith.rigid.stages import grasp_stages

    hand = _run_hand(spec, "compute the pregrasp/squeeze its grasps do not store")
    f = torch.float64
    t = torch.tensor(gs.translation, dtype=f)
    R = quat_to_matrix(torch.tensor(gs.quaternion_wxyz, dtype=f))
    q = torch.tensor(gs.joint_values, dtype=f)
    st = grasp_stages(hand, t, R, q, torch.tensor(gs.contact_indices),
                      torch.tensor(gs.contact_normals, dtype=f), hand.grasp_mask(gs.grasp_type).frozen_joints)
    return (st.pregrasp.numpy(), st.squeeze.numpy(), hand.to_mujoco_qpos(st.pregrasp))


def _cfg64():
    import torch

    from graspsmith.tensor_cfg import TensorCfg

    return TensorCfg(dtype=torch.float64)


def _max_penetration(gs: GraspSet, spec: HandSpec) -> np.ndarray:
    """D per grasp [m]: stored, or measured now with the hand of the run's ``spec``."""
    if gs.max_penetration is not None:
        return np.asarray(gs.max_penetration, dtype=np.float64)
    import torch

    from graspsmith.geometry.rotations import quat_to_matrix
    from graspsmith.objects import load_object
    from graspsmith.rigid.penetration_depth import PenetrationGauge

    hand = _run_hand(spec, "measure the penetration its grasps do not store")
    obj = load_object(_object_spec(gs), scale=gs.object_scale, tensor_cfg=_cfg64())
    f = torch.float64
    return PenetrationGauge(hand, obj)(torch.tensor(gs.translation, dtype=f),
                                       quat_to_matrix(torch.tensor(gs.quaternion_wxyz, dtype=f)),
                                       torch.tensor(gs.joint_values, dtype=f))


# ------------------------------------------------------------------------------ workers

_SCENES: dict = {}


def _on_mujoco_warning(msg: str) -> None:
    log.debug("mujoco: %s", msg)


def _scene_for(run: Path, joint_names: tuple[str, ...], obj_spec: str, scale: float,
               proto: ProtocolCfg, servo: ServoCfg, cfg: EvaluateCfg):
    from graspsmith.objects import load_object
    from graspsmith.rigid.evaluate.object_collision import convex_decomposition
    from graspsmith.rigid.evaluate.scene import build_scene

    key = (str(run), proto, servo, cfg.actuators)
    if key not in _SCENES:
        obj = load_object(obj_spec, scale=scale)
        dec = convex_decomposition(obj.mesh, cfg.coacd_threshold, cfg.convex_tolerance)
        _SCENES.clear()  # one scene at a time per process
        _SCENES[key] = build_scene(run / HAND_MODEL_FILE, joint_names, dec, proto, servo, cfg.actuators)
    return _SCENES[key]


def _worker_init(parent_pid: int) -> None:
    import mujoco

    from graspsmith.process.lifetime import die_with_parent

    die_with_parent(parent_pid)
    mujoco.set_mju_user_warning(_on_mujoco_warning)  # no MUJOCO_LOG.TXT in the working directory


def _trial_chunk(args) -> list[TrialResult]:
    from graspsmith.rigid.evaluate.trial import run_trial

    run, joint_names, obj_spec, scale, proto, servo, cfg, grasps = args
    scene = _scene_for(run, joint_names, obj_spec, scale, proto, servo, cfg)
    return [run_trial(scene, g, proto) for g in grasps]


# ------------------------------------------------------------------------------ records


def _result_to_dict(r: TrialResult) -> dict:
    return {
        "grasp_id": r.grasp_id, "success": r.success, "success_any_axis": r.success_any_axis,
        "reason": r.reason, "held": r.held.astype(bool).tolist(),
        "displacement_m": [None if not math.isfinite(v) else float(v) for v in r.displacement],
        "rotation_rad": [None if not math.isfinite(v) else float(v) for v in r.rotation],
        "initial_penetration_m": r.initial_penetration, "self_penetration_m": r.self_penetration,
        "n_contacts": r.n_contacts,
        "n_contact_links": r.n_contact_links,
    }


@dataclass
class EvaluationReport:
    """What :func:`evaluate_runs` produced.

    Attributes:
        out_dir: the report directory.
        metrics: the ``metrics.json`` document.
        rows: the per-grasp table (one dict per grasp and protocol).
        units_computed, units_reused: (run x protocol) units evaluated now / found on disk.
        seconds: wall time of this call [s].
    """

    out_dir: Path
    metrics: dict
    rows: list[dict]
    units_computed: int
    units_reused: int
    seconds: float


def evaluate_runs(run_dirs: list[str | os.PathLike], out: str | os.PathLike, cfg: EvaluateCfg | None = None,
                  progress: ProgressFn | None = None, progress_total: Callable[[int], None] | None = None
                  ) -> EvaluationReport:
    """Evaluate every grasp of ``run_dirs`` under every protocol of ``cfg`` into ``out``.

    Args:
        run_dirs: finished ``rigid generate`` run directories.
        out: the report directory (an existing report of the same evaluation resumes; a
            different one raises :class:`~graspsmith.errors.ResumeConflictError`).
        cfg: protocols, decomposition and workers.
        progress: called with the number of grasps just finished.
        progress_total: called once with the number of grasp trials to run now.
    Raises:
        StoreError: a run directory is not a finished run, or its files are damaged.
    """
    cfg = cfg or EvaluateCfg()
    t0 = time.perf_counter()
    if not run_dirs:
        raise StoreError("no run directory given")
    runs = [load_run(p, f"{i:02d}_{Path(p).resolve().name}") for i, p in enumerate(run_dirs)]
    specs = {r.key: run_hand_spec(r.path, r.grasps.hand_name) for r in runs}
    joint_limits = _joint_limits(runs, specs)  # builds each run's hand: a misfit stops here
    actuators = _model_actuators(runs) if cfg.actuators == "model" else None  # refused before any write
    fingerprint = {"evaluate": cfg.to_dict(),
                   "runs": [{"path": str(r.path.resolve()), "grasps_sha256": r.digest} for r in runs]}
    out_dir, _ = prepare_run_dir(out, fingerprint, "rigid.evaluate")
    try:
        return _evaluate_into(out_dir, runs, specs, joint_limits, cfg, progress, progress_total, t0, actuators)
    finally:
        run_lock.release(out_dir)


def _finished(path: Path) -> bool:
    """A unit's trials file is present and matches the report's manifest (a changed or
    damaged one is removed, and its unit computed again)."""
    if not path.exists():
        return False
    try:
        verify_file(path, required=False)
        return True
    except StoreError as exc:
        log.warning("%s; its unit is computed again", exc)
        remove_file(path)
        return False


def _model_actuators(runs: list[RunInput]) -> dict[str, list[dict]]:
    """hand name -> its model's actuators (``--actuators model``; checks they hold the targets).

    Raises:
        HandModelError: a hand's actuators cannot hold its joint targets.
    """
    from graspsmith.rigid.evaluate.actuators import model_actuators

    return {r.grasps.hand_name: [a.to_dict() for a in model_actuators(
        str(r.hand_xml), tuple(r.grasps.joint_names), r.grasps.hand_name).actuators] for r in runs}


def _evaluate_into(out_dir: Path, runs: list[RunInput], specs: dict[str, HandSpec], joint_limits: dict,
                   cfg: EvaluateCfg, progress: ProgressFn | None,
                   progress_total: Callable[[int], None] | None, t0: float,
                   actuators: dict[str, list[dict]] | None = None) -> EvaluationReport:
    from graspsmith.rigid.evaluate.metrics_summary import summarize

    done_marker = out_dir / "metrics.json"
    if done_marker.exists():
        remove_file(done_marker)  # recomputed below; never left behind from another state
    trials_dir = out_dir / "trials"
    trials_dir.mkdir(exist_ok=True)
    units = [(r, p) for r in runs for p in cfg.protocols]
    todo = [(r, p) for r, p in units if not _finished(trials_dir / f"{r.key}__{p.name}.json")]
    if progress_total is not None:
        progress_total(sum(r.grasps.n_grasps for r, _ in todo))
    for r, p in todo:
        _evaluate_unit(r, specs[r.key], p, cfg, trials_dir / f"{r.key}__{p.name}.json", progress)
    rows: list[dict] = []
    objects: dict[str, dict] = {}
    for r, p in units:
        doc = json.loads((trials_dir / f"{r.key}__{p.name}.json").read_text())
        objects[doc["object"]] = doc["decomposition"]
        rows += doc["rows"]
    metrics: dict[str, Any] = {
        "format": REPORT_FORMAT,
        "format_version": REPORT_VERSION,
        "complete": True,
        "config": cfg.to_dict(),
        "runs": [{"key": r.key, "path": str(r.path), "hand": r.grasps.hand_name,
                  "object": r.grasps.object_id, "grasp_type": r.grasps.grasp_type,
                  "n_grasps": r.grasps.n_grasps, "grasps_sha256": r.digest} for r in runs],
        "objects": objects,
        "servos": {r.grasps.hand_name: _servo_record(cfg, specs[r.key]) for r in runs},
        "protocols": {},
    }
    if actuators is not None:
        metrics["actuators"] = {"source": "model", "hands": actuators}
    for p in cfg.protocols:
        sel = [row for row in rows if row["protocol"] == p.name]
        table = {
            "hand": [row["hand"] for row in sel], "grasp_type": [row["grasp_type"] for row in sel],
            "object": [row["object"] for row in sel],
            "success": np.array([row["success"] for row in sel], dtype=bool),
            "translation": np.array([row["translation"] for row in sel], dtype=np.float64).reshape(-1, 3),
            "quaternion_wxyz": np.array([row["quaternion_wxyz"] for row in sel], dtype=np.float64).reshape(-1, 4),
            "joints": [np.asarray(row["joint_values"], dtype=np.float64) for row in sel],
            "max_penetration_m": np.array([row["max_penetration_m"] for row in sel], dtype=np.float64),
        }
        summary: dict[str, Any] = summarize(table, joint_limits=joint_limits)
        summary["overall"]["success_any_axis_rate"] = float(np.mean([row["success_any_axis"] for row in sel])) if sel else None
        reasons: dict[str, int] = {}
        for row in sel:
            reasons[row["reason"]] = reasons.get(row["reason"], 0) + 1
        summary["overall"]["failure_reasons"] = reasons
        metrics["protocols"][p.name] = summary
    _write_table(out_dir / "per_grasp.csv", rows)
    atomic_write_json(done_marker, metrics)
    return EvaluationReport(out_dir, metrics, rows, len(todo), len(units) - len(todo), time.perf_counter() - t0)


def _joint_limits(runs: list[RunInput], specs: dict[str, HandSpec]) -> dict:
    """hand name -> (D, 2) joint limits [rad or m] of the runs' own hands (joint entropy).

    Raises:
        StoreError: two runs name the same hand with different specs (their grasps cannot
            be pooled under one name), or a hand cannot be built.
    """
    out: dict[str, np.ndarray] = {}
    seen: dict[str, HandSpec] = {}
    for r in runs:
        spec, name = specs[r.key], r.grasps.hand_name
        if name in seen:
            if seen[name] != spec:  # content and model folder (not where the copy lies)
                raise StoreError(f"runs {seen[name].yaml_path.parent} and {r.path} both name hand {name!r} "
                                 "with different specs; evaluate them separately")
            continue
        seen[name] = spec
        h = _run_hand(spec, "read its joint limits")
        if tuple(h.joint_names) != tuple(r.grasps.joint_names):
            raise StoreError(f"{r.path}: hand {name!r} ({spec.yaml_path}) has the joints {h.joint_names}, "
                             f"the run's grasps {list(r.grasps.joint_names)}")
        out[name] = np.stack([h.lower.double().numpy(), h.upper.double().numpy()], axis=1)
    return out


def _evaluate_unit(run: RunInput, spec: HandSpec, proto: ProtocolCfg, cfg: EvaluateCfg, path: Path,
                   progress: ProgressFn | None) -> None:
    """Evaluate one run under one protocol and write its unit file."""
    from graspsmith.objects import load_object
    from graspsmith.rigid.evaluate.object_collision import convex_decomposition

    gs = run.grasps
    obj_spec = _object_spec(gs)
    obj = load_object(obj_spec, scale=gs.object_scale)
    dec = convex_decomposition(obj.mesh, cfg.coacd_threshold, cfg.convex_tolerance)  # cached for workers
    servo = cfg.servo_override or servo_for(spec)
    inputs = grasp_inputs(gs, spec)
    depth = _max_penetration(gs, spec)
    n_chunks = max(1, min(len(inputs), cfg.workers * 4))
    chunks = [inputs[i::n_chunks] for i in range(n_chunks)]
    tasks = [(run.path, gs.joint_names, obj_spec, gs.object_scale, proto, servo, cfg, c) for c in chunks if c]
    results: dict[int, TrialResult] = {}
    if cfg.workers > 1 and len(tasks) > 1:
        import multiprocessing as mp

        ctx = mp.get_context("spawn")
        with ctx.Pool(min(cfg.workers, len(tasks)), initializer=_worker_init, initargs=(os.getpid(),)) as pool:
            for res in pool.imap_unordered(_trial_chunk, tasks):
                results.update({r.grasp_id: r for r in res})
                if progress is not None:
                    progress(len(res))
    else:
        import mujoco

        old = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(_on_mujoco_warning)
        try:
            for t in tasks:
                res = _trial_chunk(t)
                results.update({r.grasp_id: r for r in res})
                if progress is not None:
                    progress(len(res))
        finally:
            mujoco.set_mju_user_warning(old)
    rows = []
    for i, g in enumerate(inputs):
        r = results[g.grasp_id]
        row = {"run": run.key, "protocol": proto.name, "hand": gs.hand_name, "grasp_type": gs.grasp_type,
               "object": gs.object_id, **_result_to_dict(r),
               "max_penetration_m": float(depth[i]),
               "translation": gs.translation[i].tolist(), "quaternion_wxyz": gs.quaternion_wxyz[i].tolist(),
               "joint_values": gs.joint_values[i].tolist(),
               "energy": {k: float(v[i]) for k, v in gs.energies.items()}}
        rows.append(row)
    atomic_write_json(path, {"run": run.key, "protocol": proto.to_dict(), "object": gs.object_id,
                             "decomposition": dec.summary(), "servo": _servo_record(cfg, spec), "rows": rows})


def _servo_record(cfg: EvaluateCfg, spec: HandSpec) -> dict:
    """What the report states of a hand's servos: all of them under ``actuators="spec"``,
    only the armature floor under ``model`` (the model's actuators are in ``actuators``)."""
    servo = dataclasses.asdict(cfg.servo_override or servo_for(spec))
    return servo if cfg.actuators == "spec" else {"armature": servo["armature"]}


#: Columns of ``per_grasp.csv``.
TABLE_COLUMNS = ("run", "protocol", "hand", "grasp_type", "object", "grasp_id", "success",
                 "success_any_axis", "reason", *(f"held_{d}" for d in DIRECTIONS),
                 *(f"displacement_mm_{d}" for d in DIRECTIONS), "initial_penetration_mm",
                 "self_penetration_mm", "max_penetration_mm", "n_contacts", "n_contact_links", "energy_total", "energy_fc",
                 "energy_qp", "energy_dis", "energy_pen")


def _write_table(path: Path, rows: list[dict]) -> None:
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(TABLE_COLUMNS)
    for row in rows:
        disp = [("" if v is None else f"{1e3 * v:.3f}") for v in row["displacement_m"]]
        e = row["energy"]
        w.writerow([row["run"], row["protocol"], row["hand"], row["grasp_type"], row["object"], row["grasp_id"],
                    int(row["success"]), int(row["success_any_axis"]), row["reason"],
                    *(int(h) for h in row["held"]), *disp, f"{1e3 * row['initial_penetration_m']:.3f}",
                    "" if row.get("self_penetration_m") is None else f"{1e3 * row['self_penetration_m']:.3f}",
                    f"{1e3 * row['max_penetration_m']:.3f}", row["n_contacts"], row["n_contact_links"],
                    *(f"{e[k]:.6g}" if k in e else "" for k in ("total", "fc", "qp", "dis", "pen"))])
    atomic_write_bytes(path, buf.getvalue().encode())


__all__ = ["REPORT_FORMAT", "REPORT_VERSION", "TABLE_COLUMNS", "EvaluationReport", "RunInput",
           "evaluate_runs", "grasp_inputs", "load_run"]
