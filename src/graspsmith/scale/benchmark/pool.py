"""Pooled metrics of benchmark units under each reading of success.

A **reading** is a protocol and a success rule:

* ``graspqp``: the ``graspqp`` protocol, success = all six pushes held (ours, strict);
* ``dexgraspbench``: the ``dexgraspbench`` protocol, all six held;
* ``reference``: the ``graspqp`` protocol's trials read with the GraspQP reference's own rule
  (:func:`graspsmith.rigid.evaluate.metrics_summary.reference_rule_success`: any push held).

Every pooled number comes from :func:`graspsmith.rigid.evaluate.metrics_summary.summarize`
on the units' per-grasp rows, so it is defined as in ``docs/metrics.md``: success and UGR are
pooled counts over every generated grasp of the group (each rate with its Wilson interval),
H is the unweighted mean of the per-set joint entropies over the sets with a success, and D
the mean per-grasp maximum penetration [mm].
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from graspsmith.errors import ConfigError
from graspsmith.rigid.evaluate.metrics_summary import reference_rule_success, summarize
from graspsmith.scale.benchmark.collect import UnitData
from graspsmith.stats import wilson_interval

#: reading -> (protocol whose trials it reads, rule).
READINGS: dict[str, tuple[str, str]] = {
    "graspqp": ("graspqp", "strict"),
    "dexgraspbench": ("dexgraspbench", "strict"),
    "reference": ("graspqp", "reference"),
}


@dataclass(frozen=True)
class Pooled:
    """The metrics of a group of units under one reading.

    Attributes:
        n_grasps: generated grasps of the group's evaluated units.
        n_success: successful ones.
        n_unique: unique successful ones (summed over the sets).
        n_sets: grasp sets (hand x grasp type x object) in the group.
        n_sets_success: sets with at least one success (the objects with >= 1 success when
            the group is one hand and one grasp type).
        entropy: H, the mean joint entropy over the sets with a success [nats] (None: none).
        penetration_mm: D, mean per-grasp maximum penetration [mm] (None: no grasp).
    """

    n_grasps: int
    n_success: int
    n_unique: int
    n_sets: int
    n_sets_success: int
    entropy: float | None
    penetration_mm: float | None

    @property
    def success_rate(self) -> float | None:
        return self.n_success / self.n_grasps if self.n_grasps else None

    @property
    def ugr(self) -> float | None:
        return self.n_unique / self.n_grasps if self.n_grasps else None

    def success_interval(self) -> tuple[float, float] | None:
        return wilson_interval(self.n_success, self.n_grasps) if self.n_grasps else None

    def ugr_interval(self) -> tuple[float, float] | None:
        return wilson_interval(self.n_unique, self.n_grasps) if self.n_grasps else None


EMPTY = Pooled(0, 0, 0, 0, 0, None, None)


def reading_rows(units: Sequence[UnitData], reading: str) -> list[dict]:
    """The rows of ``units`` under ``reading``, each with ``success`` set by its rule.

    Raises:
        ConfigError: an unknown reading.
    """
    if reading not in READINGS:
        raise ConfigError(f"reading must be one of {sorted(READINGS)}, got {reading!r}")
    proto, rule = READINGS[reading]
    rows = [r for u in units for r in u.rows.get(proto, [])]
    if rule == "reference" and rows:
        ok = reference_rule_success([r["held"] for r in rows], [r["reason"] for r in rows])
        rows = [{**r, "success": bool(s)} for r, s in zip(rows, ok, strict=True)]
    return rows


def summarize_rows(rows: Sequence[dict], joint_limits: Mapping[str, np.ndarray]) -> Pooled:
    """:class:`Pooled` of per-grasp trial rows (``trials/*.json`` rows; one reading)."""
    if not rows:
        return EMPTY
    table = {
        "hand": [r["hand"] for r in rows], "grasp_type": [r["grasp_type"] for r in rows],
        "object": [r["object"] for r in rows],
        "success": np.array([bool(r["success"]) for r in rows], dtype=bool),
        "translation": np.array([r["translation"] for r in rows], dtype=np.float64).reshape(-1, 3),
        "quaternion_wxyz": np.array([r["quaternion_wxyz"] for r in rows], dtype=np.float64).reshape(-1, 4),
        "joints": [np.asarray(r["joint_values"], dtype=np.float64) for r in rows],
        "max_penetration_m": np.array([r["max_penetration_m"] for r in rows], dtype=np.float64),
    }
    block = summarize(table, group_keys=(), joint_limits=joint_limits)["overall"]
    sets: dict[tuple, bool] = {}
    for r in rows:
        key = (r["hand"], r["grasp_type"], r["object"])
        sets[key] = sets.get(key, False) or bool(r["success"])
    return Pooled(block["n_grasps"], block["n_success"], block["n_unique_success"], len(sets),
                  sum(sets.values()), block["entropy"]["joint"], block["penetration_mm"])


def pooled(units: Sequence[UnitData], reading: str, joint_limits: Mapping[str, np.ndarray]) -> Pooled:
    """:class:`Pooled` of the evaluated ``units`` under ``reading``."""
    return summarize_rows(reading_rows([u for u in units if u.status == "evaluated"], reading), joint_limits)


def set_entropies(units: Sequence[UnitData], reading: str,
                  joint_limits: Mapping[str, np.ndarray]) -> list[float]:
    """The joint entropy H of each evaluated unit with a success (one set per unit) [nats]."""
    out = []
    for u in units:
        if u.status != "evaluated":
            continue
        p = summarize_rows(reading_rows([u], reading), joint_limits)
        if p.entropy is not None and p.n_success:
            out.append(p.entropy)
    return out


def seed_curve(units: Sequence[UnitData], prefixes: Sequence[int], joint_limits: Mapping[str, np.ndarray],
               reading: str = "graspqp") -> dict[str, dict[int, int | None]]:
    """Unique successes of each grasp set's first N seeds, for each N of ``prefixes``.

    The units of one set (object, hand, grasp type) are its seed chunks; their grasps in
    (chunk, grasp id) order are the set's seeds in the order ``rigid dataset`` seeded them, so
    a prefix of N is exactly a run of N seeds. A set whose chunks are not all evaluated yet
    gives None for a prefix beyond what is evaluated.

    Returns:
        ``"<object> | <hand>"`` -> {N: unique successful grasps among the first N, or None}.
    """
    by_set: dict[str, list[UnitData]] = {}
    for u in units:
        by_set.setdefault(f"{u.object} | {u.hand} | {u.grasp_type}", []).append(u)
    out: dict[str, dict[int, int | None]] = {}
    for key, members in sorted(by_set.items()):
        members = sorted(members, key=lambda u: u.chunk)
        rows: list[dict] = []
        for u in members:  # the contiguous evaluated chunks from the first
            if u.status != "evaluated":
                break
            rows += reading_rows([u], reading)
        out[key] = {n: (summarize_rows(rows[:n], joint_limits).n_unique if len(rows) >= n else None)
                    for n in prefixes}
    return out


__all__ = ["EMPTY", "READINGS", "Pooled", "pooled", "reading_rows", "seed_curve", "set_entropies",
           "summarize_rows"]
