"""Grasp-set metrics of the physics evaluator: success rate, unique grasps, UGR, H and D.

Pure NumPy. Every metric is defined in ``docs/metrics.md``; this module is its reference
implementation. Conventions follow ``docs/formats.md``: a grasp is the hand root's
``translation`` t [m] and ``quaternion_wxyz`` q (scalar first, q and -q the same rotation) in
the object frame, plus ``joints`` (D,) [rad] (prismatic DoFs in [m]).

Public functions

* :func:`unique_representatives` -- leader clustering of the successful grasps under
  :class:`UniqueCfg` tolerances; returns the (N,) mask of cluster leaders.
* :func:`histogram_entropy`, :func:`grasp_entropy` -- histogram entropies H over joint
  angles, position and orientation (:class:`EntropyCfg`, :class:`EntropyResult`).
* :func:`success_rate`, :func:`unique_grasp_rate`, :func:`penetration_mm` -- scalars; they
  return NaN where the value is undefined (no grasps).

The ``metrics.json`` block built from these (overall and per hand / grasp type / object) is
:func:`graspsmith.rigid.evaluate.metrics_summary.summarize`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from graspsmith.errors import ConfigError, GraspsmithError, NonFiniteError, ShapeError
from graspsmith.tolerances import tol

# Uniqueness and entropy are computed within one grasp set: one hand, one grasp type, one
# object (grasps on different objects are never duplicates; joint vectors of different hands
# are not comparable). Every breakdown aggregates over these sets.
SET_KEYS: tuple[str, str, str] = ("hand", "grasp_type", "object")

QUAT_NORM_TOL = tol.quat_norm_metrics  # |‖q‖ - 1| accepted before normalising (formats.md stores to 1e-4)


class MetricInputError(GraspsmithError, ValueError):
    """Metric input with valid shape but invalid values (non-unit quaternion, negative depth,
    inconsistent per-grasp table); the message shows the value."""


# --------------------------------------------------------------------------------------------
# configs and results
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class UniqueCfg:
    """Tolerances under which two successful grasps are the same grasp (all three must hold).

    Attributes:
        translation_tol: Euclidean distance of the hand-root positions [m]. Default 1 cm.
        rotation_tol: geodesic angle between the hand-root rotations [rad]. Default 2.5°.
        joint_tol: largest absolute difference over the joints [rad] ([m] for prismatic
            DoFs). Default 0.1 rad.

    Each default alone moves a fingertip by about 0.5-1 cm (the root directly; 2.5° at the
    ~15 cm root-to-fingertip lever of a dexterous hand; 0.1 rad at a 5-10 cm finger chain),
    about one fingertip width: closer than that, the contacts land on the same spot. They
    are also the reference's intended ``2cm_050deg`` grid (2 cm, 5°, 0.2 rad) read as
    tolerances: a grid of cell width w merges two values δ apart with probability 1 - δ/w,
    i.e. even odds at δ = w/2 (see docs/metrics.md).
    """

    translation_tol: float = 0.01  # [m]
    rotation_tol: float = math.radians(2.5)  # [rad]
    joint_tol: float = 0.1  # [rad] ([m] for prismatic joints)

    def __post_init__(self) -> None:
        for name in ("translation_tol", "rotation_tol", "joint_tol"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ConfigError(f"UniqueCfg.{name} must be a finite number >= 0, got {v!r}")
        if self.rotation_tol > math.pi:
            raise ConfigError(f"UniqueCfg.rotation_tol must be <= pi [rad] (the largest "
                              f"geodesic angle), got {self.rotation_tol!r}")


@dataclass(frozen=True)
class EntropyCfg:
    """Histogram entropy settings (defaults are the reference's: 32 bins, natural log).

    Attributes:
        n_bins: bins per variable, on [low, high] of that variable.
        log_base: base of the logarithm; e gives nats (the reference), 2 gives bits.
        position_range: (low, high) of each hand-root coordinate [m], object frame.
            Positions outside are counted in the edge bins (and reported as clipped).

    Joints are binned over their limits (given per hand), rotation-vector components over
    [-pi, pi] [rad].
    """

    n_bins: int = 32
    log_base: float = math.e
    position_range: tuple[float, float] = (-0.1, 0.1)  # [m]

    def __post_init__(self) -> None:
        if isinstance(self.n_bins, bool) or not isinstance(self.n_bins, int) or self.n_bins < 1:
            raise ConfigError(f"EntropyCfg.n_bins must be an int >= 1, got {self.n_bins!r}")
        b = self.log_base
        if not (isinstance(b, int | float) and math.isfinite(b) and b > 0 and b != 1):
            raise ConfigError(f"EntropyCfg.log_base must be a finite number > 0 and != 1, "
                              f"got {b!r}")
        r = self.position_range
        if (len(r) != 2 or not all(isinstance(x, int | float) and math.isfinite(x) for x in r)
                or not r[0] < r[1]):
            raise ConfigError(f"EntropyCfg.position_range must be finite (low, high) with "
                              f"low < high [m], got {r!r}")


@dataclass(frozen=True)
class EntropyResult:
    """Histogram entropies of one set of grasps, in units of ``log(log_base)``.

    Attributes:
        joint: mean over the D joints of each joint's entropy (the headline H). NaN when no
            joint limits were given, D = 0 or there are no samples.
        position: mean over x, y, z of each hand-root coordinate's entropy. NaN if no samples.
        orientation: mean over the 3 rotation-vector components' entropies. NaN if no samples.
        per_joint: (D,) entropy of each joint (empty when ``joint`` is NaN for lack of limits).
        n_samples: grasps the histograms were built from (the masked ones).
        n_clipped_position: coordinate values outside ``position_range``, binned at the edge.
        n_clipped_joint: joint values outside their limits, binned at the edge.
    """

    joint: float
    position: float
    orientation: float
    per_joint: tuple[float, ...]
    n_samples: int
    n_clipped_position: int
    n_clipped_joint: int


# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------


def as_float_array(name: str, x: Any, ndim: int, last: int | None = None,
                   n: int | None = None) -> np.ndarray:
    """``x`` as a finite float64 array of ``ndim`` dimensions (last size ``last``, first
    ``n`` where given); errors name ``name``."""
    a = np.asarray(x)
    if a.dtype == object or not (np.issubdtype(a.dtype, np.floating)
                                 or np.issubdtype(a.dtype, np.integer)):
        raise ShapeError(f"{name} must be a numeric array, got dtype {a.dtype}")
    a = a.astype(np.float64, copy=False)
    if a.ndim != ndim or (last is not None and a.shape[-1] != last) or (
            n is not None and a.shape[0] != n):
        dims = ["N" if n is None else str(n), "D" if last is None else str(last)][:ndim]
        raise ShapeError(f"{name} must have shape ({', '.join(dims)}), got {a.shape}")
    if not np.isfinite(a).all():
        bad = np.argwhere(~np.isfinite(a))[0]
        raise NonFiniteError(f"{name} has a non-finite value {a[tuple(bad)]} at index "
                             f"{tuple(int(i) for i in bad)}")
    return a


def _mask(mask: Any, n: int) -> np.ndarray:
    if mask is None:
        return np.ones(n, dtype=bool)
    m = np.asarray(mask)
    if m.dtype != bool:
        raise ShapeError(f"mask must be a bool array, got dtype {m.dtype}")
    if m.shape != (n,):
        raise ShapeError(f"mask must have shape ({n},), got {m.shape}")
    return m


def _unit_quaternions(q: Any, n: int | None = None) -> np.ndarray:
    """(N, 4) wxyz -> normalised (N, 4), each in the canonical sign (first nonzero > 0)."""
    q = as_float_array("quaternion_wxyz", q, 2, last=4, n=n)
    norm = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(np.abs(norm - 1.0) > QUAT_NORM_TOL)
    if bad.size:
        i = int(bad[0])
        raise MetricInputError(f"quaternion_wxyz[{i}] = {q[i].tolist()} has norm {norm[i]:.6g}, "
                               f"not 1 within {QUAT_NORM_TOL}")
    q = q / norm[:, None]
    # canonical sign: the first nonzero component positive (w >= 0 as in formats.md, and a
    # unique choice at w = 0 too), so that q and -q give bit-identical rows
    first = np.argmax(q != 0.0, axis=1)
    sign = np.sign(q[np.arange(len(q)), first])
    return q * sign[:, None]


def _geodesic_angle(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Rotation angle [rad] in [0, pi] between unit quaternions q (M, 4) and q_ref (4,).

    theta = 2 arccos|<q, q_ref>|, evaluated as 4 atan2(‖q - s q_ref‖, ‖q + s q_ref‖) with
    s = sign<q, q_ref>, which stays accurate for tiny angles where arccos does not.
    """
    s = np.where(q @ q_ref < 0.0, -1.0, 1.0)[:, None]
    d = np.linalg.norm(q - s * q_ref, axis=1)
    p = np.linalg.norm(q + s * q_ref, axis=1)
    return 4.0 * np.arctan2(d, p)


# --------------------------------------------------------------------------------------------
# uniqueness
# --------------------------------------------------------------------------------------------


def _grasp_arrays(translation: Any, quaternion_wxyz: Any, joints: Any,
                  mask: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Checked (N, 3) translations, (N, 4) unit quaternions, (N, D) joints and (N,) mask."""
    t = as_float_array("translation", translation, 2, last=3)
    n = len(t)
    return (t, _unit_quaternions(quaternion_wxyz, n=n), as_float_array("joints", joints, 2, n=n),
            _mask(mask, n))


def unique_representatives(translation: Any, quaternion_wxyz: Any, joints: Any,
                           mask: Any = None, cfg: UniqueCfg | None = None,
                           priority: Any = None) -> np.ndarray:
    """Leaders of a greedy leader clustering of the masked (successful) grasps.

    Two grasps i, j are *duplicates* when all three hold (``cfg``):

        ‖t_i - t_j‖ <= translation_tol,
        2 arccos|<q_i, q_j>| <= rotation_tol          (geodesic angle; q and -q equal),
        max_k |joints_ik - joints_jk| <= joint_tol.

    The masked grasps are visited in a canonical order: by ``priority`` (ascending, e.g. the
    final energy) if given, ties and the default broken lexicographically by the values
    (t, canonical-sign q, joints). A grasp not a duplicate of any earlier leader becomes a
    leader. Hence the leaders are pairwise non-duplicates and every masked grasp is a
    duplicate of some leader (cluster diameter <= 2 tolerances: no chaining, unlike
    connected components of the duplicate relation). Because the order depends only on the
    values, the leader *count* does not change under any permutation of the grasps or sign
    flip of q (which of two bit-identical grasps is marked is the one that comes first).

    Args:
        translation: (N, 3) float, hand root in the object frame [m].
        quaternion_wxyz: (N, 4) float, unit (within 1e-3), scalar first.
        joints: (N, D) float [rad] (prismatic [m]); D may be 0.
        mask: (N,) bool, the grasps to cluster (successful ones); None means all.
        cfg: tolerances; default :class:`UniqueCfg`.
        priority: (N,) float or None; lower values are visited (and kept) first.

    Returns:
        (N,) bool: True at the cluster leaders; False for duplicates and unmasked grasps.
        ``.sum()`` is the number of unique (successful) grasps.

    Cost: O(N * L * (3 + 4 + D)) time for L leaders, O(N) memory.
    """
    cfg = UniqueCfg() if cfg is None else cfg
    t, q, j, m = _grasp_arrays(translation, quaternion_wxyz, joints, mask)
    n = len(t)
    idx = np.flatnonzero(m)
    out = np.zeros(n, dtype=bool)
    if idx.size == 0:
        return out
    ts, qs, js = t[idx], q[idx], j[idx]
    # np.lexsort sorts by the last key first: primary priority, then t, q, joints columns
    keys = [js[:, k] for k in range(js.shape[1] - 1, -1, -1)]
    keys += [qs[:, k] for k in range(3, -1, -1)] + [ts[:, k] for k in range(2, -1, -1)]
    if priority is not None:
        keys.append(as_float_array("priority", priority, 1, n=n)[idx])
    order = np.lexsort(keys)
    ts, qs, js, idx = ts[order], qs[order], js[order], idx[order]

    covered = np.zeros(len(idx), dtype=bool)
    for i in range(len(idx)):
        if covered[i]:
            continue
        out[idx[i]] = True
        dup = np.linalg.norm(ts - ts[i], axis=1) <= cfg.translation_tol
        dup &= _geodesic_angle(qs, qs[i]) <= cfg.rotation_tol
        if js.shape[1]:
            dup &= np.abs(js - js[i]).max(axis=1) <= cfg.joint_tol
        covered |= dup
    return out


# --------------------------------------------------------------------------------------------
# entropy
# --------------------------------------------------------------------------------------------


def _bin_counts(values: np.ndarray, low: float, high: float, n_bins: int) -> tuple[np.ndarray, int]:
    """Counts of ``values`` in n_bins equal bins on [low, high] (last edge inclusive, values
    outside go to the edge bins); returns (counts (n_bins,), number outside)."""
    n_out = int(np.count_nonzero((values < low) | (values > high)))
    if high > low:
        b = np.floor((values - low) / (high - low) * n_bins)
        b = np.clip(b, 0, n_bins - 1).astype(np.int64)
    else:  # a degenerate (fixed) range: everything in one bin
        b = np.zeros(len(values), dtype=np.int64)
    return np.bincount(b, minlength=n_bins), n_out


def _entropy_of_counts(counts: np.ndarray, log_base: float) -> float:
    total = counts.sum()
    if total == 0:
        return float("nan")
    p = counts[counts > 0] / total
    return float(-(p * np.log(p)).sum() / math.log(log_base)) + 0.0  # + 0.0: no -0.0


def histogram_entropy(values: Any, low: float, high: float, n_bins: int = 32,
                      log_base: float = math.e) -> float:
    """Shannon entropy of the histogram of ``values`` (M,) on n_bins equal bins of [low, high].

    H = -sum_b p_b log(p_b) / log(log_base), p_b = count_b / M (0 log 0 = 0). Values outside
    [low, high] are counted in the edge bins; the last edge is inclusive. M = 0 gives NaN.
    H lies in [0, log(n_bins)/log(log_base)]: 0 for a constant, the maximum when every bin
    holds M/n_bins values.
    """
    v = as_float_array("values", values, 1)
    if not (math.isfinite(low) and math.isfinite(high) and low <= high):
        raise ConfigError(f"histogram range must be finite with low <= high, got ({low}, {high})")
    EntropyCfg(n_bins=n_bins, log_base=log_base)  # validates both
    return _entropy_of_counts(_bin_counts(v, low, high, n_bins)[0], log_base)


def rotation_vector(quaternion_wxyz: Any) -> np.ndarray:
    """(N, 4) unit wxyz -> (N, 3) rotation vectors r = theta * axis [rad], theta in [0, pi].

    q and -q give the same r (up to the antipodal ambiguity at theta = pi exactly).
    """
    q = _unit_quaternions(quaternion_wxyz)  # canonical sign, so w >= 0
    v = q[:, 1:]
    s = np.linalg.norm(v, axis=1)
    theta = 2.0 * np.arctan2(s, q[:, 0])
    scale = np.divide(theta, s, out=np.zeros_like(s), where=s > 0)
    return v * scale[:, None]


def grasp_entropy(translation: Any, quaternion_wxyz: Any, joints: Any,
                  joint_limits: Any = None, mask: Any = None,
                  cfg: EntropyCfg | None = None) -> EntropyResult:
    """Histogram entropies H of the masked (successful) grasps.

    * joint: for each joint k, the histogram entropy of joints[:, k] on ``cfg.n_bins`` bins
      over [lower_k, upper_k]; H_joint is their mean over the D joints (as the reference).
    * position: the same for t_x, t_y, t_z on ``cfg.position_range``; mean over 3.
    * orientation: the same for the 3 components of the rotation vector r = theta * axis
      (q in canonical sign, theta in [0, pi]) on [-pi, pi]; mean over 3.

    Args:
        translation: (N, 3) float [m], object frame.
        quaternion_wxyz: (N, 4) float, unit.
        joints: (N, D) float [rad] (prismatic [m]).
        joint_limits: (D, 2) float, (lower, upper) of each joint, lower <= upper; None
            leaves ``joint`` NaN.
        mask: (N,) bool, the grasps to use (successful ones); None means all.
        cfg: bins, log base and position range; default :class:`EntropyCfg`.

    Returns:
        :class:`EntropyResult`; all three NaN when no grasp is masked.
    """
    cfg = EntropyCfg() if cfg is None else cfg
    t, q, j, m = _grasp_arrays(translation, quaternion_wxyz, joints, mask)
    lim = None
    if joint_limits is not None:
        lim = as_float_array("joint_limits", joint_limits, 2, last=2, n=j.shape[1])
        if (lim[:, 0] > lim[:, 1]).any():
            k = int(np.flatnonzero(lim[:, 0] > lim[:, 1])[0])
            raise MetricInputError(f"joint_limits[{k}] = {lim[k].tolist()} has lower > upper")
    t, q, j = t[m], q[m], j[m]
    nan = float("nan")
    B, base = cfg.n_bins, cfg.log_base

    per_joint: list[float] = []
    n_clip_j = 0
    if lim is not None:
        for k in range(j.shape[1]):
            c, o = _bin_counts(j[:, k], float(lim[k, 0]), float(lim[k, 1]), B)
            per_joint.append(_entropy_of_counts(c, base))
            n_clip_j += o
    joint = float(np.mean(per_joint)) if per_joint and len(t) else nan

    lo, hi = cfg.position_range
    pos, n_clip_p = [], 0
    for k in range(3):
        c, o = _bin_counts(t[:, k], lo, hi, B)
        pos.append(_entropy_of_counts(c, base))
        n_clip_p += o
    r = rotation_vector(q) if len(q) else np.zeros((0, 3))
    rot = [_entropy_of_counts(_bin_counts(r[:, k], -math.pi, math.pi, B)[0], base)
           for k in range(3)]
    return EntropyResult(
        joint=joint,
        position=float(np.mean(pos)) if len(t) else nan,
        orientation=float(np.mean(rot)) if len(t) else nan,
        per_joint=tuple(per_joint) if len(t) else (),
        n_samples=int(len(t)),
        n_clipped_position=n_clip_p,
        n_clipped_joint=n_clip_j,
    )


# --------------------------------------------------------------------------------------------
# scalar metrics
# --------------------------------------------------------------------------------------------


def success_rate(success: Any) -> float:
    """Share of grasps whose simulation trial succeeded: success (N,) bool -> sum / N.

    NaN for N = 0.
    """
    s = np.asarray(success)
    if s.dtype != bool or s.ndim != 1:
        raise ShapeError(f"success must be a (N,) bool array, got dtype {s.dtype}, shape {s.shape}")
    return float(s.mean()) if s.size else float("nan")


def unique_grasp_rate(n_unique_success: int, n_grasps: int) -> float:
    """UGR = unique successful grasps / generated grasps (NaN for n_grasps = 0)."""
    if n_grasps < 0 or n_unique_success < 0 or n_unique_success > n_grasps:
        raise MetricInputError(f"need 0 <= n_unique_success <= n_grasps, got "
                               f"{n_unique_success} and {n_grasps}")
    return n_unique_success / n_grasps if n_grasps else float("nan")


def penetration_mm(max_penetration_m: Any) -> float:
    """D = mean over grasps of each grasp's maximum hand-object penetration depth, in [mm].

    Args:
        max_penetration_m: (N,) float >= 0, per-grasp maximum depth [m] (0: no penetration).

    Returns:
        1000 * mean(max_penetration_m) [mm]; NaN for N = 0.
    """
    d = as_float_array("max_penetration_m", max_penetration_m, 1)
    if (d < 0).any():
        i = int(np.flatnonzero(d < 0)[0])
        raise MetricInputError(f"max_penetration_m[{i}] = {d[i]} is negative: pass the depth "
                               f"(>= 0), not a signed distance")
    return float(d.mean() * 1000.0) if d.size else float("nan")


__all__ = [
    "SET_KEYS",
    "EntropyCfg",
    "EntropyResult",
    "MetricInputError",
    "UniqueCfg",
    "as_float_array",
    "grasp_entropy",
    "histogram_entropy",
    "penetration_mm",
    "rotation_vector",
    "success_rate",
    "unique_grasp_rate",
    "unique_representatives",
]
