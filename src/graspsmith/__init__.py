"""graspsmith: robot grasp synthesis and cloth grasping, proven in physics simulation."""

from __future__ import annotations

__version__ = "0.1.0"

from graspsmith.errors import GraspsmithError  # noqa: E402

__all__ = ["GraspsmithError", "__version__"]
