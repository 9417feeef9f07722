"""``random``: the lower reference.

On the table: two different **visible** vertices, chosen uniformly, at least
``min_separation`` apart, each grasped top-down with a uniformly random closing yaw. Visible
means seen from the sample's depth camera (the segment vertex -> camera centre hits no other
part of the cloth) or, without a camera, from above (a vertical ray up hits nothing).

Hanging (``propose_second``): a point of the camera's cloud at least ``min_separation`` from
the held vertex (any point if none is), approached along the camera ray, jaws horizontal.

The fingertips sit ``grasp_depth`` below the target vertex (never below the table).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from graspsmith.cloth.evaluate.gripper import GraspPose, camera_ray_pose
from graspsmith.cloth.methods.base import (
    GraspProposal,
    HeldGrip,
    Observation,
    SecondGrasp,
    tip_position,
)
from graspsmith.cloth.methods.options import MIN_SEPARATION
from graspsmith.cloth.methods.registry import register_method
from graspsmith.cloth.scoring import vertex_face_adjacency
from graspsmith.errors import ConfigError
from graspsmith.geometry.raycast import RayCaster

_EPS = 1e-5


def visible_vertices(vertices: np.ndarray, faces: np.ndarray, camera=None,
                     caster: RayCaster | None = None) -> np.ndarray:
    """Vertices seen from above (default) or from a depth camera's centre.

    Args:
        vertices: (V, 3) float world frame [m].
        faces: (F, 3) int.
        camera: optional :class:`graspsmith.cloth.camera.DepthCamera` (its ``position``).
        caster: a prebuilt ray caster over the mesh.
    Returns:
        (V,) bool; faces containing the vertex never occlude it.
    """
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    caster = caster if caster is not None else RayCaster(v, f)
    if camera is None:
        d = np.tile([0.0, 0.0, 1.0], (len(v), 1))
        tmax = np.full(len(v), np.inf)
    else:
        d = np.asarray(camera.position, np.float64)[None, :] - v
        tmax = np.linalg.norm(d, axis=1)
        d = d / np.maximum(tmax[:, None], 1e-12)
    face, ray, loc = caster.all_hits(v + _EPS * d, d)
    adj = vertex_face_adjacency(len(v), f)
    own = np.asarray(adj[ray, face]).reshape(-1).astype(bool) if len(ray) else np.zeros(0, bool)
    t = np.einsum("ij,ij->i", loc - v[ray], d[ray]) if len(ray) else np.zeros(0)
    blocking = ~own & (t < tmax[ray] - _EPS)
    vis = np.ones(len(v), dtype=bool)
    vis[ray[blocking]] = False
    return vis


@dataclass(frozen=True)
class RandomMethod:
    """Random visible vertices (module docstring).

    Attributes:
        min_separation: minimum horizontal distance between the two targets [m]; hanging:
            from the held vertex.
        grasp_depth: fingertips this far below the target vertex [m].
    """

    min_separation: float = 0.1
    grasp_depth: float = 0.003
    name: str = field(default="random", init=False)

    def __post_init__(self) -> None:
        if not (self.min_separation >= 0 and self.grasp_depth >= 0):
            raise ConfigError(f"RandomMethod needs min_separation, grasp_depth >= 0, got {self!r}")

    def propose(self, obs: Observation) -> GraspProposal:
        rng = obs.rng
        v = np.asarray(obs.state.vertices, np.float64)
        cand = np.flatnonzero(visible_vertices(v, obs.state.asset.faces, obs.camera))
        if len(cand) == 0:
            cand = np.arange(len(v))
        a = int(rng.choice(cand))
        dist = np.linalg.norm(v[cand, :2] - v[a, :2], axis=1)
        far = cand[dist >= self.min_separation]
        b = int(rng.choice(far)) if len(far) else int(cand[np.argmax(dist)])
        pa, pb = (GraspPose.top_down(tip_position(v[i], self.grasp_depth, obs.table_z),
                                     float(rng.uniform(0.0, np.pi))) for i in (a, b))
        return GraspProposal(poses=(pa, pb), target_vertices=np.array([a, b]),
                             labels=("visible", "visible"))

    def propose_second(self, obs: Observation, held: HeldGrip) -> SecondGrasp:
        pc = obs.cloud()
        pts = np.asarray(pc.points, np.float64)
        if len(pts) == 0:
            raise ConfigError("random needs a non-empty point cloud of the hanging cloth")
        far = np.linalg.norm(pts - obs.state.vertices[held.vertex], axis=1) >= self.min_separation
        cand = np.flatnonzero(far) if far.any() else np.arange(len(pts))
        i = int(obs.rng.choice(cand))
        pose = camera_ray_pose(pts[i], np.asarray(pc.camera.position, np.float64),
                               self.grasp_depth)
        return SecondGrasp(pose=pose, target_vertex=int(np.asarray(pc.vertex_index)[i]),
                           label="cloud-point")


register_method("random", RandomMethod, "two random vertices the camera sees (lower reference)",
                options=(MIN_SEPARATION,))

__all__ = ["RandomMethod", "camera_ray_pose", "visible_vertices"]
