"""The full GraspQP energy ``E = w_fc E_FC + w_dis E_dis + w_pen E_pen + w_spen E_spen + w_joints E_joints``."""

from __future__ import annotations

import copy
from dataclasses import replace
from typing import TYPE_CHECKING

import torch

from graspsmith.geometry.point_clusters import PointClusters
from graspsmith.rigid.energy.distance import contact_distance_energy
from graspsmith.rigid.energy.force_closure import force_closure_energy
from graspsmith.rigid.energy.joints import joint_limit_energy
from graspsmith.rigid.energy.penetration import (
    hand_in_hand_energy,
    hand_in_object_energy,
    object_in_geoms_energy,
    object_in_hand_energy,
    self_penetration_energy,
)
from graspsmith.rigid.energy.terms import EnergyTerms
from graspsmith.rigid.energy.total_cfg import EnergyWeights, GraspEnergyCfg
from graspsmith.rigid.pose import HandPose

if TYPE_CHECKING:
    from graspsmith.hands.model import HandModel
    from graspsmith.objects.object_model import ObjectModel

class GraspEnergy:
    """Evaluates the full energy of a batch of grasps of one hand on one object.

    Args:
        hand: the hand.
        obj: the object (same device/dtype as the hand).
        cfg: the energy configuration (its ``backend`` reaches every term).
    """

    def __init__(self, hand: HandModel, obj: ObjectModel, cfg: GraspEnergyCfg | None = None) -> None:
        self.hand = hand
        self.obj = obj
        self.cfg = cfg or GraspEnergyCfg()
        pts = obj.surface_points
        n = min(self.cfg.n_object_points, pts.shape[0])
        # Deterministic, evenly spread subset (the samples are already roughly uniform).
        idx = torch.linspace(0, pts.shape[0] - 1, n).round().long()
        # Grouped into bounding-ball clusters (and stored in cluster order), so that the
        # object-in-hand term only looks at points near each hand sphere.
        self.object_clusters = PointClusters.build(
            pts[idx].detach().cpu().to(torch.float64).numpy(), max(1, round(n**0.5))
        )
        self.object_points = torch.as_tensor(
            self.object_clusters.points, dtype=pts.dtype, device=pts.device
        )
        self.center = obj.center

    def __call__(self, pose: HandPose, contact_idx: torch.Tensor) -> EnergyTerms:
        """Energies of ``pose`` with contacts at candidate indices ``contact_idx`` (B, C)."""
        hand, w, backend = self.hand, self.cfg.weights, self.cfg.backend
        hp = hand.hand_points(pose.translation, pose.rotation, pose.q, backend)
        gather = contact_idx.unsqueeze(-1).expand(-1, -1, 3)
        cp = hp.candidates.gather(1, gather)
        cn_hand = hp.candidate_normals.gather(1, gather)

        sd = self.obj.signed_distance(cp, backend)
        e_dis = contact_distance_energy(sd.distance, sd.normal, cn_hand)
        # Orient each friction cone by its contact link's x-axis, so E_FC turns with the hand
        # (the energy is invariant under a common rigid motion of hand and object).
        ref = hp.candidate_xaxis.gather(1, gather)
        fc = force_closure_energy(cp, sd.normal, self.center, self.cfg.force_closure, tangent_reference=ref,
                                  backend=backend)

        centers, radii = hp.sphere_centers, hand.sphere_radii
        if self.cfg.penetration == "geoms":
            e_pen = object_in_geoms_energy(self.object_points, hp.geom_origin, hp.geom_axes,
                                           hand.collision_geoms, self.object_clusters)
            if self.cfg.hand_sdf == "exact":
                e_pen = e_pen + self._hand_in_object_exact(hp.surface_points)
            else:
                e_pen = e_pen + hand_in_object_energy(self.obj.signed_distance_grid(hp.surface_points, backend=backend))
        else:
            e_pen = object_in_hand_energy(self.object_points, centers, radii, self.object_clusters, backend)
            e_pen = e_pen + hand_in_object_energy(
                self.obj.signed_distance_grid(hp.surface_points, backend=backend))
        e_spen = self_penetration_energy(centers, radii, hand.self_collision_pairs, backend)
        if self.cfg.self_penetration == "geoms":
            e_spen = e_spen + self.cfg.self_geom_scale * hand_in_hand_energy(
                hp.surface_points, hp.geom_origin, hp.geom_axes, hand)
        e_joints = joint_limit_energy(pose.q, hand.lower, hand.upper)

        total = (
            w.fc * fc.energy + w.dis * e_dis + w.pen * e_pen + w.spen * e_spen + w.joints * e_joints
        )
        return EnergyTerms(
            total=total, fc=fc.energy, qp=fc.e_qp, dis=e_dis, pen=e_pen, spen=e_spen,
            joints=e_joints, contact_points=cp, contact_normals=sd.normal,
            contact_distance=sd.distance,
        )


    def with_weights(self, weights: EnergyWeights, **cfg_changes) -> GraspEnergy:
        """The same energy (sharing hand, object and object samples) with other weights
        (and other :class:`GraspEnergyCfg` fields, e.g. ``hand_sdf="exact"``)."""
        out = copy.copy(self)
        out.cfg = replace(self.cfg, weights=weights, **cfg_changes)
        return out

    def _hand_in_object_exact(self, points: torch.Tensor) -> torch.Tensor:
        """(B,) summed depth [m] of hand surface samples (B, Q, 3) inside the object, by the
        exact mesh distance at the samples the grid puts within ``exact_margin`` of the
        surface or inside (the rest are clearly outside)."""
        B = points.shape[0]
        with torch.no_grad():
            near = self.obj.signed_distance_grid(points.detach(), backend=self.cfg.backend) < self.cfg.exact_margin
            b, q = torch.nonzero(near, as_tuple=True)
        if b.numel() == 0:
            return points.new_zeros(B) + 0.0 * points.sum()
        sd = self.obj.signed_distance(points[b, q].unsqueeze(0), self.cfg.backend).distance[0]
        return points.new_zeros(B).index_add(0, b, (-sd).clamp_min(0.0))


__all__ = ["GraspEnergy"]
