"""NumPy kernel of the interior-point loop of :func:`graspsmith.rigid.energy.qp.solve_box_lsq`.

Used for CPU tensors (``backend="auto"`` up to ``qp.NUMPY_MAX_BATCH`` problems). At the
sizes of the force-closure QP (W: (B, 6, 48)) the loop's arithmetic is negligible and its
cost is per-operation overhead, which is several times lower for NumPy on small arrays than
for torch. The algorithm is the one of ``qp._mehrotra_step`` / ``qp._ipm_loop_torch``
(same start, steps, certificate, acceptance and best-iterate rules), with overhead-only
changes:

* the state is one (6, b, n) array, so the two (slack, dual) pairs, the step-to-boundary
  ratios and the direction updates are one array operation each;
* ``M = I + W D⁻¹ Wᵀ`` (m×m) is factorised once per iteration into ``A = L⁻¹W`` (M = LLᵀ,
  :func:`cholesky_inverse_factor`, vectorised over the batch), so that each of the three
  Woodbury solves of an iteration is two small matrix products and no LAPACK call (per
  problem, and threaded) sits inside the loop;
* the active problems are gathered only when the active set changes.

One numerical difference: where M is not numerically positive definite (condition ≳ 1e16,
nearly singular problems late in the iteration), the torch loop goes on with LAPACK's failed
factor, while here the non-positive pivots' directions are dropped (a modified Cholesky).
Either way the step is only accepted if it stays interior and finite, and the certificate
is evaluated independently. Elsewhere the two loops agree to float64 round-off (the
iterates differ by a few ulps, the certified optima by ~1e-13 relative); ``solve_box_lsq``
re-solves in torch any problem this loop does not converge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_SIGN = np.array([1.0, -1.0])[:, None, None]  # ds1 = +dx + rp1, ds2 = −dx − rp2


@dataclass(frozen=True)
class IpmIterate:
    """Best interior-point iterate of each problem (NumPy arrays, float64 unless noted).

    Attributes:
        state: (6, B, n) x, s1, s2, z1, z2 and g = WᵀWx of the iterate with the smallest
            certified gap (see :func:`graspsmith.rigid.energy.qp.solve_box_lsq`).
        value: (B,) ‖Wx‖² at clamp(x, lower, upper).
        bound: (B,) the certified lower bound on E* at that point.
        iterations: (B,) int64 accepted interior-point iterations.
    """

    state: np.ndarray
    value: np.ndarray
    bound: np.ndarray
    iterations: np.ndarray


def _mv(W: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(b, m, n) @ (b, n) -> (b, m)."""
    return (W @ x[..., None])[..., 0]


def cholesky_inverse_factor(M: np.ndarray) -> np.ndarray:
    """``L⁻¹`` for ``M = L Lᵀ``, M: (b, m, m) symmetric positive definite; returns (b, m, m).

    Gaussian elimination without pivoting on ``[M | I]`` (stable for SPD M, the same
    arithmetic as a Cholesky factorisation followed by forward substitution on I), one
    vectorised row operation per column. Never raises; non-finite M gives non-finite
    entries (the caller then rejects the step).
    """
    b, m, _ = M.shape
    # Batch axis last, so that every row operation runs over contiguous (…, b) blocks.
    G = np.zeros((m, 2 * m, b))
    G[:, :m] = M.transpose(1, 2, 0)
    G[:, m:] = np.eye(m)[:, :, None]
    d = np.empty((m, b))  # pivots
    for j in range(m):
        # A pivot that is not positive (M not numerically positive definite) is replaced by
        # +inf: that direction is dropped from the Woodbury correction (row j of L⁻¹ = 0),
        # as in the modified Cholesky factorisations of interior-point codes (S. Wright,
        # "Modified Cholesky factorizations in interior-point algorithms for linear
        # programming", SIAM J. Optim. 9, 1999).
        d[j] = np.where(G[j, j] > 0, G[j, j], np.inf)
        if j + 1 < m:
            f = G[j + 1 :, j] / d[j]  # (m−j−1, b) multipliers
            G[j + 1 :, j:] -= f[:, None, :] * G[j, None, j:]
    # Now G = [D·Uᵀ | U⁻¹] with M = U D Uᵀ, U unit lower triangular: L⁻¹ = D^(−1/2) U⁻¹.
    return np.ascontiguousarray((G[:, m:] / np.sqrt(d)[:, None, :]).transpose(2, 0, 1))


