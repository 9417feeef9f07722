"""PCA grasp estimator on a partial point cloud (thesis Method 1, competition-code details).

Input is what a depth camera sees (a sample's ``/point_cloud/points``), never the mesh.

1. **Local PCA.** For every point p the ``k`` nearest neighbours (p itself included) give
   the covariance ``C = 1/k sum (q - q_mean)(q - q_mean)^T`` with eigenvalues
   ``l0 <= l1 <= l2`` and the **surface variation** ``sigma = l0 / (l0 + l1 + l2)`` in
   [0, 1/3] (0 on a plane). The eigenvector of ``l0`` is the surface normal (turned towards
   the viewpoint), that of ``l1`` the in-surface direction of least spread (across a crease).
   All points at once: one batched neighbour search (a compiled uniform grid, exact,
   :mod:`~graspsmith.cloth.estimate.knn_kernels`), compiled moment sums, closed-form
   eigenvalues (eigenvectors only for the two grasped points).
2. **Sharp points** have ``sigma > threshold`` (thesis: 0.16, 0.20, 0.24, 0.28).
3. **Candidates.** Sharp points closer than ``cluster_radius`` are linked; each connected
   component with at least ``min_cluster_size`` points is a candidate, represented by its
   sharpest point. Candidates are ranked by ``rank`` (see :class:`PCACfg`).
4. **Two arms.** The best candidate, then the best one at least ``min_separation`` away
   (horizontally). With fewer than two such candidates the sharpest single points fill in
   (:attr:`PCAGrasp.fallback` says so).
5. **Approach** (competition code): ``d = mean(points within density_radius) - p``, the
   gripper moves towards where the cloth is; when ``|d| < min_density_offset`` (18 mm) the
   approach is ``-normal`` (into the surface, from the viewer's side). On a table the
   approach is then tilted towards straight down until it is at most ``max_tilt`` from it
   (no finger can come from below the table).
6. **Frame** by Gram-Schmidt (:func:`~graspsmith.cloth.estimate.frame.gram_schmidt_frame`):
   ``r_x`` = approach, ``v`` = the across-crease direction (``l1`` eigenvector), so the jaws
   close across the fold; the grasp centre lies ``grasp_depth`` beyond p along the approach
   (never below the table).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from graspsmith.cloth.estimate.frame import gram_schmidt_frame, pose_from_thesis_frame
from graspsmith.cloth.evaluate.gripper import GraspPose
from graspsmith.errors import ConfigError, EstimateInputError, NonFiniteError, ShapeError

#: The surface-variation thresholds compared in the thesis.
THESIS_THRESHOLDS: tuple[float, ...] = (0.16, 0.20, 0.24, 0.28)
RANKS: tuple[str, ...] = ("extremity", "size", "sigma", "height")
_DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True)
class PCACfg:
    """Settings of the PCA estimator (module docstring).

    Attributes:
        k: neighbours of the local PCA (the point itself included) [-].
        threshold: surface variation above which a point is sharp [-], in (0, 1/3).
        cluster_radius: sharp points closer than this belong to one candidate [m].
        min_cluster_size: smaller sharp components are noise [-].
        rank: candidate order: ``"extremity"`` (horizontal distance from the cloud centroid:
            edges and corners first), ``"size"`` (sharp points in the candidate),
            ``"sigma"`` (sharpest first), ``"height"`` (highest first).
        min_separation: horizontal distance between the two grasps at least [m].
        density_radius: neighbourhood of the density direction [m] (the competition code
            took the 3,000 nearest points of a much denser cloud).
        min_density_offset: below this |d| the surface normal gives the approach [m].
        max_tilt: the approach is at most this far from straight down [rad] (pi: no limit).
        grasp_depth: grasp centre this far beyond the sharp point along the approach [m].
    """

    k: int = 50
    threshold: float = 0.20
    cluster_radius: float = 0.02
    min_cluster_size: int = 3
    rank: str = "height"
    min_separation: float = 0.2
    density_radius: float = 0.05
    min_density_offset: float = 0.018
    max_tilt: float = math.radians(30.0)
    grasp_depth: float = 0.003

    def __post_init__(self) -> None:
        if not (isinstance(self.k, int) and self.k >= 4):
            raise ConfigError(f"PCACfg.k must be an int >= 4, got {self.k!r}")
        if not (0.0 < self.threshold < 1.0 / 3.0):
            raise ConfigError(f"PCACfg.threshold must be in (0, 1/3), got {self.threshold!r}")
        if self.rank not in RANKS:
            raise ConfigError(f"PCACfg.rank must be one of {RANKS}, got {self.rank!r}")
        if not (isinstance(self.min_cluster_size, int) and self.min_cluster_size >= 1):
            raise ConfigError(f"PCACfg.min_cluster_size must be an int >= 1, got {self.min_cluster_size!r}")
        for name in ("cluster_radius", "density_radius"):
            if not (getattr(self, name) > 0):
                raise ConfigError(f"PCACfg.{name} must be > 0 [m], got {getattr(self, name)!r}")
        for name in ("min_separation", "min_density_offset", "grasp_depth"):
            if not (getattr(self, name) >= 0):
                raise ConfigError(f"PCACfg.{name} must be >= 0 [m], got {getattr(self, name)!r}")
        if not (0.0 <= self.max_tilt <= math.pi):
            raise ConfigError(f"PCACfg.max_tilt must be in [0, pi] [rad], got {self.max_tilt!r}")


@dataclass(frozen=True)
class LocalPCA:
    """Per-point local PCA of a cloud (N points).

    Attributes:
        sigma: (N,) surface variation l0 / (l0 + l1 + l2) in [0, 1/3].
        eigenvalues: (N, 3) ascending [m^2].
        covariance: (N, 3, 3) neighbourhood covariances [m^2].
        neighbours: (N, k) int neighbour indices (nearest first).
        means: (N, 3) centroid of each point's k neighbours, the point included [m].
        sq_distances: (N, k) squared distances to ``neighbours`` [m^2], or None (computed
            only when :func:`local_pca` is asked ``with_distances``).
    """

    sigma: np.ndarray
    eigenvalues: np.ndarray
    covariance: np.ndarray
    neighbours: np.ndarray
    means: np.ndarray
    sq_distances: np.ndarray | None = None

    def axes(self, index: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Unit normal (eigenvector of l0, sign arbitrary) and across-crease direction
        (eigenvector of l1) of the points ``index``: two (M, 3) arrays."""
        i = np.asarray(index, np.int64).reshape(-1)
        _, vec = np.linalg.eigh(self.covariance[i])  # (M, 3, 3) columns, ascending
        return vec[:, :, 0], vec[:, :, 1]

    def normals(self) -> np.ndarray:
        """Unit normal (eigenvector of l0, sign arbitrary) of every point: (N, 3).

        In closed form, ~6x faster than :meth:`axes`: the null vector of ``C - l0 I`` is the
        longest cross product of two of its rows. Where that is not well defined (l0 hardly
        below l1: a neighbourhood with no single thinnest direction) the point falls back
        to ``eigh``. Agrees with :meth:`axes` up to sign (tested).
        """
        a = self.covariance - self.eigenvalues[:, 0, None, None] * np.eye(3)
        r0, r1, r2 = a[:, 0], a[:, 1], a[:, 2]
        cand = np.stack([np.cross(r0, r1), np.cross(r0, r2), np.cross(r1, r2)], axis=1)  # (N, 3, 3)
        n2 = np.einsum("ncj,ncj->nc", cand, cand)
        best = np.argmax(n2, axis=1)
        rows = np.arange(len(a))
        out = cand[rows, best]
        norm2 = n2[rows, best]
        # |cross| ~ (l1 - l0)(l2 - l0): refuse it below 1e-6 of (l2 - l0)^2 (gap < 1e-6 l2)
        spread = self.eigenvalues[:, 2] - self.eigenvalues[:, 0]
        weak = ~(norm2 > (1e-6 * spread * spread) ** 2) | ~(spread > 0)
        out = out / np.sqrt(np.where(weak, 1.0, norm2))[:, None]
        if weak.any():
            out[weak] = self.axes(np.flatnonzero(weak))[0]
        return out


