"""One cloth-evaluation trial: propose two grasps, check them, lift and stretch if both hold,
measure coverage (see :mod:`graspsmith.cloth.evaluate.runner` for the protocol on the table,
:mod:`graspsmith.cloth.evaluate.hanging` for a cloth held up by one gripper)."""

from __future__ import annotations

import logging
import time
import zlib
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from graspsmith.cloth.evaluate.coverage import stretch_plane_normal, unfolded_area_ratio
from graspsmith.cloth.evaluate.eval_cfg import ClothEvalCfg
from graspsmith.cloth.evaluate.grasp import GraspCheck, check_grasp
from graspsmith.cloth.evaluate.hanging import (
    HELD_LABEL,
    REASON_SAME_CLOTH,
    SETTING_HANGING,
    SETTING_TABLE,
    hanging_lift_height,
    hanging_plane_normal,
    held_grip,
    is_hanging,
    propose_second,
)
from graspsmith.cloth.evaluate.lazy_engine import LazyEngine
from graspsmith.cloth.evaluate.records import EvalSample, TrialOutcome, TrialRecord
from graspsmith.cloth.methods.base import GraspMethod, GraspProposal, Observation
from graspsmith.errors import DependencyMissingError, GraspsmithError, SimulationError

log = logging.getLogger(__name__)


def trial_seed(seed: int, sample_id: str) -> int:
    """Deterministic per-trial seed from the run seed and the sample id."""
    return (int(seed) * 1_000_003 + zlib.crc32(str(sample_id).encode())) % (2**32)


def run_trial(method: GraspMethod, sample: EvalSample, cfg: ClothEvalCfg, engine=None) -> TrialOutcome:
    """One trial (module docstring). Never raises for a bad sample or a failed simulation.

    Args:
        method: the grasp proposer.
        sample: the stored sample.
        cfg: settings.
        engine: the cloth engine (``grasp_lift_stretch``); created from ``cfg.engine`` on
            first need when None.
    """
    c0 = time.process_time()
    out = _run_trial(method, sample, cfg, engine)
    return replace(out, record=replace(out.record, cpu_time=time.process_time() - c0))


@dataclass
class _Grasps:
    """What a trial has before the stretch: the two grasps, their checks, the pins."""

    proposal: GraspProposal
    checks: tuple[GraspCheck, GraspCheck]
    pins: list[np.ndarray]
    before_normal: np.ndarray  # plane of coverage_before (and of an unstretched trial)
    lift_height: float


def _table_grasps(method: GraspMethod, obs: Observation, cfg: ClothEvalCfg) -> _Grasps:
    """Steps 1-2 of the table protocol (:mod:`.runner`): two proposed grasps, both checked."""
    st = obs.state
    prop = method.propose(obs)
    c0, c1 = (check_grasp(st, p, cfg.gripper, cfg.table_z) for p in prop.poses)
    normal = np.array([0.0, 0.0, 1.0])
    return _Grasps(prop, (c0, c1), [c0.captured, c1.captured], normal, cfg.lift_height)


def _hanging_grasps(method: GraspMethod, obs: Observation, cfg: ClothEvalCfg) -> _Grasps:
    """The hanging setting (:mod:`.hanging`): arm 0 holds the held vertex, the method
    proposes arm 1's grasp, the checker judges it."""
    st = obs.state
    held = held_grip(st, cfg.gripper)
    second = propose_second(method, obs, held)
    prop = GraspProposal(poses=(held.pose, second.pose),
                         target_vertices=np.array([held.vertex, second.target_vertex]),
                         labels=(HELD_LABEL, second.label))
    checks = (held.check(), check_grasp(st, second.pose, cfg.gripper, cfg.table_z))
    grip = np.stack([p.position for p in prop.poses])
    return _Grasps(prop, checks, [checks[0].captured, checks[1].captured],
                   hanging_plane_normal(st.vertices), hanging_lift_height(cfg.lift_height, grip))


