"""``pca``: :func:`~graspsmith.cloth.estimate.pca.estimate_grasps` on the sample's point
cloud (the thesis's Method 1; settings of :class:`~graspsmith.cloth.estimate.pca.PCACfg`).

Hanging (``propose_second``): :func:`~graspsmith.cloth.estimate.pca.estimate_hanging_grasp`
(the competition code's rule) with the same settings. It never looks at the key clusters or
the grasp checker; the proposal's target vertices (the evaluator's bookkeeping "target
captured") are the mesh vertices the camera recorded for the grasped points
(``/point_cloud/vertex_index``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from graspsmith.cloth.estimate.pca import PCACfg, estimate_grasps, estimate_hanging_grasp
from graspsmith.cloth.methods.base import GraspProposal, HeldGrip, Observation, SecondGrasp
from graspsmith.cloth.methods.options import MIN_SEPARATION
from graspsmith.cloth.methods.registry import MethodOption, register_method


@dataclass(frozen=True)
class PCAMethod:
    """PCA grasp estimator on the partial point cloud (fields of :class:`PCACfg`).

    Attributes:
        threshold: surface-variation threshold [-].
        k: neighbours of the local PCA [-].
        rank: candidate order (:data:`~graspsmith.cloth.estimate.pca.RANKS`).
        min_separation: horizontal distance between the two grasps [m].
        max_tilt: approach at most this far from straight down [rad].
        grasp_depth: grasp centre beyond the sharp point along the approach [m].
    """

    threshold: float = 0.20
    k: int = 50
    rank: str = "height"
    min_separation: float = 0.2
    max_tilt: float = math.radians(30.0)
    grasp_depth: float = 0.003
    name: str = field(default="pca", init=False)

    def __post_init__(self) -> None:
        self.cfg()  # validates

    def cfg(self) -> PCACfg:
        return PCACfg(k=self.k, threshold=self.threshold, rank=self.rank,
                      min_separation=self.min_separation, max_tilt=self.max_tilt,
                      grasp_depth=self.grasp_depth)

    def propose(self, obs: Observation) -> GraspProposal:
        pc = obs.cloud()
        res = estimate_grasps(pc.points, self.cfg(), view_point=pc.camera.position,
                              table_z=obs.table_z)
        vid = np.asarray(pc.vertex_index, np.int64)[res.point_indices]
        labels = tuple("sharp-point" if fb else "candidate" for fb in res.fallback)
        return GraspProposal(poses=res.poses, target_vertices=vid, labels=(labels[0], labels[1]))

    def propose_second(self, obs: Observation, held: HeldGrip) -> SecondGrasp:
        pc = obs.cloud()
        r = estimate_hanging_grasp(pc.points, pc.camera.position, self.cfg())
        vid = int(np.asarray(pc.vertex_index)[r.point_index])
        return SecondGrasp(pose=r.pose, target_vertex=vid,
                           label="sharp-point" if r.from_sharp else "sharpest-point")


register_method("pca", PCAMethod, "PCA sharp points on the camera's point cloud (thesis Method 1)",
                options=(MethodOption("--threshold", "threshold", float,
                                      "surface-variation threshold (thesis: 0.16, 0.20, 0.24, "
                                      "0.28; default 0.20)"),
                         MIN_SEPARATION))

__all__ = ["PCAMethod"]
