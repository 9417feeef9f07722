"""The hand's contact with itself, as MuJoCo measures it, and a dense energy that removes it.

The sampler's self-penetration term (:func:`graspsmith.rigid.energy.penetration.hand_in_hand_energy`)
tests 48 surface samples per link, and the sampler trades it against the other terms: on a
thin object such as the banana, LEAP's neighbouring fingers were left crossed through each
other by up to 29 mm (docs/results_rigid.md). :class:`SelfContactGauge` measures what the
simulator will see, the deepest contact MuJoCo finds between the hand's own geoms, and gives
the final refinement's self-contact phase (:func:`graspsmith.rigid.optimize.refine.refine`) a
dense differentiable energy: the depth of ``samples_per_link`` surface samples of every link
(a subset of ``HandModel.link_geometry``'s dense samples) inside the collision geoms of the
links MuJoCo collides that link with.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np
import torch

from graspsmith.errors import ConfigError
from graspsmith.hands.self_collision import self_contact_depths, self_test_mask
from graspsmith.rigid.energy.penetration import points_in_geoms_energy

if TYPE_CHECKING:
    from graspsmith.hands.model import HandModel

#: Surface samples per link of the dense self-contact energy (LEAP: about 4 mm apart).
SAMPLES_PER_LINK = 300


class SelfContactGauge:
    """MuJoCo's deepest hand-hand contact per grasp, and a dense energy of it.

    Args:
        hand: a :class:`~graspsmith.hands.HandModel`.
        samples_per_link: at most this many dense surface samples per link (evenly strided
            over the link's dense samples).
    """

    def __init__(self, hand: HandModel, samples_per_link: int = SAMPLES_PER_LINK) -> None:
        if samples_per_link < 1:
            raise ConfigError(f"samples_per_link must be >= 1, got {samples_per_link}")
        self.hand = hand
        self._data = mujoco.MjData(hand.mj_model)
        links, local = [], []
        for i, g in hand.link_geometry.items():
            s = g.surface[:: max(1, len(g.surface) // samples_per_link)]
            links.append(np.full(len(s), i, dtype=np.int64))
            local.append(s)
        link = np.concatenate(links)
        kw = hand.cfg.kw
        self._link = torch.as_tensor(link, device=kw["device"])
        self._local = torch.as_tensor(np.concatenate(local), **kw)
        self._mask = torch.as_tensor(self_test_mask(hand.collidable_link_pairs, link, hand.collision_geoms.link),
                                     device=kw["device"])

    @property
    def n_samples(self) -> int:
        """Dense surface samples of the energy (all links)."""
        return int(self._link.shape[0])

    @torch.no_grad()
    def __call__(self, q: torch.Tensor) -> np.ndarray:
        """(N,) float64 depth [m] of the deepest contact MuJoCo finds between the hand's own
        geoms (0 where none), on the hand-only model.

        Args:
            q: (N, D) independent joints [rad or m].
        """
        qpos = self.hand.to_mujoco_qpos(q.detach())
        return np.array([float(np.max(self_contact_depths(self.hand.mj_model, self._data, qp), initial=0.0))
                         for qp in qpos], dtype=np.float64)

    def energy(self, translation: torch.Tensor, rotation: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
        """(N,) summed depth [m] of the dense samples inside the geoms of the links their link
        collides with, differentiable w.r.t. the pose.

        Args:
            translation: (N, 3) root position, object frame [m]; rotation: (N, 3, 3);
                q: (N, D) independent joints [rad or m].
        """
        hand = self.hand
        fk = hand.forward_kinematics(translation, rotation, q)
        origin, axes = hand.geom_frames(fk)
        points = fk.to_world(self._link, self._local)  # (N, Q, 3)
        return points_in_geoms_energy(points, self._mask, origin, axes, hand)


__all__ = ["SAMPLES_PER_LINK", "SelfContactGauge"]
