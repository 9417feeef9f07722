"""Read a benchmark dataset back: every unit's catalog row and its per-grasp trial results.

A unit counts as **evaluated** when its report ``DATASET/evaluations/<key>/metrics.json`` is
complete; its rows are read from the report's ``trials/<run>__<protocol>.json`` (the per-grasp
results with the grasp's pose and joints, which ``per_grasp.csv`` lacks). Units recorded
``failed`` are kept with their error (the tables count and list them); units still pending,
or done but not yet evaluated, are counted as pending. Reading never writes: a dataset that
another process is still computing can be read as it stands.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from graspsmith.data.catalog import Catalog
from graspsmith.data.dataset import EVALUATIONS_DIR
from graspsmith.errors import StoreError


@dataclass(frozen=True)
class UnitData:
    """One work unit of a dataset.

    Attributes:
        key, object, hand, grasp_type, chunk: the unit (catalog row).
        status: ``evaluated``, ``failed`` or ``pending`` (not done, or done and not evaluated).
        error: the failure's one-line reason (``failed`` only).
        seconds: the unit's recorded compute time [s] (synthesis + evaluation in its Ray
            task, one process on one core), None when not recorded.
        n_grasps: grasps generated (None unless done).
        rows: protocol -> the per-grasp trial rows, in grasp-id order (evaluated units).
    """

    key: str
    object: str
    hand: str
    grasp_type: str
    chunk: int
    status: str
    error: str | None = None
    seconds: float | None = None
    n_grasps: int | None = None
    rows: dict[str, list[dict]] = field(default_factory=dict)


@dataclass(frozen=True)
class DatasetData:
    """A dataset as read by :func:`read_dataset`.

    Attributes:
        name: the dataset's directory name.
        path: its directory.
        units: every unit, in catalog order.
        config: ``run.json``'s configuration (the :class:`~graspsmith.scale.dataset_cfg.DatasetCfg`).
    """

    name: str
    path: Path
    units: tuple[UnitData, ...]
    config: dict

    def with_status(self, status: str) -> list[UnitData]:
        return [u for u in self.units if u.status == status]

    @property
    def complete(self) -> bool:
        """Every unit evaluated or failed (nothing pending)."""
        return not self.with_status("pending")

    def protocols(self) -> list[str]:
        return [p["name"] for p in self.config.get("evaluation", {}).get("protocols", [])]


def _unit_rows(report: Path) -> dict[str, list[dict]] | None:
    """protocol -> rows of a complete report (None when the report is not complete)."""
    marker = report / "metrics.json"
    if not marker.is_file():
        return None
    metrics = json.loads(marker.read_text())
    if not metrics.get("complete"):
        return None
    out: dict[str, list[dict]] = {}
    for proto in metrics["protocols"]:
        rows: list[dict] = []
        for run in metrics["runs"]:
            doc = json.loads((report / "trials" / f"{run['key']}__{proto}.json").read_text())
            rows += doc["rows"]
        out[proto] = sorted(rows, key=lambda r: int(r["grasp_id"]))
    return out


def read_dataset(path: str | os.PathLike, name: str | None = None) -> DatasetData:
    """Read the dataset at ``path`` (catalog, run configuration, evaluated units' rows).

    Raises:
        StoreError: ``path`` is not a dataset (no catalog or no ``run.json``).
    """
    root = Path(path)
    run_json = root / "run.json"
    if not run_json.is_file():
        raise StoreError(f"{str(root)!r} is not a graspsmith dataset: no run.json")
    config = json.loads(run_json.read_text())["config"]
    with Catalog.open(root) as cat:
        rows = cat.units()
    units = []
    for r in rows:
        common: dict[str, Any] = {"key": r.key, "object": r.object, "hand": r.hand,
                                  "grasp_type": r.grasp_type, "chunk": r.chunk, "seconds": r.seconds,
                                  "n_grasps": r.n_grasps}
        if r.status == "failed":
            units.append(UnitData(status="failed", error=r.error, **common))
            continue
        got = _unit_rows(root / EVALUATIONS_DIR / r.key) if r.status == "done" else None
        if got is None:
            units.append(UnitData(status="pending", **common))
        else:
            units.append(UnitData(status="evaluated", rows=got, **common))
    return DatasetData(name or root.name, root, tuple(units), config)


_LIMITS: dict[tuple[str, str], np.ndarray] = {}


def joint_limits(dataset: DatasetData) -> dict[str, np.ndarray]:
    """hand -> (D, 2) joint limits [rad or m] of the evaluated units' hands (float64, from
    each hand's spec stored in its first unit's run directory, as ``rigid evaluate`` does)."""
    import torch

    from graspsmith.data.catalog import UNITS_DIR
    from graspsmith.hands import hand_from_spec
    from graspsmith.rigid.run_hand import run_hand_spec
    from graspsmith.tensor_cfg import TensorCfg

    out: dict[str, np.ndarray] = {}
    for u in dataset.with_status("evaluated"):
        rows = next((r for r in u.rows.values() if r), None)
        name = u.hand if rows is None else str(rows[0]["hand"])  # the grasps' hand name
        if name in out:
            continue
        spec = run_hand_spec(dataset.path / UNITS_DIR / u.key, name)
        cache_key = (name, str(spec.yaml_path))
        if cache_key not in _LIMITS:
            h = hand_from_spec(spec, tensor_cfg=TensorCfg(dtype=torch.float64))
            _LIMITS[cache_key] = np.stack([h.lower.double().numpy(), h.upper.double().numpy()], axis=1)
        out[name] = _LIMITS[cache_key]
    return out


__all__ = ["DatasetData", "UnitData", "joint_limits", "read_dataset"]
