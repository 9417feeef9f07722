"""Fixtures of the paper-table tests: a real 2-unit dataset made by ``rigid dataset --evaluate``
(one primitive, two hands, 4 grasps each, 20 steps, both protocols) under a benchmark root."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
HANDS = ("robotiq_2f85", "allegro")


def dataset_args(objects: Path) -> list[str]:
    """The tiny dataset's ``rigid dataset`` arguments, without ``--out``."""
    return ["--objects", str(objects), "--hands", ",".join(HANDS), "--grasp-types", "power",
            "--grasps-per-object", "4", "--grasps-per-unit", "4", "--batch-size", "4", "--steps", "20",
            "--refine-steps", "2", "--seed", "0", "--evaluate", "--protocols", "graspqp,dexgraspbench",
            "--workers", "2", "--no-progress"]


@pytest.fixture(scope="session")
def bench_root(tmp_path_factory) -> Path:
    """``ROOT`` holding the dataset ``ROOT/power`` (2 units, evaluated under both protocols)."""
    pytest.importorskip("ray", reason="Ray is the optional extra graspsmith[cluster]; not installed")
    from graspsmith.cli.main import main

    tmp = tmp_path_factory.mktemp("bench")
    objs = tmp / "objects.txt"
    objs.write_text("primitive:box\n")
    root = tmp / "ROOT"
    assert main(["rigid", "dataset", *dataset_args(objs), "--out", str(root / "power")]) == 0
    return root


@pytest.fixture(scope="session")
def tiny_args():
    """:func:`dataset_args`, for the tests that rerun the tiny dataset's command."""
    return dataset_args


@pytest.fixture(scope="session")
def paper_tables():
    """The ``benchmarks/paper_tables.py`` script as a module."""
    spec = importlib.util.spec_from_file_location("paper_tables_script", REPO / "benchmarks" / "paper_tables.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
