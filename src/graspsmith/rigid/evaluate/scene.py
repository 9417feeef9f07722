"""The MuJoCo scene of a grasp test: the run's reduced hand with a free object.

Gravity is off, so the frame does not matter physically: the scene keeps the hand's base
fixed at the origin of ``hand_model.xml`` (its world frame, the frame the stored hand pose
refers to) and puts the object, on a free joint, at the inverse of the stored hand pose.
One compiled model then serves every grasp of a run; forces that the protocol states in the
object frame are rotated into the hand frame.

By default (``actuators="spec"``) the model's own actuators are replaced by one position
servo per independent joint with the stated strength
(:class:`~graspsmith.rigid.evaluate.evaluate_cfg.ServoCfg`); coupled joints follow through
the model's equality constraints. With ``actuators="model"`` the model's actuators stay as
shipped and :class:`~graspsmith.rigid.evaluate.actuators.ControlMap` turns the joint targets
into their controls; the servo's armature floor applies either way. Contact exclusions of
the original model are kept by ``hand_model.xml`` itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import trimesh

from graspsmith.errors import ConfigError, HandModelError
from graspsmith.rigid.evaluate.actuators import ControlMap
from graspsmith.rigid.evaluate.evaluate_cfg import ACTUATOR_SOURCES, ProtocolCfg, ServoCfg
from graspsmith.rigid.evaluate.object_collision import ConvexDecomposition

OBJECT_BODY = "graspsmith_object"


@dataclass
class GraspScene:
    """A compiled test scene.

    Attributes:
        model, data: MuJoCo model and data.
        object_body: body id of the object.
        object_qpos: (7,) qpos addresses of the object's free joint.
        object_dof: (6,) dof addresses of the object's free joint.
        hand_qpos: name -> qpos address of every hand joint.
        servo_joints: (D,) independent joint names, the order of the joint targets.
        object_geoms: (G,) geom ids of the object's convex pieces.
        hand_body_mask: (nbody,) bool, bodies that belong to the hand.
        controls: the map from joint targets to the model's own actuators' controls, or None
            for our servos (one per independent joint: ``ctrl`` is the target itself).
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    object_body: int
    object_qpos: np.ndarray
    object_dof: np.ndarray
    hand_qpos: dict[str, int]
    servo_joints: tuple[str, ...]
    object_geoms: np.ndarray
    hand_body_mask: np.ndarray
    controls: ControlMap | None = None

    def to_ctrl(self, q: np.ndarray) -> np.ndarray:
        """(D,) independent-joint targets [rad or m] -> (nu,) the scene's ``ctrl``."""
        return q if self.controls is None else self.controls(q)

    def hand_object_contacts(self) -> list[tuple[int, float]]:
        """(hand body id, signed distance [m]) of every active hand-object contact."""
        m, d = self.model, self.data
        out = []
        obj = set(int(g) for g in self.object_geoms)
        for c in d.contact[: d.ncon]:
            g1, g2 = int(c.geom1), int(c.geom2)
            if (g1 in obj) == (g2 in obj):
                continue
            hand_geom = g2 if g1 in obj else g1
            out.append((int(m.geom_bodyid[hand_geom]), float(c.dist)))
        return out

    def hand_self_contacts(self) -> list[float]:
        """Signed distance [m] of every active contact between two of the hand's own geoms."""
        d = self.data
        obj = set(int(g) for g in self.object_geoms)
        return [float(c.dist) for c in d.contact[: d.ncon]
                if int(c.geom1) not in obj and int(c.geom2) not in obj]


