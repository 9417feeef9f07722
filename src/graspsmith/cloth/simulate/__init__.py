"""Cloth simulation backends behind one interface (:class:`ClothEngine`)."""

from __future__ import annotations

from graspsmith.cloth.simulate.engine import ENGINES, ClothEngine, get_engine
from graspsmith.cloth.simulate.params import ClothPhysics, CrumpleParams

__all__ = ["ENGINES", "ClothEngine", "ClothPhysics", "CrumpleParams", "get_engine"]
