"""Issue 20: nothing in a run directory runs code, every file in it is verified before use,
and a stored hand model reads files only from its ``hand_assets/``."""

from __future__ import annotations

import os
import pickle
import random
import shutil
from pathlib import Path

import numpy as np
import pytest

from graspsmith.data.grasp_io import read_grasp_set
from graspsmith.data.manifest import MANIFEST_NAME, TRUST_ENV, read_manifest, verify_tree
from graspsmith.errors import IntegrityError, StoreError
from graspsmith.rigid.evaluate.runner import load_run
from graspsmith.rigid.optimize.mala_cfg import MalaCfg
from graspsmith.rigid.optimize.refine_cfg import RefineCfg
from graspsmith.rigid.synthesize import load_checkpoint, synthesize
from graspsmith.rigid.synthesize_cfg import SynthesisCfg

CFG = SynthesisCfg(hand="robotiq_2f85", object="primitive:box:x=0.05,y=0.04,z=0.06", num_grasps=4,
                   batch_size=2, n_contacts=4, mala=MalaCfg(n_steps=20, reset_period=10, no_reset_window=10),
                   refine=RefineCfg(n_steps=0), checkpoint_every=10)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "gripper"
    synthesize(CFG, out=out)
    return out


def _copy(run: Path, dst: Path) -> Path:
    shutil.copytree(run, dst)
    return dst


