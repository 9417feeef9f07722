"""Grasp-success check of one parallel-jaw grasp on a cloth state.

A grasp succeeds (thesis, Ch. 6: "the two fingers capture the cloth and no finger collides on
the way") when all of the following hold, tested in this order (the first failure is the
reason):

1. ``'finger penetrates table'``: no point of the fingers or palm, at the grasp pose or at the
   pre-grasp pose ``pregrasp_distance`` back along the approach, lies more than
   ``table_tolerance`` below the table top ``table_z``.
2. ``'finger collides with cloth on approach'``: the volumes swept by the two fingers (and the
   palm) while moving along the approach axis from the pre-grasp pose to the grasp pose
   intersect no cloth triangle. The last ``tip_tolerance`` of each finger is exempt: a pad may
   press on the cloth it lands on. The jaw gap between the fingers is not part of the swept
   volume (cloth there is what gets grasped), except behind the fingers where the palm is.
3. ``'no cloth between jaws'``: the closing volume (the box between the open jaws:
   ``|x| <= max_opening / 2``, ``|y| <= finger_width / 2``,
   ``-finger_length <= z <= tip_tolerance`` in the gripper frame) holds cloth.

Captured vertices (pinned by the simulator) are the cloth vertices inside the closing volume.
When cloth triangles cross the closing volume but none of their vertices lies inside it (a
mesh coarser than the jaws), the single vertex of those triangles nearest to the closing axis
(the gripper x axis through the grasp centre) is captured instead, and ``note`` says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspsmith.cloth.evaluate.gripper import GraspPose, ParallelJawGripper
from graspsmith.cloth.types import ClothState
from graspsmith.errors import NonFiniteError

REASON_OK = ""
REASON_TABLE = "finger penetrates table"
REASON_COLLISION = "finger collides with cloth on approach"
REASON_EMPTY = "no cloth between jaws"

#: A grasp "holds one layer" when its jaws hold no vertex farther than this [m] from the target
#: in the rest shape (:func:`holds_one_layer`); farther ones belong to another layer of the
#: cloth (a corner lying under a fold). Such a grasp holds, but the pull stops when that second
#: layer goes taut: on 101 held-out towels 19 of the 101 stretches of the screened,
#: adjacent-paired mesh model were stopped so. Vertices of the target's own layer between the
#: 85 mm jaws lie within about 90 mm.
SECOND_LAYER_DISTANCE = 0.1


@dataclass(frozen=True)
class Box:
    """Axis-aligned box in the gripper frame [m]: (3,) lower and upper corners."""

    lo: np.ndarray
    hi: np.ndarray

    def corners(self) -> np.ndarray:
        """(8, 3) corner points."""
        idx = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
        both = np.stack([self.lo, self.hi])  # (2, 3)
        return both[idx, np.arange(3)]

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: points (N, 3) inside or on the box."""
        return np.all((points >= self.lo) & (points <= self.hi), axis=1)


@dataclass(frozen=True)
class GripperVolumes:
    """The boxes of :func:`check_grasp`, gripper frame [m]."""

    fingers: tuple[Box, Box]  # at the grasp pose, full length (drawing, table test)
    swept: tuple[Box, ...]  # collision volumes swept on approach (fingers minus tips, palm)
    closing: Box  # the jaw gap that captures cloth


def gripper_volumes(g: ParallelJawGripper) -> GripperVolumes:
    """Boxes of a gripper at its grasp pose, in the gripper frame (module docstring)."""
    o, t, w2, L = g.max_opening / 2, g.finger_thickness, g.finger_width / 2, g.finger_length
    d, tt = g.pregrasp_distance, g.tip_tolerance
    fingers = (Box(np.array([-o - t, -w2, -L]), np.array([-o, w2, 0.0])),
               Box(np.array([o, -w2, -L]), np.array([o + t, w2, 0.0])))
    swept = [Box(np.array([-o - t, -w2, -L - d]), np.array([-o, w2, -tt])),
             Box(np.array([o, -w2, -L - d]), np.array([o + t, w2, -tt]))]
    if g.palm_thickness > 0:
        swept.append(Box(np.array([-o - t, -w2, -L - g.palm_thickness - d]),
                         np.array([o + t, w2, -L])))
    closing = Box(np.array([-o, -w2, -L]), np.array([o, w2, tt]))
    return GripperVolumes(fingers=fingers, swept=tuple(swept), closing=closing)


def triangles_intersect_box(tri: np.ndarray, box: Box) -> np.ndarray:
    """Separating-axis test of triangles against an axis-aligned box (touching = overlap).

    Args:
        tri: (T, 3, 3) float triangle corners, in the box's frame [m].
        box: the box.
    Returns:
        (T,) bool.
    """
    tri = np.asarray(tri, np.float64)
    if len(tri) == 0:
        return np.zeros(0, bool)
    c = 0.5 * (box.lo + box.hi)
    h = 0.5 * (box.hi - box.lo)
    v = tri - c  # (T, 3, 3)
    hit = np.all((v.min(axis=1) <= h) & (v.max(axis=1) >= -h), axis=1)
    e = np.stack([v[:, 1] - v[:, 0], v[:, 2] - v[:, 1], v[:, 0] - v[:, 2]], axis=1)  # (T, 3, 3)
    n = np.cross(e[:, 0], e[:, 1])  # (T, 3)
    hit &= np.abs(np.einsum("ti,ti->t", n, v[:, 0])) <= np.abs(n) @ h + 1e-15
    eye = np.eye(3)
    for i in range(3):
        for j in range(3):
            a = np.cross(eye[i][None, :], e[:, j])  # (T, 3)
            p = np.einsum("tki,ti->tk", v, a)  # (T, 3)
            r = np.abs(a) @ h
            hit &= ~((p.min(axis=1) > r + 1e-15) | (p.max(axis=1) < -r - 1e-15))
    return hit


