"""Collision screen of a parallel-jaw grasp on what a depth camera saw (no simulator mesh).

The camera's depth image carves free space: a point in front of the first surface its pixel
saw (closer to the camera than the recorded depth) is known to be empty; a point behind it
is cloth or unseen, and a finger must not go there. A grasp passes the screen
(:func:`camera_screen`) when

1. ``'finger penetrates table'``: no corner of the fingers or palm, at the grasp or the
   pre-grasp pose, lies more than ``table_tolerance`` below the table top (the table plane
   is known to the robot);
2. ``'finger collides with cloth on approach'``: no sample of the volumes the fingers and
   palm sweep on the approach (the boxes of
   :func:`~graspsmith.cloth.evaluate.grasp.gripper_volumes`, sampled every ``step``) lies
   behind the surface the camera saw along its pixel's ray. Samples that project onto a
   pixel without cloth (the table, or outside the image) count as free;
3. ``'no cloth between jaws'``: at least one point of the cloud lies in the jaw gap.

These are the rules of the simulator's grasp checker
(:func:`~graspsmith.cloth.evaluate.grasp.check_grasp`) with the camera's view standing in
for the mesh. It cannot see cloth hidden below other cloth and the pixels are coarse (about
1 cm at the default camera), so it misses some collisions. On the 100 held-out towels with a
usable cloud, of the point-cloud GNN's 30 best nodes x 2 closing axes, 97 % of the grasps it
passes are accepted by the checker (88 % of the accepted ones pass), and the first passed
grasp per towel is accepted on 98 of 100 (``benchmarks/cloth_camera_screen.py``,
``docs/results.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspsmith.cloth.evaluate.grasp import (
    REASON_COLLISION,
    REASON_EMPTY,
    REASON_OK,
    REASON_TABLE,
    Box,
    gripper_volumes,
)
from graspsmith.cloth.evaluate.gripper import GraspPose, ParallelJawGripper
from graspsmith.errors import ConfigError

#: Default spacing of the swept-volume samples [m] (under half a pixel at the default camera).
DEFAULT_STEP = 0.004


@dataclass(frozen=True)
class DepthView:
    """A point cloud as its depth image (what :func:`camera_screen` looks up).

    Attributes:
        depth: (H, W) float z-depth of the first cloth hit per pixel [m]; inf = no cloth.
        K: (3, 3) intrinsics [px]; T_world_camera: (4, 4) camera pose.
        points: (N, 3) the cloud, world frame [m].
    """

    depth: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray
    points: np.ndarray

    @staticmethod
    def from_cloud(cloud) -> DepthView:
        """From a :class:`~graspsmith.cloth.camera.PointCloud` (its pixels, depths, camera)."""
        cam = cloud.camera
        img = np.full((cam.height, cam.width), np.inf)
        pix = np.asarray(cloud.pixels, np.int64)
        if len(pix):
            img[pix[:, 1], pix[:, 0]] = np.asarray(cloud.depth, np.float64)
        return DepthView(depth=img, K=cam.intrinsics(), T_world_camera=cam.T_world_camera(),
                         points=np.asarray(cloud.points, np.float64))

    def behind_surface(self, points_world: np.ndarray) -> np.ndarray:
        """(M,) bool: the points (M, 3) lie behind the surface their pixel saw."""
        T = self.T_world_camera
        pc = (np.asarray(points_world, np.float64) - T[:3, 3]) @ T[:3, :3]  # camera frame
        z = pc[:, 2]
        out = np.zeros(len(pc), bool)
        front = z > 1e-9
        u = np.rint(self.K[0, 0] * pc[front, 0] / z[front] + self.K[0, 2]).astype(np.int64)
        v = np.rint(self.K[1, 1] * pc[front, 1] / z[front] + self.K[1, 2]).astype(np.int64)
        H, W = self.depth.shape
        ins = (u >= 0) & (u < W) & (v >= 0) & (v < H)
        idx = np.flatnonzero(front)[ins]
        out[idx] = z[idx] > self.depth[v[ins], u[ins]]
        return out


def box_samples(box: Box, step: float = DEFAULT_STEP) -> np.ndarray:
    """(M, 3) grid samples of a box, its faces included, at most ``step`` apart [m]."""
    if not step > 0:
        raise ConfigError(f"step must be > 0 [m], got {step!r}")
    ax = [np.linspace(box.lo[i], box.hi[i], max(2, int(np.ceil((box.hi[i] - box.lo[i]) / step)) + 1))
          for i in range(3)]
    return np.stack(np.meshgrid(*ax, indexing="ij"), axis=-1).reshape(-1, 3)


def swept_samples(gripper: ParallelJawGripper, step: float = DEFAULT_STEP) -> np.ndarray:
    """(M, 3) samples of the approach's swept volumes in the gripper frame [m]."""
    return np.concatenate([box_samples(b, step) for b in gripper_volumes(gripper).swept])


def camera_screen(view: DepthView, pose: GraspPose, gripper: ParallelJawGripper,
                  table_z: float = 0.0, samples: np.ndarray | None = None) -> str:
    """Screen one grasp on the camera's view (module docstring).

    Args:
        view: the depth view of the cloud.
        pose: gripper pose at the grasp, world frame.
        gripper: the gripper.
        table_z: table top height [m].
        samples: :func:`swept_samples` of ``gripper`` (computed when None).
    Returns:
        ``""`` when the grasp passes, else the ``REASON_*`` string of the first failed rule.
    """
    vol = gripper_volumes(gripper)
    corners = np.concatenate([b.corners() for b in (*vol.fingers, *vol.swept)])
    if (pose.to_world(corners)[:, 2] < table_z - gripper.table_tolerance).any():
        return REASON_TABLE
    s = swept_samples(gripper) if samples is None else samples
    if view.behind_surface(pose.to_world(s)).any():
        return REASON_COLLISION
    if not vol.closing.contains(pose.to_gripper(view.points)).any():
        return REASON_EMPTY
    return REASON_OK


__all__ = ["DEFAULT_STEP", "DepthView", "box_samples", "camera_screen", "swept_samples"]
