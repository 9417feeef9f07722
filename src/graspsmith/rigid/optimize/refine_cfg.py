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
    self_steps: Adam steps of the self-contact phase, for the grasps in which MuJoCo finds a
        hand-hand contact deeper than ``self_target`` after the phases above (0: none). It
        runs with the geom self-penetration term only (``GraspEnergyCfg.self_penetration ==
        "geoms"``), so the ``spheres`` ablation keeps the reference's refinement.
    self_target: MuJoCo hand-hand contact depth [m] above which a grasp gets the phase.
    self_learning_rate: Adam step size of the self-contact phase's joints.
    self_root_scale: the phase's step size of the root pose (translation, rotation),
        relative to ``self_learning_rate`` (0.25: 5e-4, the refinement's; a 2 mm step of the
        root overshoots the contacts).
    self_weight: weight of the phase's dense self-contact energy
        (:meth:`graspsmith.rigid.self_contact_gauge.SelfContactGauge.energy`), relative to the
        refinement's self-penetration weight (so ``spen * pen_scale * self_weight``).
    """

    n_steps: int = 300
    learning_rate: float = 5e-4
    pen_scale: float = 10.0
    fc_scale: float = 10.0
    dense_steps: int = 100
    target_depth: float = 5e-4
    dense_weight: float = 1.0
    self_steps: int = 300
    self_target: float = 1e-3
    self_learning_rate: float = 2e-3
    self_root_scale: float = 0.25
    self_weight: float = 10.0

    def __post_init__(self) -> None:
        if self.n_steps < 0:
            raise ConfigError(f"refine n_steps must be >= 0, got {self.n_steps}")
        for name in ("learning_rate", "pen_scale", "fc_scale", "self_learning_rate"):
            v = getattr(self, name)
            if not (v > 0) or math.isinf(v):
                raise ConfigError(f"refine {name} must be a finite number > 0, got {v}")
        for name in ("dense_steps", "self_steps"):
            if getattr(self, name) < 0:
                raise ConfigError(f"refine {name} must be >= 0, got {getattr(self, name)}")
        for name in ("target_depth", "dense_weight", "self_target", "self_weight", "self_root_scale"):
            v = getattr(self, name)
            if not (v >= 0) or math.isinf(v):
                raise ConfigError(f"refine {name} must be a finite number >= 0, got {v}")

    def progress_phases(self) -> tuple[tuple[str, int], ...]:
        """The refinement's phases as a progress callback counts them: ``(label, steps)``.

        The dense and self-contact phases count twice their steps (a descent, and a second
        descent for the grasps a release moved). A phase that does not run (off, no grasp
        needs it, or the ``spheres`` term) is passed over at once. Empty with no refinement.
        """
        if self.n_steps == 0:
            return ()
        return (("refine", self.n_steps), ("dense", 2 * self.dense_steps), ("self-contact", 2 * self.self_steps))

    @property
    def progress_steps(self) -> int:
        """Steps a progress callback of the refinement is called for (:meth:`progress_phases`)."""
        return sum(n for _, n in self.progress_phases())

    @staticmethod
    def off() -> RefineCfg:
        return RefineCfg(n_steps=0)


__all__ = ["RefineCfg"]
