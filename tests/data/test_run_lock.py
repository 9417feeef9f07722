"""Issue 20: one writer per ``--out`` (an advisory lock with PID and host), tested with
two real processes; a lock whose holder died is taken over."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from graspsmith.data import run_lock
from graspsmith.data.atomic import prepare_run_dir
from graspsmith.data.manifest import LOCK_NAME
from graspsmith.errors import RunLockedError

SRC = str(Path(__file__).resolve().parents[2] / "src")
HOLDER = """
import sys, time
from graspsmith.data.atomic import prepare_run_dir
prepare_run_dir(sys.argv[1], {"a": 1}, "test.holder")
print("ready", flush=True)
time.sleep(120)
"""


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}


@pytest.fixture
def holder(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], stdout=subprocess.PIPE, text=True, env=_env())
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
        yield out, proc
    finally:
        proc.kill()
        proc.wait()


def test_second_writer_process_is_refused_with_one_line(holder):
    out, proc = holder
    doc = json.loads((out / LOCK_NAME).read_text())
    assert doc["pid"] == proc.pid and doc["host"] == socket.gethostname()
    res = subprocess.run([sys.executable, "-m", "graspsmith", "rigid", "generate", "--hand", "robotiq_2f85",
                          "--object", "primitive:sphere", "--out", str(out), "--num-grasps", "2",
                          "--batch-size", "2", "--steps", "5", "--no-progress"],
                         capture_output=True, text=True, env=_env(), timeout=300)
    err = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(err) == 1, res.stderr
    assert f"pid {proc.pid}" in err[0] and "in use" in err[0]
    assert proc.poll() is None  # the holder is untouched
    assert json.loads((out / LOCK_NAME).read_text())["pid"] == proc.pid


def test_lock_of_a_killed_holder_is_taken_over(holder):
    out, proc = holder
    with pytest.raises(RunLockedError, match=f"pid {proc.pid}"):
        prepare_run_dir(out, {"a": 1}, "test.holder")
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    path, resumed = prepare_run_dir(out, {"a": 1}, "test.holder")  # stale: its PID is gone
    assert resumed and json.loads((out / LOCK_NAME).read_text())["pid"] == os.getpid()
    run_lock.release(out)
    assert not (out / LOCK_NAME).exists()


def test_same_process_may_reenter_and_release(tmp_path):
    out = tmp_path / "o"
    prepare_run_dir(out, {"b": 2}, "test.self")
    prepare_run_dir(out, {"b": 2}, "test.self")  # a resume in the same session
    run_lock.release(out)
    assert not (out / LOCK_NAME).exists()
    # a lock from another host is never judged stale
    (out / LOCK_NAME).write_text(json.dumps({"pid": 1, "host": "elsewhere", "since": "x"}))
    with pytest.raises(RunLockedError, match="host elsewhere"):
        prepare_run_dir(out, {"b": 2}, "test.self")
    (out / LOCK_NAME).unlink()
    t0 = time.monotonic()
    prepare_run_dir(out, {"b": 2}, "test.self")
    assert time.monotonic() - t0 < 5
    run_lock.release(out)
