"""On-disk format of one simulated cloth sample (HDF5, versioned, readable without graspsmith).

One file per sample, ``sample_XXXXXX.h5``, written atomically. Layout (format version 1)::

    /                       attrs: format = "graspsmith.cloth_sample", format_version = 1,
                                   cloth_type, state_kind ("crumpled" | "hanging"),
                                   sample_index, seed, engine (e.g. "blender 5.0.1"),
                                   graspsmith_version, info_json (JSON of the sim's info:
                                   physics, picked vertex, lift height, timings, ...)
    /mesh/vertices          (V, 3) float64  simulated vertices, world frame, z up, table z=0 [m]
    /mesh/rest_vertices     (V, 3) float64  flat rest shape (z = 0) [m]
    /mesh/faces             (F, 3) int64    triangles (indices into the vertex arrays)
    /mesh                   attrs: flat_area [m^2]
    /clusters/<name>        (k,) int64      key-cluster vertex ids (C1..C4 towel, C5..C10 T-shirt)
    /point_cloud/points     (N, 3) float64  depth-camera points, world frame [m]
    /point_cloud/depth      (N,) float64    z-depth in the camera frame [m]
    /point_cloud/face_index (N,) int64      triangle hit by each pixel ray
    /point_cloud/vertex_index (N,) int64    nearest vertex of that triangle
    /point_cloud/pixels     (N, 2) int64    (u, v) pixel of each point
    /point_cloud/K          (3, 3) float64  intrinsics [px]
    /point_cloud/T_world_camera (4, 4) float64  camera pose (OpenCV frame: x right, y down, z forward)
    /point_cloud            attrs: camera_json (all camera settings incl. depth_noise_std)
    /sim_params             attrs: one attr per physics setting, plus params_json
    /scores                 Algorithm 1 cluster scores (graspsmith.cloth.scoring.score_clusters),
                            one subgroup per ray-orientation mode ("face", "up"), each with
                            attrs w, degenerate and datasets raw/<C>, score/<C>, vertex_hits/<C>.
                            attrs: available (bool); when False, ``reason`` says why (the
                            scoring module is absent) and there are no subgroups.

Integrity: the SHA-256 of the finished file is written to ``sample_XXXXXX.h5.sha256``
(``sha256sum`` format) before the file is renamed into place; :func:`read_sample` checks it
before HDF5 opens the file (``sha256sum -c`` does the same without graspsmith).

Read with :func:`read_sample` or plain ``h5py``.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from graspsmith import __version__
from graspsmith.cloth.camera import DepthCamera, PointCloud
from graspsmith.cloth.types import ClothAsset, ClothState
from graspsmith.data.atomic import atomic_path
from graspsmith.data.integrity import sha256_file, verify_checksum_file, write_checksum_file
from graspsmith.data.manifest import verify_file
from graspsmith.errors import StoreError

if TYPE_CHECKING:  # scoring is optional at run time (see compute_scores)
    from graspsmith.cloth.scoring import NormalMode

FORMAT_NAME = "graspsmith.cloth_sample"
FORMAT_VERSION = 1
#: The scoring modes stored in ``/scores``.
SCORE_MODES: tuple[NormalMode, ...] = ("face", "up")


@dataclass(frozen=True)
class ClothSample:
    """One sample read back from disk.

    Attributes:
        state: the simulated state (asset rebuilt from the file; ``info`` from ``info_json``).
        point_cloud: what the depth camera saw.
        seed: the sample's own seed.
        sample_index: index in its batch.
        engine: engine name and version.
        state_kind: ``"crumpled"`` or ``"hanging"``.
        scores: mode -> {"raw": {C: float}, "score": {C: float}, "vertex_hits": {C: (k,) int},
            "w": float, "degenerate": bool}; empty when scoring was unavailable.
        format_version: the file's format version.
    """

    state: ClothState
    point_cloud: PointCloud
    seed: int
    sample_index: int
    engine: str
    state_kind: str
    scores: dict
    format_version: int


def compute_scores(state: ClothState) -> dict | None:
    """Algorithm 1 scores of ``state`` per mode in :data:`SCORE_MODES`, or None when
    :mod:`graspsmith.cloth.scoring` is absent (any error inside it propagates)."""
    try:
        from graspsmith.cloth import scoring
    except ModuleNotFoundError as exc:
        if exc.name in ("graspsmith.cloth.scoring",):
            return None
        raise
    out = {}
    for mode in SCORE_MODES:
        r = scoring.score_clusters(state.vertices, state.asset.faces, state.asset.clusters,
                                   normal_mode=mode)
        d = dataclasses.asdict(r) if dataclasses.is_dataclass(r) else dict(r)
        out[mode] = {
            "raw": {k: float(v) for k, v in d["raw"].items()},
            "score": {k: float(v) for k, v in d["score"].items()},
            "vertex_hits": {k: np.asarray(v, np.int64) for k, v in d["vertex_hits"].items()},
            "w": float(d.get("w", 1.0)),
            "degenerate": bool(d.get("degenerate", False)),
        }
    return out


def write_sample(path: str | Path, state: ClothState, point_cloud: PointCloud, *, seed: int,
                 sample_index: int, scores: dict | None) -> Path:
    """Write one sample atomically (see the module docstring for the layout).

    Args:
        path: target ``.h5`` file.
        state: the simulated state; ``state.info`` must be JSON-able and hold ``engine``
            and ``state``.
        point_cloud: the depth-camera view of ``state``.
        seed: the sample's seed.
        sample_index: the index within its batch.
        scores: :func:`compute_scores` output, or None (scoring unavailable).
    Returns:
        The path written.
    """
    import h5py

    path = Path(path)
    info = dict(state.info)
    a = state.asset
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT_NAME
            f.attrs["format_version"] = FORMAT_VERSION
            f.attrs["cloth_type"] = a.cloth_type
            f.attrs["state_kind"] = str(info.get("state", "unknown"))
            f.attrs["sample_index"] = int(sample_index)
            f.attrs["seed"] = int(seed)
            f.attrs["engine"] = str(info.get("engine", "unknown"))
            f.attrs["graspsmith_version"] = __version__
            f.attrs["info_json"] = json.dumps(info, sort_keys=True, default=_json_default)
            m = f.create_group("mesh")
            m.create_dataset("vertices", data=np.asarray(state.vertices, np.float64))
            m.create_dataset("rest_vertices", data=np.asarray(a.rest_vertices, np.float64))
            m.create_dataset("faces", data=np.asarray(a.faces, np.int64))
            m.attrs["flat_area"] = float(a.flat_area)
            c = f.create_group("clusters")
            for k, ids in a.clusters.items():
                c.create_dataset(k, data=np.asarray(ids, np.int64))
            pc = f.create_group("point_cloud")
            pc.create_dataset("points", data=point_cloud.points.astype(np.float64))
            pc.create_dataset("depth", data=point_cloud.depth.astype(np.float64))
            pc.create_dataset("face_index", data=point_cloud.face_index.astype(np.int64))
            pc.create_dataset("vertex_index", data=point_cloud.vertex_index.astype(np.int64))
            pc.create_dataset("pixels", data=point_cloud.pixels.astype(np.int64))
            pc.create_dataset("K", data=point_cloud.camera.intrinsics())
            pc.create_dataset("T_world_camera", data=point_cloud.camera.T_world_camera())
            pc.attrs["camera_json"] = json.dumps(point_cloud.camera.to_dict(), sort_keys=True)
            sp = f.create_group("sim_params")
            for k, v in (info.get("physics") or {}).items():
                sp.attrs[k] = v
            sp.attrs["params_json"] = json.dumps(
                {k: info[k] for k in ("physics", "crumple_params") if k in info},
                sort_keys=True, default=_json_default,
            )
            sg = f.create_group("scores")
            if scores is None:
                sg.attrs["available"] = False
                sg.attrs["reason"] = "graspsmith.cloth.scoring is not installed"
            else:
                sg.attrs["available"] = True
                sg.attrs["source"] = "graspsmith.cloth.scoring.score_clusters"
                for mode, d in scores.items():
                    g = sg.create_group(mode)
                    g.attrs["w"] = float(d["w"])
                    g.attrs["degenerate"] = bool(d["degenerate"])
                    for key in ("raw", "score", "vertex_hits"):
                        sub = g.create_group(key)
                        for cname, val in d[key].items():
                            sub.create_dataset(cname, data=np.asarray(val))
        write_checksum_file(path, sha256_file(tmp))  # recorded before the file is published
    return path


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.integer, np.floating, np.bool_)):
        return o.item()
    return str(o)


def _natural(d: dict) -> dict:
    """Cluster-keyed dict in numeric order (C5, ..., C9, C10), not HDF5's alphabetical one."""
    return dict(sorted(d.items(), key=lambda kv: (len(kv[0]), kv[0])))


