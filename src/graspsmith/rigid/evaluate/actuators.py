"""The hand model's own actuators in the test scene (``rigid evaluate --actuators model``).

By default the test scene replaces the model's actuators with our stated position servos
(:class:`~graspsmith.rigid.evaluate.evaluate_cfg.ServoCfg`). With ``actuators="model"`` it
keeps them as shipped -- gains, biases, force and control ranges, gear, joint or fixed-tendon
transmission -- and :class:`ControlMap` turns the grasp's independent-joint targets into
their controls.

The rule (docs/metrics.md, "Actuator sensitivity"):

* A MuJoCo actuator applies ``force = g ctrl + b0 + b1 L + b2 Ldot`` (fixed gain ``g``,
  affine bias), where ``L`` is its length: ``gear q`` for a joint transmission,
  ``gear sum_i coef_i q_i`` for a fixed tendon. It is *position-like* when ``g > 0`` and
  ``b1 < 0``: at rest it holds ``L`` where the force vanishes. Its control for the target
  ``q*`` is the ``ctrl`` at which the force vanishes at ``L* = L(q*)``:
  ``ctrl = -(b0 + b1 L*) / g`` (a ``<position>`` actuator: ``ctrl = L*``), clipped to its
  ``ctrlrange``. The full joint vector at the target comes from the model's own couplings
  (:func:`~graspsmith.hands.coupling.build_coupling`: equality-coupled joints take their
  coupled value), so a tendon's ``L*`` counts the coupled joints too.
* An actuator that is not position-like (a motor, a velocity servo, an integrator or a
  muscle: its control is a force, a speed or a rate, not a joint target) is refused, as is
  a transmission other than a joint or a fixed tendon, and so is a model in which some
  independent joint moves no actuator (an unactuated phalanx): inventing a controller
  there would be our servo again, which ``--actuators spec`` already is.
* Shipped actuators that share one target between joints (Shadow's J1 + J2 tendon) are
  kept so: the target fixes the tendon length, contact decides the split.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, cast

import mujoco
import numpy as np

from graspsmith.errors import HandModelError

if TYPE_CHECKING:
    from graspsmith.hands.coupling import JointCoupling
    from graspsmith.hands.spec import HandSpec

_FILTERS = (int(mujoco.mjtDyn.mjDYN_NONE), int(mujoco.mjtDyn.mjDYN_FILTER), int(mujoco.mjtDyn.mjDYN_FILTEREXACT))


@dataclass(frozen=True)
class ModelActuator:
    """One shipped actuator as the report states it.

    Attributes:
        name: actuator name.
        transmission: ``joint`` | ``tendon``.
        target: the joint or tendon it drives.
        joints: the joints whose motion changes its length, with their coefficients
            (``gear x coef``) [m or rad per rad or m].
        gain: ``g`` [N m per ctrl unit] (or [N]).
        bias: ``(b0, b1, b2)``: ``b1`` the stiffness [N m / rad], ``b2`` the damping
            [N m s / rad] (negative: restoring).
        force_range: ``(lo, hi)`` [N m] (or [N]), or None when unlimited.
        ctrl_range: ``(lo, hi)`` in its control units, or None when unlimited.
    """

    name: str
    transmission: str
    target: str
    joints: tuple[tuple[str, float], ...]
    gain: float
    bias: tuple[float, float, float]
    force_range: tuple[float, float] | None
    ctrl_range: tuple[float, float] | None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["joints"] = {n: c for n, c in self.joints}
        return d


def _where(hand: str | None) -> str:
    return f"hand {hand!r}" if hand else "the hand model"


def _length_rows(m: mujoco.MjModel, hand: str | None) -> np.ndarray:
    """(nu, njnt) ``C`` with actuator length ``L = C q`` (all joints, qpos order).

    Raises:
        HandModelError: an actuator with a transmission other than a joint or a fixed tendon.
    """
    C = np.zeros((m.nu, m.njnt))
    for a in range(m.nu):
        tt, tid, gear = int(m.actuator_trntype[a]), int(m.actuator_trnid[a, 0]), float(m.actuator_gear[a, 0])
        if tt in (mujoco.mjtTrn.mjTRN_JOINT, mujoco.mjtTrn.mjTRN_JOINTINPARENT):
            C[a, tid] = gear
            continue
        if tt == mujoco.mjtTrn.mjTRN_TENDON:
            adr, num = int(m.tendon_adr[tid]), int(m.tendon_num[tid])
            if all(m.wrap_type[w] == mujoco.mjtWrap.mjWRAP_JOINT for w in range(adr, adr + num)):
                for w in range(adr, adr + num):
                    C[a, int(m.wrap_objid[w])] += gear * float(m.wrap_prm[w])
                continue
        raise HandModelError(f"{_where(hand)}: actuator {m.actuator(a).name!r} has a "
                             f"{mujoco.mjtTrn(tt).name} transmission; --actuators model drives joint and "
                             "fixed-tendon actuators only (use --actuators spec)")
    return C


def _check_position_like(m: mujoco.MjModel, C: np.ndarray, hand: str | None) -> None:
    for a in range(m.nu):
        g, b1 = float(m.actuator_gainprm[a, 0]), float(m.actuator_biasprm[a, 1])
        ok = (int(m.actuator_dyntype[a]) in _FILTERS and int(m.actuator_gaintype[a]) == mujoco.mjtGain.mjGAIN_FIXED
              and int(m.actuator_biastype[a]) == mujoco.mjtBias.mjBIAS_AFFINE and g > 0 and b1 < 0)
        if not ok:
            joints = [m.joint(j).name for j in np.flatnonzero(C[a])]
            kind = ("a motor (its control is a force)" if int(m.actuator_biastype[a]) == mujoco.mjtBias.mjBIAS_NONE
                    else f"not a position actuator (gain {g:g}, bias {m.actuator_biasprm[a, :3].tolist()}, "
                    f"dynamics {mujoco.mjtDyn(int(m.actuator_dyntype[a])).name})")
            raise HandModelError(f"{_where(hand)}: joint {joints[0] if joints else '?'!r}: its actuator "
                                 f"{m.actuator(a).name!r} is {kind}, so it cannot hold a joint target; "
                                 "evaluate this hand with --actuators spec")


class ControlMap:
    """Independent-joint targets to the shipped actuators' controls (module docstring).

    Args:
        m: the compiled hand model (``hand_model.xml``: hinge and slide joints only, qpos
            index = joint id), with its actuators.
        joint_names: (D,) the independent joints, the order of the targets.
        hand: the hand's name, for messages.
    Raises:
        HandModelError: the model has no actuators, an actuator is not position-like or has
            an unsupported transmission, an independent joint moves no actuator, or the
            model's independent joints are not ``joint_names``.
    """

    def __init__(self, m: mujoco.MjModel, joint_names: tuple[str, ...], hand: str | None = None) -> None:
        from graspsmith.hands.coupling import build_coupling

        where = _where(hand)
        if m.nu == 0:
            raise HandModelError(f"{where}: joint {joint_names[0]!r}: the model has no actuators; "
                                 "evaluate it with --actuators spec")
        self.C = _length_rows(m, hand)  # (nu, J)
        _check_position_like(m, self.C, hand)
        # build_coupling reads only the model; its spec argument is unused
        self.coupling: JointCoupling = build_coupling(m, cast("HandSpec", None))
        names = tuple(m.joint(j).name for j in self.coupling.independent)
        if names != tuple(joint_names):
            raise HandModelError(f"{where}: the model's independent joints {list(names)} are not the "
                                 f"grasps' joint_names {list(joint_names)}")
        self._qpos0 = np.asarray(m.qpos0, dtype=np.float64)
        self.gain = np.asarray(m.actuator_gainprm[:, 0], dtype=np.float64)  # (nu,)
        self.b0 = np.asarray(m.actuator_biasprm[:, 0], dtype=np.float64)
        self.b1 = np.asarray(m.actuator_biasprm[:, 1], dtype=np.float64)
        limited = np.asarray(m.actuator_ctrllimited, dtype=bool)
        rng = np.asarray(m.actuator_ctrlrange, dtype=np.float64)
        self.ctrl_lo = np.where(limited, rng[:, 0], -np.inf)
        self.ctrl_hi = np.where(limited, rng[:, 1], np.inf)
        moved = np.abs(self.C) > 0  # (nu, J)
        for k, j in enumerate(self.coupling.independent):
            family = [i for i in range(m.njnt) if i == j or self.coupling.root_of(i) == j]
            if not moved[:, family].any():
                acts = sorted({m.joint(i).name for i in np.flatnonzero(moved.any(axis=0))})
                raise HandModelError(f"{where}: joint {joint_names[k]!r} moves no actuator of the model "
                                     f"(its actuators drive {acts}), so its target cannot be expressed; "
                                     "evaluate this hand with --actuators spec")
        self.actuators = tuple(
            ModelActuator(m.actuator(a).name,
                          "tendon" if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_TENDON else "joint",
                          (m.tendon(int(m.actuator_trnid[a, 0])).name
                           if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_TENDON
                           else m.joint(int(m.actuator_trnid[a, 0])).name),
                          tuple((m.joint(int(i)).name, float(self.C[a, i])) for i in np.flatnonzero(self.C[a])),
                          float(self.gain[a]), _triple(m.actuator_biasprm[a]),
                          _pair(m.actuator_forcerange[a]) if _force_limited(m, a) else None,
                          (float(self.ctrl_lo[a]), float(self.ctrl_hi[a])) if limited[a] else None)
            for a in range(m.nu))

    def lengths(self, q: np.ndarray) -> np.ndarray:
        """(D,) independent-joint targets [rad or m] -> (nu,) actuator lengths ``L*``."""
        full = self.coupling.full_np(np.asarray(q, dtype=np.float64)[None], self._qpos0)[0]  # (J,)
        return self.C @ full

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """(D,) independent-joint targets [rad or m] -> (nu,) controls, clipped to ``ctrlrange``."""
        ctrl = -(self.b0 + self.b1 * self.lengths(q)) / self.gain
        return np.clip(ctrl, self.ctrl_lo, self.ctrl_hi)


def _triple(v: np.ndarray) -> tuple[float, float, float]:
    return float(v[0]), float(v[1]), float(v[2])


def _pair(v: np.ndarray) -> tuple[float, float]:
    return float(v[0]), float(v[1])


def _force_limited(m: mujoco.MjModel, a: int) -> bool:
    """MuJoCo's rule: limited when stated, or (``auto``) when a range is given."""
    lo, hi = m.actuator_forcerange[a]
    return bool(m.actuator_forcelimited[a]) and hi > lo


def model_actuators(hand_xml: str, joint_names: tuple[str, ...], hand: str | None = None) -> ControlMap:
    """The :class:`ControlMap` of a run's ``hand_model.xml`` (checks it, see there).

    Raises:
        HandModelError: the model does not load, or its actuators cannot hold the targets.
    """
    try:
        m = mujoco.MjModel.from_xml_path(str(hand_xml))
    except Exception as exc:
        raise HandModelError(f"{hand_xml}: MuJoCo cannot load the hand model: {exc}") from exc
    return ControlMap(m, joint_names, hand)


__all__ = ["ControlMap", "ModelActuator", "model_actuators"]