class _Payload:
    """Unpickling this calls ``Path.touch(marker)``: what a planted checkpoint would run."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def test_manifest_lists_every_file_and_sha256sum_agrees(run):
    entries = read_manifest(run)
    files = {p.relative_to(run).as_posix() for p in run.rglob("*") if p.is_file()}
    files -= {MANIFEST_NAME}
    assert set(entries) == files
    assert {"run.json", "meta.json", "grasps.h5", "hand_model.xml", "shards/batch_0000.meta.json"} <= files
    assert any(f.startswith("hand_assets/") for f in files)
    verify_tree(run)
    if shutil.which("sha256sum"):
        import subprocess

        res = subprocess.run(["sha256sum", "--quiet", "-c", MANIFEST_NAME], cwd=run, capture_output=True)
        assert res.returncode == 0, res.stdout + res.stderr


@pytest.mark.parametrize("trust", [False, True])
def test_planted_pickle_checkpoint_runs_nothing(run, tmp_path, caplog, monkeypatch, trust):
    """A pickle at RUN/checkpoints/batch_0000.pt is refused (one warning line, the batch is
    computed again) and never executed, also under --trust-unverified (weights_only)."""
    if trust:
        monkeypatch.setenv(TRUST_ENV, "1")
    out = _copy(run, tmp_path / "run")
    for name in ("shards/batch_0000.h5", "shards/batch_0000.meta.json", "grasps.h5", "meta.json"):
        (out / name).unlink()
    marker = tmp_path / "marker"
    ckpt = out / "checkpoints" / "batch_0000.pt"
    ckpt.parent.mkdir(exist_ok=True)
    ckpt.write_bytes(pickle.dumps({"x": _Payload(marker)}))
    with pytest.raises(Exception):  # noqa: B017 - the refusal, whatever torch calls it
        load_checkpoint(ckpt)
    assert not marker.exists()
    caplog.clear()
    res = synthesize(CFG, out=out)
    assert not marker.exists()
    warnings = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    assert len(warnings) == 1 and "\n" not in warnings[0] and "batch_0000.pt" in warnings[0]
    assert res.batches_computed == 1 and res.batches_reused == 1
    ref = read_grasp_set(run / "grasps.h5")
    for key in ("translation", "joint_values", "contact_indices"):  # as if nothing was planted
        np.testing.assert_array_equal(getattr(res.grasps, key), getattr(ref, key))


def _flips(path: Path, n: int, seed: int) -> list[tuple[int, int]]:
    size = path.stat().st_size
    rng = random.Random(seed)
    return [(rng.randrange(size), 1 << rng.randrange(8)) for _ in range(n)]


@pytest.mark.parametrize("name", ["hand_model.xml", "meta.json", "shards/batch_0001.meta.json",
                                  "run.json", MANIFEST_NAME])
def test_single_bit_flips_are_all_refused(run, tmp_path, name):
    """Every sampled single-bit flip of a file that steers a result makes load_run refuse the
    run with one line naming the file (the manifest: naming itself or the file it no longer
    matches)."""
    out = _copy(run, tmp_path / "run")
    target = out / name
    raw = target.read_bytes()
    for pos, bit in _flips(target, 60, seed=len(name)):
        bad = bytearray(raw)
        bad[pos] ^= bit
        target.write_bytes(bytes(bad))
        with pytest.raises(StoreError) as info:
            load_run(out, "r")
        msg = str(info.value)
        assert "\n" not in msg
        assert name in msg or MANIFEST_NAME in msg
    target.write_bytes(raw)
    load_run(out, "r")


def test_grasps_without_meta_json_are_refused(run, tmp_path, monkeypatch):
    out = _copy(run, tmp_path / "run")
    (out / "meta.json").unlink()
    from graspsmith.data.manifest import forget

    forget(out / "meta.json")  # even with the manifest made to agree, the grasps need their sidecar
    with pytest.raises(IntegrityError, match="meta.json|sidecar|checksum"):
        load_run(out, "r")


def test_unlisted_file_and_missing_manifest_are_refused_unless_trusted(run, tmp_path, monkeypatch):
    out = _copy(run, tmp_path / "run")
    (out / "hand_assets" / "extra.stl").write_bytes(b"solid x\nendsolid x\n")
    with pytest.raises(IntegrityError, match="extra.stl is not listed"):
        load_run(out, "r")
    (out / "hand_assets" / "extra.stl").unlink()
    (out / MANIFEST_NAME).unlink()
    with pytest.raises(IntegrityError, match="--trust-unverified"):
        load_run(out, "r")
    monkeypatch.setenv(TRUST_ENV, "1")
    assert load_run(out, "r").grasps.n_grasps == 4


def _manifest_agree(out: Path) -> None:
    """Re-hash the run (what an attacker who edits the manifest too would do)."""
    from graspsmith.data.manifest import create_manifest

    (out / MANIFEST_NAME).unlink()
    create_manifest(out, adopt=True)


@pytest.mark.parametrize("xml_edit", [
    ('<worldbody>', '<include file="/etc/hostname"/><worldbody>'),
    ('meshdir="hand_assets"', 'meshdir="/"'),
    ('meshdir="hand_assets"', 'meshdir="hand_assets/../.."'),
])
def test_hand_model_may_not_read_outside_its_assets(run, tmp_path, xml_edit):
    out = _copy(run, tmp_path / "run")
    xml = out / "hand_model.xml"
    text = xml.read_text()
    old, new = xml_edit
    assert old in text
    xml.write_text(text.replace(old, new, 1))
    _manifest_agree(out)
    with pytest.raises(StoreError, match="outside|not allowed"):
        load_run(out, "r")


def test_mesh_file_outside_assets_is_refused(run, tmp_path):
    out = _copy(run, tmp_path / "run")
    xml = out / "hand_model.xml"
    text = xml.read_text()
    i = text.index('file="') + len('file="')
    xml.write_text(text[:i] + "../../../outside.stl" + text[text.index('"', i):])
    _manifest_agree(out)
    with pytest.raises(StoreError, match="outside.stl"):
        load_run(out, "r")


def test_ycb_name_may_not_leave_the_ycb_folder():
    from graspsmith.errors import ConfigError
    from graspsmith.objects.registry import resolve_object

    for name in ("ycb:../../x", "ycb:../stl_files/002_master_chef_can", "ycb:/etc/passwd", "ycb:a/b"):
        with pytest.raises(ConfigError, match="may not leave the YCB folder"):
            resolve_object(name)


def test_changed_hand_model_is_refused_on_resume(run, tmp_path):
    out = _copy(run, tmp_path / "run")
    xml = out / "hand_model.xml"
    xml.write_text(xml.read_text().replace("<geom", "=geom", 1))
    with pytest.raises(IntegrityError, match="hand_model.xml"):
        synthesize(CFG, out=out)
    assert os.path.exists(out / "grasps.h5")
