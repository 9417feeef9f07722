"""Projected cost of a benchmark grid, from the per-grasp cost measured on the small grid.

The small grid's units record their compute time (``catalog.sqlite``: synthesis and
evaluation in one Ray task, one process on one core). A dataset of other step counts is
projected by scaling each hand's measured core-seconds per grasp by ``(steps + refine) /
(measured steps + refine)``: the MALA* steps and the 300 refinement steps scale, the
evaluation and the per-unit start-up do not, so this is an upper bound. Without a measurement
the projection falls back to ``docs/benchmarks.md``'s ~4 core-seconds per Shadow grasp at
7000 steps (an upper bound for the hands with fewer joints), scaled the same way, plus the
Ray overhead of up to ~10 s per unit measured there.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from graspsmith.scale.benchmark.grids import DatasetRun, steps_of

#: ``docs/benchmarks.md``: core-seconds per Shadow grasp (synthesis at 7000 steps + refinement).
FALLBACK_SECONDS_PER_GRASP = 4.0
FALLBACK_STEPS = 7000
#: Refinement steps of every grid (the ``rigid dataset`` default).
REFINE_STEPS = 300
#: ``docs/benchmarks.md``: Ray overhead per unit, upper bound [s].
RAY_SECONDS_PER_UNIT = 10.0


@dataclass(frozen=True)
class Projection:
    """Projected cost of one dataset run.

    Attributes:
        name: the dataset.
        n_grasps: grasps it generates.
        n_units: its work units.
        core_seconds: projected compute [core-s], Ray overhead included.
        basis: where the per-grasp cost came from (one line).
    """

    name: str
    n_grasps: int
    n_units: int
    core_seconds: float
    basis: str

    def wall_hours(self, cores: int) -> float:
        """Wall time on ``cores`` cores, one unit per core (so at most ``n_units`` busy),
        perfectly packed [h]."""
        return self.core_seconds / max(1, min(cores, self.n_units)) / 3600.0


def project(run: DatasetRun, measured: Mapping[str, float], measured_steps: int | None,
            repo: str | Path = ".") -> Projection:
    """Project ``run``'s cost.

    Args:
        run: the dataset run.
        measured: hand -> core-seconds per generated grasp measured at ``measured_steps``
            (may be empty: then the fallback).
        measured_steps: MALA steps of the measurement.
        repo: the repository root (the object lists' paths are relative to it).
    """
    from graspsmith.scale.benchmark.grids import read_object_list

    steps = steps_of(run)
    hands = (run.arg("--hands") or "").split(",")
    types = (run.arg("--grasp-types") or "power").split(",")
    per_obj = int(run.arg("--grasps-per-object") or 32)
    per_unit = int(run.arg("--grasps-per-unit") or 32)
    objects = Path(repo) / (run.arg("--objects") or "")
    n_obj = len(read_object_list(objects)) if objects.is_file() else 0
    n_units = n_obj * len(hands) * len(types) * -(-per_obj // per_unit)
    if measured and measured_steps:
        scale = (steps + REFINE_STEPS) / (measured_steps + REFINE_STEPS)
        mean = sum(measured.values()) / len(measured)
        per_hand = {h: measured.get(h, mean) * scale for h in hands}
        basis = (f"measured on the small grid at {measured_steps} steps, x {scale:.2f} for {steps} steps"
                 + ("" if all(h in measured for h in hands) else "; unmeasured hands at the measured mean"))
        overhead = 0.0  # the measured unit seconds include each unit's start-up
    else:
        scale = (steps + REFINE_STEPS) / (FALLBACK_STEPS + REFINE_STEPS)
        per_hand = {h: FALLBACK_SECONDS_PER_GRASP * scale for h in hands}
        basis = (f"docs/benchmarks.md: {FALLBACK_SECONDS_PER_GRASP} core-s per Shadow grasp at "
                 f"{FALLBACK_STEPS} steps, x {scale:.2f}, + {RAY_SECONDS_PER_UNIT:.0f} s Ray overhead per unit")
        overhead = RAY_SECONDS_PER_UNIT * n_units
    n_per_hand = n_obj * len(types) * per_obj
    core_s = sum(n_per_hand * per_hand[h] for h in hands) + overhead
    return Projection(run.name, n_per_hand * len(hands), n_units, core_s, basis)


def hms(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}"


__all__ = ["FALLBACK_SECONDS_PER_GRASP", "RAY_SECONDS_PER_UNIT", "Projection", "hms", "project"]
