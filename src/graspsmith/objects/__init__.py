"""graspsmith.objects: objects to grasp (bundled YCB meshes, primitives, user meshes).

>>> from graspsmith.objects import load_object
>>> obj = load_object("primitive:sphere:r=0.05")
>>> obj.signed_distance(points).distance  # (B, N) [m], positive outside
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
