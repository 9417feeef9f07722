"""The field table of the grasp format: every stored array, its shape, dtype, unit and frame.

One table, :data:`FIELDS`, drives the format: :class:`~graspsmith.data.grasp_set.GraspSet`
validates each array against the shape written here, :mod:`~graspsmith.data.grasp_io`
writes and reads the datasets it lists (with its unit, frame and description as HDF5
attributes), and ``meta.json["fields"]`` is the table itself (``docs/formats.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

#: Per-dataset description written as HDF5 attributes and into ``meta.json["fields"]``.
#: ``shape`` uses N (grasps), D (independent DoFs), Q (MuJoCo joints), C (contacts).
FIELDS: dict[str, dict[str, str]] = {
    "translation": {
        "shape": "(N, 3)", "dtype": "float32|float64", "unit": "m", "frame": "object",
        "description": "hand root position t in the object frame; x_object = R(q) @ x_hand + t",
    },
    "quaternion_wxyz": {
        "shape": "(N, 4)", "dtype": "float32|float64", "unit": "1", "frame": "object",
        "description": "hand root orientation q in the object frame, unit, (w, x, y, z), w >= 0",
    },
    "joint_values": {
        "shape": "(N, D)", "dtype": "float32|float64", "unit": "rad (revolute) | m (prismatic)",
        "frame": "joint",
        "description": "independent hand DoFs, column j is joint_names[j]",
    },
    "joint_names": {
        "shape": "(D,)", "dtype": "utf-8 string", "unit": "", "frame": "",
        "description": "names of the independent DoFs, the columns of joint_values",
    },
    "mujoco_qpos": {
        "shape": "(N, Q)", "dtype": "float32|float64", "unit": "rad (hinge) | m (slide)",
        "frame": "joint",
        "description": "full MuJoCo joint positions incl. coupled joints, column j is "
        "mujoco_joint_names[j]; the hand root pose is translation/quaternion_wxyz",
    },
    "mujoco_joint_names": {
        "shape": "(Q,)", "dtype": "utf-8 string", "unit": "", "frame": "",
        "description": "MuJoCo joint names, the columns of mujoco_qpos",
    },
    "contact_points": {
        "shape": "(N, C, 3)", "dtype": "float32|float64", "unit": "m", "frame": "object",
        "description": "hand contact points of each grasp",
    },
    "contact_normals": {
        "shape": "(N, C, 3)", "dtype": "float32|float64", "unit": "1", "frame": "object",
        "description": "outward object surface normals at the contacts (unit length)",
    },
    "contact_indices": {
        "shape": "(N, C)", "dtype": "int64", "unit": "index", "frame": "hand",
        "description": "indices into the hand's contact candidates (hand metadata order)",
    },
    "grasp_ids": {
        "shape": "(N,)", "dtype": "int64", "unit": "index", "frame": "",
        "description": "stable, unique ids of the grasps within the run",
    },
    "pregrasp_joint_values": {
        "shape": "(N, D)", "dtype": "float32|float64", "unit": "rad (revolute) | m (prismatic)",
        "frame": "joint", "optional": "yes (absent in files from early development builds)",
        "description": "pregrasp: the fingers opened along their closing direction, contacts "
        "moved out of the object along the normals (root pose = the grasp's)",
    },
    "squeeze_joint_values": {
        "shape": "(N, D)", "dtype": "float32|float64", "unit": "rad (revolute) | m (prismatic)",
        "frame": "joint", "optional": "yes (absent in files from early development builds)",
        "description": "squeeze: servo targets past the contacts, contacts moved into the "
        "object along the normals (root pose = the grasp's)",
    },
    "pregrasp_mujoco_qpos": {
        "shape": "(N, Q)", "dtype": "float32|float64", "unit": "rad (hinge) | m (slide)",
        "frame": "joint", "optional": "yes (absent in files from early development builds)",
        "description": "pregrasp_joint_values as full MuJoCo joint positions (couplings applied)",
    },
    "squeeze_mujoco_qpos": {
        "shape": "(N, Q)", "dtype": "float32|float64", "unit": "rad (hinge) | m (slide)",
        "frame": "joint", "optional": "yes (absent in files from early development builds)",
        "description": "squeeze_joint_values as full MuJoCo joint positions (couplings applied)",
    },
    "max_penetration": {
        "shape": "(N,)", "dtype": "float32|float64", "unit": "m", "frame": "",
        "optional": "yes (absent in files from early development builds)",
        "description": "deepest penetration between the hand's collision geoms and the object "
        "mesh at the grasp (both directions, dense samples; 0 when apart)",
    },
    "energies/<term>": {
        "shape": "(N,)", "dtype": "float32|float64", "unit": "1", "frame": "",
        "description": "final value of each energy term (e.g. total, fc, qp, dis, pen, "
        "spen, joints); weights are in meta.json config",
    },
}



@dataclass(frozen=True)
class ArrayField:
    """One per-grasp array of :data:`FIELDS`, parsed.

    Attributes:
        name: the dataset (and :class:`~graspsmith.data.grasp_set.GraspSet` attribute) name.
        kind: ``"float"`` (float32|float64), ``"int"`` (int64) or ``"names"`` (utf-8 strings).
        shape: sizes, as symbols (``"N"`` grasps, ``"D"`` DoFs, ``"Q"`` MuJoCo joints, ``"C"``
            contacts) or fixed ints.
        optional: absent in files written before it existed (None in the set then).
    """

    name: str
    kind: str
    shape: tuple[str | int, ...]
    optional: bool


def _parse(name: str, spec: dict[str, str]) -> ArrayField:
    dims = tuple(int(d) if d.isdigit() else d for d in
                 (x.strip() for x in spec["shape"].strip("()").split(",")) if d)
    dtype = spec["dtype"]
    kind = "names" if "string" in dtype else ("int" if dtype == "int64" else "float")
    return ArrayField(name, kind, dims, "optional" in spec)


#: Every per-grasp array and name list of :data:`FIELDS` in table order (energies, a group
#: of one array per term, are ``ENERGY_FIELD``).
ARRAY_FIELDS: tuple[ArrayField, ...] = tuple(
    _parse(name, spec) for name, spec in FIELDS.items() if "/" not in name
)
ENERGY_FIELD = "energies/<term>"


def bind_shape(field: ArrayField, sizes: dict[str, int]) -> tuple[int | None, ...]:
    """``field.shape`` with its symbols replaced by ``sizes`` (None where not yet known)."""
    return tuple(d if isinstance(d, int) else sizes.get(d) for d in field.shape)


__all__ = ["ARRAY_FIELDS", "ENERGY_FIELD", "FIELDS", "ArrayField", "bind_shape"]
