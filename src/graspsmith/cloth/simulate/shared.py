"""What the cloth backends share: start states (crumple, hang), the stretch plan, input and
divergence checks, state info records, and the guarded lift-and-stretch.

World frame: z up, table top at z = 0. Units: m, s, kg.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from graspsmith.cloth.assets import mesh_edges
from graspsmith.cloth.simulate.params import ClothPhysics, CrumpleParams
from graspsmith.cloth.types import ClothAsset, ClothState, StretchResult
from graspsmith.errors import ConfigError, GraspsmithError, ShapeError, SimulationError

log = logging.getLogger(__name__)

#: Explosion limits: any coordinate beyond this [m], any edge longer than this x rest.
MAX_ABS_COORD = 5.0
MAX_EDGE_STRETCH = 4.0
#: Lowest z a vertex may reach before the sim counts as fallen through the table [m].
MIN_Z = -0.03
#: The stretch's stop rule (:func:`plan_stretch`), recorded in an evaluation's ``run.json`` so
#: that a report made under another rule is never resumed. Until 2026-12-15 the pull stopped
#: at the rest distance of the two held vertices nearest the grippers.
STRETCH_STOP = "first held pair taut"


def check_finite_state(asset: ClothAsset, vertices: np.ndarray, edges: np.ndarray | None = None) -> str:
    """Why a simulated vertex array is broken, or ``""`` if it is fine.

    Args:
        asset: gives the rest edge lengths.
        vertices: (V, 3) simulated positions [m].
        edges: (E, 2) mesh edges (computed from the faces when None).
    """
    if not np.isfinite(vertices).all():
        return "NaN or inf in the simulated vertices"
    if np.abs(vertices).max() > MAX_ABS_COORD:
        return f"exploded: a vertex left the {MAX_ABS_COORD} m box ({np.abs(vertices).max():.3g} m)"
    if vertices[:, 2].min() < MIN_Z:
        return f"fell through the table (min z {vertices[:, 2].min():.3g} m < {MIN_Z} m)"
    e = mesh_edges(asset.faces) if edges is None else edges
    rest = np.linalg.norm(asset.rest_vertices[e[:, 0]] - asset.rest_vertices[e[:, 1]], axis=1)
    cur = np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1)
    ratio = float((cur / np.maximum(rest, 1e-12)).max())
    if ratio > MAX_EDGE_STRETCH:
        return f"exploded: an edge stretched to {ratio:.3g}x its rest length"
    return ""


def rest_geodesic(asset: ClothAsset, a: int, b: int) -> float:
    """Shortest distance within the flat rest cloth between vertices ``a`` and ``b`` [m].

    The straight segment when it lies inside the cloth (tested by vertical rays on the
    flat mesh), else the shortest path along mesh edges (an upper bound, <= ~8 % long).
    """
    return float(rest_geodesics(asset, np.array([a]), np.array([b]))[0, 0])


def rest_geodesics(asset: ClothAsset, a: np.ndarray, b: np.ndarray, n_probe: int = 64) -> np.ndarray:
    """(k_a, k_b) :func:`rest_geodesic` between every vertex of ``a`` and every one of ``b``
    [m], with one ray cast for all the straight segments and one Dijkstra for the rest."""
    from graspsmith.geometry.raycast import RayCaster

    a = np.asarray(a, np.int64).reshape(-1)
    b = np.asarray(b, np.int64).reshape(-1)
    rv = np.asarray(asset.rest_vertices, np.float64)
    pa, pb = rv[a][:, None, None, :], rv[b][None, :, None, :]  # (ka, 1, 1, 3), (1, kb, 1, 3)
    t = np.linspace(0.0, 1.0, n_probe)[None, None, :, None]
    pts = (pa + t * (pb - pa)).reshape(-1, 3)  # (ka kb n_probe, 3)
    flat = rv.copy()
    flat[:, 2] = 0.0
    # shrink the probes 0.1 mm towards the centroid so edge-lying segments count as inside
    c = flat.mean(axis=0)
    probes = pts + 1e-4 * (c - pts) / np.maximum(np.linalg.norm(c - pts, axis=1, keepdims=True), 1e-12)
    origins = probes + np.array([0.0, 0.0, 1.0])
    face, _ = RayCaster(flat, asset.faces).first_hit(origins, np.tile([0.0, 0.0, -1.0], (len(pts), 1)))
    inside = (face >= 0).reshape(len(a), len(b), n_probe).all(axis=2)
    out = np.linalg.norm(rv[a][:, None, :] - rv[b][None, :, :], axis=-1)
    if not inside.all():
        e = mesh_edges(asset.faces)
        w = np.linalg.norm(flat[e[:, 0]] - flat[e[:, 1]], axis=1)
        n = len(flat)
        g = coo_matrix((np.r_[w, w], (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n))
        path = dijkstra(g.tocsr(), indices=a)[:, b]  # (ka, kb)
        out = np.where(inside, out, path)
    return out


def pull_until_taut(rest: np.ndarray, pos0: np.ndarray, pos1: np.ndarray, u: np.ndarray,
                    max_tension_strain: float) -> tuple[float, int, int]:
    """How far two grippers may move apart along ``u`` before a held pair goes taut.

    Each gripper carries its held vertices rigidly (they are attached), so the pair (i, j)
    is ``pos1[j] - pos0[i] + s u`` apart after an extra separation ``s``; it is taut at
    ``rest[i, j] (1 + max_tension_strain)``. A gripper that caught two layers (a corner and a
    fold from elsewhere) holds both, so the first pair to go taut stops the pull, not the pair
    nearest the jaws.

    Args:
        rest: (k0, k1) rest geodesics [m] (:func:`rest_geodesics`).
        pos0, pos1: (k0, 3), (k1, 3) held vertices where the pull starts (after the lift) [m].
        u: (3,) unit pull direction of gripper 1 relative to gripper 0.
        max_tension_strain: allowed strain of the taut pair.
    Returns:
        ``(s, i, j)``: the extra separation [m] (>= 0) and the pair that limits it.
    """
    d = pos1[None, :, :] - pos0[:, None, :]  # (k0, k1, 3)
    L = rest * (1.0 + max_tension_strain)
    du = d @ u
    dd = np.einsum("ijk,ijk->ij", d, d)
    # |d + s u| = L  <=>  s = -(d.u) + sqrt((d.u)^2 - |d|^2 + L^2); a pair already at L stays
    s = np.where(dd < L * L, -du + np.sqrt(np.maximum(du * du - dd + L * L, 0.0)), 0.0)
    s = np.maximum(s, 0.0)
    i, j = np.unravel_index(int(np.argmin(s)), s.shape)
    return float(s[i, j]), int(i), int(j)


@dataclass(frozen=True)
class StretchPlan:
    """Gripper waypoints of a lift-and-stretch.

    Attributes:
        waypoints: (K, 2, 3) gripper positions [m] at the phase boundaries
            (start, lifted, stretched).
        times: (K,) times of the waypoints [s], starting at 0.
        end_time: total simulated time including the settle phase [s].
        target_width: the stop distance between the grippers [m].
        rest_length: rest geodesic of the held pair that goes taut first
            (:func:`pull_until_taut`) [m].
    """

    waypoints: np.ndarray
    times: np.ndarray
    end_time: float
    target_width: float
    rest_length: float


def validate_pins(state: ClothState, pins: list[np.ndarray], grip_positions: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
    """Check the pin sets and gripper positions; returns them as int arrays and (2, 3) float."""
    g = np.asarray(grip_positions, dtype=np.float64)
    if g.shape != (2, 3) or not np.isfinite(g).all():
        raise ShapeError(f"grip_positions must be a finite (2, 3) array, got shape {g.shape}")
    if len(pins) != 2:
        raise ShapeError(f"pins must hold 2 vertex-index arrays, got {len(pins)}")
    V = len(state.vertices)
    out = []
    for k, p in enumerate(pins):
        ids = np.unique(np.asarray(p, dtype=np.int64).ravel())
        if len(ids) == 0 or ids.min() < 0 or ids.max() >= V:
            raise ShapeError(f"pins[{k}] must be non-empty vertex indices in [0, {V}), got {p!r}")
        out.append(ids)
    if len(np.intersect1d(out[0], out[1])):
        raise ShapeError("pins[0] and pins[1] share vertices")
    return out, g


def plan_stretch(
    state: ClothState, pins: list[np.ndarray], grip: np.ndarray, lift_height: float,
    stretch_width: float | None, settle_time: float, max_tension_strain: float,
    speed: float = 0.5,
) -> StretchPlan:
    """The gripper motion of :meth:`ClothEngine.grasp_lift_stretch` (see module docstring).

    Args:
        state: current cloth state.
        pins: two (k_i,) int vertex sets.
        grip: (2, 3) gripper start positions [m].
        lift_height: gripper height above the table after the lift [m].
        stretch_width: max gripper distance [m]; None for the tension limit only.
        settle_time: hold time at the end [s].
        max_tension_strain: stop when a held pair is at its rest geodesic x (1 + strain)
            (:func:`pull_until_taut`).
        speed: gripper speed [m/s].
    """
    for name, v in (("lift_height", lift_height), ("settle_time", settle_time)):
        if not (math.isfinite(v) and v > 0):
            raise ConfigError(f"{name} must be > 0, got {v!r}")
    if stretch_width is not None and not (stretch_width > 0):
        raise ConfigError(f"stretch_width must be > 0 [m] or None, got {stretch_width!r}")
    if not (0 <= max_tension_strain < 1):
        raise ConfigError(f"max_tension_strain must be in [0, 1), got {max_tension_strain!r}")
    lifted = grip.copy()
    lifted[:, 2] = lift_height
    t_lift = max(0.2, float(np.abs(lifted[:, 2] - grip[:, 2]).max()) / speed)
    d = lifted[1, :2] - lifted[0, :2]
    dist = float(np.linalg.norm(d))
    u = d / dist if dist > 1e-6 else np.array([1.0, 0.0])
    a, b = (np.asarray(p, np.int64).reshape(-1) for p in pins)
    verts = np.asarray(state.vertices, np.float64)
    rest = rest_geodesics(state.asset, a, b)
    s_taut, i, j = pull_until_taut(rest, verts[a] + (lifted[0] - grip[0]), verts[b] + (lifted[1] - grip[1]),
                                   np.array([u[0], u[1], 0.0]), max_tension_strain)
    rest_len = float(rest[i, j])
    target = dist + s_taut
    if stretch_width is not None:
        target = min(target, float(stretch_width))
    stretched = lifted.copy()
    extra = max(0.0, target - dist)
    stretched[0, :2] -= 0.5 * extra * u
    stretched[1, :2] += 0.5 * extra * u
    t_str = max(0.1, 0.5 * extra / speed)
    times = np.array([0.0, t_lift, t_lift + t_str])
    return StretchPlan(
        waypoints=np.stack([grip, lifted, stretched]), times=times,
        end_time=float(times[-1] + settle_time), target_width=float(max(target, dist)),
        rest_length=rest_len,
    )


@dataclass(frozen=True)
class CrumpleStart:
    """The random start of a crumple (:func:`crumple_start`).

    Attributes:
        vertices: (V, 3) start positions [m] (the yawed flat cloth, 1 mm above the table plus
            the collision distance).
        picked_vertex: the vertex the gripper lifts.
        lift_target: (3,) where the gripper takes it [m].
        yaw: rotation of the flat cloth about z [rad].
        physics: the material drawn from the crumple ranges.
        lift_time: when the lift ends (at ``params.lift_speed``, at least 0.2 s) [s].
        release_time: when the gripper lets go (after ``params.hold_time``) [s].
    """

    vertices: np.ndarray
    picked_vertex: int
    lift_target: np.ndarray
    yaw: float
    physics: ClothPhysics
    lift_time: float
    release_time: float


def crumple_start(asset: ClothAsset, params: CrumpleParams, rng: np.random.Generator) -> CrumpleStart:
    """Random start of a crumple: yawed flat cloth, picked vertex, lift target, material."""
    yaw = float(rng.uniform(0.0, 2.0 * np.pi))
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    v = asset.rest_vertices @ R.T
    v[:, :2] -= v[:, :2].mean(axis=0)
    v[:, 2] = 0.001 + params.base.collision_distance
    vid = int(rng.integers(len(v)))
    h = float(rng.uniform(*params.lift_height_range))
    ang = rng.uniform(0, 2 * np.pi)
    drift = params.max_drift * np.sqrt(rng.uniform()) * np.array([np.cos(ang), np.sin(ang)])
    target = np.array([v[vid, 0] + drift[0], v[vid, 1] + drift[1], h])
    t_lift = max(0.2, float(np.linalg.norm(target - v[vid])) / params.lift_speed)
    return CrumpleStart(vertices=v, picked_vertex=vid, lift_target=target, yaw=yaw,
                        physics=params.sample_physics(rng), lift_time=t_lift,
                        release_time=t_lift + params.hold_time)


def crumple_info(engine: str, start: CrumpleStart, params: CrumpleParams, seed: int, sim_time: float,
                 wall_time: float) -> dict:
    """``ClothState.info`` of a crumpled state."""
    target = start.lift_target
    return {
        "engine": engine, "state": "crumpled", "seed": int(seed),
        "physics": start.physics.to_dict(), "crumple_params": params.to_dict(),
        "picked_vertex": start.picked_vertex, "lift_height": float(target[2]),
        "lift_target": target.tolist(), "yaw": start.yaw, "sim_time": sim_time,
        "wall_time": wall_time,
    }


def hang_info(engine: str, physics: ClothPhysics, vertex_id: int, height: float, seed: int,
              sim_time: float, wall_time: float) -> dict:
    """``ClothState.info`` of a hanging state."""
    return {
        "engine": engine, "state": "hanging", "seed": int(seed), "physics": physics.to_dict(),
        "held_vertex": int(vertex_id), "height": float(height), "sim_time": sim_time,
        "wall_time": wall_time,
    }


def state_physics(state: ClothState) -> ClothPhysics:
    """The cloth material a state was simulated with (``info["physics"]``), else the default."""
    return ClothPhysics(**state.info["physics"]) if "physics" in state.info else ClothPhysics()


def guarded_stretch(state: ClothState, engine: str,
                    simulate: Callable[[], tuple[np.ndarray, np.ndarray]]) -> StretchResult:
    """Run a backend's lift-and-stretch ``simulate() -> (vertices, final gripper positions)``.

    A diverging simulation (:class:`SimulationError`) or a simulator-side failure returns
    ``ok=False`` with its reason, so one bad trial never breaks a batch; our own errors
    (bad input) propagate.
    """
    try:
        v, grip = simulate()
    except SimulationError as exc:
        return _failed_stretch(state, exc)
    except GraspsmithError:
        raise
    except Exception as exc:  # a simulator-side failure must not break a batch
        log.warning("%s grasp_lift_stretch failed: %s", engine, exc)
        return _failed_stretch(state, exc)
    return StretchResult(vertices=v, ok=True, reason="", gripper_positions=grip)


def _failed_stretch(state: ClothState, exc: BaseException) -> StretchResult:
    return StretchResult(vertices=np.full_like(state.vertices, np.nan), ok=False,
                         reason=fail_reason(exc), gripper_positions=None)


def hang_start(asset: ClothAsset, vertex_id: int, height: float, rng: np.random.Generator,
               floor: float = 0.02) -> np.ndarray:
    """Start positions for :meth:`ClothEngine.hang`: the flat cloth turned into a vertical
    plane (random yaw) with ``vertex_id`` at ``(0, 0, height)`` and the rest below it (cloth
    beyond an interior held vertex is folded down behind it); any part that would reach
    below ``floor`` [m] is laid flat on the table at ``floor`` (a 90 degree fold, edge
    lengths kept), plus a small random out-of-plane ripple to break symmetry.

    Returns:
        (V, 3) float positions [m].
    """
    rest = asset.rest_vertices
    if not (0 <= vertex_id < len(rest)):
        raise ConfigError(f"vertex_id must be in [0, {len(rest)}), got {vertex_id!r}")
    if not (math.isfinite(height) and 0.05 < height < MAX_ABS_COORD):
        raise ConfigError(f"height must be in (0.05, {MAX_ABS_COORD}) m, got {height!r}")
    rel = rest[:, :2] - rest[vertex_id, :2]
    u = rest[:, :2].mean(axis=0) - rest[vertex_id, :2]
    u = u / np.linalg.norm(u) if np.linalg.norm(u) > 1e-9 else np.array([0.0, -1.0])
    w = np.array([-u[1], u[0]])
    down, side = rel @ u, rel @ w  # (V,), distance below the held vertex and sideways
    # cloth on the far side of the held vertex (down < 0, an interior hold) is folded
    # down behind the rest, 12 mm out of plane (beyond the self-collision distance)
    behind = np.clip(-down / 0.02, 0.0, 1.0) * 0.012
    down = np.abs(down)
    yaw = rng.uniform(0, 2 * np.pi)
    e_side = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    e_out = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    z = height - down
    below = np.maximum(floor - z, 0.0)
    z = np.maximum(z, floor)
    ripple = 0.01 * rng.uniform(0.5, 1.0) * np.sin(2 * np.pi * side / 0.35 + rng.uniform(0, 2 * np.pi))
    ripple *= np.clip(down / 0.1, 0.0, 1.0)  # the held vertex stays put
    out = below + ripple * (below == 0) + behind
    v = side[:, None] * e_side + out[:, None] * e_out
    v[:, 2] = z
    return v


def rng_for(seed: int) -> np.random.Generator:
    """The generator of one simulation (``seed`` must be a non-negative int)."""
    if int(seed) != seed or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    return np.random.default_rng(int(seed))


def fail_reason(exc: BaseException) -> str:
    """One-line reason of a failed simulation for a failures file."""
    return f"{type(exc).__name__}: {exc}".replace("\n", " ")


__all__ = [
    "MAX_ABS_COORD",
    "MAX_EDGE_STRETCH",
    "MIN_Z",
    "STRETCH_STOP",
    "CrumpleStart",
    "StretchPlan",
    "check_finite_state",
    "crumple_info",
    "crumple_start",
    "fail_reason",
    "guarded_stretch",
    "hang_info",
    "hang_start",
    "plan_stretch",
    "pull_until_taut",
    "rest_geodesic",
    "rest_geodesics",
    "rng_for",
    "state_physics",
    "validate_pins",
]
