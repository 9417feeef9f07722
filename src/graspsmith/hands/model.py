"""``HandModel``: one robot hand for grasp synthesis (FK, couplings, contact candidates,
collision spheres, surface points, palm frame, grasp-type masks). Its export to MuJoCo
(reduced MJCF, ``qpos``) is ``hand.export`` (:mod:`graspsmith.hands.export`); the build
pipeline that derives all of it from the spec is :mod:`graspsmith.hands.build`.

Frames: the hand root body gets a free pose (translation ``(B, 3)`` [m], rotation
``(B, 3, 3)``) in the object/world frame; every link-frame quantity is mapped through the
batched FK. Joint values are radians (hinge) or metres (slide).
"""

from __future__ import annotations

import logging
from pathlib import Path

import mujoco
import numpy as np
import torch

from graspsmith.backend import Backend, dispatch
from graspsmith.errors import HandModelError, ShapeError
from graspsmith.hands.build import HandData, prepare_hand
from graspsmith.hands.collision_geoms import CollisionGeoms
from graspsmith.hands.coupling import JointCoupling
from graspsmith.hands.export import MujocoExport
from graspsmith.hands.grasp_mask import GraspMask
from graspsmith.hands.kinematics import HandFK, KinematicTree
from graspsmith.hands.link_geometry import LinkGeometry
from graspsmith.hands.mjcf import ModelSource
from graspsmith.hands.point_kinematics import HandPoints, LinkVectorKinematics
from graspsmith.hands.self_collision import collidable_link_pairs, self_test_mask
from graspsmith.hands.spec import HandSpec
from graspsmith.ops import Op, register_op
from graspsmith.tensor_cfg import TensorCfg

log = logging.getLogger(__name__)


