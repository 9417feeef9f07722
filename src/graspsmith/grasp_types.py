"""The grasp types: one vocabulary for hand metadata, synthesis configs and stored grasps."""

from __future__ import annotations

import difflib

from graspsmith.errors import ConfigError

#: ``power`` (whole hand), ``precision`` (fingertips), ``pinch`` (thumb and one finger).
#: Each hand's YAML lists the types it supports and their links (``grasp_types``); which
#: of them a hand supports is checked by :meth:`graspsmith.hands.HandSpec.check_grasp_type`.
GRASP_TYPES = ("power", "precision", "pinch")


def check_grasp_type(value: str) -> str:
    """``value`` if it is one of :data:`GRASP_TYPES`.

    Raises:
        ConfigError: showing the value, the known types and a close match.
    """
    if value not in GRASP_TYPES:
        close = difflib.get_close_matches(str(value), GRASP_TYPES, n=1, cutoff=0.5)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ConfigError(f"unknown grasp type {value!r} (known: {', '.join(GRASP_TYPES)}){hint}")
    return value


__all__ = ["GRASP_TYPES", "check_grasp_type"]
