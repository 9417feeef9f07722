"""``rigid evaluate --actuators model`` end to end (the shared tiny Robotiq 2F-85 run)."""

from __future__ import annotations

import json

from graspsmith.cli.main import main
from graspsmith.hands import load_hand
from graspsmith.rigid.evaluate.evaluate_cfg import servo_for


def test_cli_reports_the_model_actuators_and_keeps_the_modes_apart(tiny_run, tmp_path, capsys):
    out = tmp_path / "report"
    rc = main(["rigid", "evaluate", str(tiny_run), "--out", str(out), "--actuators", "model",
               "--protocols", "graspqp", "--no-pictures", "--no-progress", "--workers", "1"])
    assert rc == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["config"]["actuators"] == "model"
    assert metrics["servos"] == {"robotiq_2f85": {"armature": servo_for(load_hand("robotiq_2f85").spec).armature}}
    (act,) = metrics["actuators"]["hands"]["robotiq_2f85"]
    assert act["name"] == "fingers_actuator" and act["transmission"] == "tendon"
    assert act["force_range"] == [-5.0, 5.0] and act["ctrl_range"] == [0.0, 255.0]
    assert metrics["protocols"]["graspqp"]["overall"]["n_grasps"] == 3
    capsys.readouterr()
    # the same report directory under the other actuators is another evaluation: refused
    rc = main(["rigid", "evaluate", str(tiny_run), "--out", str(out), "--protocols", "graspqp",
               "--no-pictures", "--no-progress", "--workers", "1"])
    err = capsys.readouterr().err
    assert rc != 0 and "different configuration" in err and "actuators" in err, err


def test_cli_refuses_a_bad_value_in_one_line(tiny_run, tmp_path, capsys):
    rc = main(["rigid", "evaluate", str(tiny_run), "--out", str(tmp_path / "r"), "--actuators", "shipped"])
    err = capsys.readouterr().err.strip()
    assert rc != 0 and "'shipped'" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "r").exists()
