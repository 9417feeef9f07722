"""``oracle``: the upper reference, which knows the true key clusters and screens with the
simulator's grasp checker.

**On the table** it scores the key clusters by Algorithm 1
(:func:`graspsmith.cloth.scoring.score_clusters`, ``normal_mode="up"``). Per cluster it
proposes top-down grasps at the cluster's least occluded vertices, the key vertex (the one
farthest from the cloth centre in the rest shape, e.g. the towel corner) first among equals,
with the jaws closing across the cloth edge (along the horizontal direction pointing into
the cloth) or, if that is infeasible, straddling the corner (closing perpendicular to it).
Each candidate is judged by the grasp checker and (unless ``any_layer``) by the second-layer
check (:func:`~graspsmith.cloth.evaluate.grasp.holds_one_layer`: the jaws hold no vertex
farther than :data:`~graspsmith.cloth.evaluate.grasp.SECOND_LAYER_DISTANCE` from the target
in the rest shape, i.e. no other layer of the cloth, whose tension would stop the pull). A
cluster's grasp is the first candidate that passes both, else the first that the checker
accepts. It then picks two *different* clusters, in this order: a stretch pair
(:data:`STRETCH_PAIRS`: adjacent towel corners, the two T-shirt shoulders or hem corners)
whose two grasps hold one layer, the highest summed score first; a stretch pair whose two
grasps the checker accepts; any two clusters with one-layer grasps; any two accepted ones;
else the best ranked ones.

**Hanging** (``propose_second``): the clusters in :func:`oracle_clusters` order; per cluster
its key vertex first, up to ``max_candidates_per_cluster`` vertices; per vertex three
approaches: into the cloth along the hanging sheet (the jaws closing across it), its
horizontal part, and along the camera ray (jaws horizontal). The first that passes the
checker and the second-layer check wins; else the first that the checker accepts; else the
first candidate (which then fails in the trial).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from graspsmith.cloth.evaluate.coverage import least_spread_horizontal
from graspsmith.cloth.evaluate.grasp import check_grasp, holds_one_layer
from graspsmith.cloth.evaluate.gripper import GraspPose
from graspsmith.cloth.methods.base import (
    GraspProposal,
    HeldGrip,
    Observation,
    SecondGrasp,
    tip_position,
)
from graspsmith.cloth.methods.random_grasp import camera_ray_pose
from graspsmith.cloth.methods.registry import MethodOption, register_method
from graspsmith.cloth.scoring import score_clusters
from graspsmith.cloth.types import ClothState
from graspsmith.errors import ConfigError

#: Cluster pairs that unfold a cloth when held apart: adjacent towel corners, the T-shirt's
#: two shoulders or two hem corners.
STRETCH_PAIRS: dict[str, tuple[tuple[str, str], ...]] = {
    "towel": (("C1", "C2"), ("C2", "C3"), ("C3", "C4"), ("C4", "C1")),
    "towel_large": (("C1", "C2"), ("C2", "C3"), ("C3", "C4"), ("C4", "C1")),
    "tshirt": (("C5", "C6"), ("C7", "C8")),
}


def stretch_pairs(cloth_type: str, names: list[str]) -> list[tuple[str, str]]:
    """Cluster pairs for the oracle, preferred pairs (:data:`STRETCH_PAIRS`) of the cloth type
    whose clusters exist in ``names``; every pair of ``names`` when the type has none."""
    have = set(names)
    pref = [p for p in STRETCH_PAIRS.get(cloth_type, ()) if p[0] in have and p[1] in have]
    if pref:
        return pref
    return [(a, b) for i, a in enumerate(names) for b in names[i + 1:]]


def _inward_direction(v: np.ndarray, vid: int, cluster: np.ndarray, neighbours: np.ndarray) -> np.ndarray | None:
    """Horizontal unit direction from vertex ``vid`` into the cloth (None if undefined)."""
    for group in (cluster, neighbours):
        g = group[group != vid]
        if len(g) == 0:
            continue
        d = v[g, :2].mean(axis=0) - v[vid, :2]
        n = np.linalg.norm(d)
        if n > 1e-4:
            return np.append(d / n, 0.0)
    return None


def oracle_clusters(state: ClothState, held: HeldGrip) -> list[str]:
    """Key clusters in the hanging oracle's order: the stretch partners of the held vertex's
    cluster (:data:`STRETCH_PAIRS`), then the others, farthest from the held vertex (rest
    shape) first; clusters arm 0 already pins are left out."""
    asset = state.asset
    rest = asset.rest_vertices
    mine = [n for n, ids in asset.clusters.items() if held.vertex in set(np.asarray(ids).tolist())]
    partners = {b if a in mine else a for a, b in STRETCH_PAIRS.get(asset.cloth_type, ())
                if a in mine or b in mine}
    free = [n for n, ids in asset.clusters.items()
            if n not in mine and not len(np.intersect1d(ids, held.captured))]
    dist = {n: float(np.linalg.norm(rest[asset.clusters[n]].mean(axis=0) - rest[held.vertex]))
            for n in free}
    return sorted(free, key=lambda n: (n not in partners, -dist[n], n))


@dataclass(frozen=True)
class OracleMethod:
    """Ground-truth key clusters ranked by Algorithm 1 (module docstring).

    Attributes:
        grasp_depth: fingertips this far below the target vertex [m].
        w: Algorithm 1 normalisation weight.
        screen: test candidates with :func:`check_grasp` and prefer the feasible ones.
        any_layer: with ``screen``, accept a grasp that holds another layer of the cloth as
            well as one that holds one layer (the oracle before the second-layer check; its
            numbers in ``docs/results.md`` before issue 21). Default: prefer one layer
            (:func:`~graspsmith.cloth.evaluate.grasp.holds_one_layer`).
        max_candidates_per_cluster: vertices tried per cluster (least occluded first).
        closings: jaw orientations tried per vertex on the table, in order: ``"across"``
            closes along the horizontal direction into the cloth (one finger beyond the edge
            / corner, one on the cloth), ``"straddle"`` closes perpendicular to it (at a
            corner both fingers stay off the cloth, beside the tip).
    """

    grasp_depth: float = 0.003
    w: float = 1.0
    screen: bool = True
    any_layer: bool = False
    max_candidates_per_cluster: int = 4
    closings: tuple[str, ...] = ("across", "straddle")
    name: str = field(default="oracle", init=False)

    def __post_init__(self) -> None:
        if not (self.grasp_depth >= 0 and self.max_candidates_per_cluster >= 1):
            raise ConfigError(f"OracleMethod: bad settings {self!r}")
        if not self.closings or any(c not in ("across", "straddle") for c in self.closings):
            raise ConfigError(f"OracleMethod.closings must be a non-empty tuple of 'across' / "
                              f"'straddle', got {self.closings!r}")

    def _tier(self, state: ClothState, pose: GraspPose, vid: int, obs: Observation) -> int:
        """2: the checker accepts and one layer is held (or ``any_layer``); 1: the checker
        accepts; 0: it does not."""
        c = check_grasp(state, pose, obs.gripper, obs.table_z)
        if not c.success:
            return 0
        if self.any_layer or holds_one_layer(state, c.captured, vid):
            return 2
        return 1

    def _candidates(self, state: ClothState, name: str, hits: np.ndarray, rng: np.random.Generator,
                    table_z: float) -> list[tuple[GraspPose, int]]:
        asset = state.asset
        v = np.asarray(state.vertices, np.float64)
        ids = np.asarray(asset.clusters[name], np.int64)
        centre = asset.rest_vertices.mean(axis=0)
        key_rank = -np.linalg.norm(asset.rest_vertices[ids] - centre, axis=1)  # key vertex first
        order = np.lexsort((key_rank, hits))  # least occluded, then most extremal
        faces = np.asarray(asset.faces)
        out = []
        for k in order[: self.max_candidates_per_cluster]:
            vid = int(ids[k])
            nb = np.unique(faces[np.any(faces == vid, axis=1)])
            inward = _inward_direction(v, vid, ids, nb)
            if inward is None:
                yaw = float(rng.uniform(0.0, np.pi))
                closings = [np.array([np.cos(yaw), np.sin(yaw), 0.0])]
            else:
                side = np.cross(inward, [0.0, 0.0, 1.0])
                closings = [inward if c == "across" else side for c in self.closings]
            tip = tip_position(v[vid], self.grasp_depth, table_z)
            out += [(GraspPose.from_axes(tip, [0.0, 0.0, -1.0], c), vid) for c in closings]
        return out

    def propose(self, obs: Observation) -> GraspProposal:
        state, rng = obs.state, obs.rng
        asset = state.asset
        if len(asset.clusters) < 2:
            raise ConfigError(f"oracle needs >= 2 key clusters, {asset.cloth_type} has {len(asset.clusters)}")
        sc = score_clusters(state.vertices, asset.faces, asset.clusters, w=self.w, normal_mode="up")
        ranked = sc.ranked()
        first: dict[str, tuple[GraspPose, int]] = {}
        best: dict[str, tuple[int, GraspPose, int]] = {}  # name -> (tier, pose, vertex)
        for name in ranked:
            cands = self._candidates(state, name, sc.vertex_hits[name], rng, obs.table_z)
            first[name] = cands[0]
            if self.screen:
                for pose, vid in cands:
                    t = self._tier(state, pose, vid, obs)
                    if t > best.get(name, (0,))[0]:
                        best[name] = (t, pose, vid)
                    if t == 2:
                        break
        pairs = stretch_pairs(asset.cloth_type, ranked)
        pairs.sort(key=lambda ab: -(sc.score[ab[0]] + sc.score[ab[1]]))  # stable: preferred first
        pick = None
        for tier in (2, 1):
            ok = {n for n, b in best.items() if b[0] >= tier}
            pick = next(((a, b) for a, b in pairs if a in ok and b in ok), None)
            if pick is not None:
                break
        if pick is None:
            for tier in (2, 1):
                ok_ranked = [n for n in ranked if best.get(n, (0,))[0] >= tier]
                if len(ok_ranked) >= 2:
                    pick = (ok_ranked[0], ok_ranked[1])
                    break
        if pick is not None:
            chosen = [best[pick[0]][1:], best[pick[1]][1:]]
        else:  # fewer than two feasible clusters: best ranked, feasible ones first
            names = ([n for n in ranked if n in best] + [n for n in ranked if n not in best])[:2]
            pick = (names[0], names[1])
            chosen = [best[n][1:] if n in best else first[n] for n in names]
        return GraspProposal(poses=(chosen[0][0], chosen[1][0]),
                             target_vertices=np.array([chosen[0][1], chosen[1][1]]),
                             labels=(pick[0], pick[1]))

    def propose_second(self, obs: Observation, held: HeldGrip) -> SecondGrasp:
        state = obs.state
        cam = obs.camera if obs.camera is not None else getattr(obs.point_cloud, "camera", None)
        camera_position = None if cam is None else np.asarray(cam.position, np.float64)
        asset = state.asset
        v = np.asarray(state.vertices, np.float64)
        faces = np.asarray(asset.faces)
        centre = asset.rest_vertices.mean(axis=0)
        first: SecondGrasp | None = None
        accepted: SecondGrasp | None = None
        for name in oracle_clusters(state, held):
            ids = np.asarray(asset.clusters[name], np.int64)
            order = np.argsort(-np.linalg.norm(asset.rest_vertices[ids] - centre, axis=1), kind="stable")
            for vid in ids[order[: self.max_candidates_per_cluster]].tolist():
                for pose in _hanging_poses(v, faces, ids, vid, self.grasp_depth, camera_position):
                    cand = SecondGrasp(pose=pose, target_vertex=int(vid), label=name)
                    if first is None:
                        first = cand
                    if not self.screen:
                        return cand
                    t = self._tier(state, pose, int(vid), obs)
                    if t == 2:
                        return cand
                    if t == 1 and accepted is None:
                        accepted = cand
        if accepted is not None:
            return accepted
        if first is None:
            raise ConfigError(f"oracle: no key cluster of {asset.cloth_type} is free for the second grasp")
        return first


def _hanging_poses(v: np.ndarray, faces: np.ndarray, ids: np.ndarray, vid: int, depth: float,
                   camera_position: np.ndarray | None) -> list[GraspPose]:
    """The hanging oracle's approaches at vertex ``vid`` (module docstring)."""
    poses = []
    near = np.linalg.norm(v - v[vid], axis=1) <= 0.1
    n = least_spread_horizontal(v[near])
    nb = np.unique(faces[np.any(faces == vid, axis=1)])
    for group in (ids, nb):
        g = group[group != vid]
        d = v[g].mean(axis=0) - v[vid] if len(g) else np.zeros(3)
        d -= (d @ n) * n  # within the sheet
        if np.linalg.norm(d) > 1e-4:
            break
    dh = d.copy()
    dh[2] = 0.0
    for a in (d, dh):
        if np.linalg.norm(a) > 1e-4:
            a = a / np.linalg.norm(a)
            poses.append(GraspPose.from_axes(v[vid] + depth * a, a, n))
    if camera_position is not None and np.linalg.norm(v[vid] - camera_position) > 1e-6:
        poses.append(camera_ray_pose(v[vid], camera_position, depth))
    return poses


register_method("oracle", OracleMethod, "the true key clusters, screened by the grasp checker "
                "and the second-layer check (upper reference)",
                options=(MethodOption("--any-layer", "any_layer", is_switch=True,
                                      help="oracle: accept grasps that also hold another layer "
                                           "(the oracle before the second-layer check)"),))

__all__ = ["STRETCH_PAIRS", "OracleMethod", "oracle_clusters", "stretch_pairs"]