def symmetric_eigenvalues(C: np.ndarray) -> np.ndarray:
    """Eigenvalues of symmetric 3 x 3 matrices in closed form (Smith 1961), ascending.

    Args:
        C: (N, 3, 3) float symmetric.
    Returns:
        (N, 3) float ascending (agrees with ``numpy.linalg.eigvalsh``; tested).
    """
    a00, a11, a22 = C[:, 0, 0], C[:, 1, 1], C[:, 2, 2]
    a01, a02, a12 = C[:, 0, 1], C[:, 0, 2], C[:, 1, 2]
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1
    p = np.sqrt(p2 / 6.0)
    safe = np.where(p > 0, p, 1.0)
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
           + a02 * (a01 * a12 - b11 * a02))
    r = np.clip(det / (2.0 * safe ** 3), -1.0, 1.0)
    phi = np.arccos(r) / 3.0
    e_max = q + 2.0 * p * np.cos(phi)
    e_min = q + 2.0 * p * np.cos(phi + 2.0 * math.pi / 3.0)
    e_mid = 3.0 * q - e_max - e_min
    return np.stack([e_min, e_mid, e_max], axis=1)


@dataclass(frozen=True)
class PCAGrasp:
    """Result of :func:`estimate_grasps`.

    Attributes:
        poses: two gripper poses (arm 0, arm 1), world frame.
        point_indices: (2,) int index into the input cloud of each grasped point.
        approach_from_density: (2,) bool: approach from the density direction (else normal).
        fallback: (2,) bool: the grasp came from the sharpest single points, not a candidate.
        candidates: (C, 3) float positions of every candidate, best first [m].
        n_sharp: number of sharp points.
        sigma: (N,) surface variation of every point.
    """

    poses: tuple[GraspPose, GraspPose]
    point_indices: np.ndarray
    approach_from_density: np.ndarray
    fallback: np.ndarray
    candidates: np.ndarray
    n_sharp: int
    sigma: np.ndarray


