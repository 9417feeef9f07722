"""Initial grasps: the palm 5-10 cm outside the object's inflated convex hull, facing it.

Follows the method of the GraspQP/DexGraspNet papers (not their code): points are spread
over the inflated hull by farthest-point sampling, the palm is placed along the outward
normal, its approach axis points at the hull, with a random roll and a small tilt; joints
are drawn near the hand's default pose; contact indices are drawn among the candidates
allowed for the grasp type.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import torch
import trimesh

from graspsmith.errors import ConfigError
from graspsmith.geometry.rotations import axis_angle_to_matrix, matrix_to_rot6d
from graspsmith.geometry.sampling import farthest_point_sampling
from graspsmith.rigid.optimize.init_cfg import InitCfg
from graspsmith.rigid.pose import HandPose

if TYPE_CHECKING:
    from graspsmith.hands.grasp_mask import GraspMask
    from graspsmith.hands.model import HandModel
    from graspsmith.objects.object_model import ObjectModel


class GraspInitializer:
    """Draws initial hand poses and contact indices for one hand, object and grasp type.

    Args:
        hand: the hand.
        obj: the object (same device/dtype as the hand).
        mask: the grasp type's candidates and frozen joints (``hand.grasp_mask(type)``).
        n_contacts: contacts per grasp (C).
        cfg: initialisation settings.
    """

    def __init__(self, hand: HandModel, obj: ObjectModel, mask: GraspMask, n_contacts: int,
                 cfg: InitCfg | None = None) -> None:
        self.hand, self.obj, self.cfg = hand, obj, cfg or InitCfg()
        self.n_contacts = n_contacts
        kw: dict[str, Any] = {"dtype": hand.lower.dtype, "device": hand.lower.device}
        self.kw = kw
        hull = trimesh.Trimesh(
            np.asarray(obj.hull_vertices.detach().cpu(), dtype=np.float64),
            obj.hull_faces.detach().cpu().numpy(),
            process=True,
        )
        hull.fix_normals()
        self.hull = hull
        self.allowed = mask.allowed
        if n_contacts > len(self.allowed):
            raise ConfigError(
                f"{n_contacts} contacts per grasp exceed the {len(self.allowed)} contact "
                f"candidates of hand {hand.name!r} for {mask.grasp_type!r} grasps; use at most "
                f"{len(self.allowed)}"
            )
        self.frozen = mask.frozen_joints
        # Palm frame in the hand root frame at the default joint pose.
        eye = torch.eye(3, **kw).unsqueeze(0)
        fk = hand.forward_kinematics(torch.zeros(1, 3, **kw), eye, hand.default_q.unsqueeze(0))
        o, a, u = hand.palm_frame(fk)
        a = torch.nn.functional.normalize(a[0], dim=0)
        u = torch.nn.functional.normalize(u[0] - (u[0] @ a) * a, dim=0)
        self.palm_origin = o[0]
        self.basis_hand = torch.stack([a, u, torch.linalg.cross(a, u)], dim=-1)  # columns

    def sample(self, n: int, generator: torch.Generator) -> tuple[HandPose, torch.Tensor]:
        """Draw ``n`` initial grasps.

        Args:
            n: how many.
            generator: torch random generator (the only source of randomness).
        Returns:
            ``(pose, contact_idx)`` with pose tensors (n, ·) and contact_idx (n, C) long.
        """
        cfg, kw = self.cfg, self.kw
        seed = int(torch.randint(0, 2**31 - 1, (1,), generator=generator))
        m = max(n * cfg.surface_oversample, 64)
        pts, face = trimesh.sample.sample_surface(self.hull, m, seed=seed)
        nrm = self.hull.face_normals[face]
        pts = pts + cfg.hull_inflation * nrm
        sel = farthest_point_sampling(pts, n, seed=seed)
        if len(sel) < n:
            sel = np.resize(sel, n)
        p = torch.as_tensor(pts[sel], **kw)
        n_out = torch.as_tensor(nrm[sel], **kw)

        # World basis: approach = -n_out, up = random perpendicular rotated by the roll.
        a_w = -n_out
        helper = torch.where(
            (a_w[:, 2:3].abs() < 0.9), torch.tensor([0.0, 0.0, 1.0], **kw), torch.tensor([1.0, 0.0, 0.0], **kw)
        )
        u_w = torch.nn.functional.normalize(torch.linalg.cross(a_w, helper), dim=-1)
        roll = (torch.rand(n, generator=generator, **kw) * 2 - 1) * cfg.roll_range
        u_w = (axis_angle_to_matrix(a_w, roll) @ u_w.unsqueeze(-1)).squeeze(-1)
        b_w = torch.stack([a_w, u_w, torch.linalg.cross(a_w, u_w)], dim=-1)
        R = b_w @ self.basis_hand.T.unsqueeze(0)
        # Small tilts of the approach about the two perpendicular axes.
        for axis in (u_w, torch.linalg.cross(a_w, u_w)):
            ang = (torch.rand(n, generator=generator, **kw) * 2 - 1) * cfg.tilt_range
            R = axis_angle_to_matrix(axis, ang) @ R
        dist = cfg.distance_lower + (cfg.distance_upper - cfg.distance_lower) * torch.rand(n, generator=generator, **kw)
        palm_target = p + dist.unsqueeze(-1) * n_out
        translation = palm_target - (R @ self.palm_origin.view(1, 3, 1)).squeeze(-1)

        q = self._sample_joints(n, generator)
        pick = torch.randint(0, len(self.allowed), (n, self.n_contacts), generator=generator, device=self.allowed.device)
        contact_idx = self.allowed[pick]
        return HandPose(translation, matrix_to_rot6d(R), q), contact_idx

    def _sample_joints(self, n: int, generator: torch.Generator) -> torch.Tensor:
        h, kw = self.hand, self.kw
        lo, hi = h.lower, h.upper
        mu = h.clamp(h.default_q)
        sigma = self.cfg.jitter * (hi - lo)
        # Truncated normal by rejection-free inverse CDF.
        normal = torch.distributions.Normal(torch.zeros((), **kw), torch.ones((), **kw))
        safe = sigma.clamp_min(1e-12)
        a = normal.cdf((lo - mu) / safe)
        b = normal.cdf((hi - mu) / safe)
        u = torch.rand(n, len(mu), generator=generator, **kw)
        z = normal.icdf((a + u * (b - a)).clamp(1e-7, 1 - 1e-7))
        q = h.clamp(torch.where(sigma > 0, mu + safe * z, mu.expand(n, -1)))
        return torch.where(self.frozen, h.open_q.expand(n, -1), q)


__all__ = ["GraspInitializer"]
