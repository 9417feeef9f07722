"""A set of grasps in memory: :class:`GraspSet`, validated on construction, and
:func:`concat_grasp_sets`.

Conventions (all arrays are in the **object frame**, metres and radians):

- ``translation`` ``t`` and ``quaternion_wxyz`` ``q`` place the hand root in the object
  frame: a point ``x_hand`` in the hand-root frame is ``x_object = R(q) @ x_hand + t``.
- Quaternions are unit, scalar first (w, x, y, z), with ``w >= 0``.

Every array is checked against its shape in the field table
(:data:`~graspsmith.data.grasp_fields.FIELDS`); the file format is
:mod:`~graspsmith.data.grasp_io`.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from graspsmith import validation as check
from graspsmith.data.grasp_fields import ARRAY_FIELDS, bind_shape
from graspsmith.errors import ConfigError
from graspsmith.grasp_types import GRASP_TYPES
from graspsmith.tolerances import tol

HAND_SOURCE_KEYS = ("package", "version", "file")
#: Allowed deviation of ``|q|`` from 1 (float32 round-off of a normalised quaternion is ~1e-7).
QUAT_NORM_TOL = tol.quat_norm_store
#: Optional per-grasp float arrays (absent in files from early development builds); None when absent.
OPTIONAL_ARRAYS = tuple(f.name for f in ARRAY_FIELDS if f.optional)


def _unit_quaternions(quat: np.ndarray) -> None:
    with np.errstate(over="ignore"):
        norm = np.linalg.norm(quat.astype(np.float64), axis=-1)
    bad = np.flatnonzero(np.abs(norm - 1.0) > QUAT_NORM_TOL)
    if bad.size:
        i = int(bad[0])
        raise ConfigError(f"quaternion_wxyz[{i}] = {quat[i].tolist()} is not unit (|q| = {norm[i]:.6g})")
    neg = np.flatnonzero(quat[:, 0] < 0)
    if neg.size:
        i = int(neg[0])
        raise ConfigError(f"quaternion_wxyz[{i}] = {quat[i].tolist()} has w < 0; use -q (same rotation)")


def _nonneg_indices(ci: np.ndarray) -> None:
    if ci.size and ci.min() < 0:
        raise ConfigError(f"contact_indices must be >= 0, got min {int(ci.min())}")


def _unique_ids(ids: np.ndarray) -> None:
    uniq, counts = np.unique(ids, return_counts=True)
    if (counts > 1).any():
        raise ConfigError(f"grasp_ids must be unique, repeated: {uniq[counts > 1][:10].tolist()}")


#: Checks beyond shape and dtype, run right after their field.
_FIELD_CHECKS: dict[str, Callable[[np.ndarray], None]] = {
    "quaternion_wxyz": _unit_quaternions, "contact_indices": _nonneg_indices, "grasp_ids": _unique_ids,
}


def _hand_source(value: Any) -> dict:
    """``value`` as a JSON-able dict with :data:`HAND_SOURCE_KEYS` (str or None)."""
    if not isinstance(value, Mapping):
        raise ConfigError(f"hand_source must be a dict with keys {HAND_SOURCE_KEYS}, got {value!r}")
    missing = [k for k in HAND_SOURCE_KEYS if k not in value]
    if missing:
        raise ConfigError(f"hand_source lacks keys {missing}: {dict(value)!r}")
    for k in HAND_SOURCE_KEYS:
        check.str_or_none(f"hand_source[{k!r}]", value[k])
    try:
        return json.loads(json.dumps(dict(value)))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"hand_source must be JSON-able: {value!r} ({exc})") from exc


def _energies(value: Any, n: int) -> dict[str, np.ndarray]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"energies must be a dict name -> (N,) array, got {type(value).__name__}")
    out: dict[str, np.ndarray] = {}
    for name, val in value.items():
        if not isinstance(name, str) or not name or "/" in name or name in (".", ".."):
            raise ConfigError(f"energy term name must be a non-empty string without '/', got {name!r}")
        out[name] = check.float_array(f"energies[{name!r}]", val, (n,))
    return out


@dataclass(frozen=True, eq=False)
class GraspSet:
    """N grasps of one hand on one object, of one grasp type (the unit of storage).

    Arrays are copied and made read-only on construction. Float arrays keep their dtype
    (float32 or float64); integer arrays become int64. Two sets compare equal when every
    field, including array dtypes, is identical.

    Attributes:
        hand_name: registered hand name, e.g. ``"allegro_right"``.
        hand_model_file: the MJCF/URDF file the hand was loaded from (as given).
        hand_source: ``{"package": ..., "version": ..., "file": ...}`` where the model came
            from (values str or None; extra JSON-able keys allowed).
        object_id: object identifier, e.g. a dataset key or mesh stem.
        object_scale: uniform scale applied to the object mesh (> 0).
        object_source: where the mesh came from (path or URI), or None.
        grasp_type: ``"power"``, ``"precision"`` or ``"pinch"``.
        joint_names: (D,) names of the independent DoFs, the order of ``joint_values``.
        translation: (N, 3) float, hand root position in the object frame [m].
        quaternion_wxyz: (N, 4) float, hand root orientation in the object frame, unit,
            w >= 0; ``x_object = R(q) @ x_hand + t``.
        joint_values: (N, D) float, independent DoFs [rad or m].
        mujoco_joint_names: (Q,) MuJoCo joint names, the columns of ``mujoco_qpos``.
        mujoco_qpos: (N, Q) float, MuJoCo joint positions incl. coupled joints [rad or m]
            (1-DoF joints only; the root pose is ``translation``/``quaternion_wxyz``).
        contact_points: (N, C, 3) float, object frame [m].
        contact_normals: (N, C, 3) float, outward object normals, object frame.
        contact_indices: (N, C) int, indices (>= 0) into the hand's contact candidates.
        energies: term name -> (N,) float, e.g. total, fc, qp, dis, pen, spen, joints.
        seed: the random seed of the run that produced the set.
        grasp_ids: (N,) int, unique, stable ids within the run.
        pregrasp_joint_values, squeeze_joint_values: optional (N, D) float, the approach
            and squeeze configurations (``graspsmith.rigid.stages``).
        pregrasp_mujoco_qpos, squeeze_mujoco_qpos: optional (N, Q) float, the same as
            MuJoCo joint positions.
        max_penetration: optional (N,) float, deepest hand/object penetration on the
            collision geometry [m].

    Raises:
        ShapeError: an array has the wrong shape or dtype, or sizes N/D/C/Q disagree.
        NonFiniteError: a float array holds NaN/inf (a ``ShapeError``-like ``ValueError``).
        ConfigError: a scalar/string field is invalid, a quaternion is not unit / has
            w < 0, names repeat, or ids repeat.
    """

    hand_name: str
    hand_model_file: str
    hand_source: dict
    object_id: str
    object_scale: float
    object_source: str | None
    grasp_type: str
    joint_names: tuple[str, ...]
    translation: np.ndarray
    quaternion_wxyz: np.ndarray
    joint_values: np.ndarray
    mujoco_joint_names: tuple[str, ...]
    mujoco_qpos: np.ndarray
    contact_points: np.ndarray
    contact_normals: np.ndarray
    contact_indices: np.ndarray
    energies: dict[str, np.ndarray]
    seed: int
    grasp_ids: np.ndarray
    pregrasp_joint_values: np.ndarray | None = None
    squeeze_joint_values: np.ndarray | None = None
    pregrasp_mujoco_qpos: np.ndarray | None = None
    squeeze_mujoco_qpos: np.ndarray | None = None
    max_penetration: np.ndarray | None = None

    def __post_init__(self) -> None:
        put = object.__setattr__
        for name in ("hand_name", "hand_model_file", "object_id"):
            check.nonempty_str(name, getattr(self, name))
        put(self, "hand_source", _hand_source(self.hand_source))
        check.str_or_none("object_source", self.object_source)
        check.positive("object_scale", self.object_scale)
        put(self, "object_scale", float(self.object_scale))
        check.one_of("grasp_type", self.grasp_type, GRASP_TYPES)
        check.integer("seed", self.seed)
        put(self, "seed", int(self.seed))

        sizes: dict[str, int] = {}
        for f in ARRAY_FIELDS:  # names first: they fix D and Q
            if f.kind == "names":
                names = check.unique_names(f.name, getattr(self, f.name))
                put(self, f.name, names)
                sizes[str(f.shape[0])] = len(names)
        for f in ARRAY_FIELDS:
            value = getattr(self, f.name)
            if f.kind == "names" or (f.optional and value is None):
                continue
            to_array = check.float_array if f.kind == "float" else check.int_array
            arr = to_array(f.name, value, bind_shape(f, sizes))
            for dim, size in zip(f.shape, arr.shape, strict=True):
                if isinstance(dim, str):
                    sizes.setdefault(dim, size)
            if f.name in _FIELD_CHECKS:
                _FIELD_CHECKS[f.name](arr)
            put(self, f.name, arr)
        put(self, "energies", _energies(self.energies, sizes["N"]))

    @property
    def n_grasps(self) -> int:
        """Number of grasps N."""
        return int(self.translation.shape[0])

    @property
    def n_contacts(self) -> int:
        """Contacts per grasp C."""
        return int(self.contact_points.shape[1])

    def __len__(self) -> int:
        return self.n_grasps

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GraspSet):
            return NotImplemented
        for f in dataclasses.fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)):
                    return False
                if a.dtype != b.dtype or not np.array_equal(a, b):
                    return False
            elif f.name == "energies":
                if list(a) != list(b) or any(
                    a[k].dtype != b[k].dtype or not np.array_equal(a[k], b[k]) for k in a
                ):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]  # mutable-looking arrays: not hashable


def concat_grasp_sets(sets: Sequence[GraspSet], *, seed: int | None = None) -> GraspSet:
    """Concatenate grasp sets of the same hand, object and grasp type (e.g. shards).

    Args:
        sets: one or more GraspSets with equal hand/object fields, grasp type, joint
            names, MuJoCo joint names, contact count C and energy terms; their grasp ids
            must not overlap.
        seed: seed of the result; required when the sets have different seeds.
    Returns:
        a GraspSet with N = sum of the inputs' N, in input order. Float arrays follow numpy
        promotion (float32 + float64 -> float64).
    Raises:
        ConfigError: the list is empty, the sets differ in a shared field, seeds differ and
            no ``seed`` is given, or grasp ids collide.
    """
    sets = list(sets)
    if not sets:
        raise ConfigError("concat_grasp_sets needs at least one GraspSet, got none")
    for i, s in enumerate(sets):
        if not isinstance(s, GraspSet):
            raise ConfigError(f"sets[{i}] is a {type(s).__name__}, not a GraspSet")
    first = sets[0]
    shared = ("hand_name", "hand_model_file", "hand_source", "object_id", "object_scale",
              "object_source", "grasp_type", "joint_names", "mujoco_joint_names")
    for i, s in enumerate(sets[1:], start=1):
        for name in shared:
            if getattr(s, name) != getattr(first, name):
                raise ConfigError(f"sets[{i}].{name} = {getattr(s, name)!r} differs from "
                                  f"sets[0].{name} = {getattr(first, name)!r}")
        if s.n_contacts != first.n_contacts:
            raise ConfigError(f"sets[{i}] has {s.n_contacts} contacts per grasp, sets[0] has {first.n_contacts}")
        if list(s.energies) != list(first.energies):
            raise ConfigError(f"sets[{i}] energy terms {list(s.energies)} differ from sets[0] {list(first.energies)}")
    if seed is None:
        seeds = sorted({s.seed for s in sets})
        if len(seeds) > 1:
            raise ConfigError(f"the sets have different seeds {seeds}; pass seed= for the result")
        seed = seeds[0]

    def cat(name: str) -> np.ndarray:
        return np.concatenate([getattr(s, name) for s in sets], axis=0)

    kept: dict[str, Any] = {name: getattr(first, name) for name in shared}
    optional: dict[str, Any] = {
        name: cat(name) for name in OPTIONAL_ARRAYS if all(getattr(s, name) is not None for s in sets)
    }
    return GraspSet(
        **kept,
        translation=cat("translation"),
        quaternion_wxyz=cat("quaternion_wxyz"),
        joint_values=cat("joint_values"),
        mujoco_qpos=cat("mujoco_qpos"),
        contact_points=cat("contact_points"),
        contact_normals=cat("contact_normals"),
        contact_indices=cat("contact_indices"),
        energies={k: np.concatenate([s.energies[k] for s in sets]) for k in first.energies},
        seed=seed,
        **optional,
        grasp_ids=cat("grasp_ids"),
    )


__all__ = ["HAND_SOURCE_KEYS", "OPTIONAL_ARRAYS", "QUAT_NORM_TOL", "GraspSet", "concat_grasp_sets"]
