"""A local Ray instance dies with its driver: a tiny watchdog process that reaps it.

``ray.init()`` without an address starts the Ray processes (GCS, raylet, and through the
raylet the dashboard agent, the runtime-env agent and the workers) as descendants of the
driver. When the driver is killed with SIGKILL the GCS and raylet go with it, but the agents
they started are re-parented and were seen alive more than 30 s later. The reaper closes
that gap: the driver starts it (:func:`start_reaper`) before ``ray.init``; every
:data:`PERIOD` seconds it records the driver's descendants that appeared since it started
(so processes the driver had already, and the reaper itself, are never touched; once seen, a
process stays recorded until it exits, even after it is re-parented), and once
the driver is gone it SIGKILLs every recorded process and its current descendants. On a
normal exit the driver stops the reaper (:meth:`Reaper.stop`) after ``ray.shutdown()``.

A snapshot every :data:`PERIOD` seconds can miss a process: an agent the raylet started just
before the driver's SIGKILL, whose raylet died before the next snapshot, is re-parented to
PID 1 and no longer below the driver (issue 20: one of 10 SIGKILLs during ``ray.init`` left
``ray::DashboardAgent`` and ``ray::RuntimeEnvAgent`` running). So :func:`start_reaper` also
puts a random token into the driver's environment (:data:`TOKEN_ENV`), which every Ray
process it starts inherits (GCS, raylet, agents, workers; ``setproctitle`` renames them but
leaves ``/proc/PID/environ`` alone), and once the driver is gone the reaper also kills every
process of this user whose environment holds that token, for a few rounds until none is
left. Processes the driver started before the reaper do not hold it.

Processes are named by (pid, start time) from ``/proc``, so a reused pid is never killed.
Linux only (``/proc``); elsewhere :func:`start_reaper` starts nothing. Standard library
only: it runs as ``python -m graspsmith.scale.reaper DRIVER_PID TOKEN``.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import signal
import subprocess
import sys
import time
from pathlib import Path

from graspsmith.process.lifetime import parent_alive

#: Seconds between the reaper's snapshots of the driver's process tree.
PERIOD = 0.2
#: The environment variable that marks every process a reaped driver starts after the reaper.
TOKEN_ENV = "GRASPSMITH_REAPER_TOKEN"
#: After the driver is gone: rounds of killing (every ``PERIOD``) until this many in a row
#: find nothing left, at most ``MAX_REAP_ROUNDS``.
QUIET_ROUNDS = 5
MAX_REAP_ROUNDS = 100

Proc = tuple[int, int]  # (pid, start time in clock ticks since boot)


def process_table() -> dict[Proc, int]:
    """Every live process as ``(pid, start time) -> parent pid`` (``/proc/*/stat``)."""
    out: dict[Proc, int] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:  # gone meanwhile
            continue
        fields = stat[stat.rindex(")") + 2:].split()  # after "pid (comm) "
        out[(int(d.name), int(fields[19]))] = int(fields[1])
    return out


def descendants(roots: set[int], table: dict[Proc, int]) -> set[Proc]:
    """The processes below any pid of ``roots`` in ``table``."""
    children: dict[int, list[Proc]] = {}
    for proc, ppid in table.items():
        children.setdefault(ppid, []).append(proc)
    out: set[Proc] = set()
    stack = list(roots)
    while stack:
        for proc in children.get(stack.pop(), ()):
            if proc not in out:
                out.add(proc)
                stack.append(proc[0])
    return out


def holding_token(token: str, table: dict[Proc, int]) -> set[Proc]:
    """The processes of ``table`` whose environment holds ``TOKEN_ENV=token`` (readable ones:
    this user's)."""
    needle = f"{TOKEN_ENV}={token}".encode()
    me = os.getpid()
    out: set[Proc] = set()
    for proc in table:
        if proc[0] == me:
            continue
        try:
            env = Path(f"/proc/{proc[0]}/environ").read_bytes()
        except OSError:  # gone, or another user's
            continue
        if needle in env.split(b"\0"):
            out.add(proc)
    return out


def reap(recorded: set[Proc], token: str | None = None, rounds: int = MAX_REAP_ROUNDS) -> int:
    """SIGKILL every still-live process of ``recorded``, their descendants and (with
    ``token``) every process holding the token, round after round until
    :data:`QUIET_ROUNDS` rounds in a row find none (processes forked meanwhile); returns how
    many were signalled."""
    n = 0
    quiet = 0
    targets = set(recorded)
    for _ in range(rounds):
        table = process_table()
        live = {p for p in targets if p in table}
        if token:
            live |= holding_token(token, table)
        live |= descendants({pid for pid, _ in live}, table)
        for pid, _ in live:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
                n += 1
        targets |= live
        quiet = 0 if live else quiet + 1
        if quiet >= (QUIET_ROUNDS if token else 1):
            break
        time.sleep(PERIOD)
    return n


def watch(driver_pid: int, token: str | None = None) -> int:
    """The reaper's loop (its parent is the driver); returns the number of processes reaped."""
    me = os.getpid()
    before = descendants({driver_pid}, process_table())
    sys.stdout.write("ready\n")  # the driver waits for this before it starts anything
    sys.stdout.flush()
    recorded: set[Proc] = set()
    while parent_alive(driver_pid):
        table = process_table()
        # A union, never a fresh snapshot: a snapshot taken just after the driver (or the
        # raylet) died no longer shows their orphans, which the kernel has re-parented.
        # Dead entries are dropped so the set stays the size of the live tree.
        recorded = {p for p in recorded if p in table}
        recorded |= {p for p in descendants({driver_pid}, table) if p not in before and p[0] != me}
        time.sleep(PERIOD)
    return reap(recorded, token)


class Reaper:
    """Handle of a started reaper process."""

    def __init__(self, proc: subprocess.Popen | None) -> None:
        self._proc = proc

    def stop(self) -> None:
        """End the reaper without reaping (the driver shut Ray down itself), and stop marking
        this process's new children."""
        os.environ.pop(TOKEN_ENV, None)
        if self._proc is not None and self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait()


def start_reaper() -> Reaper:
    """Start a reaper for this process's future descendants (no-op where ``/proc`` is missing).

    Sets :data:`TOKEN_ENV` in ``os.environ`` (so every process started from now on holds it)
    until :meth:`Reaper.stop`.
    """
    if not Path("/proc/self/stat").exists():
        return Reaper(None)
    token = secrets.token_hex(16)
    env = {k: v for k, v in os.environ.items() if k != TOKEN_ENV}
    proc = subprocess.Popen([sys.executable, "-m", "graspsmith.scale.reaper", str(os.getpid()), token],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, env=env,
                            start_new_session=True)  # a Ctrl-C of the terminal does not end it
    assert proc.stdout is not None
    proc.stdout.readline()  # "ready": its snapshot of what existed before is taken
    os.environ[TOKEN_ENV] = token
    return Reaper(proc)


if __name__ == "__main__":
    watch(int(sys.argv[1]), sys.argv[2] if len(sys.argv) > 2 else None)
