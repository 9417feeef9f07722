"""Probe (issue 20): SIGKILL `graspsmith rigid dataset` at random moments, count orphans.

Each trial starts a small dataset (1 object x 1 hand, 2 grasps, --workers 1) into a fresh
directory, SIGKILLs the driver after a random delay (Ray start-up included), waits, and
counts the processes still alive that descend from it (``alive_just_after_kill``: those
seen right after the SIGKILL, which shows the probe sees them; ``orphans``: those left after
``--wait`` seconds): every process started by the trial
holds the environment variable PROBE_ID=<trial id> (inherited through Ray's raylet, agents
and workers), read from /proc/PID/environ. Leftovers are killed after counting.

    nice -n 10 python3 scripts/probe_dataset_orphans.py --trials 20 --max-delay 14 --wait 10
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def marked(probe_id: str) -> list[tuple[int, str]]:
    needle = f"PROBE_ID={probe_id}".encode()
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit() or int(d.name) == os.getpid():
            continue
        try:
            if needle not in (d / "environ").read_bytes().split(b"\0"):
                continue
            stat = (d / "stat").read_text()
            if stat[stat.rindex(")") + 2] in "ZX":
                continue
            name = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")[:80]
        except OSError:
            continue
        out.append((int(d.name), name))
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--max-delay", type=float, default=14.0)
    ap.add_argument("--wait", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    tmp = Path(tempfile.mkdtemp(prefix="orphan-probe-"))
    (tmp / "objects.txt").write_text("primitive:box\n")
    results = []
    for i in range(a.trials):
        probe_id = f"{os.getpid()}-{i}"
        env = {**os.environ, "PROBE_ID": probe_id}
        cmd = [sys.executable, "-m", "graspsmith", "rigid", "dataset", "--objects", str(tmp / "objects.txt"),
               "--hands", "robotiq_2f85", "--grasps-per-object", "2", "--grasps-per-unit", "2",
               "--batch-size", "2", "--steps", "20", "--refine-steps", "2", "--workers", "1",
               "--out", str(tmp / f"ds{i}"), "--no-progress"]
        delay = rng.uniform(0.5, a.max_delay)
        t0 = time.monotonic()
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            proc.wait(timeout=delay)
            finished = True
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            finished = False
        killed_at = time.monotonic() - t0
        at_kill = len(marked(probe_id))  # the trial's processes still there just after the kill
        time.sleep(a.wait)
        left = marked(probe_id)
        for pid, _ in left:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        results.append({"trial": i, "killed_at_s": round(killed_at, 2), "finished_before_kill": finished,
                        "alive_just_after_kill": at_kill, "orphans": len(left), "names": [n for _, n in left]})
        sys.stdout.write(json.dumps(results[-1]) + "\n")
        sys.stdout.flush()
    total = sum(r["orphans"] for r in results)
    killed = sum(not r["finished_before_kill"] for r in results)
    sys.stdout.write(json.dumps({"trials": a.trials, "killed": killed, "orphans_total": total,
                      "trials_with_orphans": sum(r["orphans"] > 0 for r in results)}) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
