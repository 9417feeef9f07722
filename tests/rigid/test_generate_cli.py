"""`graspsmith rigid generate` end to end on a real hand and object (short runs)."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from graspsmith.cli.main import main

# 2 refinement steps, not 300: these tests are about the command (outputs, resume, refusals);
# the refinement has its own tests (tests/rigid/optimize/test_refine*.py).
FAST = ["--steps", "30", "--refine-steps", "2", "--num-grasps", "4", "--batch-size", "4", "--no-progress",
        "--threads", "2"]


def _run(tmp_path, *extra, out="run"):
    return main(["rigid", "generate", "--hand", "allegro", "--object", "primitive:sphere",
                 "--out", str(tmp_path / out), *FAST, *extra])


def test_generate_writes_readable_grasps_and_resumes(tmp_path, capsys):
    assert _run(tmp_path) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["grasps"] == 4 and summary["batches_computed"] == 1
    out = tmp_path / "run"
    meta = json.loads((out / "meta.json").read_text())
    assert meta["config"]["hand"] == "allegro" and meta["hand"]["name"] == "allegro"
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(out / "hand_model.xml"))
    with h5py.File(out / "grasps.h5", "r") as f:
        assert f["mujoco_qpos"].shape == (4, model.nq)
    with h5py.File(out / "grasps.h5", "r") as f:  # readable without graspsmith
        assert f["translation"].shape == (4, 3)
        q = f["quaternion_wxyz"][()]
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6)
        assert f["joint_values"].shape[0] == 4
        assert f["contact_points"].shape == (4, 12, 3)
        assert np.isfinite(f["energies/total"][()]).all()
    before = (out / "grasps.h5").read_bytes()
    # Same command again: nothing is recomputed, nothing is overwritten with other results.
    assert _run(tmp_path) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["batches_computed"] == 0 and summary["batches_resumed"] == 1
    with h5py.File(out / "grasps.h5", "r") as f:
        assert f["translation"].shape == (4, 3)
    assert before[:8] == (out / "grasps.h5").read_bytes()[:8]


def test_rerun_with_other_config_is_refused(tmp_path, capsys):
    assert _run(tmp_path) == 0
    capsys.readouterr()
    assert _run(tmp_path, "--seed", "7") == 2
    err = capsys.readouterr().err.strip()
    assert "different" in err and "configuration" in err
    assert "seed: 0 -> 7" in err and len(err.splitlines()) == 1  # names the setting


def test_mesh_replaced_at_the_same_path_is_not_resumed(tmp_path, capsys):
    import trimesh

    mesh = tmp_path / "object.obj"
    trimesh.creation.box(extents=(0.08, 0.06, 0.05)).export(mesh)
    argv = ["--object", str(mesh)]
    assert _run(tmp_path, *argv) == 0
    capsys.readouterr()
    trimesh.creation.icosphere(radius=0.04).export(mesh)  # another object, same path
    assert _run(tmp_path, *argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert f"the content of inputs.object ({mesh}) changed" in err, err
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert set(run["inputs"]) == {"object", "hand_spec", "hand_model", "hand_assets"}


def test_run_directory_is_self_contained(tmp_path, capsys):
    """hand_model.xml loads its meshes from OUT/hand_assets through a relative meshdir."""
    import shutil
    import xml.etree.ElementTree as ET

    import mujoco

    assert _run(tmp_path) == 0
    capsys.readouterr()
    moved = tmp_path / "elsewhere" / "copy"
    shutil.copytree(tmp_path / "run", moved)
    shutil.rmtree(tmp_path / "run")
    root = ET.parse(moved / "hand_model.xml").getroot()
    assert root.find("compiler").get("meshdir") == "hand_assets"
    files = [e.get("file") for e in root.iter() if e.get("file")]
    assert files and not [f for f in files if f.startswith("/") or ".." in f]
    for f in files:
        assert (moved / "hand_assets" / f).is_file(), f
    assert "site-packages" not in (moved / "hand_model.xml").read_text()
    model = mujoco.MjModel.from_xml_path(str(moved / "hand_model.xml"))
    assert model.nmesh == len(files)
    with h5py.File(moved / "grasps.h5", "r") as f:
        assert f["mujoco_qpos"].shape[1] == model.nq


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--hand", "no_such_hand"], "no_such_hand"),
        (["--object", "/nonexistent/mesh.obj"], "mesh.obj"),
        (["--grasp-type", "punch"], "punch"),
        (["--num-grasps", "-3"], "-3"),
        (["--steps", "-1"], "-1"),
        # an 80 mm box written in millimetres, a 1 mm sphere, a 2 m box
        (["--object", "primitive:box:x=80,y=60,z=50"], "--scale 0.001 (the mesh is in millimetres?)"),
        (["--object", "primitive:sphere:r=0.0005"], "too small for hand 'allegro'"),
        (["--object", "primitive:box:x=2,y=1,z=1"], "2 m across (scale 1), too large"),
        (["--contacts", "100000"], "exceed the 96 contact candidates"),
        (["--contacts", "97"], "use at most 96"),
    ],
)
def test_bad_input_fails_with_one_clear_line_and_leaves_nothing(tmp_path, capsys, args, needle):
    base = {"--hand": "allegro", "--object": "primitive:sphere"}
    for k, v in zip(args[::2], args[1::2], strict=True):
        base[k] = v
    argv = ["rigid", "generate", "--out", str(tmp_path / "bad"), *FAST]
    for k, v in base.items():
        argv += [k, v]
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and needle in err
    assert not (tmp_path / "bad" / "grasps.h5").exists()


def test_unusable_mesh_paths_get_one_clear_line(tmp_path, capsys):
    tri = tmp_path / "triangle.obj"
    tri.write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n")
    folder = tmp_path / "meshdir"
    folder.mkdir()
    (folder / "a.obj").write_text(tri.read_text())
    for obj, needle in ((tri, "the mesh is flat"), (folder, "`graspsmith rigid dataset`")):
        code = main(["rigid", "generate", "--hand", "allegro", "--object", str(obj),
                     "--out", str(tmp_path / "bad"), *FAST])
        err = capsys.readouterr().err.strip()
        assert code == 2 and len(err.splitlines()) == 1 and needle in err, err
        assert not (tmp_path / "bad").exists()


def test_no_size_check_lets_an_odd_object_through(tmp_path, capsys):
    """The check is a guard against unit errors, not a limit: it can be switched off."""
    assert _run(tmp_path, "--object", "primitive:box:x=1.5,y=1,z=1", "--no-size-check") == 0
    assert json.loads(capsys.readouterr().out)["grasps"] == 4


def test_parallel_workers_give_the_same_grasps(tmp_path, capsys):
    common = ["rigid", "generate", "--hand", "allegro", "--object", "primitive:sphere", "--steps", "20",
              "--refine-steps", "10", "--num-grasps", "6", "--batch-size", "3", "--no-progress", "--threads", "2"]
    assert main([*common, "--workers", "1", "--out", str(tmp_path / "serial")]) == 0
    assert main([*common, "--workers", "2", "--out", str(tmp_path / "parallel")]) == 0
    capsys.readouterr()
    with h5py.File(tmp_path / "serial" / "grasps.h5") as a, h5py.File(tmp_path / "parallel" / "grasps.h5") as b:
        assert a["translation"].shape == (6, 3)
        for key in ("translation", "quaternion_wxyz", "joint_values", "contact_indices", "grasp_ids"):
            np.testing.assert_allclose(b[key][()], a[key][()], rtol=1e-5, atol=1e-6, err_msg=key)


def test_workers_option_auto_and_validation(tmp_path, capsys):
    from graspsmith.cli.inputs import workers_arg

    assert workers_arg("auto") >= 1 and workers_arg("3") == 3
    base = ["rigid", "generate", "--hand", "allegro", "--object", "primitive:sphere", "--steps", "1",
            "--num-grasps", "2", "--batch-size", "2", "--no-progress"]
    for bad in ("0", "two"):
        assert main([*base, "--workers", bad, "--out", str(tmp_path / bad)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "--workers" in err and bad in err


def test_default_grasp_type_is_the_specs_and_is_logged(tmp_path, capsys, caplog):
    """A hand whose spec lists precision and pinch only (the 2F-85's spec without its power
    line): without --grasp-type it runs precision (said in the log); power is refused up
    front in one line."""
    from graspsmith.hands.registry import SPEC_DIR

    text = (SPEC_DIR / "robotiq_2f85.yaml").read_text()
    assert "  power: all\n" in text
    spec = tmp_path / "gripper_no_power.yaml"
    spec.write_text(text.replace("  power: all\n", ""))
    base = ["rigid", "generate", "--hand", str(spec), "--object", "primitive:box:x=0.05,y=0.04,z=0.06",
            "--steps", "2", "--refine-steps", "0", "--num-grasps", "2", "--batch-size", "2", "--contacts", "4",
            "--no-progress", "--workers", "1"]
    assert main([*base, "--grasp-type", "power", "--out", str(tmp_path / "power")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not support 'power'" in err[0] and "precision, pinch" in err[0]
    assert not (tmp_path / "power").exists()
    assert main([*base, "--out", str(tmp_path / "default")]) == 0
    capsys.readouterr()
    assert "grasp type: precision (the default of hand robotiq_2f85" in caplog.text
    with h5py.File(tmp_path / "default" / "grasps.h5") as f:
        assert f.attrs["grasp_type"] == "precision"


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--hand", "alegro"], "did you mean 'allegro'"),
        (["--object", "ycb:006_mustard_botle"], "did you mean 'ycb:006_mustard_bottle'"),
        (["--object", "/nonexistent/mesh.obj"], "mesh file not found"),
        (["--grasp-type", "precison"], "did you mean 'precision'"),
        (["--out", "/proc/version/run"], "is a file"),
    ],
)
def test_bad_inputs_fail_before_torch_loads(args, needle):
    """Checked from the YAML and the file system alone: no torch, no MuJoCo, no bar."""
    import subprocess
    import sys

    argv = {"--hand": "allegro", "--object": "ycb:006_mustard_bottle", "--out": "/tmp/never-made"}
    argv.update(zip(args[::2], args[1::2], strict=True))
    code = ("import sys\nfrom graspsmith.cli.main import main\n"
            f"rc = main(['rigid', 'generate', *{[x for kv in argv.items() for x in kv]!r}])\n"
            "print(rc, 'torch' in sys.modules, 'mujoco' in sys.modules)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.stdout.split() == ["2", "False", "False"], res
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def test_squeeze_flag_reaches_the_run_config_and_stray_options_are_refused(tmp_path, capsys):
    """``--squeeze wrench`` is recorded in the run's config (what the stored squeeze was made
    with; the rule itself: test_squeeze_wrench.py); the wrench-only options are refused with
    ``--squeeze geometric`` before anything is written."""
    from graspsmith.cli.inputs import SQUEEZE_CHOICES, STIFFNESS_CHOICES
    from graspsmith.rigid.stages import SQUEEZE_RULES, STIFFNESS_SOURCES

    assert SQUEEZE_CHOICES == SQUEEZE_RULES and STIFFNESS_CHOICES == STIFFNESS_SOURCES
    assert _run(tmp_path, "--squeeze-force", "2", out="bad") == 2
    err = capsys.readouterr().err.strip()
    assert "--squeeze geometric" in err and "2.0" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "bad").exists()
    assert _run(tmp_path, "--squeeze", "wrench", "--squeeze-force", "0.5", "--stiffness", "softest",
                out="wrench") == 0
    capsys.readouterr()
    stages = json.loads((tmp_path / "wrench" / "meta.json").read_text())["config"]["stages"]
    assert stages["squeeze"] == "wrench" and stages["squeeze_force"] == 0.5 and stages["stiffness"] == "softest"
    with h5py.File(tmp_path / "wrench" / "grasps.h5", "r") as f:
        assert np.isfinite(f["squeeze_joint_values"][()]).all()


def test_self_penetration_flag_reaches_the_run_config(tmp_path, capsys):
    """``--self-penetration spheres`` (the reference's term, an ablation) is recorded in the
    run's config; the default is the geom term; the CLI's choices are the config's."""
    from graspsmith.cli.inputs import SELF_PENETRATION_CHOICES
    from graspsmith.rigid.energy.total_cfg import SELF_PENETRATION_MODELS

    assert SELF_PENETRATION_CHOICES == SELF_PENETRATION_MODELS
    assert _run(tmp_path, "--self-penetration", "spheres", out="spheres") == 0
    capsys.readouterr()
    energy = json.loads((tmp_path / "spheres" / "meta.json").read_text())["config"]["energy"]
    assert energy["self_penetration"] == "spheres"
    with pytest.raises(SystemExit):  # argparse refuses an unknown choice
        _run(tmp_path, "--self-penetration", "boxes", out="bad")
    assert "invalid choice: 'boxes'" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()


def test_self_contact_steps_flag_reaches_the_run_config(tmp_path, capsys):
    """``--self-contact-steps 0`` switches the refinement's self-contact phase off and is
    recorded in the run's config (the default is 300); a negative count is one clear line."""
    assert _run(tmp_path, "--self-contact-steps", "0", out="off") == 0
    capsys.readouterr()
    refine = json.loads((tmp_path / "off" / "meta.json").read_text())["config"]["refine"]
    assert refine["self_steps"] == 0 and refine["n_steps"] == 2
    assert _run(tmp_path, "--self-contact-steps", "-1", out="bad") != 0
    assert "self_steps must be >= 0, got -1" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()
