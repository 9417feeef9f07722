"""Compiled (Numba) kernel of :func:`graspsmith.rigid.energy.qp.solve_box_lsq` for CPU tensors.

At the sizes of the force-closure QP (W: (B, 6, 48)) an interior-point iteration is a few
thousand floating-point operations per problem, so an array library (torch or NumPy) spends
its time on per-operation overhead, and a batched loop iterates until its slowest problem
has converged. Here each problem runs its own loop in compiled code, stops at its own
convergence and is polished in place, so the cost is the arithmetic (about 2 µs per
iteration and problem on one core).

The interior point is the one of the torch reference loop (``qp._ipm_loop_torch`` /
``qp._mehrotra_step`` / ``qp._polish``):
the same start (middle of the box, duals balancing the initial gradient), Mehrotra
predictor-corrector steps with the Woodbury solve through ``M = I + W D⁻¹ Wᵀ = L Lᵀ`` (one
step of iterative refinement on the corrector), the same certificate, acceptance and
best-iterate rules, and the same active-set polish (minimum-norm least squares on the free
variables, kept only where it lowers the certified gap). The polish is also tried early, as
a crossover, once the certified relative gap falls below ``POLISH_TRY_GAP``: where it
certifies the optimum the problem stops there (typically 2–3 iterations sooner), so the
kernel never iterates more than the torch loop. A problem that is still not converged after
the loop and the polish (the interior point stalls on ~1 % of near-degenerate force-closure
problems) is finished by a bounded-variable least-squares active-set method
(:func:`bvls_finish`, Stark & Parker 1995) started from the best iterate, kept only if its
certified gap is smaller. A third difference: where M
is not numerically positive definite (condition ≳ 1e16, nearly singular problems late in
the iteration), the non-positive pivots' directions are dropped (a modified Cholesky
factorisation, S. Wright, SIAM J. Optim. 9, 1999), while torch goes on with LAPACK's failed
factor. Either way a step is accepted only if it stays interior and finite, and the
certificate is evaluated independently; ``solve_box_lsq`` re-solves in torch any problem
this kernel does not converge (none in 6000 MALA* steps on Shadow and Allegro since the
active-set finish). So the kernel is the reference iteration plus these three; without the
polish the two iterate alike to float64 round-off, with it both reach the same certified
optimum (see :mod:`graspsmith.rigid.energy.qp` for what each guarantees).

The functions are compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from graspsmith.tolerances import tol

_DIV_GUARD = tol.div_guard  # module constants: Numba freezes them at compile time
_BOUND_REL = tol.box_bound_rel

#: The first early polish is tried once the certified relative gap is below this; each
#: failed try defers the next until the gap has shrunk by POLISH_TRY_FACTOR again.
POLISH_TRY_GAP = 1e-3
POLISH_TRY_FACTOR = 1e-2

_JIT = dict(cache=True, error_model="numpy", nogil=True, fastmath={"reassoc", "contract", "nsz"})


@dataclass(frozen=True)
class KernelResult:
    """Solution of each problem (NumPy arrays, float64 unless noted).

    Attributes:
        gamma: (B, n) the returned γ (clamped to the box; polished where that helped).
        value: (B,) ‖Wγ‖².
        bound: (B,) the certified lower bound on E*.
        kkt: (B,) max of the dual residual ‖WᵀWγ − z1 + z2‖∞ and the largest
            complementarity product of the best interior-point iterate.
        iterations: (B,) int64 accepted interior-point iterations.
    """

    gamma: np.ndarray
    value: np.ndarray
    bound: np.ndarray
    kkt: np.ndarray
    iterations: np.ndarray


@numba.njit(**_JIT)
def cholesky_factor(M: np.ndarray, L: np.ndarray) -> None:  # pragma: no cover - compiled
    """Lower-triangular ``L`` with ``L Lᵀ = M`` (M: (m, m) symmetric), written into ``L``.

    A pivot that is not positive (M not numerically positive definite) becomes +inf, which
    zeroes that column of L below the diagonal and, in :func:`_forward_substitute`, that row
    of L⁻¹W: the direction is dropped. Never raises; non-finite M gives non-finite entries.
    """
    m = M.shape[0]
    for j in range(m):
        s = M[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        L[j, j] = np.sqrt(s) if s > 0 else np.inf
        for i in range(j + 1, m):
            t = M[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
        for i in range(j):
            L[i, j] = 0.0


@numba.njit(**_JIT)
def _forward_substitute(L, W, A):  # pragma: no cover - compiled
    """``A = L⁻¹ W`` for lower-triangular L (m, m), W and A (m, n)."""
    m, n = W.shape
    for i in range(m):
        inv = 1.0 / L[i, i]
        for c in range(n):
            t = W[i, c]
            for k in range(i):
                t -= L[i, k] * A[k, c]
            A[i, c] = t * inv


@numba.njit(**_JIT)
def _certificate(W, x, lo, hi, g):  # pragma: no cover - compiled
    """``(value, bound)`` of x, see ``qp._certificate``; writes ``WᵀWx`` into ``g``."""
    m, n = W.shape
    value = 0.0
    v = np.zeros(m)
    for i in range(m):
        t = 0.0
        for c in range(n):
            t += W[i, c] * x[c]
        v[i] = t
        value += t * t
    mm = 0.0
    for c in range(n):
        a = 0.0
        for i in range(m):
            a += W[i, c] * v[i]
        g[c] = a
        mm += min(a * lo[c], a * hi[c])
    bound = min(max(mm, 0.0) ** 2 / max(value, _DIV_GUARD), value)
    return value, bound


@numba.njit(**_JIT)
def _woodbury_once(A, dinv, r, out, t):  # pragma: no cover - compiled
    """``out = D⁻¹r − D⁻¹ Aᵀ A D⁻¹ r`` (= (WᵀW + D)⁻¹ r); ``t``: (m,) scratch."""
    m, n = A.shape
    for i in range(m):
        s = 0.0
        for c in range(n):
            s += A[i, c] * dinv[c] * r[c]
        t[i] = s
    for c in range(n):
        s = 0.0
        for i in range(m):
            s += A[i, c] * t[i]
        out[c] = dinv[c] * (r[c] - s)


@numba.njit(**_JIT)
def _solve(W, A, dinv, r, refine, dx, scratch, t):  # pragma: no cover - compiled
    """``(WᵀW + D) dx = r`` by Woodbury, plus one step of iterative refinement."""
    m, n = W.shape
    _woodbury_once(A, dinv, r, dx, t)
    if not refine:
        return
    for i in range(m):
        s = 0.0
        for c in range(n):
            s += W[i, c] * dx[c]
        t[i] = s
    for c in range(n):
        s = 0.0
        for i in range(m):
            s += W[i, c] * t[i]
        scratch[c] = r[c] - s - dx[c] / dinv[c]
    res = np.empty(n)
    _woodbury_once(A, dinv, scratch, res, t)
    for c in range(n):
        dx[c] += res[c]


@numba.njit(**_JIT)
def _direction(W, A, S, q0, q1, rd, dinv, rc1, rc2, refine, D, scratch, t):  # pragma: no cover
    """Newton direction (5, n) for complementarity targets ``rc1``, ``rc2``."""
    n = W.shape[1]
    r = np.empty(n)
    for c in range(n):
        r[c] = -rd[c] + (rc1[c] - S[3, c] * q0[c]) / S[1, c] - (rc2[c] - S[4, c] * q1[c]) / S[2, c]
    _solve(W, A, dinv, r, refine, D[0], scratch, t)
    for c in range(n):
        D[1, c] = D[0, c] + q0[c]
        D[2, c] = -D[0, c] + q1[c]
        D[3, c] = (rc1[c] - S[3, c] * D[1, c]) / S[1, c]
        D[4, c] = (rc2[c] - S[4, c] * D[2, c]) / S[2, c]


@numba.njit(**_JIT)
def _max_step(S, D):  # pragma: no cover - compiled
    """Largest a with S[1:5] + a·D[1:5] ≥ 0: inf if nothing decreases, NaN if not finite."""
    worst = 0.0
    for r in range(1, 5):
        for c in range(S.shape[1]):
            t = -D[r, c] / S[r, c]
            if t != t:
                return np.nan
            worst = max(worst, t)
    return 1.0 / worst if worst > 0 else np.inf


@numba.njit(**_JIT)
def _mehrotra_step(W, S, lo, hi, stb, refine, refine_predictor, new):  # pragma: no cover
    """One predictor-corrector iteration: S (6, n) x, s1, s2, z1, z2, g -> new[0:5]."""
    m, n = W.shape
    q0 = np.empty(n)  # rp1 = x − s1 − lo
    q1 = np.empty(n)  # −rp2 = hi − x − s2
    rd = np.empty(n)
    dinv = np.empty(n)
    mu = 0.0
    for c in range(n):
        q0[c] = S[0, c] - S[1, c] - lo[c]
        q1[c] = hi[c] - (S[0, c] + S[2, c])
        rd[c] = S[5, c] - S[3, c] + S[4, c]
        mu += S[1, c] * S[3, c] + S[2, c] * S[4, c]
        dinv[c] = 1.0 / (S[3, c] / S[1, c] + S[4, c] / S[2, c])
    mu /= 2 * n
    M = np.empty((m, m))
    for i in range(m):
        for j in range(i + 1):
            s = 0.0
            for c in range(n):
                s += W[i, c] * dinv[c] * W[j, c]
            M[i, j] = s
            M[j, i] = s
        M[i, i] += 1.0
    L = np.empty((m, m))
    cholesky_factor(M, L)
    A = np.empty((m, n))
    _forward_substitute(L, W, A)
    D = np.empty((5, n))
    scratch = np.empty(n)
    t = np.empty(m)
    # Predictor (affine scaling): targets s∘z = 0; it only sets the centring σ.
    rc1 = -S[1] * S[3]
    rc2 = -S[2] * S[4]
    _direction(W, A, S, q0, q1, rd, dinv, rc1, rc2, refine_predictor, D, scratch, t)
    a = min(_max_step(S, D), 1.0)
    mu_aff = 0.0
    for c in range(n):
        mu_aff += (S[1, c] + a * D[1, c]) * (S[3, c] + a * D[3, c])
        mu_aff += (S[2, c] + a * D[2, c]) * (S[4, c] + a * D[4, c])
    mu_aff /= 2 * n
    sigma = min(max(mu_aff / mu, 0.0), 1.0) ** 3
    # Corrector: centring σμ plus the second-order Mehrotra term.
    for c in range(n):
        rc1[c] = sigma * mu - S[1, c] * S[3, c] - D[1, c] * D[3, c]
        rc2[c] = sigma * mu - S[2, c] * S[4, c] - D[2, c] * D[4, c]
    _direction(W, A, S, q0, q1, rd, dinv, rc1, rc2, refine, D, scratch, t)
    a = min(stb * _max_step(S, D), 1.0)
    for r in range(5):
        for c in range(n):
            new[r, c] = S[r, c] + a * D[r, c]


@numba.njit(**_JIT)
def _polish(W, best, lo, hi, value, bound, snap, x_out):  # pragma: no cover - compiled
    """Active-set polish of ``best`` (6, n), see ``qp._polish``; returns (value, bound)."""
    m, n = W.shape
    free = np.zeros(n, dtype=np.bool_)
    xs = np.empty(n)
    nf = 0
    for c in range(n):
        x = min(max(best[0, c], lo[c]), hi[c])
        x_out[c] = x
        width = hi[c] - lo[c]
        if best[1, c] < best[3, c] and best[1, c] < snap * width:
            xs[c] = lo[c]
        elif best[2, c] < best[4, c] and best[2, c] < snap * width:
            xs[c] = hi[c]
        else:
            xs[c] = x
            free[c] = True
            nf += 1
    r = np.zeros(m)
    for i in range(m):
        s = 0.0
        for c in range(n):
            s += W[i, c] * xs[c]
        r[i] = -s
    if nf > 0:
        WF = np.empty((m, nf))
        k = 0
        for c in range(n):
            if free[c]:
                WF[:, k] = W[:, c]
                k += 1
        delta = np.linalg.lstsq(WF, r, rcond=np.finfo(np.float64).eps * max(m, nf))[0]
        k = 0
        for c in range(n):
            if free[c]:
                xs[c] += delta[k]
                k += 1
    for c in range(n):
        if not (xs[c] >= lo[c] and xs[c] <= hi[c]):
            return value, bound
    g = np.empty(n)
    vp, bp = _certificate(W, xs, lo, hi, g)
    if np.isfinite(vp) and np.isfinite(bp) and (vp - bp) < (value - bound):
        x_out[:] = xs
        return vp, bp
    return value, bound


@numba.njit(**_JIT)
def bvls_finish(W, lo, hi, x, max_outer):  # pragma: no cover - compiled
    """Bounded-variable least squares (Stark & Parker 1995) for ``min ‖W x‖²``, from ``x``.

    A primal active-set method: variables are free or held at a bound; the free ones solve
    the least-squares problem with the others fixed (minimum-norm ``lstsq``), a free variable
    that would leave the box stops the step there and is held, and the bound variable whose
    gradient most wants to leave its bound is released, until no such variable remains (the
    KKT conditions) or ``max_outer`` releases. Used to finish problems the interior point
    did not converge (started from its best iterate, so typically a few releases); ``x``
    (n,) must lie in the box and is updated in place.
    """
    m, n = W.shape
    state = np.zeros(n, dtype=np.int64)  # 0 free, -1 at lower, +1 at upper
    for c in range(n):
        tiny = _BOUND_REL * (hi[c] - lo[c])
        if x[c] <= lo[c] + tiny:
            state[c], x[c] = -1, lo[c]
        elif x[c] >= hi[c] - tiny:
            state[c], x[c] = 1, hi[c]
    rcond = np.finfo(np.float64).eps * max(m, n)
    for outer in range(max_outer + 1):
        if outer > 0:
            # release the bound variable whose gradient most wants to leave its bound
            v = W @ x
            best, t = 0.0, -1
            for c in range(n):
                gc = 0.0
                for i in range(m):
                    gc += W[i, c] * v[i]  # gradient of ½‖Wx‖²
                want = -gc if state[c] == -1 else (gc if state[c] == 1 else 0.0)
                if want > best:
                    best, t = want, c
            if t < 0:
                return  # KKT point
            state[t] = 0
        for _ in range(n + 1):  # free-set least squares, stepping back into the box
            nf = 0
            for c in range(n):
                if state[c] == 0:
                    nf += 1
            if nf == 0:
                break
            WF = np.empty((m, nf))
            r = np.zeros(m)
            k = 0
            for c in range(n):
                if state[c] == 0:
                    WF[:, k] = W[:, c]
                    k += 1
                else:
                    for i in range(m):
                        r[i] -= W[i, c] * x[c]
            z = np.linalg.lstsq(WF, r, rcond=rcond)[0]
            alpha, hit = 1.0, -1
            k = 0
            for c in range(n):
                if state[c] == 0:
                    d = z[k] - x[c]
                    if z[k] < lo[c] and d < 0:
                        a = (lo[c] - x[c]) / d
                        if a < alpha:
                            alpha, hit = a, c
                    elif z[k] > hi[c] and d > 0:
                        a = (hi[c] - x[c]) / d
                        if a < alpha:
                            alpha, hit = a, c
                    k += 1
            k = 0
            for c in range(n):
                if state[c] == 0:
                    x[c] = min(max(x[c] + alpha * (z[k] - x[c]), lo[c]), hi[c])
                    k += 1
            if hit < 0:
                break
            for c in range(n):  # hold the variables the step brought to a bound
                if state[c] == 0:
                    tiny = _BOUND_REL * (hi[c] - lo[c])
                    if c == hit or x[c] <= lo[c] + tiny or x[c] >= hi[c] - tiny:
                        if x[c] - lo[c] <= hi[c] - x[c]:
                            state[c], x[c] = -1, lo[c]
                        else:
                            state[c], x[c] = 1, hi[c]


@numba.njit(**_JIT)
def _solve_one(W, lo, hi, tol_rel, tol_abs, max_iter, stb, refine, refine_predictor, polish,
               snap, x_out):  # pragma: no cover - compiled
    """Interior point (+ polish) for one problem; returns (value, bound, kkt, iterations)."""
    m, n = W.shape
    S = np.empty((6, n))
    for c in range(n):
        w = hi[c] - lo[c]
        S[0, c] = lo[c] + 0.5 * w
        S[1, c] = 0.5 * w
        S[2, c] = 0.5 * w
    g = np.empty(n)
    bv, bb = _certificate(W, S[0], lo, hi, g)
    scale = max(np.abs(g).max(), 1.0)
    for c in range(n):
        S[3, c] = max(g[c], 0.0) + scale
        S[4, c] = max(-g[c], 0.0) + scale
        S[5, c] = g[c]
    best = S.copy()
    new = np.empty((6, n))
    xc = np.empty(n)
    iters = 0
    polished = False
    next_try = POLISH_TRY_GAP  # relative gap at which the next early polish is tried
    for _ in range(max_iter):
        if bv - bb <= tol_abs + tol_rel * bv:
            break
        if polish and bv - bb <= next_try * max(bv, _DIV_GUARD):
            # Crossover: once the interior point is close, the active set is usually
            # identified and the polish lands on the exact optimum; stop if it certifies.
            pv, pb = _polish(W, best, lo, hi, bv, bb, snap, x_out)
            if pv - pb <= tol_abs + tol_rel * pv:
                bv, bb, polished = pv, pb, True
                break
            next_try = (bv - bb) / max(bv, _DIV_GUARD) * POLISH_TRY_FACTOR
        _mehrotra_step(W, S, lo, hi, stb, refine, refine_predictor, new)
        for c in range(n):
            xc[c] = min(max(new[0, c], lo[c]), hi[c])
        vn, bn = _certificate(W, xc, lo, hi, new[5])
        # A step that went non-finite or non-positive (round-off far below what float64 can
        # certify) is rejected: the problem stops at its best iterate.
        ok = np.isfinite(vn) and np.isfinite(bn)
        for r in range(6):
            for c in range(n):
                v = new[r, c]
                if not np.isfinite(v) or (1 <= r <= 4 and not v > 0):
                    ok = False
        if not ok:
            break
        S, new = new, S
        iters += 1
        if vn - bn <= bv - bb:  # keep the iterate with the smallest certified gap
            best[:] = S
            bv, bb = vn, bn
    if polish and not polished:  # (an early polish that certified left its γ in x_out)
        bv, bb = _polish(W, best, lo, hi, bv, bb, snap, x_out)
        if not bv - bb <= tol_abs + tol_rel * bv:
            # not converged: finish with an active-set method from the best iterate; kept
            # only if its certified gap is smaller
            xf = x_out.copy()
            bvls_finish(W, lo, hi, xf, 4 * n)
            vf, bf = _certificate(W, xf, lo, hi, g)
            if np.isfinite(vf) and np.isfinite(bf) and vf - bf < bv - bb:
                x_out[:] = xf
                bv, bb = vf, bf
    elif not polish:
        for c in range(n):
            x_out[c] = min(max(best[0, c], lo[c]), hi[c])
    # KKT residual: dual residual at the returned γ and complementarity of the iterate.
    _certificate(W, x_out, lo, hi, g)
    kkt = 0.0
    for c in range(n):
        kkt = max(kkt, abs(g[c] - best[3, c] + best[4, c]))
        kkt = max(kkt, best[1, c] * best[3, c], best[2, c] * best[4, c])
    return bv, bb, kkt, iters


@numba.njit(**_JIT)
def _solve_batch(W, lo, hi, active, tol_rel, tol_abs, max_iter, stb, refine, refine_predictor,
                 polish, snap, gamma, value, bound, kkt, iterations):  # pragma: no cover
    for b in range(W.shape[0]):
        if active[b]:
            value[b], bound[b], kkt[b], iterations[b] = _solve_one(
                W[b], lo[b], hi[b], tol_rel, tol_abs, max_iter, stb, refine, refine_predictor,
                polish, snap, gamma[b],
            )


def solve(W, lo, hi, active, *, tol_rel, tol_abs, max_iter, step_to_boundary, refine,
          refine_predictor, polish, polish_snap) -> KernelResult:
    """Solve the ``active`` problems; the others get NaN and 0 iterations.

    Args:
        W: (B, m, n) float64 NumPy array.
        lo, hi: (B, n) float64 bounds, hi > lo.
        active: (B,) bool, the problems to solve (finite W).
        tol_rel, tol_abs, max_iter, step_to_boundary, refine, refine_predictor: as in
            :mod:`graspsmith.rigid.energy.qp`.
        polish, polish_snap: finish with the active-set polish (``qp.POLISH_SNAP``).
    """
    B, _, n = W.shape
    gamma = np.full((B, n), np.nan)
    value, bound, kkt = np.full(B, np.nan), np.full(B, np.nan), np.full(B, np.nan)
    iterations = np.zeros(B, dtype=np.int64)
    _solve_batch(
        np.ascontiguousarray(W, dtype=np.float64), np.ascontiguousarray(lo, dtype=np.float64),
        np.ascontiguousarray(hi, dtype=np.float64), np.ascontiguousarray(active, dtype=np.bool_),
        float(tol_rel), float(tol_abs), int(max_iter), float(step_to_boundary), bool(refine),
        bool(refine_predictor), bool(polish), float(polish_snap), gamma, value, bound, kkt,
        iterations,
    )
    return KernelResult(gamma=gamma, value=value, bound=bound, kkt=kkt, iterations=iterations)


__all__ = ["KernelResult", "cholesky_factor", "solve"]
