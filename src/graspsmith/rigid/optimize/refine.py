"""The final refinement phase: deterministic descent that removes residual penetration.

MALA* ends with tiny steps and contact switches, and the reference weights let the hand
rest a millimetre or two inside the object (the penetration term trades against contact
distance). The refinement keeps every grasp's contacts (indices fixed), and runs Adam on
the pose and joints for a few hundred steps on the same energy with the penetration and
force-closure weights raised (:class:`~graspsmith.rigid.optimize.refine_cfg.RefineCfg`), so
the hand moves out of the object while its contacts stay on the surface and the contact
layout closes. After every step the joints are projected onto the hand's limits.

The energy's penetration samples are sparse (2500 object points, 48 per link): an edge or
corner of a box or hull geom can sit millimetres inside the object between them, which D
(:mod:`graspsmith.rigid.penetration_depth`, dense samples, exact hulls) then reports. So a
second, dense phase follows for the grasps whose D is still above ``cfg.target_depth``: the
same descent with the gauge's dense penetration energy added
(:meth:`~graspsmith.rigid.penetration_depth.PenetrationGauge.energy`), for
``cfg.dense_steps`` steps. Each phase keeps a grasp's new state only if that phase's
objective went down.

A descent cannot free a link that a thin part of the object passes through (a cup wall or a
banana through a gripper's finger, a clamp's jaw through its pad): the depths of the samples
on either side of the part pull the link in opposite directions, and the summed depth stays
flat while the part crosses the link, so the gradient is zero while the link is millimetres
deep (the Robotiq 2F-140's small-grid D of 2.2 mm came from such grasps; docs/results_rigid.md).
So a grasp whose D is still above ``cfg.target_depth`` after the dense phase is *released*:
the dense objective is evaluated along the hand's own way out, its joints opened towards
``hand.open_q`` by the fractions :data:`RELEASE_OPENING` combined with the root backed off
along the palm's approach axis by :data:`RELEASE_RETREAT`; the grasp moves to the grid point
of lowest objective (its own state included, so the objective never rises), and from there
the dense descent runs again. The released state is kept only where the gauge's D fell (the
objective weighs surface samples, D is the deepest point, and on a clamp's jaw through a pad
the two disagree). A grasp that never goes above ``target_depth`` is not touched.
Deterministic: no randomness.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import torch

from graspsmith.rigid.energy.total import GraspEnergy
from graspsmith.rigid.optimize.refine_cfg import RefineCfg
from graspsmith.rigid.penetration_depth import PenetrationGauge
from graspsmith.rigid.pose import HandPose

if TYPE_CHECKING:
    from graspsmith.hands.model import HandModel

Objective = Callable[[HandPose, torch.Tensor], torch.Tensor]

#: Fractions of the way from a stuck grasp's joints to the hand's open pose, tried by the release.
RELEASE_OPENING = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Distances [m] the release backs a stuck grasp's root off along the palm's approach axis.
RELEASE_RETREAT = (0.0, 0.004, 0.008, 0.016)


def refinement_energy(energy: GraspEnergy, cfg: RefineCfg) -> GraspEnergy:
    """The energy of the refinement: ``energy`` with the penetration and force-closure
    weights multiplied by ``cfg.pen_scale`` and ``cfg.fc_scale``, and hand samples tested
    against the object by the exact mesh distance."""
    w = energy.cfg.weights
    return energy.with_weights(replace(w, pen=w.pen * cfg.pen_scale, spen=w.spen * cfg.pen_scale,
                                       fc=w.fc * cfg.fc_scale), hand_sdf="exact")


def _descend(objective: Objective, x0: torch.Tensor, contact_idx: torch.Tensor, frozen_dims: torch.Tensor,
             n_steps: int, lr: float, progress: Callable[[int], None] | None,
             clamp: Callable[[torch.Tensor], torch.Tensor]) -> torch.Tensor:
    """Adam on the flat poses ``x0`` (B, 9 + D), the joints projected by ``clamp`` after every
    step; rows whose objective did not go down keep ``x0``."""
    x = x0.clone().requires_grad_(True)
    opt = torch.optim.Adam([x], lr=lr)
    with torch.no_grad():
        start = objective(HandPose.from_flat(x0), contact_idx)
    for k in range(n_steps):
        opt.zero_grad()
        with torch.enable_grad():
            total = objective(HandPose.from_flat(x), contact_idx)
            finite = torch.isfinite(total)
            torch.where(finite, total, torch.zeros_like(total)).sum().backward()
        assert x.grad is not None
        x.grad[:, frozen_dims] = 0.0
        x.grad[~finite] = 0.0
        x.grad.nan_to_num_(0.0)
        opt.step()
        with torch.no_grad():
            x[:, HandPose.ROOT_SIZE:] = clamp(x[:, HandPose.ROOT_SIZE:])
        if progress is not None:
            progress(k + 1)
    with torch.no_grad():
        end = objective(HandPose.from_flat(x.detach()), contact_idx)
    better = torch.isfinite(end) & (end < start)
    return torch.where(better.unsqueeze(-1), x.detach(), x0)


def refine(energy: GraspEnergy, pose: HandPose, contact_idx: torch.Tensor, frozen_dims: torch.Tensor,
           cfg: RefineCfg, progress: Callable[[int], None] | None = None,
           gauge: PenetrationGauge | None = None) -> HandPose:
    """Refine a batch of grasps (see the module docstring).

    Args:
        energy: the run's grasp energy (its weights are the base of the refinement's).
        pose: the grasps after MALA*.
        contact_idx: (B, C) their contact indices (kept).
        frozen_dims: (9 + D,) bool entries of the flat pose that do not move.
        cfg: steps, learning rate, weight scales, the dense phase.
        progress: called with the step number after every step of the first phase.
        gauge: the D gauge of the dense phase; built from ``energy``'s hand and object when
            None and needed.
    Returns:
        The refined poses (a grasp whose refinement energy did not go down keeps its pose).
    """
    if cfg.n_steps == 0:
        return pose
    e_ref = refinement_energy(energy, cfg)

    def sparse(p: HandPose, idx: torch.Tensor) -> torch.Tensor:
        return e_ref(p, idx).total

    x = _descend(sparse, pose.flat().detach(), contact_idx, frozen_dims, cfg.n_steps, cfg.learning_rate,
                 progress, energy.hand.clamp)
    if cfg.dense_steps == 0:
        return HandPose.from_flat(x)
    if gauge is None:
        gauge = PenetrationGauge(energy.hand, energy.obj)
    p = HandPose.from_flat(x)
    deep = torch.as_tensor(gauge(p.translation, p.rotation, p.q) > cfg.target_depth, device=x.device)
    if not bool(deep.any()):
        return p
    w_dense = energy.cfg.weights.pen * cfg.pen_scale * cfg.dense_weight
    g = gauge

    def dense(p: HandPose, idx: torch.Tensor) -> torch.Tensor:
        return e_ref(p, idx).total + w_dense * g.energy(p.translation, p.rotation, p.q)

    rows = torch.nonzero(deep, as_tuple=True)[0]
    x = x.clone()
    x[rows] = _descend(dense, x[rows], contact_idx[rows], frozen_dims, cfg.dense_steps, cfg.learning_rate, None,
                        energy.hand.clamp)
    p = HandPose.from_flat(x[rows])
    depth = torch.as_tensor(g(p.translation, p.rotation, p.q), device=x.device)
    is_stuck = depth > cfg.target_depth
    stuck, stuck_depth = rows[is_stuck], depth[is_stuck]
    if stuck.numel() == 0:
        return HandPose.from_flat(x)
    released, moved = release(dense, x[stuck], contact_idx[stuck], frozen_dims, energy.hand)
    rows = stuck[moved]
    if rows.numel():
        before = x[rows].clone()
        after = _descend(dense, released[moved], contact_idx[rows], frozen_dims, cfg.dense_steps,
                         cfg.learning_rate, None, energy.hand.clamp)
        pa = HandPose.from_flat(after)
        # the objective is the surface-sample energy, D the gauge's: keep a release only where D fell
        deeper = torch.as_tensor(g(pa.translation, pa.rotation, pa.q), device=x.device) >= stuck_depth[moved]
        x[rows] = torch.where(deeper.unsqueeze(-1), before, after)
    return HandPose.from_flat(x)


def release(objective: Objective, x0: torch.Tensor, contact_idx: torch.Tensor, frozen_dims: torch.Tensor,
            hand: HandModel) -> tuple[torch.Tensor, torch.Tensor]:
    """Move stuck grasps along the hand's way out to the lowest objective (module docstring).

    Args:
        objective: the dense phase's objective.
        x0: (B, 9 + D) flat poses.
        contact_idx: (B, C) their contact indices.
        frozen_dims: (9 + D,) bool entries of the flat pose that do not move.
        hand: the :class:`~graspsmith.hands.HandModel` (its ``open_q``, palm frame, limits).
    Returns:
        ``(x, moved)``: (B, 9 + D) the poses of lowest objective on the grid of
        :data:`RELEASE_OPENING` x :data:`RELEASE_RETREAT` (``x0`` where none is lower), and
        (B,) bool rows that moved.
    """
    k = HandPose.ROOT_SIZE
    with torch.no_grad():
        p0 = HandPose.from_flat(x0)
        _, approach, _ = hand.palm_frame(hand.forward_kinematics(p0.translation, p0.rotation, p0.q))
        opening = (hand.open_q.to(x0) - x0[:, k:]).masked_fill(frozen_dims[k:], 0.0)  # (B, D)
        best, best_value = x0, objective(p0, contact_idx)
        for t in RELEASE_OPENING:
            for s in RELEASE_RETREAT:
                if t == 0.0 and s == 0.0:
                    continue
                x = x0.clone()
                x[:, :3] = x0[:, :3] - s * approach
                x[:, k:] = hand.clamp(x0[:, k:] + t * opening)
                value = objective(HandPose.from_flat(x), contact_idx)
                lower = torch.isfinite(value) & (value < best_value)
                best = torch.where(lower.unsqueeze(-1), x, best)
                best_value = torch.where(lower, value, best_value)
    return best, (best != x0).any(-1)


__all__ = ["RELEASE_OPENING", "RELEASE_RETREAT", "refine", "refinement_energy", "release"]
