"""Batched bounded least squares, solved to convergence: the QP inside the GraspQP energy.

The problem, for every batch element b independently::

    E*(W) = min_γ ‖W γ‖²   s.t.   lower ≤ γ ≤ upper          W: (6, n), γ: (n,)

is a convex QP with Hessian ``2 WᵀW`` of rank ≤ 6 (n is typically 48 = 12 contacts × 4 cone
edges). :func:`solve_box_lsq` solves it with a primal-dual interior-point method (Mehrotra
predictor-corrector) in float64. Every Newton system ``(WᵀW + D) dx = r`` with a positive
diagonal D is solved through the Woodbury identity, so an iteration needs one 6×6 Cholesky
factorisation per problem instead of an n×n one; one step of iterative refinement restores
the accuracy that the identity loses when D spans many orders of magnitude.

Optimality certificate. For any v ∈ R⁶ weak duality gives (with a = Wᵀv)::

    E* ≥ max(0, m)² / ‖v‖²,     m = Σ_i min(a_i·lower_i, a_i·upper_i)

(the Lagrangian dual of ½‖Wγ‖², maximised in closed form along the ray t·v). Evaluated at
v = Wγ it is tight at the optimum, so ``gap = ‖Wγ‖² − bound ≥ E(γ) − E*`` is a rigorous,
per-problem bound on the suboptimality of the returned γ. A problem is converged when
``gap ≤ tol_abs + tol_rel·E(γ)``; the iterate of a converged problem is frozen.

The constraints do not depend on W, so by the envelope (Danskin) theorem
``dE*/dW = 2 (Wγ*) γ*ᵀ``: evaluate ``‖W γ*‖²`` with γ* detached to get the exact gradient
(:func:`box_lsq_value` does this).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import torch

from graspsmith.errors import ConfigError, ShapeError

_LOG = logging.getLogger(__name__)

#: Fraction of the distance to the boundary that an interior-point step may travel.
STEP_TO_BOUNDARY = 0.995


@dataclass(frozen=True)
class BoxLsqResult:
    """Solution and optimality certificate of a batch of bounded least-squares problems.

    All tensors are float64 (bool/int64 where noted) on the device of ``W``, without grad.

    Attributes:
        gamma: (B, n) the minimiser γ, strictly inside the bounds.
        value: (B,) ``‖W γ‖²`` at the returned γ (an upper bound on E*).
        lower_bound: (B,) a certified lower bound on E* (weak duality, ≥ 0).
        gap: (B,) ``value − lower_bound`` ≥ E(γ) − E*: the certified suboptimality.
        kkt_residual: (B,) max of the dual residual ‖WᵀWγ − z_l + z_u‖∞ and the largest
            complementarity product (z·slack) at the returned iterate.
        iterations: (B,) int64, interior-point iterations used by each problem.
        converged: (B,) bool, ``gap ≤ tol_abs + tol_rel·value`` was reached.
        finite: (B,) bool, the problem's W was finite; non-finite problems are skipped and
            get NaN gamma/value, ``converged = False``.
    """

    gamma: torch.Tensor
    value: torch.Tensor
    lower_bound: torch.Tensor
    gap: torch.Tensor
    kkt_residual: torch.Tensor
    iterations: torch.Tensor
    converged: torch.Tensor
    finite: torch.Tensor


def _bounds(bound: float | torch.Tensor, B: int, n: int, like: torch.Tensor, name: str):
    t = torch.as_tensor(bound, dtype=torch.float64, device=like.device)
    try:
        return t.expand(B, n).clone()
    except RuntimeError as exc:
        raise ShapeError(
            f"{name} must broadcast to (B, n) = {(B, n)}, got {tuple(t.shape)}"
        ) from exc


def _certificate(W, gamma, lower, upper):
    """``value = ‖Wγ‖²`` and the dual lower bound on E*; W (B,6,n), gamma (B,n)."""
    v = torch.einsum("bkn,bn->bk", W, gamma)  # (B, 6)
    value = (v * v).sum(-1)
    a = torch.einsum("bkn,bk->bn", W, v)  # (B, n) = Wᵀv
    m = torch.minimum(a * lower, a * upper).sum(-1)
    bound = torch.where(
        value > 0, m.clamp_min(0) ** 2 / value.clamp_min(1e-300), torch.zeros_like(m)
    )
    return value, torch.minimum(bound, value)


def solve_box_lsq(
    W: torch.Tensor,
    lower: float | torch.Tensor = 1.0,
    upper: float | torch.Tensor = 21.0,
    *,
    tol_rel: float = 1e-10,
    tol_abs: float = 1e-12,
    max_iter: int = 60,
) -> BoxLsqResult:
    """Solve ``min ‖W γ‖² s.t. lower ≤ γ ≤ upper`` for a batch, to a certified tolerance.

    Args:
        W: (B, m, n) float32/float64, the columns to combine (m = 6 wrench rows for the
            force-closure QP; any m ≥ 1 works). Computation is float64 internally; W is
            not differentiated (see :func:`box_lsq_value`).
        lower: scalar or tensor broadcastable to (B, n), lower bounds on γ.
        upper: scalar or tensor broadcastable to (B, n), upper bounds; ``upper > lower``.
        tol_rel: relative tolerance on the certified gap (dimensionless).
        tol_abs: absolute tolerance on the certified gap, in units of ‖Wγ‖².
        max_iter: iteration cap; problems not converged by then get ``converged = False``.

    Returns:
        :class:`BoxLsqResult`. Never raises for non-finite values inside W: those problems
        are flagged (``finite = False``) and do not affect the others.

    Raises:
        ShapeError: W is not 3-D, or the bounds do not broadcast to (B, n).
        ConfigError: tolerances / max_iter out of range, or ``upper ≤ lower`` somewhere.
    """
    if W.ndim != 3:
        raise ShapeError(f"W must be (B, m, n), got shape {tuple(W.shape)}")
    if not (tol_rel >= 0 and tol_abs >= 0 and tol_rel + tol_abs > 0):
        raise ConfigError(f"tolerances must be >= 0 and not both 0, got {tol_rel=}, {tol_abs=}")
    if max_iter < 1:
        raise ConfigError(f"max_iter must be >= 1, got {max_iter}")
    B, m, n = W.shape
    W = W.detach().to(torch.float64)
    lo = _bounds(lower, B, n, W, "lower")
    hi = _bounds(upper, B, n, W, "upper")
    if not bool((hi > lo).all()):
        raise ConfigError(f"upper must exceed lower everywhere; got lower={lower}, upper={upper}")

    finite = torch.isfinite(W).flatten(1).all(-1)  # (B,)
    W = torch.where(finite[:, None, None], W, torch.zeros_like(W))
    eye = torch.eye(m, dtype=W.dtype, device=W.device)

    # Start in the middle of the box; duals balance the initial gradient so that the dual
    # residual starts at zero and complementarity carries the whole initial gap.
    width = hi - lo
    x = lo + 0.5 * width
    g = torch.einsum("bkn,bk->bn", W, torch.einsum("bkn,bn->bk", W, x))  # WᵀW x
    scale = g.abs().amax(-1, keepdim=True).clamp_min(1.0)
    z1 = g.clamp_min(0) + scale
    z2 = (-g).clamp_min(0) + scale
    iters = torch.zeros(B, dtype=torch.int64, device=W.device)
    active = finite.clone()
    value, bound = _certificate(W, x, lo, hi)
    best_x, best_value, best_bound = x.clone(), value.clone(), bound.clone()
    best_z1, best_z2 = z1.clone(), z2.clone()
    best_gap = value - bound
    for it in range(max_iter):
        conv = (value - bound) <= tol_abs + tol_rel * value
        active = active & ~conv
        if not bool(active.any()):
            break
        idx = active.nonzero().squeeze(-1)
        Wa, xa, z1a, z2a, loa, hia = W[idx], x[idx], z1[idx], z2[idx], lo[idx], hi[idx]
        xn, z1n, z2n = _mehrotra_step(Wa, xa, z1a, z2a, loa, hia, eye)
        vn, bn = _certificate(Wa, xn, loa, hia)
        # A step that left the interior or went non-finite (round-off at a tolerance below
        # what float64 can certify) is rejected and the problem stops at its last iterate.
        ok = (
            torch.isfinite(vn)
            & torch.isfinite(bn)
            & ((xn - loa) > 0).all(-1)
            & ((hia - xn) > 0).all(-1)
            & (z1n > 0).all(-1)
            & (z2n > 0).all(-1)
        )
        if not bool(ok.all()):
            active = active.index_fill(0, idx[~ok], False)
            idx, xn, z1n, z2n, vn, bn = idx[ok], xn[ok], z1n[ok], z2n[ok], vn[ok], bn[ok]
        x = x.index_copy(0, idx, xn)
        z1 = z1.index_copy(0, idx, z1n)
        z2 = z2.index_copy(0, idx, z2n)
        iters = iters.index_add(0, idx, torch.ones_like(idx))
        value = value.index_copy(0, idx, vn)
        bound = bound.index_copy(0, idx, bn)
        # Keep the iterate with the smallest certified gap (the IPM is not monotone in it).
        better = (vn - bn) <= best_gap[idx]
        bi = idx[better]
        best_x = best_x.index_copy(0, bi, xn[better])
        best_z1 = best_z1.index_copy(0, bi, z1n[better])
        best_z2 = best_z2.index_copy(0, bi, z2n[better])
        best_gap = best_gap.index_copy(0, bi, (vn - bn)[better])
        best_value = best_value.index_copy(0, bi, vn[better])
        best_bound = best_bound.index_copy(0, bi, bn[better])
        _LOG.debug("box-lsq iter %d: %d active", it, idx.numel())

    x, z1, z2, value, bound = best_x, best_z1, best_z2, best_value, best_bound
    gap = value - bound
    converged = finite & (gap <= tol_abs + tol_rel * value)
    Qx = torch.einsum("bkn,bk->bn", W, torch.einsum("bkn,bn->bk", W, x))
    rd = (Qx - z1 + z2).abs().amax(-1)
    comp = torch.maximum((x - lo) * z1, (hi - x) * z2).amax(-1)
    kkt = torch.maximum(rd, comp)
    nan = torch.full_like(value, float("nan"))
    if not bool(finite.all()):
        _LOG.warning("solve_box_lsq: %d of %d problems have non-finite W", int((~finite).sum()), B)
    return BoxLsqResult(
        gamma=torch.where(finite[:, None], x, torch.full_like(x, float("nan"))),
        value=torch.where(finite, value, nan),
        lower_bound=torch.where(finite, bound, nan),
        gap=torch.where(finite, gap, nan),
        kkt_residual=torch.where(finite, kkt, nan),
        iterations=iters,
        converged=converged,
        finite=finite,
    )


def _mehrotra_step(W, x, z1, z2, lo, hi, eye):
    """One predictor-corrector iteration for min ½γᵀWᵀWγ on the box; all (b, ...) float64."""
    s1 = x - lo
    s2 = hi - x
    Wx = torch.einsum("bkn,bn->bk", W, x)
    rd = torch.einsum("bkn,bk->bn", W, Wx) - z1 + z2  # dual residual
    n2 = 2 * x.shape[-1]
    mu = ((s1 * z1).sum(-1) + (s2 * z2).sum(-1)) / n2  # (b,)
    dinv = 1.0 / (z1 / s1 + z2 / s2)  # (b, n)
    Wd = W * dinv[:, None, :]
    M = eye + torch.einsum("bkn,bjn->bkj", Wd, W)  # I + W D⁻¹ Wᵀ, SPD ≥ I
    L, _ = torch.linalg.cholesky_ex(M)

    def solve(r):  # (WᵀW + D) dx = r, Woodbury + one refinement step
        def once(rr):
            y = dinv * rr
            t = torch.einsum("bkn,bn->bk", W, y)
            c = torch.cholesky_solve(t.unsqueeze(-1), L).squeeze(-1)
            return y - dinv * torch.einsum("bkn,bk->bn", W, c)

        dx = once(r)
        res = r - torch.einsum("bkn,bk->bn", W, torch.einsum("bkn,bn->bk", W, dx)) - dx / dinv
        return dx + once(res)

    def step_len(s, ds):
        ratio = torch.where(ds < 0, -s / ds, torch.full_like(s, float("inf")))
        return ratio.amin(-1)

    # Predictor (affine scaling): targets s∘z = 0.
    r1, r2 = -s1 * z1, -s2 * z2
    dx = solve(-rd + r1 / s1 - r2 / s2)
    dz1 = (r1 - z1 * dx) / s1
    dz2 = (r2 + z2 * dx) / s2
    a = (
        torch.stack([step_len(s1, dx), step_len(s2, -dx), step_len(z1, dz1), step_len(z2, dz2)], -1)
        .amin(-1)
        .clamp(max=1.0)[:, None]
    )
    mu_aff = (
        ((s1 + a * dx) * (z1 + a * dz1)).sum(-1) + ((s2 - a * dx) * (z2 + a * dz2)).sum(-1)
    ) / n2
    sigma = (mu_aff / mu).clamp(0, 1) ** 3
    # Corrector: centring σμ plus the second-order Mehrotra term.
    smu = (sigma * mu)[:, None]
    r1 = smu - s1 * z1 - dx * dz1
    r2 = smu - s2 * z2 + dx * dz2
    dx = solve(-rd + r1 / s1 - r2 / s2)
    dz1 = (r1 - z1 * dx) / s1
    dz2 = (r2 + z2 * dx) / s2
    a = (
        STEP_TO_BOUNDARY
        * torch.stack(
            [step_len(s1, dx), step_len(s2, -dx), step_len(z1, dz1), step_len(z2, dz2)], -1
        ).amin(-1)
    ).clamp(max=1.0)[:, None]
    return x + a * dx, z1 + a * dz1, z2 + a * dz2


def box_lsq_value(
    W: torch.Tensor,
    lower: float | torch.Tensor = 1.0,
    upper: float | torch.Tensor = 21.0,
    *,
    tol_rel: float = 1e-10,
    tol_abs: float = 1e-12,
    max_iter: int = 60,
) -> torch.Tensor:
    """Differentiable optimal value ``E*(W) = min_{lower≤γ≤upper} ‖Wγ‖²``.

    Solves with :func:`solve_box_lsq` (no grad), then evaluates ``‖W γ*‖²`` with grad, which
    by the envelope theorem has the exact gradient ``2 (Wγ*) γ*ᵀ`` wherever E* is
    differentiable (γ* unique or Wγ* = 0).

    Args:
        W: (B, m, n) float, may require grad.
        lower, upper, tol_rel, tol_abs, max_iter: as in :func:`solve_box_lsq`.

    Returns:
        (B,) tensor in W's dtype; NaN for problems whose W is non-finite.
    """
    res = solve_box_lsq(W, lower, upper, tol_rel=tol_rel, tol_abs=tol_abs, max_iter=max_iter)
    gamma = res.gamma.to(W.dtype)
    v = torch.einsum("bkn,bn->bk", W, gamma)
    return (v * v).sum(-1)


__all__ = ["BoxLsqResult", "box_lsq_value", "solve_box_lsq"]
