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

Last, the self-contact phase (with the geom self-penetration term): a grasp in which MuJoCo
finds a hand-hand contact deeper than ``cfg.self_target``
(:class:`~graspsmith.rigid.self_contact_gauge.SelfContactGauge`) runs ``cfg.self_steps`` more
Adam steps on the dense objective plus a dense self-contact energy weighted
``cfg.self_weight`` times the refinement's self-penetration weight; the joints step at the
larger ``cfg.self_learning_rate``, the root at ``cfg.self_root_scale`` times it, and the
lowest objective seen along the way is taken. A grasp still crossed after that has one
finger opened back towards the open pose (:func:`release_finger`, the finger and opening of
lowest objective) and descends again. The sampler's term,
48 samples per link at the refinement's step size, left neighbouring fingers crossed through
each other (LEAP on the banana: up to 29 mm); this phase is what removes most of it. Its
state is kept only where MuJoCo's deepest self-contact fell and D did not rise above
``max(D before, target_depth)``. Deterministic: no randomness.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
import torch

from graspsmith.rigid.energy.total import GraspEnergy
from graspsmith.rigid.optimize.refine_cfg import RefineCfg
from graspsmith.rigid.penetration_depth import PenetrationGauge
from graspsmith.rigid.pose import HandPose
from graspsmith.rigid.self_contact_gauge import SelfContactGauge

if TYPE_CHECKING:
    from graspsmith.hands.model import HandModel

Objective = Callable[[HandPose, torch.Tensor], torch.Tensor]

#: Fractions of the way from a stuck grasp's joints to the hand's open pose, tried by the release.
RELEASE_OPENING = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Distances [m] the release backs a stuck grasp's root off along the palm's approach axis.
RELEASE_RETREAT = (0.0, 0.004, 0.008, 0.016)
#: Fractions of the way to the open pose by which the self-contact phase opens one finger.
FINGER_OPENING = (0.25, 0.5, 1.0)


def refinement_energy(energy: GraspEnergy, cfg: RefineCfg) -> GraspEnergy:
    """The energy of the refinement: ``energy`` with the penetration and force-closure
    weights multiplied by ``cfg.pen_scale`` and ``cfg.fc_scale``, and hand samples tested
    against the object by the exact mesh distance."""
    w = energy.cfg.weights
    return energy.with_weights(replace(w, pen=w.pen * cfg.pen_scale, spen=w.spen * cfg.pen_scale,
                                       fc=w.fc * cfg.fc_scale), hand_sdf="exact")


def _descend(objective: Objective, x0: torch.Tensor, contact_idx: torch.Tensor, frozen_dims: torch.Tensor,
             n_steps: int, lr: float, progress: Callable[[int], None] | None,
             clamp: Callable[[torch.Tensor], torch.Tensor], keep_best: bool = False) -> torch.Tensor:
    """Adam on the flat poses ``x0`` (B, 9 + D), the joints projected by ``clamp`` after every
    step; rows whose objective did not go down keep ``x0``. With ``keep_best`` each row
    ends at the lowest objective among its iterates (a larger step size overshoots)."""
    x = x0.clone().requires_grad_(True)
    opt = torch.optim.Adam([x], lr=lr)
    with torch.no_grad():
        start = objective(HandPose.from_flat(x0), contact_idx)
    best_x, best_value = x0.clone(), start.clone()
    for k in range(n_steps):
        opt.zero_grad()
        with torch.enable_grad():
            total = objective(HandPose.from_flat(x), contact_idx)
            finite = torch.isfinite(total)
            torch.where(finite, total, torch.zeros_like(total)).sum().backward()
        if keep_best:
            with torch.no_grad():
                lower = finite & (total.detach() < best_value)
                best_x[lower], best_value[lower] = x.detach()[lower], total.detach()[lower]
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
    if keep_best:
        lower = torch.isfinite(end) & (end < best_value)
        return torch.where(lower.unsqueeze(-1), x.detach(), best_x)
    better = torch.isfinite(end) & (end < start)
    return torch.where(better.unsqueeze(-1), x.detach(), x0)


