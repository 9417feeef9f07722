"""Aggregate metrics of a cloth evaluation (what ``metrics.json`` holds).

Definitions (over the **counted trials**: those with ``status == "ok"`` and those whose
lift-and-stretch failed in the simulator, :func:`sim_failed`; the others are only counted):

* a trial whose stretch failed in the simulator (Blender's cloth exploded, or diverged)
  counts as a failed trial: its grasps as the checker judged them, its coverage that of
  the cloth as it lay (``coverage_before``), not stretched. ``n_sim_failed`` counts them,
  ``trial_failure_reasons`` by reason (``"sim_exploded"``, ``"sim_failed"``), and
  ``without_sim_failed`` repeats the main numbers with them left out (the reading before
  they were counted);

* ``grasp_success_rate``: successful grasps / attempted grasps (two per trial on the table;
  one in the hanging setting, where arm 0 holds the cloth from the start and only arm 1's
  grasp is attempted, :mod:`.hanging`);
* ``both_grasps_success_rate``: trials where both arms' grasps succeeded / trials;
* ``target_capture_rate``: attempted grasps whose captured vertices include the method's
  target vertex / attempted grasps (the thesis's stricter reading of grasp success);
* ``coverage_*``: statistics of the per-trial coverage (after the stretch when both grasps
  succeeded, else of the unstretched state, see :mod:`.runner`);
* ``coverage_stretched_mean``: mean coverage over the stretched trials only;
* ``coverage_before_mean``: mean coverage of the input states (on the table; a hanging
  cloth on its best-fit vertical plane).

The same block is repeated per cloth type under ``per_cloth_type`` and per setting
(``"table"``, ``"hanging"``) under ``per_setting``.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import replace

import numpy as np


def _stats(values: Sequence[float], prefix: str) -> dict:
    a = np.asarray([v for v in values if v is not None], dtype=np.float64)
    if len(a) == 0:
        return {f"{prefix}_mean": None, f"{prefix}_median": None, f"{prefix}_std": None,
                f"{prefix}_min": None, f"{prefix}_max": None}
    return {f"{prefix}_mean": float(a.mean()), f"{prefix}_median": float(np.median(a)),
            f"{prefix}_std": float(a.std()), f"{prefix}_min": float(a.min()),
            f"{prefix}_max": float(a.max())}


def attempted_arms(r, values: Sequence) -> list:
    """The per-arm entries of the grasps a trial attempted (arm 1 only when hanging: arm 0
    holds the cloth from the start)."""
    return list(values[1:]) if getattr(r, "setting", "table") == "hanging" else list(values)


#: ``trial_failure_reasons`` of a stretch that exploded / otherwise failed in the simulator.
REASON_SIM_EXPLODED = "sim_exploded"
REASON_SIM_FAILED = "sim_failed"


def sim_failed(r) -> bool:
    """Whether a record is a trial whose lift-and-stretch ran and failed in the simulator
    (``status == "sim_error"`` with both grasps judged, so ``coverage_before`` is known)."""
    return r.status == "sim_error" and bool(r.grasp_success) and r.coverage_before is not None


def sim_failure_reason(r) -> str:
    """:data:`REASON_SIM_EXPLODED` when the engine said the cloth exploded, else
    :data:`REASON_SIM_FAILED`."""
    return REASON_SIM_EXPLODED if str(r.reason).startswith("exploded") else REASON_SIM_FAILED


def _counted(records: Sequence) -> list:
    """The counted trials: ``ok`` ones as they are, sim-failed ones as failed trials (module
    docstring)."""
    return [r if r.status == "ok" else replace(r, status="ok", coverage=r.coverage_before,
                                                 stretched=False)
            for r in records if r.status == "ok" or sim_failed(r)]


def _block(records: Sequence) -> dict:
    ok = _counted(records)
    failed = [r for r in records if sim_failed(r)]
    plain = [r for r in records if r.status == "ok"]
    arms = [s for r in ok for s in attempted_arms(r, r.grasp_success)]
    both = [all(r.grasp_success) for r in ok if r.grasp_success]
    tgt = [t for r in ok for t in attempted_arms(r, r.target_captured)]
    stretched = [r.coverage for r in ok if r.stretched]
    reasons = Counter(x for r in ok for x in attempted_arms(r, r.grasp_reasons) if x)
    out = {
        "n_trials": len(ok),
        "n_records": len(records),
        "n_sample_errors": sum(r.status == "sample_error" for r in records),
        "n_sim_errors": sum(r.status == "sim_error" for r in records),
        "n_sim_failed": len(failed),
        "trial_failure_reasons": dict(sorted(Counter(sim_failure_reason(r) for r in failed).items())),
        "n_errors": sum(r.status == "error" for r in records),
        "grasp_success_rate": float(np.mean(arms)) if arms else None,
        "both_grasps_success_rate": float(np.mean(both)) if both else None,
        "target_capture_rate": float(np.mean(tgt)) if tgt else None,
        "n_stretched": len(stretched),
        "grasp_failure_reasons": dict(sorted(reasons.items())),
        "coverage_stretched_mean": float(np.mean(stretched)) if stretched else None,
        "seconds_per_trial_mean": float(np.mean([r.wall_time for r in ok])) if ok else None,
    }
    out.update(_stats([r.coverage for r in ok], "coverage"))
    out["coverage_before_mean"] = _stats([r.coverage_before for r in ok], "c")["c_mean"]
    arms_plain = [s for r in plain for s in attempted_arms(r, r.grasp_success)]
    out["without_sim_failed"] = {
        "n_trials": len(plain),
        "grasp_success_rate": float(np.mean(arms_plain)) if arms_plain else None,
        **{k: v for k, v in _stats([r.coverage for r in plain], "coverage").items()
           if k in ("coverage_mean", "coverage_median")},
    }
    return out


def compute_metrics(records: Sequence) -> dict:
    """Metrics of a list of :class:`~.records.TrialRecord` (module docstring).

    Returns:
        dict with the overall block, ``per_cloth_type: {type: block}`` and
        ``per_setting: {setting: block}``.
    """
    out = _block(records)
    types = sorted({r.cloth_type for r in records if r.cloth_type})
    out["per_cloth_type"] = {t: _block([r for r in records if r.cloth_type == t]) for t in types}
    settings = sorted({getattr(r, "setting", "table") for r in records if r.status != "sample_error"})
    out["per_setting"] = {s: _block([r for r in records if getattr(r, "setting", "table") == s])
                          for s in settings}
    return out


__all__ = ["REASON_SIM_EXPLODED", "REASON_SIM_FAILED", "attempted_arms", "compute_metrics", "sim_failed",
           "sim_failure_reason"]