class HandModel:
    """A hand built from a :class:`HandSpec` (see ``load_hand``).

    Attributes:
        spec: the validated metadata.
        name: hand name.
        joint_names: (D,) independent joint names, the order of ``q``.
        all_joint_names: (J,) every joint of the reduced MuJoCo model (qpos order).
        link_names: (L,) link (body) names, root first.
        lower, upper: (D,) joint limits [rad or m] (narrowed so coupled joints stay in range).
        default_q, open_q: (D,) default and open configurations.
        model_path: the original MJCF/URDF file.
        source: ``{"package", "version", "file"}``.
        mj_model: compiled reduced MuJoCo model (root at the origin, no free joint).
        export: the reduced model as MJCF / ``MjSpec`` and the ``qpos`` map.
        collidable_link_pairs: (P, 2) int64 link pairs MuJoCo's collision filter collides
            (:func:`graspsmith.hands.self_collision.collidable_link_pairs`).
        self_test_mask: (Q, G) bool: the geom-based self-penetration term tests surface
            sample ``i`` against collision geom ``j`` (their links collide in MuJoCo).
        geom_shape: the collision geoms as tensors: (G,) long kind, (G, 3) size [m],
            (G, F, 4) hull planes, (G, 3) bounding-ball centre (geom frame) [m], (G,) its
            radius [m] (``collision_geoms``' arrays).
    """

    def __init__(self, spec: HandSpec, tensor_cfg: TensorCfg | None = None) -> None:
        self.spec = spec
        self.cfg = tensor_cfg or TensorCfg()
        data = prepare_hand(spec)
        self._source: ModelSource = data.source
        self.mj_model = data.mj_model
        m = self.mj_model
        self.all_joint_names = [m.joint(j).name for j in range(m.njnt)]
        root_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, spec.root_body)
        self.tree = KinematicTree(m, root_id, self.cfg)
        self.link_names = list(self.tree.link_names)
        self.coupling: JointCoupling = data.coupling
        self.export = MujocoExport(spec, data.source, data.rest_excludes, self.mj_model, self.coupling)
        self.joint_names = [self.all_joint_names[j] for j in self.coupling.independent]
        kw = self.cfg.kw
        self.lower = torch.tensor(self.coupling.lower, **kw)
        self.upper = torch.tensor(self.coupling.upper, **kw)
        self._validate_names()
        if spec.dof is not None and spec.dof != self.n_dof:
            raise HandModelError(f"{spec.yaml_path}: field 'dof': the spec states {spec.dof}, the built "
                                 f"hand has {self.n_dof} independent joints: {self.joint_names}")
        qpos0 = np.asarray(m.qpos0, dtype=np.float64)
        base = np.clip(qpos0[self.coupling.independent], self.coupling.lower, self.coupling.upper)
        self.default_q = torch.tensor(self._values(base, spec.default_q, "default_q"), **kw)
        self.open_q = torch.tensor(self._values(base, spec.open_q, "open_q"), **kw)
        self._build_geometry(data)
        self._masks: dict[str, GraspMask] = {}

    # ------------------------------------------------------------------ export (hand.export)
    def mujoco_spec(self, translation: np.ndarray | None = None,
                    rotation: np.ndarray | None = None) -> mujoco.MjSpec:
        """:meth:`MujocoExport.mujoco_spec <graspsmith.hands.export.MujocoExport.mujoco_spec>`."""
        return self.export.mujoco_spec(translation, rotation)

    def write_mujoco_xml(self, path: str | Path, translation: np.ndarray | None = None,
                         rotation: np.ndarray | None = None, assets_dir: str | None = None) -> Path:
        """:meth:`MujocoExport.write_xml <graspsmith.hands.export.MujocoExport.write_xml>`."""
        return self.export.write_xml(path, translation, rotation, assets_dir)

    def to_mujoco_qpos(self, q: torch.Tensor | np.ndarray) -> np.ndarray:
        """:meth:`MujocoExport.to_qpos <graspsmith.hands.export.MujocoExport.to_qpos>`."""
        return self.export.to_qpos(q)

    # ------------------------------------------------------------------ construction
    def _validate_names(self) -> None:
        s, where = self.spec, self.spec.yaml_path
        links = set(self.link_names)
        for ln, _ in s.contact_links:
            if ln not in links:
                raise HandModelError(f"{where}: field 'contact_links': no link {ln!r}; links: {self.link_names}")
        if s.palm_link not in links:
            raise HandModelError(f"{where}: field 'palm.link': no link {s.palm_link!r}; links: {self.link_names}")
        for finger, joints in s.fingers:
            for j in joints:
                if j not in self.all_joint_names:
                    raise HandModelError(
                        f"{where}: field 'fingers.{finger}': no joint {j!r}; joints: {self.all_joint_names}"
                    )

    def _values(self, base: np.ndarray, given: tuple[tuple[str, float], ...], fld: str) -> np.ndarray:
        out = base.copy()
        for name, v in given:
            if name not in self.joint_names:
                raise HandModelError(
                    f"{self.spec.yaml_path}: field '{fld}.{name}': not an independent joint; "
                    f"independent joints: {self.joint_names}"
                )
            k = self.joint_names.index(name)
            if not self.coupling.lower[k] - 1e-9 <= v <= self.coupling.upper[k] + 1e-9:
                raise HandModelError(
                    f"{self.spec.yaml_path}: field '{fld}.{name}': {v} outside the limits "
                    f"[{self.coupling.lower[k]:.4f}, {self.coupling.upper[k]:.4f}]"
                )
            out[k] = v
        return out

    def _build_geometry(self, data: HandData) -> None:
        kw = self.cfg.kw
        dev = kw["device"]
        self._link_geometry = data.link_geometry
        self._cand_link = torch.tensor(data.cand_link, dtype=torch.long, device=dev)
        self._cand_local = torch.tensor(data.cand_local, **kw)
        self._cand_nrm_local = torch.tensor(data.cand_normal, **kw)
        self._sph_link = torch.tensor(data.sph_link, dtype=torch.long, device=dev)
        self._sph_local = torch.tensor(data.sph_local, **kw)
        self._sph_radius = torch.tensor(data.sph_radius, **kw)
        self._surf_link = torch.tensor(data.surf_link, dtype=torch.long, device=dev)
        self._surf_local = torch.tensor(data.surf_local, **kw)
        self.self_collision_pairs = self._self_pairs()
        cg = data.collision
        self.collision_geoms: CollisionGeoms = cg
        G = cg.n_geoms
        self._geom_link = torch.tensor(cg.link, dtype=torch.long, device=dev)
        self._geom_pos = torch.tensor(cg.position, **kw)
        self._geom_axes_local = torch.tensor(cg.rotation, **kw)  # (G, 3, 3) columns = axes
        # The geom-based self-penetration tests: surface samples of each link against the
        # collision geoms of every link MuJoCo collides it with (hands.self_collision).
        self.collidable_link_pairs = collidable_link_pairs(self.mj_model, list(self.tree.body_ids))
        self.self_test_mask = torch.tensor(
            self_test_mask(self.collidable_link_pairs, data.surf_link, cg.link), device=dev)
        # the geoms' shapes as tensors, for that term's exact depths (the energy's dtype/device)
        self.geom_shape = (torch.tensor(cg.kind, dtype=torch.long, device=dev), torch.tensor(cg.size, **kw),
                           torch.tensor(cg.planes, **kw), torch.tensor(cg.bound_center, **kw),
                           torch.tensor(cg.bound_radius, **kw))
        # All of hand_points' vectors in one set, for the fused CPU kinematics: candidates,
        # their normals and link x-axes, sphere centres, surface samples, geom origins, and
        # the three axes of every geom.
        M, S, Q = len(data.cand_link), len(data.sph_link), len(data.surf_link)
        self._point_split = (M, M, M, S, Q, G, 3 * G)
        axes = cg.rotation.transpose(0, 2, 1).reshape(-1, 3)  # (3G, 3): axis k of geom g at 3g + k
        self._link_vectors = LinkVectorKinematics(
            self.tree,
            np.concatenate([data.cand_link, data.cand_link, data.cand_link, data.sph_link, data.surf_link,
                            cg.link, np.repeat(cg.link, 3)]),
            np.concatenate([data.cand_local, data.cand_normal, np.tile([1.0, 0.0, 0.0], (M, 1)),
                            data.sph_local, data.surf_local, cg.position, axes]),
            np.concatenate([np.ones(M, bool), np.zeros(2 * M, bool), np.ones(S + Q + G, bool),
                            np.zeros(3 * G, bool)]),
        )

    def _self_pairs(self) -> torch.Tensor:
        link = self._sph_link.cpu().numpy()
        parent = self.tree.parent
        rad = self._sph_radius.detach().cpu().numpy().astype(np.float64)
        S = len(link)
        ii, jj = np.triu_indices(S, k=1)
        la, lb = link[ii], link[jj]
        adjacent = (la == lb) | (np.asarray(parent)[la] == lb) | (np.asarray(parent)[lb] == la)
        keep = ~adjacent
        for q in (self.default_q, self.open_q):
            centres = self.collision_spheres(self.forward_kinematics(
                self.lower.new_zeros(1, 3), torch.eye(3, **self.cfg.kw)[None], q[None]))[0][0]
            c = centres.detach().cpu().numpy().astype(np.float64)
            dist = np.linalg.norm(c[ii] - c[jj], axis=1)
            keep &= dist > rad[ii] + rad[jj]
        return torch.tensor(np.stack([ii[keep], jj[keep]], axis=1), dtype=torch.long,
                            device=self.cfg.kw["device"]).reshape(-1, 2)

    # ------------------------------------------------------------------ properties
    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def n_dof(self) -> int:
        return len(self.joint_names)

    @property
    def n_links(self) -> int:
        return len(self.link_names)

    @property
    def n_candidates(self) -> int:
        return int(self._cand_link.shape[0])

    @property
    def n_spheres(self) -> int:
        return int(self._sph_link.shape[0])

    @property
    def model_path(self) -> Path:
        return self._source.file

    @property
    def source(self) -> dict:
        return self._source.as_dict()

    @property
    def candidate_links(self) -> torch.Tensor:
        """(M,) long link index of each contact candidate."""
        return self._cand_link

    @property
    def sphere_links(self) -> torch.Tensor:
        """(S,) long link index of each collision sphere."""
        return self._sph_link

    @property
    def sphere_radii(self) -> torch.Tensor:
        """(S,) sphere radii [m]."""
        return self._sph_radius

    @property
    def link_geometry(self) -> dict[int, LinkGeometry]:
        """Link index -> sampled convex geometry (numpy, link frame)."""
        return self._link_geometry

    # ------------------------------------------------------------------ joint limits
    def clamp(self, q: torch.Tensor) -> torch.Tensor:
        """``q`` projected onto the joint box ``[lower, upper]``.

        Args:
            q: (..., D) independent joint values [rad or m], any dtype/device.
        Returns:
            (..., D) the nearest values within the limits (same dtype/device as ``q``).
        """
        lo, hi = self.lower.to(q), self.upper.to(q)
        return torch.minimum(torch.maximum(q, lo), hi)

    def limit_violation(self, q: torch.Tensor) -> torch.Tensor:
        """(...,) how far each configuration ``q`` (..., D) lies outside the joint limits
        [rad or m]: the largest excess over ``lower``/``upper`` of its joints, 0 inside."""
        lo, hi = self.lower.to(q), self.upper.to(q)
        return torch.maximum(lo - q, q - hi).clamp_min(0.0).amax(-1)

    # ------------------------------------------------------------------ kinematics
    def _check_q(self, q: torch.Tensor) -> None:
        if q.ndim != 2 or q.shape[1] != self.n_dof:
            raise ShapeError(f"{self.name}: q must have shape (B, {self.n_dof}), got {tuple(q.shape)}")

    def forward_kinematics(self, translation: torch.Tensor, rotation: torch.Tensor,
                           q: torch.Tensor) -> HandFK:
        """Batched FK.

        Args:
            translation: (B, 3) root position, object/world frame [m].
            rotation: (B, 3, 3) root orientation, object/world frame.
            q: (B, D) independent joint values [rad or m].
        Returns:
            :class:`HandFK`: ``link_rot`` (B, L, 3, 3), ``link_pos`` (B, L, 3) [m].
        """
        self._check_q(q)
        return self.tree.forward(translation, rotation, self.coupling.full(q))

    def hand_points(self, translation: torch.Tensor, rotation: torch.Tensor,
                    q: torch.Tensor, backend: Backend = "auto") -> HandPoints:
        """Contact candidates (with normals and link x-axes), sphere centres and surface
        samples in the world, differentiable w.r.t. the pose.

        The compiled backend is one fused pass
        (:class:`~graspsmith.hands.point_kinematics.LinkVectorKinematics`, CPU) that replaces
        :meth:`forward_kinematics` + :meth:`contact_candidates` + :meth:`collision_spheres`
        + :meth:`surface_points`, its torch twin (any device); see :mod:`graspsmith.backend`.

        Args:
            translation: (B, 3) root position [m]; rotation: (B, 3, 3) root orientation;
                q: (B, D) independent joints [rad or m]; object/world frame.
            backend: ``"auto"`` | ``"compiled"`` | ``"torch"``.
        """
        self._check_q(q)
        return dispatch(HAND_POINTS, backend, translation.device)(
            self, translation, rotation, self.coupling.full(q))

    def _hand_points_fused(self, translation: torch.Tensor, rotation: torch.Tensor,
                           joints: torch.Tensor) -> HandPoints:
        """:meth:`hand_points` by the fused compiled pass; ``joints``: (B, J) every joint."""
        B = translation.shape[0]
        cand, nrm, xaxis, centers, surf, g_origin, axes = self._link_vectors(
            translation, rotation, joints).split(self._point_split, dim=1)
        return HandPoints(cand, nrm, xaxis, centers, surf, g_origin,
                          axes.reshape(B, -1, 3, 3).transpose(-1, -2))

    def _hand_points_fk(self, translation: torch.Tensor, rotation: torch.Tensor,
                        joints: torch.Tensor) -> HandPoints:
        """:meth:`hand_points` through the torch forward kinematics (any device)."""
        fk = self.tree.forward(translation, rotation, joints)
        cand, nrm = self.contact_candidates(fk)
        xaxis = fk.link_rot.index_select(1, self._cand_link)[..., :, 0]
        g_origin, g_axes = self.geom_frames(fk)
        return HandPoints(cand, nrm, xaxis, self.collision_spheres(fk)[0], self.surface_points(fk),
                          g_origin, g_axes)

    def geom_frames(self, fk: HandFK) -> tuple[torch.Tensor, torch.Tensor]:
        """The collision geoms' frames in the world.

        Returns:
            origins (B, G, 3) [m] and axes (B, G, 3, 3) (columns), object/world frame, in the
            order of ``collision_geoms``.
        """
        return (fk.to_world(self._geom_link, self._geom_pos),
                fk.link_rot.index_select(1, self._geom_link) @ self._geom_axes_local)

    def contact_candidates(self, fk: HandFK) -> tuple[torch.Tensor, torch.Tensor]:
        """Contact candidates in the world.

        Returns:
            points (B, M, 3) [m] and outward unit normals (B, M, 3), object/world frame.
        """
        return fk.to_world(self._cand_link, self._cand_local), fk.rotate(self._cand_link, self._cand_nrm_local)

    def grasp_mask(self, grasp_type: str) -> GraspMask:
        """The candidates and frozen joints of ``grasp_type`` (validated here, once).

        Raises:
            ConfigError: an unknown grasp type, or one the hand's spec does not list.
        """
        self.spec.check_grasp_type(grasp_type)
        if grasp_type not in self._masks:
            self._masks[grasp_type] = self._make_grasp_mask(grasp_type)
        return self._masks[grasp_type]

    def _make_grasp_mask(self, grasp_type: str) -> GraspMask:
        allowed = set(self.spec.grasp_links(grasp_type))
        links = {self.link_names.index(x) for x in allowed}
        cand = torch.tensor([int(i) in links for i in self._cand_link.tolist()], dtype=torch.bool,
                            device=self._cand_link.device)
        fl = self.finger_links()
        frozen: set[str] = set()
        for finger, joints in self.spec.fingers:
            if not allowed & set(fl[finger]):
                frozen.update(joints)
        frozen_q = torch.tensor([j in frozen for j in self.joint_names], dtype=torch.bool,
                                device=self.lower.device)
        return GraspMask(grasp_type, tuple(x for x in self.link_names if x in allowed), cand, frozen_q)

    def finger_links(self) -> dict[str, list[str]]:
        """Finger -> links moved by its joints, or by joints coupled to them (the joints'
        bodies and their subtrees)."""
        m = self.mj_model
        out: dict[str, list[str]] = {}
        for finger, joints in self.spec.fingers:
            listed = {self.all_joint_names.index(j) for j in joints}
            roots = {self.coupling.root_of(j) for j in listed}
            moved_by = listed | {j for j in range(m.njnt) if self.coupling.root_of(j) in roots}
            owner = {self.link_names.index(m.body(int(m.jnt_bodyid[j])).name) for j in moved_by}
            moved = set()
            for i in range(self.n_links):
                k = i
                while k >= 0:
                    if k in owner:
                        moved.add(i)
                        break
                    k = self.tree.parent[k]
            out[finger] = [self.link_names[i] for i in sorted(moved)]
        return out

    def collision_spheres(self, fk: HandFK) -> tuple[torch.Tensor, torch.Tensor]:
        """Sphere centres (B, S, 3) [m] in the world and radii (S,) [m]."""
        return fk.to_world(self._sph_link, self._sph_local), self._sph_radius

    def surface_points(self, fk: HandFK) -> torch.Tensor:
        """Hand surface samples (B, Q, 3) [m] in the world (for hand->object penetration)."""
        return fk.to_world(self._surf_link, self._surf_local)

    def palm_frame(self, fk: HandFK) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Palm point (B, 3) [m], unit palm normal (B, 3), unit up axis (B, 3) orthogonal to it."""
        i = self.link_names.index(self.spec.palm_link)
        R, p = fk.link_rot[:, i], fk.link_pos[:, i]
        o = torch.tensor(self.spec.palm_origin, dtype=R.dtype, device=R.device)
        a = torch.nn.functional.normalize(
            torch.tensor(self.spec.palm_approach, dtype=R.dtype, device=R.device), dim=0)
        u = torch.tensor(self.spec.palm_up, dtype=R.dtype, device=R.device)
        u = torch.nn.functional.normalize(u - (u @ a) * a, dim=0)
        return p + R @ o, R @ a, R @ u

    def summary(self) -> dict:
        """A JSON-able description (for ``graspsmith hands --load``)."""
        return {
            "name": self.name,
            "dof": self.n_dof,
            "grasp_types": list(self.spec.supported_grasp_types),
            "joints_in_file": self.export.joints_in_file(),
            "joints_reduced": self.mj_model.njnt,
            "links": self.n_links,
            "contact_candidates": self.n_candidates,
            "spheres": self.n_spheres,
            "self_collision_pairs": int(self.self_collision_pairs.shape[0]),
            "collidable_link_pairs": int(self.collidable_link_pairs.shape[0]),
            "surface_points": int(self._surf_link.shape[0]),
            "source": self.source,
            "spec": str(self.spec.yaml_path),
        }




#: The hand's world-frame vectors (candidates, normals, link x-axes, sphere centres, surface
#: samples, geom frames) for ``(hand, translation (B, 3) [m], rotation (B, 3, 3),
#: joints (B, J))``: the fused compiled pass, or torch forward kinematics.
HAND_POINTS = register_op(Op(
    "hands.hand_points", compiled=HandModel._hand_points_fused, reference=HandModel._hand_points_fk,
    doc="(hand, translation (B,3) [m], rotation (B,3,3), joints (B,J)) -> HandPoints, world frame"))

__all__ = ["HAND_POINTS", "HandModel"]
