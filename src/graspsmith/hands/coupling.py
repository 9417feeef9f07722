"""Joint couplings: from the independent DoFs ``q`` (optimisation variables) to all joints.

Three kinds of coupling, all read from the compiled MuJoCo model (plus the YAML's own):

* **Polynomial** ``q_dep = y0 + sum_k c_k (q_drv - x0)^k``: MuJoCo joint equalities
  (``mjEQ_JOINT``, ``polycoef``, measured from ``qpos0`` as MuJoCo does), two-joint fixed-tendon
  equalities (``mjEQ_TENDON`` with no second tendon: ``sum_i c_i q_i = L0 + data0``), and the
  YAML's ``couplings`` (absolute values, ``x0 = y0 = 0``). Chains are evaluated in
  dependency order.
* **Closed loops** (``mjEQ_CONNECT`` between two bodies, as in the Robotiq 2F-85): the
  joints on the loop's path that are neither actuated nor already dependent are *passive*.
  For each independent driver of a loop, the passive joints are solved by least squares so
  that the connect anchors coincide (exact kinematic closure, ``scipy.optimize``) on a
  uniform grid of driver values, by continuation from ``qpos0``; the map is then a
  piecewise-linear interpolation in torch (differentiable; its closure error at the
  mid-knots is measured and stored in :attr:`LoopCoupling.max_residual`).
* The remaining joints are independent, in MuJoCo joint order. Their limits are narrowed
  where a dependent joint would leave its own range.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import mujoco
import numpy as np
import torch
from scipy.optimize import least_squares

from graspsmith.errors import HandModelError
from graspsmith.hands.spec import HandSpec

log = logging.getLogger(__name__)

LOOP_KNOTS = 129  # grid of driver values for closed-loop maps


@dataclass(frozen=True)
class PolyCoupling:
    """``q[joint] = y_offset + sum_k coef[k] * (q[driver] - x_offset)^k``; driver -1 = constant."""

    joint: int
    driver: int
    coef: tuple[float, ...]
    x_offset: float
    y_offset: float
    source: str

    def evaluate(self, x):
        """Works on numpy arrays and torch tensors alike (Horner)."""
        dx = x - self.x_offset
        acc = 0.0 * dx + self.coef[-1]
        for c in reversed(self.coef[:-1]):
            acc = acc * dx + c
        return acc + self.y_offset


@dataclass(frozen=True)
class LoopCoupling:
    """Passive loop joints as piecewise-linear functions of one independent joint.

    Attributes:
        joints: (P,) full joint indices of the passive joints.
        driver: full joint index of the independent driver.
        knots: (K,) uniform driver values [rad or m].
        values: (K, P) passive joint values at the knots.
        max_residual: largest loop-closure error at the knot midpoints [m].
    """

    joints: tuple[int, ...]
    driver: int
    knots: np.ndarray
    values: np.ndarray
    max_residual: float

    def evaluate_np(self, x: np.ndarray) -> np.ndarray:
        """(N,) driver values -> (N, P) passive values (numpy, same interpolation as torch)."""
        return np.stack([np.interp(x, self.knots, self.values[:, i]) for i in range(len(self.joints))], -1)


class JointCoupling:
    """Map from independent DoFs to the full joint vector of the reduced MuJoCo model.

    Attributes:
        n_joints: J, all hand joints (= nq of the reduced model).
        independent: (D,) full indices of the independent joints, in order of ``q``.
        polys: polynomial couplings in evaluation order.
        loops: closed-loop couplings.
        lower, upper: (D,) numpy limits of the independent joints [rad or m].
    """

    def __init__(self, n_joints: int, independent: list[int], polys: list[PolyCoupling],
                 loops: list[LoopCoupling], lower: np.ndarray, upper: np.ndarray) -> None:
        self.n_joints = n_joints
        self.independent = list(independent)
        self.polys = list(polys)
        self.loops = list(loops)
        self.lower = lower
        self.upper = upper
        self._loop_tensors: dict = {}

    def root_of(self, j: int) -> int:
        """Full index of the independent joint that drives joint ``j`` (-1 for a constant)."""
        by_joint = {p.joint: p.driver for p in self.polys}
        for lp in self.loops:
            for k in lp.joints:
                by_joint[k] = lp.driver
        seen = 0
        while j in by_joint and seen <= self.n_joints:
            j = by_joint[j]
            seen += 1
            if j < 0:
                return -1
        return j

    # ---------------------------------------------------------------------------------
    def full_np(self, q: np.ndarray, base: np.ndarray) -> np.ndarray:
        """(N, D) independent -> (N, J) all joints (numpy); ``base`` (J,) fills nothing-set."""
        q = np.asarray(q, dtype=np.float64)
        out = np.tile(np.asarray(base, dtype=np.float64), (q.shape[0], 1))
        out[:, self.independent] = q
        for p in self.polys:
            x = out[:, p.driver] if p.driver >= 0 else np.zeros(q.shape[0])
            out[:, p.joint] = p.evaluate(x)
        for lp in self.loops:
            out[:, list(lp.joints)] = lp.evaluate_np(out[:, lp.driver])
        return out

    def full(self, q: torch.Tensor) -> torch.Tensor:
        """Independent joints to all joints, differentiable.

        Args:
            q: (B, D) independent joint values [rad or m].
        Returns:
            (B, J) all joint values, MuJoCo joint order of the reduced model.
        """
        cols: list[torch.Tensor | None] = [None] * self.n_joints
        for k, j in enumerate(self.independent):
            cols[j] = q[:, k]
        zero = q.new_zeros(q.shape[0])
        for p in self.polys:
            x = cols[p.driver] if p.driver >= 0 else zero
            cols[p.joint] = p.evaluate(x)
        for i, lp in enumerate(self.loops):
            drv = cols[lp.driver]
            if drv is None:
                raise HandModelError(f"loop driver joint {lp.driver} is not determined")
            vals = self._interp(i, lp, drv)
            for k, j in enumerate(lp.joints):
                cols[j] = vals[:, k]
        if any(c is None for c in cols):
            missing = [i for i, c in enumerate(cols) if c is None]
            raise HandModelError(f"joints {missing} are not determined by the coupling")
        return torch.stack(cols, dim=1)  # type: ignore[arg-type]

    def _interp(self, i: int, lp: LoopCoupling, x: torch.Tensor) -> torch.Tensor:
        key = (i, x.dtype, x.device)
        if key not in self._loop_tensors:
            self._loop_tensors[key] = torch.as_tensor(lp.values, dtype=x.dtype, device=x.device)
        vals = self._loop_tensors[key]  # (K, P)
        lo = float(lp.knots[0])
        h = float(lp.knots[1] - lp.knots[0])
        K = len(lp.knots)
        t = ((x - lo) / h).clamp(0.0, K - 1.0)
        idx = torch.floor(t).long().clamp(0, K - 2)
        w = (t - idx.to(t.dtype))[:, None]
        return vals[idx] * (1 - w) + vals[idx + 1] * w


# ------------------------------------------------------------------------------------------
def _actuated_joints(m: mujoco.MjModel) -> set[int]:
    out: set[int] = set()
    for a in range(m.nu):
        tid = int(m.actuator_trnid[a, 0])
        if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
            out.add(tid)
        elif m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_TENDON:
            out.update(_tendon_joints(m, tid).keys())
    return out


def _tendon_joints(m: mujoco.MjModel, t: int) -> dict[int, float]:
    adr, num = int(m.tendon_adr[t]), int(m.tendon_num[t])
    out: dict[int, float] = {}
    for w in range(adr, adr + num):
        if m.wrap_type[w] != mujoco.mjtWrap.mjWRAP_JOINT:
            return {}
        out[int(m.wrap_objid[w])] = float(m.wrap_prm[w])
    return out


def _body_path_joints(m: mujoco.MjModel, b1: int, b2: int) -> list[int]:
    def chain(b: int) -> list[int]:
        out = []
        while b != 0:
            out.append(b)
            b = int(m.body_parentid[b])
        return out

    c1, c2 = chain(b1), chain(b2)
    common = set(c1) & set(c2)
    bodies = [b for b in c1 if b not in common] + [b for b in c2 if b not in common]
    joints: list[int] = []
    for b in bodies:
        joints.extend(range(int(m.body_jntadr[b]), int(m.body_jntadr[b] + m.body_jntnum[b])))
    return sorted(joints)


def build_coupling(m: mujoco.MjModel, spec: HandSpec) -> JointCoupling:
    """Derive the coupling of the reduced hand model (see module docstring).

    Args:
        m: compiled reduced hand model (all joints hinge/slide, qpos index = joint id).
        spec: hand metadata (for error messages).
    Returns:
        The :class:`JointCoupling`.
    Raises:
        HandModelError: an unsupported equality, a conflicting or cyclic coupling.
    """
    J = m.njnt
    names = [m.joint(j).name for j in range(J)]
    actuated = _actuated_joints(m)
    qpos0 = np.asarray(m.qpos0, dtype=np.float64)
    polys: dict[int, PolyCoupling] = {}

    def add(p: PolyCoupling) -> None:
        if p.joint in polys:
            raise HandModelError(
                f"joint {names[p.joint]!r} is coupled twice ({polys[p.joint].source} and {p.source})"
            )
        polys[p.joint] = p

    connects: list[int] = []
    for e in range(m.neq):
        if not m.eq_active0[e]:
            continue
        et, o1, o2, data = int(m.eq_type[e]), int(m.eq_obj1id[e]), int(m.eq_obj2id[e]), m.eq_data[e]
        ename = m.equality(e).name or f"#{e}"
        if et == mujoco.mjtEq.mjEQ_JOINT:
            x0 = qpos0[o2] if o2 >= 0 else 0.0
            add(PolyCoupling(o1, o2, tuple(float(v) for v in data[:5]), float(x0), float(qpos0[o1]),
                             f"joint equality {ename}"))
        elif et == mujoco.mjtEq.mjEQ_TENDON:
            tj = _tendon_joints(m, o1)
            if o2 != -1 or len(tj) != 2:
                raise HandModelError(
                    f"tendon equality {ename}: only a two-joint fixed tendon held at its length is "
                    f"supported (got {len(tj)} joints, second tendon {o2})"
                )
            a, b = sorted(tj)
            cands = [j for j in (b, a) if j not in polys]
            cands.sort(key=lambda j: (j in actuated))  # prefer a passive joint as dependent
            if not cands:
                raise HandModelError(f"tendon equality {ename}: both joints already coupled")
            dep = cands[0]
            drv = a if dep == b else b
            L = float(m.tendon_length0[o1]) + float(data[0])
            add(PolyCoupling(dep, drv, (L / tj[dep], -tj[drv] / tj[dep]), 0.0, 0.0,
                             f"tendon equality {ename}"))
        elif et == mujoco.mjtEq.mjEQ_CONNECT:
            if m.eq_objtype[e] != mujoco.mjtObj.mjOBJ_BODY:
                raise HandModelError(f"connect equality {ename}: only body-to-body connects are supported")
            connects.append(e)
        else:
            raise HandModelError(f"equality {ename}: type {et} (weld/flex/...) is not supported in a hand")

    # order the polynomial couplings
    order: list[PolyCoupling] = []
    done: set[int] = set()
    pending = dict(polys)
    while pending:
        ready = [p for p in pending.values() if p.driver < 0 or p.driver not in pending]
        if not ready:
            raise HandModelError(f"cyclic joint coupling among {[names[j] for j in pending]}")
        for p in sorted(ready, key=lambda p: p.joint):
            order.append(p)
            done.add(p.joint)
            del pending[p.joint]

    def root_of(j: int) -> int:
        seen = 0
        while j in polys:
            j = polys[j].driver
            seen += 1
            if j < 0 or seen > J:
                return -1
        return j

    # closed loops
    passive_by_driver: dict[int, tuple[set[int], list[int]]] = {}
    all_passive: set[int] = set()
    for e in connects:
        path = _body_path_joints(m, int(m.eq_obj1id[e]), int(m.eq_obj2id[e]))
        passive = {j for j in path if j not in actuated and j not in polys}
        active = [j for j in path if j not in passive]
        roots = {root_of(j) for j in active} - {-1}
        if len(roots) != 1 or not passive:
            raise HandModelError(
                f"connect equality {m.equality(e).name or e}: loop joints "
                f"{[names[j] for j in path]} need exactly one independent driver, got "
                f"{[names[j] for j in roots]}"
            )
        drv = roots.pop()
        ps, es = passive_by_driver.setdefault(drv, (set(), []))
        ps.update(passive)
        es.append(e)
        all_passive.update(passive)
    independent = [j for j in range(J) if j not in polys and j not in all_passive]

    lower = np.array([m.jnt_range[j, 0] if m.jnt_limited[j] else -np.pi for j in independent])
    upper = np.array([m.jnt_range[j, 1] if m.jnt_limited[j] else np.pi for j in independent])
    coupling = JointCoupling(J, independent, order, [], lower, upper)
    loops = []
    for drv, (ps, es) in passive_by_driver.items():
        k = independent.index(drv)
        loops.append(_solve_loop(m, coupling, drv, sorted(ps), es, lower[k], upper[k]))
    coupling.loops = loops
    _narrow_limits(m, coupling)
    return coupling


def _connect_residual(m: mujoco.MjModel, d: mujoco.MjData, eqs: list[int]) -> np.ndarray:
    res = []
    for e in eqs:
        b1, b2 = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
        a1, a2 = m.eq_data[e, 0:3], m.eq_data[e, 3:6]
        p1 = d.xpos[b1] + d.xmat[b1].reshape(3, 3) @ a1
        p2 = d.xpos[b2] + d.xmat[b2].reshape(3, 3) @ a2
        res.append(p1 - p2)
    return np.concatenate(res)


def _solve_loop(m: mujoco.MjModel, coupling: JointCoupling, drv: int, passive: list[int],
                eqs: list[int], lo: float, hi: float) -> LoopCoupling:
    d = mujoco.MjData(m)
    k = coupling.independent.index(drv)
    q0 = np.asarray(m.qpos0, dtype=np.float64)
    base_ind = q0[coupling.independent]

    def config(x: float, pv: np.ndarray) -> np.ndarray:
        qi = base_ind.copy()
        qi[k] = x
        full = coupling.full_np(qi[None], q0)[0]
        full[passive] = pv
        return full

    def resid(pv: np.ndarray, x: float) -> np.ndarray:
        d.qpos[:] = config(x, pv)
        mujoco.mj_kinematics(m, d)
        return _connect_residual(m, d, eqs)

    knots = np.linspace(lo, hi, LOOP_KNOTS)
    vals = np.zeros((LOOP_KNOTS, len(passive)))
    start = int(np.argmin(np.abs(knots - np.clip(q0[drv], lo, hi))))
    guess0 = q0[passive].copy()
    for direction in (range(start, LOOP_KNOTS), range(start - 1, -1, -1)):
        guess = guess0.copy() if direction.start == start else vals[start].copy()
        for i in direction:
            sol = least_squares(resid, guess, args=(knots[i],), method="lm", xtol=1e-14, ftol=1e-14)
            vals[i] = sol.x
            guess = sol.x
    worst = 0.0
    mids = 0.5 * (knots[1:] + knots[:-1])
    tmp = LoopCoupling(tuple(passive), drv, knots, vals, 0.0)
    for x, pv in zip(mids, tmp.evaluate_np(mids), strict=True):
        worst = max(worst, float(np.abs(resid(pv, x)).max()))
    for i in (0, LOOP_KNOTS - 1):
        worst = max(worst, float(np.abs(resid(vals[i], knots[i])).max()))
    log.info("loop driven by %s: passive %s, closure error <= %.2e m",
             m.joint(drv).name, [m.joint(j).name for j in passive], worst)
    return LoopCoupling(tuple(passive), drv, knots, vals, worst)


def _narrow_limits(m: mujoco.MjModel, coupling: JointCoupling, n: int = 401) -> None:
    """Shrink independent limits so that every dependent joint stays within its range."""
    q0 = np.asarray(m.qpos0, dtype=np.float64)
    dependents = [p.joint for p in coupling.polys] + [j for lp in coupling.loops for j in lp.joints]
    dependents = [j for j in dependents if m.jnt_limited[j]]
    if not dependents:
        return
    base = np.clip(q0[coupling.independent], coupling.lower, coupling.upper)
    for k in range(len(coupling.independent)):
        xs = np.linspace(coupling.lower[k], coupling.upper[k], n)
        qi = np.tile(base, (n, 1))
        qi[:, k] = xs
        full = coupling.full_np(qi, q0)
        tol = 1e-6
        ok = np.ones(n, dtype=bool)
        for j in dependents:
            ok &= (full[:, j] >= m.jnt_range[j, 0] - tol) & (full[:, j] <= m.jnt_range[j, 1] + tol)
        if ok.all():
            continue
        if not ok.any():
            raise HandModelError(
                f"joint {m.joint(coupling.independent[k]).name}: no value keeps its dependent joints in range"
            )
        start = int(np.argmin(np.abs(xs - base[k])))
        if not ok[start]:
            start = int(np.flatnonzero(ok)[0])
        a = b = start
        while a > 0 and ok[a - 1]:
            a -= 1
        while b < n - 1 and ok[b + 1]:
            b += 1
        log.info("joint %s limits narrowed to [%.4f, %.4f] to keep dependent joints in range",
                 m.joint(coupling.independent[k]).name, xs[a], xs[b])
        coupling.lower[k], coupling.upper[k] = xs[a], xs[b]


__all__ = ["JointCoupling", "LoopCoupling", "PolyCoupling", "build_coupling"]
