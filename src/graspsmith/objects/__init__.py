"""graspsmith.objects: objects to grasp (bundled YCB meshes, primitives, user meshes).

Example::

    from graspsmith.objects import load_object
    obj = load_object("ycb:006_mustard_bottle", scale=1.0)
    res = obj.signed_distance(points)         # points (B, N, 3), object frame [m]
    res.distance, res.normal, res.closest     # (B, N) exact, + outside; (B, N, 3); (B, N, 3)
    obj.signed_distance_grid(points)          # (B, N) grid approximation for penetration
"""

from graspsmith.objects.object_cfg import ObjectCfg
from graspsmith.objects.object_model import ObjectModel, load_object, load_objects
from graspsmith.objects.registry import list_objects, resolve_object

__all__ = [
    "ObjectCfg",
    "ObjectModel",
    "list_objects",
    "load_object",
    "load_objects",
    "resolve_object",
]
