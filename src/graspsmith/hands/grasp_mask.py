"""Which parts of a hand a grasp type uses: its contact candidates and its frozen joints.

A grasp type is validated once, by the hand's spec (:meth:`HandSpec.check_grasp_type`),
when its :class:`GraspMask` is made; everything downstream (the initializer, the sampler,
the stored stages) reads the mask.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class GraspMask:
    """The parts of one hand that one grasp type uses.

    Attributes:
        grasp_type: ``power`` | ``precision`` | ``pinch`` (supported by the hand).
        links: names of the links that may supply contacts.
        candidates: (M,) bool, the contact candidates on those links.
        frozen_joints: (D,) bool, the independent joints of fingers that supply no contact
            (held at the open pose).
    """

    grasp_type: str
    links: tuple[str, ...]
    candidates: torch.Tensor
    frozen_joints: torch.Tensor

    @property
    def allowed(self) -> torch.Tensor:
        """(M',) long indices of the allowed candidates."""
        return torch.nonzero(self.candidates, as_tuple=False).flatten()


__all__ = ["GraspMask"]
