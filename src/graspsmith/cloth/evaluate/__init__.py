"""Dual-arm cloth evaluation: grasp check, coverage, trial runner, metrics.

Public API::

    from graspsmith.cloth.evaluate import (
        ParallelJawGripper, GraspPose, check_grasp, GraspCheck,      # gripper + grasp success
        unfolded_area_ratio, projected_area,                          # coverage
        ClothEvalCfg, EvalSample, evaluate, EvalReport, TrialRecord,  # trial runner
        iter_samples, compute_metrics,
    )

The grasp methods (random, oracle, pca, gnn, and any registered from outside) are in
:mod:`graspsmith.cloth.methods`. Pictures are in :mod:`graspsmith.cloth.evaluate.render`
(imports matplotlib on use). The names are imported on first use, so that importing one
module of this package (the gripper, the grasp check) does not import the runner.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from graspsmith.cloth.evaluate.coverage import projected_area, unfolded_area_ratio
    from graspsmith.cloth.evaluate.eval_cfg import ClothEvalCfg
    from graspsmith.cloth.evaluate.grasp import GraspCheck, check_grasp
    from graspsmith.cloth.evaluate.gripper import GraspPose, ParallelJawGripper
    from graspsmith.cloth.evaluate.metrics import compute_metrics
    from graspsmith.cloth.evaluate.records import EvalReport, EvalSample, TrialRecord
    from graspsmith.cloth.evaluate.runner import evaluate
    from graspsmith.cloth.evaluate.samples import iter_samples

_WHERE = {
    "projected_area": "coverage",
    "unfolded_area_ratio": "coverage",
    "ClothEvalCfg": "eval_cfg",
    "GraspCheck": "grasp",
    "check_grasp": "grasp",
    "GraspPose": "gripper",
    "ParallelJawGripper": "gripper",
    "compute_metrics": "metrics",
    "EvalReport": "records",
    "EvalSample": "records",
    "TrialRecord": "records",
    "evaluate": "runner",
    "iter_samples": "samples",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "ClothEvalCfg",
    "EvalReport",
    "EvalSample",
    "GraspCheck",
    "GraspPose",
    "ParallelJawGripper",
    "TrialRecord",
    "check_grasp",
    "compute_metrics",
    "evaluate",
    "iter_samples",
    "projected_area",
    "unfolded_area_ratio",
]
