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

Two implementations, chosen by ``backend`` (:mod:`graspsmith.backend`):

* the **torch loop** (any device, batched): the reference interior point: the start, the
  Mehrotra step, the certificate, the best-iterate rule and one active-set polish after
  the loop, all written out below;
* the **compiled kernel** (:mod:`graspsmith.rigid.energy.qp_numba`, CPU, one problem at a
  time, each stopping at its own convergence): the same interior point iteration, plus
  three things the torch loop does not do: an early polish once the relative gap is small
  (a crossover that stops 2-3 iterations sooner), a bounded-variable least-squares
  active-set finish for the problems still unconverged after the polish, and a modified
  Cholesky factorisation where ``I + W D⁻¹ Wᵀ`` is numerically singular.

They are not the same algorithm, so they do not return the same γ to round-off. What both
guarantee, and what the tests check (``tests/rigid/energy/test_qp.py``): γ inside the box;
``lower_bound ≤ E* ≤ value`` (the certificate is evaluated independently of how γ was found),
so the two values differ by at most the sum of their certified gaps; ``converged`` means
``gap ≤ tol_abs + tol_rel·value``. Without the polish the interior-point iterates agree to
round-off (same iteration counts almost always). The compiled path is never worse: the
problems it leaves unconverged are solved again by the torch loop and the smaller certified
gap is kept.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import torch

from graspsmith.backend import Backend, dispatch
from graspsmith.errors import ConfigError, ShapeError
from graspsmith.ops.registry import Op, register_op
from graspsmith.rigid.energy import qp_cfg, qp_numba
from graspsmith.tolerances import tol

_LOG = logging.getLogger(__name__)

#: Fraction of the distance to the boundary that an interior-point step may travel.
STEP_TO_BOUNDARY = 0.995
#: One step of iterative refinement after the corrector's Woodbury solve (and the
#: predictor's, if REFINE_PREDICTOR).
REFINE = True
REFINE_PREDICTOR = False
#: The polish snaps a variable to a bound when its slack is below its dual and below this
#: fraction of the box width.
POLISH_SNAP = 1e-3
#: ``backend="auto"`` uses the compiled kernel for CPU tensors with at most this many
#: problems, the torch loop otherwise. Measured on the 2-core CPU
#: (docs/bench_force_closure.md, "Small-batch solver speed"), the kernel is faster at every
#: batch size tried there (B ≤ 1024); the cap only keeps one call from running for seconds
#: on a single core.
COMPILED_MAX_BATCH = 16384


