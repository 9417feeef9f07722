"""SIGKILL of the driver leaves no worker process behind and nothing written after it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import psutil
import pytest

SRC = Path(__file__).resolve().parents[2] / "src"

DRIVER = textwrap.dedent("""
    import sys
    from dataclasses import replace
    from graspsmith.rigid.optimize.mala_cfg import MalaCfg
    from graspsmith.rigid.optimize.refine_cfg import RefineCfg
    from graspsmith.rigid.synthesize import synthesize
    from graspsmith.rigid.synthesize_cfg import SynthesisCfg

    CFG = SynthesisCfg(hand="allegro", object="primitive:sphere", num_grasps=4, batch_size=2,
                       seed=3, checkpoint_every=10,
                       mala=replace(MalaCfg(), n_steps=150, reset_period=20, no_reset_window=10),
                       refine=RefineCfg(n_steps=2))
    if __name__ == "__main__":
        res = synthesize(CFG, out=sys.argv[1], workers=int(sys.argv[2]))
        print("done", res.batches_computed, res.batches_reused, res.grasps.n_grasps)
""")


def _alive(pids: list[int]) -> list[int]:
    out = []
    for pid in pids:
        try:
            if psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
                out.append(pid)
        except psutil.NoSuchProcess:
            continue
    return out


def _snapshot(out: Path) -> dict[str, int]:
    return {str(p.relative_to(out)): p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="process tree via /proc")
def test_sigkill_of_the_driver_kills_its_workers_and_the_rerun_resumes(tmp_path):
    script = tmp_path / "driver.py"
    script.write_text(DRIVER)
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    driver = subprocess.Popen([sys.executable, str(script), str(out), "2"], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        ckpts: list[Path] = []
        while time.monotonic() < deadline and len(ckpts) < 2:  # both workers are optimising
            assert driver.poll() is None, driver.stderr.read().decode()[-2000:] if driver.stderr else ""
            time.sleep(0.1)
            ckpts = list((out / "checkpoints").glob("*.pt")) if (out / "checkpoints").is_dir() else []
        assert len(ckpts) == 2, "the workers never checkpointed"
        family = [p.pid for p in psutil.Process(driver.pid).children(recursive=True)]
        assert len(family) >= 2  # two pool workers (+ multiprocessing's resource tracker)
    finally:
        driver.send_signal(signal.SIGKILL)
        driver.wait()
    t_kill = time.monotonic()
    while _alive(family) and time.monotonic() - t_kill < 10:
        time.sleep(0.05)
    left = _alive(family)
    assert not left, f"processes outlived their driver: {[psutil.Process(p).cmdline() for p in left]}"
    died_after = time.monotonic() - t_kill
    before = _snapshot(out)
    time.sleep(1.0)
    assert _snapshot(out) == before  # nothing written after the driver died
    assert not (out / "shards").exists() or not list((out / "shards").glob("*.h5"))

    # the same command again resumes from the checkpoints and finishes
    rerun = subprocess.run([sys.executable, str(script), str(out), "1"], env=env,
                           capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr[-2000:]
    assert rerun.stdout.split() == ["done", "2", "0", "4"]
    assert died_after < 5
