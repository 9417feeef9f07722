"""Atomic file writes and run-directory bookkeeping shared by every pipeline.

A file is written to a temporary sibling in the same directory, flushed and fsynced, then
``os.replace``-d into place, so a reader sees either the old file or the whole new one and
a killed process leaves no half-written result (only a ``.tmp-*`` file that the next run
removes).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from graspsmith.errors import ResumeConflictError, StoreError

TMP_PREFIX = ".tmp-"


def _create_temp(target: Path) -> Path:
    """Create an empty, new temp file next to ``target`` with the umask's permissions.

    (``tempfile.mkstemp`` would create it 0600, so every result file would become
    unreadable to the group/others after the rename.)
    """
    for _ in range(100):
        tmp = target.parent / f"{TMP_PREFIX}{target.name}.{secrets.token_hex(6)}"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return tmp
    raise StoreError(f"could not create a temporary file next to {target}")


def _fsync_dir(directory: Path) -> None:
    """Make a rename in ``directory`` durable (best effort; not possible on every OS)."""
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``target``; on success move it onto ``target``.

    Use for libraries that want a file name (h5py, matplotlib)::

        with atomic_path(out / "grasps.h5") as tmp:
            with h5py.File(tmp, "w") as f: ...
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp_path = _create_temp(target)
    try:
        yield tmp_path
        with open(tmp_path, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, target)
        _fsync_dir(target.parent)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def atomic_write_bytes(target: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``target`` atomically."""
    with atomic_path(target) as tmp:
        tmp.write_bytes(data)


def atomic_write_json(target: str | os.PathLike, obj: Any) -> None:
    """Write ``obj`` as indented, key-sorted JSON atomically."""
    atomic_write_bytes(target, (json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n").encode())


def remove_stale_temps(directory: str | os.PathLike) -> int:
    """Delete ``.tmp-*`` leftovers of a killed run in ``directory``; returns how many."""
    n = 0
    d = Path(directory)
    if d.is_dir():
        for p in d.rglob(TMP_PREFIX + "*"):
            with contextlib.suppress(OSError):
                p.unlink()
                n += 1
    return n


def config_fingerprint(config: dict) -> str:
    """Stable SHA-256 of a JSON-able config dict (order-independent)."""
    blob = json.dumps(config, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()


def prepare_run_dir(out: str | os.PathLike, config: dict, kind: str) -> tuple[Path, bool]:
    """Create or re-open a run directory guarded by a ``run.json`` fingerprint.

    Args:
        out: the output directory.
        config: the full, JSON-able configuration of the run (what determines results).
        kind: what produced the directory, e.g. ``"rigid.generate"``.
    Returns:
        ``(path, resumed)``: ``resumed`` is True when ``out`` already held a run with the
        same configuration (finished work is then kept and skipped).
    Raises:
        ResumeConflictError: ``out`` holds a run of a different kind or configuration.
        StoreError: ``out`` exists, is not empty and is not a graspsmith run directory.
    """
    path = Path(out)
    marker = path / "run.json"
    fp = config_fingerprint(config)
    if path.exists():
        if not path.is_dir():
            raise StoreError(f"--out {str(path)!r} exists and is not a directory")
        if marker.exists():
            try:
                old = json.loads(marker.read_text())
            except (OSError, json.JSONDecodeError) as exc:
                raise StoreError(f"{marker} is unreadable ({exc}); move the directory away") from exc
            if not isinstance(old, dict):
                raise StoreError(f"{marker} holds no run record ({type(old).__name__}); move the directory away")
            if old.get("kind") != kind or old.get("fingerprint") != fp:
                raise ResumeConflictError(
                    f"{str(path)!r} already holds a {old.get('kind')!r} run with a different "
                    f"configuration (fingerprint {str(old.get('fingerprint'))[:12]} != {fp[:12]}); "
                    "choose another --out or delete it"
                )
            remove_stale_temps(path)
            return path, True
        if any(p.name for p in path.iterdir() if not p.name.startswith(TMP_PREFIX)):
            raise StoreError(f"--out {str(path)!r} is not empty and holds no graspsmith run.json")
    path.mkdir(parents=True, exist_ok=True)
    atomic_write_json(marker, {"kind": kind, "fingerprint": fp, "config": config})
    return path, False


__all__ = [
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_json",
    "config_fingerprint",
    "prepare_run_dir",
    "remove_stale_temps",
]
