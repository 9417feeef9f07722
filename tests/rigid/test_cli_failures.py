"""Issue 20: every CLI failure is one line on stderr and exit 2, and leaves nothing half-written."""

from __future__ import annotations

import errno
import os

import pytest

from graspsmith.cli.main import main

FAST = ["--steps", "10", "--refine-steps", "2", "--num-grasps", "2", "--batch-size", "2", "--no-progress",
        "--threads", "1", "--contacts", "4"]


def _generate(out, *extra):
    return main(["rigid", "generate", "--hand", "robotiq_2f85", "--object", "primitive:box:x=0.05,y=0.04,z=0.06",
                 "--out", str(out), *FAST, *extra])


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


def test_implausible_size_is_refused_before_anything_is_written(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["rigid", "generate", "--hand", "robotiq_2f85", "--object", "primitive:sphere",
                 "--out", str(out), "--num-grasps", "1000000000000", "--no-progress"]) == 2
    assert "implausible" in _one_line(capsys)
    assert not out.exists()


def test_implausible_dataset_size_is_refused_before_anything_is_written(tmp_path, capsys):
    out = tmp_path / "dataset"
    objects = tmp_path / "objects.txt"
    objects.write_text("primitive:sphere\n")
    assert main(["rigid", "dataset", "--objects", str(objects), "--hands", "robotiq_2f85",
                 "--grasps-per-object", "1000000000000", "--out", str(out)]) == 2
    assert "implausible" in _one_line(capsys)
    assert not out.exists()


def test_out_under_a_file_is_one_line(tmp_path, capsys):
    (tmp_path / "afile").write_text("x")
    assert _generate(tmp_path / "afile" / "run") == 2
    line = _one_line(capsys)
    assert "afile" in line and "is a file" in line


@pytest.mark.parametrize(("code", "words"), [(errno.ENOSPC, "disk is full"), (errno.EROFS, "read-only")])
def test_disk_full_or_read_only_is_one_line_and_resumes(tmp_path, capsys, monkeypatch, code, words):
    """The atomic writer's rename fails as on a full or read-only disk: one line, exit 2; once
    the disk is writable again the same command finishes."""
    real_replace = os.replace
    calls = {"n": 0}

    def failing_replace(src, dst, *a, **kw):
        calls["n"] += 1
        if calls["n"] >= 4 and str(tmp_path) in str(dst):  # after run.json and a few files
            raise OSError(code, os.strerror(code), str(dst))
        return real_replace(src, dst, *a, **kw)

    monkeypatch.setattr(os, "replace", failing_replace)
    out = tmp_path / "run"
    assert _generate(out) == 2
    line = _one_line(capsys)
    assert words in line and str(tmp_path) in line
    assert not (out / "grasps.h5").exists()
    monkeypatch.setattr(os, "replace", real_replace)
    assert _generate(out) == 0
    assert (out / "grasps.h5").is_file()


def test_memory_and_unexpected_errors_are_one_line(tmp_path, capsys, monkeypatch):
    from graspsmith.rigid import synthesize as syn

    def oom(self):
        raise MemoryError()

    monkeypatch.setattr(syn.GraspSynthesizer, "batch_sizes", oom)
    assert _generate(tmp_path / "a") == 2
    assert "out of memory" in _one_line(capsys)

    def h5_bug(self):
        raise RuntimeError("Link iteration failed (bad\nlink)")

    monkeypatch.setattr(syn.GraspSynthesizer, "batch_sizes", h5_bug)
    assert _generate(tmp_path / "b") == 2
    assert "RuntimeError: Link iteration failed (bad link)" in _one_line(capsys)


def test_h5py_runtime_error_of_a_sample_is_a_store_error(tmp_path, monkeypatch):
    """h5py raises RuntimeError (not OSError) for some damaged metadata ("Link iteration
    failed"); reading a sample turns it into a one-line StoreError naming the file."""
    import h5py
    import numpy as np

    from graspsmith.cloth.assets import make_cloth
    from graspsmith.cloth.camera import DepthCamera, render_point_cloud
    from graspsmith.cloth.sample_format import read_sample, write_sample
    from graspsmith.cloth.types import ClothState
    from graspsmith.errors import StoreError

    a = make_cloth("towel", resolution=6)
    state = ClothState(asset=a, vertices=a.rest_vertices, info={"engine": "t", "state": "crumpled"})
    pc = render_point_cloud(a.rest_vertices, a.faces, DepthCamera(width=16, height=12), np.random.default_rng(0))
    p = write_sample(tmp_path / "sample_000000.h5", state, pc, seed=0, sample_index=0, scores=None)

    class Broken(h5py.File):
        def __getitem__(self, key):
            raise RuntimeError("Link iteration failed")

    monkeypatch.setattr(h5py, "File", Broken)
    with pytest.raises(StoreError, match="sample_000000.h5.*Link iteration failed"):
        read_sample(p)
