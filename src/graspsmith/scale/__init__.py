"""graspsmith.scale: running work on Ray safely.

``graspsmith.scale.dataset`` (the Ray runner) imports Ray only when it runs units; Ray is
the optional extra ``graspsmith[cluster]``. ``graspsmith.scale.cluster`` joins a running
Ray cluster (``rigid dataset --ray-address``); ``graspsmith.scale.reaper`` ends a local Ray
instance with its driver. Worker lifetimes (``die_with_parent``) live in the low package
:mod:`graspsmith.process`.
"""

from __future__ import annotations

__all__: list[str] = []
