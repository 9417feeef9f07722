"""Configuration of the physics evaluation of grasps (MuJoCo disturbance tests).

Two named protocols (see ``docs/metrics.md``):

* ``graspqp`` -- the GraspQP paper's test: gravity off, a 0.2 kg object, 3 N along
  +-x, +-y, +-z in turn from the same squeezed state, 0.5 s each, failure when the centre
  of mass moves more than 3 cm. A grasp succeeds when all six directions hold.
* ``dexgraspbench`` -- the public MuJoCo benchmark's test (its published code, read for
  the protocol): for each of the six directions the scene is reset and the free object is
  grasped anew, pregrasp -> grasp -> squeeze (0.4 s per stage), then a force of 10 x the
  object's mass (0.1 kg) pushes for 2 s; friction 0.6 with torsional friction (condim 4),
  time step 4 ms; failure beyond 5 cm or 15 degrees. Grasps whose hand sinks more than
  1 cm into the object at the pregrasp, or whose own fingers overlap by more than 1 cm
  there (a hand-hand contact, as its filter counts every contact), are filtered (failures
  with the reason ``initial penetration too deep``).
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING

from graspsmith.errors import ConfigError
from graspsmith.validation import nonneg as _nonneg
from graspsmith.validation import positive as _positive

if TYPE_CHECKING:
    from graspsmith.hands.spec import HandSpec

log = logging.getLogger(__name__)

PROTOCOLS = ("graspqp", "dexgraspbench")

#: ``EvaluateCfg.actuators``: our stated servos (``spec``) or the hand model's own (``model``).
ACTUATOR_SOURCES = ("spec", "model")


@dataclass(frozen=True)
class ServoCfg:
    """Joint position servos of the evaluated hand (they replace the model's actuators
    unless ``EvaluateCfg.actuators`` is ``model``; then only ``armature`` is used).

    Each hand states its own in its spec (``servo`` in the YAML, see :func:`servo_for`).
    One position servo per independent joint, ``tau = clip(kp (q* - q) - kv qdot, +-force)``;
    coupled joints follow through the model's equality constraints.

    Attributes:
        kp: stiffness [N m / rad] (or [N / m] for slide joints).
        kv: damping [N m s / rad].
        force_limit: torque limit per joint [N m] (or [N]): the hand's real strength.
        armature: least rotor inertia of every hand joint [kg m^2] (a geared motor's reflected
            inertia; the hand models carry none, and without it MuJoCo diverges under a
            servo on their few-gram finger links).
    """

    kp: float = 5.0
    kv: float = 0.1
    force_limit: float = 0.7
    armature: float = 0.001

    def __post_init__(self) -> None:
        _positive("servo kp", self.kp)
        _nonneg("servo kv", self.kv)
        _positive("servo force_limit", self.force_limit)
        _nonneg("servo armature", self.armature)


def servo_for(spec: HandSpec) -> ServoCfg:
    """The servo a hand's spec states (its YAML ``servo`` block, docs/hands.md).

    A spec without a ``servo`` block gets the default :class:`ServoCfg` (kp 5, 0.7 N m),
    with a logged warning: the outcome of the squeeze depends on it.

    Raises:
        ConfigError: the stated values are out of range.
    """
    if spec.servo is None:
        log.warning("hand %r (%s) states no servo limits; evaluating with the default servo %s "
                    "(add a 'servo' block to its YAML, docs/hands.md)", spec.name, spec.yaml_path,
                    ServoCfg())
        return ServoCfg()
    return ServoCfg(**dict(spec.servo))


@dataclass(frozen=True)
class ProtocolCfg:
    """One disturbance-test protocol.

    Attributes:
        name: ``graspqp`` | ``dexgraspbench``.
        force: external force magnitude [N] (``None``: ``force_per_kg x object_mass``).
        force_per_kg: with ``force=None``, the force per kg of object [N / kg].
        push_time: duration of each push [s].
        max_translation: failure when the object's centre of mass moves farther [m].
        max_rotation: failure when the object turns by more than this [rad] (``inf``: off).
        object_mass: object mass [kg] (inertia from the mesh at uniform density).
        friction: sliding friction coefficient of the hand-object contacts.
        squeeze_scale: multiplies the squeeze offset (0: hold at the grasp, 1: as stored).
        use_pregrasp: start at the pregrasp and move to the grasp (else start at the grasp).
        max_initial_penetration: grasps deeper than this at the first simulated pose
            (the pregrasp with ``use_pregrasp``, else the grasp) are filtered [m]
            (``inf``: none filtered).
        self_contacts_in_filter: the depth of that filter also counts contacts between the
            hand's own geoms (DexGraspBench's filter counts every contact), not only
            hand-object contacts.
        approach_time, close_time, squeeze_time: stage durations [s].
        hold_object: the object is held still (pose and velocity reset every step) until
            the push starts; else it floats free from the start.
        regrasp_per_direction: each direction starts from a fresh scene and grasps anew
            (else every direction starts from the same squeezed state).
        timestep: MuJoCo time step [s].
        contact_solref: ``(timeconst [s], dampratio)`` of the hand-object contacts.
        condim: contact dimensionality of the hand-object contacts (3: sliding friction,
            4: plus torsional).
        torsional_friction: torsional friction coefficient [m] (used with ``condim >= 4``).
        noslip_iterations: MuJoCo noslip solver iterations (0: off).
    """

    name: str = "graspqp"
    force: float | None = 3.0
    force_per_kg: float = 10.0
    push_time: float = 0.5
    max_translation: float = 0.03
    max_rotation: float = math.inf
    object_mass: float = 0.2
    friction: float = 1.0
    squeeze_scale: float = 1.0
    use_pregrasp: bool = False
    max_initial_penetration: float = math.inf
    self_contacts_in_filter: bool = False
    approach_time: float = 0.0
    close_time: float = 0.2
    squeeze_time: float = 0.3
    hold_object: bool = True
    regrasp_per_direction: bool = False
    timestep: float = 0.002
    contact_solref: tuple[float, float] = (0.004, 1.0)
    condim: int = 3
    torsional_friction: float = 0.005
    noslip_iterations: int = 0

    def __post_init__(self) -> None:
        if self.name not in PROTOCOLS:
            raise ConfigError(f"protocol must be one of {PROTOCOLS}, got {self.name!r}")
        if self.force is not None:
            _positive("force", self.force)
        _positive("force_per_kg", self.force_per_kg)
        _positive("push_time", self.push_time)
        _positive("max_translation", self.max_translation)
        if not self.max_rotation > 0:
            raise ConfigError(f"max_rotation must be > 0 (inf: off), got {self.max_rotation}")
        _positive("object_mass", self.object_mass)
        _nonneg("friction", self.friction)
        _nonneg("squeeze_scale", self.squeeze_scale)
        if not self.max_initial_penetration > 0:
            raise ConfigError(f"max_initial_penetration must be > 0, got {self.max_initial_penetration}")
        for n in ("approach_time", "close_time", "squeeze_time"):
            _nonneg(n, getattr(self, n))
        _positive("timestep", self.timestep)
        if self.condim not in (1, 3, 4, 6):
            raise ConfigError(f"condim must be 1, 3, 4 or 6, got {self.condim}")
        _nonneg("torsional_friction", self.torsional_friction)
        if self.noslip_iterations < 0:
            raise ConfigError(f"noslip_iterations must be >= 0, got {self.noslip_iterations}")
        tc, dr = self.contact_solref
        _positive("contact_solref timeconst", tc)
        _positive("contact_solref dampratio", dr)
        if tc < 2 * self.timestep:
            raise ConfigError(f"contact_solref timeconst {tc} must be >= 2 x timestep ({self.timestep})")

    def force_magnitude(self) -> float:
        """The push [N]."""
        return float(self.force) if self.force is not None else self.force_per_kg * self.object_mass

    @classmethod
    def graspqp(cls, **kw) -> ProtocolCfg:
        """The GraspQP paper's protocol (3 N, 0.2 kg, 0.5 s, 3 cm)."""
        return replace(cls(), **kw)

    @classmethod
    def dexgraspbench(cls, **kw) -> ProtocolCfg:
        """DexGraspBench's protocol (pregrasp -> grasp -> squeeze anew per direction,
        10 x mass for 2 s, mu 0.6, 5 cm / 15 deg)."""
        base = cls(name="dexgraspbench", force=None, force_per_kg=10.0, push_time=2.0,
                   max_translation=0.05, max_rotation=math.radians(15.0), object_mass=0.1,
                   friction=0.6, use_pregrasp=True, max_initial_penetration=0.01,
                   self_contacts_in_filter=True,
                   approach_time=0.4, close_time=0.0, squeeze_time=0.4, hold_object=False,
                   regrasp_per_direction=True, timestep=0.004, contact_solref=(0.008, 1.0),
                   condim=4, torsional_friction=0.02, noslip_iterations=2)
        return replace(base, **kw)

    @classmethod
    def named(cls, name: str, **kw) -> ProtocolCfg:
        if name == "graspqp":
            return cls.graspqp(**kw)
        if name == "dexgraspbench":
            return cls.dexgraspbench(**kw)
        raise ConfigError(f"protocol must be one of {PROTOCOLS}, got {name!r}")

    def to_dict(self) -> dict:
        """JSON-able fields (``inf`` as null). ``self_contacts_in_filter`` appears only when
        set: a protocol without it keeps the fingerprint of earlier versions, so its reports
        resume, and a ``dexgraspbench`` report made before it (whose filter did not count
        hand-hand contacts) is refused as a different configuration."""
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, float) and math.isinf(v):
                d[k] = None  # JSON: inf -> null (off)
        if not d["self_contacts_in_filter"]:
            del d["self_contacts_in_filter"]
        return d