@dataclass(frozen=True)
class GraspCheck:
    """Outcome of :func:`check_grasp`.

    Attributes:
        success: the grasp captures cloth without table penetration or approach collision.
        captured: (K,) int cloth vertex ids inside the closing volume (to be pinned); empty
            on failure.
        reason: ``""`` on success, else one of the ``REASON_*`` strings.
        colliding: (M,) int vertex ids of the cloth triangles hit by the swept fingers/palm.
        note: extra detail (e.g. the coarse-mesh capture fallback).
    """

    success: bool
    captured: np.ndarray
    reason: str
    colliding: np.ndarray
    note: str = ""


def _prefilter(tri_g: np.ndarray, box: Box) -> np.ndarray:
    lo, hi = tri_g.min(axis=1), tri_g.max(axis=1)
    return np.flatnonzero(np.all((lo <= box.hi) & (hi >= box.lo), axis=1))


def clears_table(pose: GraspPose, gripper: ParallelJawGripper, table_z: float = 0.0) -> bool:
    """Whether no finger or swept volume of ``gripper`` at ``pose`` reaches more than
    ``gripper.table_tolerance`` below the table top ``table_z`` [m] (the first rule of
    :func:`check_grasp`; it needs no cloth, so a method can apply it to its own choice)."""
    vol = gripper_volumes(gripper)
    corners = np.concatenate([b.corners() for b in (*vol.fingers, *vol.swept)])
    return not bool((pose.to_world(corners)[:, 2] < table_z - gripper.table_tolerance).any())


def check_grasp(state: ClothState, pose: GraspPose, gripper: ParallelJawGripper,
                table_z: float = 0.0) -> GraspCheck:
    """Check one parallel-jaw grasp on a cloth state (module docstring for the rules).

    Args:
        state: cloth state; ``state.vertices`` (V, 3) world frame [m], faces from its asset.
        pose: the gripper pose at the grasp (world frame).
        gripper: the gripper geometry and tolerances.
        table_z: height of the table top [m].
    Returns:
        :class:`GraspCheck`.
    """
    verts = np.asarray(state.vertices, np.float64)
    if not np.isfinite(verts).all():
        raise NonFiniteError("cloth state vertices contain NaN or inf")
    faces = np.asarray(state.asset.faces, np.int64)
    vol = gripper_volumes(gripper)
    empty = np.zeros(0, np.int64)

    if not clears_table(pose, gripper, table_z):
        return GraspCheck(False, empty, REASON_TABLE, empty)

    vg = pose.to_gripper(verts)  # (V, 3) gripper frame
    tri_g = vg[faces]  # (F, 3, 3)
    colliding = []
    for box in vol.swept:
        cand = _prefilter(tri_g, box)
        hit = cand[triangles_intersect_box(tri_g[cand], box)]
        colliding.append(hit)
    hit_faces = np.unique(np.concatenate(colliding))
    if len(hit_faces):
        return GraspCheck(False, empty, REASON_COLLISION, np.unique(faces[hit_faces]))

    captured = np.flatnonzero(vol.closing.contains(vg))
    note = ""
    if len(captured) == 0:
        cand = _prefilter(tri_g, vol.closing)
        crossing = cand[triangles_intersect_box(tri_g[cand], vol.closing)]
        if len(crossing) == 0:
            return GraspCheck(False, empty, REASON_EMPTY, empty)
        ids = np.unique(faces[crossing])
        d = np.hypot(vg[ids, 1], vg[ids, 2])  # distance to the closing axis at the tips
        captured = ids[[int(np.argmin(d))]]
        note = "cloth crosses the jaws but no vertex lies inside; nearest vertex captured"
    return GraspCheck(True, captured, REASON_OK, empty, note)


def holds_one_layer(state: ClothState, captured: np.ndarray, vertex: int,
                    max_distance: float = SECOND_LAYER_DISTANCE) -> bool:
    """Whether the ``captured`` vertices (K,) int all lie within ``max_distance`` [m] of the
    target ``vertex`` in the rest shape (:data:`SECOND_LAYER_DISTANCE`): the jaws hold one
    layer of the cloth."""
    rest = np.asarray(state.asset.rest_vertices, np.float64)
    spread = np.linalg.norm(rest[np.asarray(captured, np.int64)] - rest[vertex], axis=1)
    return bool(spread.max(initial=0.0) <= max_distance)


__all__ = [
    "REASON_COLLISION",
    "REASON_EMPTY",
    "REASON_OK",
    "REASON_TABLE",
    "SECOND_LAYER_DISTANCE",
    "Box",
    "GraspCheck",
    "GripperVolumes",
    "check_grasp",
    "clears_table",
    "gripper_volumes",
    "holds_one_layer",
    "triangles_intersect_box",
]