def certificate(W, Wt, x, lo, hi):
    """``value = ‖Wx‖²``, the dual lower bound on E* and ``WᵀWx``; see ``qp._certificate``.

    W: (b, m, n), Wt: (b, n, m) its transpose, x / lo / hi: (b, n). (``qp._certificate``'s
    ``where(value > 0, …, 0)`` is implied by the final ``minimum(…, value)``.)
    """
    v = _mv(W, x)
    value = (v * v).sum(-1)
    a = _mv(Wt, v)
    mm = np.minimum(a * lo, a * hi).sum(-1)
    bound = np.minimum(np.maximum(mm, 0.0) ** 2 / np.maximum(value, 1e-300), value)
    return value, bound, a


def mehrotra_step(W, Wr, Wt, S, lo, hi, step_to_boundary, refine, refine_predictor):
    """One predictor-corrector iteration; see ``qp._mehrotra_step``.

    W: (b, m, n), Wr: (m, b, n) the same values row-major over the batch, Wt: (b, n, m) a
    transposed view; S: (6, b, n) x, s1, s2, z1, z2, g. Returns (6, b, n) with the new x,
    s1, s2, z1, z2 in rows 0–4 and row 5 uninitialised (the caller stores g there).
    """
    _, b, n = S.shape
    x, g = S[0], S[5]
    s, z = S[1:3], S[3:5]  # (2, b, n) slacks and their duals
    q = np.empty((2, b, n))
    np.subtract(x - s[0], lo, out=q[0])  # rp1 = x − s1 − lo
    np.subtract(hi, x + s[1], out=q[1])  # −rp2 = −(x + s2 − hi)
    rd = g - z[0] + z[1]
    sz = s * z
    mu = sz.sum(0).sum(-1) / (2 * n)
    zs = z / s
    dinv = 1.0 / (zs[0] + zs[1])  # (b, n)
    M = (Wr * dinv).transpose(1, 0, 2) @ Wt  # (b, m, m) W D⁻¹ Wᵀ
    M += np.eye(M.shape[-1])
    A = cholesky_inverse_factor(M) @ W  # (b, m, n) L⁻¹W, so Wᵀ M⁻¹ W = AᵀA
    At = A.transpose(0, 2, 1)

    def once(rr):  # Woodbury: (WᵀW + D)⁻¹ rr = D⁻¹rr − D⁻¹ Wᵀ M⁻¹ W D⁻¹rr
        y = dinv * rr
        return y - dinv * _mv(At, _mv(A, y))

    def solve(r, ref):
        dx = once(r)
        if not ref:
            return dx
        return dx + once(r - _mv(Wt, _mv(W, dx)) - dx / dinv)

    def direction(rc, ref):  # rc: (2, b, n) complementarity targets; returns (5, b, n)
        t = (rc - z * q) / s
        D = np.empty((5, b, n))
        D[0] = solve(-rd + t[0] - t[1], ref)
        np.multiply(_SIGN, D[0], out=D[1:3])
        D[1:3] += q
        np.divide(rc - z * D[1:3], s, out=D[3:5])
        return D

    def max_step(D):  # largest a with S[1:5] + a·D[1:5] ≥ 0, as 1 / max(−dv / v, 0)
        return 1.0 / np.maximum(-(D[1:5] / S[1:5]).min(0).min(-1), 0.0)

    # Predictor (affine scaling), then corrector with centring σμ and the Mehrotra term.
    D = direction(-sz, refine_predictor)
    a = np.minimum(max_step(D), 1.0)[:, None]
    mu_aff = ((s + a * D[1:3]) * (z + a * D[3:5])).sum(0).sum(-1) / (2 * n)
    sigma = np.clip(mu_aff / mu, 0.0, 1.0) ** 3
    rc = (sigma * mu)[:, None] - sz - D[1:3] * D[3:5]
    D = direction(rc, refine)
    a = np.minimum(step_to_boundary * max_step(D), 1.0)[:, None]
    out = np.empty((6, b, n))
    np.add(S[:5], a * D, out=out[:5])
    return out


