"""The committed version-1 golden file must stay readable, by h5py alone and by graspsmith.

If this fails after a change of ``grasp_io.py`` / ``grasp_fields.py``, the change breaks files users already
have: bump ``FORMAT_VERSION`` and keep a reader for version 1 instead of editing the golden.
"""

from __future__ import annotations

import importlib.util
import json
import math
import shutil
from pathlib import Path

import h5py
import numpy as np

from graspsmith.data.grasp_io import read_grasp_set, read_meta

GOLDEN = Path(__file__).resolve().parent / "golden"
H5 = GOLDEN / "grasps_v1.h5"
META = GOLDEN / "meta_v1.json"

ARRAYS = {  # name -> (shape, dtype, unit, frame)
    "translation": ((3, 3), "float64", "m", "object"),
    "quaternion_wxyz": ((3, 4), "float64", "1", "object"),
    "joint_values": ((3, 2), "float64", "rad (revolute) | m (prismatic)", "joint"),
    "mujoco_qpos": ((3, 3), "float64", "rad (hinge) | m (slide)", "joint"),
    "contact_points": ((3, 2, 3), "float64", "m", "object"),
    "contact_normals": ((3, 2, 3), "float64", "1", "object"),
    "contact_indices": ((3, 2), "int64", "index", "hand"),
    "grasp_ids": ((3,), "int64", "index", ""),
}


