"""A killed `synthesize` run resumes from its checkpoint and finished shards, bit for bit."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from graspsmith.data.grasp_io import read_grasp_set
from graspsmith.rigid.optimize.mala_cfg import MalaCfg
from graspsmith.rigid.optimize.refine_cfg import RefineCfg
from graspsmith.rigid.synthesize import synthesize
from graspsmith.rigid.synthesize_cfg import SynthesisCfg

CFG = SynthesisCfg(
    hand="allegro", object="primitive:sphere", num_grasps=6, batch_size=3, seed=5,
    checkpoint_every=10, mala=replace(MalaCfg(), n_steps=30, reset_period=7, no_reset_window=5),
    refine=RefineCfg(n_steps=5),
)
#: Progress calls per batch: the MALA* steps, then every refinement phase's steps
#: (``RefineCfg.progress_phases``: a phase that does not run is passed over, still counted).
STEPS = CFG.mala.n_steps + CFG.refine.progress_steps


class Killed(Exception):
    pass


def test_killed_run_resumes_to_the_same_grasps(tmp_path):
    ref = synthesize(CFG, out=tmp_path / "ref").grasps

    def kill_in_second_batch(k, st):
        if k == 1 and st.step == 25:  # after the checkpoint at step 20 of batch 1
            raise Killed

    out = tmp_path / "run"
    with pytest.raises(Killed):
        synthesize(CFG, out=out, progress=kill_in_second_batch)
    assert (out / "shards" / "batch_0000.h5").exists()  # batch 0 finished and kept
    assert (out / "checkpoints" / "batch_0001.pt").exists()  # batch 1 in progress
    assert not (out / "grasps.h5").exists()  # no half result
    steps_seen = []
    res = synthesize(CFG, out=out, progress=lambda k, st: steps_seen.append((k, st.step)))
    assert res.batches_reused == 1 and res.batches_computed == 1
    # continued, not restarted; then the refinement's steps
    assert steps_seen[0] == (1, 21) and steps_seen[-1] == (1, STEPS)
    got = read_grasp_set(out / "grasps.h5")
    assert got.n_grasps == 6
    np.testing.assert_array_equal(got.grasp_ids, np.arange(6))
    for key in ("translation", "quaternion_wxyz", "joint_values", "contact_indices"):
        np.testing.assert_allclose(getattr(got, key), getattr(ref, key), rtol=0, atol=1e-6, err_msg=key)
    assert not (out / "checkpoints" / "batch_0001.pt").exists()  # cleaned up after the shard


def test_parallel_progress_counts_every_step_once_also_after_resume(tmp_path):
    def kill_in_second_batch(k, st):
        if k == 1 and st.step == 25:
            raise Killed

    out = tmp_path / "run"
    with pytest.raises(Killed):
        synthesize(CFG, out=out, progress=kill_in_second_batch)
    calls = []
    res = synthesize(CFG, out=out, progress=lambda k, st: calls.append((k, st.step)), workers=2)
    assert res.batches_computed == 1  # only batch 1 was left; it ran in-process
    assert [s for _, s in calls] == list(range(21, STEPS + 1))  # the rest of batch 1, each step once

    out2 = tmp_path / "fresh"
    calls2 = []
    synthesize(CFG, out=out2, progress=lambda k, st: calls2.append(k), workers=2)
    assert sorted(calls2) == [0] * STEPS + [1] * STEPS


def _flip(path, offset):
    data = bytearray(path.read_bytes())
    data[offset] ^= 0xFF
    path.write_bytes(bytes(data))


def test_damaged_shard_is_computed_again(tmp_path, caplog):
    ref = synthesize(CFG, out=tmp_path / "ref").grasps
    out = tmp_path / "run"
    synthesize(CFG, out=out)
    shard = out / "shards" / "batch_0001.h5"
    _flip(shard, 2326)  # an HDF5 metadata byte: silently wrong (or a crash) without the checksum
    res = synthesize(CFG, out=out)
    assert res.batches_reused == 1 and res.batches_computed == 1
    assert "batch_0001.h5 is damaged" in caplog.text and "computed again" in caplog.text
    for key in ("translation", "joint_values", "contact_indices"):
        np.testing.assert_array_equal(getattr(res.grasps, key), getattr(ref, key), err_msg=key)
    np.testing.assert_array_equal(read_grasp_set(shard).translation, ref.translation[3:])


def test_corrupt_checkpoint_restarts_its_batch_with_one_line(tmp_path, caplog):
    def kill_in_second_batch(k, st):
        if k == 1 and st.step == 25:
            raise Killed

    ref = synthesize(CFG, out=tmp_path / "ref").grasps
    out = tmp_path / "run"
    with pytest.raises(Killed):
        synthesize(CFG, out=out, progress=kill_in_second_batch)
    ckpt = out / "checkpoints" / "batch_0001.pt"
    assert ckpt.with_name(ckpt.name + ".sha256").exists()
    for damage in ("flip", "truncate"):
        if damage == "flip":
            _flip(ckpt, ckpt.stat().st_size // 2)
        else:
            ckpt.write_bytes(ckpt.read_bytes()[:100])
            ckpt.with_name(ckpt.name + ".sha256").unlink()  # an old checkpoint without checksum
        caplog.clear()
        steps: list[int] = []

        def record(k, st, steps=steps):
            steps.append(st.step)
            kill_in_second_batch(k, st)

        with pytest.raises(Killed):
            synthesize(CFG, out=out, progress=record)
        assert steps[0] == 1  # restarted from scratch, not from step 20
        warnings = [r for r in caplog.records if r.levelname == "WARNING"]
        assert len(warnings) == 1 and "\n" not in warnings[0].getMessage()
        assert "batch_0001.pt is unreadable" in warnings[0].getMessage()
        assert "restarts from scratch" in warnings[0].getMessage()
        assert ckpt.exists()  # the restart checkpointed again at step 20, with a checksum
    res = synthesize(CFG, out=out)
    for key in ("translation", "joint_values", "contact_indices"):
        np.testing.assert_array_equal(getattr(res.grasps, key), getattr(ref, key), err_msg=key)


def test_a_finished_run_resumed_again_leaves_its_grasp_file_untouched(tmp_path):
    # A dataset unit killed during its evaluation runs `synthesize` again: the finished
    # grasps.h5 must keep its bytes, or the evaluation recorded against its SHA-256 conflicts.
    import hashlib
    import time

    out = tmp_path / "run"
    synthesize(CFG, out=out)
    before = hashlib.sha256((out / "grasps.h5").read_bytes()).hexdigest()
    time.sleep(1.1)  # a rewrite would carry a later created_utc
    res = synthesize(CFG, out=out)
    assert res.batches_computed == 0 and res.batches_reused == 2
    assert hashlib.sha256((out / "grasps.h5").read_bytes()).hexdigest() == before
    assert res.grasps.n_grasps == 6
