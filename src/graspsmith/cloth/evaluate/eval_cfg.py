"""Configuration of a cloth evaluation (:func:`graspsmith.cloth.evaluate.runner.evaluate`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from graspsmith import validation as check
from graspsmith.cloth.evaluate.gripper import ParallelJawGripper
from graspsmith.errors import ConfigError


@dataclass(frozen=True)
class ClothEvalCfg:
    """Settings of a cloth evaluation.

    Attributes:
        engine: cloth simulator backend (:func:`graspsmith.cloth.simulate.get_engine`).
        lift_height: gripper height above the table after the lift [m].
        stretch_width: max distance between the grippers when pulling apart [m].
        settle_time: hold time after the stretch [s].
        max_tension_strain: the engine stops pulling when a pair of vertices held by the two
            grippers is at its rest distance x (1 + this).
        coverage_resolution: raster pixel side of the coverage [m].
        table_z: table top height [m].
        gripper: both arms' gripper.
        seed: base seed; trial randomness derives from (seed, sample id).
        max_trials: evaluate at most this many samples (None: all).
        render: write pictures of the first this-many trials.
    """

    engine: str = "blender"
    lift_height: float = 1.1
    stretch_width: float = 1.0
    settle_time: float = 1.0
    max_tension_strain: float = 0.05
    coverage_resolution: float = 0.005
    table_z: float = 0.0
    gripper: ParallelJawGripper = field(default_factory=ParallelJawGripper)
    seed: int = 0
    max_trials: int | None = None
    render: int = 10

    def __post_init__(self) -> None:
        for name in ("lift_height", "stretch_width", "settle_time", "coverage_resolution"):
            check.positive(f"ClothEvalCfg.{name}", getattr(self, name))
        check.one_of("ClothEvalCfg.engine", self.engine, ("blender", "mujoco"))
        check.in_range("ClothEvalCfg.max_tension_strain", self.max_tension_strain, 0, 1, hi_open=True)
        if self.lift_height <= self.table_z:
            raise ConfigError(f"ClothEvalCfg.lift_height {self.lift_height} must be above table_z {self.table_z}")
        if int(self.seed) != self.seed or self.seed < 0:
            raise ConfigError(f"ClothEvalCfg.seed must be a non-negative int, got {self.seed!r}")
        if self.max_trials is not None and not (int(self.max_trials) == self.max_trials and self.max_trials >= 1):
            raise ConfigError(f"ClothEvalCfg.max_trials must be a positive int or None, got {self.max_trials!r}")
        if not (int(self.render) == self.render and self.render >= 0):
            raise ConfigError(f"ClothEvalCfg.render must be an int >= 0, got {self.render!r}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["gripper"] = self.gripper.to_dict()
        return d


__all__ = ["ClothEvalCfg"]
