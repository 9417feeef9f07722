"""Configuration of one grasp-synthesis run (hand × object × grasp type)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from graspsmith import validation as check
from graspsmith.errors import ConfigError
from graspsmith.grasp_types import check_grasp_type
from graspsmith.rigid.energy.total_cfg import GraspEnergyCfg
from graspsmith.rigid.optimize.init_cfg import InitCfg
from graspsmith.rigid.optimize.mala_cfg import MalaCfg
from graspsmith.rigid.optimize.refine_cfg import RefineCfg
from graspsmith.rigid.stages import StageCfg

#: Largest ``num_grasps`` and ``batch_size`` accepted (refused when the config is made, so
#: before anything is allocated or written; a batch holds about 20 kB per grasp in float64
#: while it is optimised).
MAX_NUM_GRASPS = 100_000_000
MAX_BATCH_SIZE = 1_000_000


def check_plausible_size(name: str, value: int, limit: int = MAX_NUM_GRASPS) -> None:
    """Refuse a size no machine can hold.

    Raises:
        ConfigError: ``value`` above ``limit`` (the message shows both).
    """
    if value > limit:
        raise ConfigError(f"{name} {value} is implausible (at most {limit:,}; split larger sets "
                          "with `graspsmith rigid dataset`)")


@dataclass(frozen=True)
class SynthesisCfg:
    """Everything that determines a run's results.

    Attributes:
        hand: registered hand name or path to a hand metadata YAML.
        object: object spec (mesh path, ``ycb:<name>``, ``primitive:<shape>``).
        scale: uniform object scale factor.
        grasp_type: ``power`` | ``precision`` | ``pinch``.
        num_grasps: grasps to generate (N).
        batch_size: grasps optimised together (MALA* statistics are per batch); N is
            split into ceil(N / batch_size) batches, each a resumable shard.
        n_contacts: contacts per grasp (C).
        seed: master seed; batch k uses seed + k.
        dtype: ``float32`` or ``float64``.
        checkpoint_every: steps between optimiser checkpoints (0: none).
        stages: distances of the stored pregrasp and squeeze configurations.
        refine: the final refinement phase after MALA* (part of the default run).
    """

    hand: str = "allegro"
    object: str = "ycb:006_mustard_bottle"
    scale: float = 1.0
    grasp_type: str = "power"
    num_grasps: int = 32
    batch_size: int = 32
    n_contacts: int = 12
    seed: int = 0
    dtype: str = "float32"
    checkpoint_every: int = 500
    mala: MalaCfg = field(default_factory=MalaCfg)
    energy: GraspEnergyCfg = field(default_factory=GraspEnergyCfg)
    init: InitCfg = field(default_factory=InitCfg)
    stages: StageCfg = field(default_factory=StageCfg)
    refine: RefineCfg = field(default_factory=RefineCfg)

    def __post_init__(self) -> None:
        check_grasp_type(self.grasp_type)
        check.int_at_least("num_grasps", self.num_grasps, 1)
        check.int_at_least("batch_size (MALA* needs batch statistics)", self.batch_size, 2)
        check_plausible_size("num_grasps", self.num_grasps)
        check_plausible_size("batch_size", self.batch_size, MAX_BATCH_SIZE)
        check.int_at_least("n_contacts", self.n_contacts, 1)
        check.positive("scale", self.scale)
        check.int_at_least("seed", self.seed, 0)
        check.one_of("dtype", self.dtype, ("float32", "float64"))
        check.int_at_least("checkpoint_every", self.checkpoint_every, 0)

    @property
    def n_batches(self) -> int:
        return -(-self.num_grasps // self.batch_size)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["stages"] = self.stages.to_dict()  # a default squeeze keeps earlier fingerprints
        return d


__all__ = ["MAX_BATCH_SIZE", "MAX_NUM_GRASPS", "SynthesisCfg", "check_plausible_size"]
