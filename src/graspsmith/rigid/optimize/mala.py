"""The MALA* sampler of GraspQP, batched over the grasps of one object.

Each step (for every sample i of the batch):

1. step size ``s_i = s0 * decay ** (k_i // stepsize_period)``, RMSProp normalisation by a
   running mean of the batch's squared gradients;
2. proposal ``x' = x - s_i * g_i / (sqrt(v) + 1e-6)``, its joints projected onto the joint
   limits ``[lower, upper]`` (so no state ever leaves them; the joint energy term is only
   soft), frozen joints keep their value, each contact index resampled with probability
   ``switch_probability``;
3. every ``reset_period`` steps (not in the last ``no_reset_window``), samples in the worst
   tail of the batch's energy distribution (z-score > ``reset_z`` or above a percentile)
   are replaced by fresh initial grasps and always accepted;
4. Metropolis acceptance ``u < exp((E - E') / T_i)`` with
   ``T_i = T0 * decay ** (k_i // annealing_period) * (1 + Phi(z_i))`` (MALA*), or without
   the ``(1 + Phi)`` factor (plain MALA).

A sample whose proposal has a non-finite energy or gradient is rejected; a sample whose
current state is non-finite is re-initialised. One bad sample never touches the others.
All randomness comes from one ``torch.Generator``, so a run is deterministic given its seed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import torch

from graspsmith.rigid.energy.terms import EnergyTerms
from graspsmith.rigid.optimize.mala_cfg import MalaCfg
from graspsmith.rigid.pose import HandPose

EnergyFn = Callable[[HandPose, torch.Tensor], EnergyTerms]
#: The sampler records its :class:`StepStats` every this many steps (``MalaStar.history``).
HISTORY_EVERY = 10
_INV_SQRT2 = 0.5**0.5
InitFn = Callable[[int, torch.Generator], tuple[HandPose, torch.Tensor]]


@dataclass
class StepStats:
    """What one step did (for progress bars and logs).

    The ``median_*`` fields are the batch medians of the energy terms (unweighted), filled
    at the steps recorded in ``MalaStar.history`` (NaN elsewhere).
    """

    step: int
    energy_mean: float
    energy_min: float
    acceptance: float
    resets: int
    temperature: float
    step_size: float
    median_fc: float = math.nan
    median_dis: float = math.nan
    median_pen: float = math.nan
    median_spen: float = math.nan
    median_joints: float = math.nan


class MalaStar:
    """Batched MALA* over hand poses and contact indices.

    Args:
        energy_fn: ``(pose, contact_idx) -> EnergyTerms`` (differentiable in ``pose``).
        init_fn: ``(n, generator) -> (pose, contact_idx)`` fresh initial grasps.
        allowed_candidates: (M',) long indices a contact may be resampled to.
        frozen_dims: (9 + D,) bool, entries of the flat pose that never move.
        batch_size: B, grasps per object.
        cfg: sampler settings.
        generator: the random generator (seed it for determinism).
        joint_limits: ``(lower, upper)``, (D,) each [rad or m]: every proposal's joints are
            projected onto this box (``init_fn`` must draw inside it). None: unbounded.
    """

    def __init__(
        self,
        energy_fn: EnergyFn,
        init_fn: InitFn,
        allowed_candidates: torch.Tensor,
        frozen_dims: torch.Tensor,
        batch_size: int,
        cfg: MalaCfg,
        generator: torch.Generator,
        joint_limits: tuple[torch.Tensor, torch.Tensor] | None = None,
    ) -> None:
        self.energy_fn, self.init_fn, self.cfg, self.gen = energy_fn, init_fn, cfg, generator
        self.allowed = allowed_candidates
        self.frozen = frozen_dims
        self.B = batch_size
        pose, idx = init_fn(batch_size, generator)
        self.x = pose.flat().detach()
        self.idx = idx
        self.dtype: torch.dtype = self.x.dtype
        self.device: torch.device = self.x.device
        self._box = None if joint_limits is None else _flat_box(joint_limits, self.x)
        self.k = torch.zeros(batch_size, dtype=torch.long, device=self.x.device)
        self.v = torch.zeros_like(self.x)
        self.step_count = 0
        #: StepStats of every HISTORY_EVERY-th step (and the last), for energy-over-steps plots.
        self.history: list[StepStats] = []
        self.energy, self.grad, self.terms = self._evaluate(self.x, self.idx)

    # -- evaluation ---------------------------------------------------------------------
    def _evaluate(self, x: torch.Tensor, idx: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, EnergyTerms]:
        x = x.detach().requires_grad_(True)
        with torch.enable_grad():
            terms = self.energy_fn(HandPose.from_flat(x), idx)
            e = terms.total
            finite = torch.isfinite(e)
            # Only finite samples enter the backward pass: NaN never spreads.
            torch.where(finite, e, torch.zeros_like(e)).sum().backward()
        # backward() above always fills the grad of the leaf x (it raises if e has no graph).
        assert x.grad is not None
        g = x.grad.detach()
        g = torch.where(self.frozen, torch.zeros_like(g), g)
        bad = ~finite | ~torch.isfinite(g).all(-1)
        g = torch.where(bad.unsqueeze(-1), torch.zeros_like(g), g)
        e = torch.where(bad, torch.full_like(e, float("inf")), e.detach())
        return e, g, _detach_terms(terms)

    # -- one step -----------------------------------------------------------------------
    def step(self) -> StepStats:
        cfg, B = self.cfg, self.B
        s = cfg.step_size * cfg.step_decay ** torch.div(self.k, cfg.stepsize_period, rounding_mode="floor").to(self.dtype)
        g = self.grad
        if cfg.grad_clip is not None:
            g = g.clamp(-cfg.grad_clip, cfg.grad_clip)
        finite_rows = torch.isfinite(self.energy)
        if bool(finite_rows.all()):
            g2 = (g * g).mean(0)
        else:
            g2 = (g[finite_rows] ** 2).mean(0) if finite_rows.any() else torch.zeros_like(g[0])
        self.v = cfg.rmsprop_mu * g2.unsqueeze(0) + (1 - cfg.rmsprop_mu) * self.v
        x_new = self.project(self.x - s.unsqueeze(-1) * g / (self.v.sqrt() + 1e-6))
        x_new = torch.where(self.frozen, self.x, x_new)

        idx_new = self.idx.clone()
        switch = torch.rand(idx_new.shape, generator=self.gen, dtype=self.dtype, device=self.device) < cfg.switch_probability
        n_switch = int(switch.sum())
        if n_switch:
            pick = torch.randint(0, len(self.allowed), (n_switch,), generator=self.gen, device=idx_new.device)
            idx_new[switch] = self.allowed[pick]

        z = self._z_scores(self.energy)
        reset = ~torch.isfinite(self.energy)
        in_window = self.step_count < cfg.n_steps - cfg.no_reset_window
        if cfg.reset and in_window and self.step_count > 0 and self.step_count % cfg.reset_period == 0:
            if cfg.reset_percentile is not None:
                fin = self.energy[torch.isfinite(self.energy)]
                thr = torch.quantile(fin, cfg.reset_percentile / 100.0) if fin.numel() else torch.tensor(float("inf"))
                reset = reset | (self.energy > thr)
            else:
                reset = reset | (z > cfg.reset_z)
        n_reset = int(reset.sum())
        if n_reset:
            pose_r, idx_r = self.init_fn(n_reset, self.gen)
            x_new[reset] = pose_r.flat().detach().to(dtype=self.dtype, device=self.device)
            idx_new[reset] = idx_r
            self.k[reset] = 0
            self.v[reset] = 0

        e_new, g_new, terms_new = self._evaluate(x_new, idx_new)

        temp = cfg.start_temperature * cfg.temperature_decay ** torch.div(self.k, cfg.annealing_period, rounding_mode="floor").to(self.dtype)
        if cfg.adaptive_temperature:  # T_i = T (1 + Φ(z_i)), Φ the standard normal CDF
            temp = temp * (1.5 + 0.5 * torch.erf(z.clamp(-10, 10) * _INV_SQRT2))
        u = torch.rand(B, generator=self.gen, dtype=self.dtype, device=self.device)
        with torch.no_grad():
            ratio = torch.exp(((self.energy - e_new) / temp).clamp(max=0.0))
            ratio = torch.where(torch.isfinite(self.energy), ratio, torch.ones_like(ratio))
        accept = (u < ratio) | reset
        accept = accept & torch.isfinite(e_new)

        a = accept.unsqueeze(-1)
        self.x = torch.where(a, x_new.detach(), self.x)
        self.idx = torch.where(a, idx_new, self.idx)
        self.grad = torch.where(a, g_new, self.grad)
        self.energy = torch.where(accept, e_new, self.energy)
        self.terms = _merge_terms(self.terms, terms_new, accept)
        self.k += 1
        self.step_count += 1
        fin = self.energy[torch.isfinite(self.energy)]
        stats = StepStats(
            step=self.step_count,
            energy_mean=float(fin.mean()) if fin.numel() else float("nan"),
            energy_min=float(fin.min()) if fin.numel() else float("nan"),
            acceptance=float(accept.to(self.dtype).mean()),
            resets=n_reset,
            temperature=float(temp.mean()),
            step_size=float(s.mean()),
        )
        if self.step_count % HISTORY_EVERY == 0 or self.step_count == cfg.n_steps:
            t = self.terms
            stats = dataclasses.replace(
                stats, median_fc=float(t.fc.nanmedian()), median_dis=float(t.dis.nanmedian()),
                median_pen=float(t.pen.nanmedian()), median_spen=float(t.spen.nanmedian()),
                median_joints=float(t.joints.nanmedian()))
            self.history.append(stats)
        return stats

    @staticmethod
    def _z_scores(e: torch.Tensor) -> torch.Tensor:
        fin = torch.isfinite(e)
        if e.numel() >= 2 and bool(fin.all()):
            return (e - e.mean()) / e.std().clamp_min(1e-12)
        if fin.sum() < 2:
            return torch.zeros_like(e)
        mu = e[fin].mean()
        sd = e[fin].std().clamp_min(1e-12)
        return torch.where(fin, (e - mu) / sd, torch.full_like(e, float("inf")))

    def project(self, x: torch.Tensor) -> torch.Tensor:
        """Flat poses ``x`` (B, 9 + D) with their joints projected onto the joint limits."""
        if self._box is None:
            return x
        return torch.minimum(torch.maximum(x, self._box[0]), self._box[1])

    @property
    def pose(self) -> HandPose:
        return HandPose.from_flat(self.x)

    def set_pose(self, pose: HandPose) -> None:
        """Replace the current grasps (e.g. by refined ones) and re-evaluate their energy."""
        self.x = pose.flat().detach().to(dtype=self.dtype, device=self.device)
        self.energy, self.grad, self.terms = self._evaluate(self.x, self.idx)

    # -- checkpointing ------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything needed to continue the run bit-for-bit (with the same config)."""
        return {
            "x": self.x, "idx": self.idx, "k": self.k, "v": self.v,
            "step_count": self.step_count, "generator": self.gen.get_state(),
            "history": [dataclasses.astuple(h) for h in self.history],
        }

    def load_state_dict(self, state: dict) -> None:
        self.x = self.project(state["x"].to(dtype=self.dtype, device=self.device))
        self.idx = state["idx"].to(self.idx.device)
        self.k = state["k"].to(self.k.device)
        self.v = state["v"].to(dtype=self.dtype, device=self.device)
        self.step_count = int(state["step_count"])
        self.gen.set_state(state["generator"])
        self.history = [StepStats(*h) for h in state.get("history", [])]
        self.energy, self.grad, self.terms = self._evaluate(self.x, self.idx)


def _flat_box(joint_limits: tuple[torch.Tensor, torch.Tensor], x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(9 + D,) lower and upper bounds of the flat pose: the root unbounded, the joints boxed."""
    root = torch.full((HandPose.ROOT_SIZE,), float("inf"), dtype=x.dtype, device=x.device)
    lo, hi = (t.to(dtype=x.dtype, device=x.device) for t in joint_limits)
    return torch.cat([-root, lo]), torch.cat([root, hi])


def _detach_terms(t: EnergyTerms) -> EnergyTerms:
    return EnergyTerms(**{k: v.detach() for k, v in vars(t).items()})


def _merge_terms(old: EnergyTerms, new: EnergyTerms, accept: torch.Tensor) -> EnergyTerms:
    out = {}
    for k, v_old in vars(old).items():
        v_new = getattr(new, k)
        m = accept.view(-1, *([1] * (v_old.ndim - 1)))
        out[k] = torch.where(m, v_new, v_old)
    return EnergyTerms(**out)


__all__ = ["HISTORY_EVERY", "MalaStar", "StepStats"]
