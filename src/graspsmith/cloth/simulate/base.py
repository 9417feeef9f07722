"""The skeleton every cloth backend shares: draw the start state, run the backend's scene,
record how it was made. A backend subclasses :class:`EngineBase` and only builds and runs
its scenes (:meth:`~EngineBase._simulate_crumple`, :meth:`~EngineBase._simulate_hang`,
:meth:`~EngineBase._simulate_stretch`)."""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from graspsmith.cloth.simulate.params import ClothPhysics, CrumpleParams
from graspsmith.cloth.simulate.shared import (
    CrumpleStart,
    StretchPlan,
    crumple_info,
    crumple_start,
    guarded_stretch,
    hang_info,
    hang_start,
    plan_stretch,
    rng_for,
    validate_pins,
)
from graspsmith.cloth.types import ClothAsset, ClothState, StretchResult


class EngineBase(ABC):
    """:class:`~graspsmith.cloth.simulate.engine.ClothEngine` operations on top of three
    scene hooks; see the protocol for what each operation does."""

    name: str

    def __init__(self) -> None:
        self._simulator: Any = None

    @abstractmethod
    def _import_simulator(self) -> Any:
        """Import the simulator's module; DependencyMissingError if it is not installed."""

    @property
    def simulator(self) -> Any:
        """The simulator's module, imported on first use (never at construction)."""
        if self._simulator is None:
            self._simulator = self._import_simulator()
        return self._simulator

    @abstractmethod
    def version(self) -> str:
        """Engine name and version, e.g. ``"blender 5.0.1"``."""

    @abstractmethod
    def _simulate_crumple(self, asset: ClothAsset, start: CrumpleStart,
                          params: CrumpleParams) -> tuple[np.ndarray, float]:
        """Lift ``start.picked_vertex`` to ``start.lift_target`` by ``start.lift_time``,
        release at ``start.release_time``, settle; returns (V, 3) vertices [m] and the
        simulated time [s]."""

    @abstractmethod
    def _simulate_hang(self, asset: ClothAsset, start: np.ndarray, vertex_id: int,
                       physics: ClothPhysics, settle_time: float) -> tuple[np.ndarray, float]:
        """Hold ``vertex_id`` still from ``start`` (V, 3) for up to ``settle_time``; returns
        the vertices [m] and the simulated time [s]."""

    @abstractmethod
    def _simulate_stretch(self, state: ClothState, ids: list[np.ndarray], grip: np.ndarray,
                          plan: StretchPlan) -> tuple[np.ndarray, np.ndarray]:
        """Move the two pinned vertex sets ``ids`` (grippers starting at ``grip`` (2, 3))
        along ``plan``; returns the vertices and the final (2, 3) gripper positions [m]."""

    def crumple(self, asset: ClothAsset, params: CrumpleParams, seed: int) -> ClothState:
        """See :meth:`graspsmith.cloth.simulate.engine.ClothEngine.crumple`."""
        start = crumple_start(asset, params, rng_for(seed))
        t0 = time.perf_counter()
        v, t_sim = self._simulate_crumple(asset, start, params)
        info = crumple_info(self.version(), start, params, seed, t_sim, time.perf_counter() - t0)
        if params.recentre:  # exact on an infinite flat table (CrumpleParams)
            v = np.array(v, np.float64)
            shift = -v[:, :2].mean(axis=0)
            v[:, :2] += shift
            info["recentred_by"] = shift.tolist()
        return ClothState(asset=asset, vertices=v, info=info)

    def hang(self, asset: ClothAsset, vertex_id: int, height: float, seed: int,
             physics: ClothPhysics | None = None, settle_time: float = 3.0) -> ClothState:
        """See :meth:`graspsmith.cloth.simulate.engine.ClothEngine.hang`."""
        rng = rng_for(seed)
        phys = physics or ClothPhysics()
        v0 = hang_start(asset, int(vertex_id), float(height), rng)
        t0 = time.perf_counter()
        v, t_sim = self._simulate_hang(asset, v0, int(vertex_id), phys, settle_time)
        info = hang_info(self.version(), phys, vertex_id, height, seed, t_sim, time.perf_counter() - t0)
        return ClothState(asset=asset, vertices=v, info=info)

    def grasp_lift_stretch(
        self, state: ClothState, pins: list[np.ndarray], grip_positions: np.ndarray,
        lift_height: float = 0.5, stretch_width: float | None = None,
        settle_time: float = 1.0, max_tension_strain: float = 0.05,
    ) -> StretchResult:
        """See :meth:`graspsmith.cloth.simulate.engine.ClothEngine.grasp_lift_stretch`.

        The cloth material is ``state.info["physics"]`` when present, else the default.
        Bad inputs raise (ShapeError/ConfigError); a diverging simulation returns ``ok=False``.
        """
        ids, grip = validate_pins(state, pins, grip_positions)
        plan = plan_stretch(state, ids, grip, lift_height, stretch_width, settle_time, max_tension_strain)
        return guarded_stretch(state, self.name, lambda: self._simulate_stretch(state, ids, grip, plan))


__all__ = ["EngineBase"]
