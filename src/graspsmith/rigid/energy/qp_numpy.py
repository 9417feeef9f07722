"""NumPy kernel of the interior-point loop of :func:`graspsmith.rigid.energy.qp.solve_box_lsq`.

Used for CPU tensors. At the sizes of the force-closure QP (W: (B, 6, 48), B ≈ 32–1024) the
loop's arithmetic is negligible and its cost is per-operation overhead, which is several
times lower for NumPy on small arrays than for torch. The algorithm is the one of
``qp._mehrotra_step`` / ``qp._ipm_loop_torch``, operation for operation, with three
overhead-only changes:

* the four (slack, dual) pairs are stacked, so the step-to-boundary ratio, the
  complementarity products and the direction updates are one array operation each;
* the m×m system ``M = I + W D⁻¹ Wᵀ`` is factorised once per iteration into ``A = L⁻¹W``
  (M = LLᵀ, by vectorised elimination, :func:`cholesky_inverse_factor`), so that each of the
  three Woodbury solves of an iteration is two small matrix products (``AᵀA = WᵀM⁻¹W``) and
  no LAPACK call (whose threading interferes with torch's) is made inside the loop;
* the active problems are gathered only when the active set changes (a problem converged
  or its step was rejected), not at every iteration.

The result agrees with the torch loop to float64 round-off (the iterates differ by a few
ulps per iteration, so the certified optimum agrees to ~1e-13 relative).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_SIGN = np.array([1.0, -1.0])[None, :, None]  # ds1 = +dx + rp1, ds2 = −dx − rp2


@dataclass(frozen=True)
class IpmIterate:
    """Best interior-point iterate of each problem (NumPy arrays, float64 unless noted).

    Attributes:
        state: (B, 6, n) x, s1, s2, z1, z2 and g = WᵀWx of the iterate with the smallest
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
    vectorised row operation per column. Never raises: a problem whose M is not
    numerically positive definite gets NaN (from the square root of a non-positive pivot)
    or non-finite entries, and its step is then rejected by the caller.
    """
    b, m, _ = M.shape
    G = np.zeros((b, m, 2 * m))
    G[:, :, :m] = M
    G[:, :, m:] = np.eye(m)
    for j in range(m - 1):
        f = G[:, j + 1 :, j] / G[:, j, j, None]  # (b, m−j−1) multipliers
        G[:, j + 1 :, j:] -= f[:, :, None] * G[:, j, None, j:]
    # Now G = [D·Uᵀ | U⁻¹] with M = U D Uᵀ, U unit lower triangular: L⁻¹ = D^(−1/2) U⁻¹.
    d = np.diagonal(G[:, :, :m], axis1=1, axis2=2)  # (b, m) pivots
    return G[:, :, m:] / np.sqrt(d)[:, :, None]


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


def mehrotra_step(W, Wt, S, lo, hi, step_to_boundary, refine, refine_predictor):
    """One predictor-corrector iteration; see ``qp._mehrotra_step``.

    S: (b, 6, n) x, s1, s2, z1, z2, g. Returns (b, 6, n) with the new x, s1, s2, z1, z2 in
    rows 0–4 and row 5 uninitialised (the caller stores g there).
    """
    b, _, n = S.shape
    x, g = S[:, 0], S[:, 5]
    s, z = S[:, 1:3], S[:, 3:5]  # (b, 2, n) slacks and their duals
    q = np.empty((b, 2, n))
    np.subtract(x - s[:, 0], lo, out=q[:, 0])  # rp1 = x − s1 − lo
    np.subtract(hi, x + s[:, 1], out=q[:, 1])  # −rp2 = −(x + s2 − hi)
    rd = g - z[:, 0] + z[:, 1]
    sz = s * z
    mu = sz.sum((1, 2)) / (2 * n)
    zs = z / s
    dinv = 1.0 / (zs[:, 0] + zs[:, 1])  # (b, n)
    M = (W * dinv[:, None, :]) @ Wt  # (b, m, m); + I inside the factorisation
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

    def direction(rc, ref):  # rc: (b, 2, n) complementarity targets; returns (b, 5, n)
        t = (rc - z * q) / s
        D = np.empty((b, 5, n))
        D[:, 0] = solve(-rd + t[:, 0] - t[:, 1], ref)
        np.multiply(_SIGN, D[:, 0, None], out=D[:, 1:3])
        D[:, 1:3] += q
        np.divide(rc - z * D[:, 1:3], s, out=D[:, 3:5])
        return D

    def max_step(D):  # largest a with S[1:5] + a·D[1:5] ≥ 0, as 1 / max(−dv / v, 0)
        return 1.0 / np.maximum(-(D[:, 1:5] / S[:, 1:5]).min((1, 2)), 0.0)

    # Predictor (affine scaling), then corrector with centring σμ and the Mehrotra term.
    D = direction(-sz, refine_predictor)
    a = np.minimum(max_step(D), 1.0)[:, None, None]
    mu_aff = ((s + a * D[:, 1:3]) * (z + a * D[:, 3:5])).sum((1, 2)) / (2 * n)
    sigma = np.clip(mu_aff / mu, 0.0, 1.0) ** 3
    rc = (sigma * mu)[:, None, None] - sz - D[:, 1:3] * D[:, 3:5]
    D = direction(rc, refine)
    a = np.minimum(step_to_boundary * max_step(D), 1.0)[:, None, None]
    out = np.empty((b, 6, n))
    np.add(S[:, :5], a * D, out=out[:, :5])
    return out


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
    with np.errstate(all="ignore"):
        width = hi - lo
        S = np.empty((B, 6, n))
        S[:, 0] = lo + 0.5 * width
        S[:, 1] = 0.5 * width
        S[:, 2] = 0.5 * width
        g = _mv(Wt, _mv(W, S[:, 0]))
        scale = np.maximum(np.abs(g).max(-1, keepdims=True), 1.0)
        S[:, 3] = np.maximum(g, 0.0) + scale
        S[:, 4] = np.maximum(-g, 0.0) + scale
        S[:, 5] = g
        value, bound, _ = certificate(W, Wt, S[:, 0], lo, hi)
        best = S.copy()
        iters = np.zeros(B, dtype=np.int64)

        # The active problems, compacted: their data, current and best iterates, counts.
        idx = np.flatnonzero(active)
        act = [W[idx], lo[idx], hi[idx], S[idx], value[idx], bound[idx]]
        act.append(act[3].copy())  # best iterate
        act.append(np.zeros(idx.size, dtype=np.int64))  # iterations
        Wa, loa, hia, Sa, bva, bba, Ba, ita = act

        def retire(out):  # write back the best iterates of `out`, drop them from the set
            nonlocal idx
            j = idx[out]
            best[j], value[j], bound[j], iters[j] = Ba[out], bva[out], bba[out], ita[out]
            keep = ~out
            idx = idx[keep]
            return [v[keep] for v in (Wa, loa, hia, Sa, bva, bba, Ba, ita)]

        for _ in range(max_iter):
            conv = (bva - bba) <= tol_abs + tol_rel * bva
            if conv.any():
                Wa, loa, hia, Sa, bva, bba, Ba, ita = retire(conv)
            if idx.size == 0:
                break
            Wta = Wa.transpose(0, 2, 1)
            new = mehrotra_step(Wa, Wta, Sa, loa, hia, step_to_boundary, refine,
                                refine_predictor)
            xc = np.minimum(np.maximum(new[:, 0], loa), hia)
            vn, bn, new[:, 5] = certificate(Wa, Wta, xc, loa, hia)
            # Reject non-finite / non-positive steps: the problem stops at its best iterate.
            ok = np.isfinite(vn) & np.isfinite(bn) & (new[:, 1:5] > 0).all((1, 2))
            ok &= np.isfinite(new).all((1, 2))
            if not ok.all():
                Wa, loa, hia, Sa, bva, bba, Ba, ita = retire(~ok)
                new, vn, bn = new[ok], vn[ok], bn[ok]
                if idx.size == 0:
                    break
            Sa = new
            ita += 1
            better = (vn - bn) <= (bva - bba)
            Ba = np.where(better[:, None, None], new, Ba)
            bva = np.where(better, vn, bva)
            bba = np.where(better, bn, bba)
        if idx.size:
            retire(np.ones(idx.size, dtype=bool))
    return IpmIterate(state=best, value=value, bound=bound, iterations=iters)