@dataclass(frozen=True)
class BoxLsqResult:
    """Solution and optimality certificate of a batch of bounded least-squares problems.

    All tensors are float64 (bool/int64 where noted) on the device of ``W``, without grad.

    Attributes:
        gamma: (B, n) the minimiser γ, within the bounds.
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


def _mv(W: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """(B, m, n) @ (B, n) -> (B, m)."""
    return torch.bmm(W, x.unsqueeze(-1)).squeeze(-1)


def _mtv(W: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """(B, m, n)ᵀ @ (B, m) -> (B, n)."""
    return torch.bmm(v.unsqueeze(1), W).squeeze(1)


def _certificate(W, gamma, lower, upper):
    """``value = ‖Wγ‖²``, the dual lower bound on E* and ``WᵀWγ``; W (B,6,n), gamma (B,n)."""
    v = _mv(W, gamma)  # (B, 6)
    value = (v * v).sum(-1)
    a = _mtv(W, v)  # (B, n) = Wᵀv
    m = torch.minimum(a * lower, a * upper).sum(-1)
    bound = torch.where(
        value > 0, m.clamp_min(0) ** 2 / value.clamp_min(tol.div_guard), torch.zeros_like(m)
    )
    return value, torch.minimum(bound, value), a


def solve_box_lsq(
    W: torch.Tensor,
    lower: float | torch.Tensor = qp_cfg.LOWER,
    upper: float | torch.Tensor = qp_cfg.UPPER,
    *,
    tol_rel: float = qp_cfg.TOL_REL,
    tol_abs: float = qp_cfg.TOL_ABS,
    max_iter: int = qp_cfg.MAX_ITER,
    polish: bool = True,
    backend: Backend = "auto",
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
        polish: finish with one batched active-set polish step (kept per problem only where
            it lowers the certified gap).
        backend: ``"compiled"`` (CPU only; the kernel that solves and polishes each problem
            on its own, several times faster than torch at these sizes, where torch's cost
            is per-operation overhead), ``"torch"`` (the reference loop, any device), or
            ``"auto"``: compiled for CPU tensors with B ≤ :data:`COMPILED_MAX_BATCH`, torch
            otherwise. See the module docstring for what each guarantees.

    Returns:
        :class:`BoxLsqResult`. Never raises for non-finite values inside W: those problems
        are flagged (``finite = False``) and do not affect the others.

    Raises:
        ShapeError: W is not 3-D, or the bounds do not broadcast to (B, n).
        ConfigError: tolerances / max_iter out of range, ``upper ≤ lower`` somewhere, an
            unknown ``backend`` or ``"compiled"`` for W off the CPU.
    """
    if W.ndim != 3:
        raise ShapeError(f"W must be (B, m, n), got shape {tuple(W.shape)}")
    if not (tol_rel >= 0 and tol_abs >= 0 and tol_rel + tol_abs > 0):
        raise ConfigError(f"tolerances must be >= 0 and not both 0, got {tol_rel=}, {tol_abs=}")
    if max_iter < 1:
        raise ConfigError(f"max_iter must be >= 1, got {max_iter}")
    solve = dispatch(BOX_LSQ, backend, W.device, batch=W.shape[0])
    compiled = solve is BOX_LSQ.compiled
    B, m, n = W.shape
    W = W.detach().to(torch.float64)
    lo = _bounds(lower, B, n, W, "lower")
    hi = _bounds(upper, B, n, W, "upper")
    if not bool((hi > lo).all()):
        raise ConfigError(f"upper must exceed lower everywhere; got lower={lower}, upper={upper}")

    opts = dict(tol_rel=tol_rel, tol_abs=tol_abs, max_iter=max_iter, polish=polish)
    res = _solve(solve, W, lo, hi, **opts)
    if compiled:
        # On a nearly singular problem round-off decides whether (and when) the interior
        # point converges. Problems the kernel (with its active-set finish) did not converge
        # are solved again by the torch loop; the result with the smaller certified gap is
        # kept, so the compiled path is never worse.
        retry = (res.finite & ~res.converged).nonzero().squeeze(-1)
        if retry.numel():
            again = _solve(BOX_LSQ.reference, W[retry], lo[retry], hi[retry], **opts)
            take = again.gap < res.gap[retry]
            res = _merge(res, retry[take], again, take.nonzero().squeeze(-1))
    if not bool(res.finite.all()):
        _LOG.warning(
            "solve_box_lsq: %d of %d problems have non-finite W", int((~res.finite).sum()), B
        )
    return res


def _merge(res: BoxLsqResult, at: torch.Tensor, other: BoxLsqResult, rows: torch.Tensor):
    """``res`` with its problems ``at`` replaced by ``other``'s problems ``rows``."""
    fields = {}
    for name in BoxLsqResult.__dataclass_fields__:
        t = getattr(res, name).clone()
        t[at] = getattr(other, name)[rows]
        fields[name] = t
    return BoxLsqResult(**fields)


def _solve(solve, W, lo, hi, **opts) -> BoxLsqResult:
    """:func:`solve_box_lsq` after validation by ``solve`` (one of :data:`BOX_LSQ`'s twins);
    W (B, m, n) float64, lo/hi (B, n)."""
    finite = torch.isfinite(W).flatten(1).all(-1)  # (B,)
    W = torch.where(finite[:, None, None], W, torch.zeros_like(W))
    return solve(W, lo, hi, finite, **opts)


