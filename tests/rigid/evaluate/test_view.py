"""``rigid view``: a grasp's trial replayed through the evaluator's own code, as frames.

The tiny run (``tiny_run`` in conftest.py: three Robotiq 2F-85 grasps on a box) is shared
with test_evaluate_cli.py; the frames are small (64 x 48) and few (10 per simulated second), so this takes seconds once
the run exists. Needs an offscreen OpenGL backend (EGL), like test_render.py.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from graspsmith.cli.main import main
from graspsmith.errors import ConfigError
from graspsmith.rigid.evaluate import view as V
from graspsmith.rigid.evaluate.trial import DIRECTIONS, run_trial

SMALL = V.ReplayCfg(fps=10.0, width=64, height=48)


@pytest.fixture(scope="module")
def replay(tiny_run):
    return V.record_replay(tiny_run, 0, SMALL)


def test_replay_shows_every_stage_the_trial_ran(tiny_run, replay):
    r = replay.result
    assert r.reason in ("ok", "slipped"), "grasp 0 of the tiny run reaches the pushes"
    counts = V.stage_counts(replay.stages)
    # graspqp: no approach; close 0.2 s, squeeze 0.3 s, six pushes of 0.5 s at 10 fps.
    assert list(counts) == ["start", "close", "squeeze", *(f"push {d}" for d in DIRECTIONS), "end"]
    assert counts["close"] >= 2 and counts["squeeze"] >= 3
    assert all(counts[f"push {d}"] >= 2 for d in DIRECTIONS if r.held[DIRECTIONS.index(d)])
    assert len(replay.frames) == len(replay.stages) == len(replay.captions)
    assert all(f.shape == (48, 64, 3) and f.dtype == np.uint8 for f in replay.frames)
    assert replay.captions[-1].endswith(f"({r.reason})")
    # The frames change: the fingers close, the object moves under the pushes.
    first = {s: replay.frames[replay.stages.index(s)] for s in counts}
    assert np.any(first["start"] != first["squeeze"])
    assert np.any(first["push +x"] != first["push -z"])


def test_observer_does_not_change_the_outcome(tiny_run, replay):
    """The replay's outcome is the evaluator's: the same trial without an observer."""
    scene, g, proto = V.load_trial(tiny_run, 0, "graspqp")
    plain = run_trial(scene, g, proto)
    assert plain.reason == replay.result.reason and plain.success == replay.result.success
    np.testing.assert_array_equal(plain.held, replay.result.held)
    np.testing.assert_array_equal(plain.displacement, replay.result.displacement)


def test_cli_writes_a_gif_with_the_stages(tiny_run, replay, tmp_path, capsys):
    from PIL import Image, ImageSequence

    out = tmp_path / "grasp0.gif"
    assert main(["rigid", "view", str(tiny_run), "--grasp", "0", "--out", str(out), "--fps", "10",
                 "--size", "64x48"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["frames"] == len(replay.frames) and doc["reason"] == replay.result.reason
    with Image.open(out) as im:
        frames = [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(im)]
    assert len(frames) == len(replay.frames)
    distinct = {f.tobytes() for f in frames}
    assert len(distinct) > len(frames) // 2, (len(distinct), len(frames))
    png = tmp_path / "sheet.png"
    assert main(["rigid", "view", str(tiny_run), "--out", str(png), "--fps", "4", "--size", "64x48"]) == 0
    with Image.open(png) as im:
        # one tile per stage (11 stages: 4 columns, 3 rows), each 64 x 48 plus a 2 px border
        assert im.size == (4 * 68, 3 * 52)


def test_bad_input_is_one_line(tiny_run, tmp_path, capsys):
    assert main(["rigid", "view", str(tiny_run), "--grasp", "7", "--out", str(tmp_path / "x.gif")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--grasp" in err[0] and "3 grasps" in err[0]
    assert main(["rigid", "view", str(tiny_run), "--out", str(tmp_path / "x.avi")]) == 2
    assert ".gif" in capsys.readouterr().err
    assert main(["rigid", "view", str(tmp_path / "nope"), "--out", str(tmp_path / "x.gif")]) == 2
    assert "not a run directory" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="protocol"):
        V.ReplayCfg(protocol="isaac")


def test_mp4_needs_ffmpeg(replay, tmp_path, monkeypatch):
    if shutil.which("ffmpeg") is None:
        with pytest.raises(Exception, match="ffmpeg"):
            V.write_replay(tmp_path / "a.mp4", replay)
        assert not (tmp_path / "a.mp4").exists()
    else:
        out = V.write_replay(tmp_path / "a.mp4", replay, fps=10)
        assert out.stat().st_size > 1000
