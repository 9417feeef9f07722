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
2. **The method proposes arm 1's grasp** (:func:`propose_second`): ``pca`` by
   :func:`~graspsmith.cloth.estimate.pca.estimate_hanging_grasp` on the sample's point cloud
   (the competition code's rule), ``random`` a random point of the point cloud at least
   ``min_separation`` from the held vertex, approached along the camera ray with the jaws
   horizontal, ``oracle`` a key-cluster vertex (:func:`oracle_second`). A method with its
   own ``propose_second(state, held, rng, gripper, table_z)`` is asked directly.
3. The grasp checker judges it, with the table at ``EvalCfg.table_z`` (the simulator's table;
   a hanging cloth is far above it, so only grasps at the very bottom can touch it). Vertices
   both grippers would capture stay with arm 0; if none is left for arm 1 its grasp fails
   (``"both grasps capture the same cloth"``).
4. If it holds, the engine's lift-and-stretch runs from the hanging state, as on the table:
   both grippers rise to one height, ``max(EvalCfg.lift_height, the held vertex's height)``,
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
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from graspsmith.cloth.evaluate.grasp import GraspCheck, check_grasp, gripper_volumes
from graspsmith.cloth.evaluate.gripper import GraspPose, ParallelJawGripper
from graspsmith.cloth.evaluate.methods import STRETCH_PAIRS, OracleMethod, RandomMethod
from graspsmith.cloth.types import ClothState
from graspsmith.errors import ConfigError

#: ``TrialRecord.setting`` of a hanging trial (a table trial has ``"table"``).
SETTING_HANGING = "hanging"
SETTING_TABLE = "table"
#: Label of arm 0 in a hanging trial's record.
HELD_LABEL = "held"
REASON_SAME_CLOTH = "both grasps capture the same cloth"

_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class HeldGrip:
    """Arm 0 of a hanging trial (module docstring, step 1).

    Attributes:
        vertex: the held vertex.
        pose: the gripper pose holding it, world frame.
        captured: (K,) int vertices it pins (sorted; includes ``vertex``).
    """

    vertex: int
    pose: GraspPose
    captured: np.ndarray

    def check(self) -> GraspCheck:
        """The held grip as a (successful) grasp check, for the record and the pictures."""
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
class SecondGraspMethod(Protocol):
    """A method with its own second grasp for a hanging cloth."""

    def propose_second(self, state: ClothState, held: HeldGrip, rng: np.random.Generator,
                       gripper: ParallelJawGripper, table_z: float = 0.0) -> SecondGrasp:
        ...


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


def least_spread_horizontal(points: np.ndarray) -> np.ndarray:
    """The horizontal unit direction in which points spread least.

    Args:
        points: (N, 3) float world frame [m].
    Returns:
        (3,) float, z = 0: the normal of the best-fitting vertical plane (sign: +x or +y
        half first); world x when fewer than 3 points or no horizontal spread.
    """
    p = np.asarray(points, np.float64)
    if len(p) < 3:
        return np.array([1.0, 0.0, 0.0])
    xy = p[:, :2] - p[:, :2].mean(axis=0)
    w, vec = np.linalg.eigh(xy.T @ xy)  # ascending
    if w[1] < 1e-12:
        return np.array([1.0, 0.0, 0.0])
    n = vec[:, 0]
    if n[0] < -1e-12 or (abs(n[0]) <= 1e-12 and n[1] < 0):
        n = -n
    return np.array([n[0], n[1], 0.0])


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


def _camera_ray_pose(q: np.ndarray, camera_position: np.ndarray, depth: float) -> GraspPose:
    """Approach along the camera ray to ``q``, jaws closing horizontally."""
    z = q - camera_position
    z = z / np.linalg.norm(z)
    x = np.cross(_UP, z)
    if np.linalg.norm(x) < 1e-6:  # looking straight down
        x = np.array([1.0, 0.0, 0.0])
    return GraspPose.from_axes(q + depth * z, z, x)


def random_second(method: RandomMethod, state: ClothState, held: HeldGrip,
                  rng: np.random.Generator, point_cloud: Any) -> SecondGrasp:
    """``random``: a point of the cloud at least ``method.min_separation`` from the held vertex
    (any point if none is), approached along the camera ray, jaws horizontal."""
    pts = np.asarray(point_cloud.points, np.float64)
    if len(pts) == 0:
        raise ConfigError("random needs a non-empty point cloud of the hanging cloth")
    far = np.linalg.norm(pts - state.vertices[held.vertex], axis=1) >= method.min_separation
    cand = np.flatnonzero(far) if far.any() else np.arange(len(pts))
    i = int(rng.choice(cand))
    pose = _camera_ray_pose(pts[i], np.asarray(point_cloud.camera.position, np.float64),
                            method.grasp_depth)
    return SecondGrasp(pose=pose, target_vertex=int(np.asarray(point_cloud.vertex_index)[i]),
                       label="cloud-point")


def pca_second(method: Any, point_cloud: Any) -> SecondGrasp:
    """``pca``: :func:`~graspsmith.cloth.estimate.pca.estimate_hanging_grasp` with the
    method's settings (threshold, k, density radius, grasp depth) on the point cloud."""
    from graspsmith.cloth.estimate.pca import estimate_hanging_grasp

    r = estimate_hanging_grasp(point_cloud.points, point_cloud.camera.position, method.cfg())
    vid = int(np.asarray(point_cloud.vertex_index)[r.point_index])
    return SecondGrasp(pose=r.pose, target_vertex=vid,
                       label="sharp-point" if r.from_sharp else "sharpest-point")


def _oracle_clusters(state: ClothState, held: HeldGrip) -> list[str]:
    """Key clusters in the oracle's order: the stretch partners of the held vertex's cluster
    (:data:`~.methods.STRETCH_PAIRS`), then the others, farthest from the held vertex (rest
    shape) first; clusters arm 0 already pins are left out."""
    asset = state.asset
    rest = asset.rest_vertices
    mine = [n for n, ids in asset.clusters.items() if held.vertex in set(np.asarray(ids).tolist())]
    partners = {b if a in mine else a for a, b in STRETCH_PAIRS.get(asset.cloth_type, ())
                if a in mine or b in mine}
    free = [n for n, ids in asset.clusters.items()
            if n not in mine and not len(np.intersect1d(ids, held.captured))]
    dist = {n: float(np.linalg.norm(rest[asset.clusters[n]].mean(axis=0) - rest[held.vertex]))
            for n in free}
    return sorted(free, key=lambda n: (n not in partners, -dist[n], n))


def oracle_second(method: OracleMethod, state: ClothState, held: HeldGrip,
                  gripper: ParallelJawGripper, table_z: float,
                  camera_position: np.ndarray | None) -> SecondGrasp:
    """``oracle``: the ground-truth key clusters (:func:`_oracle_clusters` order), per cluster
    its key vertex first (farthest from the cloth centre), up to
    ``method.max_candidates_per_cluster`` vertices; per vertex three approaches: into the
    cloth along the hanging sheet (the jaws closing across it), its horizontal part, and
    along the camera ray (jaws horizontal). The first that the grasp checker accepts wins;
    if none does, the first candidate (which then fails in the trial)."""
    asset = state.asset
    v = np.asarray(state.vertices, np.float64)
    faces = np.asarray(asset.faces)
    centre = asset.rest_vertices.mean(axis=0)
    first: SecondGrasp | None = None
    for name in _oracle_clusters(state, held):
        ids = np.asarray(asset.clusters[name], np.int64)
        order = np.argsort(-np.linalg.norm(asset.rest_vertices[ids] - centre, axis=1), kind="stable")
        for vid in ids[order[: method.max_candidates_per_cluster]].tolist():
            poses = []
            near = np.linalg.norm(v - v[vid], axis=1) <= 0.1
            n = least_spread_horizontal(v[near])
            nb = np.unique(faces[np.any(faces == vid, axis=1)])
            for group in (ids, nb):
                g = group[group != vid]
                d = v[g].mean(axis=0) - v[vid] if len(g) else np.zeros(3)
                d -= (d @ n) * n  # within the sheet
                if np.linalg.norm(d) > 1e-4:
                    break
            dh = d.copy()
            dh[2] = 0.0
            for a in (d, dh):
                if np.linalg.norm(a) > 1e-4:
                    a = a / np.linalg.norm(a)
                    poses.append(GraspPose.from_axes(v[vid] + method.grasp_depth * a, a, n))
            if camera_position is not None and np.linalg.norm(v[vid] - camera_position) > 1e-6:
                poses.append(_camera_ray_pose(v[vid], camera_position, method.grasp_depth))
            for pose in poses:
                cand = SecondGrasp(pose=pose, target_vertex=int(vid), label=name)
                if first is None:
                    first = cand
                if not method.screen or check_grasp(state, pose, gripper, table_z).success:
                    return cand
    if first is None:
        raise ConfigError(f"oracle: no key cluster of {asset.cloth_type} is free for the second grasp")
    return first


def propose_second(method: Any, state: ClothState, held: HeldGrip, rng: np.random.Generator,
                   gripper: ParallelJawGripper, table_z: float = 0.0, point_cloud: Any = None,
                   camera: Any = None) -> SecondGrasp:
    """Arm 1's grasp on a hanging cloth by ``method`` (module docstring, step 2).

    Args:
        method: ``pca``, ``random``, ``oracle``, or any :class:`SecondGraspMethod`.
        state: the hanging state.
        held: arm 0 (:func:`held_grip`).
        rng: the trial's randomness.
        gripper: arm 1's gripper.
        table_z: table top [m].
        point_cloud, camera: the sample's recording (a cloud is rendered from ``camera`` when
            none was recorded).
    Raises:
        ConfigError: the method has no hanging-setting proposal, or lacks its input.
    """
    if isinstance(method, SecondGraspMethod):
        return method.propose_second(state, held, rng, gripper, table_z)
    from graspsmith.cloth.estimate.methods import PCAMethod, sample_point_cloud

    pc = getattr(method, "point_cloud", None)
    pc = point_cloud if pc is None else pc
    cam = getattr(method, "camera", None)
    cam = camera if cam is None else cam
    if isinstance(method, PCAMethod):
        return pca_second(method, sample_point_cloud(state, pc, cam, rng))
    if isinstance(method, RandomMethod):
        return random_second(method, state, held, rng, sample_point_cloud(state, pc, cam, rng))
    if isinstance(method, OracleMethod):
        if cam is None and pc is not None:
            cam = pc.camera
        pos = None if cam is None else np.asarray(cam.position, np.float64)
        return oracle_second(method, state, held, gripper, table_z, pos)
    raise ConfigError(f"method {getattr(method, 'name', method)!r} has no second grasp for a "
                      "hanging cloth (the hanging setting supports pca, random and oracle)")


def hanging_lift_height(lift_height: float, grip_positions: np.ndarray) -> float:
    """The common gripper height of a hanging stretch: ``lift_height``, or the highest gripper
    if that is higher (the held cloth is never lowered onto the table) [m]."""
    h = float(np.max(np.asarray(grip_positions)[:, 2]))
    return max(float(lift_height), h) if math.isfinite(h) else float(lift_height)


__all__ = [
    "HELD_LABEL",
    "REASON_SAME_CLOTH",
    "SETTING_HANGING",
    "SETTING_TABLE",
    "HeldGrip",
    "SecondGrasp",
    "SecondGraspMethod",
    "hanging_lift_height",
    "hanging_plane_normal",
    "held_grip",
    "held_vertex",
    "is_hanging",
    "least_spread_horizontal",
    "oracle_second",
    "pca_second",
    "propose_second",
    "random_second",
]
