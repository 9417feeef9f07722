"""Pregrasp and squeeze configurations of a grasp (approach -> grasp -> squeeze).

Both move the contacts along the object's surface normals through the contact Jacobian of
the hand joints (root pose fixed): the squeeze moves every contact ``squeeze_depth`` into
the object (the joint targets a servo drives towards, past the contacts, so the fingers
press along the contact normals), the pregrasp ``pregrasp_distance`` out of it (the fingers
opened along their closing direction). The joint step is the damped least-squares solution

    dq = argmin sum_i |J_i dq - s n_i|^2 + lambda |dq|^2,   s = -depth (squeeze), +distance (pregrasp)

over the joints that move for the grasp type (frozen joints stay), clipped to the limits.

``StageCfg(squeeze="wrench")`` (or ``"normal"``) shapes the squeeze by the contact wrench
instead: the joint target at which the hand model's own position actuators hold contact
forces ``f_c`` [N], ``K dq = sum_c J_c^T f_c`` with ``K`` the actuators' joint stiffness,
held to their force ranges (:mod:`graspsmith.rigid.squeeze_wrench`). ``wrench``: the
force-closure QP's balanced internal forces, the weakest contact pressing ``squeeze_force``
along its normal; ``normal``: ``squeeze_force`` along every inward normal. The pregrasp is
the same for every rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from graspsmith.errors import ConfigError, ShapeError

#: Damping of the least-squares joint step [m^2 / rad^2].
STAGE_DAMPING = 1e-4

#: The squeeze rules: a fixed depth into the object, or the actuators' force (module docstring).
SQUEEZE_RULES = ("geometric", "normal", "wrench")

#: Whose stiffness the wrench-shaped squeeze is sized for (``squeeze_wrench``).
STIFFNESS_SOURCES = ("model", "softest")


@dataclass(frozen=True)
class StageCfg:
    """Attributes:
    squeeze_depth: ``geometric``: contacts move this far into the object [m].
    pregrasp_distance: contacts move this far out of the object [m].
    squeeze: the squeeze rule, one of :data:`SQUEEZE_RULES`.
    squeeze_force: ``wrench``/``normal``: normal force the weakest (``normal``: every) contact
        presses with under the hand model's own actuators [N]. Friction holds a disturbance ``W`` when about
        ``C mu F >= W`` (C contacts, friction ``mu``): DexGraspBench pushes 1 N (10 x its
        0.1 kg) at mu 0.6, so four contacts need F > 0.42 N; the default (1 N) keeps a margin.
    force_fraction: ``wrench``/``normal``: share of each actuator's force range the squeeze may use,
        in (0, 1].
    stiffness: ``wrench``/``normal``: ``model``, the hand model's own actuators; ``softest``,
        per joint the softer of those and the hand spec's stated servo (``servo`` in its
        YAML), so the squeeze presses at least ``squeeze_force`` under both.
    """

    squeeze_depth: float = 0.01
    pregrasp_distance: float = 0.01
    squeeze: str = "geometric"
    squeeze_force: float = 1.0
    force_fraction: float = 0.9
    stiffness: str = "model"

    def __post_init__(self) -> None:
        for n in ("squeeze_depth", "pregrasp_distance", "squeeze_force"):
            v = getattr(self, n)
            if not (v >= 0) or v == float("inf"):
                raise ConfigError(f"{n} must be a finite number >= 0, got {v}")
        if self.squeeze not in SQUEEZE_RULES:
            raise ConfigError(f"squeeze must be one of {list(SQUEEZE_RULES)}, got {self.squeeze!r}")
        if self.stiffness not in STIFFNESS_SOURCES:
            raise ConfigError(f"stiffness must be one of {list(STIFFNESS_SOURCES)}, got {self.stiffness!r}")
        if not (0 < self.force_fraction <= 1):
            raise ConfigError(f"force_fraction must lie in (0, 1], got {self.force_fraction}")

    def to_dict(self) -> dict:
        """The run's ``config["stages"]`` (and its resume fingerprint): the wrench fields appear
        only when ``squeeze`` is not ``geometric``, so a default run's fingerprint is that of
        earlier versions and old runs resume."""
        d: dict[str, float | str] = {"squeeze_depth": self.squeeze_depth, "pregrasp_distance": self.pregrasp_distance}
        if self.squeeze != "geometric":
            d.update(squeeze=self.squeeze, squeeze_force=self.squeeze_force, force_fraction=self.force_fraction,
                     stiffness=self.stiffness)
        return d


@dataclass(frozen=True)
class GraspStages:
    """Joint configurations of the three stages, (N, D) [rad or m] each (the root pose is
    the grasp's)."""

    pregrasp: torch.Tensor
    grasp: torch.Tensor
    squeeze: torch.Tensor


def contact_jacobian(hand, translation: torch.Tensor, rotation: torch.Tensor, q: torch.Tensor,
                     contact_idx: torch.Tensor) -> torch.Tensor:
    """d(contact point)/d(q) with the root fixed.

    Args:
        hand: a :class:`~graspsmith.hands.HandModel`.
        translation: (N, 3) root position [m]; rotation: (N, 3, 3); q: (N, D).
        contact_idx: (N, C) long candidate indices.
    Returns:
        (N, C, 3, D) Jacobian [m / rad], object frame.
    """
    N, D = q.shape
    C = contact_idx.shape[1]
    gather = contact_idx.unsqueeze(-1).expand(-1, -1, 3)
    t, R = translation.detach(), rotation.detach()
    cols = []
    qd = q.detach().clone().requires_grad_(True)
    pts = hand.hand_points(t, R, qd).candidates.gather(1, gather)  # (N, C, 3)
    flat = pts.reshape(N, C * 3)
    for k in range(C * 3):
        (g,) = torch.autograd.grad(flat[:, k].sum(), qd, retain_graph=k < C * 3 - 1)
        cols.append(g)  # (N, D): grasps are independent, so the sum's gradient is per grasp
    return torch.stack(cols, dim=1).reshape(N, C, 3, D)


def grasp_stages(hand, translation: torch.Tensor, rotation: torch.Tensor, q: torch.Tensor,
                 contact_idx: torch.Tensor, contact_normals: torch.Tensor,
                 frozen: torch.Tensor | None = None, cfg: StageCfg | None = None) -> GraspStages:
    """Pregrasp and squeeze of a batch of grasps (see the module docstring).

    Args:
        hand: a :class:`~graspsmith.hands.HandModel`.
        translation: (N, 3) root position, object frame [m]; rotation: (N, 3, 3).
        q: (N, D) grasp joints [rad or m].
        contact_idx: (N, C) long candidate indices of the contacts.
        contact_normals: (N, C, 3) outward unit object normals at the contacts.
        frozen: (D,) bool joints that do not move (e.g. the unused fingers of a pinch).
        cfg: the stage distances and the squeeze rule.
    Raises:
        ShapeError: the shapes do not match.
        HandModelError: ``squeeze="wrench"`` and the hand model's actuators cannot hold
            joint targets (motors, unsupported transmissions; see ``squeeze_wrench``).
    """
    cfg = cfg or StageCfg()
    N, D = q.shape
    if contact_idx.shape[0] != N or contact_normals.shape[:2] != contact_idx.shape:
        raise ShapeError(f"contact_idx {tuple(contact_idx.shape)} and contact_normals "
                         f"{tuple(contact_normals.shape)} do not match q {tuple(q.shape)}")
    J = contact_jacobian(hand, translation, rotation, q, contact_idx).double()  # (N, C, 3, D)
    if frozen is not None:
        J = J * (~frozen.to(J.device)).double()
    Jf = J.reshape(N, -1, D)
    n = contact_normals.detach().double().reshape(N, -1, 1)  # (N, 3C, 1)
    A = Jf.transpose(1, 2) @ Jf + STAGE_DAMPING * torch.eye(D, dtype=torch.float64)
    step = torch.linalg.solve(A, Jf.transpose(1, 2) @ n).squeeze(-1)  # dq for s = +1 m
    qd = q.detach().double()
    if cfg.squeeze != "geometric":
        from graspsmith.rigid.squeeze_wrench import (
            actuator_stiffness,
            contact_forces,
            coupling_jacobian,
            wrench_offset,
        )

        stiff = actuator_stiffness(hand.mj_model, tuple(hand.joint_names), hand.name)
        if cfg.stiffness == "softest":
            from graspsmith.rigid.evaluate.evaluate_cfg import servo_for

            servo = servo_for(hand.spec)
            stiff = stiff.softest(servo.kp, servo.force_limit)
        gather = contact_idx.unsqueeze(-1).expand(-1, -1, 3)
        pts = hand.hand_points(translation.detach(), rotation.detach(), q.detach()).candidates.gather(1, gather)
        f = contact_forces(pts.detach(), contact_normals.detach(), cfg.squeeze_force,
                           "balanced" if cfg.squeeze == "wrench" else "normal")
        T = coupling_jacobian(hand.coupling.full, qd)
        dq = wrench_offset(J, f, T, stiff, cfg.force_fraction, frozen)
        squeeze = hand.clamp(qd + dq)
    else:
        squeeze = hand.clamp(qd - cfg.squeeze_depth * step)
    pre = hand.clamp(qd + cfg.pregrasp_distance * step)
    return GraspStages(pre.to(q.dtype), q.detach(), squeeze.to(q.dtype))


__all__ = ["SQUEEZE_RULES", "STIFFNESS_SOURCES", "GraspStages", "StageCfg", "contact_jacobian", "grasp_stages"]
