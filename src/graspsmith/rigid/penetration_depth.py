"""D: the deepest penetration between a hand's collision geometry and the object mesh.

Measured on what the simulator collides, in both directions, with dense samples:

* object into hand: :data:`OBJECT_SAMPLES` area-uniform samples of the object mesh, depth
  inside the hand's collision geoms (the exact analytic depths of
  :mod:`graspsmith.hands.collision_geoms`, with every mesh's exact convex hull, as MuJoCo
  collides it, where the sampler's energy keeps at most ``MAX_PLANES`` planes);
* hand into object: the dense surface samples of every link's collision geoms (about
  3000 per link, ``HandModel.link_geometry``), depth below the object surface by the exact
  mesh distance.

The larger of the two is the grasp's penetration depth (0 when hand and object are apart).
The same samples give a differentiable penetration energy (:meth:`PenetrationGauge.energy`:
the summed depths), which the final refinement minimises, so that it removes what D
measures and the energy's sparse samples miss (edges and corners of box and hull geoms
between the object samples).
"""

from __future__ import annotations

import numpy as np
import torch
import trimesh

from graspsmith.errors import HandModelError
from graspsmith.geometry.point_clusters import PointClusters
from graspsmith.hands.collision_geoms import exact_collision_geoms
from graspsmith.rigid.energy.penetration import object_in_geoms_depth

#: Object surface samples for the object-into-hand direction (~1.5 mm apart on a 20 cm bottle).
OBJECT_SAMPLES = 30000
#: Hand samples closer to the surface than this by the grid get the exact distance [m].
EXACT_MARGIN = 0.006


class PenetrationGauge:
    """Measures D for one hand and object (dense samples built once).

    Args:
        hand: a :class:`~graspsmith.hands.HandModel`.
        obj: a :class:`~graspsmith.objects.ObjectModel`.
        n_object_samples: object surface samples.
    """

    def __init__(self, hand, obj, n_object_samples: int = OBJECT_SAMPLES) -> None:
        self.hand, self.obj = hand, obj
        self.geoms = exact_collision_geoms(hand.mj_model, hand.link_names)
        if self.geoms.names != hand.collision_geoms.names:
            raise HandModelError(f"hand {hand.name!r}: the exact collision geoms {self.geoms.names} "
                                 f"differ from the model's {hand.collision_geoms.names}")
        pts, _ = trimesh.sample.sample_surface_even(obj.mesh, n_object_samples, seed=0)
        if len(pts) < n_object_samples // 2:  # sample_surface_even may return fewer
            pts, _ = trimesh.sample.sample_surface(obj.mesh, n_object_samples, seed=0)
        self.clusters = PointClusters.build(np.asarray(pts, dtype=np.float64), max(1, int(len(pts) ** 0.5)))
        kw = hand.cfg.kw
        self.object_points = torch.as_tensor(self.clusters.points, **kw)
        links, local = [], []
        for i, g in hand.link_geometry.items():
            links.append(np.full(len(g.surface), i, dtype=np.int64))
            local.append(g.surface)
        self._link = torch.as_tensor(np.concatenate(links), device=kw["device"])
        self._local = torch.as_tensor(np.concatenate(local), **kw)
        self._per_link = [(i, torch.as_tensor(x, **kw)) for i, x in zip(hand.link_geometry, local, strict=True)]

    @property
    def n_hand_samples(self) -> int:
        """Dense hand surface samples (all links)."""
        return int(self._link.shape[0])

    def _object_depths(self, translation: torch.Tensor, rotation: torch.Tensor,
                       q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(n,) grasp index and (n,) depth [m] of every object sample inside the geoms."""
        hp = self.hand.hand_points(translation, rotation, q)
        b, depth, _ = object_in_geoms_depth(self.object_points, hp.geom_origin, hp.geom_axes,
                                            self.geoms, self.clusters)
        return b, depth

    @torch.no_grad()
    def __call__(self, translation: torch.Tensor, rotation: torch.Tensor, q: torch.Tensor) -> np.ndarray:
        """(N,) float64 deepest penetration [m] of each grasp.

        Args:
            translation: (N, 3) root position, object frame [m]; rotation: (N, 3, 3);
                q: (N, D) independent joints [rad or m].
        """
        hand = self.hand
        N = translation.shape[0]
        b, depth = self._object_depths(translation, rotation, q)
        out = np.zeros(N)
        np.maximum.at(out, b.cpu().numpy(), depth.double().cpu().numpy())
        xs = hand.forward_kinematics(translation, rotation, q).to_world(self._link, self._local)
        for i in range(N):
            x = xs[i : i + 1]  # (1, Qd, 3)
            near = self.obj.signed_distance_grid(x)[0] < EXACT_MARGIN
            if bool(near.any()):
                sd = self.obj.signed_distance(x[:, near]).distance[0]
                out[i] = max(out[i], float((-sd).clamp_min(0).max()))
        return out

    def energy(self, translation: torch.Tensor, rotation: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
        """(N,) summed penetration depth [m] of the dense samples, differentiable w.r.t. the pose.

        The sum over the object samples inside the hand's collision geoms (their depth) and
        the hand samples inside the object (the exact mesh distance): the samples D takes
        its maximum over. Only the penetrating samples are differentiated (found without
        autograd; the hand samples pre-selected by the grid SDF within :data:`EXACT_MARGIN`).
        The arguments are those of :meth:`__call__`.
        """
        b, depth = self._object_depths(translation, rotation, q)
        out = translation.new_zeros(translation.shape[0]).index_add(0, b, depth.clamp_min(0.0).to(translation.dtype))
        fk = self.hand.forward_kinematics(translation, rotation, q)
        with torch.no_grad():  # (N, Qd, 3), one matrix product per link
            xs = torch.cat([fk.link_pos[:, i, None] + x @ fk.link_rot[:, i].transpose(-1, -2)
                            for i, x in self._per_link], 1)
            bi, k = torch.nonzero(self.obj.signed_distance_grid(xs) < EXACT_MARGIN, as_tuple=True)
        if bi.numel() == 0:
            return out + 0.0 * translation.sum()
        li = self._link[k]
        x = (fk.link_rot[bi, li] @ self._local[k].unsqueeze(-1)).squeeze(-1) + fk.link_pos[bi, li]
        sd = self.obj.signed_distance(x.unsqueeze(0)).distance[0]
        return out.index_add(0, bi, (-sd).clamp_min(0.0))


__all__ = ["EXACT_MARGIN", "OBJECT_SAMPLES", "PenetrationGauge"]