def verify_sample(path: str | Path, *, required: bool = False) -> bool:
    """Check a sample file against its ``.sha256`` checksum file and, inside a ``cloth
    simulate`` directory, its ``MANIFEST.sha256`` (without opening it as HDF5).

    Returns:
        True when verified; False when there is no checksum file and ``required`` is False.
    Raises:
        StoreError: the file is missing; IntegrityError: it is damaged, its checksum file
            is damaged, or there is none while ``required``.
    """
    path = Path(path)
    if not path.is_file():
        raise StoreError(f"{path}: no such sample file")
    in_root = verify_file(path, required=False)
    return verify_checksum_file(path, required=required) or in_root


def read_sample(path: str | Path, *, require_checksum: bool = False) -> ClothSample:
    """Read a sample file, after checking it against its checksum file.

    Args:
        path: the ``.h5`` file.
        require_checksum: refuse a file without a ``.sha256`` checksum file (else such a
            file is read with HDF5's own checks only).
    Raises:
        StoreError: the file is missing, damaged (:class:`~graspsmith.errors.IntegrityError`),
            not HDF5, truncated, of another format or a newer version, or lacks a required
            entry (the message names the file).
    """
    import h5py

    path = Path(path)
    verify_sample(path, required=require_checksum)
    try:
        with h5py.File(path, "r") as f:
            fmt = f.attrs.get("format")
            if fmt != FORMAT_NAME:
                raise StoreError(f"{path}: not a graspsmith cloth sample (format attr {fmt!r})")
            ver = int(f.attrs["format_version"])
            if ver > FORMAT_VERSION:
                raise StoreError(f"{path}: format version {ver} is newer than supported {FORMAT_VERSION}")
            clusters = {k: np.asarray(f["clusters"][k][()], np.int64) for k in f["clusters"]}
            # keep C1..C10 in numeric order
            clusters = _natural(clusters)
            asset = ClothAsset(
                cloth_type=str(f.attrs["cloth_type"]),
                rest_vertices=f["mesh/rest_vertices"][()], faces=f["mesh/faces"][()],
                clusters=clusters, flat_area=float(f["mesh"].attrs["flat_area"]),
            )
            info = json.loads(f.attrs["info_json"])
            state = ClothState(asset=asset, vertices=f["mesh/vertices"][()], info=info)
            pcg = f["point_cloud"]
            cam_json = json.loads(pcg.attrs["camera_json"])
            cam_kw: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in cam_json.items()}
            cam = DepthCamera(**cam_kw)
            pc = PointCloud(
                points=pcg["points"][()], face_index=pcg["face_index"][()],
                vertex_index=pcg["vertex_index"][()], pixels=pcg["pixels"][()],
                depth=pcg["depth"][()], camera=cam,
            )
            scores: dict = {}
            sg = f["scores"]
            if bool(sg.attrs.get("available", False)):
                for mode in sg:
                    g = sg[mode]
                    scores[mode] = {
                        "raw": _natural({k: float(g["raw"][k][()]) for k in g["raw"]}),
                        "score": _natural({k: float(g["score"][k][()]) for k in g["score"]}),
                        "vertex_hits": _natural({k: g["vertex_hits"][k][()] for k in g["vertex_hits"]}),
                        "w": float(g.attrs["w"]), "degenerate": bool(g.attrs["degenerate"]),
                    }
            return ClothSample(
                state=state, point_cloud=pc, seed=int(f.attrs["seed"]),
                sample_index=int(f.attrs["sample_index"]), engine=str(f.attrs["engine"]),
                state_kind=str(f.attrs["state_kind"]), scores=scores, format_version=ver,
            )
    except StoreError:
        raise
    except FileNotFoundError as exc:
        raise StoreError(f"{path}: no such sample file") from exc
    except (OSError, RuntimeError, KeyError, ValueError, TypeError, AttributeError,
            json.JSONDecodeError) as exc:  # h5py raises RuntimeError for damaged metadata
        raise StoreError(f"{path}: corrupted or incomplete cloth sample ({type(exc).__name__}: "
                         f"{' '.join(str(exc).split())[:200]})") from exc


#: Samples shipped with the package (``<name>.h5`` + its ``.sha256``), e.g. ``towel``.
BUNDLED_DIR = Path(__file__).resolve().parent / "samples"


def resolve_sample(name_or_path: str | Path) -> Path:
    """A sample file: ``name_or_path`` if it is a file, else the bundled sample of that name
    (:data:`BUNDLED_DIR`).

    Raises:
        StoreError: neither (the message lists the bundled names).
    """
    p = Path(name_or_path)
    if p.is_file():
        return p
    b = BUNDLED_DIR / f"{name_or_path}.h5"
    if b.is_file():
        return b
    have = ", ".join(sorted(x.stem for x in BUNDLED_DIR.glob("*.h5"))) or "none"
    raise StoreError(f"{str(p)!r}: no such sample file, nor a bundled sample (bundled: {have})")


__all__ = ["BUNDLED_DIR", "FORMAT_NAME", "FORMAT_VERSION", "SCORE_MODES", "ClothSample",
           "compute_scores", "read_sample", "resolve_sample", "verify_sample", "write_sample"]