def _solve_compiled(W, lo, hi, finite, *, tol_rel, tol_abs, max_iter, polish) -> BoxLsqResult:
    """The compiled kernel (CPU): each problem solved, polished and finished on its own.
    W (B, m, n) float64 with non-finite problems zeroed, lo/hi (B, n), finite (B,) bool."""
    opts = dict(tol_rel=tol_rel, tol_abs=tol_abs, max_iter=max_iter)
    k = qp_numba.solve(
        W.numpy(), lo.numpy(), hi.numpy(), finite.numpy(), step_to_boundary=STEP_TO_BOUNDARY,
        refine=REFINE, refine_predictor=REFINE_PREDICTOR, polish=polish,
        polish_snap=POLISH_SNAP, **opts,
    )
    value, bound = torch.from_numpy(k.value), torch.from_numpy(k.bound)
    gap = value - bound
    return BoxLsqResult(
        gamma=torch.from_numpy(k.gamma), value=value, lower_bound=bound, gap=gap,
        kkt_residual=torch.from_numpy(k.kkt), iterations=torch.from_numpy(k.iterations),
        converged=finite & (gap <= tol_abs + tol_rel * value), finite=finite,
    )


def _solve_torch(W, lo, hi, finite, *, tol_rel, tol_abs, max_iter, polish) -> BoxLsqResult:
    """The reference interior-point loop (any device), then the batched polish; arguments
    as :func:`_solve_compiled`."""
    opts = dict(tol_rel=tol_rel, tol_abs=tol_abs, max_iter=max_iter)
    best, best_value, best_bound, iters = _ipm_loop_torch(W, lo, hi, finite, **opts)

    x, s1, s2, z1, z2, _ = best.unbind(0)
    x = x.clamp(lo, hi)
    value, bound = best_value, best_bound
    if polish:
        x, value, bound = _polish(W, x, s1, s2, z1, z2, lo, hi, value, bound)
    gap = value - bound
    converged = finite & (gap <= tol_abs + tol_rel * value)
    rd = (_mtv(W, _mv(W, x)) - z1 + z2).abs().amax(-1)
    comp = torch.maximum(s1 * z1, s2 * z2).amax(-1)
    kkt = torch.maximum(rd, comp)
    nan = torch.full_like(value, float("nan"))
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


def _ipm_loop_torch(W, lo, hi, finite, *, tol_rel, tol_abs, max_iter):
    """The reference interior-point loop in torch (any device), batched; ``qp_numba`` runs the
    same iteration per problem on CPU and adds the early polish, the active-set finish and
    the modified Cholesky (see the module docstring).

    W: (B, m, n) float64 with non-finite problems zeroed, lo/hi: (B, n), finite: (B,) bool.
    Returns the best iterate ``(6, B, n)`` (x, s1, s2, z1, z2, WᵀWx), its value and bound
    (B,) and the iteration counts (B,) int64.
    """
    B, m, n = W.shape
    eye = torch.eye(m, dtype=W.dtype, device=W.device)

    # State: x, slacks s1 = x − lo and s2 = hi − x kept as separate variables (so that they
    # can shrink far below the float64 resolution of x near a bound), duals z1, z2 > 0.
    # Start in the middle of the box; duals balance the initial gradient so that the dual
    # residual starts at zero and complementarity carries the whole initial gap.
    width = hi - lo
    x = lo + 0.5 * width
    s1 = 0.5 * width
    s2 = 0.5 * width
    g = _mtv(W, _mv(W, x))  # WᵀW x
    scale = g.abs().amax(-1, keepdim=True).clamp_min(1.0)
    z1 = g.clamp_min(0) + scale
    z2 = (-g).clamp_min(0) + scale
    state = torch.stack([x, s1, s2, z1, z2, g], 0)  # (6, B, n); g = WᵀWx is carried along
    iters = torch.zeros(B, dtype=torch.int64, device=W.device)
    active = finite.clone()
    value, bound, _ = _certificate(W, x, lo, hi)
    best = state.clone()
    best_value, best_bound = value.clone(), bound.clone()
    for it in range(max_iter):
        conv = (best_value - best_bound) <= tol_abs + tol_rel * best_value
        active = active & ~conv
        if not bool(active.any()):
            break
        idx = active.nonzero().squeeze(-1)
        Wa, loa, hia = W[idx], lo[idx], hi[idx]
        new = _mehrotra_step(Wa, state[:, idx], loa, hia, eye)
        vn, bn, gn = _certificate(Wa, new[0].clamp(loa, hia), loa, hia)
        new = torch.cat([new, gn.unsqueeze(0)], 0)
        # A step that went non-finite or non-positive (round-off far below what float64 can
        # certify) is rejected and the problem stops at its best iterate.
        ok = torch.isfinite(vn) & torch.isfinite(bn) & (new[1:5] > 0).all(0).all(-1)
        ok = ok & torch.isfinite(new).all(0).all(-1)
        if not bool(ok.all()):
            active = active.index_fill(0, idx[~ok], False)
            idx, new, vn, bn = idx[ok], new[:, ok], vn[ok], bn[ok]
        state = state.index_copy(1, idx, new)
        iters = iters.index_add(0, idx, torch.ones_like(idx))
        # Keep the iterate with the smallest certified gap (the IPM is not monotone in it).
        better = (vn - bn) <= (best_value - best_bound)[idx]
        bi = idx[better]
        best = best.index_copy(1, bi, new[:, better])
        best_value = best_value.index_copy(0, bi, vn[better])
        best_bound = best_bound.index_copy(0, bi, bn[better])
        _LOG.debug("box-lsq iter %d: %d active", it, idx.numel())

    return best, best_value, best_bound, iters


