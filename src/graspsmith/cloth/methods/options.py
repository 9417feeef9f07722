"""Command-line options that several built-in methods share (defined once, so the
registry sees one definition)."""

from __future__ import annotations

from graspsmith.cloth.methods.registry import MethodOption

MIN_SEPARATION = MethodOption("--min-separation", "min_separation", float,
                              "horizontal distance between the two grasps [m] "
                              "(default: the method's own)")

__all__ = ["MIN_SEPARATION"]
