"""Cloth grasp-pose estimators: PCA on a partial point cloud, a GraphSAGE GNN.

Public API::

    from graspsmith.cloth.estimate import (
        PCACfg, estimate_grasps, local_pca,        # PCA (pca.py)
        gram_schmidt_frame,                        # the thesis's grasp frame (frame.py)
    )

As evaluation methods they are in :mod:`graspsmith.cloth.methods` (``pca``, ``gnn``).

The GNN (``gnn.py``, ``train.py``) imports torch and torch-geometric on use.
"""

from __future__ import annotations

from graspsmith.cloth.estimate.frame import gram_schmidt_frame, pose_from_thesis_frame
from graspsmith.cloth.estimate.pca import PCACfg, PCAGrasp, estimate_grasps, local_pca
from graspsmith.errors import EstimateInputError, ModelFileError

__all__ = [
    "EstimateInputError",
    "ModelFileError",
    "PCACfg",
    "PCAGrasp",
    "estimate_grasps",
    "gram_schmidt_frame",
    "local_pca",
    "pose_from_thesis_frame",
]