def check_points(points: npt.ArrayLike, min_points: int) -> np.ndarray:
    """Validate a point cloud.

    Args:
        points: (N, 3) float [m].
        min_points: the estimator needs at least this many points.
    Returns:
        (N, 3) float64.
    Raises:
        ShapeError: not (N, 3); NonFiniteError: NaN or inf; EstimateInputError: N < min_points.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ShapeError(f"point cloud must be (N, 3), got shape {p.shape}")
    bad = ~np.isfinite(p).all(axis=1)
    if bad.any():
        raise NonFiniteError(f"point cloud has {int(bad.sum())} non-finite points of {len(p)} "
                             f"(first at row {int(np.flatnonzero(bad)[0])})")
    if len(p) < min_points:
        raise EstimateInputError(f"point cloud has {len(p)} points; the estimator needs at least "
                                 f"{min_points}")
    return p


def local_pca(points: npt.ArrayLike, k: int = 50, with_distances: bool = False) -> LocalPCA:
    """Surface variation and covariance of every point's k-neighbourhood (vectorised).

    The neighbours come from the compiled grid search
    (:func:`~graspsmith.cloth.estimate.knn_kernels.knn`: exact, ties to the lower index);
    the neighbourhood moments are the rows of the (N, N) averaging matrix applied to the
    points and their products, summed nearest first
    (:func:`~graspsmith.cloth.estimate.knn_kernels.neighbour_means`; no (N, k, 3) gather);
    the points are centred first, so ``E[qq^T] - E[q]E[q]^T`` loses no precision at cloth
    scale; eigenvalues in closed form.

    Args:
        points: (N, 3) float [m], N >= k.
        k: neighbours per point, the point itself included.
        with_distances: also keep the squared neighbour distances (``sq_distances``).
    """
    from graspsmith.cloth.estimate.knn_kernels import knn, neighbour_means

    p = check_points(points, k)
    n = len(p)
    idx, d2 = knn(p, k, with_distances=with_distances)  # (N, k), nearest first
    centre = p.mean(axis=0)
    q = p - centre
    feats = np.concatenate([q, q[:, [0, 0, 0, 1, 1, 2]] * q[:, [0, 1, 2, 1, 2, 2]]], axis=1)  # (N, 9)
    mom = np.empty((n, 9))
    neighbour_means(idx, feats, mom)  # (N, 9): E[q], E[q_i q_j] for (00, 01, 02, 11, 12, 22)
    m = mom[:, :3]
    cov = np.empty((n, 3, 3))
    for c, (i, j) in enumerate(((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))):
        cov[:, i, j] = cov[:, j, i] = mom[:, 3 + c] - m[:, i] * m[:, j]
    w = np.clip(symmetric_eigenvalues(cov), 0.0, None)
    tot = w.sum(axis=1)
    sigma = np.divide(w[:, 0], tot, out=np.zeros(n), where=tot > 0)
    return LocalPCA(sigma=sigma, eigenvalues=w, covariance=cov, neighbours=idx, means=m + centre,
                    sq_distances=d2)


def sharp_candidates(points: np.ndarray, sigma: np.ndarray, threshold: float,
                     cluster_radius: float, min_cluster_size: int) -> list[np.ndarray]:
    """Connected components of the sharp points (``sigma > threshold``) within ``cluster_radius``.

    Returns:
        One (m,) int array of point indices per component with ``m >= min_cluster_size``,
        sharpest point first within each, components in no particular order.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    sharp = np.flatnonzero(sigma > threshold)
    if len(sharp) == 0:
        return []
    pairs = cKDTree(points[sharp]).query_pairs(cluster_radius, output_type="ndarray")  # (P, 2)
    m = len(sharp)
    adj = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(m, m))
    n_comp, lab = connected_components(adj, directed=False)
    order = np.lexsort((-sigma[sharp], lab))  # by component, sharpest first
    lab_sorted = lab[order]
    starts = np.flatnonzero(np.r_[True, lab_sorted[1:] != lab_sorted[:-1]])
    groups = np.split(sharp[order], starts[1:])
    return [g for g in groups if len(g) >= min_cluster_size]