def _polish(W, x, s1, s2, z1, z2, lo, hi, value, bound):
    """Active-set polish of an interior-point iterate.

    Variables whose slack is below their dual (and small) are snapped to that bound; the
    others are moved by the minimum-norm correction that makes the least-squares residual
    stationary on them (``torch.linalg.lstsq``, gelsd). The polished point is kept per
    problem only if it is inside the box and its certified gap is smaller.
    """
    width = hi - lo
    at_lo = (s1 < z1) & (s1 < POLISH_SNAP * width)
    at_hi = (s2 < z2) & (s2 < POLISH_SNAP * width) & ~at_lo
    free = ~(at_lo | at_hi)
    x_snap = torch.where(at_lo, lo, torch.where(at_hi, hi, x))
    WF = W * free[:, None, :].to(W.dtype)
    r = -_mv(W, x_snap)
    delta = torch.linalg.lstsq(WF, r.unsqueeze(-1), driver="gelsd").solution.squeeze(-1)
    xp = torch.where(free, x_snap + delta, x_snap)
    vp, bp, _ = _certificate(W, xp, lo, hi)
    inside = ((xp >= lo) & (xp <= hi)).all(-1)
    take = inside & torch.isfinite(vp) & torch.isfinite(bp) & ((vp - bp) < (value - bound))
    return (
        torch.where(take[:, None], xp, x),
        torch.where(take, vp, value),
        torch.where(take, bp, bound),
    )


