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
        R = self.link_rot[:, link_index]  # (B, N, 3, 3)
        return (R @ local[None, :, :, None]).squeeze(-1) + self.link_pos[:, link_index]

    def rotate(self, link_index: torch.Tensor, local: torch.Tensor) -> torch.Tensor:
        """Rotate (N, 3) link-frame directions to the world: (B, N, 3)."""
        return (self.link_rot[:, link_index] @ local[None, :, :, None]).squeeze(-1)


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
        self.levels: list[torch.Tensor] = []
        self.level_parents: list[torch.Tensor] = []
        for dlev in range(1, max(depth) + 1):
            idx = [i for i in range(L) if depth[i] == dlev]
            self.levels.append(torch.tensor(idx, dtype=torch.long, device=tensor_cfg.kw["device"]))
            self.level_parents.append(torch.tensor([self.parent[i] for i in idx], dtype=torch.long,
                                                   device=tensor_cfg.kw["device"]))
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
        self._has_root_joints = int(m.body_jntnum[root_body]) > 0
        order = [0] + [i for lev in self.levels for i in lev.tolist()]
        pos_in_cat = {link: k for k, link in enumerate(order)}
        dev = kw["device"]
        self._level_parents_cat = [
            torch.tensor([pos_in_cat[self.parent[i]] for i in lev.tolist()], dtype=torch.long, device=dev)
            for lev in self.levels
        ]
        self._inv_order = torch.tensor([pos_in_cat[i] for i in range(L)], dtype=torch.long, device=dev)

    @staticmethod
    def _skew(a: torch.Tensor) -> torch.Tensor:
        x, y, z = a.unbind(-1)
        zero = torch.zeros_like(x)
        return torch.stack([zero, -z, y, z, zero, -x, -y, x, zero], -1).reshape(a.shape[:-1] + (3, 3))

    def _joint_transforms(self, joints: torch.Tensor, links: torch.Tensor):
        """Compose the joint transforms of ``links``: (B, n, 3, 3), (B, n, 3) in body frame."""
        B = joints.shape[0]
        jpad = torch.cat([joints, joints.new_zeros(B, 1)], dim=1)  # (B, J+1)
        slots = self._slot_j[links]  # (n, S)
        theta = jpad[:, slots] - self._ref[slots]  # (B, n, S)
        K, KK = self._K[links], self._KK[links]  # (n, S, 3, 3)
        slide = self._slide[links]  # (n, S)
        hinge_theta = torch.where(slide, torch.zeros_like(theta), theta)
        s = torch.sin(hinge_theta)[..., None, None]
        c = torch.cos(hinge_theta)[..., None, None]
        eye = torch.eye(3, dtype=joints.dtype, device=joints.device)
        Rj = eye + s * K + (1 - c) * KK  # (B, n, S, 3, 3)
        anchor = self._anchor[links]  # (n, S, 3)
        axis = self._axis[links]
        # hinge: p = a - R a ; slide: p = theta * axis
        p_h = anchor - (Rj @ anchor[..., None]).squeeze(-1)
        p_s = theta[..., None] * axis
        pj = torch.where(slide[..., None], p_s, p_h)  # (B, n, S, 3)
        R = Rj[:, :, 0]
        p = pj[:, :, 0]
        for k in range(1, Rj.shape[2]):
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
        if self._has_root_joints:
            root = torch.zeros(1, dtype=torch.long, device=translation.device)
            Rj, pj = self._joint_transforms(joints, root)
            R_root = rotation @ Rj[:, 0]
            p_root = translation + (rotation @ pj[:, 0, :, None]).squeeze(-1)
        else:
            R_root, p_root = rotation, translation
        # links are produced level by level and concatenated (concat order = self._order)
        Rcat = R_root[:, None]
        pcat = p_root[:, None]
        for links, parents in zip(self.levels, self._level_parents_cat, strict=True):
            Rp = Rcat[:, parents]  # (B, n, 3, 3)
            pp = pcat[:, parents]  # (B, n, 3)
            Rb = Rp @ self._R0[links]
            pb = pp + (Rp @ self._p0[links][..., None]).squeeze(-1)
            Rj, pj = self._joint_transforms(joints, links)
            Rcat = torch.cat([Rcat, Rb @ Rj], dim=1)
            pcat = torch.cat([pcat, pb + (Rb @ pj[..., None]).squeeze(-1)], dim=1)
        return HandFK(Rcat[:, self._inv_order], pcat[:, self._inv_order], joints)


__all__ = ["HandFK", "KinematicTree"]
