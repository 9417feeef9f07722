"""Hand metadata: registry names, YAML validation errors, user hands by path."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import yaml

from graspsmith.errors import AssetNotFoundError, ConfigError, HandModelError, UnknownHandError
from graspsmith.hands import HandSpec, list_hands, load_hand, load_hand_spec
from graspsmith.hands.registry import SPEC_DIR

ALLEGRO_YAML = SPEC_DIR / "allegro.yaml"


def test_unknown_hand_lists_names():
    with pytest.raises(UnknownHandError) as exc:
        load_hand("allegro_v9")
    msg = str(exc.value)
    assert "allegro_v9" in msg
    for name in list_hands():
        assert name in msg


@pytest.mark.parametrize("name", list_hands())
def test_packaged_specs_validate(name):
    spec = load_hand_spec(SPEC_DIR / f"{name}.yaml")
    assert isinstance(spec, HandSpec) and spec.name == name
    assert set(spec.grasp_links("pinch")) <= set(spec.grasp_links("precision")) <= {k for k, _ in spec.contact_links}
    assert spec.servo is not None and spec.dof is not None  # bundled hands state both
    assert spec.default_grasp_type == "power"


def _write(tmp_path: Path, data: dict, name: str = "hand.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def _allegro_raw() -> dict:
    return yaml.safe_load(ALLEGRO_YAML.read_text())


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda r: r["contact_links"].__setitem__("palm", -2), "contact_links.palm"),
        (lambda r: r.pop("root_body"), "root_body"),
        (lambda r: r["palm"].__setitem__("up", [1, 0]), "palm.up"),
        (lambda r: r["palm"].__setitem__("up", [2, 0, 0]), "palm.up"),  # parallel to approach
        (lambda r: r.__setitem__("grasp_types", {"pinch": ["no_such_link"]}), "grasp_types.pinch"),
        (lambda r: r.__setitem__("colour", "red"), "colour"),
        (lambda r: r["default_q"].__setitem__("ffj1", "bent"), "default_q.ffj1"),
        (lambda r: r.__setitem__("couplings", [{"joint": "ffj3"}]), "couplings[0]"),
        (lambda r: r.__setitem__("servo", {"kp": 10, "torque": 2}), "servo.torque"),
        (lambda r: r.__setitem__("servo", {"kp": 10, "force_limit": -1}), "servo.force_limit"),
        (lambda r: r.__setitem__("servo", {"kp": "stiff"}), "servo.kp"),
        (lambda r: r.__setitem__("grasp_types", {"tripod": "all"}), "grasp_types.tripod"),
        (lambda r: r.__setitem__("grasp_types", {"power": "everything"}), "grasp_types.power"),
        (lambda r: r.__setitem__("grasp_types", {}), "grasp_types"),
        (lambda r: r.__setitem__("dof", "sixteen"), "dof"),
    ],
)
def test_broken_yaml_names_file_and_field(tmp_path, edit, field):
    raw = _allegro_raw()
    edit(raw)
    p = _write(tmp_path, raw)
    with pytest.raises(HandModelError) as exc:
        load_hand_spec(p)
    assert str(p) in str(exc.value) and field in str(exc.value)


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda r: r["contact_links"].__setitem__("no_such_link", 4), "contact_links"),
        (lambda r: r.__setitem__("root_body", "wrist"), "root_body"),
        (lambda r: r["default_q"].__setitem__("ffj1", 9.0), "default_q.ffj1"),
        (lambda r: r["fingers"].__setitem__("index", ["ffj9"]), "fingers.index"),
        (lambda r: r.__setitem__("drop_equalities", ["nope"]), "drop_equalities"),
    ],
)
def test_inconsistent_yaml_names_file_and_field(tmp_path, edit, field):
    raw = _allegro_raw()
    edit(raw)
    p = _write(tmp_path, raw, name=f"bad_{field.replace('.', '_')}.yaml")
    with pytest.raises(HandModelError) as exc:
        load_hand(p)
    assert str(p) in str(exc.value) and field in str(exc.value)


def test_not_yaml_and_missing_file(tmp_path):
    p = tmp_path / "x.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(HandModelError, match="not valid YAML"):
        load_hand_spec(p)
    with pytest.raises(HandModelError, match="not found"):
        load_hand_spec(tmp_path / "missing.yaml")


def test_missing_package_is_reported(tmp_path):
    raw = _allegro_raw()
    raw["model"]["package"] = "no_such_pkg_graspsmith"
    with pytest.raises(AssetNotFoundError, match="no_such_pkg_graspsmith"):
        load_hand(_write(tmp_path, raw))


def test_user_mjcf_by_relative_path(tmp_path):
    """A user's own file next to (or relative to) the YAML; candidates sampled automatically."""
    base = load_hand("robotiq_2f140")
    rel = os.path.relpath(base.model_path, tmp_path)
    raw = {
        "name": "my_gripper",
        "model": {"path": rel},
        "angle": "radian",
        "root_body": "right_gripper",
        "contact_links": {"left_inner_finger": 8, "right_inner_finger": 8},
        "palm": {"link": "right_gripper", "approach": [0, 0, -1], "up": [0, 1, 0]},
    }
    hand = load_hand(_write(tmp_path, raw, "my_gripper.yaml"))
    assert hand.name == "my_gripper"
    assert hand.source["package"] is None and Path(hand.source["file"]) == base.model_path
    assert hand.n_candidates == 16
    # no user couplings: the two outer knuckles stay independent here (2 DoF)
    assert hand.n_dof == 2
    # no grasp_types: power only (every contact link); other types are refused
    assert hand.spec.supported_grasp_types == ("power",) and hand.grasp_mask("power").candidates.all()
    with pytest.raises(ConfigError, match="does not support 'precision'"):
        hand.grasp_mask("precision")


