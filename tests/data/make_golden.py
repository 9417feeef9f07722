"""Write the golden grasp files ``tests/data/golden/grasps_v1*.h5`` (+ ``meta_v1*.json``).

Run once per format version, from the repository root, and commit the output:

    python tests/data/make_golden.py

Never regenerate the files of an existing version: ``test_grasp_golden.py`` reads them with
h5py alone, so a change of the writer that old files would not survive makes it fail.

The set: 3 grasps of a 2-DoF hand (3 MuJoCo joints, the third coupled to the second) on a
unit-scaled object, 2 contacts each. Grasp 1 is rotated 90 deg about z and shifted by
t = (0.1, 0, 0) m, and its first contact is the hand-frame point (0.05, 0, 0) m, so it must
sit at R(q) @ (0.05, 0, 0) + t = (0.1, 0.05, 0) m in the object frame.
"""

from __future__ import annotations

import math
import shutil
import tempfile
from pathlib import Path

import numpy as np

from graspsmith.data.grasp_io import write_grasp_set
from graspsmith.data.grasp_set import GraspSet

GOLDEN = Path(__file__).resolve().parent / "golden"


def golden_set() -> GraspSet:
    h = math.sqrt(0.5)
    return GraspSet(
        hand_name="golden_hand",
        hand_model_file="golden_hand.xml",
        hand_source={"package": "graspsmith-tests", "version": "1", "file": "golden_hand.xml"},
        object_id="cube_5cm",
        object_scale=1.0,
        object_source="tests/cube_5cm.obj",
        grasp_type="pinch",
        joint_names=("thumb", "index"),
        translation=np.array([[0.0, 0.0, 0.1], [0.1, 0.0, 0.0], [0.0, -0.08, 0.02]]),
        quaternion_wxyz=np.array([[1.0, 0.0, 0.0, 0.0], [h, 0.0, 0.0, h], [0.0, 1.0, 0.0, 0.0]]),
        joint_values=np.array([[0.1, 0.2], [0.3, 0.4], [-0.5, 1.5]]),
        mujoco_joint_names=("thumb_j", "index_j1", "index_j2"),
        mujoco_qpos=np.array([[0.1, 0.2, 0.2], [0.3, 0.4, 0.4], [-0.5, 1.5, 1.5]]),
        contact_points=np.array([
            [[0.0, 0.0, 0.025], [0.0, 0.01, 0.025]],
            [[0.1, 0.05, 0.0], [0.025, 0.0, 0.0]],
            [[0.0, -0.025, 0.0], [0.0, 0.025, 0.0]],
        ]),
        contact_normals=np.array([
            [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]],
            [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]],
            [[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]],
        ]),
        contact_indices=np.array([[3, 17], [0, 5], [81, 42]]),
        energies={
            "total": np.array([0.5, 1.25, 3.0]),
            "fc": np.array([0.25, 1.0, 2.0]),
            "dis": np.array([0.125, 0.125, 0.5]),
        },
        seed=7,
        grasp_ids=np.array([10, 11, 12]),
    )


def golden_set_with_stages() -> GraspSet:
    """The golden set plus the optional datasets added in graspsmith 0.2 (pregrasp, squeeze,
    max_penetration): an additive change of format version 1."""
    import dataclasses

    gs = golden_set()
    pre = gs.joint_values - 0.05
    sq = gs.joint_values + 0.05
    return dataclasses.replace(
        gs,
        pregrasp_joint_values=pre, squeeze_joint_values=sq,
        pregrasp_mujoco_qpos=np.concatenate([pre, pre[:, 1:]], axis=1),
        squeeze_mujoco_qpos=np.concatenate([sq, sq[:, 1:]], axis=1),
        max_penetration=np.array([0.0, 0.0005, 0.002]),
    )


def main() -> None:
    GOLDEN.mkdir(exist_ok=True)
    for gs, stem, note in ((golden_set(), "v1", "golden file of format version 1"),
                           (golden_set_with_stages(), "v1_stages",
                            "golden file of format version 1 with the optional stage datasets")):
        if (GOLDEN / f"grasps_{stem}.h5").exists():
            continue  # never regenerate a committed golden file
        with tempfile.TemporaryDirectory() as tmp:
            h5 = Path(tmp) / "grasps.h5"
            meta = write_grasp_set(h5, gs, {"note": note})
            shutil.copyfile(h5, GOLDEN / f"grasps_{stem}.h5")
            shutil.copyfile(meta, GOLDEN / f"meta_{stem}.json")


if __name__ == "__main__":
    main()