class _Ticks:
    """The refinement's progress count across its phases (:meth:`RefineCfg.progress_phases`):
    every step is reported once, in order; a phase that does not run is passed over at once."""

    def __init__(self, progress: Callable[[int], None] | None) -> None:
        self.progress, self.n = progress, 0

    def upto(self, n: int) -> None:
        if self.progress is None:
            self.n = max(self.n, n)
            return
        while self.n < n:
            self.n += 1
            self.progress(self.n)

    def phase(self, start: int) -> Callable[[int], None]:
        """A descent's callback: its step ``i`` is the refinement's step ``start + i``."""
        return lambda i: self.upto(start + i)


def _phase_start(cfg: RefineCfg, label: str) -> int:
    """The progress count before phase ``label`` of :meth:`RefineCfg.progress_phases`."""
    start = 0
    for name, n in cfg.progress_phases():
        if name == label:
            return start
        start += n
    raise KeyError(label)


def refine(energy: GraspEnergy, pose: HandPose, contact_idx: torch.Tensor, frozen_dims: torch.Tensor,
           cfg: RefineCfg, progress: Callable[[int], None] | None = None,
           gauge: PenetrationGauge | None = None, self_gauge: SelfContactGauge | None = None) -> HandPose:
    """Refine a batch of grasps (see the module docstring).

    Args:
        energy: the run's grasp energy (its weights are the base of the refinement's).
        pose: the grasps after MALA*.
        contact_idx: (B, C) their contact indices (kept).
        frozen_dims: (9 + D,) bool entries of the flat pose that do not move.
        cfg: steps, learning rate, weight scales, the dense and self-contact phases.
        progress: called with the refinement's step number, 1 to ``cfg.progress_steps``, once
            per step of every phase (:meth:`RefineCfg.progress_phases`).
        gauge: the D gauge of the dense phase; built from ``energy``'s hand and object when
            None and needed.
        self_gauge: the self-contact gauge of the last phase; built from ``energy``'s hand
            when None and needed.
    Returns:
        The refined poses (a grasp whose refinement energy did not go down keeps its pose).
    """
    if cfg.n_steps == 0:
        return pose
    e_ref = refinement_energy(energy, cfg)
    ticks = _Ticks(progress)
    x = _refine_object_contact(energy, e_ref, pose, contact_idx, frozen_dims, cfg, ticks, gauge)
    ticks.upto(_phase_start(cfg, "self-contact"))
    if cfg.self_steps and energy.cfg.self_penetration == "geoms":
        if gauge is None:
            gauge = PenetrationGauge(energy.hand, energy.obj)
        if self_gauge is None:
            self_gauge = SelfContactGauge(energy.hand)
        x = _self_contact_phase(energy, e_ref, x, contact_idx, frozen_dims, cfg, gauge, self_gauge, ticks)
    ticks.upto(cfg.progress_steps)
    return HandPose.from_flat(x)


def _dense_objective(energy: GraspEnergy, e_ref: GraspEnergy, cfg: RefineCfg, gauge: PenetrationGauge) -> Objective:
    """The dense phase's objective: the refinement energy plus the gauge's dense penetration."""
    w_dense = energy.cfg.weights.pen * cfg.pen_scale * cfg.dense_weight

    def dense(p: HandPose, idx: torch.Tensor) -> torch.Tensor:
        return e_ref(p, idx).total + w_dense * gauge.energy(p.translation, p.rotation, p.q)

    return dense


