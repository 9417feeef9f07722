"""The one exception hierarchy of graspsmith.

Every error raised on purpose by the library derives from :class:`GraspsmithError`, and its
message shows the offending value (a shape, a name, a path). The CLI catches
``GraspsmithError`` and prints its message as one line, exiting non-zero.
"""

from __future__ import annotations


class GraspsmithError(Exception):
    """Base class of all graspsmith errors."""


class ConfigError(GraspsmithError, ValueError):
    """A configuration value is out of range or inconsistent (message shows the value)."""


class ShapeError(GraspsmithError, ValueError):
    """A tensor/array has the wrong shape or dtype (message shows expected vs got)."""


class NonFiniteError(GraspsmithError, ValueError):
    """Input contains NaN or inf."""


class UnknownHandError(GraspsmithError, KeyError):
    """A hand name that is not registered; message lists the known names."""

    def __str__(self) -> str:  # KeyError quotes its message; we do not want that
        return str(self.args[0]) if self.args else ""


class HandModelError(GraspsmithError):
    """A hand description (MJCF/URDF or its metadata file) is invalid or unsupported."""


class AssetNotFoundError(GraspsmithError, FileNotFoundError):
    """A model/mesh file or an asset package is missing (message names the path/package)."""


class MeshError(GraspsmithError, ValueError):
    """A mesh is broken beyond repair (message names the file and the defect)."""


class SimulationError(GraspsmithError, RuntimeError):
    """A physics simulation diverged or could not be built."""


class StoreError(GraspsmithError):
    """A dataset directory is inconsistent, or a run would overwrite existing results."""


class IntegrityError(StoreError):
    """A stored file does not match the SHA-256 recorded for it: damaged, or not the file
    its sidecar describes (message names the file)."""


class ModelFileError(StoreError):
    """A trained model file that cannot be used: missing, damaged, of another format version,
    made for another cloth type / input mode, or not the file its model card describes."""


class EstimateInputError(GraspsmithError, ValueError):
    """An estimator got input it cannot use (empty or too small point cloud, NaN, a mesh
    with isolated vertices); the message shows the offending shape or value."""


class ResumeConflictError(StoreError):
    """A rerun into an existing output directory with a different configuration."""


class RunLockedError(StoreError):
    """Another live process writes into the same ``--out`` directory (message names it)."""


class ClusterError(GraspsmithError):
    """A Ray cluster to join does not answer or refuses the driver (message names the address)."""


class DependencyMissingError(GraspsmithError, ImportError):
    """An optional dependency needed by this feature is not installed (names the extra)."""


__all__ = [
    "AssetNotFoundError",
    "ClusterError",
    "ConfigError",
    "DependencyMissingError",
    "EstimateInputError",
    "GraspsmithError",
    "HandModelError",
    "IntegrityError",
    "MeshError",
    "ModelFileError",
    "NonFiniteError",
    "ResumeConflictError",
    "RunLockedError",
    "ShapeError",
    "SimulationError",
    "StoreError",
    "UnknownHandError",
]
