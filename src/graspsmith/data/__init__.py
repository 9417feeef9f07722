"""graspsmith.data: on-disk formats and the atomic run-directory store."""

from __future__ import annotations

from graspsmith.data.atomic import (
    atomic_path,
    atomic_write_bytes,
    atomic_write_json,
    config_fingerprint,
    prepare_run_dir,
    remove_stale_temps,
)
from graspsmith.data.catalog import Catalog, CatalogSummary, UnitRow
from graspsmith.data.dataset import DatasetTable, open_dataset
from graspsmith.data.grasp_io import (
    FORMAT_NAME,
    FORMAT_VERSION,
    meta_path_for,
    read_grasp_set,
    read_meta,
    verify_grasp_file,
    write_grasp_set,
)
from graspsmith.data.grasp_set import GraspSet, concat_grasp_sets
from graspsmith.grasp_types import GRASP_TYPES

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "GRASP_TYPES",
    "Catalog",
    "CatalogSummary",
    "DatasetTable",
    "GraspSet",
    "UnitRow",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_json",
    "concat_grasp_sets",
    "config_fingerprint",
    "meta_path_for",
    "open_dataset",
    "prepare_run_dir",
    "read_grasp_set",
    "read_meta",
    "remove_stale_temps",
    "verify_grasp_file",
    "write_grasp_set",
]
