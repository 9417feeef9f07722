"""The GNN models shipped in the package: their cards match the files, they load and
predict on the bundled sample, and a model for another cloth type is refused."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

pytest.importorskip("torch_geometric")

from graspsmith.cli.main import main as cli_main  # noqa: E402
from graspsmith.cloth.assets import make_cloth  # noqa: E402
from graspsmith.cloth.camera import DepthCamera, render_point_cloud  # noqa: E402
from graspsmith.cloth.estimate.gnn import MODEL_FORMAT_VERSION, load_model  # noqa: E402
from graspsmith.cloth.estimate.graph import INPUT_MODES  # noqa: E402
from graspsmith.cloth.estimate.shipped import (  # noqa: E402
    MODELS_DIR,
    card_path,
    read_card,
    shipped_model,
    shipped_name,
)
from graspsmith.cloth.sample_format import BUNDLED_DIR, read_sample, write_sample  # noqa: E402
from graspsmith.cloth.types import CLOTH_TYPES, ClothState  # noqa: E402
from graspsmith.data.integrity import sha256_file  # noqa: E402
from graspsmith.errors import ModelFileError  # noqa: E402

SHIPPED = sorted(MODELS_DIR.glob("*.pt"))
#: the models for cloth on the table (the hanging ones are picked for hanging samples only)
TABLE = [p for p in SHIPPED if read_card(p).get("state_kind", "crumpled") == "crumpled"]


def test_a_camera_and_a_mesh_model_are_shipped_for_every_cloth_type():
    assert {p.stem for p in SHIPPED} >= {f"{c}_{i}" for c in CLOTH_TYPES for i in INPUT_MODES}
    assert all((BUNDLED_DIR / f"{c}.h5").stat().st_size < 200_000 for c in ("towel", "tshirt"))
    assert all(p.stat().st_size < 1_000_000 for p in SHIPPED)


@pytest.mark.parametrize("model", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_card_matches_the_file(model):
    card = read_card(model)
    assert card["sha256"] == sha256_file(model) and card["bytes"] == model.stat().st_size
    assert card["model_file"] == model.name
    est = load_model(model)
    kind = card.get("state_kind", "crumpled")  # cards made before hanging models: crumpled
    assert shipped_name(card["cloth_type"], card["input_mode"], kind) == model.stem
    assert (est.cloth_type, est.input_mode, est.state_kind) == (card["cloth_type"], card["input_mode"], kind)
    assert card["format_version"] == MODEL_FORMAT_VERSION
    assert card["train_command"].startswith("graspsmith cloth train")
    assert card["data"]["n_samples"] == card["n_train"] + card["n_val"] >= 1
    assert card["n_val"] > 0 or card["best_val_loss"] is None  # no validation: no val loss
    assert card["epochs"] == {"mesh": 80, "pointcloud": 50}[card["input_mode"]]
    assert shipped_model(card["cloth_type"], card["input_mode"], state_kind=kind) == model


@pytest.mark.parametrize("cloth", ["towel", "tshirt"])
@pytest.mark.parametrize("inp", ["pointcloud", "mesh"])
def test_shipped_model_predicts_on_the_bundled_sample(tmp_path, cloth, inp, capsys):
    png = tmp_path / "grasps.png"
    assert cli_main(["cloth", "predict", "--sample", cloth, "--input", inp,
                     "--draw", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "gnn" and out["input_mode"] == inp and out["cloth_type"] == cloth
    assert out["settings"]["model"] == str(MODELS_DIR / f"{cloth}_{inp}.pt")
    assert len(out["grasps"]) == 2 and png.stat().st_size > 1000
    s = read_sample(BUNDLED_DIR / f"{cloth}.h5", require_checksum=True)
    assert s.state.asset.cloth_type == cloth
    a, b = (np.array(g["position"]) for g in out["grasps"])
    assert np.linalg.norm(a[:2] - b[:2]) >= 0.2  # the default separation
    for g in out["grasps"]:
        assert 0 <= g["target_vertex"] < len(s.state.vertices)


def _rest_sample(tmp_path, cloth_type="tshirt"):
    """A sample of the cloth lying flat at rest (no simulation: milliseconds)."""
    asset = make_cloth(cloth_type)
    st = ClothState(asset, asset.rest_vertices.copy(), {"engine": "analytic", "state": "crumpled"})
    d = tmp_path / cloth_type
    d.mkdir()
    return write_sample(d / "sample_000000.h5", st,
                        render_point_cloud(st.vertices, asset.faces, DepthCamera(width=80, height=60)),
                        seed=0, sample_index=0, scores=None)


@pytest.mark.parametrize("model", TABLE, ids=[p.stem for p in TABLE])
def test_gnn_without_model_picks_the_shipped_model_of_the_sample_cloth(tmp_path, model, capsys):
    """``cloth predict`` with no ``--model`` takes the model shipped for the sample's cloth
    type and ``--input``, and proposes two grasps on a vertex of that cloth."""
    card = read_card(model)
    sample = _rest_sample(tmp_path, card["cloth_type"])
    capsys.readouterr()
    assert cli_main(["cloth", "predict", "--sample", str(sample), "--input", card["input_mode"]]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["cloth_type"], out["input_mode"]) == (card["cloth_type"], card["input_mode"])
    assert out["settings"]["model"] == str(model)
    n = len(make_cloth(card["cloth_type"]).rest_vertices)
    assert len(out["grasps"]) == 2
    assert all(0 <= g["target_vertex"] < n for g in out["grasps"])


def test_a_model_for_another_cloth_type_is_refused(tmp_path, capsys):
    sample = _rest_sample(tmp_path)
    towel = MODELS_DIR / "towel_pointcloud.pt"
    capsys.readouterr()
    rc = cli_main(["cloth", "predict", "--model", str(towel), "--sample", str(sample)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "'towel', not 'tshirt'" in err[0]


def test_a_cloth_type_with_no_shipped_model_gets_the_recipe(tmp_path):
    for suffix in (".pt", ".card.json"):
        shutil.copyfile(MODELS_DIR / f"towel_mesh{suffix}", tmp_path / f"towel_mesh{suffix}")
    with pytest.raises(ModelFileError) as exc:
        shipped_model("tshirt", "pointcloud", models_dir=tmp_path)
    msg = str(exc.value)
    assert "\n" not in msg and "no shipped pointcloud model for cloth type 'tshirt'" in msg
    assert "(shipped: towel_mesh)" in msg
    assert "--cloth tshirt" in msg and "graspsmith cloth train" in msg and "--epochs 50" in msg
    assert "--class-weight-power 0.5" in msg  # the T-shirt models' recipe


def test_the_recipe_names_the_class_weights_each_shipped_model_was_trained_with():
    from graspsmith.cloth.estimate.gnn import load_model
    from graspsmith.cloth.estimate.shipped import RECIPE_CLASS_WEIGHT_POWER, make_command

    seen = 0
    for pt in sorted(MODELS_DIR.glob("*.pt")):
        est = load_model(pt)
        power = est.meta["train_cfg"].get("class_weight_power", 1.0)  # older models: 1
        key = (est.cloth_type, est.input_mode, est.state_kind)
        assert RECIPE_CLASS_WEIGHT_POWER.get(key, 1.0) == power, pt.name
        assert (f"--class-weight-power {power}" in make_command(*key)) == (power != 1.0)
        assert (f"--class-weight-power {power}" in read_card(pt)["train_command"]) == (power != 1.0), pt.name
        assert ("--state hanging" in make_command(*key)) == (est.state_kind == "hanging")
        seen += 1
    assert seen == len(SHIPPED) >= 6


def test_a_model_that_does_not_match_its_card_is_refused(tmp_path):
    src = MODELS_DIR / "towel_mesh.pt"
    shutil.copyfile(src, tmp_path / src.name)
    card = read_card(src)
    card["sha256"] = "0" * 64
    card_path(tmp_path / src.name).write_text(json.dumps(card))
    with pytest.raises(ModelFileError, match="does not match its card"):
        shipped_model("towel", "mesh", models_dir=tmp_path)
    card["sha256"], card["format_version"] = sha256_file(src), MODEL_FORMAT_VERSION + 1
    card_path(tmp_path / src.name).write_text(json.dumps(card))
    with pytest.raises(ModelFileError, match="format version"):
        shipped_model("towel", "mesh", models_dir=tmp_path)


@pytest.mark.cloth
def test_evaluate_gnn_runs_without_a_model(tmp_path):
    """``cloth evaluate --method gnn`` with no ``--model``: the shipped camera model."""
    pytest.importorskip("bpy")
    data = tmp_path / "data"
    data.mkdir()
    for suffix in (".h5", ".h5.sha256"):
        shutil.copyfile(BUNDLED_DIR / f"towel{suffix}", data / f"sample_000000{suffix}")
    (data / "sample_000000.h5.sha256").write_text(
        (BUNDLED_DIR / "towel.h5.sha256").read_text().replace("towel.h5", "sample_000000.h5"))
    out = tmp_path / "rep"
    assert cli_main(["cloth", "evaluate", "--method", "gnn", "--data", str(data), "--out", str(out),
                     "--no-progress", "--render", "0", "--settle-time", "0.5"]) == 0
    run = json.loads((out / "run.json").read_text())["config"]["method_config"]
    assert run["model"] == str(MODELS_DIR / "towel_pointcloud.pt")
    assert run["model_sha256"] == sha256_file(MODELS_DIR / "towel_pointcloud.pt")
    assert json.loads((out / "metrics.json").read_text())["n_records"] == 1


def test_gnn_defaults_per_input_and_key_nms(capsys):
    """The camera model's defaults (screen, adjacent pairing on suppressed key calls, 0.5 m)
    are in its settings; the mesh model's are as before, with no ``key_nms`` recorded (so an
    evaluation's fingerprint is unchanged); the old camera setting is three flags away; a
    ``--key-nms`` without adjacent pairing is refused with one line."""
    from graspsmith.cloth.estimate.gnn import predict_grasps
    from graspsmith.cloth.evaluate.gripper import ParallelJawGripper
    from graspsmith.cloth.methods import method_settings
    from graspsmith.cloth.methods.gnn import DEFAULTS, GNNMethod
    from graspsmith.errors import ConfigError

    base = ["cloth", "predict", "--sample", "towel"]

    def settings(*extra):
        assert cli_main([*base, *extra]) == 0
        out = json.loads(capsys.readouterr().out)
        return out, out["settings"]

    out, cam = settings()
    want = DEFAULTS["pointcloud"]
    assert (cam["pair"], cam["key_nms"], cam["min_separation"], cam["screen"]) == (
        want["pair"], want["key_nms"], want["min_separation"], want["screen"])
    s = read_sample(BUNDLED_DIR / "towel.h5")
    est = load_model(shipped_model("towel", "pointcloud"))
    r = predict_grasps(est, state=s.state, point_cloud=s.point_cloud, pair="adjacent",
                       key_nms=want["key_nms"], min_separation=want["min_separation"],
                       screen_gripper=ParallelJawGripper() if want["screen"] else None)
    np.testing.assert_allclose([g["position"] for g in out["grasps"]], [p.position for p in r.poses])
    _, mesh = settings("--input", "mesh")
    assert "key_nms" not in mesh and "no_screen" not in mesh
    assert (mesh["pair"], mesh["min_separation"], mesh["screen"]) == ("separation", 0.2, False)
    _, old = settings("--no-screen", "--pair", "separation", "--min-separation", "0.2")
    assert "key_nms" not in old and (old["pair"], old["screen"]) == ("separation", False)
    _, nms = settings("--pair", "adjacent", "--key-nms", "0.05")
    assert nms["key_nms"] == 0.05
    _, every = settings("--pair", "adjacent")  # an explicit --pair: every node called key
    assert "key_nms" not in every
    for args, msg in ((["--pair", "separation", "--key-nms", "0.1"], "needs --pair adjacent"),
                      (["--input", "mesh", "--key-nms", "0.1"], "needs --pair adjacent"),
                      (["--key-nms", "-1"], "radius"),
                      (["--screen", "--no-screen"], "--no-screen"),
                      (["--method", "pca", "--key-nms", "0.1"], "--key-nms")):
        assert cli_main([*base, *args]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and msg in err[0], err
    with pytest.raises(ConfigError, match="key_nms"):
        predict_grasps(est, state=s.state, point_cloud=s.point_cloud, key_nms=0.1)
    assert "key_nms" not in method_settings(GNNMethod(cloth_type="towel", input="mesh"))


def test_on_hanging_cloth_the_shipped_hanging_model_gives_a_second_grasp_that_holds(tmp_path, capsys):
    from graspsmith.cloth.evaluate.grasp import check_grasp
    from graspsmith.cloth.evaluate.gripper import GraspPose, ParallelJawGripper

    png = tmp_path / "second.png"
    assert cli_main(["cloth", "predict", "--sample", "towel_hanging", "--draw", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["setting"] == "hanging" and png.stat().st_size > 0
    assert out["settings"]["model"] == str(MODELS_DIR / "towel_hanging_pointcloud.pt")
    assert out["settings"]["state_kind"] == "hanging"
    s = read_sample(BUNDLED_DIR / "towel_hanging.h5")
    held, second = out["grasps"]
    assert held["label"] == "held" and held["target_vertex"] == s.state.info["held_vertex"]
    v = s.state.vertices
    assert np.linalg.norm(v[second["target_vertex"]] - v[held["target_vertex"]]) >= 0.2
    pose = GraspPose(position=np.asarray(second["position"]), rotation=np.asarray(second["rotation"]))
    assert check_grasp(s.state, pose, ParallelJawGripper()).success  # this sample's grasp holds
    assert load_model(MODELS_DIR / "towel_hanging_pointcloud.pt").state_kind == "hanging"
