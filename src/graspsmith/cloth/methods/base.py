"""What a cloth grasp method is: its input (:class:`Observation`), its answers
(:class:`GraspProposal` for two arms, :class:`SecondGrasp` for the hanging setting) and the
:class:`GraspMethod` protocol.

A method is a frozen dataclass (its settings are its fields) with a ``name`` and

* ``propose(obs) -> GraspProposal``: two grasps for a cloth lying on the table;
* optionally ``propose_second(obs, held) -> SecondGrasp``: arm 1's grasp on a cloth that
  hangs from arm 0 (:class:`HeldGrip`), the competition setting
  (:mod:`graspsmith.cloth.evaluate.hanging`).

Methods are listed in :mod:`graspsmith.cloth.methods.registry`; this module imports none of
them.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, is_dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from graspsmith.cloth.evaluate.gripper import GraspPose, ParallelJawGripper
from graspsmith.cloth.types import ClothState
from graspsmith.errors import ConfigError


@dataclass(frozen=True)
class Observation:
    """What a method may look at for one trial.

    Attributes:
        state: the cloth state (vertices (V, 3) world frame [m]; its asset carries the key
            clusters, which only the oracle reads).
        rng: the trial's randomness (seeded from the run seed and the sample id).
        gripper: the gripper of both arms.
        table_z: table top height [m].
        point_cloud: the sample's recorded depth-camera cloud
            (:class:`~graspsmith.cloth.camera.PointCloud`), or None.
        camera: the sample's :class:`~graspsmith.cloth.camera.DepthCamera`, or None.
    """

    state: ClothState
    rng: np.random.Generator
    gripper: ParallelJawGripper
    table_z: float = 0.0
    point_cloud: Any = None
    camera: Any = None

    def cloud(self):
        """The recorded point cloud, else one rendered from ``camera`` with ``rng``.

        Raises:
            ConfigError: neither a cloud nor a camera.
        """
        if self.point_cloud is not None:
            return self.point_cloud
        if self.camera is None:
            raise ConfigError("this method needs the sample's point cloud or its camera; "
                              "evaluate stored samples (cloth simulate --out)")
        from graspsmith.cloth.camera import render_point_cloud

        return render_point_cloud(self.state.vertices, self.state.asset.faces, self.camera,
                                  self.rng)


@dataclass(frozen=True)
class GraspProposal:
    """Two grasps proposed for one cloth state.

    Attributes:
        poses: the two gripper poses (arm 0, arm 1), world frame.
        target_vertices: (2,) int the cloth vertex each grasp aims at (-1 if none).
        labels: what each grasp aims at (cluster name for the oracle, "visible" for random).
        heat: optional ``(points (N, 3) [m], values (N,))`` the method scored (a GNN's
            per-node graspability), drawn by ``cloth predict --draw``; not stored.
    """

    poses: tuple[GraspPose, GraspPose]
    target_vertices: np.ndarray
    labels: tuple[str, str] = ("", "")
    heat: tuple[np.ndarray, np.ndarray] | None = None

    def to_dict(self) -> dict:
        return {"poses": [p.to_dict() for p in self.poses],
                "target_vertices": [int(i) for i in self.target_vertices],
                "labels": list(self.labels)}


@dataclass(frozen=True)
class HeldGrip:
    """Arm 0 of a hanging trial (:func:`graspsmith.cloth.evaluate.hanging.held_grip`).

    Attributes:
        vertex: the held vertex.
        pose: the gripper pose holding it, world frame.
        captured: (K,) int vertices it pins (sorted; includes ``vertex``).
    """

    vertex: int
    pose: GraspPose
    captured: np.ndarray

    def check(self):
        """The held grip as a (successful) :class:`~graspsmith.cloth.evaluate.grasp.GraspCheck`."""
        from graspsmith.cloth.evaluate.grasp import GraspCheck

        return GraspCheck(True, self.captured, "", np.zeros(0, np.int64),
                          note="held by the first gripper (the hanging sample's held vertex)")


@dataclass(frozen=True)
class SecondGrasp:
    """A method's grasp for arm 1 on a hanging cloth.

    Attributes:
        pose: the gripper pose, world frame.
        target_vertex: the cloth vertex it aims at (-1 if none).
        label: what it aims at (e.g. ``"sharp-point"``, ``"cloud-point"``, a cluster name).
    """

    pose: GraspPose
    target_vertex: int
    label: str


@runtime_checkable
class GraspMethod(Protocol):
    """Anything that proposes two grasps for a cloth state (module docstring)."""

    @property
    def name(self) -> str:
        """Short method name (recorded with every trial)."""
        ...

    def propose(self, obs: Observation) -> GraspProposal:
        """Two grasp poses for ``obs.state``."""
        ...


def has_second_grasp(method: object) -> bool:
    """Whether ``method`` proposes arm 1's grasp on a hanging cloth (``propose_second``)."""
    return callable(getattr(method, "propose_second", None))


#: Field metadata key of :func:`method_settings`: leave the field out while it is None.
OMIT_IF_NONE = "omit_if_none"


def method_settings(method: object) -> dict:
    """A method's settings as plain JSON values: its dataclass fields of type int, float,
    str, bool, None or tuple (as a list); ``{"name": ...}`` for a method that is no
    dataclass. Recorded in an evaluation's ``run.json`` and printed by ``cloth predict``.
    A field declared with ``metadata={OMIT_IF_NONE: True}`` is left out while it is None,
    so a setting added later keeps the reports made before it (their fingerprints) valid."""
    if not is_dataclass(method):
        return {"name": getattr(method, "name", "")}
    d = {f.name: getattr(method, f.name) for f in fields(method)
         if not (f.metadata.get(OMIT_IF_NONE) and getattr(method, f.name) is None)}
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()
            if isinstance(v, (int, float, str, bool, tuple, type(None)))}


def tip_position(p: np.ndarray, depth: float, table_z: float) -> np.ndarray:
    """(3,) fingertip position ``depth`` [m] below ``p`` (3,), never below ``table_z``."""
    q = np.asarray(p, np.float64).copy()
    q[2] = max(q[2] - depth, table_z)
    return q


__all__ = [
    "GraspMethod",
    "GraspProposal",
    "HeldGrip",
    "OMIT_IF_NONE",
    "Observation",
    "SecondGrasp",
    "has_second_grasp",
    "method_settings",
    "tip_position",
]