def test_dorsal_cutoff_null_keeps_all_sides(tmp_path):
    import torch

    raw = _allegro_raw()
    raw["dorsal_cutoff"] = None
    hand = load_hand(_write(tmp_path, raw, "allegro_all_sides.yaml"))
    fk = hand.forward_kinematics(torch.zeros(1, 3), torch.eye(3)[None], hand.default_q[None])
    _, nrm = hand.contact_candidates(fk)
    _, approach, _ = hand.palm_frame(fk)
    assert float((nrm[0] @ approach[0]).min()) < -0.9  # the backs of the links are sampled too
    raw["dorsal_cutoff"] = 3
    with pytest.raises(HandModelError, match="dorsal_cutoff"):
        load_hand_spec(_write(tmp_path, raw, "bad_cutoff.yaml"))


def test_servo_of_the_spec_or_the_default_with_a_warning(tmp_path, caplog):
    from graspsmith.rigid.evaluate.evaluate_cfg import ServoCfg, servo_for

    allegro = load_hand_spec(ALLEGRO_YAML)
    assert servo_for(allegro) == ServoCfg(kp=10.0, kv=0.1, force_limit=1.6)  # as before the move
    raw = _allegro_raw()
    del raw["servo"]
    bare = load_hand_spec(_write(tmp_path, raw))
    assert servo_for(bare) == ServoCfg()
    assert "states no servo limits" in caplog.text and str(bare.yaml_path) in caplog.text


def test_stated_dof_is_checked_when_built(tmp_path):
    raw = _allegro_raw()
    raw["dof"] = 15
    p = _write(tmp_path, raw, "allegro_dof.yaml")
    with pytest.raises(HandModelError, match="field 'dof': the spec states 15, the built hand has 16"):
        load_hand(p)


def test_unsupported_and_unknown_grasp_types_are_one_error_type(tmp_path):
    text = (SPEC_DIR / "robotiq_2f85.yaml").read_text()
    assert "  power: all\n" in text
    (tmp_path / "no_power.yaml").write_text(text.replace("  power: all\n", ""))
    spec = load_hand_spec(tmp_path / "no_power.yaml")
    assert spec.supported_grasp_types == ("precision", "pinch") and spec.default_grasp_type == "precision"
    with pytest.raises(ConfigError, match="does not support 'power'"):
        spec.check_grasp_type("power")
    with pytest.raises(ConfigError, match="did you mean 'pinch'"):
        spec.check_grasp_type("pintch")
    assert load_hand_spec(ALLEGRO_YAML).default_grasp_type == "power"
