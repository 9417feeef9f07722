"""Configs of the cloth simulations: material, crumpling, hanging.

Units: metres, seconds, kilograms. Stiffness and damping values are in the simulator's own
(Blender cloth) units; the MuJoCo backend maps them (see :mod:`.mujoco_flex`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from graspsmith import validation as check
from graspsmith.errors import ConfigError


def _check_pos(owner: str, **values: float) -> None:
    for name, v in values.items():
        check.positive(f"{owner}.{name}", v)


@dataclass(frozen=True)
class ClothPhysics:
    """Material and solver settings of one cloth.

    Attributes:
        mass: mass of each vertex [kg], Blender's per-vertex cloth mass. Stiffness and
            damping are in Blender units, so their ratio to this mass sets the behaviour
            (a physical 1.6e-4 kg per vertex with Blender stiffnesses gives a board-stiff,
            air-braked cloth; Blender's cotton preset uses 0.3).
        tension_stiffness: in-plane stretch stiffness (Blender units).
        compression_stiffness: in-plane compression stiffness (Blender units).
        shear_stiffness: shear stiffness (Blender units).
        bending_stiffness: out-of-plane bending stiffness (Blender units).
        air_damping: air drag (Blender units).
        friction: cloth-table friction coefficient (Blender ``cloth_friction``).
        self_collision: cloth-cloth collision on.
        self_distance_min: self-collision distance [m] (set explicitly: Blender's default
            0.015 m stretches edges and slows the solver 9x).
        collision_distance: cloth-table collision distance [m].
        quality: solver substeps per frame.
        collision_quality: collision passes per substep.
        fps: frames per simulated second [1/s].
    """

    mass: float = 0.3
    tension_stiffness: float = 15.0
    compression_stiffness: float = 15.0
    shear_stiffness: float = 5.0
    bending_stiffness: float = 0.5
    air_damping: float = 1.0
    friction: float = 5.0
    self_collision: bool = True
    self_distance_min: float = 0.004
    collision_distance: float = 0.004
    quality: int = 8
    collision_quality: int = 2
    fps: int = 24

    def __post_init__(self) -> None:
        _check_pos(
            "ClothPhysics", mass=self.mass, tension_stiffness=self.tension_stiffness,
            compression_stiffness=self.compression_stiffness,
            shear_stiffness=self.shear_stiffness, bending_stiffness=self.bending_stiffness,
            air_damping=self.air_damping, friction=self.friction,
            self_distance_min=self.self_distance_min,
            collision_distance=self.collision_distance,
        )
        for name, lo, hi in (("quality", 1, 80), ("collision_quality", 1, 20), ("fps", 10, 240)):
            check.int_at_least(f"ClothPhysics.{name}", getattr(self, name), lo)
            check.in_range(f"ClothPhysics.{name}", getattr(self, name), lo, hi)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class CrumpleParams:
    """How a crumpled state is produced: pick a random vertex, lift, release, settle.

    Per sample the material is drawn uniformly from the ranges, the flat cloth is rotated
    by a uniform random yaw about z, one vertex is drawn uniformly, lifted to a height drawn
    from ``lift_height_range`` (with a horizontal drift up to ``max_drift``), held, released
    and left to settle on the table (z = 0). With ``recentre`` the settled cloth is then
    shifted horizontally so that its vertex centroid lies at the origin, under the camera's
    look-at point: the table is an infinite plane, so the shift is exact (the resting state
    is the same one, moved). Without it the cloth lies where it fell: for the large towel a
    median 0.53 m from the origin and up to 1.3 m (50 states of seed 200), and there the
    default camera saw fewer points than of the recentred state (median 0.86 of them;
    fewer than 3/4 on 19 of the 50, fewer than half on 6, none on 1).

    Attributes:
        lift_height_range: (lo, hi) lift height of the picked vertex above the table [m].
        max_drift: max horizontal offset of the lift point [m].
        lift_speed: gripper speed while lifting [m/s].
        hold_time: time held before release [s].
        settle_time: max time after release [s] (stops earlier once still).
        still_speed: the cloth counts as settled when no vertex moves faster [m/s].
        mass_range: (lo, hi) per-vertex mass [kg] (see :class:`ClothPhysics`).
        tension_range: (lo, hi) tension (= compression) stiffness (Blender units).
        bending_range: (lo, hi) bending stiffness (Blender units).
        base: the remaining material/solver settings.
        recentre: shift the settled cloth's centroid to the origin (x, y) (see above).
            Batches written before this option existed were not recentred: their
            ``run.json`` has no ``recentre`` entry and resumes with ``recentre=False``
            (:class:`~graspsmith.cloth.simulate.batch.SimBatchCfg`).
    """

    lift_height_range: tuple[float, float] = (0.5, 1.0)
    max_drift: float = 0.15
    lift_speed: float = 0.6
    hold_time: float = 0.4
    settle_time: float = 3.0
    still_speed: float = 0.02
    mass_range: tuple[float, float] = (0.2, 0.5)
    tension_range: tuple[float, float] = (10.0, 30.0)
    bending_range: tuple[float, float] = (0.05, 1.0)
    base: ClothPhysics = field(default_factory=ClothPhysics)
    recentre: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.recentre, bool):
            raise ConfigError(f"CrumpleParams.recentre must be a bool, got {self.recentre!r}")
        for name in ("lift_height_range", "mass_range", "tension_range", "bending_range"):
            check.ordered_pair(f"CrumpleParams.{name}", getattr(self, name))
        if self.lift_height_range[0] <= 0.05:
            raise ConfigError(
                f"CrumpleParams.lift_height_range must start above 0.05 m, got {self.lift_height_range}"
            )
        if self.mass_range[0] <= 0 or self.tension_range[0] <= 0 or self.bending_range[0] <= 0:
            raise ConfigError("CrumpleParams mass/tension/bending ranges must be > 0")
        check.nonneg("CrumpleParams.max_drift", self.max_drift)
        _check_pos("CrumpleParams", lift_speed=self.lift_speed, hold_time=self.hold_time,
                   settle_time=self.settle_time, still_speed=self.still_speed)

    def sample_physics(self, rng: np.random.Generator) -> ClothPhysics:
        """Draw one material from the ranges (other settings from ``base``)."""
        d = self.base.to_dict()
        d["mass"] = float(rng.uniform(*self.mass_range))
        d["tension_stiffness"] = d["compression_stiffness"] = float(rng.uniform(*self.tension_range))
        d["bending_stiffness"] = float(rng.uniform(*self.bending_range))
        return ClothPhysics(**d)

    def to_dict(self) -> dict:
        return asdict(self)


__all__ = ["ClothPhysics", "CrumpleParams"]