def _quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Independent wxyz -> R, written out here so the test does not trust the library."""
    w, x, y, z = q
    return np.array([
        [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
    ])


def test_golden_root_attributes_h5py_only():
    with h5py.File(H5, "r") as f:
        a = f.attrs
        assert a["format"] == "graspsmith.grasps"
        assert int(a["format_version"]) == 1
        assert isinstance(a["graspsmith_version"], str) and a["graspsmith_version"]
        assert a["hand_name"] == "golden_hand"
        assert a["hand_model_file"] == "golden_hand.xml"
        assert json.loads(a["hand_source"]) == {
            "package": "graspsmith-tests", "version": "1", "file": "golden_hand.xml"}
        assert a["object_id"] == "cube_5cm"
        assert float(a["object_scale"]) == 1.0
        assert a["object_source"] == "tests/cube_5cm.obj"
        assert a["grasp_type"] == "pinch"
        assert int(a["seed"]) == 7
        assert int(a["n_grasps"]) == 3
        assert len(a["set_id"]) == 32


def test_golden_datasets_h5py_only():
    with h5py.File(H5, "r") as f:
        assert sorted(f.keys()) == sorted([*ARRAYS, "joint_names", "mujoco_joint_names", "energies"])
        for name, (shape, dtype, unit, frame) in ARRAYS.items():
            ds = f[name]
            assert ds.shape == shape, name
            assert ds.dtype == np.dtype(dtype), name
            assert ds.attrs["unit"] == unit, name
            assert ds.attrs["frame"] == frame, name
            assert ds.attrs["description"], name
        assert [s.decode("utf-8") for s in f["joint_names"][()]] == ["thumb", "index"]
        assert f["mujoco_joint_names"].asstr()[()].tolist() == ["thumb_j", "index_j1", "index_j2"]
        assert list(f["energies"]) == ["total", "fc", "dis"]  # insertion order is kept
        for ds in f["energies"].values():
            assert ds.shape == (3,) and ds.dtype == np.float64 and ds.attrs["unit"] == "1"

        h = math.sqrt(0.5)
        np.testing.assert_array_equal(f["translation"][()], [[0.0, 0.0, 0.1], [0.1, 0.0, 0.0], [0.0, -0.08, 0.02]])
        np.testing.assert_array_equal(f["quaternion_wxyz"][()], [[1, 0, 0, 0], [h, 0, 0, h], [0, 1, 0, 0]])
        np.testing.assert_array_equal(f["joint_values"][()], [[0.1, 0.2], [0.3, 0.4], [-0.5, 1.5]])
        np.testing.assert_array_equal(f["mujoco_qpos"][()], [[0.1, 0.2, 0.2], [0.3, 0.4, 0.4], [-0.5, 1.5, 1.5]])
        np.testing.assert_array_equal(f["contact_indices"][()], [[3, 17], [0, 5], [81, 42]])
        np.testing.assert_array_equal(f["grasp_ids"][()], [10, 11, 12])
        np.testing.assert_array_equal(f["energies/total"][()], [0.5, 1.25, 3.0])
        np.testing.assert_array_equal(f["energies/fc"][()], [0.25, 1.0, 2.0])
        np.testing.assert_array_equal(f["energies/dis"][()], [0.125, 0.125, 0.5])
        np.testing.assert_array_equal(f["contact_normals"][2], [[0, -1, 0], [0, 1, 0]])

        # The documented pose convention: x_object = R(q) @ x_hand + t.
        q, t = f["quaternion_wxyz"][1], f["translation"][1]
        p_hand = np.array([0.05, 0.0, 0.0])
        np.testing.assert_allclose(_quat_to_matrix(q) @ p_hand + t, f["contact_points"][1, 0], atol=1e-15)


def test_golden_meta_json_only():
    doc = json.loads(META.read_text())
    assert doc["format"] == "graspsmith.grasps"
    assert doc["format_version"] == 1
    assert doc["grasp_type"] == "pinch"
    assert doc["seed"] == 7 and doc["n_grasps"] == 3 and doc["n_contacts"] == 2
    assert doc["hand"]["name"] == "golden_hand"
    assert doc["hand"]["joint_names"] == ["thumb", "index"]
    assert doc["object"] == {"id": "cube_5cm", "scale": 1.0, "source": "tests/cube_5cm.obj"}
    assert doc["energy_terms"] == ["total", "fc", "dis"]
    assert doc["config"] == {"note": "golden file of format version 1"}
    assert doc["created_utc"].endswith("+00:00")
    assert {"python", "numpy", "h5py", "hdf5"} <= set(doc["versions"])
    assert set(ARRAYS) <= set(doc["fields"])
    for name, (_, _, unit, frame) in ARRAYS.items():
        assert doc["fields"][name]["unit"] == unit and doc["fields"][name]["frame"] == frame
    with h5py.File(H5, "r") as f:
        assert doc["set_id"] == f.attrs["set_id"]


def test_golden_read_by_graspsmith(tmp_path):
    gs = read_grasp_set(H5)
    assert (gs.hand_name, gs.object_id, gs.grasp_type, gs.seed) == ("golden_hand", "cube_5cm", "pinch", 7)
    assert gs.joint_names == ("thumb", "index")
    assert gs.mujoco_joint_names == ("thumb_j", "index_j1", "index_j2")
    assert gs.object_source == "tests/cube_5cm.obj"
    assert gs.translation.dtype == np.float64 and gs.grasp_ids.dtype == np.int64
    np.testing.assert_array_equal(gs.grasp_ids, [10, 11, 12])
    np.testing.assert_array_equal(gs.energies["dis"], [0.125, 0.125, 0.5])
    # meta lookup by the run-directory names, and its set_id check
    shutil.copyfile(H5, tmp_path / "grasps.h5")
    shutil.copyfile(META, tmp_path / "meta.json")
    assert read_meta(tmp_path / "grasps.h5")["set_id"] == read_meta(tmp_path / "meta.json")["set_id"]


def test_golden_matches_make_golden():
    """The generator script still describes the committed file (guards against drift)."""
    spec = importlib.util.spec_from_file_location("make_golden", Path(__file__).with_name("make_golden.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.golden_set() == read_grasp_set(H5)


def test_docs_reading_example_runs_on_golden():
    """The h5py-only example in docs/formats.md works and agrees with the convention."""
    doc = (Path(__file__).resolve().parents[2] / "docs" / "formats.md").read_text()
    section = doc[doc.index("### Reading without graspsmith"):]
    start = section.index("```python\n") + len("```python\n")
    code = section[start:section.index("\n```", start)]
    assert len(code.splitlines()) <= 10
    ns: dict = {"path": H5}
    exec(compile(code, "docs/formats.md", "exec"), ns)
    assert list(ns["joints"]) == ["thumb", "index"]
    np.testing.assert_array_equal(ns["joints"]["index"], [0.2, 0.4, 1.5])
    assert list(ns["energies"]) == ["total", "fc", "dis"]
    assert ns["source"]["package"] == "graspsmith-tests"
    R, t = ns["R"], ns["t"]
    assert R.shape == (3, 3, 3)
    for i in range(3):
        np.testing.assert_allclose(R[i] @ R[i].T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(R[i], _quat_to_matrix(ns["q"][i]), atol=1e-12)
    np.testing.assert_allclose(R[1] @ [0.05, 0.0, 0.0] + t[1], [0.1, 0.05, 0.0], atol=1e-15)


def test_golden_optional_stage_datasets_h5py_only():
    """The optional datasets of graspsmith 0.2 (pregrasp, squeeze, D) read with h5py alone,
    with their units, and old files without them still read (as None)."""
    spec = importlib.util.spec_from_file_location("make_golden", Path(__file__).with_name("make_golden.py"))
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    want = mod.golden_set_with_stages()
    path = GOLDEN / "grasps_v1_stages.h5"
    with h5py.File(path, "r") as f:
        assert int(f.attrs["format_version"]) == 1
        for name, unit in (("pregrasp_joint_values", "rad (revolute) | m (prismatic)"),
                           ("squeeze_joint_values", "rad (revolute) | m (prismatic)"),
                           ("pregrasp_mujoco_qpos", "rad (hinge) | m (slide)"),
                           ("squeeze_mujoco_qpos", "rad (hinge) | m (slide)"),
                           ("max_penetration", "m")):
            np.testing.assert_array_equal(f[name][()], getattr(want, name))
            assert f[name].attrs["unit"] == unit
    got = read_grasp_set(path)
    assert got == want
    old = read_grasp_set(GOLDEN / "grasps_v1.h5")
    assert old.pregrasp_joint_values is None and old.max_penetration is None
