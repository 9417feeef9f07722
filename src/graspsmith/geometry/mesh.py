"""Triangle-mesh loading, validation, repair and simplification.

Every function works on :class:`trimesh.Trimesh` in the mesh's own frame and units (the
bundled objects are in metres). Broken input is refused with
:class:`graspsmith.errors.MeshError`, whose message names the file and the defect; a
missing file raises :class:`graspsmith.errors.AssetNotFoundError`.

Repair is deliberately conservative: it merges duplicate vertices, drops degenerate and
duplicate faces and unreferenced vertices, makes the winding consistent and outward, and
fills small holes. A mesh that stays open is still accepted; the caller learns it from
:attr:`RepairedMesh.watertight` and must use a sign method that tolerates holes (the
signed-distance module switches to the generalized winding number).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from graspsmith.errors import AssetNotFoundError, ConfigError, DependencyMissingError, MeshError

_log = logging.getLogger(__name__)

#: File extensions that :func:`load_mesh_file` accepts (lower case, with the dot).
MESH_EXTENSIONS: tuple[str, ...] = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")

#: Faces whose area is below ``DEGENERATE_AREA_REL * bbox_diagonal**2`` count as degenerate.
DEGENERATE_AREA_REL = 1e-14
#: A mesh whose total area is below ``MIN_AREA_REL * bbox_diagonal**2`` has "zero area".
MIN_AREA_REL = 1e-10


@dataclass(frozen=True)
class RepairedMesh:
    """A validated mesh and what repair did to it.

    Attributes:
        mesh: the repaired mesh, same frame and units as the input.
        watertight: True if every edge is shared by exactly two consistently wound faces.
        merged_vertices: vertices removed by merging duplicates.
        removed_faces: degenerate, duplicate or dangling-fin faces removed.
        filled_faces: faces added to close holes.
        winding_fixed: True if the winding/normal direction had to be changed.
    """

    mesh: trimesh.Trimesh
    watertight: bool
    merged_vertices: int
    removed_faces: int
    filled_faces: int
    winding_fixed: bool


def load_mesh_file(path: str | Path) -> trimesh.Trimesh:
    """Read one mesh file (OBJ/STL/PLY/GLB/GLTF/OFF) without any processing.

    A multi-part file (a GLB scene, an OBJ with groups) is concatenated into one mesh in the
    file's root frame.

    Args:
        path: mesh file.

    Returns:
        The raw mesh, vertices (V, 3) float in the file's units.

    Raises:
        AssetNotFoundError: the file does not exist.
        MeshError: the file cannot be parsed, holds no triangles, or fails
            :func:`validate_mesh`.
    """
    p = Path(path)
    if not p.is_file():
        raise AssetNotFoundError(f"mesh file not found: {str(p)!r}")
    if p.suffix.lower() not in MESH_EXTENSIONS:
        raise MeshError(
            f"{str(p)!r}: unsupported mesh file type {p.suffix!r} (expected one of {MESH_EXTENSIONS})"
        )
    try:
        loaded = trimesh.load(str(p), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for malformed files
        raise MeshError(f"{str(p)!r}: unreadable mesh file ({type(exc).__name__}: {exc})") from exc
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshError(f"{str(p)!r}: not a triangle mesh (got {type(loaded).__name__})")
    validate_mesh(loaded, source=str(p))
    return loaded


def validate_mesh(mesh: trimesh.Trimesh, source: str = "<mesh>") -> None:
    """Refuse meshes that cannot be repaired.

    Args:
        mesh: vertices (V, 3) float, faces (F, 3) int.
        source: file name or object id, used in the error message.

    Raises:
        MeshError: empty mesh, NaN/inf vertices, faces out of range, zero area.
    """
    v = np.asarray(mesh.vertices)
    f = np.asarray(mesh.faces)
    if f.size == 0 or v.size == 0:
        raise MeshError(
            f"{source!r}: empty mesh ({len(v)} vertices, {len(f)} faces); "
            "the file is empty or not a mesh file"
        )
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise MeshError(
            f"{source!r}: expected (V, 3) vertices and (F, 3) faces, got {v.shape}, {f.shape}"
        )
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        raise MeshError(
            f"{source!r}: {int(bad.sum())} vertices are NaN or inf (first at index {int(np.argmax(bad))})"
        )
    if f.min() < 0 or f.max() >= len(v):
        raise MeshError(
            f"{source!r}: face indices out of range [{int(f.min())}, {int(f.max())}] for {len(v)} vertices"
        )
    diag = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    area = float(trimesh.triangles.area(v[f]).sum())
    if diag <= 0.0 or area <= MIN_AREA_REL * diag**2:
        raise MeshError(
            f"{source!r}: zero surface area (area {area:.3g}, bbox diagonal {diag:.3g})"
        )


def repair_mesh(mesh: trimesh.Trimesh, source: str = "<mesh>") -> RepairedMesh:
    """Validate, then repair what can be repaired.

    Steps: merge duplicate vertices, drop degenerate and duplicate faces, dangling sliver
    "fins" (two boundary edges, third edge non-manifold) and unreferenced vertices, fix winding and make normals point outward, fill small holes (trimesh's hole
    filler). The input is not modified.

    Args:
        mesh: input mesh (any units; the frame is kept).
        source: file name or object id for messages.

    Returns:
        :class:`RepairedMesh`.

    Raises:
        MeshError: the mesh fails :func:`validate_mesh`, or nothing is left after repair,
            or a closed mesh has zero volume.
    """
    validate_mesh(mesh, source)
    m = trimesh.Trimesh(
        vertices=np.asarray(mesh.vertices, dtype=np.float64).copy(),
        faces=np.asarray(mesh.faces, dtype=np.int64).copy(),
        process=False,
    )
    n_v0, n_f0 = len(m.vertices), len(m.faces)
    m.merge_vertices()
    merged = n_v0 - len(m.vertices)

    diag = float(np.linalg.norm(m.extents))
    keep = m.area_faces > DEGENERATE_AREA_REL * diag**2
    keep &= m.nondegenerate_faces(height=1e-12 * diag)
    m.update_faces(keep)
    m.update_faces(m.unique_faces())
    _remove_dangling_fins(m)
    m.remove_unreferenced_vertices()
    removed = n_f0 - len(m.faces)
    if len(m.faces) == 0:
        raise MeshError(f"{source!r}: every face is degenerate (zero area)")

    filled = 0
    if not m.is_watertight:
        n_before = len(m.faces)
        trimesh.repair.fill_holes(m)
        filled = len(m.faces) - n_before

    normals_before = m.face_normals.copy()
    with np.errstate(invalid="ignore", divide="ignore"):  # flat bodies: volume 0 inside trimesh
        trimesh.repair.fix_normals(m, multibody=True)
    winding_fixed = bool(
        len(normals_before) == len(m.face_normals)
        and (np.einsum("ij,ij->i", normals_before, m.face_normals) < 0).any()
    )
    watertight = bool(m.is_watertight and m.is_winding_consistent)
    if watertight:
        tri = m.triangles
        volume = float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0)
        if abs(volume) <= MIN_AREA_REL * diag**3:
            raise MeshError(f"{source!r}: zero volume (closed mesh with volume {volume:.3g})")
    if not watertight:
        _log.info(
            "%s: mesh stays open after repair (%d boundary edges); using winding-number sign",
            source,
            int(len(trimesh.grouping.group_rows(m.edges_sorted, require_count=1))),
        )
    return RepairedMesh(
        mesh=m,
        watertight=watertight,
        merged_vertices=int(merged),
        removed_faces=int(removed),
        filled_faces=int(filled),
        winding_fixed=winding_fixed,
    )


def _remove_dangling_fins(m: trimesh.Trimesh, max_iter: int = 10) -> int:
    """Drop "fins": faces with two boundary edges whose third edge is non-manifold (shared by
    more than two faces). Decimated scans (20 of the 78 YCB meshes) carry such sliver faces
    next to a collapsed vertex; removing them closes the mesh. Returns faces removed."""
    removed = 0
    for _ in range(max_iter):
        _, inv, cnt = np.unique(m.edges_sorted, axis=0, return_inverse=True, return_counts=True)
        c = cnt[np.asarray(inv).reshape(-1)].reshape(-1, 3)  # per face: use count of each edge
        fin = ((c == 1).sum(axis=1) >= 2) & (c > 2).any(axis=1)
        if not fin.any():
            break
        m.update_faces(~fin)
        removed += int(fin.sum())
    return removed


def simplify_mesh(mesh: trimesh.Trimesh, target_faces: int) -> trimesh.Trimesh:
    """Quadric decimation to about ``target_faces`` faces (``fast-simplification``).

    Args:
        mesh: input mesh; returned unchanged if it already has ``<= target_faces`` faces.
        target_faces: wanted face count (> 0). The result may differ by a few faces.

    Returns:
        A new mesh in the same frame and units.

    Raises:
        ConfigError: ``target_faces`` < 4.
        DependencyMissingError: ``fast-simplification`` is not installed.
    """
    if target_faces < 4:
        raise ConfigError(f"target_faces must be >= 4, got {target_faces}")
    if len(mesh.faces) <= target_faces:
        return mesh
    try:
        import fast_simplification
    except ImportError as exc:
        raise DependencyMissingError(
            "mesh simplification needs 'fast-simplification' (pip install fast-simplification)"
        ) from exc
    welded = trimesh.Trimesh(np.asarray(mesh.vertices), np.asarray(mesh.faces), process=False)
    welded.merge_vertices()  # a triangle soup (e.g. STL) cannot be decimated
    ratio = 1.0 - target_faces / len(welded.faces)
    v, f = fast_simplification.simplify(
        np.asarray(welded.vertices, np.float32),
        np.asarray(welded.faces, np.int32),
        target_reduction=ratio,
    )
    return trimesh.Trimesh(
        vertices=np.asarray(v, np.float64), faces=np.asarray(f, np.int64), process=False
    )


__all__ = [
    "MESH_EXTENSIONS",
    "RepairedMesh",
    "load_mesh_file",
    "repair_mesh",
    "simplify_mesh",
    "validate_mesh",
]
