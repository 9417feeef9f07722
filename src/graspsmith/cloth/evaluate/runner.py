"""The dual-arm cloth evaluation: propose two grasps, check them, lift, stretch, measure.

One **trial** per stored sample (a crumpled cloth state):

1. the method proposes two grasp poses (:class:`~graspsmith.cloth.methods.GraspProposal`)
   from an :class:`~graspsmith.cloth.methods.Observation`: the state, the trial's
   randomness, the gripper, and the sample's recorded point cloud and depth camera (so that
   "visible" for ``random`` means visible to the camera that recorded the sample);
2. each is checked (:func:`~.grasp.check_grasp`), giving per-arm success and the captured
   vertices;
3. if **both** grasps succeed, the captured vertices are pinned to two grippers and the
   engine lifts them to ``lift_height``, pulls them apart up to ``stretch_width`` (the
   engine also stops when a pair of vertices held by the two grippers, each carried by its
   gripper, is at its rest distance times ``1 + max_tension_strain``: a gripper that caught
   two layers holds both) and lets the cloth settle for ``settle_time``; coverage is the
   area projected onto the vertical plane through the two grippers / flat area;
4. if **either** grasp fails the robot does not lift (a one-armed lift does not unfold a
   cloth; the thesis counts such trials with the cloth as it lies), and the trial's coverage
   is that of the unstretched state projected onto the table (``coverage = coverage_before``,
   ``stretched = False``).

A **hanging** sample (``cloth simulate --state hanging``) is the competition setting instead:
arm 0 holds the sample's held vertex, the method proposes only arm 1's grasp, and the
stretch starts from the hanging cloth (:mod:`~graspsmith.cloth.evaluate.hanging`).

Failures never stop a batch: a sample that cannot be read is recorded with
``status = "sample_error"``, a simulation that diverges (``StretchResult.ok = False``) or raises
with ``status = "sim_error"``, any other exception of a trial with ``status = "error"``; each
record has its ``reason``. The metrics count the ``ok`` trials and, as failed trials (the cloth
as it lay), those whose stretch failed in the simulator (:mod:`.metrics`).

Resumable: with an output directory every finished trial is written atomically to
``trials/<sample_id>.json``; a rerun with the same configuration skips them (no duplicates),
and ``trials.jsonl``, ``metrics.json`` and the plots are rewritten from all trial files.
A ``sample_error`` (unreadable input) is never cached: it says nothing about the method, so
a rerun tries the sample again (e.g. after it was restored or simulated again).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

from graspsmith import __version__
from graspsmith.cloth.evaluate.eval_cfg import ClothEvalCfg
from graspsmith.cloth.evaluate.lazy_engine import LazyEngine
from graspsmith.cloth.evaluate.metrics import compute_metrics
from graspsmith.cloth.evaluate.records import EvalReport, EvalSample, TrialRecord
from graspsmith.cloth.evaluate.trial import run_trial
from graspsmith.cloth.evaluate.trial_io import load_record, safe_id, write_outputs
from graspsmith.cloth.methods.base import GraspMethod, method_settings
from graspsmith.cloth.simulate.shared import STRETCH_STOP
from graspsmith.data.atomic import atomic_write_json, prepare_run_dir
from graspsmith.errors import GraspsmithError

log = logging.getLogger(__name__)
RUN_KIND = "cloth.evaluate"


def evaluate(method: GraspMethod, samples: Iterable[EvalSample], cfg: ClothEvalCfg,
             out: str | Path | None = None, engine=None,
             progress: Callable[[Iterator], Iterator] | None = None) -> EvalReport:
    """Evaluate a grasp method on stored samples (module docstring).

    Args:
        method: any :class:`~graspsmith.cloth.methods.GraspMethod` (e.g. from
            :func:`~graspsmith.cloth.methods.make_method`).
        samples: the samples, in a stable order; at most ``cfg.max_trials`` are used.
        cfg: settings.
        out: report directory (resumable); None keeps everything in memory.
        engine: a cloth engine instance (default: ``get_engine(cfg.engine)`` when first needed).
        progress: optional wrapper of the sample iterator (e.g. ``tqdm``).
    Returns:
        :class:`EvalReport`.
    Raises:
        ResumeConflictError: ``out`` holds a run with a different configuration or method.
    """
    run_cfg = {"method": method.name, "method_config": method_settings(method), **cfg.to_dict(),
               "stretch_stop": STRETCH_STOP}
    run_cfg.pop("render", None)  # pictures and the trial count do not change results
    run_cfg.pop("max_trials", None)
    out_path: Path | None = None
    done: dict[str, TrialRecord] = {}
    if out is not None:
        out_path, resumed = prepare_run_dir(out, run_cfg, RUN_KIND)
        (out_path / "trials").mkdir(exist_ok=True)
        if resumed:
            for p in sorted((out_path / "trials").glob("*.json")):
                r = load_record(p)
                if r is not None and r.status != "sample_error":  # unreadable input: retry
                    done[r.sample_id] = r
    records: list[TrialRecord] = []
    seen: set[str] = set()
    n_new = 0
    it: Iterator = iter(samples)
    if progress is not None:
        it = progress(it)
    engine_version = ""
    engine = engine if engine is not None else LazyEngine(cfg.engine)
    for k, sample in enumerate(it):
        if cfg.max_trials is not None and k >= cfg.max_trials:
            break
        if sample.sample_id in seen:
            log.warning("duplicate sample id %r skipped", sample.sample_id)
            continue
        seen.add(sample.sample_id)
        if sample.sample_id in done:
            records.append(done[sample.sample_id])
            continue
        outcome = run_trial(method, sample, cfg, engine)
        rec = outcome.record
        records.append(rec)
        n_new += 1
        if out_path is not None and rec.status != "sample_error":
            atomic_write_json(out_path / "trials" / f"{safe_id(rec.sample_id)}.json", rec.to_dict())
            if k < cfg.render and outcome.state is not None and outcome.proposal is not None:
                try:
                    from graspsmith.cloth.evaluate.render import render_trial

                    render_trial(out_path / "trials" / f"{safe_id(rec.sample_id)}.png", outcome, cfg)
                except (ImportError, ValueError, RuntimeError) as exc:
                    log.warning("could not render trial %s: %s", rec.sample_id, exc)
    if not isinstance(engine, LazyEngine) or engine.started:
        try:
            engine_version = str(engine.version())
        except (GraspsmithError, RuntimeError, ImportError, AttributeError):
            engine_version = ""
    if out_path is not None:
        metrics = write_outputs(out_path, records, method.name, cfg, engine_version)
    else:
        metrics = compute_metrics(records)
        metrics.update({"method": method.name, "config": cfg.to_dict(), "version": __version__,
                        "engine": engine_version})
    return EvalReport(records=records, metrics=metrics, out=out_path, n_new=n_new)


__all__ = ["RUN_KIND", "evaluate"]
