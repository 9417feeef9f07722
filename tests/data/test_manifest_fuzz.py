"""Issue 20: single-bit flips of a model file, a cloth sample, a grasp sidecar and the
manifest itself are all refused before use (in the style of test_corruption_fuzz.py), and
the manifest's own rules hold (format, nesting, untracked names, trust escape)."""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest

from graspsmith.data.atomic import atomic_write_bytes, prepare_run_dir
from graspsmith.data.manifest import (
    LOCK_NAME,
    MANIFEST_NAME,
    TRUST_ENV,
    read_manifest,
    verify_file,
    verify_tree,
)
from graspsmith.errors import IntegrityError, StoreError

N_FLIPS = 80


def _flips(path: Path, n: int, seed: int) -> list[tuple[int, int]]:
    size = path.stat().st_size
    rng = random.Random(seed)
    return [(rng.randrange(size), 1 << rng.randrange(8)) for _ in range(n)]


def _each_flip(path: Path, n: int, seed: int):
    raw = path.read_bytes()
    for pos, bit in _flips(path, n, seed):
        bad = bytearray(raw)
        bad[pos] ^= bit
        path.write_bytes(bytes(bad))
        yield
    path.write_bytes(raw)


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    pytest.importorskip("torch_geometric")
    from graspsmith.cloth.estimate.gnn import GNNCfg, build_network, save_model

    out, _ = prepare_run_dir(tmp_path_factory.mktemp("m") / "train", {"k": 1}, "test.model")
    cfg = GNNCfg(hidden=8, layers=1)
    save_model(out / "model.pt", build_network(cfg), cfg, cloth_type="towel", input_mode="mesh",
               graph_cfg={"k_graph": 8, "max_nodes": 100}, train_cfg={}, history=[])
    return out


def test_model_flips_are_all_refused(model_dir):
    from graspsmith.cloth.estimate.gnn import load_model
    from graspsmith.errors import ModelFileError

    model = model_dir / "model.pt"
    assert set(read_manifest(model_dir)) == {"run.json", "model.pt", "model.pt.sha256"}
    load_model(model)
    for _ in _each_flip(model, N_FLIPS, seed=3):
        with pytest.raises(ModelFileError, match="model.pt"):
            load_model(model)
    load_model(model)


def test_lone_model_needs_its_checksum_or_trust(model_dir, tmp_path, monkeypatch):
    from graspsmith.cloth.estimate.gnn import load_model
    from graspsmith.errors import ModelFileError

    lone = tmp_path / "model.pt"
    lone.write_bytes((model_dir / "model.pt").read_bytes())
    with pytest.raises(ModelFileError, match="cannot be verified"):
        load_model(lone)
    (tmp_path / "model.pt.sha256").write_bytes((model_dir / "model.pt.sha256").read_bytes())
    load_model(lone)  # copied with its checksum file: verified
    (tmp_path / "model.pt.sha256").unlink()
    assert load_model(lone, trust_unverified=True).cloth_type == "towel"
    monkeypatch.setenv(TRUST_ENV, "1")
    load_model(lone)


def test_sample_flips_in_a_simulate_directory_are_all_refused(tmp_path):
    from graspsmith.cloth.assets import make_cloth
    from graspsmith.cloth.camera import DepthCamera, render_point_cloud
    from graspsmith.cloth.sample_format import read_sample, write_sample
    from graspsmith.cloth.types import ClothState

    out, _ = prepare_run_dir(tmp_path / "sim", {"k": 2}, "test.sim")
    a = make_cloth("towel", resolution=6)
    state = ClothState(asset=a, vertices=a.rest_vertices, info={"engine": "t", "state": "crumpled"})
    pc = render_point_cloud(a.rest_vertices, a.faces, DepthCamera(width=16, height=12), np.random.default_rng(0))
    p = write_sample(out / "sample_000000.h5", state, pc, seed=0, sample_index=0, scores=None)
    ck = out / "sample_000000.h5.sha256"
    for target in (p, ck):
        for _ in _each_flip(target, N_FLIPS // 2, seed=len(target.name)):
            with pytest.raises(StoreError, match="sample_000000.h5"):
                read_sample(p)
    (out / "sample_000000.h5.sha256").unlink()  # the manifest still holds it
    for _ in _each_flip(p, 20, seed=9):
        with pytest.raises(IntegrityError, match="sample_000000.h5"):
            read_sample(p)
    read_sample(p)


def test_manifest_rules(tmp_path, monkeypatch):
    out, _ = prepare_run_dir(tmp_path / "r", {"k": 3}, "test.rules")
    atomic_write_bytes(out / "a" / "x.bin", b"1")
    inner, _ = prepare_run_dir(out / "units" / "u", {"k": 4}, "test.inner")
    atomic_write_bytes(inner / "y.bin", b"2")
    assert set(read_manifest(out)) == {"run.json", "a/x.bin"}  # a nested root keeps its own
    assert set(read_manifest(inner)) == {"run.json", "y.bin"}
    assert (out / LOCK_NAME).exists() and (out / "catalog.sqlite").touch() is None  # untracked names
    verify_tree(out)
    (inner / "y.bin").write_bytes(b"3")
    with pytest.raises(IntegrityError, match="y.bin is damaged"):
        verify_tree(out)  # nested roots are verified by their own manifest
    verify_tree(out, nested=False)
    with pytest.raises(IntegrityError, match="y.bin"):
        verify_file(inner / "y.bin")
    raw = (out / MANIFEST_NAME).read_bytes()
    for _ in _each_flip(out / MANIFEST_NAME, N_FLIPS, seed=1):
        with pytest.raises(IntegrityError):
            verify_tree(out, nested=False)
    assert (out / MANIFEST_NAME).read_bytes() == raw
    with pytest.raises(IntegrityError, match="is in no graspsmith directory"):
        verify_file(tmp_path / "elsewhere.bin")
    monkeypatch.setenv(TRUST_ENV, "1")
    verify_tree(out)  # --trust-unverified skips the checks


def test_a_tree_given_by_a_relative_path_verifies(tmp_path, monkeypatch):
    """`rigid evaluate runs/x` passes a path relative to the working directory."""
    out, _ = prepare_run_dir(tmp_path / "runs" / "x", {"k": 5}, "test.relative")
    atomic_write_bytes(out / "grasps.bin", b"1")
    monkeypatch.chdir(tmp_path)
    verify_tree(Path("runs") / "x")
    (out / "grasps.bin").write_bytes(b"2")
    with pytest.raises(IntegrityError, match="grasps.bin is damaged"):
        verify_tree(Path("runs") / "x")
