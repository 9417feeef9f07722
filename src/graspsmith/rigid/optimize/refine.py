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
objective went down. Deterministic: no randomness.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import torch

from graspsmith.rigid.energy.total import GraspEnergy
from graspsmith.rigid.optimize.refine_cfg import RefineCfg
from graspsmith.rigid.penetration_depth import PenetrationGauge
from graspsmith.rigid.pose import HandPose

Objective = Callable[[HandPose, torch.Tensor], torch.Tensor]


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
    return HandPose.from_flat(x)


__all__ = ["refine", "refinement_energy"]