def _self_contact_phase(energy: GraspEnergy, e_ref: GraspEnergy, x: torch.Tensor, contact_idx: torch.Tensor,
                        frozen_dims: torch.Tensor, cfg: RefineCfg, gauge: PenetrationGauge,
                        self_gauge: SelfContactGauge, ticks: _Ticks | None = None) -> torch.Tensor:
    """The self-contact phase on the flat poses ``x`` (B, 9 + D) (module docstring)."""
    base = _phase_start(cfg, "self-contact")
    ticks = ticks or _Ticks(None)
    depth0 = self_gauge(HandPose.from_flat(x).q)
    rows = torch.as_tensor(np.nonzero(depth0 > cfg.self_target)[0], dtype=torch.long, device=x.device)
    if rows.numel() == 0:
        return x
    dense = _dense_objective(energy, e_ref, cfg, gauge)
    w_self = energy.cfg.weights.spen * cfg.pen_scale * cfg.self_weight

    def objective(p: HandPose, idx: torch.Tensor) -> torch.Tensor:
        return dense(p, idx) + w_self * self_gauge.energy(p.translation, p.rotation, p.q)

    before = x[rows]
    # Adam steps every entry by about the learning rate: the joints by self_learning_rate, the
    # root (translation [m], rot6d) by self_root_scale times it, through x = x0 + s (y - x0)
    s = torch.ones(x.shape[1], dtype=x.dtype, device=x.device)
    s[:HandPose.ROOT_SIZE] = cfg.self_root_scale

    def stepped(p: HandPose, idx: torch.Tensor) -> torch.Tensor:
        return objective(HandPose.from_flat(before + s * (p.flat() - before)), idx)

    idx = contact_idx[rows]
    y = _descend(stepped, before, idx, frozen_dims, cfg.self_steps, cfg.self_learning_rate,
                 ticks.phase(base), energy.hand.clamp, keep_best=True)
    after = before + s * (y - before)
    # a crossing the descent cannot undo: one finger opened back along its way in, then descend again
    crossed = torch.as_tensor(self_gauge(HandPose.from_flat(after).q) > cfg.self_target, device=x.device)
    if bool(crossed.any()):
        c = torch.nonzero(crossed, as_tuple=True)[0]
        released, moved = release_finger(objective, after[c], idx[c], frozen_dims, energy.hand)
        c = c[moved]
        if c.numel():
            start = released[moved]

            def from_released(p: HandPose, i: torch.Tensor) -> torch.Tensor:
                return objective(HandPose.from_flat(start + s * (p.flat() - start)), i)

            y = _descend(from_released, start, idx[c], frozen_dims, cfg.self_steps, cfg.self_learning_rate,
                         ticks.phase(base + cfg.self_steps), energy.hand.clamp, keep_best=True)
            after = after.clone()
            after[c] = start + s * (y - start)
    pb, pa = HandPose.from_flat(before), HandPose.from_flat(after)
    r = rows.cpu().numpy()
    fell = self_gauge(pa.q) < depth0[r]
    d_after = gauge(pa.translation, pa.rotation, pa.q)
    d_limit = np.maximum(gauge(pb.translation, pb.rotation, pb.q), cfg.target_depth)
    keep = torch.as_tensor(fell & (d_after <= d_limit), device=x.device)
    x = x.clone()
    x[rows] = torch.where(keep.unsqueeze(-1), after, before)
    return x


