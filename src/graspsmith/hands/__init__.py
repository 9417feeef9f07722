"""Robot hand models for grasp synthesis: loading, batched FK, couplings, contact candidates,
collision spheres and per-hand metadata."""

from graspsmith.hands.kinematics import HandFK
from graspsmith.hands.model import HandModel
from graspsmith.hands.registry import list_hands, load_hand
from graspsmith.hands.spec import GRASP_TYPES, HandSpec, load_hand_spec

__all__ = ["GRASP_TYPES", "HandFK", "HandModel", "HandSpec", "list_hands", "load_hand", "load_hand_spec"]
