"""graspsmith.process.die_with_parent: a worker ends when its driver is gone, however it died."""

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

# driver -> worker (a plain subprocess, as any runner's worker); the worker writes a file
# every 0.1 s until it dies.
DRIVER = textwrap.dedent("""
    import os, subprocess, sys, time
    worker = subprocess.Popen([sys.executable, "-c", sys.argv[1], str(os.getpid()), sys.argv[2]])
    print(worker.pid, flush=True)
    time.sleep(600)
""")
WORKER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from graspsmith.process import die_with_parent
    die_with_parent(int(sys.argv[1]))
    out = Path(sys.argv[2])
    for i in range(6000):
        out.write_text(str(i))
        time.sleep(0.1)
""")


@pytest.mark.parametrize("use_prctl", [True, False])
def test_worker_dies_with_its_driver(tmp_path, monkeypatch, use_prctl):
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    worker_code = WORKER
    if not use_prctl:  # the watchdog alone (the path on systems without prctl)
        worker_code = worker_code.replace(
            "from graspsmith.process import die_with_parent",
            "from graspsmith.process import lifetime\n"
            "lifetime._set_pdeathsig = lambda: False\n"
            "die_with_parent = lifetime.die_with_parent")
    beat = tmp_path / "beat.txt"
    driver = subprocess.Popen([sys.executable, "-c", DRIVER, worker_code, str(beat)], env=env,
                              stdout=subprocess.PIPE, text=True)
    worker_pid = int(driver.stdout.readline())
    deadline = time.monotonic() + 60
    while not beat.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert beat.exists()
    driver.send_signal(signal.SIGKILL)
    driver.wait()
    t0 = time.monotonic()
    while time.monotonic() - t0 < 5:
        try:
            if psutil.Process(worker_pid).status() == psutil.STATUS_ZOMBIE:
                break
        except psutil.NoSuchProcess:
            break
        time.sleep(0.02)
    else:
        os.kill(worker_pid, signal.SIGKILL)
        pytest.fail("the worker outlived its driver")
    last = beat.read_text()
    time.sleep(0.4)
    assert beat.read_text() == last  # no write after the driver died
    assert time.monotonic() - t0 < (0.5 if use_prctl else 2.0)


def test_worker_started_after_its_driver_died_exits_at_once(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    code = "from graspsmith.process import die_with_parent; die_with_parent(1); print('ran on')"
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert r.returncode == 137 and "ran on" not in r.stdout
