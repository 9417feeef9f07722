"""The competition setting: a cloth held up by one gripper, the method picks the second grasp.

A hanging sample (``cloth simulate --state hanging``) records in its state info the vertex
the first gripper holds (``info["held_vertex"]``) and its height (``info["height"]`` [m];
the simulator held that one vertex still at ``(0, 0, height)``). A trial in this setting
(:func:`~graspsmith.cloth.evaluate.trial.run_trial`):

1. **Arm 0 holds the held vertex** (:func:`held_grip`): a gripper pose at that vertex, its
   fingertips ``depth`` below it, approaching from above, the jaws closing across the hanging
   sheet (along the horizontal direction in which the cloth within ``radius`` of the vertex
   spreads least, :func:`least_spread_horizontal`). It pins what the grasp checker would
   capture there: the cloth vertices inside its closing volume
   (:func:`~graspsmith.cloth.evaluate.grasp.gripper_volumes`), always including the held
   vertex. It is not collision-checked: the cloth was simulated hanging from it.
2. **The method proposes arm 1's grasp**: its ``propose_second(obs, held)``
   (:mod:`graspsmith.cloth.methods`: ``pca`` by
   :func:`~graspsmith.cloth.estimate.pca.estimate_hanging_grasp` on the sample's point cloud,
   the competition code's rule; ``random`` a random point of the point cloud; ``oracle`` a
   key-cluster vertex). A method without one is refused (one line).
3. The grasp checker judges it, with the table at ``ClothEvalCfg.table_z`` (the simulator's table;
   a hanging cloth is far above it, so only grasps at the very bottom can touch it). Vertices
   both grippers would capture stay with arm 0; if none is left for arm 1 its grasp fails
   (``"both grasps capture the same cloth"``).
4. If it holds, the engine's lift-and-stretch runs from the hanging state, as on the table:
   both grippers rise to one height, ``max(ClothEvalCfg.lift_height, the held vertex's height)``,
   then pull apart along their horizontal line up to ``stretch_width`` or the tension limit
   (until a held pair is at its rest distance x ``1 + max_tension_strain``), and hold for
   ``settle_time``. Coverage is the unfolded-area ratio on the vertical plane through the
   two grippers.
5. If it fails, the cloth keeps hanging from arm 0; the trial's coverage is that of the
   hanging state on its best-fit vertical plane (:func:`hanging_plane_normal`), which is also
   every hanging trial's ``coverage_before``.

The record's per-arm lists keep two entries; arm 0 is the held gripper (label ``"held"``,
always a success). The metrics count only arm 1 as an attempted grasp
(:mod:`~graspsmith.cloth.evaluate.metrics`).
"""

from __future__ import annotations

import math

import numpy as np

from graspsmith.cloth.evaluate.coverage import least_spread_horizontal
from graspsmith.cloth.evaluate.grasp import gripper_volumes
from graspsmith.cloth.evaluate.gripper import GraspPose, ParallelJawGripper
from graspsmith.cloth.methods.base import HeldGrip, Observation, SecondGrasp, has_second_grasp
from graspsmith.cloth.types import ClothState
from graspsmith.errors import ConfigError

#: ``TrialRecord.setting`` of a hanging trial (a table trial has ``"table"``).
SETTING_HANGING = "hanging"
SETTING_TABLE = "table"
#: Label of arm 0 in a hanging trial's record.
HELD_LABEL = "held"
REASON_SAME_CLOTH = "both grasps capture the same cloth"

_UP = np.array([0.0, 0.0, 1.0])


def is_hanging(state: ClothState, state_kind: str = "") -> bool:
    """Whether a sample is in the hanging setting (its ``state_kind``, else ``info["state"]``)."""
    return (state_kind or str(state.info.get("state", ""))) == SETTING_HANGING


def held_vertex(state: ClothState) -> int:
    """The vertex a hanging state is held by (``state.info["held_vertex"]``).

    Raises:
        ConfigError: missing, not an integer, or not a vertex of the mesh.
    """
    if "held_vertex" not in state.info:
        raise ConfigError("hanging sample has no info['held_vertex'] "
                          "(simulate it with 'cloth simulate --state hanging')")
    vid = state.info["held_vertex"]
    n = len(state.vertices)
    if isinstance(vid, bool) or not isinstance(vid, (int, np.integer)) or not 0 <= int(vid) < n:
        raise ConfigError(f"hanging sample's held_vertex must be a vertex index in [0, {n}), "
                          f"got {vid!r}")
    return int(vid)


def hanging_plane_normal(vertices: np.ndarray) -> np.ndarray:
    """(3,) normal of the vertical plane a hanging cloth fits best (coverage of an unstretched
    hanging trial is measured on it)."""
    return least_spread_horizontal(vertices)


