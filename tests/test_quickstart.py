"""docs/quickstart.md's Python snippets run as written, top to bottom, in one namespace.

The snippets use tiny settings (4 grasps, 200 steps, a local Ray instance with one worker),
so this is one test of about a minute on 2 cores.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

QUICKSTART = Path(__file__).resolve().parents[1] / "docs" / "quickstart.md"


def python_blocks(text: str) -> list[str]:
    """The bodies of the ```python fenced blocks, in order."""
    return re.findall(r"^```python\n(.*?)^```$", text, flags=re.S | re.M)


def test_quickstart_has_the_api_tour():
    code = "\n".join(python_blocks(QUICKSTART.read_text()))
    for name in ("synthesize(", "read_grasp_set(", "evaluate_runs(", "record_replay(",
                 "open_dataset(", "to_torch(", "DataLoader("):
        assert name in code, name


@pytest.mark.slow
def test_quickstart_snippets_run(tmp_path, monkeypatch, capsys):
    pytest.importorskip("ray", reason="the dataset snippet needs graspsmith[cluster]")
    monkeypatch.chdir(tmp_path)
    blocks = python_blocks(QUICKSTART.read_text())
    assert len(blocks) == 5
    ns: dict = {"__name__": "quickstart"}
    for i, block in enumerate(blocks):
        exec(compile(block, f"{QUICKSTART.name}[python block {i}]", "exec"), ns)
    out = capsys.readouterr().out
    assert "4 grasps in" in out
    assert (tmp_path / "runs" / "quick" / "grasps.h5").is_file()
    assert (tmp_path / "runs" / "quick_eval" / "metrics.json").is_file()
    assert (tmp_path / "runs" / "quick_grasp0.gif").stat().st_size > 1000
    assert (tmp_path / "runs" / "quick_dataset.parquet").is_file()
    assert len(ns["table"]) == 4 and tuple(ns["clouds"].shape) == (2, 256, 3)
    assert set(ns["report"].metrics["protocols"]) == {"graspqp", "dexgraspbench"}