def _mehrotra_step(W, state, lo, hi, eye):
    """One predictor-corrector iteration for min ½γᵀWᵀWγ s.t. γ − s1 = lo, γ + s2 = hi.

    ``state`` is (6, b, n): x, s1, s2, z1, z2 and g = WᵀWx (float64); returns the next
    (5, b, n) x, s1, s2, z1, z2.
    """
    x, s1, s2, z1, z2, g = state.unbind(0)
    rp1 = x - s1 - lo  # primal residuals (≈ 0: round-off only)
    rp2 = x + s2 - hi
    rd = g - z1 + z2  # dual residual
    n2 = 2 * x.shape[-1]
    mu = ((s1 * z1).sum(-1) + (s2 * z2).sum(-1)) / n2  # (b,)
    dinv = 1.0 / (z1 / s1 + z2 / s2)  # (b, n)
    Wd = W * dinv[:, None, :]
    M = eye + torch.bmm(Wd, W.transpose(1, 2))  # I + W D⁻¹ Wᵀ, SPD ≥ I
    L, _ = torch.linalg.cholesky_ex(M)

    def solve(r, refine):  # (WᵀW + D) dx = r by Woodbury, plus one refinement step
        def once(rr):
            y = dinv * rr
            c = torch.cholesky_solve(_mv(W, y).unsqueeze(-1), L).squeeze(-1)
            return y - dinv * _mtv(W, c)

        dx = once(r)
        if not refine:
            return dx
        res = r - _mtv(W, _mv(W, dx)) - dx / dinv
        return dx + once(res)

    def direction(rc1, rc2, refine):
        dx = solve(-rd + (rc1 - z1 * rp1) / s1 - (rc2 + z2 * rp2) / s2, refine)
        ds1 = dx + rp1
        ds2 = -dx - rp2
        dz1 = (rc1 - z1 * ds1) / s1
        dz2 = (rc2 - z2 * ds2) / s2
        return dx, ds1, ds2, dz1, dz2

    def max_step(ds1, ds2, dz1, dz2):
        def one(v, dv):
            return torch.where(dv < 0, -v / dv, torch.full_like(v, float("inf"))).amin(-1)

        return torch.stack([one(s1, ds1), one(s2, ds2), one(z1, dz1), one(z2, dz2)], -1).amin(-1)

    # Predictor (affine scaling): targets s∘z = 0.
    # The predictor only sets the centring σ, so it skips the refinement.
    dx, ds1, ds2, dz1, dz2 = direction(-s1 * z1, -s2 * z2, REFINE_PREDICTOR)
    a = max_step(ds1, ds2, dz1, dz2).clamp(max=1.0)[:, None]
    mu_aff = (
        ((s1 + a * ds1) * (z1 + a * dz1)).sum(-1) + ((s2 + a * ds2) * (z2 + a * dz2)).sum(-1)
    ) / n2
    sigma = (mu_aff / mu).clamp(0, 1) ** 3
    # Corrector: centring σμ plus the second-order Mehrotra term.
    smu = (sigma * mu)[:, None]
    dx, ds1, ds2, dz1, dz2 = direction(smu - s1 * z1 - ds1 * dz1, smu - s2 * z2 - ds2 * dz2, REFINE)
    a = (STEP_TO_BOUNDARY * max_step(ds1, ds2, dz1, dz2)).clamp(max=1.0)[:, None]
    return torch.stack([x + a * dx, s1 + a * ds1, s2 + a * ds2, z1 + a * dz1, z2 + a * dz2], 0)


def box_lsq_value(
    W: torch.Tensor,
    lower: float | torch.Tensor = qp_cfg.LOWER,
    upper: float | torch.Tensor = qp_cfg.UPPER,
    *,
    backend: Backend = "auto",
    tol_rel: float = qp_cfg.TOL_REL,
    tol_abs: float = qp_cfg.TOL_ABS,
    max_iter: int = qp_cfg.MAX_ITER,
) -> torch.Tensor:
    """Differentiable optimal value ``E*(W) = min_{lower≤γ≤upper} ‖Wγ‖²``.

    Solves with :func:`solve_box_lsq` (no grad), then evaluates ``‖W γ*‖²`` with grad, which
    by the envelope theorem has the exact gradient ``2 (Wγ*) γ*ᵀ`` wherever E* is
    differentiable (γ* unique or Wγ* = 0).

    Args:
        W: (B, m, n) float, may require grad.
        lower, upper, tol_rel, tol_abs, max_iter, backend: as in :func:`solve_box_lsq`.

    Returns:
        (B,) tensor in W's dtype; NaN for problems whose W is non-finite.
    """
    res = solve_box_lsq(W, lower, upper, tol_rel=tol_rel, tol_abs=tol_abs, max_iter=max_iter,
                        backend=backend)
    gamma = res.gamma.to(W.dtype)
    v = _mv(W, gamma)
    return (v * v).sum(-1)


BOX_LSQ = register_op(Op(
    "qp.box_lsq", compiled=_solve_compiled, reference=_solve_torch,
    auto_max_batch=COMPILED_MAX_BATCH,
    doc="(W (B, m, n) float64, lower (B, n), upper (B, n), finite (B,) bool; tol_rel, tol_abs, "
        "max_iter, polish) -> BoxLsqResult: min |W g|^2 over the box, certified gap",
))

__all__ = ["BOX_LSQ", "BoxLsqResult", "box_lsq_value", "solve_box_lsq"]