def held_grip(state: ClothState, gripper: ParallelJawGripper, depth: float = 0.003,
              radius: float = 0.1) -> HeldGrip:
    """Arm 0 of a hanging trial: the pose holding the held vertex and what it pins.

    Args:
        state: the hanging state.
        gripper: arm 0's gripper.
        depth: fingertips this far below the held vertex [m].
        radius: the sheet direction is fitted to the cloth within this distance [m].
    Raises:
        ConfigError: no valid ``held_vertex`` (:func:`held_vertex`).
    """
    vid = held_vertex(state)
    v = np.asarray(state.vertices, np.float64)
    p = v[vid]
    near = np.linalg.norm(v - p, axis=1) <= radius
    closing = least_spread_horizontal(v[near] if near.sum() >= 3 else v)
    pose = GraspPose.from_axes(p - depth * _UP, -_UP, closing)
    inside = np.flatnonzero(gripper_volumes(gripper).closing.contains(pose.to_gripper(v)))
    return HeldGrip(vertex=vid, pose=pose, captured=np.union1d(inside, [vid]).astype(np.int64))


def edge_pose(points: np.ndarray, q: np.ndarray, depth: float = 0.003, camera_position=None,
              gripper: ParallelJawGripper | None = None, table_z: float | None = None,
              plane_radius: float = 0.1, inward_radius: float = 0.03) -> GraspPose | None:
    """A grasp on the edge of a hanging sheet at ``q``, from what is seen near it alone.

    The sheet's normal ``n`` is the horizontal direction in which ``points`` within
    ``plane_radius`` of ``q`` spread least (:func:`least_spread_horizontal`). The gripper
    approaches within the sheet, along the direction ``d`` from ``q`` to the centroid of the
    points within ``inward_radius`` (into the cloth: at an edge or a corner that centroid
    lies inside), with the jaws closing along ``n``, one finger on each side of the sheet, the
    fingertips ``depth`` beyond ``q``. Candidates, in order: along ``d``; along its
    horizontal part; along the camera ray (jaws closing horizontally,
    :func:`~graspsmith.cloth.evaluate.gripper.camera_ray_pose`). The first two exist only
    where ``q`` is on an edge (inside the cloth the centroid is ``q`` itself). With
    ``gripper`` and ``table_z`` the first candidate that clears the table
    (:func:`~graspsmith.cloth.evaluate.grasp.clears_table`) is returned, else the first.

    Args:
        points: (N, 3) float world frame [m]: the mesh vertices, or a depth camera's points.
        q: (3,) the grasped point [m].
        depth: [m].
        camera_position: (3,) camera centre [m] or None.
        gripper, table_z: the table test (both or neither).
        plane_radius, inward_radius: [m].
    Returns:
        the pose, or None when there is no candidate (inside the cloth, no camera).
    """
    from graspsmith.cloth.evaluate.grasp import clears_table
    from graspsmith.cloth.evaluate.gripper import camera_ray_pose

    pts = np.asarray(points, np.float64).reshape(-1, 3)
    q = np.asarray(q, np.float64).reshape(3)
    dist = np.linalg.norm(pts - q, axis=1)
    n = least_spread_horizontal(pts[dist <= plane_radius])
    near = pts[(dist <= inward_radius) & (dist > 1e-9)]
    d = near.mean(axis=0) - q if len(near) else np.zeros(3)
    d -= (d @ n) * n  # within the sheet
    cands = []
    # the centroid of a full disc around an interior point is the point itself
    if len(near) and np.linalg.norm(d) > 0.2 * inward_radius:
        dh = d * np.array([1.0, 1.0, 0.0])
        for a in (d, dh):
            if np.linalg.norm(a) > 0.1 * np.linalg.norm(d):
                a = a / np.linalg.norm(a)
                cands.append(GraspPose.from_axes(q + depth * a, a, n))
    if camera_position is not None and np.linalg.norm(q - np.asarray(camera_position, np.float64)) > 1e-6:
        cands.append(camera_ray_pose(q, camera_position, depth))
    if not cands:
        return None
    if gripper is not None and table_z is not None:
        return next((c for c in cands if clears_table(c, gripper, table_z)), cands[0])
    return cands[0]


def propose_second(method, obs: Observation, held: HeldGrip) -> SecondGrasp:
    """Arm 1's grasp on a hanging cloth by ``method`` (module docstring, step 2).

    Raises:
        ConfigError: the method has no ``propose_second``.
    """
    if not has_second_grasp(method):
        raise ConfigError(f"method {getattr(method, 'name', method)!r} has no second grasp for "
                          "a hanging cloth (it has no propose_second)")
    return method.propose_second(obs, held)


def hanging_lift_height(lift_height: float, grip_positions: np.ndarray) -> float:
    """The common gripper height of a hanging stretch: ``lift_height``, or the highest gripper
    if that is higher (the held cloth is never lowered onto the table) [m]."""
    h = float(np.max(np.asarray(grip_positions)[:, 2]))
    return max(float(lift_height), h) if math.isfinite(h) else float(lift_height)


__all__ = [
    "HELD_LABEL",
    "REASON_SAME_CLOTH",
    "edge_pose",
    "SETTING_HANGING",
    "SETTING_TABLE",
    "HeldGrip",
    "SecondGrasp",
    "hanging_lift_height",
    "hanging_plane_normal",
    "held_grip",
    "held_vertex",
    "is_hanging",
    "least_spread_horizontal",
    "propose_second",
]
