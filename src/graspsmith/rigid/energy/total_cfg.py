"""Configuration of the full grasp energy (:class:`graspsmith.rigid.energy.total.GraspEnergy`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from graspsmith import validation as check
from graspsmith.backend import Backend, check_backend
from graspsmith.rigid.energy.force_closure_cfg import ForceClosureCfg

ENERGY_TERMS = ("fc", "dis", "pen", "spen", "joints")
PENETRATION_MODELS = ("geoms", "spheres")
SELF_PENETRATION_MODELS = ("geoms", "spheres")


@dataclass(frozen=True)
class EnergyWeights:
    """Weights of the energy terms (reference defaults)."""

    fc: float = 1.0
    dis: float = 100.0
    pen: float = 100.0
    spen: float = 10.0
    joints: float = 1.0

    def __post_init__(self) -> None:
        for name in ENERGY_TERMS:
            check.nonneg(f"energy weight {name}", getattr(self, name))


@dataclass(frozen=True)
class GraspEnergyCfg:
    """Configuration of the full grasp energy.

    Attributes:
        weights: per-term weights.
        force_closure: the E_FC configuration (QP constants, variant for ablations).
        n_object_points: object surface samples tested against the hand (E_pen,
            object-into-hand direction); a subset of ``obj.surface_points``.
        penetration: the hand geometry of E_pen. ``geoms`` (default): the hand's collision
            geoms exactly, as MuJoCo collides them (object points inside the geoms, plus hand
            surface samples inside the object). ``spheres``: the earlier approximation
            (object points inside spheres fitted inside each link), for ablations.
        self_penetration: the hand geometry of E_spen. ``geoms`` (default): the overlap of
            the collision spheres of non-adjacent links plus the depth of each link's surface
            samples inside the collision geoms of every link MuJoCo collides it with
            (:func:`~graspsmith.rigid.energy.penetration.hand_in_hand_energy`; the spheres
            alone miss overlapping finger boxes). ``spheres``: the sphere overlap only (the
            reference's term; what every result before 2026-12-21 used).
        self_geom_scale: with ``self_penetration="geoms"``, multiplies the geom part of
            E_spen (default 1). 10 (a sample inside another link weighed as one inside the
            object) left fewer overlaps but fewer grasps that DexGraspBench's evaluator
            passes (LEAP 13/32, Allegro 5/32, Shadow 22/32 against 14, 10, 24 at 1; mustard
            bottle, seed 0; docs/results_rigid.md).
        hand_sdf: how hand surface samples are tested against the object: ``grid`` (the
            trilinear 64-cube grid, ~2 mm error near the surface; the sampler's default:
            fast) or ``exact`` (the exact mesh distance at the samples the grid puts within
            ``exact_margin`` of the surface; what the final refinement uses).
        exact_margin: with ``hand_sdf="exact"``, the grid pre-selection margin [m].
        backend: compiled kernels or their torch twins for every part of the energy that has
            both (hand points, exact and grid SDF, penetration searches, force closure and
            its QP): ``"auto"`` (compiled on CPU), ``"compiled"`` or ``"torch"``; see
            :mod:`graspsmith.backend`. Not a result-changing choice beyond round-off, except
            the QP's (see :mod:`graspsmith.rigid.energy.qp`).
    """

    weights: EnergyWeights = field(default_factory=EnergyWeights)
    force_closure: ForceClosureCfg = field(default_factory=ForceClosureCfg)
    n_object_points: int = 2500
    penetration: str = "geoms"
    self_penetration: str = "geoms"
    self_geom_scale: float = 1.0
    hand_sdf: str = "grid"
    exact_margin: float = 0.005
    backend: Backend = "auto"

    def __post_init__(self) -> None:
        check.int_at_least("n_object_points", self.n_object_points, 1)
        check.one_of("penetration", self.penetration, PENETRATION_MODELS)
        check.one_of("self_penetration", self.self_penetration, SELF_PENETRATION_MODELS)
        check.nonneg("self_geom_scale", self.self_geom_scale)
        check.one_of("hand_sdf", self.hand_sdf, ("grid", "exact"))
        check.nonneg("exact_margin [m]", self.exact_margin)
        check_backend(self.backend)


__all__ = ["ENERGY_TERMS", "PENETRATION_MODELS", "SELF_PENETRATION_MODELS", "EnergyWeights", "GraspEnergyCfg"]
