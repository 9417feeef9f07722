"""One grasp under one protocol: stages, release, six pushes (see ``evaluate_cfg``)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from graspsmith.rigid.evaluate.evaluate_cfg import ProtocolCfg
from graspsmith.rigid.evaluate.scene import GraspScene, object_pose_in_hand

#: The push directions, object frame, in this order.
DIRECTIONS = ("+x", "-x", "+y", "-y", "+z", "-z")
_UNIT = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64)

#: Failure reasons (``ok`` for a success).
REASONS = ("ok", "never in contact", "initial penetration too deep", "slipped", "simulator unstable")

#: Displacement is checked every this many seconds during a push.
CHECK_EVERY = 0.02

#: Called after every simulation step with the stage's name ("approach", "close",
#: "squeeze", "push +x", ...); it may read ``scene.data`` but must not change it (the
#: viewer, :mod:`~graspsmith.rigid.evaluate.view`, records or shows frames with it).
StepObserver = Callable[[str], None]


@dataclass
class GraspInput:
    """What a trial needs of one stored grasp.

    Attributes:
        grasp_id: the stored id.
        translation: (3,) hand root in the object frame [m]; quaternion_wxyz: (4,).
        qpos: name -> value of every hand joint at the grasp [rad or m].
        pregrasp, grasp, squeeze: (D,) independent-joint targets of the three stages.
        pregrasp_qpos: name -> value of every hand joint at the pregrasp (start of the
            approach), or None when the stages are not stored.
    """

    grasp_id: int
    translation: np.ndarray
    quaternion_wxyz: np.ndarray
    qpos: dict[str, float]
    pregrasp: np.ndarray
    grasp: np.ndarray
    squeeze: np.ndarray
    pregrasp_qpos: dict[str, float] | None = None


@dataclass
class TrialResult:
    """Outcome of one grasp under one protocol.

    Attributes:
        grasp_id: the stored id.
        success: all six directions held.
        success_any_axis: for each axis, at least one of its two directions held.
        held: (6,) bool per direction (:data:`DIRECTIONS`).
        displacement: (6,) largest centre-of-mass displacement during each push [m].
        rotation: (6,) largest rotation of the object during each push [rad].
        reason: one of :data:`REASONS`.
        initial_penetration: deepest hand-object contact in MuJoCo at the first simulated
            pose [m] (>= 0).
        self_penetration: deepest contact between two of the hand's own geoms at the first
            simulated pose [m] (>= 0; the pregrasp under ``use_pregrasp``, else the grasp).
            With ``self_contacts_in_filter`` the initial-penetration filter tests the larger
            of the two.
        n_contacts: hand-object contacts after the squeeze (before the first push).
        n_contact_links: distinct hand links among them.
    """

    grasp_id: int
    success: bool
    success_any_axis: bool
    held: np.ndarray
    displacement: np.ndarray
    rotation: np.ndarray
    reason: str
    initial_penetration: float
    n_contacts: int
    n_contact_links: int
    self_penetration: float = 0.0
    extra: dict = field(default_factory=dict)


def set_grasp_pose(scene: GraspScene, g: GraspInput, qpos: dict[str, float] | None = None) -> None:
    """Reset ``scene.data`` and place grasp ``g``: the hand base stays at the scene origin,
    the hand joints take ``qpos`` (default ``g.qpos``, the grasp configuration), and the
    object's free joint takes the inverse of the stored hand pose. Positions only: call
    ``mujoco.mj_forward`` before reading derived quantities.

    Args:
        scene: the test scene; its ``data`` is overwritten.
        g: the grasp.
        qpos: name -> value of hand joints [rad or m]; names the scene lacks are ignored.
    """
    m, d = scene.model, scene.data
    qpos = g.qpos if qpos is None else qpos
    mujoco.mj_resetData(m, d)
    for name, v in qpos.items():
        adr = scene.hand_qpos.get(name)
        if adr is not None:
            d.qpos[adr] = v
    p, q = object_pose_in_hand(g.translation, g.quaternion_wxyz)
    d.qpos[scene.object_qpos[:3]] = p
    d.qpos[scene.object_qpos[3:]] = q


def _hold(scene: GraspScene, pose: np.ndarray) -> None:
    d = scene.data
    d.qpos[scene.object_qpos] = pose
    d.qvel[scene.object_dof] = 0.0


def _run_stage(scene: GraspScene, start: np.ndarray, end: np.ndarray, duration: float,
               hold: np.ndarray | None, observe: StepObserver | None = None, stage: str = "") -> bool:
    """Interpolate the controls (:meth:`GraspScene.to_ctrl`) from ``start`` to ``end`` over
    ``duration`` [s]; returns False when the simulation diverges."""
    m, d = scene.model, scene.data
    n = max(1, int(round(duration / m.opt.timestep))) if duration > 0 else 0
    for i in range(n):
        a = (i + 1) / n
        d.ctrl[:] = (1 - a) * start + a * end
        if hold is not None:
            _hold(scene, hold)
        mujoco.mj_step(m, d)
        if observe is not None:
            observe(stage)
        if not np.isfinite(d.qacc).all():
            return False
    if hold is not None:
        _hold(scene, hold)
    return True


def _diverged(d: mujoco.MjData) -> bool:
    return bool(d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0) or not np.isfinite(d.qpos).all()


def _angle(q0: np.ndarray, q1: np.ndarray) -> float:
    c = abs(float(np.dot(q0, q1))) / (np.linalg.norm(q0) * np.linalg.norm(q1))
    return 2.0 * math.acos(min(1.0, float(c)))


def _grasp_into(scene: GraspScene, g: GraspInput, proto: ProtocolCfg,
                observe: StepObserver | None = None) -> tuple[bool, float, float]:
    """Reset, then run the stages up to the squeezed state. Returns (stable, deepest
    hand-object contact [m], deepest hand-hand contact [m]) at the first simulated pose."""
    m, d = scene.model, scene.data
    start_qpos = g.pregrasp_qpos if proto.use_pregrasp and g.pregrasp_qpos is not None else g.qpos
    set_grasp_pose(scene, g, start_qpos)
    mujoco.mj_forward(m, d)
    pen = max([0.0] + [-dist for _, dist in scene.hand_object_contacts()])
    self_pen = max([0.0] + [-dist for dist in scene.hand_self_contacts()])
    hold = d.qpos[scene.object_qpos].copy() if proto.hold_object else None
    squeeze = scene.to_ctrl(g.grasp + proto.squeeze_scale * (g.squeeze - g.grasp))
    grasp = scene.to_ctrl(g.grasp)
    ok = True
    if proto.use_pregrasp and g.pregrasp_qpos is not None:
        pregrasp = scene.to_ctrl(g.pregrasp)
        d.ctrl[:] = pregrasp
        ok = _run_stage(scene, pregrasp, grasp, proto.approach_time, hold, observe, "approach")
    d.ctrl[:] = grasp
    ok = ok and _run_stage(scene, grasp, grasp, proto.close_time, hold, observe, "close")
    ok = ok and _run_stage(scene, grasp, squeeze, proto.squeeze_time, hold, observe, "squeeze")
    return ok and not _diverged(d), pen, self_pen


def run_trial(scene: GraspScene, g: GraspInput, proto: ProtocolCfg,
              observe: StepObserver | None = None) -> TrialResult:
    """Run one grasp under ``proto`` in ``scene`` (built for this protocol).

    Args:
        observe: called after every simulation step (:data:`StepObserver`); it does not
            change the outcome.
    """
    m, d = scene.model, scene.data
    held = np.zeros(6, dtype=bool)
    disp = np.full(6, np.nan)
    rot = np.full(6, np.nan)
    R_oh = np.zeros(9)  # object frame -> hand frame (the scene's world)
    mujoco.mju_quat2Mat(R_oh, object_pose_in_hand(g.translation, g.quaternion_wxyz)[1])
    R_oh = R_oh.reshape(3, 3)
    force = proto.force_magnitude()
    n_push = max(1, int(round(proto.push_time / m.opt.timestep)))
    check = max(1, int(round(CHECK_EVERY / m.opt.timestep)))
    ob = scene.object_body

    def result(reason: str, pen: float, nc: int = 0, nl: int = 0) -> TrialResult:
        tested = reason in ("ok", "slipped")
        pairs = tested and bool(held.reshape(3, 2).any(axis=1).all())
        return TrialResult(g.grasp_id, tested and bool(held.all()), pairs, held.copy(), disp.copy(),
                           rot.copy(), reason, float(pen), int(nc), int(nl), float(self_pen0))

    state = None
    pen0 = self_pen0 = 0.0
    nc = nl = 0
    unstable = False
    for k in range(6):
        if k == 0 or proto.regrasp_per_direction:
            stable, pen, self_pen = _grasp_into(scene, g, proto, observe)
            if k == 0:
                pen0, self_pen0 = pen, self_pen
                filtered = max(pen, self_pen) if proto.self_contacts_in_filter else pen
                if filtered > proto.max_initial_penetration:
                    return result("initial penetration too deep", pen)
                contacts = scene.hand_object_contacts()
                nc, nl = len(contacts), len({b for b, _ in contacts})
                if not stable:
                    return result("simulator unstable", pen)
                if nc == 0:
                    return result("never in contact", pen)
            if not stable:
                unstable = True
                break
            state_size = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_PHYSICS)
            state = np.empty(state_size)
            mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_PHYSICS)
        else:
            assert state is not None
            mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_PHYSICS)
            mujoco.mj_forward(m, d)
        com0 = d.xipos[ob].copy()
        quat0 = d.xquat[ob].copy()
        f_hand = R_oh @ (force * _UNIT[k])
        worst_d = worst_r = 0.0
        ok = True
        for i in range(n_push):
            d.xfrc_applied[ob, :3] = f_hand
            mujoco.mj_step(m, d)
            if observe is not None:
                observe(f"push {DIRECTIONS[k]}")
            if (i + 1) % check == 0 or i == n_push - 1:
                if _diverged(d):
                    unstable = True
                    ok = False
                    break
                worst_d = max(worst_d, float(np.linalg.norm(d.xipos[ob] - com0)))
                worst_r = max(worst_r, _angle(quat0, d.xquat[ob]))
                if worst_d > proto.max_translation or worst_r > proto.max_rotation:
                    ok = False
                    break
        d.xfrc_applied[ob, :3] = 0.0
        disp[k], rot[k], held[k] = worst_d, worst_r, ok
        if unstable:
            break
    if unstable:
        return result("simulator unstable", pen0, nc, nl)
    return result("ok" if held.all() else "slipped", pen0, nc, nl)


__all__ = ["DIRECTIONS", "REASONS", "GraspInput", "StepObserver", "TrialResult", "run_trial",
           "set_grasp_pose"]
