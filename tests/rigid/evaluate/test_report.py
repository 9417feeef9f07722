"""The evaluation report's pictures: tiles labelled with both protocols, a clear caption."""

from __future__ import annotations

import html

import numpy as np
from PIL import Image

from graspsmith.cli.main import main
from graspsmith.rigid.evaluate.report import MAX_TILES, grid_caption, tile_label


def _row(success: bool, reason: str, held: int) -> dict:
    return {"success": success, "reason": reason, "held": [True] * held + [False] * (6 - held)}


def test_tile_label_names_every_protocol_and_reason():
    label = tile_label(7, {"graspqp": _row(True, "ok", 6), "dexgraspbench": _row(False, "slipped", 4)})
    assert label == "#7 graspqp: held 6/6\ndexgraspbench: slipped (4/6 held)"
    label = tile_label(2, {"graspqp": _row(False, "never in contact", 0),
                           "dexgraspbench": _row(False, "initial penetration too deep", 0)})
    assert label == "#2 graspqp: no contact\ndexgraspbench: too deep at start"
    assert tile_label(1, {"graspqp": None}) == "#1 graspqp: not evaluated"


def test_grid_caption_says_what_is_shown_and_why():
    some = grid_caption(16, 32, {"graspqp": 13, "dexgraspbench": 11}, "graspqp")
    assert some.startswith(f"Grasps 1-16 of the run's 32 are shown (a grid draws at most {MAX_TILES};")
    assert "13 of the 16 shown held all six pushes under graspqp" in some
    assert "11 of the 16 shown held all six pushes under dexgraspbench" in some
    assert "Object tint: the graspqp outcome" in some
    assert grid_caption(3, 3, {"graspqp": 1}, "graspqp").startswith("All 3 grasps of the run are shown.")


def test_report_pictures_on_a_tiny_run(tiny_run, tmp_path, capsys):
    rep = tmp_path / "report"
    assert main(["rigid", "evaluate", str(tiny_run), "--out", str(rep), "--workers", "1", "--no-progress"]) == 0
    capsys.readouterr()
    page = html.unescape((rep / "index.html").read_text())
    assert "All 3 grasps of the run are shown." in page
    for proto in ("graspqp", "dexgraspbench"):
        assert f"held all six pushes under {proto}" in page
    grids = list((rep / "images").glob("grid_*.png"))
    assert len(grids) == 1
    with Image.open(grids[0]) as im:
        a = np.asarray(im.convert("RGB"))
    # three 320 x 240 tiles in a row of four cells, each under a 30 px two-line label strip
    assert a.shape == (240 + 30 + 4, 4 * (320 + 4), 3)
    label_strip = a[2:30, 2:322]
    assert (label_strip < 100).any(axis=2).mean() > 0.02  # text drawn in the strip
