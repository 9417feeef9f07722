"""Parallel-jaw gripper model and grasp pose for the dual-arm cloth evaluation.

Gripper frame convention (right-handed, attached to the grasp pose):

* origin: the **grasp centre**, midway between the two fingertips, at the fingertip level;
* ``z``: the **approach** direction (from the gripper body towards the cloth; the fingers
  extend from the origin back along ``-z`` for ``finger_length``);
* ``x``: the **closing** direction (the jaws move towards each other along ``x``);
* ``y = z x x``: along the finger width.

So a top-down grasp has ``z = (0, 0, -1)`` in the world and a horizontal ``x``.
``GraspPose.rotation`` holds the gripper axes as columns: ``R = [x y z]`` maps gripper-frame
coordinates to the world, ``p_world = R p_gripper + position``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from graspsmith import validation as check
from graspsmith.errors import ConfigError, NonFiniteError, ShapeError

_ORTHO_TOL = 1e-6


@dataclass(frozen=True)
class ParallelJawGripper:
    """Geometry of a parallel-jaw gripper (defaults: about a Robotiq 2F-85).

    Attributes:
        max_opening: distance between the inner finger pads when fully open [m].
        finger_length: length of the fingers along the approach axis [m].
        finger_width: extent of the pads along the gripper y axis [m].
        finger_thickness: extent of each finger along the closing axis [m].
        palm_thickness: depth of the palm block behind the fingers along -z [m]; 0 = no palm.
        tip_tolerance: a finger may press on cloth this far up from its tip without counting as
            a collision, and cloth this far beyond the tips is still pinched [m]: a crumpled
            pile is soft, the pads push it down against the table or the layers below. The
            default 1 cm is a judgement; 5 mm roughly halves a random grasp's success rate.
        table_tolerance: how far below the table top a finger may reach before it counts as
            penetrating the table [m].
        pregrasp_distance: the approach starts this far back along -z from the grasp pose [m].
    """

    max_opening: float = 0.085
    finger_length: float = 0.05
    finger_width: float = 0.02
    finger_thickness: float = 0.01
    palm_thickness: float = 0.02
    tip_tolerance: float = 0.01
    table_tolerance: float = 0.001
    pregrasp_distance: float = 0.10

    def __post_init__(self) -> None:
        for name in ("max_opening", "finger_length", "finger_width", "finger_thickness"):
            check.positive(f"ParallelJawGripper.{name} [m]", getattr(self, name))
        for name in ("palm_thickness", "tip_tolerance", "table_tolerance", "pregrasp_distance"):
            check.nonneg(f"ParallelJawGripper.{name} [m]", getattr(self, name))
        if self.tip_tolerance >= self.finger_length:
            raise ConfigError(
                f"tip_tolerance {self.tip_tolerance} must be < finger_length {self.finger_length}"
            )

    def to_dict(self) -> dict:
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}


def _as_rotation(rotation: np.ndarray) -> np.ndarray:
    r = np.asarray(rotation, dtype=np.float64)
    if r.shape != (3, 3):
        raise ShapeError(f"rotation must be (3, 3), got {r.shape}")
    if not np.isfinite(r).all():
        raise NonFiniteError(f"rotation contains NaN or inf: {r.tolist()}")
    err = float(np.abs(r.T @ r - np.eye(3)).max())
    if err > _ORTHO_TOL:
        raise ConfigError(
            f"rotation is not orthonormal (max |R^T R - I| = {err:.3g} > {_ORTHO_TOL}): {r.tolist()}"
        )
    det = float(np.linalg.det(r))
    if det < 0:
        raise ConfigError(f"rotation is a reflection (det = {det:.6f}, must be +1): {r.tolist()}")
    return r


@dataclass(frozen=True)
class GraspPose:
    """A gripper pose in the world frame (see the module docstring for the axes).

    Attributes:
        position: (3,) float grasp centre (between the fingertips), world frame [m].
        rotation: (3, 3) float gripper-to-world rotation, columns = (closing x, width y,
            approach z); must be orthonormal with det +1 (else :class:`ConfigError`).
    """

    position: np.ndarray
    rotation: np.ndarray

    def __post_init__(self) -> None:
        p = np.asarray(self.position, dtype=np.float64).reshape(-1)
        if p.shape != (3,):
            raise ShapeError(f"position must be (3,), got {np.shape(self.position)}")
        if not np.isfinite(p).all():
            raise NonFiniteError(f"position contains NaN or inf: {p.tolist()}")
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "rotation", _as_rotation(self.rotation))

    @property
    def closing(self) -> np.ndarray:
        """(3,) unit closing axis x in the world."""
        return self.rotation[:, 0]

    @property
    def approach(self) -> np.ndarray:
        """(3,) unit approach axis z in the world."""
        return self.rotation[:, 2]

    @classmethod
    def from_axes(cls, position: npt.ArrayLike, approach: npt.ArrayLike, closing: npt.ArrayLike) -> GraspPose:
        """Build a pose from an approach and a (roughly perpendicular) closing direction.

        The closing axis is Gram-Schmidt orthogonalised against the approach.

        Args:
            position: (3,) grasp centre [m].
            approach: (3,) approach direction z (any length).
            closing: (3,) closing direction x, not parallel to ``approach``.
        """
        z = np.asarray(approach, np.float64)
        z = z / np.linalg.norm(z)
        x = np.asarray(closing, np.float64)
        x = x - (x @ z) * z
        nx = np.linalg.norm(x)
        if nx < 1e-9:
            raise ConfigError(f"closing {closing!r} is parallel to approach {approach!r}")
        x = x / nx
        y = np.cross(z, x)
        return cls(position=np.asarray(position, np.float64), rotation=np.stack([x, y, z], axis=1))

    @classmethod
    def top_down(cls, position: npt.ArrayLike, yaw: float) -> GraspPose:
        """Top-down grasp: approach -z (world), closing axis at angle ``yaw`` [rad] from +x."""
        return cls.from_axes(position, np.array([0.0, 0.0, -1.0]),
                             np.array([np.cos(yaw), np.sin(yaw), 0.0]))

    def to_world(self, points_gripper: np.ndarray) -> np.ndarray:
        """(N, 3) gripper-frame points -> (N, 3) world points [m]."""
        return np.asarray(points_gripper, np.float64) @ self.rotation.T + self.position

    def to_gripper(self, points_world: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 3) gripper-frame points [m]."""
        return (np.asarray(points_world, np.float64) - self.position) @ self.rotation

    def to_dict(self) -> dict:
        return {"position": self.position.tolist(), "rotation": self.rotation.tolist()}


def camera_ray_pose(q: npt.ArrayLike, camera_position: npt.ArrayLike, depth: float) -> GraspPose:
    """A grasp at ``q`` (3,) [m, world] approached along the camera ray (from
    ``camera_position`` (3,) [m, world] through ``q``), jaws closing horizontally, the
    fingertips ``depth`` [m] beyond ``q``."""
    q = np.asarray(q, np.float64)
    z = q - np.asarray(camera_position, np.float64)
    z = z / np.linalg.norm(z)
    x = np.cross([0.0, 0.0, 1.0], z)
    if np.linalg.norm(x) < 1e-6:  # looking straight down
        x = np.array([1.0, 0.0, 0.0])
    return GraspPose.from_axes(q + depth * z, z, x)


__all__ = ["GraspPose", "ParallelJawGripper", "camera_ray_pose"]
