"""Read a whole dataset (``graspsmith rigid dataset``) back as one typed table."""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from graspsmith.data.atomic import atomic_path
from graspsmith.data.catalog import Catalog
from graspsmith.data.grasp_io import read_grasp_set
from graspsmith.data.manifest import trust_unverified, verify_tree

#: Scalar columns of :attr:`DatasetTable.records` (besides ``translation``, ``quaternion_wxyz``).
RECORD_DTYPE = np.dtype([
    ("unit", "U160"), ("object", "U256"), ("hand", "U128"), ("grasp_type", "U16"),
    ("grasp_id", np.int64), ("seed", np.int64), ("energy", np.float64),
    ("max_penetration_m", np.float64), ("success", np.int8),
    ("translation", np.float64, (3,)), ("quaternion_wxyz", np.float64, (4,)),
])


@dataclass(frozen=True)
class DatasetTable:
    """Every grasp of a dataset's done units, one row each.

    Attributes:
        records: (N,) structured array of :data:`RECORD_DTYPE`: unit key, object spec, hand,
            grasp type, grasp id (within its unit), unit seed, total energy, deepest
            penetration D [m], ``success`` in MuJoCo (1/0 under the first protocol of the
            unit's evaluation, ``DATASET/evaluations/<unit>``; -1: not evaluated), root ``translation`` (3,) [m] and ``quaternion_wxyz`` (4,) of
            the hand in the object frame.
        joint_values: (N,) object array; row i is the (D_hand,) float64 joint vector [rad or m]
            in the order ``joint_names[records["hand"][i]]``.
        joint_names: hand -> its joint names.
    """

    records: np.ndarray
    joint_values: np.ndarray
    joint_names: dict[str, tuple[str, ...]]

    def __len__(self) -> int:
        return int(self.records.shape[0])

    def filter(self, hand: str | None = None, object: str | None = None,
               grasp_type: str | None = None, success: bool | None = None,
               max_energy: float | None = None) -> DatasetTable:
        """The rows matching every given value (``success``: evaluated and held, or evaluated
        and not held; ``max_energy``: total energy at most this)."""
        m = np.ones(len(self), dtype=bool)
        for name, value in (("hand", hand), ("object", object), ("grasp_type", grasp_type)):
            if value is not None:
                m &= self.records[name] == value
        if success is not None:
            m &= self.records["success"] == int(success)
        if max_energy is not None:
            m &= self.records["energy"] <= max_energy
        hands = set(self.records["hand"][m].tolist())
        return DatasetTable(self.records[m], self.joint_values[m],
                            {h: n for h, n in self.joint_names.items() if h in hands})

    def to_torch(self, n_points: int = 1024, scale: float = 1.0, seed: int = 0,
                 resample: bool = False):  # -> GraspCloudDataset
        """A PyTorch ``Dataset`` of (object point cloud, grasp) pairs
        (:class:`graspsmith.data.torch_dataset.GraspCloudDataset`)."""
        from graspsmith.data.torch_dataset import GraspCloudDataset

        return GraspCloudDataset(self, n_points=n_points, scale=scale, seed=seed, resample=resample)

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write a flat CSV (one row per grasp; joint names and values space-separated)."""
        out = Path(path)
        with atomic_path(out) as tmp, open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["unit", "object", "hand", "grasp_type", "grasp_id", "seed", "energy",
                        "max_penetration_m", "success", "tx", "ty", "tz", "qw", "qx", "qy", "qz",
                        "joint_names", "joint_values"])
            for r, q in zip(self.records, self.joint_values, strict=True):
                w.writerow([r["unit"], r["object"], r["hand"], r["grasp_type"], int(r["grasp_id"]),
                            int(r["seed"]), repr(float(r["energy"])), repr(float(r["max_penetration_m"])),
                            int(r["success"]),
                            *(repr(float(v)) for v in r["translation"]),
                            *(repr(float(v)) for v in r["quaternion_wxyz"]),
                            " ".join(self.joint_names[str(r["hand"])]),
                            " ".join(repr(float(v)) for v in q)])
        return out

    def to_parquet(self, path: str | os.PathLike) -> Path:
        """Write a flat Parquet table for pandas/polars (one row per grasp): the scalar
        columns, ``tx..tz`` [m], ``qw..qz``, ``joint_names`` (list of str) and
        ``joint_values`` (list of float64, [rad or m]). Needs ``pyarrow`` (the ``[cluster]``
        extra). Written atomically."""
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError as exc:
            from graspsmith.errors import DependencyMissingError

            raise DependencyMissingError("Parquet export needs pyarrow: pip install 'graspsmith[cluster]'") from exc
        r = self.records
        cols = {name: r[name] for name in ("unit", "object", "hand", "grasp_type", "grasp_id", "seed",
                                           "energy", "max_penetration_m", "success")}
        for i, k in enumerate(("tx", "ty", "tz")):
            cols[k] = r["translation"][:, i]
        for i, k in enumerate(("qw", "qx", "qy", "qz")):
            cols[k] = r["quaternion_wxyz"][:, i]
        table = pa.table({
            **{k: pa.array(v.tolist() if v.dtype.kind == "U" else v) for k, v in cols.items()},
            "joint_names": pa.array([list(self.joint_names[str(h)]) for h in r["hand"]],
                                    type=pa.list_(pa.string())),
            "joint_values": pa.array([np.asarray(q, dtype=np.float64).tolist() for q in self.joint_values],
                                     type=pa.list_(pa.float64())),
        })
        out = Path(path)
        with atomic_path(out) as tmp:
            pq.write_table(table, tmp)
        return out


EVALUATIONS_DIR = "evaluations"


def _unit_success(table: Path, grasp_ids: np.ndarray) -> np.ndarray:
    """Per-grasp success (first protocol) from a unit's ``per_grasp.csv``; -1 where absent."""
    out = np.full(len(grasp_ids), -1, dtype=np.int8)
    if not table.is_file():
        return out
    with open(table, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return out
    first = rows[0]["protocol"]
    by_id = {int(r["grasp_id"]): int(r["success"]) for r in rows if r["protocol"] == first}
    for i, g in enumerate(grasp_ids):
        out[i] = by_id.get(int(g), -1)
    return out


def open_dataset(path: str | os.PathLike) -> DatasetTable:
    """Load every done unit of the dataset at ``path``.

    Every file is checked against its manifest first (the dataset's own, then each unit's
    run directory and evaluation report, :func:`graspsmith.data.manifest.verify_tree`), and
    every grasp file against its sidecar; ``--trust-unverified`` skips these checks.

    Raises:
        StoreError: not a dataset, or a unit's grasp file is missing or damaged
            (:class:`~graspsmith.errors.IntegrityError`: a file differs from its manifest).
    """
    root = Path(path)
    with Catalog.open(root) as cat:
        units = cat.units("done")
    verify_tree(root, nested=False)
    parts: list[np.ndarray] = []
    joints: list[np.ndarray] = []
    names: dict[str, tuple[str, ...]] = {}
    for u in units:
        verify_tree(root / u.run_dir)
        if (root / EVALUATIONS_DIR / u.key).is_dir():
            verify_tree(root / EVALUATIONS_DIR / u.key)
        gs = read_grasp_set(root / u.run_dir / "grasps.h5", require_checksum=not trust_unverified())
        n = gs.n_grasps
        rec = np.zeros(n, dtype=RECORD_DTYPE)
        rec["unit"], rec["object"], rec["hand"], rec["grasp_type"] = u.key, u.object, u.hand, u.grasp_type
        rec["grasp_id"], rec["seed"] = gs.grasp_ids, u.seed
        rec["energy"] = gs.energies["total"]
        rec["max_penetration_m"] = np.nan if gs.max_penetration is None else gs.max_penetration
        rec["success"] = _unit_success(root / EVALUATIONS_DIR / u.key / "per_grasp.csv", gs.grasp_ids)
        rec["translation"], rec["quaternion_wxyz"] = gs.translation, gs.quaternion_wxyz
        parts.append(rec)
        jv = np.empty(n, dtype=object)
        for i in range(n):
            jv[i] = np.asarray(gs.joint_values[i], dtype=np.float64)
        joints.append(jv)
        names[u.hand] = tuple(gs.joint_names)
    records = np.concatenate(parts) if parts else np.zeros(0, dtype=RECORD_DTYPE)
    jvals = np.concatenate(joints) if joints else np.empty(0, dtype=object)
    return DatasetTable(records, jvals, names)


__all__ = ["RECORD_DTYPE", "DatasetTable", "open_dataset"]
