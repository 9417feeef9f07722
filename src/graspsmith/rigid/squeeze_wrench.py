"""A squeeze shaped by the contact wrench and the stiffness of the hand's own actuators.

The geometric squeeze (:mod:`graspsmith.rigid.stages`) moves every contact a fixed depth into
the object, whatever drives the joints: a stiff servo then presses hard, a soft one hardly
at all (Shadow's shipped actuators, kp 0.4-1.5 N m / rad, press a median 0.07 N m after a
1 cm squeeze). Here the squeeze is the joint target at which the hand model's own position
actuators hold a stated normal force at every contact:

* **Contact forces.** Each contact ``c`` presses the object with the force ``f_c`` [N]. At
  rest the actuators balance the object's reaction ``-f_c`` on the finger, so they must
  apply the joint torque

      tau = sum_c J_c^T f_c                                         (D,) [N m or N]

  with ``J_c`` (3, D) the contact Jacobian d(contact point)/d(q) [m / rad] (root fixed). Both
  are in the object frame; ``J_c^T f_c`` does not depend on the frame. Two choices of f
  (:func:`contact_forces`): ``normal``, ``f_c = -F n_c`` (``n_c`` the outward unit object
  normal: the same push ``F`` along every inward normal; their sum need not vanish, so the
  squeeze itself pushes the object until it finds a balance), and ``balanced``: the
  force-closure QP's internal forces (:func:`~graspsmith.rigid.energy.qp.solve_box_lsq` on
  the friction-cone wrench matrix, every cone edge weight in ``[1, 21]``: the contact forces
  of least net wrench on the object), scaled so that the weakest contact's normal force is
  ``F``.
* **Actuator stiffness.** A MuJoCo position-like actuator ``a`` applies the force
  ``g ctrl + b0 + b1 L_a`` along its length ``L_a = C_a q_full`` (a joint: ``gear q_j``; a
  fixed tendon: ``gear sum_i coef_i q_i``), i.e. ``k_a (L*_a - L_a)`` with the stiffness
  ``k_a = -b1_a`` [N m / rad] about the target ``L*_a`` (:class:`~graspsmith.rigid.evaluate.
  actuators.ControlMap`). Its joint torque is ``C_a^T`` times its force, and the model's joint
  couplings map the independent joints ``q`` to all joints, ``q_full = full(q)`` with the
  Jacobian ``T = d q_full / d q`` (J, D). So, for small offsets, the independent joints feel

      K = T^T C^T diag(k) C T                                       (D, D) [N m / rad]

* **Which stiffness.** ``model``: ``K`` as above. ``softest``: the hand is evaluated under
  two actuator readings, the model's own and our stated servo (``ServoCfg``: ``kp`` per
  independent joint, ``force_limit``), so each joint takes the softer of the two,
  ``K_jj <- min(K_jj, kp)`` (off-diagonal terms dropped; every bundled hand's ``K`` is
  diagonal), and the smaller force limit: the squeeze then presses at least ``F`` under
  both (:meth:`ActuatorStiffness.softest`).
* **Squeeze.** ``squeeze = q + dq`` with ``K dq = tau`` over the joints that move for the
  grasp type (frozen joints keep ``dq = 0``): a stiff actuator needs a small offset, a soft
  one a large one. One joint, one contact: ``dq = -F (J^T n) / kp``.
* **Limits.** Each actuator's force ``k_a |C_a T dq|`` is held to ``force_fraction`` of its
  ``forcerange`` (where limited): every joint that moves an actuator over its share keeps
  only the smallest fraction its actuators allow (``dq_j <- r_j dq_j``). Then the joint
  limits clip the target (:meth:`HandModel.clamp`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from graspsmith.errors import HandModelError, ShapeError


@dataclass(frozen=True)
class ActuatorStiffness:
    """The hand model's position actuators as linear springs about their targets.

    Attributes:
        C: (nu, J) actuator length rows, ``L = C q_full`` [m or rad per rad or m].
        k: (nu,) stiffness ``-b1`` [N m / rad] (or [N / m]), > 0.
        force_limit: (nu,) the force range's half-width [N m] (or [N]), ``inf`` where unlimited.
        names: (nu,) actuator names.
    """

    C: np.ndarray
    k: np.ndarray
    force_limit: np.ndarray
    names: tuple[str, ...]

    #: ``softest``: (kp [N m / rad], force limit [N m]) of the servo the hand is also
    #: evaluated with; None for the model's actuators alone.
    servo: tuple[float, float] | None = None

    def joint_stiffness(self, T: torch.Tensor) -> torch.Tensor:
        """(N, J, D) coupling Jacobians -> (N, D, D) ``K = T^T C^T diag(k) C T`` (float64);
        with a servo, the diagonal ``min(K_jj, kp)``."""
        C = torch.as_tensor(self.C, dtype=torch.float64)
        k = torch.as_tensor(self.k, dtype=torch.float64)
        CT = C @ T.double()  # (N, nu, D)
        K = CT.transpose(1, 2) @ (k[:, None] * CT)
        if self.servo is None:
            return K
        return torch.diag_embed(K.diagonal(dim1=1, dim2=2).clamp_max(self.servo[0]))

    def softest(self, kp: float, force_limit: float) -> ActuatorStiffness:
        """The same actuators, each joint softened to the servo ``kp`` [N m / rad] and held to
        its ``force_limit`` [N m] as well (module docstring, ``softest``)."""
        return ActuatorStiffness(self.C, self.k, self.force_limit, self.names, (float(kp), float(force_limit)))


def actuator_stiffness(m, joint_names: tuple[str, ...], hand: str | None = None) -> ActuatorStiffness:
    """The stiffness of the model's own actuators (``m``: a compiled hand model whose qpos
    index is its joint id, e.g. :attr:`HandModel.mj_model` or a run's ``hand_model.xml``).

    Raises:
        HandModelError: the model's actuators cannot hold joint targets (see
            :class:`~graspsmith.rigid.evaluate.actuators.ControlMap`), or one has no stiffness.
    """
    from graspsmith.rigid.evaluate.actuators import ControlMap

    cm = ControlMap(m, tuple(joint_names), hand)
    k = -cm.b1
    lim = np.array([np.inf if a.force_range is None else max(abs(a.force_range[0]), abs(a.force_range[1]))
                    for a in cm.actuators])
    if not (k > 0).all():
        a = int(np.argmin(k))
        raise HandModelError(f"hand {hand!r}: actuator {cm.actuators[a].name!r} has stiffness {k[a]:g} "
                             "(-biasprm[1]); the wrench-shaped squeeze needs > 0")
    return ActuatorStiffness(cm.C.copy(), k, lim, tuple(a.name for a in cm.actuators))


def coupling_jacobian(full, q: torch.Tensor) -> torch.Tensor:
    """``T = d full(q) / d q`` of the joint coupling map.

    Args:
        full: (B, D) -> (B, J) differentiable map (:meth:`JointCoupling.full`).
        q: (N, D) independent joints [rad or m].
    Returns:
        (N, J, D) float64 Jacobian [rad / rad].
    """
    qd = q.detach().double().clone().requires_grad_(True)
    out = full(qd).double()  # (N, J)
    rows = []
    for j in range(out.shape[1]):
        (g,) = torch.autograd.grad(out[:, j].sum(), qd, retain_graph=j < out.shape[1] - 1, allow_unused=True)
        rows.append(torch.zeros_like(qd) if g is None else g)
    return torch.stack(rows, dim=1).detach()


#: Friction coefficient of the cones of the ``balanced`` forces (DexGraspBench's test value).
BALANCE_MU = 0.6


def contact_forces(points: torch.Tensor, normals: torch.Tensor, force: float, rule: str) -> torch.Tensor:
    """The forces the contacts press the object with (module docstring).

    Args:
        points: (N, C, 3) contact points [m]; normals: (N, C, 3) outward unit object normals
            (one frame).
        force: ``normal``: the push along every inward normal; ``balanced``: the weakest
            contact's normal force [N].
        rule: ``normal`` | ``balanced``.
    Returns:
        (N, C, 3) float64 forces on the object [N].
    """
    from graspsmith.rigid.energy.force_closure import wrench_matrix
    from graspsmith.rigid.energy.force_closure_cfg import ForceClosureCfg
    from graspsmith.rigid.energy.qp import solve_box_lsq

    n = normals.double()
    if rule == "normal":
        return -force * n
    if rule != "balanced":
        raise ValueError(f"rule must be 'normal' or 'balanced', got {rule!r}")
    p = points.double()
    N, C, _ = p.shape
    fc = ForceClosureCfg(mu=BALANCE_MU)
    W = wrench_matrix(p, n, p.mean(dim=1), fc)  # (N, 6, C K), contact-major columns
    K = W.shape[-1] // C
    gamma = solve_box_lsq(W, backend="torch").gamma.reshape(N, C, K)
    f = torch.einsum("nck,nckd->ncd", gamma, W[:, :3].transpose(1, 2).reshape(N, C, K, 3))
    lam = -(f * n).sum(-1)  # (N, C) normal components, > 0
    return f * (force / lam.amin(dim=1).clamp_min(1e-12))[:, None, None]


def wrench_offset(J: torch.Tensor, forces: torch.Tensor, T: torch.Tensor, stiff: ActuatorStiffness,
                  force_fraction: float = 1.0, frozen: torch.Tensor | None = None) -> torch.Tensor:
    """The joint offset at which the actuators hold the contact ``forces`` (module docstring).

    Args:
        J: (N, C, 3, D) contact Jacobians [m / rad], any frame shared with ``forces``.
        forces: (N, C, 3) forces the contacts press the object with [N]
            (:func:`contact_forces`; ``-F n`` for a push ``F`` along the inward normals).
        T: (N, J, D) coupling Jacobians ``d q_full / d q``.
        stiff: the actuators (:func:`actuator_stiffness`).
        force_fraction: share of each actuator's force range the offset may use, in (0, 1].
        frozen: (D,) bool joints that keep their grasp value.
    Returns:
        (N, D) float64 ``dq`` [rad or m]; the squeeze target is ``q + dq`` (before joint limits).
    Raises:
        ShapeError: the shapes do not match.
    """
    N, Cn, _, D = J.shape
    if forces.shape != (N, Cn, 3) or T.shape[0] != N or T.shape[2] != D or T.shape[1] != stiff.C.shape[1]:
        raise ShapeError(f"J {tuple(J.shape)}, forces {tuple(forces.shape)}, T {tuple(T.shape)} and "
                         f"{stiff.C.shape[0]} actuators over {stiff.C.shape[1]} joints do not match")
    J, f, T = J.double(), forces.double(), T.double()
    free = torch.ones(D, dtype=torch.bool) if frozen is None else ~frozen.to(torch.bool).cpu()
    tau = torch.einsum("ncid,nci->nd", J, f)  # (N, D) actuator torque
    K = stiff.joint_stiffness(T)  # (N, D, D)
    idx = torch.nonzero(free).squeeze(-1)
    dq = torch.zeros(N, D, dtype=torch.float64)
    if idx.numel():
        Kf = K[:, idx][:, :, idx]
        dq[:, idx] = torch.linalg.solve(Kf, tau[:, idx].unsqueeze(-1)).squeeze(-1)
    # force ranges: each joint keeps the smallest share its actuators allow
    CT = torch.as_tensor(stiff.C, dtype=torch.float64) @ T  # (N, nu, D)
    k = torch.as_tensor(stiff.k, dtype=torch.float64)
    lim = force_fraction * torch.as_tensor(stiff.force_limit, dtype=torch.float64)
    F = (k * (CT @ dq.unsqueeze(-1)).squeeze(-1)).abs()  # (N, nu)
    r = torch.where(F > lim, lim / F.clamp_min(1e-300), torch.ones_like(F))  # (N, nu)
    moves = CT.abs() > 0  # (N, nu, D)
    rj = torch.where(moves, r.unsqueeze(-1), torch.ones_like(CT)).amin(dim=1)  # (N, D)
    if stiff.servo is not None:  # the servo's torque limit on each joint too
        kp, flim = stiff.servo
        tj = (kp * dq).abs()
        rj = torch.minimum(rj, torch.where(tj > force_fraction * flim, force_fraction * flim / tj.clamp_min(1e-300),
                                           torch.ones_like(tj)))
    return dq * rj


__all__ = ["BALANCE_MU", "ActuatorStiffness", "actuator_stiffness", "contact_forces", "coupling_jacobian",
           "wrench_offset"]
