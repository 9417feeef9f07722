"""Force-closure energy, forward + backward: ours (exact IPM) vs the reference's qpth setup.

Both sides compute the GraspQP reference energy
``E_fc = 2·(½‖Wγ‖² + 0.01)·exp(−0.1·geomean σ(W))`` from the same float32 contacts,
normals and centre, with the same wrench matrix W (12 contacts × 4 edges = 48 columns), and
back-propagate ``E_fc.sum()`` to points and normals. They differ only in how γ is found:

* ours: :func:`graspsmith.rigid.energy.force_closure.force_closure_energy` (float64 interior
  point to a certified gap, envelope-theorem gradient);
* qpth: exactly as the reference configures it: ``QPFunction(maxIter=12, eps=5e-2)``
  (``verbose=-1`` only silences its inexactness warning), ``Q = WᵀW + 1e-4·I``, ``p = 0``,
  ``G = [I; −I]``, ``h = [21; −1]``, no equality, float32, gradient through qpth's KKT
  backward.

Optimality is judged on each method's γ against scipy's exact ``lsq_linear`` (BVLS, float64)
on the same float64 W: E(γ) = ‖Wγ‖² in float64 and E* the BVLS optimum.

* abs gap = E(γ) − E* (can be < 0 only if γ leaves the bounds);
* rel gap = |abs gap| / E*, over problems with E* > 1e-10 (not force closure);
* closure E: max E(γ) over problems with E* ≤ 1e-10 (force closure, E* = 0 up to BVLS
  round-off);
* E_fc err: max relative error of the energy itself,
  |E_fc(γ) − E_fc(γ*)| / E_fc(γ*) = ½|E(γ) − E*| / (½E* + 0.01) (same rank term);
* bound viol: max over i of max(l − γ_i, γ_i − u, 0).

Run:  python benchmarks/bench_force_closure.py [--batches 32 256 1024] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
import torch
from scipy.optimize import lsq_linear

from graspsmith.rigid.energy.force_closure import force_closure_energy, wrench_matrix
from graspsmith.rigid.energy.force_closure_cfg import ForceClosureCfg

N_CONTACTS = 12
RADIUS = 0.05  # [m]
CLOSURE_EPS = 1e-10  # E* at or below this counts as force closure


def make_grasps(B: int, seed: int = 0):
    """Half random contacts over a sphere (mostly force closure), half on one hemisphere."""
    g = torch.Generator().manual_seed(seed)
    d = torch.randn(B, N_CONTACTS, 3, generator=g)
    d = d / d.norm(dim=-1, keepdim=True)
    d[B // 2 :, :, 2] = d[B // 2 :, :, 2].abs()
    noise = 0.2 * torch.randn(B, N_CONTACTS, 3, generator=g)
    normals = d + noise
    normals = normals / normals.norm(dim=-1, keepdim=True)
    points = RADIUS * d * (1 + 0.2 * torch.rand(B, N_CONTACTS, 1, generator=g))
    center = 0.005 * torch.randn(3, generator=g)
    return points.float(), normals.float(), center.float()


def energy_ours(points, normals, center, cfg):
    res = force_closure_energy(points, normals, center, cfg)
    return res.energy, res.gamma


def make_qpth_energy():
    from qpth.qp import QPFunction

    qp = QPFunction(verbose=-1, maxIter=12, eps=5e-2)

    def energy_qpth(points, normals, center, cfg):
        W = wrench_matrix(points, normals, center, cfg)  # (B, 6, n) float32
        B, _, n = W.shape
        eye = torch.eye(n, dtype=W.dtype)
        Q = W.mT @ W + 1e-4 * eye
        p = torch.zeros(B, n, dtype=W.dtype)
        G = torch.cat([eye, -eye], 0)
        h = torch.cat([torch.full((n,), cfg.upper), torch.full((n,), -cfg.lower)]).to(W.dtype)
        e = torch.Tensor()
        x = qp(Q, p, G, h, e, e)
        value = 0.5 * (W @ x.unsqueeze(-1)).squeeze(-1).pow(2).sum(-1)
        sv = torch.linalg.svdvals(W)
        geo = sv.prod(-1) ** (1.0 / 6.0)
        energy = cfg.scale * (value + cfg.offset) * torch.exp(-cfg.rank_weight * geo)
        return energy, x.detach().double()

    return energy_qpth


def exact_values(W64: np.ndarray, lower: float, upper: float) -> np.ndarray:
    out = np.empty(W64.shape[0])
    zero = np.zeros(W64.shape[1])
    for b in range(W64.shape[0]):
        r = lsq_linear(W64[b], zero, bounds=(lower, upper), method="bvls", tol=1e-14)
        out[b] = 2.0 * r.cost
    return out


def time_fwd_bwd(fn, points, normals, center, cfg, repeats):
    times = []
    gamma = None
    for _ in range(repeats):
        pts = points.clone().requires_grad_(True)
        nrm = normals.clone().requires_grad_(True)
        t0 = time.perf_counter()
        energy, gamma = fn(pts, nrm, center, cfg)
        energy.sum().backward()
        times.append(time.perf_counter() - t0)
        assert pts.grad is not None and nrm.grad is not None
    return statistics.median(times), gamma


def gap_stats(W64: torch.Tensor, gamma: torch.Tensor, e_star: np.ndarray, cfg) -> dict:
    v = torch.einsum("bkn,bn->bk", W64, gamma)
    e = (v * v).sum(-1).numpy()
    abs_gap = e - e_star
    nc = e_star > CLOSURE_EPS
    viol = torch.clamp(torch.maximum(cfg.lower - gamma, gamma - cfg.upper), min=0).amax(-1)
    return {
        "abs_med": float(np.median(abs_gap)),
        "abs_max": float(np.max(np.abs(abs_gap))),
        "rel_max": float(np.max(np.abs(abs_gap[nc]) / e_star[nc])) if nc.any() else float("nan"),
        "rel_med": float(np.median(np.abs(abs_gap[nc]) / e_star[nc])) if nc.any() else float("nan"),
        "closure_max": float(np.max(e[~nc])) if (~nc).any() else float("nan"),
        "viol": float(viol.max()),
        "efc_err": float(
            np.max(
                cfg.qp_value_factor * np.abs(abs_gap) / (cfg.qp_value_factor * e_star + cfg.offset)
            )
        ),
        "n_closure": int((~nc).sum()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--batches", type=int, nargs="+", default=[32, 256, 1024])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cfg = ForceClosureCfg()
    energy_qpth = make_qpth_energy()
    rows = []
    for B in args.batches:
        points, normals, center = make_grasps(B)
        W64 = wrench_matrix(points.double(), normals.double(), center.double(), cfg)
        e_star = exact_values(W64.numpy(), cfg.lower, cfg.upper)
        # warm-up (first-call allocations), not timed
        time_fwd_bwd(energy_ours, points, normals, center, cfg, 1)
        time_fwd_bwd(energy_qpth, points, normals, center, cfg, 1)
        t_ours, g_ours = time_fwd_bwd(energy_ours, points, normals, center, cfg, args.repeats)
        t_qpth, g_qpth = time_fwd_bwd(energy_qpth, points, normals, center, cfg, args.repeats)
        res = force_closure_energy(points, normals, center, cfg)
        rows.append(
            (
                B,
                t_ours,
                t_qpth,
                gap_stats(W64, g_ours, e_star, cfg),
                gap_stats(W64, g_qpth, e_star, cfg),
                res,
            )
        )

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"torch {torch.__version__}, threads {torch.get_num_threads()}, repeats {args.repeats}, "
        f"cpus {os.cpu_count()}, load avg (1 min) {load:.1f}"
    )
    hdr = (
        f"{'B':>5} {'method':>6} {'fwd+bwd ms':>11} {'speed-up':>8} {'abs gap med':>12} "
        f"{'|abs gap| max':>13} {'rel gap med':>11} {'rel gap max':>11} {'closure E max':>13} "
        f"{'E_fc err':>9} {'bound viol':>10}"
    )
    print(hdr)
    for B, t_o, t_q, s_o, s_q, res in rows:
        for name, t, s in (("ours", t_o, s_o), ("qpth", t_q, s_q)):
            print(
                f"{B:>5} {name:>6} {1e3 * t:>11.1f} {t_q / t:>8.1f} {s['abs_med']:>12.2e} "
                f"{s['abs_max']:>13.2e} {s['rel_med']:>11.2e} {s['rel_max']:>11.2e} "
                f"{s['closure_max']:>13.2e} {s['efc_err']:>9.1e} {s['viol']:>10.2e}"
            )
        print(
            f"      ours: {s_o['n_closure']}/{B} force-closure problems, IPM iterations "
            f"median {res.iterations.double().median().item():.0f} max {res.iterations.max().item()}, "
            f"converged {int(res.converged.sum())}/{B}, certified gap max {res.gap.max().item():.2e}"
        )


if __name__ == "__main__":
    main()