def _tilt_towards_down(a: np.ndarray, max_tilt: float) -> np.ndarray:
    """Unit ``a`` rotated towards -z (in the plane of a and -z) to at most ``max_tilt`` from it."""
    a = a / np.linalg.norm(a)
    ang = math.acos(float(np.clip(a @ _DOWN, -1.0, 1.0)))
    if ang <= max_tilt:
        return a
    h = a - (a @ _DOWN) * _DOWN  # horizontal part
    nh = np.linalg.norm(h)
    if nh < 1e-9:  # straight up: no defined plane
        return _DOWN.copy()
    h = h / nh
    return math.cos(max_tilt) * _DOWN + math.sin(max_tilt) * h


def estimate_grasps(points: npt.ArrayLike, cfg: PCACfg | None = None,
                    view_point: npt.ArrayLike | None = None, table_z: float | None = 0.0,
                    pca: LocalPCA | None = None) -> PCAGrasp:
    """Two grasp poses from a partial point cloud (module docstring).

    Args:
        points: (N, 3) float world frame [m], N >= ``cfg.k``.
        cfg: settings (default :class:`PCACfg`).
        view_point: (3,) camera centre [m]: normals are turned towards it (default: +z up).
        table_z: table height [m] (grasp centres never below it, approach tilt limited);
            None: no table (a hanging cloth), no tilt limit.
        pca: a precomputed :func:`local_pca` of ``points`` with ``cfg.k`` (e.g. to try several
            thresholds on one cloud).
    Raises:
        ShapeError, NonFiniteError, EstimateInputError: unusable cloud (one clear line).
    """
    from scipy.spatial import cKDTree

    cfg = cfg if cfg is not None else PCACfg()
    p = check_points(points, cfg.k)
    lp = pca if pca is not None else local_pca(p, cfg.k)
    if lp.sigma.shape != (len(p),):
        raise ShapeError(f"pca.sigma must be ({len(p)},), got {lp.sigma.shape}")
    sigma = lp.sigma
    groups = sharp_candidates(p, sigma, cfg.threshold, cfg.cluster_radius, cfg.min_cluster_size)
    reps = np.array([g[0] for g in groups], dtype=np.int64)
    centroid = p.mean(axis=0)
    if len(reps):
        if cfg.rank == "extremity":
            key = -np.linalg.norm(p[reps, :2] - centroid[:2], axis=1)
        elif cfg.rank == "size":
            key = -np.array([len(g) for g in groups], dtype=np.float64)
        elif cfg.rank == "sigma":
            key = -sigma[reps]
        else:
            key = -p[reps, 2]
        reps = reps[np.argsort(key, kind="stable")]
    # fallback: sharpest single points (always at least two exist)
    extra = np.argsort(-sigma, kind="stable")[: max(2 * cfg.k, 64)]
    pool = np.concatenate([reps, extra])
    is_fb = np.r_[np.zeros(len(reps), bool), np.ones(len(extra), bool)]
    first = 0
    d_h = np.linalg.norm(p[pool, :2] - p[pool[first], :2], axis=1)
    far = np.flatnonzero(d_h >= cfg.min_separation)
    second = int(far[0]) if len(far) else int(np.argmax(d_h))
    chosen = [int(pool[first]), int(pool[second])]
    fallback = np.array([is_fb[first], is_fb[second]])

    vp = None if view_point is None else np.asarray(view_point, np.float64).reshape(3)
    tree = cKDTree(p)
    poses = []
    dens = []
    normals, across = lp.axes(chosen)
    for i, n, v in zip(chosen, normals, across, strict=True):
        towards = (vp - p[i]) if vp is not None else np.array([0.0, 0.0, 1.0])
        if n @ towards < 0:
            n = -n
        near = tree.query_ball_point(p[i], cfg.density_radius)
        d = p[near].mean(axis=0) - p[i]
        use_d = bool(np.linalg.norm(d) >= cfg.min_density_offset)
        a = d / np.linalg.norm(d) if use_d else -n
        if table_z is not None:
            a = _tilt_towards_down(a, cfg.max_tilt)
        if abs(float(v @ a)) > 0.99:  # across-crease direction ~ approach: use the crease line
            v = np.cross(n, v)
        if abs(float(v @ a)) > 0.99:
            v = np.cross(a, [1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.cross(a, [0.0, 1.0, 0.0])
        R = gram_schmidt_frame(a, v)
        c = p[i] + cfg.grasp_depth * a
        if table_z is not None:
            c[2] = max(c[2], table_z)
        poses.append(pose_from_thesis_frame(c, R))
        dens.append(use_d)
    return PCAGrasp(poses=(poses[0], poses[1]), point_indices=np.array(chosen),
                    approach_from_density=np.array(dens), fallback=fallback,
                    candidates=p[reps].reshape(-1, 3), n_sharp=int((sigma > cfg.threshold).sum()),
                    sigma=sigma)


@dataclass(frozen=True)
class HangingGrasp:
    """Result of :func:`estimate_hanging_grasp`.

    Attributes:
        pose: the second gripper's pose, world frame.
        point_index: index into the input cloud of the grasped point.
        approach_from_density: approach from the density direction (else the normal).
        from_sharp: the point was sharp (``sigma > threshold``); False: no point was, the
            sharpest points stood in.
        sigma: (N,) surface variation of every point.
    """

    pose: GraspPose
    point_index: int
    approach_from_density: bool
    from_sharp: bool
    sigma: np.ndarray


def estimate_hanging_grasp(points: npt.ArrayLike, view_point: npt.ArrayLike,
                           cfg: PCACfg | None = None, near_camera: int = 100,
                           up: npt.ArrayLike = (0.0, 0.0, 1.0),
                           pca: LocalPCA | None = None) -> HangingGrasp:
    """The competition setting: one grasp on a cloth held up by the other gripper.

    As the thesis team's competition code: among the sharp points (``sigma > threshold``;
    if none, the ``near_camera`` sharpest) take the ``near_camera`` closest to the camera,
    then the lowest of those. Approach: the density direction (mean of the points within
    ``cfg.density_radius`` minus the point; the surface normal, turned away from the camera,
    when shorter than ``cfg.min_density_offset``). Frame: ``z`` = approach, ``y`` = world up
    re-orthogonalised against z, ``x = y x z`` (the jaws close horizontally, across a
    hanging sheet); there is no table, so no tilt limit.

    Args:
        points: (N, 3) float world frame [m], N >= ``cfg.k``.
        view_point: (3,) camera centre [m].
        cfg: settings (``threshold``, ``k``, ``density_radius``, ``min_density_offset``,
            ``grasp_depth``).
        near_camera: how many points closest to the camera are kept before the lowest.
        up: (3,) world up.
        pca: a precomputed :func:`local_pca` of ``points`` with ``cfg.k``.
    """
    from scipy.spatial import cKDTree

    cfg = cfg if cfg is not None else PCACfg()
    p = check_points(points, cfg.k)
    vp = np.asarray(view_point, np.float64).reshape(3)
    u = np.asarray(up, np.float64).reshape(3)
    u = u / np.linalg.norm(u)
    lp = pca if pca is not None else local_pca(p, cfg.k)
    sharp = np.flatnonzero(lp.sigma > cfg.threshold)
    from_sharp = len(sharp) > 0
    if not from_sharp:
        sharp = np.argsort(-lp.sigma, kind="stable")[:near_camera]
    dcam = np.linalg.norm(p[sharp] - vp, axis=1)
    near = sharp[np.argsort(dcam, kind="stable")[:near_camera]]
    i = int(near[np.argmin(p[near] @ u)])
    (n,), _ = lp.axes([i])
    if n @ (vp - p[i]) < 0:
        n = -n
    nb = cKDTree(p).query_ball_point(p[i], cfg.density_radius)
    d = p[nb].mean(axis=0) - p[i]
    use_d = bool(np.linalg.norm(d) >= cfg.min_density_offset)
    z = d / np.linalg.norm(d) if use_d else -n
    y = u - (u @ z) * z
    if np.linalg.norm(y) < 1e-6:  # approach along up: any horizontal y
        y = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
    y = y / np.linalg.norm(y)
    x = np.cross(y, z)
    pose = GraspPose(position=p[i] + cfg.grasp_depth * z, rotation=np.stack([x, y, z], axis=1))
    return HangingGrasp(pose=pose, point_index=i, approach_from_density=use_d,
                        from_sharp=from_sharp, sigma=lp.sigma)


__all__ = [
    "RANKS",
    "THESIS_THRESHOLDS",
    "HangingGrasp",
    "LocalPCA",
    "PCACfg",
    "PCAGrasp",
    "check_points",
    "estimate_hanging_grasp",
    "estimate_grasps",
    "local_pca",
    "sharp_candidates",
    "symmetric_eigenvalues",
]