def _finish(new, W, lo, hi):
    """Certificate of a step (stores g = WᵀWx in ``new[5]``) and whether it is accepted.

    A step that went non-finite or non-positive (round-off far below what float64 can
    certify) is rejected: the problem then stops at its best iterate.
    """
    xc = np.minimum(np.maximum(new[0], lo), hi)
    vn, bn, new[5] = certificate(W, W.transpose(0, 2, 1), xc, lo, hi)
    ok = np.isfinite(vn) & np.isfinite(bn) & (new[1:5] > 0).all(0).all(-1)
    ok &= np.isfinite(new).all(0).all(-1)
    return vn, bn, ok


def ipm_loop(W, lo, hi, active, *, tol_rel, tol_abs, max_iter, step_to_boundary, refine,
             refine_predictor) -> IpmIterate:
    """Run the interior point on the ``active`` problems; see ``qp._ipm_loop_torch``.

    Args:
        W: (B, m, n) float64, finite (non-finite problems zeroed and not active).
        lo, hi: (B, n) float64 bounds, hi > lo.
        active: (B,) bool, the problems to solve.
        tol_rel, tol_abs, max_iter, step_to_boundary, refine, refine_predictor: as in
            :mod:`graspsmith.rigid.energy.qp`.
    """
    B, _, n = W.shape
    Wt = W.transpose(0, 2, 1)
    Wr = np.ascontiguousarray(W.transpose(1, 0, 2))  # (m, B, n)
    with np.errstate(all="ignore"):
        width = hi - lo
        S = np.empty((6, B, n))
        S[0] = lo + 0.5 * width
        S[1] = 0.5 * width
        S[2] = 0.5 * width
        g = _mv(Wt, _mv(W, S[0]))
        scale = np.maximum(np.abs(g).max(-1, keepdims=True), 1.0)
        S[3] = np.maximum(g, 0.0) + scale
        S[4] = np.maximum(-g, 0.0) + scale
        S[5] = g
        value, bound, _ = certificate(W, Wt, S[0], lo, hi)
        best = S.copy()
        iters = np.zeros(B, dtype=np.int64)

        # The active problems, compacted: their data, current and best iterates, counts.
        idx = np.flatnonzero(active)
        Wa, Wra, loa, hia = W[idx], Wr[:, idx], lo[idx], hi[idx]
        Sa, bva, bba, ita = S[:, idx], value[idx], bound[idx], np.zeros(idx.size, np.int64)
        Ba = Sa.copy()  # best iterate

        def retire(out):  # write back the best iterates of `out`, drop them from the set
            nonlocal idx, Wa, Wra, loa, hia, Sa, bva, bba, ita, Ba
            j = idx[out]
            best[:, j], value[j], bound[j], iters[j] = Ba[:, out], bva[out], bba[out], ita[out]
            k = ~out
            idx, Wa, Wra, loa, hia = idx[k], Wa[k], Wra[:, k], loa[k], hia[k]
            Sa, bva, bba, ita, Ba = Sa[:, k], bva[k], bba[k], ita[k], Ba[:, k]

        for _ in range(max_iter):
            conv = (bva - bba) <= tol_abs + tol_rel * bva
            if conv.any():
                retire(conv)
            if idx.size == 0:
                break
            Wta = Wa.transpose(0, 2, 1)
            new = mehrotra_step(Wa, Wra, Wta, Sa, loa, hia, step_to_boundary, refine,
                                refine_predictor)
            vn, bn, ok = _finish(new, Wa, loa, hia)
            if not ok.all():
                retire(~ok)
                new, vn, bn = new[:, ok], vn[ok], bn[ok]
                if idx.size == 0:
                    break
            Sa = new
            ita += 1
            better = (vn - bn) <= (bva - bba)
            Ba = np.where(better[:, None], new, Ba)
            bva = np.where(better, vn, bva)
            bba = np.where(better, bn, bba)
        if idx.size:
            retire(np.ones(idx.size, dtype=bool))
    return IpmIterate(state=best, value=value, bound=bound, iterations=iters)