@dataclass(frozen=True)
class EvaluateCfg:
    """What ``rigid evaluate`` runs.

    Attributes:
        protocols: the protocols, each reported separately.
        coacd_threshold: CoACD concavity threshold of the object's convex decomposition.
        convex_tolerance: a mesh whose hull adds less than this volume fraction is used as
            one convex piece (no decomposition).
        workers: parallel processes (grasps are split between them).
        servo_override: a servo used for every hand instead of its spec's (:func:`servo_for`).
        actuators: ``spec``: the model's actuators are replaced by the servos (the spec's or
            ``servo_override``); ``model``: the hand model's own actuators as shipped drive
            the joint targets (:mod:`~graspsmith.rigid.evaluate.actuators`; only the servo's
            armature floor is used).
    """

    protocols: tuple[ProtocolCfg, ...] = field(
        default_factory=lambda: (ProtocolCfg.graspqp(), ProtocolCfg.dexgraspbench()))
    coacd_threshold: float = 0.03
    convex_tolerance: float = 0.01
    workers: int = 1
    servo_override: ServoCfg | None = None
    actuators: str = "spec"

    def __post_init__(self) -> None:
        if self.actuators not in ACTUATOR_SOURCES:
            raise ConfigError(f"actuators must be one of {ACTUATOR_SOURCES}, got {self.actuators!r}")
        if not self.protocols:
            raise ConfigError("at least one protocol is needed")
        names = [p.name for p in self.protocols]
        if len(set(names)) != len(names):
            raise ConfigError(f"protocol names repeat: {names}")
        _positive("coacd_threshold", self.coacd_threshold)
        _nonneg("convex_tolerance", self.convex_tolerance)
        if self.workers < 1:
            raise ConfigError(f"workers must be >= 1, got {self.workers}")

    def to_dict(self) -> dict:
        """The report's ``config`` (and its resume fingerprint). ``actuators`` appears only
        when it is ``model``: a default report's fingerprint is that of earlier versions, so
        they resume."""
        d = {
            "protocols": [p.to_dict() for p in self.protocols],
            "coacd_threshold": self.coacd_threshold,
            "convex_tolerance": self.convex_tolerance,
            "servo_override": None if self.servo_override is None else asdict(self.servo_override),
        }
        if self.actuators != "spec":
            d["actuators"] = self.actuators
        return d


__all__ = ["ACTUATOR_SOURCES", "PROTOCOLS", "EvaluateCfg", "ProtocolCfg", "ServoCfg", "servo_for"]
