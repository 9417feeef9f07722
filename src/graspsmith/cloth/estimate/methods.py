"""The estimators as evaluation methods (:class:`~graspsmith.cloth.evaluate.methods.GraspMethod`).

* ``pca`` (:class:`PCAMethod`): :func:`~graspsmith.cloth.estimate.pca.estimate_grasps` on the
  sample's recorded point cloud (the runner hands it over through the ``point_cloud`` field).
* ``gnn`` (:class:`GNNMethod`): a trained model (:mod:`graspsmith.cloth.estimate.gnn`) on the
  mesh graph or on a graph of the point cloud, as the model was trained.

Neither looks at the key clusters or the grasp checker. The proposal's ``target_vertices``
(used only for the evaluator's bookkeeping "target captured") are the mesh vertices the
camera recorded for the grasped points (``/point_cloud/vertex_index``) or the grasped
mesh node.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from graspsmith.cloth.camera import PointCloud, render_point_cloud
from graspsmith.cloth.evaluate.gripper import ParallelJawGripper
from graspsmith.cloth.evaluate.methods import GraspProposal
from graspsmith.cloth.types import ClothState
from graspsmith.errors import ConfigError


def sample_point_cloud(state: ClothState, point_cloud: Any, camera: Any,
                       rng: np.random.Generator) -> PointCloud:
    """The recorded point cloud, else one rendered from ``camera`` (else a ConfigError)."""
    if point_cloud is not None:
        return point_cloud
    if camera is None:
        raise ConfigError("this method needs the sample's point cloud or its camera; "
                          "evaluate stored samples (cloth simulate --out)")
    return render_point_cloud(state.vertices, state.asset.faces, camera, rng)


@dataclass(frozen=True)
class PCAMethod:
    """PCA grasp estimator on the partial point cloud (settings of :class:`PCACfg`).

    Attributes:
        threshold: surface-variation threshold [-].
        k: neighbours of the local PCA [-].
        rank: candidate order (:data:`~graspsmith.cloth.estimate.pca.RANKS`).
        min_separation: horizontal distance between the two grasps [m].
        max_tilt: approach at most this far from straight down [rad].
        grasp_depth: grasp centre beyond the sharp point along the approach [m].
        point_cloud: the sample's point cloud (set by the runner).
        camera: the sample's camera (set by the runner; renders a cloud if none was recorded).
    """

    threshold: float = 0.20
    k: int = 50
    rank: str = "height"
    min_separation: float = 0.2
    max_tilt: float = math.radians(30.0)
    grasp_depth: float = 0.003
    point_cloud: object | None = None
    camera: object | None = None
    name: str = field(default="pca", init=False)

    def __post_init__(self) -> None:
        self.cfg()  # validates

    def cfg(self):
        from graspsmith.cloth.estimate.pca import PCACfg

        return PCACfg(k=self.k, threshold=self.threshold, rank=self.rank,
                      min_separation=self.min_separation, max_tilt=self.max_tilt,
                      grasp_depth=self.grasp_depth)

    def propose(self, state: ClothState, rng: np.random.Generator,
                gripper: ParallelJawGripper, table_z: float = 0.0) -> GraspProposal:
        from graspsmith.cloth.estimate.pca import estimate_grasps

        pc = sample_point_cloud(state, self.point_cloud, self.camera, rng)
        res = estimate_grasps(pc.points, self.cfg(), view_point=pc.camera.position, table_z=table_z)
        vid = np.asarray(pc.vertex_index, np.int64)[res.point_indices]
        labels = tuple("sharp-point" if fb else "candidate" for fb in res.fallback)
        return GraspProposal(poses=res.poses, target_vertices=vid, labels=(labels[0], labels[1]))


@dataclass(frozen=True)
class GNNMethod:
    """A trained GNN estimator (:func:`graspsmith.cloth.estimate.gnn.load_model`).

    Attributes:
        model: path of the model file.
        min_separation: horizontal distance between the two grasps [m].
        grasp_depth: fingertips this far below the grasped node [m].
        screen: collision-aware choice on the model's own input (the mesh, or the camera's
            free space for point-cloud models; :func:`~graspsmith.cloth.estimate.gnn.predict_grasps`):
            a variant, reported apart.
        screen_top: nodes considered by screening and adjacent pairing (None: the model's
            input mode's :data:`~graspsmith.cloth.estimate.gnn.SCREEN_TOP`).
        pair: how the two grasps are paired (``"separation"`` or ``"adjacent"``, mesh models;
            :func:`~graspsmith.cloth.estimate.gnn.predict_grasps`).
        point_cloud: the sample's point cloud (set by the runner; used by point-cloud models).
        camera: the sample's camera (set by the runner).
        model_sha256: the model file's SHA-256 (set on construction; recorded in the
            evaluation's ``run.json``, so a retrained model never resumes an old report).
    """

    model: str = ""
    min_separation: float = 0.2
    grasp_depth: float = 0.003
    screen: bool = False
    pair: str = "separation"
    screen_top: int | None = None
    point_cloud: object | None = None
    camera: object | None = None
    name: str = field(default="gnn", init=False)
    model_sha256: str = field(default="", init=False)

    def __post_init__(self) -> None:
        if not self.model:
            raise ConfigError("the gnn method needs a model file (--model)")
        from pathlib import Path

        from graspsmith.data.integrity import sha256_file

        if Path(self.model).is_file():  # part of the evaluation's fingerprint: a retrained
            object.__setattr__(self, "model_sha256", sha256_file(self.model))  # model is a new run

    def propose(self, state: ClothState, rng: np.random.Generator,
                gripper: ParallelJawGripper, table_z: float = 0.0) -> GraspProposal:
        from graspsmith.cloth.estimate.gnn import load_model_cached, predict_grasps

        est = load_model_cached(self.model)
        pc = None
        if est.input_mode == "pointcloud":
            pc = sample_point_cloud(state, self.point_cloud, self.camera, rng)
        res = predict_grasps(est, state=state, point_cloud=pc, table_z=table_z,
                             min_separation=self.min_separation, grasp_depth=self.grasp_depth,
                             screen_gripper=gripper if self.screen else None, pair=self.pair,
                             screen_top=self.screen_top)
        return GraspProposal(poses=res.poses, target_vertices=res.target_vertices,
                             labels=res.labels)


def make_estimator_method(name: str, **kwargs) -> PCAMethod | GNNMethod:
    """``"pca"`` or ``"gnn"`` with its settings."""
    if name == "pca":
        return PCAMethod(**kwargs)
    if name == "gnn":
        return GNNMethod(**kwargs)
    raise ConfigError(f"unknown estimator {name!r}; known: ('pca', 'gnn')")


__all__ = ["GNNMethod", "PCAMethod", "make_estimator_method", "sample_point_cloud"]
