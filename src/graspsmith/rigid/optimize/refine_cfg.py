"""Configuration of the final refinement phase (``graspsmith.rigid.optimize.refine``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from graspsmith.errors import ConfigError


@dataclass(frozen=True)
class RefineCfg:
    """Attributes:
    n_steps: Adam steps after MALA* (0: no refinement).
    learning_rate: Adam step size (flat pose units: m, 6D rotation, rad).
    pen_scale: multiplies the penetration and self-penetration weights.
    fc_scale: multiplies the force-closure weight.
    dense_steps: Adam steps of the dense phase, for the grasps whose D is still above
        ``target_depth`` after the first ``n_steps`` (0: no dense phase).
    target_depth: D [m] above which a grasp gets the dense phase.
    dense_weight: weight of the dense phase's penetration term (the samples D is measured
        on, :meth:`graspsmith.rigid.penetration_depth.PenetrationGauge.energy`), relative to
        the refinement's penetration weight.
    """

    n_steps: int = 300
    learning_rate: float = 5e-4
    pen_scale: float = 10.0
    fc_scale: float = 10.0
    dense_steps: int = 100
    target_depth: float = 5e-4
    dense_weight: float = 1.0

    def __post_init__(self) -> None:
        if self.n_steps < 0:
            raise ConfigError(f"refine n_steps must be >= 0, got {self.n_steps}")
        for name in ("learning_rate", "pen_scale", "fc_scale"):
            v = getattr(self, name)
            if not (v > 0) or math.isinf(v):
                raise ConfigError(f"refine {name} must be a finite number > 0, got {v}")
        if self.dense_steps < 0:
            raise ConfigError(f"refine dense_steps must be >= 0, got {self.dense_steps}")
        for name in ("target_depth", "dense_weight"):
            v = getattr(self, name)
            if not (v >= 0) or math.isinf(v):
                raise ConfigError(f"refine {name} must be a finite number >= 0, got {v}")

    @staticmethod
    def off() -> RefineCfg:
        return RefineCfg(n_steps=0)


__all__ = ["RefineCfg"]
