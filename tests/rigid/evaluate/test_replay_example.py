"""examples/replay_grasp.py replays a stored grasp with mujoco, numpy and h5py alone."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "replay_grasp.py"


def test_example_imports_only_mujoco_numpy_h5py():
    tree = ast.parse(EXAMPLE.read_text())
    mods = {n.names[0].name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import)}
    mods |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert mods - {"__future__", "argparse", "json", "re", "pathlib"} == {"h5py", "mujoco", "numpy"}
    assert "convex hull" in " ".join(ast.get_docstring(tree).replace("*", "").split())


def test_example_replays_stages_and_a_push(tiny_run):
    proc = subprocess.run([sys.executable, str(EXAMPLE), str(tiny_run), "0"], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads(proc.stdout)
    assert doc["grasp"] == 0 and doc["of"] == 3
    assert doc["object_collides_as"] == "MuJoCo primitive"
    assert doc["squeezed_contacts"] >= 2, doc  # both pads on the box after the squeeze
    assert doc["push_+x_displacement_mm"] >= 0 and isinstance(doc["push_+x_held"], bool)
    assert "convex hull" in doc["note"]
