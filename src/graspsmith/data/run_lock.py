"""An advisory lock per ``--out`` directory: one writer at a time.

``OUT/.graspsmith.lock`` holds the writer's PID, host name and start time as JSON. It is
created with ``O_EXCL`` by :func:`acquire` (called by ``prepare_run_dir``, so by every
command that writes a directory: ``rigid generate``, ``rigid evaluate``, ``rigid dataset``,
``cloth simulate``, ``cloth train``, ``cloth evaluate``) and removed when the process ends or
calls :func:`release`. A second writer is refused at once with one line naming the holder
(:class:`~graspsmith.errors.RunLockedError`); it does not wait.

A lock whose holder is gone is taken over: on the same host when that PID no longer runs;
a lock from another host is never judged stale (its PID means nothing here) and must be
removed by hand once that run is known to be dead. The same process may acquire its own
lock again (a resume within one Python session).
"""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import socket
import time
from pathlib import Path

from graspsmith.data.manifest import LOCK_NAME
from graspsmith.errors import RunLockedError, StoreError

_HELD: set[Path] = set()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    # a zombie (killed, not yet reaped by its parent) holds nothing any more
    with contextlib.suppress(OSError):
        stat = Path(f"/proc/{pid}/stat").read_text()
        if stat.rsplit(")", 1)[1].split()[0] in ("Z", "X"):
            return False
    return True


def lock_path(out: str | os.PathLike) -> Path:
    return Path(out) / LOCK_NAME


def read_lock(out: str | os.PathLike) -> dict | None:
    """The holder's record ``{"pid", "host", "since"}``, or None when unlocked."""
    try:
        doc = json.loads(lock_path(out).read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) else {}


def acquire(out: str | os.PathLike) -> Path:
    """Lock the directory ``out`` (which must exist) for this process.

    Raises:
        RunLockedError: a live process holds it (the message names PID and host).
    """
    d = Path(os.path.abspath(out))
    p = d / LOCK_NAME
    if d in _HELD and p.is_file():
        return p
    me = {"pid": os.getpid(), "host": socket.gethostname(), "since": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    for _ in range(3):
        try:
            fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            held = read_lock(d)
            if held is None:
                continue  # released meanwhile
            pid, host = held.get("pid"), held.get("host")
            if held and host == me["host"] and isinstance(pid, int) and pid == os.getpid():
                _HELD.add(d)
                return p
            if held and host == me["host"] and isinstance(pid, int) and not _pid_alive(pid):
                with contextlib.suppress(FileNotFoundError):
                    p.unlink()  # stale: its holder died
                continue
            if not held:  # unreadable: a writer killed between create and write, or damage
                if time.time() - _mtime(p) > 5.0:
                    with contextlib.suppress(FileNotFoundError):
                        p.unlink()
                    continue
            raise RunLockedError(
                f"--out {str(d)!r} is in use by another graspsmith process (pid {pid}, host "
                f"{host}, since {held.get('since')}); wait for it to finish, or delete {p} if "
                "that process is gone") from None
        with os.fdopen(fd, "w") as fh:
            json.dump(me, fh)
        _HELD.add(d)
        return p
    raise StoreError(f"could not lock --out {str(d)!r} ({p} keeps changing)")


def _mtime(p: Path) -> float:
    try:
        return p.stat().st_mtime
    except OSError:
        return 0.0


def release(out: str | os.PathLike) -> None:
    """Remove this process's lock on ``out`` (no-op when it holds none)."""
    d = Path(os.path.abspath(out))
    if d not in _HELD:
        return
    _HELD.discard(d)
    held = read_lock(d)
    if held and held.get("pid") == os.getpid() and held.get("host") == socket.gethostname():
        with contextlib.suppress(FileNotFoundError):
            (d / LOCK_NAME).unlink()


def release_all() -> None:
    for d in list(_HELD):
        with contextlib.suppress(OSError):
            release(d)


atexit.register(release_all)

__all__ = ["acquire", "lock_path", "read_lock", "release", "release_all"]
