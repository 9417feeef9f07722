"""``gnn``: a trained GraphSAGE estimator (:mod:`graspsmith.cloth.estimate.gnn`) on the
camera's point cloud or on the mesh, as the model was trained.

Without a model file it uses the model shipped for the data's cloth type
(:func:`~graspsmith.cloth.estimate.shipped.shipped_model`; ``input`` picks the camera's
point cloud, the default, or the mesh); on hanging data, the model trained on hanging cloth
where one ships for them (:func:`~graspsmith.cloth.estimate.shipped.hanging_or_table_model`).
The model is loaded once, when the method is made, and refused there (one line) when it
was trained for another cloth type or is of another format version. It never looks at the
key clusters; with ``screen`` a mesh model consults the grasp checker on its input mesh, a
point-cloud model the camera's free space. Settings not given come from :data:`DEFAULTS`
for the model's input.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from graspsmith.cloth.methods.base import (
    OMIT_IF_NONE,
    GraspProposal,
    HeldGrip,
    Observation,
    SecondGrasp,
)
from graspsmith.cloth.methods.options import MIN_SEPARATION
from graspsmith.cloth.methods.registry import MethodOption, register_method
from graspsmith.errors import ConfigError

log = logging.getLogger(__name__)
INPUTS = ("pointcloud", "mesh")

#: The settings of ``--method gnn`` that are not given, by the model's input. The camera
#: model's (the camera screen, adjacent pairing on the key calls left by suppression within
#: 0.1 m) were chosen on the first 24 independent towels and measured on 104
#: (``docs/results.md``, "Independent held-out towels"; on other cloth types unmeasured);
#: the mesh model's are the original ones, so its reports keep their fingerprints.
DEFAULTS: dict[str, dict[str, Any]] = {
    "mesh": {"pair": "separation", "key_nms": None, "min_separation": 0.2, "screen": False},
    "pointcloud": {"pair": "adjacent", "key_nms": 0.1, "min_separation": 0.2, "screen": True},
}


@dataclass(frozen=True)
class GNNMethod:
    """A trained GNN estimator (module docstring).

    Attributes:
        model: the model file; "" picks the shipped model for ``cloth_type`` and ``input``.
        input: ``"pointcloud"`` or ``"mesh"``: which shipped model (None: the point cloud);
            with ``model`` it must match the model's input if given.
        cloth_type: the data's cloth type (refuses a model for another one; picks the
            shipped model).
        state_kind: ``"hanging"`` when the data hangs (picks the shipped hanging model;
            recorded only then, so table reports keep their fingerprint); ``"crumpled"`` or
            None: cloth on the table.
        min_separation: horizontal distance between the two grasps [m] (None: the
            model's input's :data:`DEFAULTS`).
        grasp_depth: fingertips this far below the grasped node [m].
        screen: collision-aware choice on the model's own input
            (:func:`~graspsmith.cloth.estimate.gnn.predict_grasps`; None: :data:`DEFAULTS`).
        no_screen: True turns a default screen off (``--no-screen``); not recorded, it only
            sets ``screen``.
        pair: how the two grasps are paired (``"separation"`` or ``"adjacent"``; a
            point-cloud model pairs by straight distances, camera only; None:
            :data:`DEFAULTS`).
        key_nms: adjacent pairing on the key calls left by non-maximum suppression within
            this radius [m], at most one per key cluster of the cloth type (None: every
            node with P(key) > 0.5, or :data:`DEFAULTS`' when ``pair`` is not given either).
            Only with ``pair="adjacent"``; recorded in the settings only when set, so
            reports made before it existed keep their fingerprint.
        screen_top: nodes considered by screening and adjacent pairing (None: the model's
            input mode's :data:`~graspsmith.cloth.estimate.gnn.SCREEN_TOP`).
        held_key: hanging cloth: arm 0 holds a key point (a towel corner, a T-shirt shoulder
            or hem corner; so after a regrasp by the lowest point, ``cloth simulate --hold
            lowest``). Arm 1 then takes the best key call within the upper end of
            :data:`~graspsmith.cloth.estimate.pairing.ADJACENT_GEODESIC` of the held point
            (:func:`_partner_of_held`), where there is one. None (not recorded) or False: off.
        model_sha256: the model file's SHA-256 (set on construction; recorded in the
            evaluation's ``run.json``, so a retrained model never resumes an old report).
    """

    model: str = ""
    input: str | None = None
    cloth_type: str | None = None
    state_kind: str | None = field(default=None, metadata={OMIT_IF_NONE: True})
    min_separation: float | None = None
    grasp_depth: float = 0.003
    screen: bool | None = None
    pair: str | None = None
    screen_top: int | None = None
    key_nms: float | None = field(default=None, metadata={OMIT_IF_NONE: True})
    held_key: bool | None = field(default=None, metadata={OMIT_IF_NONE: True})
    no_screen: bool | None = field(default=None, metadata={OMIT_IF_NONE: True})
    name: str = field(default="gnn", init=False)
    model_sha256: str = field(default="", init=False)
    estimator: Any = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        from graspsmith.cloth.estimate.gnn import PAIR_RULES, load_model
        from graspsmith.cloth.estimate.shipped import (
            DEFAULT_INPUT,
            hanging_or_table_model,
            shipped_model,
        )
        from graspsmith.cloth.evaluate.samples import STATE_KINDS
        from graspsmith.data.integrity import sha256_file

        if self.input is not None and self.input not in INPUTS:
            raise ConfigError(f"gnn input must be one of {INPUTS}, got {self.input!r}")
        if self.pair is not None and self.pair not in PAIR_RULES:
            raise ConfigError(f"gnn pair must be one of {PAIR_RULES}, got {self.pair!r}")
        if self.state_kind is not None and self.state_kind not in STATE_KINDS:
            raise ConfigError(f"gnn state_kind must be one of {STATE_KINDS}, got {self.state_kind!r}")
        data_kind, hanging = self.state_kind, self.state_kind == "hanging"
        if self.held_key and data_kind == "crumpled":
            raise ConfigError("--held-key is for hanging cloth (the second grasp); the data "
                              "lies on the table")
        object.__setattr__(self, "state_kind", "hanging" if hanging else None)
        model = self.model
        if not model:
            if self.cloth_type is None:
                raise ConfigError("the gnn method needs a model file (--model) or the cloth "
                                  "type of the data, to pick the shipped model")
            pick = hanging_or_table_model if hanging else shipped_model
            model = str(pick(self.cloth_type, self.input or DEFAULT_INPUT))
            object.__setattr__(self, "model", model)
        est = load_model(model, cloth_type=self.cloth_type)
        if data_kind is not None and est.state_kind != data_kind:
            log.warning("%s was trained on %s cloth, the data is %s", model, est.state_kind, data_kind)
        if self.input is not None and est.input_mode != self.input:
            raise ConfigError(f"{model}: a {est.input_mode} model, not --input {self.input}")
        self._resolve_defaults(DEFAULTS[est.input_mode])
        object.__setattr__(self, "estimator", est)
        if Path(model).is_file():  # part of the evaluation's fingerprint: a retrained
            object.__setattr__(self, "model_sha256", sha256_file(model))  # model is a new run

    def _resolve_defaults(self, d: dict[str, Any]) -> None:
        """Fill the settings not given from ``d`` (:data:`DEFAULTS`) and check them."""
        if self.pair is None:
            object.__setattr__(self, "pair", d["pair"])
            if self.key_nms is None and self.pair == "adjacent":
                object.__setattr__(self, "key_nms", d["key_nms"])
        if self.no_screen:
            if self.screen:
                raise ConfigError("--screen and --no-screen together")
            object.__setattr__(self, "screen", False)
        object.__setattr__(self, "no_screen", None)  # recorded as screen only
        for name in ("min_separation", "screen"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, d[name])
        if self.key_nms is not None:
            if self.pair != "adjacent":
                raise ConfigError(f"--key-nms {self.key_nms} needs --pair adjacent (the pairing "
                                  f"it sharpens), got --pair {self.pair}")
            if not 0.0 <= self.key_nms <= 1.0:
                raise ConfigError(f"--key-nms must be a radius in [0, 1] m, got {self.key_nms!r}")

    def propose(self, obs: Observation) -> GraspProposal:
        from graspsmith.cloth.estimate.gnn import predict_grasps

        est, pair, sep = self.estimator, self.pair, self.min_separation
        assert pair is not None and sep is not None  # resolved in __post_init__
        pc = obs.cloud() if est.input_mode == "pointcloud" else None
        res = predict_grasps(est, state=obs.state, point_cloud=pc, table_z=obs.table_z,
                             min_separation=sep, grasp_depth=self.grasp_depth,
                             screen_gripper=obs.gripper if self.screen else None, pair=pair,
                             screen_top=self.screen_top, key_nms=self.key_nms)
        return GraspProposal(poses=res.poses, target_vertices=res.target_vertices,
                             labels=res.labels, heat=(res.positions, res.graspability))

    def propose_second(self, obs: Observation, held: HeldGrip) -> SecondGrasp:
        """Arm 1's grasp on a hanging cloth: the node of highest graspability (the ranking of
        :func:`~graspsmith.cloth.estimate.gnn.predict_grasps`) at least ``min_separation``
        [m] from the held vertex in 3-D (the farthest node if none is), grasped on the
        sheet's edge from the model's own input near it
        (:func:`~graspsmith.cloth.evaluate.hanging.edge_pose`: the camera's points, or the
        mesh vertices for a mesh model). A model trained on hanging cloth learnt this choice
        (:func:`~graspsmith.cloth.estimate.graph.hanging_vertex_labels`); a table model
        has never seen a hanging cloth. Inputs are built as for a table state, with the
        data's table height (docs/results.md, "Hanging cloth")."""
        from graspsmith.cloth.estimate.gnn import graph_for, graspability, run_network
        from graspsmith.cloth.estimate.pairing import ADJACENT_GEODESIC
        from graspsmith.cloth.evaluate.hanging import edge_pose

        est, sep = self.estimator, self.min_separation
        assert sep is not None  # resolved in __post_init__
        pc = obs.cloud()
        g = graph_for(est, state=obs.state, point_cloud=pc if est.input_mode == "pointcloud" else None,
                      table_z=obs.table_z)
        prob, score, _ = run_network(est, g)
        gr = graspability(est, prob, score)
        dist = np.linalg.norm(g.positions - np.asarray(obs.state.vertices[held.vertex], np.float64), axis=1)
        far = np.flatnonzero(dist >= sep)
        i = int(far[np.argmax(gr[far])]) if len(far) else int(np.argmax(dist))
        if self.held_key and est.cloth_type in ADJACENT_GEODESIC:
            j = _partner_of_held(prob, dist, far, gr, ADJACENT_GEODESIC[est.cloth_type][1])
            i = i if j is None else j
        seen = np.asarray(pc.points if est.input_mode == "pointcloud" else obs.state.vertices, np.float64)
        pose = edge_pose(seen, g.positions[i], self.grasp_depth, np.asarray(pc.camera.position, np.float64),
                         obs.gripper, obs.table_z)
        assert pose is not None  # the camera is never at a node
        label = est.groups[int(np.argmax(prob[i, 1:])) + 1]
        return SecondGrasp(pose=pose, target_vertex=int(g.vertex_ids[i]), label=label)


def _partner_of_held(prob: np.ndarray, dist: np.ndarray, far: np.ndarray, gr: np.ndarray,
                     reach: float) -> int | None:
    """Arm 1's node when arm 0 holds a key point (``held_key``): the best of the far nodes
    the model calls key (P(key) > 0.5) within ``reach`` [m] of the held point in a straight
    line (a corner sharing an edge with the held one, the other shoulder or hem corner; the
    diagonal lies beyond), or None if there is none.

    Args:
        prob: (N, G) group probabilities; dist: (N,) straight distance to the held point [m];
        far: indices of the nodes at least ``min_separation`` away; gr: (N,) graspability.
    """
    key = 1.0 - prob[:, 0]
    c = far[(key[far] > 0.5) & (dist[far] <= reach)]
    return int(c[np.argmax(gr[c])]) if len(c) else None


register_method(
    "gnn", GNNMethod, "a trained GraphSAGE model (default: the shipped camera model)",
    options=(
        MethodOption("--model", "model", str, "gnn: model file (cloth train --out DIR: "
                     "DIR/model.pt); default: the model shipped for the data's cloth type "
                     "(hanging data: its hanging model where one ships)"),
        MethodOption("--input", "input", str, "gnn: which shipped model: the camera's point "
                     "cloud (default) or the mesh", choices=INPUTS),
        MethodOption("--screen", "screen", is_switch=True,
                     help="gnn: collision-aware choice among the best nodes on the model's own "
                          "input (mesh models: the grasp checker on the mesh; point-cloud "
                          "models: free space seen by the camera); default: on for a camera "
                          "model, off for a mesh model"),
        MethodOption("--no-screen", "no_screen", is_switch=True,
                     help="gnn: no screen (a camera model screens by default)"),
        MethodOption("--pair", "pair", str, "gnn: pair the two grasps by horizontal "
                     "separation, or prefer two key clusters that open the cloth (towel "
                     "corners sharing an edge, the T-shirt's two shoulders or hem corners; "
                     "distances along the mesh for a mesh model, straight ones for a camera "
                     "model); default: adjacent for a camera model, separation for a mesh "
                     "model", choices=("separation", "adjacent")),
        MethodOption("--key-nms", "key_nms", float, "gnn, with --pair adjacent: pair on the "
                     "key calls left by non-maximum suppression within this radius [m], at "
                     "most one per key cluster; default: 0.1 for a camera model when --pair "
                     "is not given, else every node called key"),
        MethodOption("--held-key", "held_key", is_switch=True,
                     help="gnn, hanging cloth: arm 0 holds a key point (a corner; e.g. after "
                          "a regrasp by the lowest point): arm 1 takes a key call that shares "
                          "an edge with it (straight distance within the adjacent band)"),
        MIN_SEPARATION,
    ),
    context=("cloth_type", "state_kind"),
)

__all__ = ["DEFAULTS", "INPUTS", "GNNMethod"]
