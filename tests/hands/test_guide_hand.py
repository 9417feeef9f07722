"""docs/hands.md, followed: the guide's hand (robosuite's Jaco three-finger gripper, not
bundled) generates and evaluates end to end from the very file the guide shows, also under
a name that a bundled hand has."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
import yaml

from graspsmith.cli.main import main
from graspsmith.hands import hand_spec, load_hand

GUIDE_YAML = Path(__file__).parents[2] / "docs" / "examples" / "jaco_three_finger.yaml"
TINY = ["--object", "primitive:sphere:r=0.035", "--num-grasps", "2", "--batch-size", "2", "--contacts", "4",
        "--steps", "30", "--refine-steps", "5", "--workers", "1", "--threads", "1", "--no-progress"]
EVAL = ["--protocols", "graspqp", "--no-pictures", "--no-progress", "--workers", "1"]


def test_the_guide_shows_this_file():
    doc = (GUIDE_YAML.parents[1] / "hands.md").read_text()
    assert "examples/jaco_three_finger.yaml" in doc
    raw = yaml.safe_load(GUIDE_YAML.read_text())
    for value in (raw["model"]["path"], "drop_equalities", "force_limit: 0.3", raw["root_body"]):
        assert str(value) in doc


def test_guide_hand_builds_as_described():
    spec = hand_spec(GUIDE_YAML)
    assert spec.model_package == "robosuite" and "jaco" not in " ".join(__import__("graspsmith").hands.list_hands())
    hand = load_hand(GUIDE_YAML)
    assert hand.n_dof == 3 and hand.joint_names == ["joint_thumb", "joint_index", "joint_pinky"]
    assert hand.mj_model.njnt == 6 and hand.n_candidates == 50
    # pinch holds the pinky open
    frozen = {n for n, f in zip(hand.joint_names, hand.grasp_mask("pinch").frozen_joints.tolist(), strict=True) if f}
    assert frozen == {"joint_pinky"}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The guide's file as it is, and a copy renamed ``allegro``; 2 grasps each."""
    base = tmp_path_factory.mktemp("guide")
    renamed = base / "my_allegro.yaml"
    renamed.write_text(GUIDE_YAML.read_text().replace("name: jaco_three_finger", "name: allegro"))
    out = {}
    for key, path in (("jaco", GUIDE_YAML), ("allegro", renamed)):
        out[key] = base / f"run_{key}"
        assert main(["rigid", "generate", "--hand", str(path), "--grasp-type", "power", *TINY,
                     "--out", str(out[key])]) == 0
    return out


def _evaluate(run: Path, report: Path, capsys) -> dict:
    capsys.readouterr()
    assert main(["rigid", "evaluate", str(run), "--out", str(report), *EVAL]) == 0
    capsys.readouterr()
    return json.loads((report / "metrics.json").read_text())


def test_guide_hand_generates_and_evaluates(runs, tmp_path, capsys):
    run = runs["jaco"]
    assert (run / "hand_spec.yaml").read_bytes() == GUIDE_YAML.read_bytes()
    m = _evaluate(run, tmp_path / "report", capsys)
    assert m["servos"] == {"jaco_three_finger": {"kp": 10.0, "kv": 0.1, "force_limit": 0.3, "armature": 0.001}}
    assert m["protocols"]["graspqp"]["overall"]["n_grasps"] == 2
    rows = json.loads(next((tmp_path / "report" / "trials").glob("*.json")).read_text())["rows"]
    assert [len(r["joint_values"]) for r in rows] == [3, 3]


def test_a_user_hand_named_like_a_bundled_one_keeps_its_own_spec(runs, tmp_path, capsys):
    m = _evaluate(runs["allegro"], tmp_path / "report", capsys)
    # the copy's servo (0.3 N m), not the bundled Allegro's 1.6 N m; its 3 joints
    assert m["servos"]["allegro"]["force_limit"] == 0.3
    assert m["protocols"]["graspqp"]["overall"]["n_grasps"] == 2


def test_a_changed_stored_spec_is_refused_in_one_line(runs, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(runs["allegro"], run)
    spec = run / "hand_spec.yaml"
    spec.write_text(spec.read_text().replace("force_limit: 0.3", "force_limit: 3.0"))
    assert main(["rigid", "evaluate", str(run), "--out", str(tmp_path / "r"), *EVAL]) == 2
    err = capsys.readouterr().err.strip().splitlines()  # the run's manifest refuses it first
    assert len(err) == 1 and "hand_spec.yaml is damaged" in err[0]
    # past the manifest (files made by other tools), the spec's hash in run.json still refuses it
    assert main(["--trust-unverified", "rigid", "evaluate", str(run), "--out", str(tmp_path / "r2"),
                 *EVAL]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "hand_spec.yaml does not match the SHA-256" in err[0]
    from graspsmith.data.manifest import TRUST_ENV, trust_unverified

    assert TRUST_ENV not in os.environ and not trust_unverified()  # the flag ends with its command


def test_a_run_without_stored_spec_falls_back_to_the_name_and_checks_it(runs, tmp_path, capsys, caplog):
    """Old runs (no hand_spec.yaml) use the registered hand of their name, with a warning;
    here that is the bundled 16-joint Allegro, which does not fit the 3-joint grasps."""
    run = tmp_path / "run"
    shutil.copytree(runs["allegro"], run)
    (run / "hand_spec.yaml").unlink()
    assert main(["rigid", "evaluate", str(run), "--out", str(tmp_path / "r"), *EVAL]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "has the joints" in err[0] and "joint_thumb" in err[0]
    assert "stores no hand_spec.yaml" in caplog.text
