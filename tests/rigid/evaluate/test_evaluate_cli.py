"""``graspsmith rigid evaluate`` end to end on a tiny run: report files, resume, bad input."""

from __future__ import annotations

import json
import shutil

from graspsmith.cli.main import main


def test_report_is_complete_and_resumes(tiny_run, tmp_path, capsys):
    rep = tmp_path / "report"
    args = ["rigid", "evaluate", str(tiny_run), "--out", str(rep), "--workers", "1", "--no-progress",
            "--no-pictures"]
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["units_computed"] == 2 and summary["units_resumed"] == 0
    metrics = json.loads((rep / "metrics.json").read_text())
    assert metrics["complete"] is True and set(metrics["protocols"]) == {"graspqp", "dexgraspbench"}
    for name in ("graspqp", "dexgraspbench"):
        o = metrics["protocols"][name]["overall"]
        assert o["n_grasps"] == 3
        for key in ("success_rate", "n_unique_success", "ugr", "entropy", "penetration_mm"):
            assert key in o
        assert sum(o["failure_reasons"].values()) == 3
        assert "robotiq_2f85" in metrics["protocols"][name]["per_hand"]
    lines = (rep / "per_grasp.csv").read_text().splitlines()
    assert len(lines) == 1 + 2 * 3 and lines[0].startswith("run,protocol,hand")
    assert main(args) == 0  # rerun: nothing recomputed
    again = json.loads(capsys.readouterr().out)
    assert again["units_computed"] == 0 and again["units_resumed"] == 2
    assert json.loads((rep / "metrics.json").read_text())["protocols"] == metrics["protocols"]


def test_not_a_run_directory_is_one_line(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["rigid", "evaluate", str(tmp_path / "empty"), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a finished run directory" in err[0]
    assert not (tmp_path / "r" / "metrics.json").exists()


def test_missing_hand_model_is_one_line(tiny_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    (run / "hand_model.xml").unlink()
    assert main(["rigid", "evaluate", str(run), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "hand_model.xml is missing" in err[0]


def test_partial_report_never_looks_complete(tiny_run, tmp_path, capsys):
    """A second run whose grasps are damaged stops the evaluation after the first run's
    units: no metrics.json; once repaired, the rerun resumes the finished units."""
    good, bad = tmp_path / "a", tmp_path / "b"
    shutil.copytree(tiny_run, good)
    shutil.copytree(tiny_run, bad)
    h5 = bad / "grasps.h5"
    raw = bytearray(h5.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    h5.write_bytes(bytes(raw))
    rep = tmp_path / "r"
    args = [str(good), str(bad), "--out", str(rep), "--workers", "1", "--no-progress", "--no-pictures"]
    assert main(["rigid", "evaluate", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(h5) in err[0]
    assert not (rep / "metrics.json").exists()
    shutil.copyfile(tiny_run / "grasps.h5", h5)
    assert main(["rigid", "evaluate", *args]) == 0
    assert json.loads((rep / "metrics.json").read_text())["complete"] is True


def test_unknown_protocol_is_refused(tiny_run, tmp_path, capsys):
    assert main(["rigid", "evaluate", str(tiny_run), "--out", str(tmp_path / "r"), "--protocols", "isaac"]) == 2
    assert "--protocols" in capsys.readouterr().err


def test_parallel_evaluation_equals_serial(tiny_run, tmp_path):
    from graspsmith.rigid.evaluate.evaluate_cfg import EvaluateCfg, ProtocolCfg
    from graspsmith.rigid.evaluate.runner import evaluate_runs

    protos = (ProtocolCfg.graspqp(),)
    one = evaluate_runs([tiny_run], tmp_path / "one", EvaluateCfg(protocols=protos, workers=1))
    two = evaluate_runs([tiny_run], tmp_path / "two", EvaluateCfg(protocols=protos, workers=2))
    assert one.rows == two.rows
