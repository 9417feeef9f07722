"""The object's collision shape for MuJoCo: convex pieces (CoACD), cached per mesh and scale.

MuJoCo collides every mesh geom as its convex hull, so a non-convex object needs a convex
decomposition. A mesh whose convex hull adds less than ``convex_tolerance`` of its volume is
used as its own hull (one piece). Otherwise CoACD (``coacd`` on PyPI) decomposes it; the
pieces are cached on disk under a key of the mesh content, the scale and the threshold, and
their deviation from the mesh is measured and reported.

Processes that need the same decomposition at once (the units of one object in a
``rigid dataset`` run, one per hand) take an exclusive ``flock`` on ``<key>.lock`` in the
cache: the first decomposes, the others wait and then read its result, so a slow CoACD
run (minutes on some scanned objects) is paid once, not once per worker.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from graspsmith.errors import DependencyMissingError, MeshError

log = logging.getLogger(__name__)

#: Version of the cache layout (bump to invalidate old decompositions).
CACHE_VERSION = 1


@dataclass(frozen=True)
class ConvexDecomposition:
    """Convex pieces of an object, object frame [m].

    Attributes:
        pieces: ((V_k, 3) float vertices, (F_k, 3) int faces) per piece.
        method: ``hull`` (the mesh is convex enough) or ``coacd``.
        deviation_mean_mm: mean one-sided distance [mm] between the collision surface and
            the mesh surface (where the pieces stick out of the mesh or fall short of it).
        deviation_max_mm: the largest such distance [mm].
        volume_ratio: summed piece volume / mesh volume.
    """

    pieces: tuple[tuple[np.ndarray, np.ndarray], ...]
    method: str
    deviation_mean_mm: float
    deviation_max_mm: float
    volume_ratio: float

    def summary(self) -> dict:
        return {
            "method": self.method,
            "pieces": len(self.pieces),
            "deviation_mean_mm": round(self.deviation_mean_mm, 4),
            "deviation_max_mm": round(self.deviation_max_mm, 4),
            "volume_ratio": round(self.volume_ratio, 4),
        }


def default_cache_dir() -> Path:
    """``$GRASPSMITH_CACHE/convex`` or ``~/.cache/graspsmith/convex``."""
    root = os.environ.get("GRASPSMITH_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "graspsmith")
    return Path(root) / "convex"


def _key(mesh: trimesh.Trimesh, threshold: float, tolerance: float) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    h.update(json.dumps([CACHE_VERSION, threshold, tolerance]).encode())
    return h.hexdigest()[:32]


def _deviation(mesh: trimesh.Trimesh, pieces, n: int = 6000) -> tuple[float, float]:
    """Mean and max deviation [mm] of the collision shape from the mesh.

    Two one-sided distances over surface samples: samples of the pieces that lie outside
    the mesh (the collision shape sticks out; cut faces between pieces lie inside the mesh
    and do not count) and samples of the mesh that lie outside every piece (it falls
    short). Returned over both sets together: the mean over all samples of both surfaces
    (0 where a sample is not outside the other shape) and the maximum.
    """
    import point_cloud_utils as pcu

    hulls = [trimesh.Trimesh(v, f, process=False).convex_hull for v, f in pieces]
    union = trimesh.util.concatenate(hulls)
    pts, _ = trimesh.sample.sample_surface(union, n, seed=0)
    v = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    f = np.ascontiguousarray(mesh.faces, dtype=np.int32)
    sd, _, _ = pcu.signed_distance_to_mesh(np.ascontiguousarray(pts, dtype=np.float64), v, f)
    out = np.maximum(np.asarray(sd, dtype=np.float64), 0.0)
    mpts, _ = trimesh.sample.sample_surface(mesh, n, seed=1)
    short = np.full(len(mpts), np.inf)
    for h in hulls:
        nrm = np.asarray(h.face_normals)
        off = np.einsum("fi,fi->f", nrm, h.vertices[h.faces[:, 0]])
        short = np.minimum(short, (mpts @ nrm.T - off).max(axis=1))  # >0: outside this piece
    short = np.maximum(short, 0.0)
    both = np.concatenate([out, short])
    return float(both.mean() * 1e3), float(both.max() * 1e3)


def convex_decomposition(mesh: trimesh.Trimesh, threshold: float = 0.03,
                         convex_tolerance: float = 0.01,
                         cache_dir: str | os.PathLike | None = None) -> ConvexDecomposition:
    """Convex pieces of ``mesh`` (object frame, already scaled), cached on disk.

    Args:
        mesh: the object mesh [m].
        threshold: CoACD concavity threshold.
        convex_tolerance: hull volume excess below which the hull itself is used.
        cache_dir: cache folder (default :func:`default_cache_dir`).
    Raises:
        DependencyMissingError: CoACD is needed and not installed.
        MeshError: the decomposition failed or returned no piece.
    """
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    key = _key(mesh, threshold, convex_tolerance)
    path = cache / f"{key}.npz"
    cached = _load(path)
    if cached is not None:
        return cached
    with _key_lock(cache / f"{key}.lock"):
        cached = _load(path)  # another process may have made it while this one waited
        if cached is not None:
            return cached
        out = _decompose(mesh, threshold, convex_tolerance)
        _store(path, out)
    return out


def _load(path: Path) -> ConvexDecomposition | None:
    """The cached decomposition at ``path``; None when absent or unreadable."""
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            n = int(z["n"])
            pieces = tuple((z[f"v{k}"], z[f"f{k}"]) for k in range(n))
            info = json.loads(str(z["info"]))
        return ConvexDecomposition(pieces, info["method"], info["deviation_mean_mm"],
                                   info["deviation_max_mm"], info["volume_ratio"])
    except Exception as exc:  # a damaged cache entry is recomputed
        log.warning("convex cache %s unreadable (%s); recomputing", path, exc)
        return None


@contextlib.contextmanager
def _key_lock(path: Path) -> Iterator[None]:
    """Exclusive ``flock`` on ``path`` (created) for one cache key, across processes.

    Where the cache folder cannot be written (read-only) or the platform has no ``fcntl``,
    the decomposition runs unlocked: concurrent processes then only repeat the work.
    """
    try:
        import fcntl

        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except (ImportError, OSError) as exc:
        log.debug("convex cache lock %s unavailable (%s); decomposing unlocked", path, exc)
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock


def _decompose(mesh: trimesh.Trimesh, threshold: float, convex_tolerance: float) -> ConvexDecomposition:
    """The uncached decomposition (see :func:`convex_decomposition`)."""
    hull = mesh.convex_hull
    vol = float(abs(mesh.volume)) if mesh.is_volume else float(hull.volume)
    pieces: tuple[tuple[np.ndarray, np.ndarray], ...]
    if hull.volume <= vol * (1.0 + convex_tolerance):
        pieces = ((np.asarray(hull.vertices, dtype=np.float64), np.asarray(hull.faces, dtype=np.int64)),)
        method = "hull"
    else:
        try:
            import coacd
        except ImportError as exc:
            raise DependencyMissingError(
                "a non-convex object needs a convex decomposition: pip install coacd==1.0.14") from exc
        coacd.set_log_level("error")
        try:
            parts = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices, dtype=np.float64),
                                               np.asarray(mesh.faces, dtype=np.int64)),
                                    threshold=threshold, seed=0)
        except Exception as exc:
            raise MeshError(f"CoACD cannot decompose the object mesh: {exc}") from exc
        pieces = tuple((np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64))
                       for v, f in parts if len(f) >= 4)
        if not pieces:
            raise MeshError("CoACD returned no convex piece for the object mesh")
        method = "coacd"
    dmean, dmax = _deviation(mesh, pieces)
    vsum = sum(trimesh.Trimesh(v, f, process=False).convex_hull.volume for v, f in pieces)
    return ConvexDecomposition(pieces, method, dmean, dmax, float(vsum / max(vol, 1e-18)))


def _store(path: Path, dec: ConvexDecomposition) -> None:
    from graspsmith.data.atomic import atomic_path

    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {"n": np.asarray(len(dec.pieces))}
    for k, (v, f) in enumerate(dec.pieces):
        arrays[f"v{k}"], arrays[f"f{k}"] = v, f
    arrays["info"] = np.asarray(json.dumps(dec.summary()))
    try:
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
    except OSError as exc:  # a read-only cache only costs time
        log.warning("cannot cache the convex decomposition at %s: %s", path, exc)


__all__ = ["ConvexDecomposition", "convex_decomposition", "default_cache_dir"]
