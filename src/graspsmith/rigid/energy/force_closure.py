"""The GraspQP force-closure energy (and the DexGraspNet / TDG energies it is compared with).

Contacts p_i (object frame [m]) with outward object normals n_i push along the inward normal
d_i = −n_i. Each contact's friction cone is linearised into K edges::

    f_ik = (μ·t_ik + sqrt(1−μ²)·d_i) / K,     t_ik = cos(2πk/K)·t1_i + sin(2πk/K)·t2_i

(the /K only when ``cfg.divide_edges_by_k``, as in the reference), with (t1_i, t2_i) an orthonormal tangent frame of
n_i that is a smooth (rational) function of n_i everywhere except at the single direction
n = −z (Frisvad's construction, evaluated in float64). Each edge gives the wrench column
``w_ik = [f_ik ; s·(p_i − c) × f_ik]``, and the columns form W ∈ R^{6 × C·K}.

GraspQP energy::

    E_QP = min ‖W γ‖²  s.t.  lower ≤ γ ≤ upper          (solved exactly, :mod:`.qp`)
    E_fc = scale · (qp_value_factor·E_QP + offset) · exp(−rank_weight · R(σ(W)))

with R the geometric mean (reference) or the sum (paper) of the 6 singular values. The
gradient of E_QP is the envelope-theorem gradient ``2 (Wγ*)γ*ᵀ`` (γ* detached).

Non-finite input in one sample (or a zero-length normal) gives that sample a NaN energy and
``converged = False`` and a zero gradient; the other samples are unaffected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from graspsmith.backend import Backend, dispatch
from graspsmith.errors import ShapeError
from graspsmith.ops.registry import Op, register_op
from graspsmith.rigid.energy.force_closure_cfg import ForceClosureCfg
from graspsmith.rigid.energy.force_closure_kernels import cone_wrench_matrix
from graspsmith.rigid.energy.qp import solve_box_lsq
from graspsmith.tolerances import tol

#: Below this norm a normal is treated as missing (the sample is flagged) [-].
MIN_NORMAL_NORM = tol.zero_length
#: Within this distance of n = −z, Frisvad's frame switches to its limit value [-].
FRAME_POLE_EPS = tol.zero_length
#: Below this (relative) tangential length a tangent reference is ignored for that contact.
REFERENCE_TANGENT_EPS = tol.reference_parallel


@dataclass(frozen=True)
class ForceClosureResult:
    """Force-closure energy of a batch of grasps.

    Attributes:
        energy: (B,) the energy E_fc in the input dtype, differentiable wrt points, normals
            and center; NaN for samples with non-finite input.
        e_qp: (B,) the QP value ‖Wγ*‖² (graspqp), ‖W·1‖² (dexgraspnet) or the unscaled
            mean (1 − cos) wrench-boundary metric (tdg); differentiable.
        rank_term: (B,) the multiplier exp(−w·R(σ)) (1 for dexgraspnet and tdg).
        singular_values: (B, 6) singular values of the wrench matrix, descending [N]
            (zero-padded when it has fewer than 6 columns).
        gamma: (B, C·K) float64 optimal coefficients, contact-major (column i·K + k is edge k
            of contact i); (B, C) ones for dexgraspnet; (B, 0) for tdg. Detached.
        converged: (B,) bool, the QP met its certified tolerance (always True for the
            closed-form variants, False for non-finite samples).
        gap: (B,) float64 certified QP optimality gap ≥ E(γ) − E* (0 for closed forms).
        iterations: (B,) int64 interior-point iterations (0 for closed forms).
    """

    energy: torch.Tensor
    e_qp: torch.Tensor
    rank_term: torch.Tensor
    singular_values: torch.Tensor
    gamma: torch.Tensor
    converged: torch.Tensor
    gap: torch.Tensor
    iterations: torch.Tensor


def tangent_frame(normals: torch.Tensor) -> torch.Tensor:
    """Orthonormal tangents of unit normals, smooth except at n = −z.

    Args:
        normals: (..., 3) unit vectors.

    Returns:
        (..., 2, 3) tangents (t1, t2) with (t1, t2, n) right-handed and orthonormal.
    """
    x, y, z = normals.unbind(-1)
    near_pole = (1.0 + z) < FRAME_POLE_EPS
    a = 1.0 / torch.where(near_pole, torch.ones_like(z), 1.0 + z)
    b = -x * y * a
    t1 = torch.stack([1.0 - x * x * a, b, -x], -1)
    t2 = torch.stack([b, 1.0 - y * y * a, -y], -1)
    t1 = torch.where(near_pole[..., None], torch.tensor([0.0, -1.0, 0.0]).to(t1), t1)
    t2 = torch.where(near_pole[..., None], torch.tensor([-1.0, 0.0, 0.0]).to(t2), t2)
    return torch.stack([t1, t2], -2)


def tangent_frame_from_reference(normals: torch.Tensor, reference: torch.Tensor) -> torch.Tensor:
    """Orthonormal tangents aligned with a reference direction.

    ``t1`` is ``reference`` projected onto the tangent plane and normalised, ``t2 = n × t1``.
    When the reference comes from a frame that moves with the hand (e.g. the contact link's
    x-axis), the linearised cone turns with the hand, so the force-closure energy is
    exactly invariant under a common rigid transform of hand and object. Where the
    reference is (nearly) parallel to the normal, :func:`tangent_frame` is used.

    Args:
        normals: (..., 3) unit vectors.
        reference: (..., 3) reference directions (any length).

    Returns:
        (..., 2, 3) tangents (t1, t2) with (t1, t2, n) right-handed and orthonormal.
    """
    proj = reference - (reference * normals).sum(-1, keepdim=True) * normals
    norm = proj.norm(dim=-1, keepdim=True)
    good = norm > REFERENCE_TANGENT_EPS * reference.norm(dim=-1, keepdim=True).clamp_min(tol.div_guard_f32)
    t1 = proj / torch.where(good, norm, torch.ones_like(norm))
    t2 = torch.linalg.cross(normals, t1)
    t = torch.stack([t1, t2], -2)
    if bool(good.all()):  # the usual case: no fallback frame needed
        return t
    return torch.where(good[..., None], t, tangent_frame(normals))


def friction_cone_edges(
    normals: torch.Tensor, mu: float, n_edges: int, divide_by_k: bool = True,
    tangent_reference: torch.Tensor | None = None,
) -> torch.Tensor:
    """Linearised friction-cone edge forces around the inward normal.

    Args:
        normals: (B, C, 3) unit outward object normals.
        mu: friction coefficient [-].
        n_edges: K.
        divide_by_k: scale each edge by 1/K.
        tangent_reference: optional (B, C, 3) directions that orient the cone's edges
            (see :func:`tangent_frame_from_reference`); None uses :func:`tangent_frame`.

    Returns:
        (B, C, K, 3) unit (or 1/K-long) edge force directions pointing into the object.
    """
    if tangent_reference is None:
        t = tangent_frame(normals)  # (B, C, 2, 3)
    else:
        t = tangent_frame_from_reference(normals, tangent_reference)
    ang = torch.arange(n_edges, dtype=normals.dtype, device=normals.device) * (
        2 * math.pi / n_edges
    )
    cs = torch.stack([torch.cos(ang), torch.sin(ang)], -1)  # (K, 2)
    tk = torch.einsum("kj,bcjd->bckd", cs, t)  # (B, C, K, 3)
    edges = mu * tk - math.sqrt(1.0 - mu * mu) * normals[:, :, None, :]
    return edges / n_edges if divide_by_k else edges


def _wrenches(forces: torch.Tensor, arm: torch.Tensor, torque_scale: float) -> torch.Tensor:
    """forces (B, C, K, 3), arm (B, C, 3) -> (B, 6, C·K) columns [f; s·arm×f]."""
    torque = torque_scale * torch.linalg.cross(arm[:, :, None, :].expand_as(forces), forces)
    w = torch.cat([forces, torque], -1)  # (B, C, K, 6)
    return w.flatten(1, 2).transpose(1, 2)


def wrench_matrix(
    points: torch.Tensor, normals: torch.Tensor, center: torch.Tensor, cfg: ForceClosureCfg,
    tangent_reference: torch.Tensor | None = None,
) -> torch.Tensor:
    """Friction-cone wrench matrix W.

    Args:
        points: (B, C, 3) contact points, object frame [m].
        normals: (B, C, 3) outward object normals at the contacts (normalised here).
        center: (3,) or (B, 3) object centre c, object frame [m].
        cfg: uses n_cone_edges, mu, torque_scale, divide_edges_by_k.

    Returns:
        (B, 6, C·K) wrench columns [f; s·(p−c)×f], contact-major, in the inputs' dtype.
    """
    _check_shapes(points, normals, center)
    n = normals / normals.norm(dim=-1, keepdim=True).clamp_min(MIN_NORMAL_NORM)
    c = center if center.ndim == 2 else center.expand(points.shape[0], 3)
    edges = friction_cone_edges(n, cfg.mu, cfg.n_cone_edges, cfg.divide_edges_by_k, tangent_reference)
    return _wrenches(edges, points - c[:, None, :], cfg.torque_scale)


def _check_shapes(points: torch.Tensor, normals: torch.Tensor, center: torch.Tensor) -> None:
    if points.ndim != 3 or points.shape[-1] != 3 or points.shape[1] < 1:
        raise ShapeError(f"points must be (B, C, 3) with C >= 1, got {tuple(points.shape)}")
    if normals.shape != points.shape:
        raise ShapeError(
            f"normals must match points {tuple(points.shape)}, got {tuple(normals.shape)}"
        )
    if not (center.shape == (3,) or center.shape == (points.shape[0], 3)):
        raise ShapeError(
            f"center must be (3,) or (B, 3) = {(points.shape[0], 3)}, got {tuple(center.shape)}"
        )


def _sanitize(points, normals, center):
    """Per-sample validity mask and inputs with invalid samples replaced by a benign grasp."""
    B = points.shape[0]
    c = center if center.ndim == 2 else center.expand(B, 3)
    ok = (
        torch.isfinite(points).flatten(1).all(-1)
        & torch.isfinite(normals).flatten(1).all(-1)
        & torch.isfinite(c).all(-1)
    )
    ok = ok & (normals.detach().norm(dim=-1) > MIN_NORMAL_NORM).all(-1)
    if bool(ok.all()):
        return ok, points, normals, c
    m3 = ok[:, None, None]
    points = torch.where(m3, points, torch.zeros_like(points))
    normals = torch.where(m3, normals, torch.ones_like(normals))
    c = torch.where(ok[:, None], c, torch.zeros_like(c))
    return ok, points, normals, c


def _rank_reduction(sigma: torch.Tensor, cfg: ForceClosureCfg) -> torch.Tensor:
    if cfg.rank_reduction == "sum":
        return sigma.sum(-1)
    return sigma.clamp_min(cfg.sigma_floor).log().mean(-1).exp()


def _svals6(W: torch.Tensor) -> torch.Tensor:
    s = torch.linalg.svdvals(W)  # (B, min(6, N))
    if s.shape[-1] < 6:
        s = torch.cat([s, s.new_zeros(s.shape[0], 6 - s.shape[-1])], -1)
    return s


def force_closure_energy(
    points: torch.Tensor,
    normals: torch.Tensor,
    center: torch.Tensor,
    cfg: ForceClosureCfg | None = None,
    tangent_reference: torch.Tensor | None = None,
    backend: Backend = "auto",
) -> ForceClosureResult:
    """Force-closure energy of a batch of grasps.

    Args:
        points: (B, C, 3) float32/float64 contact points, object frame [m].
        normals: (B, C, 3) outward object surface normals at the contacts, object frame
            (need not be unit length; they are normalised).
        center: (3,) or (B, 3) object centre c, object frame [m].
        cfg: energy constants; ``ForceClosureCfg()`` (the GraspQP reference form) if None.
        tangent_reference: optional (B, C, 3) directions that orient each contact's
            friction-cone edges (``graspqp`` variant); the grasp energy passes the contact
            link's x-axis so the energy turns with the hand. None: a fixed world-based
            tangent frame (:func:`tangent_frame`).
        backend: the wrench matrix (one compiled pass each way,
            :func:`~graspsmith.rigid.energy.force_closure_kernels.cone_wrench_matrix`) and the
            QP (:func:`~graspsmith.rigid.energy.qp.solve_box_lsq`) by the compiled kernels
            or their torch twins; see :mod:`graspsmith.backend`.

    Returns:
        :class:`ForceClosureResult`; ``energy`` is in the dtype of ``points`` and carries
        gradients wrt points, normals and center. Internally everything runs in float64.

    Raises:
        ShapeError: wrong shapes. Non-finite values never raise: see the module docstring.
    """
    cfg = ForceClosureCfg() if cfg is None else cfg
    _check_shapes(points, normals, center)
    out_dtype = points.dtype
    ok, p, n, c = _sanitize(points, normals, center.to(points.dtype))
    p, n, c = p.to(torch.float64), n.to(torch.float64), c.to(torch.float64)
    n = n / n.norm(dim=-1, keepdim=True)
    B = p.shape[0]
    zeros = p.new_zeros(B)
    if cfg.variant == "graspqp":
        ref = None if tangent_reference is None else tangent_reference.to(torch.float64)
        wrenches = CONE_WRENCH.reference  # the kernel needs the references
        if ref is not None:
            wrenches = dispatch(CONE_WRENCH, backend, p.device)  # one compiled pass each way
        W = wrenches(n, p - c[:, None, :], ref, cfg.mu, cfg.n_cone_edges, cfg.divide_edges_by_k,
                     cfg.torque_scale, REFERENCE_TANGENT_EPS)
        res = solve_box_lsq(
            W, cfg.lower, cfg.upper, tol_rel=cfg.tol_rel, tol_abs=cfg.tol_abs, max_iter=cfg.max_iter,
            backend=backend,
        )
        gamma = torch.nan_to_num(res.gamma, nan=cfg.lower)  # invalid samples are masked below
        v = torch.einsum("bkn,bn->bk", W, gamma)
        e_qp = (v * v).sum(-1)  # envelope theorem: γ* is a constant for autograd
        sigma = _svals6(W)
        rank_term = torch.exp(-cfg.rank_weight * _rank_reduction(sigma, cfg))
        energy = cfg.scale * (cfg.qp_value_factor * e_qp + cfg.offset) * rank_term
        converged, gap, iters = res.converged, res.gap, res.iterations
        gamma_out = res.gamma
    elif cfg.variant == "dexgraspnet":
        d = -n[:, :, None, :]  # (B, C, 1, 3) one unit normal force per contact
        W = _wrenches(d, p - c[:, None, :], cfg.torque_scale)  # (B, 6, C)
        v = W.sum(-1)
        e_qp = (v * v).sum(-1)
        energy = e_qp
        sigma = _svals6(W)
        rank_term = torch.ones_like(e_qp)
        gamma_out = torch.ones(B, W.shape[-1], dtype=torch.float64, device=p.device)
        converged, gap = ok.clone(), zeros.detach().clone()
        iters = torch.zeros(B, dtype=torch.int64, device=p.device)
    else:
        e_qp, sigma = _tdg_metric(p - c[:, None, :], n, cfg)
        energy = cfg.tdg_energy_scale * e_qp
        rank_term = torch.ones_like(e_qp)
        gamma_out = p.new_zeros(B, 0)
        converged, gap = ok.clone(), zeros.detach().clone()
        iters = torch.zeros(B, dtype=torch.int64, device=p.device)

    nan = torch.full_like(energy, float("nan"))
    return ForceClosureResult(
        energy=torch.where(ok, energy, nan).to(out_dtype),
        e_qp=torch.where(ok, e_qp, nan).to(out_dtype),
        rank_term=torch.where(ok, rank_term, nan).to(out_dtype),
        singular_values=torch.where(ok[:, None], sigma, torch.full_like(sigma, float("nan")))
        .detach()
        .to(out_dtype),
        gamma=gamma_out.detach(),
        converged=converged & ok,
        gap=torch.where(ok, gap, nan.detach()).detach(),
        iterations=iters,
    )


def fibonacci_sphere(n: int, dtype: torch.dtype = torch.float64, device=None) -> torch.Tensor:
    """(n, 3) nearly uniform deterministic unit vectors (golden-angle spiral)."""
    i = torch.arange(n, dtype=dtype, device=device) + 0.5
    z = 1.0 - 2.0 * i / n
    r = (1.0 - z * z).clamp_min(0).sqrt()
    phi = i * (math.pi * (3.0 - math.sqrt(5.0)))
    return torch.stack([r * torch.cos(phi), r * torch.sin(phi), z], -1)


def _unit(v: torch.Tensor) -> torch.Tensor:
    return v / v.norm(dim=-1, keepdim=True).clamp_min(tol.zero_length)


def _tdg_metric(arm: torch.Tensor, n: torch.Tensor, cfg: ForceClosureCfg):
    """TDG wrench-boundary relaxation (Chen et al.), as the GraspQP reference ships it.

    For target wrench directions u_p = [f_p; 0] (pure forces, f_p on a sphere), each
    contact's support point of its normalised friction cone (height 1 along d = −n, radius
    μ) is found in closed form for the direction G_iᵀu_p, mapped back through G_i, summed
    over contacts (weighted by inverse normal density), and compared with u_p by cosine.

    Args:
        arm: (B, C, 3) p − c [m]; n: (B, C, 3) unit outward normals.

    Returns:
        metric (B,) = mean_p (1 − cos(w_p, u_p)) ∈ [0, 2], and σ (B, 6) of the per-contact
        normal/tangent wrench matrix.
    """
    d = -n
    t = tangent_frame(n)
    axes = torch.stack([d, t[..., 0, :], t[..., 1, :]], -1)  # (B, C, 3 xyz, 3 axes)
    torq = cfg.torque_scale * torch.linalg.cross(
        arm[..., None, :].expand(*axes.shape[:-2], 3, 3), axes.transpose(-1, -2)
    )
    G = torch.cat([axes, torq.transpose(-1, -2)], -2)  # (B, C, 6, 3)
    f = fibonacci_sphere(cfg.tdg_n_directions, dtype=arm.dtype, device=arm.device)  # (P, 3)
    # Gᵀu for u = [f; 0] only sees the force rows.
    dirF = _unit(torch.einsum("bcxa,px->bpca", axes, f))  # (B, P, C, 3) in contact frame
    cn = dirF[..., :1]
    perp = torch.cat([torch.zeros_like(cn), dirF[..., 1:]], -1)
    e0 = torch.zeros_like(dirF)
    e0[..., 0] = 1.0
    mu = cfg.mu
    half_angle = math.atan(mu)
    ang = torch.acos(cn.clamp(-1, 1))
    r1 = ang <= half_angle
    r3 = ang > math.pi / 2
    pn = perp.norm(dim=-1, keepdim=True)
    rim = e0 + mu * _unit(perp)
    inside = e0 + perp / cn.clamp_min(math.cos(half_angle) / 2)
    shrink = pn / (pn - 2 * mu * cn.clamp(max=0)).clamp_min(tol.zero_length)
    q = torch.where(r1, inside, torch.where(r3, shrink * rim, rim))  # (B, P, C, 3)
    w = torch.einsum("bcka,bpca->bpck", G, q)  # (B, P, C, 6)
    if cfg.tdg_density:
        cos = torch.einsum("bix,bjx->bij", n, n).clamp_min(0).sum(-1)
        rho = (1.0 / cos.clamp_min(1e-4)).detach()  # (B, C)
        w = w * rho[:, None, :, None]
    wsum = w.sum(2)  # (B, P, 6)
    u = torch.cat([f, torch.zeros_like(f)], -1)  # (P, 6)
    cos_wu = (_unit(wsum) * u).sum(-1)
    sigma = _svals6(G.transpose(1, 2).flatten(2))  # (B, 6, 3C)
    return (1.0 - cos_wu).mean(-1), sigma


def _cone_wrench_torch(normals, arms, reference, mu, n_edges, divide_by_k, torque_scale,
                       reference_eps):
    """(B, 6, C·K) ``graspqp`` wrench matrix in torch (any device; ``reference`` may be None:
    the fixed tangent frame). ``reference_eps`` is that of :func:`friction_cone_edges`."""
    return _wrenches(friction_cone_edges(normals, mu, n_edges, divide_by_k, reference), arms,
                     torque_scale)


def _cone_wrench_compiled(normals, arms, reference, mu, n_edges, divide_by_k, torque_scale,
                          reference_eps):
    """(B, 6, C·K) by the compiled kernel (CPU), or by torch where the kernel declines (a
    reference within ``reference_eps`` of parallel to its normal: the torch fallback frame)."""
    W = cone_wrench_matrix(normals, arms, reference, mu, n_edges, divide_by_k, torque_scale,
                           reference_eps)
    if W is None:
        return _cone_wrench_torch(normals, arms, reference, mu, n_edges, divide_by_k,
                                  torque_scale, reference_eps)
    return W


CONE_WRENCH = register_op(Op(
    "force_closure.cone_wrench", compiled=_cone_wrench_compiled, reference=_cone_wrench_torch,
    doc="(unit normals, arms p - c [m], tangent references: (B, C, 3) float64; mu, K, divide "
        "by K, torque scale, reference eps) -> (B, 6, C·K) wrench matrix, differentiable",
))

__all__ = [
    "CONE_WRENCH",
    "ForceClosureResult",
    "fibonacci_sphere",
    "force_closure_energy",
    "friction_cone_edges",
    "tangent_frame",
    "tangent_frame_from_reference",
    "wrench_matrix",
]
