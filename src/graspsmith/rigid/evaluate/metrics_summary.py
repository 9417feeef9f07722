"""The evaluator's ``metrics.json`` block from its per-grasp table: the metrics of
:mod:`graspsmith.rigid.evaluate.metrics` overall and per hand / grasp type / object.

JSON-ready: plain ``int``/``float``/``str``, NaN written as ``None``. Every metric is
defined in ``docs/metrics.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from graspsmith.errors import ShapeError
from graspsmith.rigid.evaluate.metrics import (
    SET_KEYS,
    EntropyCfg,
    EntropyResult,
    MetricInputError,
    UniqueCfg,
    as_float_array,
    grasp_entropy,
    penetration_mm,
    unique_grasp_rate,
    unique_representatives,
)

_ALIASES = {"quaternion_wxyz": ("quaternion_wxyz", "quaternion"),
            "joints": ("joints", "joint_values")}
_REQUIRED = ("hand", "grasp_type", "object", "success", "translation", "quaternion_wxyz",
             "joints", "max_penetration_m")


def _columns(table: Mapping[str, Any] | Sequence[Mapping[str, Any]]) -> dict[str, list[Any]]:
    if isinstance(table, Mapping):
        cols = {k: list(v) for k, v in table.items()}
    else:
        records = list(table)
        keys = set().union(*(r.keys() for r in records)) if records else set(_REQUIRED)
        for i, r in enumerate(records):
            if set(r.keys()) != keys:
                raise MetricInputError(f"record {i} has keys {sorted(r.keys())}, "
                                       f"record 0 has {sorted(keys)}")
        cols = {k: [r[k] for r in records] for k in keys}
    for canon, names in _ALIASES.items():
        present = [a for a in names if a in cols]
        if len(present) > 1:
            raise MetricInputError(f"the table has both {present}; give one of them")
        if present and present[0] != canon:
            cols[canon] = cols.pop(present[0])
    missing = [k for k in _REQUIRED if k not in cols]
    if missing:
        raise MetricInputError(f"the per-grasp table lacks {missing}; it has {sorted(cols)}")
    lens = {k: len(v) for k, v in cols.items()}
    if len(set(lens.values())) > 1:
        raise ShapeError(f"table columns differ in length: {lens}")
    return cols


def _nan_to_none(x: float) -> float | None:
    return None if math.isnan(x) else float(x)


def _nanmean(xs: list[float]) -> float:
    xs = [x for x in xs if not math.isnan(x)]
    return float(np.mean(xs)) if xs else float("nan")


@dataclass
class _SetStats:
    n_grasps: int
    n_success: int
    n_unique: int
    entropy: EntropyResult
    penetration_sum_m: float


def _set_stats(cols: dict[str, list[Any]], rows: np.ndarray, joint_limits: Any,
               ucfg: UniqueCfg, ecfg: EntropyCfg) -> _SetStats:
    hand = cols["hand"][int(rows[0])]
    try:
        joints = np.stack([np.asarray(cols["joints"][int(i)], dtype=np.float64).reshape(-1)
                           for i in rows])
    except ValueError as e:
        sizes = sorted({np.asarray(cols["joints"][int(i)]).size for i in rows})
        raise ShapeError(f"joints of hand {hand!r} differ in size: {sizes}") from e
    t = np.stack([np.asarray(cols["translation"][int(i)], dtype=np.float64) for i in rows])
    q = np.stack([np.asarray(cols["quaternion_wxyz"][int(i)], dtype=np.float64) for i in rows])
    success = np.array([cols["success"][int(i)] for i in rows])
    if success.dtype != bool:
        raise ShapeError(f"success must be bool, got dtype {success.dtype}")
    pen = as_float_array("max_penetration_m",
                       [cols["max_penetration_m"][int(i)] for i in rows], 1)
    penetration_mm(pen)  # validates >= 0
    reps = unique_representatives(t, q, joints, success, ucfg)
    ent = grasp_entropy(t, q, joints, joint_limits, success, ecfg)
    return _SetStats(len(rows), int(success.sum()), int(reps.sum()), ent, float(pen.sum()))


def _block(stats: list[_SetStats]) -> dict[str, Any]:
    n = sum(s.n_grasps for s in stats)
    n_succ = sum(s.n_success for s in stats)
    n_uniq = sum(s.n_unique for s in stats)
    with_succ = [s.entropy for s in stats if s.n_success > 0]
    return {
        "n_grasps": n,
        "n_sets": len(stats),
        "n_success": n_succ,
        "success_rate": _nan_to_none(n_succ / n if n else float("nan")),
        "n_unique_success": n_uniq,
        "ugr": _nan_to_none(unique_grasp_rate(n_uniq, n)),
        "entropy": {
            "joint": _nan_to_none(_nanmean([e.joint for e in with_succ])),
            "position": _nan_to_none(_nanmean([e.position for e in with_succ])),
            "orientation": _nan_to_none(_nanmean([e.orientation for e in with_succ])),
            "n_sets": len(with_succ),
        },
        "penetration_mm": _nan_to_none(sum(s.penetration_sum_m for s in stats) / n * 1000.0
                                       if n else float("nan")),
    }


def _json_key(v: Any) -> str:
    return v if isinstance(v, str) else str(v.item() if isinstance(v, np.generic) else v)


def summarize(table: Mapping[str, Any] | Sequence[Mapping[str, Any]],
              group_keys: Sequence[str] = ("hand", "grasp_type", "object"), *,
              joint_limits: Mapping[str, Any] | None = None,
              unique_cfg: UniqueCfg | None = None,
              entropy_cfg: EntropyCfg | None = None) -> dict[str, Any]:
    """The metrics of a per-grasp evaluation table, overall and broken down per group key.

    Args:
        table: either a mapping of equal-length columns or a sequence of records (mappings),
            one per generated grasp, with at least: ``hand``, ``grasp_type``, ``object`` (str),
            ``success`` (bool), ``translation`` (3,) [m], ``quaternion_wxyz`` (4,) (alias
            ``quaternion``), ``joints`` (D_hand,) [rad] (alias ``joint_values``; D may differ
            between hands, so a column is a list of arrays) and ``max_penetration_m`` (float
            >= 0, [m]). Other columns are ignored unless named in ``group_keys``.
        group_keys: columns to break the metrics down by; each gives ``per_<key>``.
        joint_limits: hand name -> (D_hand, 2) joint limits [rad], needed for the joint
            entropy; hands without an entry get ``entropy.joint`` = None.
        unique_cfg: uniqueness tolerances (default :class:`UniqueCfg`).
        entropy_cfg: histogram settings (default :class:`EntropyCfg`).

    Returns:
        ``{"config": {...}, "overall": block, "per_<key>": {value: block}}`` where a block is
        ``n_grasps, n_sets, n_success, success_rate, n_unique_success, ugr,
        entropy {joint, position, orientation, n_sets}, penetration_mm``.

        Uniqueness and entropy are computed within each grasp set (one hand, grasp type and
        object, :data:`SET_KEYS`) restricted to the group's rows; a block sums the sets'
        counts (so UGR = sum of unique successes / sum of generated grasps), takes each
        entropy as the unweighted mean over the sets with at least one success, and D as the
        mean over all the block's grasps. Undefined values (no grasps, no successes, no joint
        limits) are ``None``, so ``json.dumps`` writes them as null.
    """
    ucfg = UniqueCfg() if unique_cfg is None else unique_cfg
    ecfg = EntropyCfg() if entropy_cfg is None else entropy_cfg
    limits = {} if joint_limits is None else dict(joint_limits)
    cols = _columns(table)
    for k in group_keys:
        if k not in cols:
            raise MetricInputError(f"group key {k!r} is not a table column; columns: {sorted(cols)}")
    n = len(cols["hand"])
    set_id = [tuple(cols[k][i] for k in SET_KEYS) for i in range(n)]

    def stats_of(rows: np.ndarray) -> list[_SetStats]:
        by_set: dict[tuple, list[int]] = {}
        for i in rows:
            by_set.setdefault(set_id[int(i)], []).append(int(i))
        return [_set_stats(cols, np.asarray(r), limits.get(s[0]), ucfg, ecfg)
                for s, r in sorted(by_set.items(), key=lambda kv: tuple(map(str, kv[0])))]

    out: dict[str, Any] = {
        "config": {"unique": asdict(ucfg),
                   "entropy": {**asdict(ecfg), "position_range": list(ecfg.position_range)},
                   "set_keys": list(SET_KEYS)},
        "overall": _block(stats_of(np.arange(n))),
    }
    for k in group_keys:
        values = cols[k]
        groups: dict[str, list[int]] = {}
        for i, v in enumerate(values):
            groups.setdefault(_json_key(v), []).append(i)
        out[f"per_{k}"] = {g: _block(stats_of(np.asarray(r))) for g, r in sorted(groups.items())}
    return out

#: Trial outcomes whose six pushes were all simulated (the others have no push to read).
_TESTED_REASONS = ("ok", "slipped")


def reference_rule_success(held: Any, reason: Sequence[str]) -> np.ndarray:
    """Success under the GraspQP reference's own rule, read from our trials.

    The reference's evaluator (``graspqp_isaaclab/agents/eval.py``) runs several trials per
    grasp, each pulling the object along x, y and z in turn; a trial passes when **any one**
    of its pull phases holds, and a grasp counts when at least half of its trials pass. Our
    protocols run one deterministic trial per direction (+x, -x, +y, -y, +z, -z), so the rule
    maps to: **success when any of the six pushes held** (and the trial got to push at all:
    reason ``ok`` or ``slipped``). It is looser than our ``success`` (all six held) and than
    ``success_any_axis`` (one of each axis pair held): strict <= any axis <= reference.

    Args:
        held: (N, 6) bool, held per direction (``DIRECTIONS`` order).
        reason: (N,) the trials' failure reasons.
    Returns:
        (N,) bool.
    Raises:
        ShapeError: ``held`` is not (N, 6) or ``reason`` is not (N,).
    """
    h = np.asarray(held, dtype=bool)
    if h.ndim != 2 or h.shape[1] != 6:
        raise ShapeError(f"held must be (N, 6), got shape {h.shape}")
    if len(reason) != h.shape[0]:
        raise ShapeError(f"reason must be ({h.shape[0]},), got {len(reason)} entries")
    tested = np.array([r in _TESTED_REASONS for r in reason], dtype=bool)
    return tested & h.any(axis=1)


__all__ = ["reference_rule_success", "summarize"]
