"""A PyTorch ``Dataset`` over a dataset table: (object point cloud, grasp) pairs for learning.

:meth:`graspsmith.data.dataset.DatasetTable.to_torch` builds it; this module depends only
on what a table holds (:class:`GraspTable`), not on :mod:`graspsmith.data.dataset`, so the
two do not import each other.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import torch
from torch.utils.data import Dataset

from graspsmith.errors import ConfigError


class GraspTable(Protocol):
    """What :class:`GraspCloudDataset` reads of a table
    (:class:`~graspsmith.data.dataset.DatasetTable` is one)."""

    @property
    def records(self) -> np.ndarray:
        """(N,) structured rows with ``object``, ``hand``, ``grasp_type``, ``translation``,
        ``quaternion_wxyz``, ``energy``."""

    @property
    def joint_values(self) -> np.ndarray:
        """(N,) object array of (D_hand,) float joint vectors [rad or m]."""

    def __len__(self) -> int: ...


class GraspCloudDataset(Dataset):
    """Item i of ``table`` as ``(points, grasp)``.

    ``points`` is a (P, 3) float32 tensor [m] sampled uniformly (by area) from the surface of
    the grasp's object mesh, in the object frame the grasp is expressed in (the mesh exactly
    as synthesis loaded it: repaired, scaled by ``scale``). The sample is a fixed function of
    ``(seed, i)``, so an epoch is reproducible; with ``resample=True`` it also depends on how
    often item i was drawn (fresh points each epoch, still reproducible in a fixed order).
    ``grasp`` is a dict of float32 tensors ``translation`` (3,) [m], ``quaternion_wxyz`` (4,)
    and ``joints`` (D_hand,) [rad or m, the order of ``table.joint_names[hand]``], plus
    ``hand``, ``object``, ``grasp_type`` (str) and ``energy`` (float). Joint vectors of
    different hands differ in length: filter the table to one hand (``table.filter(hand=...)``)
    to batch with the default ``collate_fn``.

    Each object's mesh is loaded once per process (lazily, so the dataset pickles cheaply to
    ``DataLoader`` workers).

    Args:
        table: from :func:`graspsmith.data.open_dataset` (filtered or not).
        n_points: P, points per cloud.
        scale: the object scale the dataset was generated with (``--scale`` of the synthesis
            configuration; 1 by default).
        seed: base seed of the point sampling.
        resample: draw a new cloud each time an item is read.
    """

    def __init__(self, table: GraspTable, n_points: int = 1024, scale: float = 1.0,
                 seed: int = 0, resample: bool = False) -> None:
        if n_points < 1:
            raise ConfigError(f"n_points must be >= 1, got {n_points}")
        self.table = table
        self.n_points = n_points
        self.scale = scale
        self.seed = seed
        self.resample = resample
        self._meshes: dict[str, object] = {}
        self._draws: dict[int, int] = {}

    def __len__(self) -> int:
        return len(self.table)

    def mesh(self, spec: str):  # -> trimesh.Trimesh
        """The object's mesh as synthesis saw it (cached)."""
        if spec not in self._meshes:
            from graspsmith.objects.object_model import load_object

            self._meshes[spec] = load_object(spec, scale=self.scale).mesh
        return self._meshes[spec]

    def points(self, i: int) -> torch.Tensor:
        """The (P, 3) point cloud of item ``i``."""
        import trimesh

        draw = 0
        if self.resample:
            draw = self._draws.get(i, 0)
            self._draws[i] = draw + 1
        rng = np.random.default_rng([self.seed, i, draw])
        mesh = self.mesh(str(self.table.records["object"][i]))
        pts, _ = trimesh.sample.sample_surface(mesh, self.n_points, seed=rng)
        return torch.as_tensor(np.asarray(pts), dtype=torch.float32)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, dict]:
        if not -len(self) <= i < len(self):
            raise IndexError(f"index {i} out of range for {len(self)} grasps")
        i = int(i) % len(self)
        r = self.table.records[i]
        grasp = {
            "translation": torch.tensor(r["translation"], dtype=torch.float32),
            "quaternion_wxyz": torch.tensor(r["quaternion_wxyz"], dtype=torch.float32),
            "joints": torch.tensor(self.table.joint_values[i], dtype=torch.float32),
            "hand": str(r["hand"]), "object": str(r["object"]), "grasp_type": str(r["grasp_type"]),
            "energy": float(r["energy"]),
        }
        return self.points(i), grasp


__all__ = ["GraspCloudDataset", "GraspTable"]
