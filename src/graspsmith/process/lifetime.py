"""Worker processes die with their driver: no orphan keeps computing or writing results.

A worker calls :func:`die_with_parent` first thing. On Linux the kernel then sends it
SIGKILL the moment its parent exits, however the parent died (``prctl(PR_SET_PDEATHSIG)``
via ctypes); everywhere a daemon thread also polls the parent pid and ends the process
once the parent is gone (the fallback where ``prctl`` is missing, and a second line of
defence). A worker killed this way leaves at most a ``.tmp-*`` file, which the next run of
the same command removes before it resumes. Any future runner (Ray) must start its workers
through the same function.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import threading

log = logging.getLogger(__name__)

#: ``PR_SET_PDEATHSIG`` from ``<linux/prctl.h>``.
PR_SET_PDEATHSIG = 1
#: Seconds between the watchdog's checks of the parent pid.
WATCHDOG_PERIOD = 0.5
#: Exit status of a worker that ends because its driver died (128 + SIGKILL, as the kernel).
ORPHAN_EXIT = 137


def parent_alive(parent_pid: int) -> bool:
    """True while ``parent_pid`` is still this process's parent (an orphan is re-parented)."""
    return os.getppid() == parent_pid


def _set_pdeathsig() -> bool:
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):  # no libc symbol: the watchdog alone
        return False


def _watch(parent_pid: int) -> None:
    ev = threading.Event()
    while not ev.wait(WATCHDOG_PERIOD):
        if not parent_alive(parent_pid):
            with contextlib.suppress(Exception):
                log.warning("driver process %d is gone; worker %d stops", parent_pid, os.getpid())
            os._exit(ORPHAN_EXIT)


def die_with_parent(parent_pid: int) -> None:
    """Make this process end as soon as ``parent_pid`` (its driver) is gone.

    Call it at the start of a worker process with the driver's pid, which the driver passes
    in (``os.getpid()`` there): if the driver already died before the call, the worker
    exits at once.
    """
    _set_pdeathsig()
    if not parent_alive(parent_pid):
        os._exit(ORPHAN_EXIT)
    threading.Thread(target=_watch, args=(parent_pid,), name="graspsmith-parent-watch",
                     daemon=True).start()


__all__ = ["ORPHAN_EXIT", "PR_SET_PDEATHSIG", "WATCHDOG_PERIOD", "die_with_parent", "parent_alive"]