def _refine_object_contact(energy: GraspEnergy, e_ref: GraspEnergy, pose: HandPose, contact_idx: torch.Tensor,
                           frozen_dims: torch.Tensor, cfg: RefineCfg, ticks: _Ticks,
                           gauge: PenetrationGauge | None) -> torch.Tensor:
    """The first phase, the dense phase and the release (module docstring): (B, 9 + D) flat poses."""

    def sparse(p: HandPose, idx: torch.Tensor) -> torch.Tensor:
        return e_ref(p, idx).total

    x = _descend(sparse, pose.flat().detach(), contact_idx, frozen_dims, cfg.n_steps, cfg.learning_rate,
                 ticks.phase(0), energy.hand.clamp)
    if cfg.dense_steps == 0:
        return x
    if gauge is None:
        gauge = PenetrationGauge(energy.hand, energy.obj)
    p = HandPose.from_flat(x)
    deep = torch.as_tensor(gauge(p.translation, p.rotation, p.q) > cfg.target_depth, device=x.device)
    if not bool(deep.any()):
        return x
    g = gauge
    dense = _dense_objective(energy, e_ref, cfg, gauge)

    rows = torch.nonzero(deep, as_tuple=True)[0]
    x = x.clone()
    x[rows] = _descend(dense, x[rows], contact_idx[rows], frozen_dims, cfg.dense_steps, cfg.learning_rate,
                        ticks.phase(_phase_start(cfg, "dense")), energy.hand.clamp)
    p = HandPose.from_flat(x[rows])
    depth = torch.as_tensor(g(p.translation, p.rotation, p.q), device=x.device)
    is_stuck = depth > cfg.target_depth
    stuck, stuck_depth = rows[is_stuck], depth[is_stuck]
    if stuck.numel() == 0:
        return x
    released, moved = release(dense, x[stuck], contact_idx[stuck], frozen_dims, energy.hand)
    rows = stuck[moved]
    if rows.numel():
        before = x[rows].clone()
        after = _descend(dense, released[moved], contact_idx[rows], frozen_dims, cfg.dense_steps,
                         cfg.learning_rate, ticks.phase(_phase_start(cfg, "dense") + cfg.dense_steps), energy.hand.clamp)
        pa = HandPose.from_flat(after)
        # the objective is the surface-sample energy, D the gauge's: keep a release only where D fell
        deeper = torch.as_tensor(g(pa.translation, pa.rotation, pa.q), device=x.device) >= stuck_depth[moved]
        x[rows] = torch.where(deeper.unsqueeze(-1), before, after)
    return x


def release_finger(objective: Objective, x0: torch.Tensor, contact_idx: torch.Tensor, frozen_dims: torch.Tensor,
                   hand: HandModel) -> tuple[torch.Tensor, torch.Tensor]:
    """Open one finger at a time back towards the open pose, to the lowest objective.

    Two fingers crossed through each other (LEAP on the banana: 29 mm) stay crossed under a
    descent: the sample depths on either side of the crossing pull opposite ways. Opening one
    of them by :data:`FINGER_OPENING` of the way to ``hand.open_q`` (its joints in the hand
    spec's ``fingers``; frozen joints stay) takes it back out along the way it came in.

    Args:
        objective: the self-contact phase's objective.
        x0: (B, 9 + D) flat poses; contact_idx: (B, C) their contacts.
        frozen_dims: (9 + D,) bool entries of the flat pose that do not move.
        hand: the :class:`~graspsmith.hands.HandModel` (its spec's fingers, ``open_q``, limits).
    Returns:
        ``(x, moved)``: (B, 9 + D) the poses of lowest objective (``x0`` where none is
        lower), and (B,) bool rows that moved.
    """
    k = HandPose.ROOT_SIZE
    names = list(hand.joint_names)
    with torch.no_grad():
        best, best_value = x0, objective(HandPose.from_flat(x0), contact_idx)
        open_q = hand.open_q.to(x0)
        for _, joints in hand.spec.fingers:
            j = torch.tensor([names.index(n) for n in joints if n in names], dtype=torch.long, device=x0.device)
            j = j[~frozen_dims[k:][j]] if j.numel() else j
            if j.numel() == 0:
                continue
            for t in FINGER_OPENING:
                x = x0.clone()
                x[:, k + j] = x0[:, k + j] + t * (open_q[j] - x0[:, k + j])
                x[:, k:] = hand.clamp(x[:, k:])
                value = objective(HandPose.from_flat(x), contact_idx)
                lower = torch.isfinite(value) & (value < best_value)
                best = torch.where(lower.unsqueeze(-1), x, best)
                best_value = torch.where(lower, value, best_value)
    return best, (best != x0).any(-1)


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


__all__ = ["FINGER_OPENING", "RELEASE_OPENING", "RELEASE_RETREAT", "refine", "refinement_energy", "release",
           "release_finger"]