def _run_trial(method: GraspMethod, sample: EvalSample, cfg: ClothEvalCfg, engine=None) -> TrialOutcome:
    t0 = time.perf_counter()
    base: dict[str, Any] = {"sample_id": sample.sample_id, "method": method.name}
    if sample.state is None:
        return TrialOutcome(TrialRecord(cloth_type="", status="sample_error",
                                        reason=sample.error or "unreadable sample", **base))
    st = sample.state
    asset = st.asset
    base["cloth_type"] = asset.cloth_type
    hanging = is_hanging(st, sample.state_kind)
    base["setting"] = SETTING_HANGING if hanging else SETTING_TABLE
    try:
        obs = Observation(state=st, rng=np.random.default_rng(trial_seed(cfg.seed, sample.sample_id)),
                          gripper=cfg.gripper, table_z=cfg.table_z,
                          point_cloud=sample.point_cloud, camera=sample.camera)
        g = (_hanging_grasps if hanging else _table_grasps)(method, obs, cfg)
        prop, checks, pins = g.proposal, g.checks, g.pins
        before = unfolded_area_ratio(st.vertices, asset.faces, asset.flat_area, g.before_normal,
                                     cfg.coverage_resolution)
        common: dict[str, Any] = dict(
            grasp_success=[bool(c.success) for c in checks],
            grasp_reasons=[c.reason for c in checks],
            n_captured=[int(len(c.captured)) for c in checks],
            target_captured=[bool(c.success and int(t) in set(c.captured.tolist()))
                             for t, c in zip(prop.target_vertices, checks, strict=True)],
            target_vertices=[int(i) for i in prop.target_vertices],
            labels=list(prop.labels), coverage_before=float(before), proposal=prop.to_dict(),
        )
        if checks[0].success and checks[1].success and len(np.intersect1d(pins[0], pins[1])):
            # both jaws pinch the same vertices: one gripper keeps the shared ones
            pins[1] = np.setdiff1d(pins[1], pins[0])
            if len(pins[1]) == 0:
                common["grasp_success"][1] = False
                common["grasp_reasons"][1] = REASON_SAME_CLOTH
                common["target_captured"][1] = False
        if not all(common["grasp_success"]):
            rec = TrialRecord(status="ok", coverage=float(before), stretched=False,
                              plane_normal=g.before_normal.tolist(),
                              wall_time=time.perf_counter() - t0, **common, **base)
            return TrialOutcome(rec, st, prop, checks, None)
        if engine is None:
            engine = LazyEngine(cfg.engine)
        grip = np.stack([p.position for p in prop.poses])
        t_sim = time.perf_counter()
        res = engine.grasp_lift_stretch(st, pins=pins, grip_positions=grip,
                                        lift_height=g.lift_height, stretch_width=cfg.stretch_width,
                                        settle_time=cfg.settle_time,
                                        max_tension_strain=cfg.max_tension_strain)
        common["sim_time"] = time.perf_counter() - t_sim
        if not res.ok:
            rec = TrialRecord(status="sim_error", reason=res.reason or "simulation failed",
                              wall_time=time.perf_counter() - t0, **common, **base)
            return TrialOutcome(rec, st, prop, checks, None)
        gpos = res.gripper_positions if res.gripper_positions is not None else grip
        normal = stretch_plane_normal(gpos[0], gpos[1])
        cov = unfolded_area_ratio(res.vertices, asset.faces, asset.flat_area, normal,
                                  cfg.coverage_resolution)
        rec = TrialRecord(status="ok", coverage=float(cov), stretched=True,
                          plane_normal=normal.tolist(),
                          gripper_positions=np.asarray(gpos).tolist(),
                          wall_time=time.perf_counter() - t0, **common, **base)
        return TrialOutcome(rec, st, prop, checks, np.asarray(res.vertices))
    except DependencyMissingError:
        raise  # no simulator: the whole evaluation is meaningless, stop
    except SimulationError as exc:
        rec = TrialRecord(status="sim_error", reason=f"SimulationError: {exc}",
                          wall_time=time.perf_counter() - t0, **base)
        return TrialOutcome(rec, st)
    except (GraspsmithError, ValueError, RuntimeError, FloatingPointError) as exc:
        log.warning("trial %s failed: %s", sample.sample_id, exc)
        rec = TrialRecord(status="error", reason=f"{type(exc).__name__}: {exc}".replace("\n", " "),
                          wall_time=time.perf_counter() - t0, **base)
        return TrialOutcome(rec, st)


__all__ = ["run_trial", "trial_seed"]