def _inertia(pieces, mass: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre of mass (3,), principal moments (3,) and their frame quaternion (4,) of the
    union of the convex pieces at uniform density with total ``mass`` [kg]."""
    hulls = [trimesh.Trimesh(v, f, process=False).convex_hull for v, f in pieces]
    vols = np.array([h.volume for h in hulls])
    total = float(vols.sum())
    if not total > 0:
        raise HandModelError("object collision pieces have no volume")
    com = vols @ np.array([h.center_mass for h in hulls]) / total  # (3,) volume-weighted
    inertia = np.zeros((3, 3))
    for h, v in zip(hulls, vols, strict=True):
        m_k = mass * v / total
        I_k = h.moment_inertia * (m_k / max(h.mass, 1e-18))  # about its own centre of mass
        r = h.center_mass - com
        inertia += I_k + m_k * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    w, V = np.linalg.eigh(inertia)
    if np.linalg.det(V) < 0:
        V[:, 0] = -V[:, 0]
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, V.reshape(-1))
    return com, np.maximum(w, 1e-12), q


def build_scene(hand_xml: str | Path, joint_names: tuple[str, ...], obj: ConvexDecomposition,
                protocol: ProtocolCfg, servo: ServoCfg, actuators: str = "spec",
                hand: str | None = None) -> GraspScene:
    """Compile the test scene of one run under one protocol.

    Args:
        hand_xml: the run's ``hand_model.xml``.
        joint_names: (D,) the hand's independent joints (the stored ``joint_names``).
        obj: the object's convex pieces (object frame).
        protocol: contact and solver settings come from it.
        servo: the joint servos (with ``actuators="model"`` only its armature floor is used).
        actuators: ``spec`` (our servos) or ``model`` (the model's own actuators).
        hand: the hand's name, for messages.
    Raises:
        HandModelError: the hand model does not load or lacks a joint, its actuators cannot
            hold the joint targets (``model``), or the scene does not compile.
    """
    if actuators not in ACTUATOR_SOURCES:
        raise ConfigError(f"actuators must be one of {ACTUATOR_SOURCES}, got {actuators!r}")
    try:
        ms = mujoco.MjSpec.from_file(str(hand_xml))
    except Exception as exc:
        raise HandModelError(f"{hand_xml}: MuJoCo cannot load the hand model: {exc}") from exc
    hand_bodies = {b.name for b in ms.bodies}
    controls = None
    if actuators == "model":
        try:
            hand_model = ms.compile()
        except Exception as exc:
            raise HandModelError(f"{hand_xml}: the hand model does not compile: {exc}") from exc
        controls = ControlMap(hand_model, tuple(joint_names), hand)
    ms.option.gravity = [0.0, 0.0, 0.0]
    ms.option.timestep = protocol.timestep
    ms.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    ms.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    ms.option.impratio = 10.0
    ms.option.noslip_iterations = protocol.noslip_iterations
    for j in ms.joints:
        j.armature = max(float(j.armature), servo.armature)
    known = {j.name for j in ms.joints}
    for jn in joint_names:
        if jn not in known:
            raise HandModelError(f"{hand_xml}: no joint {jn!r} (the stored joint_names); joints: {sorted(known)}")
    if controls is None:
        _add_servos(ms, joint_names, servo)
    body = ms.worldbody.add_body()
    body.name = OBJECT_BODY
    body.add_freejoint()
    com, moments, iquat = _inertia(obj.pieces, protocol.object_mass)
    body.explicitinertial = True
    body.mass = protocol.object_mass
    body.ipos = com
    body.iquat = iquat
    body.inertia = moments
    for k, (v, f) in enumerate(obj.pieces):
        mesh = ms.add_mesh()
        mesh.name = f"graspsmith_object_piece_{k}"
        mesh.uservert = np.asarray(v, dtype=np.float32).reshape(-1).tolist()
        mesh.userface = np.asarray(f, dtype=np.int32).reshape(-1).tolist()
        g = body.add_geom()
        g.name = f"graspsmith_object_geom_{k}"
        g.type = mujoco.mjtGeom.mjGEOM_MESH
        g.meshname = mesh.name
        g.contype = 1
        g.conaffinity = 1
        g.condim = protocol.condim
        g.priority = 1  # the object's friction and softness govern hand-object contacts
        g.friction = [protocol.friction, protocol.torsional_friction, 0.0001]
        g.solref = list(protocol.contact_solref)
        g.group = 1
        g.mass = 0.0
        g.density = 0.0
    try:
        m = ms.compile()
    except Exception as exc:
        raise HandModelError(f"{hand_xml}: the test scene does not compile: {exc}") from exc
    d = mujoco.MjData(m)
    ob = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY)
    jnt = int(m.body_jntadr[ob])
    qa, da = int(m.jnt_qposadr[jnt]), int(m.jnt_dofadr[jnt])
    hand_qpos = {m.joint(j).name: int(m.jnt_qposadr[j]) for j in range(m.njnt) if j != jnt}
    geoms = np.flatnonzero(m.geom_bodyid == ob)
    mask = np.array([m.body(b).name in hand_bodies and b != 0 for b in range(m.nbody)])
    return GraspScene(m, d, ob, np.arange(qa, qa + 7), np.arange(da, da + 6), hand_qpos,
                      tuple(joint_names), geoms, mask, controls)


def _add_servos(ms: mujoco.MjSpec, joint_names: tuple[str, ...], servo: ServoCfg) -> None:
    """Replace the model's actuators with one position servo per independent joint."""
    for a in list(ms.actuators):
        ms.delete(a)
    for jn in joint_names:
        j = ms.joint(jn)
        a = ms.add_actuator()
        a.name = f"servo_{jn}"
        a.target = jn
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_position(kp=servo.kp, kv=servo.kv)
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-servo.force_limit, servo.force_limit]
        lo, hi = np.asarray(j.range, dtype=float)
        if hi > lo:
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.ctrlrange = [lo, hi]


def object_pose_in_hand(translation: np.ndarray, quaternion_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The object's pose in the hand-root frame from the stored hand pose in the object frame.

    Args:
        translation: (3,) hand root position in the object frame [m].
        quaternion_wxyz: (4,) hand root orientation in the object frame.
    Returns:
        (3,) position [m] and (4,) wxyz quaternion of the object frame in the hand frame.
    """
    q = np.asarray(quaternion_wxyz, dtype=np.float64)
    q = q / np.linalg.norm(q)
    qi = np.array([q[0], -q[1], -q[2], -q[3]])
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, q)
    R = R.reshape(3, 3)
    return -R.T @ np.asarray(translation, dtype=np.float64), qi


__all__ = ["OBJECT_BODY", "GraspScene", "build_scene", "object_pose_in_hand"]
