"""Held-out cloth states from an independent Blender crumple, written as project samples.

    python benchmarks/cloth_independent_crumple.py --n 100 --seed 7001 --out runs/indep_towel
    graspsmith cloth evaluate --method pca --data runs/indep_towel --out runs/eval_indep_pca

The project's own crumple (``graspsmith.cloth.simulate``) lifts one vertex of the flat cloth
to 0.5-1.0 m, holds it, lets go and lets the cloth settle. This script shares none of that
code or procedure: it drives ``bpy`` directly with its own scene, its own procedure, its own
material ranges and its own seeds, so a model trained on the project's states meets cloth
it has never seen from a process it has never seen. Only the *result* goes through the
project: each settled mesh is observed by the project's depth camera
(:func:`graspsmith.cloth.camera.render_point_cloud`, the default camera of ``cloth simulate``),
scored (:func:`graspsmith.cloth.sample_format.compute_scores`) and written by
:func:`graspsmith.cloth.sample_format.write_sample`, so ``cloth evaluate`` reads it like
any other sample.

Procedure **fold, tilt, drop** (per sample, all draws from the sample's own generator):

1. the flat cloth of the project's asset (:func:`graspsmith.cloth.assets.make_cloth`: the
   same mesh, vertex order and key clusters) turned by a uniform yaw;
2. 0, 1 or 2 **folds** (probabilities 0.3 / 0.35 / 0.35), each along a random line (random
   direction, offset from the centroid up to 0.45 x the cloth's half width along its
   normal), the part beyond the line wrapped around a horizontal cylinder (radius
   12-30 mm) and laid back over the rest (:func:`fold_over`; every layer is bent
   isometrically around its own radius, so layers keep their gap and do not intersect; a
   line that would strain an edge beyond :data:`FOLD_STRAIN`, as a second fold across the
   first one's crease can, is drawn again); a sheet left unfolded is **corrugated**
   instead (:func:`corrugate`: an isometric wave, slope up to 0.6-1.3 rad, wavelength
   15-40 cm), so that it collapses on landing rather than tipping over flat;
3. a **tilt** of 45-88 degrees about a random horizontal axis through the centroid;
4. a **drop** from rest with the lowest vertex 5-50 cm above a table (a 4 m x 4 m x 5 cm
   collision slab, top face at z = 0, collision thickness 6 mm), then the cloth settles
   (after 1 s, once its 95th-percentile vertex speed stays under 1.5 cm/s for two checks
   0.1 s apart; at most 5 s);
5. the settled cloth is shifted horizontally so that its centroid lies at the origin, under
   the camera (the table is flat and unbounded for the cloth, so this is the same state).

Material per sample, drawn from ranges of its own (Blender cloth units, per-vertex mass
[kg]): mass 0.15-0.6, tension 8-40, compression = tension x 0.6-1.0, shear 2-15, bending
0.01-0.8, friction 2-8; 30 frames per second, 10 substeps. The material is stored under
``info["physics"]`` with the fields the evaluator's lift-and-stretch reads, so the grasp
trial uses the cloth's own material.

A sample that diverges (non-finite, an edge over 3x its rest length, a vertex beyond 5 m)
or falls through the table is recorded in ``sample_XXXXXX.failed.json`` and never retried.
Output directory: ``run.json`` (fingerprint of every setting; another setting in the same
directory is refused), ``sample_XXXXXX.h5`` + ``.sha256`` (the project's format, atomic),
``*.failed.json``. A rerun skips finished and failed samples; a damaged sample file is
removed and made again (the same seed gives the same draws).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

#: What ``run.json`` calls this directory's producer.
RUN_KIND = "cloth.independent_crumple"
#: Mixed into each sample's seed so that no seed of this script meets a ``cloth simulate`` one.
_SEED_TAG = 0x1D5C


@dataclass(frozen=True)
class CrumpleCfg:
    """Settings of the fold-tilt-drop procedure (module docstring); all are fingerprinted.

    Attributes:
        cloth_type: the project's cloth type (its asset gives the mesh and key clusters).
        resolution: vertices along a 0.7 m side (the project's default 30).
        seed: batch seed (>= 0).
        fold_probs: probabilities of 0, 1, 2 folds.
        fold_radius: (lo, hi) cylinder radius of a fold [m].
        fold_offset: largest fold-line offset from the centroid, as a fraction of the half width.
        wave_amplitude: (lo, hi) largest slope of the wave of an unfolded sheet [rad].
        wave_length: (lo, hi) its wavelength [m].
        tilt_deg: (lo, hi) tilt before the drop [deg].
        drop_height: (lo, hi) height of the lowest vertex at the drop [m].
        mass, tension, compression_ratio, shear, bending, friction: (lo, hi) material ranges.
        fps: frames per simulated second.
        quality: Blender cloth substeps per frame.
        max_time: longest simulated time [s].
        settle_speed: settled when the 95th-percentile vertex speed stays below this [m/s].
        depth_noise_std: depth noise of the project's camera [m] (``cloth simulate``: 0.002).
    """

    cloth_type: str = "towel"
    resolution: int = 30
    seed: int = 7001
    fold_probs: tuple[float, float, float] = (0.3, 0.35, 0.35)
    fold_radius: tuple[float, float] = (0.012, 0.03)
    fold_offset: float = 0.45
    wave_amplitude: tuple[float, float] = (0.6, 1.3)
    wave_length: tuple[float, float] = (0.15, 0.4)
    tilt_deg: tuple[float, float] = (45.0, 88.0)
    drop_height: tuple[float, float] = (0.05, 0.5)
    mass: tuple[float, float] = (0.15, 0.6)
    tension: tuple[float, float] = (8.0, 40.0)
    compression_ratio: tuple[float, float] = (0.6, 1.0)
    shear: tuple[float, float] = (2.0, 15.0)
    bending: tuple[float, float] = (0.01, 0.8)
    friction: tuple[float, float] = (2.0, 8.0)
    fps: int = 30
    quality: int = 10
    max_time: float = 5.0
    settle_speed: float = 0.015
    depth_noise_std: float = 0.002

    def __post_init__(self) -> None:
        from graspsmith.cloth.types import CLOTH_TYPES
        from graspsmith.errors import ConfigError

        if self.cloth_type not in CLOTH_TYPES:
            raise ConfigError(f"cloth_type must be one of {CLOTH_TYPES}, got {self.cloth_type!r}")
        if int(self.seed) != self.seed or self.seed < 0:
            raise ConfigError(f"seed must be a non-negative integer, got {self.seed!r}")
        if abs(sum(self.fold_probs) - 1.0) > 1e-9 or min(self.fold_probs) < 0:
            raise ConfigError(f"fold_probs must be 3 probabilities summing to 1, got {self.fold_probs!r}")
        for name in ("fold_radius", "wave_amplitude", "wave_length", "tilt_deg", "drop_height", "mass", "tension",
                     "compression_ratio", "shear", "bending", "friction"):
            lo, hi = getattr(self, name)
            if not (0 < lo <= hi):
                raise ConfigError(f"{name} must be a range 0 < lo <= hi, got {(lo, hi)!r}")
        if not (self.max_time > 0.5 and self.settle_speed > 0 and self.fps >= 10 and self.quality >= 1):
            raise ConfigError(f"need max_time > 0.5 s, settle_speed > 0, fps >= 10, quality >= 1; got "
                              f"{self.max_time!r}, {self.settle_speed!r}, {self.fps!r}, {self.quality!r}")


def sample_seed(batch_seed: int, index: int) -> int:
    """This script's seed of sample ``index``: ``SeedSequence([tag, batch_seed, index])``."""
    return int(np.random.SeedSequence([_SEED_TAG, int(batch_seed), int(index)]).generate_state(1)[0])


def fold_over(v: np.ndarray, point: np.ndarray, normal: np.ndarray, radius: float) -> np.ndarray:
    """Fold a layered sheet over a horizontal line, isometrically per layer.

    The sheet lies on a base height ``z0 = min z`` with layers at heights ``h = z - z0``.
    Vertices with signed distance ``s = (p - point) . normal <= 0`` stay; the others are
    wrapped around the line: a layer at height ``h`` rolls on a cylinder of radius
    ``rho = radius + H - h`` (``H`` = the tallest layer) about an axis ``radius + H`` above the
    base, and beyond half a turn (``s > pi rho``) it lies flat, mirrored, at ``z_axis + rho``.
    Each layer is mapped isometrically; layer order reverses on the folded side and gaps
    are kept.

    Args:
        v: (V, 3) vertices [m].
        point: (2,) a point of the fold line (xy) [m].
        normal: (2,) unit horizontal normal of the line, pointing to the side that folds.
        radius: fold radius of the innermost layer [m] (> 0).
    Returns:
        (V, 3) folded vertices [m].
    """
    v = np.asarray(v, np.float64)
    n = np.asarray(normal, np.float64) / np.linalg.norm(normal)
    z0 = float(v[:, 2].min())
    h = v[:, 2] - z0
    H = float(h.max())
    s = (v[:, :2] - point) @ n  # (V,)
    rho = radius + H - h
    z_axis = z0 + radius + H
    theta = s / rho
    along = np.where(theta <= np.pi, rho * np.sin(np.minimum(theta, np.pi)), -(s - np.pi * rho))
    z = np.where(theta <= np.pi, z_axis - rho * np.cos(np.minimum(theta, np.pi)), z_axis + rho)
    out = v.copy()
    moved = s > 0
    out[moved, :2] = v[moved, :2] + ((along - s)[:, None] * n[None, :])[moved]
    out[moved, 2] = z[moved]
    return out


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` [rad] about unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


def corrugate(v: np.ndarray, direction: np.ndarray, amplitude: float, wavelength: float,
              phase: float, n_grid: int = 2048) -> np.ndarray:
    """Bend a flat sheet (z = 0) into a wave along ``direction``, isometrically.

    The sheet becomes a generalised cylinder: its cross-section along ``direction`` is the
    planar curve of arc length ``t`` whose tangent makes the angle
    ``phi(t) = amplitude sin(2 pi t / wavelength + phase)`` with the table, integrated
    numerically (trapezoid on ``n_grid`` steps), so every distance within the sheet is kept.

    Args:
        v: (V, 3) flat vertices (z = 0) [m].
        direction: (2,) horizontal direction of the wave.
        amplitude: largest slope angle [rad].
        wavelength: wave length along the sheet [m].
        phase: phase [rad].
    Returns:
        (V, 3) vertices [m].
    """
    u = np.asarray(direction, np.float64) / np.linalg.norm(direction)
    t = v[:, :2] @ u  # (V,) arc length along the wave
    grid = np.linspace(t.min(), t.max(), n_grid)
    phi = amplitude * np.sin(2 * np.pi * (grid - grid[0]) / wavelength + phase)
    dt = np.diff(grid)
    x = np.concatenate([[0.0], np.cumsum(0.5 * (np.cos(phi[1:]) + np.cos(phi[:-1])) * dt)]) + grid[0]
    z = np.concatenate([[0.0], np.cumsum(0.5 * (np.sin(phi[1:]) + np.sin(phi[:-1])) * dt)])
    out = v.copy()
    out[:, :2] += ((np.interp(t, grid, x) - t)[:, None] * u[None, :])
    out[:, 2] = np.interp(t, grid, z)
    return out


@dataclass(frozen=True)
class StartPose:
    """The drawn start of one sample (recorded in the sample's ``info``)."""

    vertices: np.ndarray
    physics: dict
    yaw: float
    folds: list
    wave: dict | None
    tilt_axis: list
    tilt_deg: float
    drop_height: float


#: Edge length / rest length a fold may leave (a second fold across the first one's crease
#: bends the crease's layers by different amounts; such a line is drawn again).
FOLD_STRAIN = (0.85, 1.12)
_FOLD_TRIES = 20


def _edges(faces: np.ndarray) -> np.ndarray:
    """(E, 2) unique undirected edges of triangles ``faces`` (F, 3)."""
    f = np.asarray(faces, np.int64)
    return np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)


def draw_start(rest: np.ndarray, faces: np.ndarray, cfg: CrumpleCfg,
               rng: np.random.Generator) -> StartPose:
    """Yaw, folds, tilt and drop height of one sample (module docstring), and its material.

    A fold whose line would strain an edge beyond :data:`FOLD_STRAIN` is drawn again (up to
    20 times, then that fold is left out; ``folds`` records the folds made).

    Args:
        rest: (V, 3) flat rest vertices (z = 0) [m].
        faces: (F, 3) triangles.
    """
    yaw = float(rng.uniform(0.0, 2.0 * np.pi))
    v = rest @ rotation(np.array([0.0, 0.0, 1.0]), yaw).T
    v[:, :2] -= v[:, :2].mean(axis=0)
    v[:, 2] = 0.0
    folds: list[dict] = []
    e = _edges(faces)
    rest_len = np.maximum(np.linalg.norm(rest[e[:, 0]] - rest[e[:, 1]], axis=1), 1e-9)
    for _ in range(int(rng.choice(3, p=cfg.fold_probs))):
        for _try in range(_FOLD_TRIES):
            ang = float(rng.uniform(0.0, 2.0 * np.pi))
            n = np.array([math.cos(ang), math.sin(ang)])
            c = v[:, :2].mean(axis=0)
            half = float(np.abs((v[:, :2] - c) @ n).max())
            off = float(rng.uniform(-cfg.fold_offset, cfg.fold_offset)) * half
            r = float(rng.uniform(*cfg.fold_radius))
            w = fold_over(v, c + off * n, n, r)
            ratio = np.linalg.norm(w[e[:, 0]] - w[e[:, 1]], axis=1) / rest_len
            if FOLD_STRAIN[0] <= ratio.min() and ratio.max() <= FOLD_STRAIN[1]:
                v = w
                folds.append({"normal": n.tolist(), "offset": off, "radius": r})
                break
    wave = None
    if not folds:  # an unfolded sheet is corrugated instead (it collapses rather than tips)
        ang = float(rng.uniform(0.0, 2.0 * np.pi))
        wave = {"direction": [math.cos(ang), math.sin(ang)],
                "amplitude": float(rng.uniform(*cfg.wave_amplitude)),
                "wavelength": float(rng.uniform(*cfg.wave_length)),
                "phase": float(rng.uniform(0.0, 2.0 * np.pi))}
        v = corrugate(v, np.array(wave["direction"]), wave["amplitude"], wave["wavelength"],
                      wave["phase"])
    axis_ang = float(rng.uniform(0.0, 2.0 * np.pi))
    axis = np.array([math.cos(axis_ang), math.sin(axis_ang), 0.0])
    tilt = float(rng.uniform(*cfg.tilt_deg))
    c = v.mean(axis=0)
    v = (v - c) @ rotation(axis, math.radians(tilt)).T + c
    drop = float(rng.uniform(*cfg.drop_height))
    v[:, 2] += drop - v[:, 2].min()
    tension = float(rng.uniform(*cfg.tension))
    physics = {  # the fields of the evaluator's material (ClothPhysics)
        "mass": float(rng.uniform(*cfg.mass)), "tension_stiffness": tension,
        "compression_stiffness": tension * float(rng.uniform(*cfg.compression_ratio)),
        "shear_stiffness": float(rng.uniform(*cfg.shear)),
        "bending_stiffness": float(rng.uniform(*cfg.bending)),
        "air_damping": 1.0, "friction": float(rng.uniform(*cfg.friction)),
        "self_collision": True, "self_distance_min": 0.004, "collision_distance": 0.004,
        "quality": int(cfg.quality), "collision_quality": 3, "fps": int(cfg.fps),
    }
    return StartPose(vertices=v, physics=physics, yaw=yaw, folds=folds, wave=wave,
                     tilt_axis=axis.tolist(), tilt_deg=tilt, drop_height=drop)


class DropFailed(Exception):
    """The drop diverged or fell through the table (the message says which)."""


def _broken(v: np.ndarray, edges: np.ndarray, rest_len: np.ndarray) -> str:
    if not np.isfinite(v).all():
        return "non-finite vertices"
    if np.abs(v).max() > 5.0:
        return f"a vertex left the 5 m box ({np.abs(v).max():.3g} m)"
    if v[:, 2].min() < -0.01:
        return f"fell through the table (min z {v[:, 2].min():.3g} m)"
    ratio = float((np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1) / rest_len).max())
    if ratio > 3.0:
        return f"an edge stretched to {ratio:.3g}x its rest length"
    return ""


def simulate_drop(rest: np.ndarray, faces: np.ndarray, start: StartPose,
                  cfg: CrumpleCfg) -> tuple[np.ndarray, float]:
    """Drop the start pose onto the table in Blender and let it settle.

    Returns:
        ``(vertices (V, 3) [m], simulated time [s])``.
    Raises:
        DropFailed: divergence or a fall through the table.
    """
    import bpy

    p = start.physics
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = int(cfg.fps), 1.0
    n_frames = int(math.ceil(cfg.max_time * cfg.fps)) + 1
    scene.frame_start, scene.frame_end = 1, n_frames
    scene.use_gravity, scene.gravity = True, (0.0, 0.0, -9.81)
    mesh = bpy.data.meshes.new("independent_cloth")
    mesh.from_pydata(start.vertices.tolist(), [], np.asarray(faces).tolist())
    mesh.update()
    cloth = bpy.data.objects.new("independent_cloth", mesh)
    scene.collection.objects.link(cloth)
    cloth.shape_key_add(name="start", from_mix=False)
    flat = cloth.shape_key_add(name="flat", from_mix=False)
    flat.data.foreach_set("co", np.asarray(rest, np.float64).ravel())
    flat.value = 0.0
    # the table: a closed slab, top face at z = 0
    s, t = 2.0, 0.05
    slab = bpy.data.meshes.new("slab")
    corners = [(x, y, z) for z in (-t, 0.0) for (x, y) in ((-s, -s), (s, -s), (s, s), (-s, s))]
    quads = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    slab.from_pydata(corners, [], quads)
    slab.update()
    table = bpy.data.objects.new("slab", slab)
    scene.collection.objects.link(table)
    table.modifiers.new("collision", "COLLISION")
    table.collision.thickness_outer = 0.006
    table.collision.cloth_friction = p["friction"]
    mod = cloth.modifiers.new("cloth", "CLOTH")
    st = mod.settings
    st.quality = p["quality"]
    st.mass = p["mass"]
    st.tension_stiffness, st.compression_stiffness = p["tension_stiffness"], p["compression_stiffness"]
    st.shear_stiffness, st.bending_stiffness = p["shear_stiffness"], p["bending_stiffness"]
    st.air_damping = p["air_damping"]
    st.rest_shape_key = flat
    cs = mod.collision_settings
    cs.use_collision = True
    cs.distance_min = p["collision_distance"]
    cs.use_self_collision = True
    cs.self_distance_min = p["self_distance_min"]
    cs.collision_quality = p["collision_quality"]
    mod.point_cache.frame_start, mod.point_cache.frame_end = 1, n_frames

    e = _edges(faces)
    rest_len = np.maximum(np.linalg.norm(rest[e[:, 0]] - rest[e[:, 1]], axis=1), 1e-9)
    every, calm, prev = 3, 0, None
    for f in range(1, n_frames + 1):
        scene.frame_set(f)
        if f % every and f != n_frames:
            continue
        dg = bpy.context.evaluated_depsgraph_get()
        ev = cloth.evaluated_get(dg)
        m = ev.to_mesh()
        v = np.empty(len(m.vertices) * 3, np.float64)
        m.vertices.foreach_get("co", v)
        ev.to_mesh_clear()
        v = v.reshape(-1, 3)
        why = _broken(v, e, rest_len)
        if why:
            raise DropFailed(f"blender drop diverged at t={(f - 1) / cfg.fps:.2f} s: {why}")
        t_sim = (f - 1) / cfg.fps
        if prev is not None and t_sim >= 1.0:
            speed = float(np.percentile(np.linalg.norm(v - prev, axis=1), 95)) * cfg.fps / every
            calm = calm + 1 if speed < cfg.settle_speed else 0
            if calm >= 2:
                return v, t_sim
        prev = v
    return v, (n_frames - 1) / cfg.fps


def convert(out: Path, asset, vertices: np.ndarray, info: dict, *, seed: int, index: int,
            depth_noise_std: float = 0.002) -> Path:
    """Observe, score and write one settled mesh with the project's own functions.

    Args:
        out: the run directory (the file is ``out/sample_XXXXXX.h5``).
        asset: the project's :class:`~graspsmith.cloth.types.ClothAsset` of the mesh.
        vertices: (V, 3) settled vertices, world frame, table at z = 0 [m].
        info: the state's provenance; must hold ``"physics"`` (the evaluator's material).
        seed: the sample's seed (also the camera noise's).
        index: the sample's index in the batch.
        depth_noise_std: the project camera's depth noise [m].
    Returns:
        The written sample file.
    """
    from graspsmith.cloth.camera import DepthCamera, render_point_cloud
    from graspsmith.cloth.sample_format import compute_scores, write_sample
    from graspsmith.cloth.types import ClothState

    v = np.asarray(vertices, np.float64)
    info = {**info, "state": "crumpled", "sample_index": int(index), "seed": int(seed)}
    state = ClothState(asset=asset, vertices=v, info=info)
    camera = DepthCamera(depth_noise_std=depth_noise_std)  # ``cloth simulate``'s camera
    pc = render_point_cloud(v, asset.faces, camera, np.random.default_rng([int(seed), 1]))
    return write_sample(out / f"sample_{index:06d}.h5", state, pc, seed=seed, sample_index=index,
                        scores=compute_scores(state))


def make_sample(out: Path, cfg: CrumpleCfg, index: int) -> Path:
    """Draw, drop, settle, recentre and write sample ``index`` (module docstring)."""
    import bpy

    from graspsmith.cloth.assets import make_cloth

    t0 = time.perf_counter()
    seed = sample_seed(cfg.seed, index)
    asset = make_cloth(cfg.cloth_type, cfg.resolution)
    rest = np.asarray(asset.rest_vertices, np.float64)
    faces = np.asarray(asset.faces, np.int64)
    start = draw_start(rest, faces, cfg, np.random.default_rng(seed))
    v, t_sim = simulate_drop(rest, faces, start, cfg)
    v[:, :2] -= v[:, :2].mean(axis=0)
    info = {
        "engine": f"blender {bpy.app.version_string} (independent fold-tilt-drop)",
        "procedure": "fold-tilt-drop: benchmarks/cloth_independent_crumple.py",
        "physics": start.physics, "crumple_params": asdict(cfg), "yaw": start.yaw,
        "folds": start.folds, "wave": start.wave, "tilt_axis": start.tilt_axis, "tilt_deg": start.tilt_deg,
        "drop_height": start.drop_height, "sim_time": t_sim,
        "wall_time": time.perf_counter() - t0,
    }
    return convert(out, asset, v, info, seed=seed, index=index, depth_noise_std=cfg.depth_noise_std)


def _finished(out: Path, index: int) -> bool:
    """A verified sample or a recorded failure exists; a damaged sample is removed."""
    from graspsmith.cloth.sample_format import verify_sample
    from graspsmith.data.integrity import checksum_path
    from graspsmith.errors import StoreError

    h5 = out / f"sample_{index:06d}.h5"
    if (out / f"sample_{index:06d}.failed.json").exists():
        return True
    if not h5.exists():
        return False
    try:
        verify_sample(h5, required=True)
        return True
    except StoreError as exc:
        print(f"{exc}; made again", file=sys.stderr)
        for p in (h5, checksum_path(h5)):
            p.unlink(missing_ok=True)
        return False


def run(out: str | Path, cfg: CrumpleCfg, n: int) -> dict:
    """Make samples ``0..n-1`` in ``out`` (resumable); returns counts and timings."""
    from graspsmith.data.atomic import atomic_write_json, prepare_run_dir, remove_stale_temps

    path, _ = prepare_run_dir(out, asdict(cfg), RUN_KIND)
    remove_stale_temps(path)
    done, failed, skipped, times = [], [], [], []
    for i in range(n):
        if _finished(path, i):
            skipped.append(i)
            continue
        t0 = time.perf_counter()
        try:
            make_sample(path, cfg, i)
            done.append(i)
        except DropFailed as exc:
            atomic_write_json(path / f"sample_{i:06d}.failed.json",
                              {"index": i, "seed": sample_seed(cfg.seed, i), "reason": str(exc)})
            failed.append(i)
        times.append(time.perf_counter() - t0)
        print(f"sample {i}: {'ok' if done and done[-1] == i else 'failed'} in {times[-1]:.1f} s",
              file=sys.stderr)
    return {"made": done, "failed": failed, "skipped": skipped,
            "seconds_per_sample": float(np.mean(times)) if times else None}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="output directory (resumed when it exists)")
    ap.add_argument("--n", type=int, default=100, help="samples 0..n-1")
    ap.add_argument("--seed", type=int, default=7001, help="batch seed (this script's own)")
    ap.add_argument("--cloth", default="towel", help="the project's cloth type (towel)")
    args = ap.parse_args(argv)
    from graspsmith.errors import GraspsmithError

    try:
        res = run(args.out, CrumpleCfg(cloth_type=args.cloth, seed=args.seed), args.n)
    except GraspsmithError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
