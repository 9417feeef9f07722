"""Configuration of a whole dataset: objects x hands x grasp types, split into work units."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
from dataclasses import dataclass, field

from graspsmith import validation as check
from graspsmith.errors import ConfigError
from graspsmith.grasp_types import check_grasp_type
from graspsmith.rigid.evaluate.evaluate_cfg import EvaluateCfg, ProtocolCfg
from graspsmith.rigid.synthesize_cfg import SynthesisCfg, check_plausible_size


def _default_evaluation() -> EvaluateCfg:
    return EvaluateCfg(protocols=(ProtocolCfg.graspqp(),))


@dataclass(frozen=True)
class UnitSpec:
    """One work unit: (object, hand, grasp type, seed chunk).

    Attributes:
        key: unique name, also the unit's directory name under ``DATASET/units``.
        object, hand, grasp_type: what the unit grasps, with which hand, how.
        chunk: index of the seed chunk within (object, hand, grasp type).
        cfg: the unit's full synthesis configuration (its ``seed`` and ``num_grasps``).
    """

    key: str
    object: str
    hand: str
    grasp_type: str
    chunk: int
    cfg: SynthesisCfg


@dataclass(frozen=True)
class DatasetCfg:
    """Everything that determines a dataset's grasps (its fingerprint).

    Attributes:
        objects: object specs (mesh paths, ``ycb:<name>``, ``primitive:<shape>``).
        hands: hand names or hand YAML paths.
        grasp_types: grasp types, each of :data:`graspsmith.grasp_types.GRASP_TYPES`.
        grasps_per_object: grasps per (object, hand, grasp type).
        grasps_per_unit: grasps per work unit (the seed chunk); a multiple of
            ``base.batch_size`` makes the chunks' batches exactly the batches of one big
            run (chunk c starts at seed ``base.seed + c * batches per unit``).
        base: template of every unit's synthesis (``hand``, ``object``, ``grasp_type``,
            ``num_grasps`` and ``seed`` are set per unit).
        evaluation: the physics evaluation run on a unit with ``--evaluate``.
    """

    objects: tuple[str, ...]
    hands: tuple[str, ...]
    grasp_types: tuple[str, ...] = ("power",)
    grasps_per_object: int = 32
    grasps_per_unit: int = 32
    base: SynthesisCfg = field(default_factory=SynthesisCfg)
    evaluation: EvaluateCfg = field(default_factory=_default_evaluation)

    def __post_init__(self) -> None:
        for name in ("objects", "hands", "grasp_types"):
            value = getattr(self, name)
            if not value:
                raise ConfigError(f"{name} must not be empty, got {value!r}")
            if len(set(value)) != len(value):
                raise ConfigError(f"{name} repeat: {list(value)}")
        for gt in self.grasp_types:
            check_grasp_type(gt)
        check.int_at_least("grasps_per_object", self.grasps_per_object, 1)
        check.int_at_least("grasps_per_unit", self.grasps_per_unit, 1)
        check_plausible_size("grasps_per_object", self.grasps_per_object)
        check_plausible_size("grasps_per_unit", self.grasps_per_unit)

    @property
    def batches_per_unit(self) -> int:
        return -(-self.grasps_per_unit // self.base.batch_size)

    def units(self) -> list[UnitSpec]:
        """Every work unit, in a fixed order (object, hand, grasp type, chunk)."""
        out: list[UnitSpec] = []
        n_chunks = -(-self.grasps_per_object // self.grasps_per_unit)
        for obj in self.objects:
            for hand in self.hands:
                for gt in self.grasp_types:
                    for c in range(n_chunks):
                        n = min(self.grasps_per_unit, self.grasps_per_object - c * self.grasps_per_unit)
                        cfg = dataclasses.replace(
                            self.base, hand=hand, object=obj, grasp_type=gt, num_grasps=n,
                            batch_size=min(self.base.batch_size, max(n, 2)),
                            seed=self.base.seed + c * self.batches_per_unit)
                        out.append(UnitSpec(unit_key(obj, hand, gt, c), obj, hand, gt, c, cfg))
        return out

    def to_dict(self) -> dict:
        """JSON-normalised (tuples as lists), as stored in ``run.json``."""
        return json.loads(json.dumps({"objects": list(self.objects), "hands": list(self.hands),
                "grasp_types": list(self.grasp_types), "grasps_per_object": self.grasps_per_object,
                "grasps_per_unit": self.grasps_per_unit, "base": self.base.to_dict(),
                "evaluation": self.evaluation.to_dict()}, default=str))


def _slug(text: str, n: int = 40) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", text).strip("-.")[-n:] or "x"


def unit_key(obj: str, hand: str, grasp_type: str, chunk: int) -> str:
    """A file-name-safe unique key: readable slugs plus a hash of the exact specs."""
    digest = hashlib.sha256(f"{obj}\0{hand}".encode()).hexdigest()[:8]
    return f"{_slug(obj)}__{_slug(hand, 24)}__{grasp_type}__c{chunk:04d}__{digest}"


__all__ = ["DatasetCfg", "UnitSpec", "unit_key"]
