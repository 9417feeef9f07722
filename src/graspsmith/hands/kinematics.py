"""Batched, differentiable forward kinematics built from MuJoCo's compiled model.

The kinematic tree is read from the compiled ``MjModel`` (``body_parentid``, ``body_pos``,
``body_quat``, ``jnt_axis``, ``jnt_pos``, ``qpos0``), so it matches ``mj_kinematics`` exactly:
a body's frame is its parent's frame times the fixed offset ``(body_pos, body_quat)``, then
each of its joints in order: a hinge rotates by ``q - qpos0`` about ``jnt_axis`` through the
anchor ``jnt_pos``, a slide translates by ``(q - qpos0) * jnt_axis``. Bodies are processed
level by level (all bodies of one depth in one batched op).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import torch

from graspsmith.errors import HandModelError, ShapeError
from graspsmith.tensor_cfg import TensorCfg


@dataclass
class HandFK:
    """Link poses of a batch of hand configurations.

    Attributes:
        link_rot: (B, L, 3, 3) link orientations in the object/world frame.
        link_pos: (B, L, 3) link origins in the object/world frame [m].
        joints: (B, J) all joint values (after couplings) [rad or m].
    """

    link_rot: torch.Tensor
    link_pos: torch.Tensor
    joints: torch.Tensor

    @property
    def batch_size(self) -> int:
        return int(self.link_pos.shape[0])

    def to_world(self, link_index: torch.Tensor, local: torch.Tensor) -> torch.Tensor:
        """Map points given in their link frames to the world frame.

        Args:
            link_index: (N,) long, link of each point.
            local: (N, 3) points in their link frame [m].
        Returns:
            (B, N, 3) points in the object/world frame [m].
        """
        R = torch.index_select(self.link_rot, 1, link_index)  # (B, N, 3, 3)
        p = torch.index_select(self.link_pos, 1, link_index)
        return (R @ local[None, :, :, None]).squeeze(-1) + p

    def rotate(self, link_index: torch.Tensor, local: torch.Tensor) -> torch.Tensor:
        """Rotate (N, 3) link-frame directions to the world: (B, N, 3)."""
        R = torch.index_select(self.link_rot, 1, link_index)
        return (R @ local[None, :, :, None]).squeeze(-1)


def _quat_to_mat_np(q: np.ndarray) -> np.ndarray:
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(q, dtype=np.float64))
    return out.reshape(3, 3)


class KinematicTree:
    """Torch FK of the root body's subtree of a compiled MuJoCo model.

    Attributes:
        body_ids: (L,) MuJoCo body ids of the links, root first (MuJoCo order).
        link_names: (L,) body names.
        parent: (L,) index of each link's parent link (-1 for the root).
    """

    def __init__(self, m: mujoco.MjModel, root_body: int, tensor_cfg: TensorCfg) -> None:
        self.cfg = tensor_cfg
        ids = [root_body]
        for b in range(root_body + 1, m.nbody):
            if int(m.body_parentid[b]) in ids:
                ids.append(b)
        self.body_ids = ids
        self.link_names = [m.body(b).name for b in ids]
        index = {b: i for i, b in enumerate(ids)}
        self.parent = [-1] + [index[int(m.body_parentid[b])] for b in ids[1:]]
        L = len(ids)
        depth = [0] * L
        for i in range(1, L):
            depth[i] = depth[self.parent[i]] + 1
        max_j = max(int(m.body_jntnum[b]) for b in ids)
        J = m.njnt
        # fixed offsets (the root's own offset is replaced by the free root pose)
        R0 = np.zeros((L, 3, 3))
        p0 = np.zeros((L, 3))
        for i, b in enumerate(ids):
            if i == 0:
                R0[i] = np.eye(3)
            else:
                R0[i] = _quat_to_mat_np(m.body_quat[b])
                p0[i] = m.body_pos[b]
        # joint slots per body, padded with a dummy slot pointing at a zero column (index J)
        slot_j = np.full((L, max(max_j, 1)), J, dtype=np.int64)
        axis = np.zeros((L, max(max_j, 1), 3))
        axis[..., 2] = 1.0
        anchor = np.zeros((L, max(max_j, 1), 3))
        is_slide = np.zeros((L, max(max_j, 1)), dtype=bool)
        ref = np.zeros(J + 1)
        for i, b in enumerate(ids):
            for s, j in enumerate(range(int(m.body_jntadr[b]), int(m.body_jntadr[b] + m.body_jntnum[b]))):
                jt = m.jnt_type[j]
                if int(jt) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                    raise HandModelError(f"joint {m.joint(j).name!r}: only hinge and slide joints are supported")
                slot_j[i, s] = j
                axis[i, s] = m.jnt_axis[j]
                anchor[i, s] = m.jnt_pos[j]
                is_slide[i, s] = jt == mujoco.mjtJoint.mjJNT_SLIDE
                ref[j] = m.qpos0[int(m.jnt_qposadr[j])]
        self.n_joints = J
        #: float64 copies of the tree's constants (for compiled kernels, e.g.
        #: :class:`graspsmith.hands.point_kinematics.LinkVectorKinematics`).
        self.numpy_arrays = {
            "R0": R0, "p0": p0, "slot_j": slot_j, "axis": axis, "anchor": anchor,
            "is_slide": is_slide, "ref": ref,
        }
        self.levels: list[torch.Tensor] = []
        for dlev in range(1, max(depth) + 1):
            idx = [i for i in range(L) if depth[i] == dlev]
            self.levels.append(torch.tensor(idx, dtype=torch.long, device=tensor_cfg.kw["device"]))
        kw = tensor_cfg.kw
        self._R0 = torch.tensor(R0, **kw)
        self._p0 = torch.tensor(p0, **kw)
        self._slot_j = torch.tensor(slot_j, device=kw["device"])
        self._axis = torch.tensor(axis, **kw)
        self._anchor = torch.tensor(anchor, **kw)
        self._slide = torch.tensor(is_slide, device=kw["device"])
        self._ref = torch.tensor(ref, **kw)
        self._K = self._skew(self._axis)  # (L, S, 3, 3)
        self._KK = self._K @ self._K
        self._ref_slots = self._ref[self._slot_j]  # (L, S)
        self._eye = torch.eye(3, **kw)
        self._any_slide = bool(is_slide.any())
        order = [0] + [i for lev in self.levels for i in lev.tolist()]
        pos_in_cat = {link: k for k, link in enumerate(order)}
        dev = kw["device"]
        prev = [[0]] + [lev.tolist() for lev in self.levels]
        self._level_parents_prev = [
            torch.tensor([prev[d].index(self.parent[i]) for i in lev.tolist()], dtype=torch.long, device=dev)
            for d, lev in enumerate(self.levels)
        ]
        self._inv_order = torch.tensor([pos_in_cat[i] for i in range(L)], dtype=torch.long, device=dev)

    @staticmethod
    def _skew(a: torch.Tensor) -> torch.Tensor:
        x, y, z = a.unbind(-1)
        zero = torch.zeros_like(x)
        return torch.stack([zero, -z, y, z, zero, -x, -y, x, zero], -1).reshape(a.shape[:-1] + (3, 3))

    def _joint_transforms(self, joints: torch.Tensor):
        """Compose every link's joint transforms: (B, L, 3, 3), (B, L, 3) in the body frame."""
        B = joints.shape[0]
        L, S = self._slot_j.shape
        jpad = torch.cat([joints, joints.new_zeros(B, 1)], dim=1)  # (B, J+1)
        theta = torch.index_select(jpad, 1, self._slot_j.reshape(-1)).reshape(B, L, S) - self._ref_slots
        K, KK = self._K, self._KK  # (L, S, 3, 3)
        hinge_theta = torch.where(self._slide, torch.zeros_like(theta), theta) if self._any_slide else theta
        s = torch.sin(hinge_theta)[..., None, None]
        c = torch.cos(hinge_theta)[..., None, None]
        Rj = self._eye + s * K + (1 - c) * KK  # (B, L, S, 3, 3)
        # hinge: p = a - R a ; slide: p = theta * axis
        pj = self._anchor - (Rj @ self._anchor[..., None]).squeeze(-1)
        if self._any_slide:
            pj = torch.where(self._slide[..., None], theta[..., None] * self._axis, pj)  # (B, L, S, 3)
        R = Rj[:, :, 0]
        p = pj[:, :, 0]
        for k in range(1, S):
            p = p + (R @ pj[:, :, k, :, None]).squeeze(-1)
            R = R @ Rj[:, :, k]
        return R, p

    def forward(self, translation: torch.Tensor, rotation: torch.Tensor, joints: torch.Tensor) -> HandFK:
        """Link poses for root poses and full joint vectors.

        Args:
            translation: (B, 3) root position in the object/world frame [m].
            rotation: (B, 3, 3) root orientation in the object/world frame.
            joints: (B, J) all joint values [rad or m] (after couplings).
        Returns:
            :class:`HandFK` with (B, L, 3, 3) rotations and (B, L, 3) positions.
        """
        B = translation.shape[0]
        if translation.shape != (B, 3) or rotation.shape != (B, 3, 3) or joints.shape != (B, self.n_joints):
            raise ShapeError(
                f"FK expects translation (B,3), rotation (B,3,3), joints (B,{self.n_joints}); got "
                f"{tuple(translation.shape)}, {tuple(rotation.shape)}, {tuple(joints.shape)}"
            )
        # local transforms of every link at once: fixed offset, then its joints
        Rj, pj = self._joint_transforms(joints)  # (B, L, 3, 3), (B, L, 3)
        R_loc = self._R0 @ Rj
        p_loc = self._p0 + (self._R0 @ pj[..., None]).squeeze(-1)
        R_root = rotation @ R_loc[:, 0]
        p_root = translation + (rotation @ p_loc[:, 0, :, None]).squeeze(-1)
        # level by level; a link's parent is always in the previous level
        Rs, ps = [R_root[:, None]], [p_root[:, None]]
        for links, parents in zip(self.levels, self._level_parents_prev, strict=True):
            # index_select: its backward (index_add) is much faster on CPU than advanced indexing
            Rp = torch.index_select(Rs[-1], 1, parents)  # (B, n, 3, 3)
            pp = torch.index_select(ps[-1], 1, parents)  # (B, n, 3)
            Rl = torch.index_select(R_loc, 1, links)
            pl = torch.index_select(p_loc, 1, links)
            Rs.append(Rp @ Rl)
            ps.append(pp + (Rp @ pl[..., None]).squeeze(-1))
        Rcat = torch.cat(Rs, dim=1)  # (B, L, 3, 3) in level order
        pcat = torch.cat(ps, dim=1)
        return HandFK(torch.index_select(Rcat, 1, self._inv_order),
                      torch.index_select(pcat, 1, self._inv_order), joints)


__all__ = ["HandFK", "KinematicTree"]
