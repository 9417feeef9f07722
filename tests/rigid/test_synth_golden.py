"""The same seed gives the same grasps: a tiny synthesis against a stored run.

``tests/data/golden/synth_allegro_seed0.h5`` holds 4 grasps of the Allegro hand on
ycb:006_mustard_bottle (batch 4, 20 MALA* steps with resets, float32, seed 0), written by
``tests/rigid/make_synth_golden.py`` from the code before the code-health refactor of
issue #8. A refactor (moving code, renaming, routing the compiled/torch choice through one
switch) must not change a single grasp: integer arrays must be identical, and float arrays
and energies equal to float32 rounding (:data:`ATOL`, :data:`RTOL`).

Why not bit-identical: on 2026-12-20 a fresh install (same pinned torch, numpy, warp and
numba; newer releases of unpinned dependencies) gave the same grasps to within 1.9e-8 m
(translations), 6e-8 (joints), 1.8e-6 (contact normals) and a relative 1e-7 (energies),
float32 rounding of a library's arithmetic, not of ours. A change of the code or of a
geometry library is far larger: the same run with trimesh 4.12.2 instead of 5.2.5 (which,
among other differences, tessellates the hand's capsules with 122 instead of 146 vertices)
moves the translations by 0.22 m.

A deliberate change of results (the energy, a default, the sampler) makes this test fail by
design. Then regenerate the stored run from the repository root and commit it with the
change, saying why the grasps changed:

    PYTHONPATH=src python tests/rigid/make_synth_golden.py
"""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import numpy as np

from graspsmith.data.grasp_io import read_grasp_set

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("make_synth_golden", HERE / "make_synth_golden.py")
assert _spec is not None and _spec.loader is not None
make_synth_golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_synth_golden)


#: Tolerances of every float array and energy (metres, radians, unit normals, joint values):
#: float32 rounding, well above the drift measured above.
ATOL = 5e-5
RTOL = 2e-6


def _same(got: np.ndarray, want: np.ndarray, name: str) -> None:
    if want.dtype.kind == "f":
        np.testing.assert_allclose(got, want, rtol=RTOL, atol=ATOL, err_msg=name)
    else:
        np.testing.assert_array_equal(got, want, err_msg=name)


def test_tiny_synthesis_matches_the_stored_run():
    want = read_grasp_set(make_synth_golden.GOLDEN, require_checksum=True)
    got = make_synth_golden.run().grasps
    assert got.n_grasps == want.n_grasps == 4
    for name in ("hand_name", "object_id", "grasp_type", "joint_names", "mujoco_joint_names", "seed"):
        assert getattr(got, name) == getattr(want, name), name
    arrays = [f.name for f in dataclasses.fields(want) if isinstance(getattr(want, f.name), np.ndarray)]
    assert "translation" in arrays and "contact_points" in arrays
    for name in arrays:
        _same(getattr(got, name), getattr(want, name), name)
    assert got.energies.keys() == want.energies.keys()
    for name in want.energies:
        _same(got.energies[name], want.energies[name], f"energy {name}")


def test_the_stored_schedule_is_the_short_run_schedule():
    from graspsmith.rigid.optimize.mala_cfg import MalaCfg

    assert make_synth_golden.golden_cfg().mala == MalaCfg().for_steps(make_synth_golden.STEPS)
