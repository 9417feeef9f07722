"""The cloth-engine interface.

A backend turns a flat :class:`~graspsmith.cloth.types.ClothAsset` into simulated states:

* :meth:`ClothEngine.crumple` - pick a random vertex, lift, release, settle on the table;
* :meth:`ClothEngine.hang` - the cloth hanging from one held vertex;
* :meth:`ClothEngine.grasp_lift_stretch` - two grippers hold vertex sets (attached, not by
  friction), lift to ``lift_height``, move apart horizontally along the line between them
  until their distance reaches ``stretch_width`` or a held pair (a vertex of one set and one
  of the other, each carried rigidly by its gripper; a gripper that caught two layers holds
  both) is at its rest geodesic times ``1 + max_tension_strain`` (whichever comes first),
  then hold still for ``settle_time``.

World frame: z up, table top at z = 0 (collision on). Units: m, s, kg.

The backends are found by name in :mod:`~graspsmith.cloth.simulate.registry`, share the
skeleton of :class:`~graspsmith.cloth.simulate.base.EngineBase` and the helpers of
:mod:`~graspsmith.cloth.simulate.shared`.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from graspsmith.cloth.simulate.params import ClothPhysics, CrumpleParams
from graspsmith.cloth.types import ClothAsset, ClothState, StretchResult


@runtime_checkable
class ClothEngine(Protocol):
    """A cloth simulator backend (see the module docstring for the three operations)."""

    name: str

    def version(self) -> str:
        """Engine name and version, e.g. ``"blender 5.0.1"``."""
        ...

    def crumple(self, asset: ClothAsset, params: CrumpleParams, seed: int) -> ClothState:
        """A random crumpled state resting on the table.

        Args:
            asset: the flat cloth.
            params: the crumple procedure and material ranges.
            seed: all randomness (yaw, picked vertex, height, material) derives from it.
        Returns:
            The state: ``vertices`` (V, 3) world frame [m]; ``info`` holds ``engine``,
            ``seed``, ``physics`` (dict), ``picked_vertex``, ``lift_height``, ``yaw``,
            ``sim_time``.
        Raises:
            SimulationError: the simulation diverged (NaN, explosion, fell through table).
        """
        ...

    def hang(
        self, asset: ClothAsset, vertex_id: int, height: float, seed: int,
        physics: ClothPhysics | None = None, settle_time: float = 3.0,
    ) -> ClothState:
        """The cloth hanging from vertex ``vertex_id`` held at ``(0, 0, height)`` [m].

        Raises:
            SimulationError: the simulation diverged.
        """
        ...

    def grasp_lift_stretch(
        self, state: ClothState, pins: list[np.ndarray], grip_positions: np.ndarray,
        lift_height: float = 0.5, stretch_width: float | None = None,
        settle_time: float = 1.0, max_tension_strain: float = 0.05,
    ) -> StretchResult:
        """Attach ``pins[0]``/``pins[1]`` to two grippers at ``grip_positions`` (2, 3) [m],
        lift, stretch, settle. Never raises for a diverging simulation: returns ``ok=False``.
        """
        ...


__all__ = ["ClothEngine"]
