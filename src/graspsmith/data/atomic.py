"""Atomic file writes and run-directory bookkeeping shared by every pipeline.

A file is written to a temporary sibling in the same directory, flushed and fsynced, then
``os.replace``-d into place, so a reader sees either the old file or the whole new one and
a killed process leaves no half-written result (only a ``.tmp-*`` file that the next run
removes). Inside a graspsmith directory the file's SHA-256 is recorded in the directory's
``MANIFEST.sha256`` just before the rename (:mod:`graspsmith.data.manifest`).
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

from graspsmith.data import manifest, run_lock
from graspsmith.data.manifest import LOCK_NAME, MANIFEST_NAME, TMP_PREFIX
from graspsmith.errors import IntegrityError, ResumeConflictError, StoreError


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
    _make_parent(target)
    tmp_path = _create_temp(target)
    try:
        yield tmp_path
        with open(tmp_path, "rb") as fh:
            os.fsync(fh.fileno())
        root = manifest.find_root(target)
        if root is not None:  # listed before it is published: a present file is always listed
            manifest.record(target, manifest.sha256_file(tmp_path), root)
        os.replace(tmp_path, target)
        _fsync_dir(target.parent)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def _make_parent(target: Path) -> None:
    """Create ``target``'s folder; a path through a file is one clear StoreError."""
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except (NotADirectoryError, FileExistsError) as exc:
        bad = next((p for p in (target.parent, *target.parent.parents) if p.exists() and not p.is_dir()),
                   target.parent)
        raise StoreError(f"cannot write {target}: {bad} is a file, not a directory") from exc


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


def _flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}`` (lists and scalars are leaves)."""
    if isinstance(obj, dict) and obj:
        out: dict[str, Any] = {}
        for k, v in obj.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix: obj}


def _short(value: Any) -> str:
    text = json.dumps(value, sort_keys=True, default=str)
    if isinstance(value, str) and len(value) == 64:  # a digest
        return value[:12] + "..."
    return text if len(text) <= 60 else text[:57] + "..."


def describe_differences(old: dict, new: dict, limit: int = 4) -> str:
    """What differs between two run records (``{"config": ..., "inputs": ...}``), in words.

    Returns e.g. ``"seed: 5 -> 7; the content of inputs.object (/data/mug.obj) changed
    (sha256 1a2b3c4d5e6f... -> 9f8e7d6c5b4a...)"``; at most ``limit`` items, then a count.
    """
    a, b = _flatten(old), _flatten(new)
    items: list[str] = []
    for key in sorted(set(a) | set(b)):
        if a.get(key, _MISSING) == b.get(key, _MISSING):
            continue
        if key.startswith("inputs.") and key.endswith(".sha256"):
            base = key[: -len(".sha256")]
            where = b.get(base + ".path") or a.get(base + ".path")
            items.append(f"the content of {base}{f' ({where})' if where else ''} changed "
                         f"(sha256 {_short(a.get(key))} -> {_short(b.get(key))})")
            continue
        old_v = "(absent)" if key not in a else _short(a[key])
        new_v = "(absent)" if key not in b else _short(b[key])
        name = key[len("config."):] if key.startswith("config.") else key
        items.append(f"{name}: {old_v} -> {new_v}")
    if not items:
        return "no setting differs (the record was written by another graspsmith version)"
    more = f"; and {len(items) - limit} more" if len(items) > limit else ""
    return "; ".join(items[:limit]) + more


_MISSING = object()


def prepare_run_dir(out: str | os.PathLike, config: dict, kind: str,
                    inputs: dict | None = None) -> tuple[Path, bool]:
    """Create or re-open a run directory guarded by a ``run.json`` fingerprint.

    Args:
        out: the output directory.
        config: the full, JSON-able configuration of the run (what determines results).
        kind: what produced the directory, e.g. ``"rigid.generate"``.
        inputs: JSON-able description of the input files' *content* (e.g. name ->
            ``{"path", "sha256"}``); part of the fingerprint, so a file replaced at the same
            path is a different run. None: the config alone is fingerprinted.
    Returns:
        ``(path, resumed)``: ``resumed`` is True when ``out`` already held a run with the
        same configuration and inputs (finished work is then kept and skipped).
    Raises:
        ResumeConflictError: ``out`` holds a run of a different kind, configuration or
            input content; the message says which settings differ.
        StoreError: ``out`` exists, is not empty and is not a graspsmith run directory.
    """
    path = Path(out)
    marker = path / "run.json"
    record: dict[str, Any] = {"config": config}
    if inputs is not None:
        record["inputs"] = inputs
    fp = config_fingerprint(config) if inputs is None else config_fingerprint(record)
    if path.exists():
        if not path.is_dir():
            raise StoreError(f"--out {str(path)!r} exists and is not a directory")
        if marker.exists():
            run_lock.acquire(path)
            try:
                _check_resume(path, kind, fp, record, inputs)
            except BaseException:
                run_lock.release(path)
                raise
            return path, True
        if any(p.name for p in path.iterdir()
               if not p.name.startswith(TMP_PREFIX) and p.name not in (LOCK_NAME, MANIFEST_NAME)):
            raise StoreError(f"--out {str(path)!r} is not empty and holds no graspsmith run.json")
    _make_parent(marker)
    run_lock.acquire(path)
    if marker.exists():  # another writer created it between our checks and the lock
        run_lock.release(path)
        return prepare_run_dir(out, config, kind, inputs)
    manifest.create_manifest(path)
    atomic_write_json(marker, {"kind": kind, "fingerprint": fp, **record})
    return path, False


def _check_resume(path: Path, kind: str, fp: str, record: dict, inputs: dict | None) -> None:
    """Refuse to resume ``path`` unless its ``run.json`` is intact and of this run."""
    marker = path / "run.json"
    if (path / MANIFEST_NAME).is_file():
        manifest.verify_file(marker)
    try:
        old = json.loads(marker.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise StoreError(f"{marker} is unreadable ({exc}); move the directory away") from exc
    if not isinstance(old, dict):
        raise StoreError(f"{marker} holds no run record ({type(old).__name__}); move the directory away")
    if old.get("kind") != kind:
        raise ResumeConflictError(
            f"{str(path)!r} already holds a {old.get('kind')!r} run, not a {kind!r} run "
            "with this configuration; choose another --out or delete it"
        )
    if old.get("fingerprint") != fp:
        was = {k: old[k] for k in ("config", "inputs") if k in old}
        if inputs is not None and "inputs" not in was:
            raise ResumeConflictError(
                f"{str(path)!r} holds a {kind!r} run made before graspsmith recorded the "
                "content of input files, so resuming it cannot be checked; choose "
                "another --out or delete it")
        raise ResumeConflictError(
            f"{str(path)!r} already holds a {old.get('kind')!r} run with a different "
            f"configuration ({describe_differences(was, record)}); "
            "choose another --out or delete it"
        )
    remove_stale_temps(path)
    _check_resumed_manifest(path)


def _check_resumed_manifest(path: Path) -> None:
    """A resumed directory must have a manifest.

    A directory made before graspsmith kept manifests is refused, or adopted as it is under
    ``--trust-unverified``. The other files are checked where they are used (a damaged shard
    or checkpoint is computed again).
    """
    if not (path / MANIFEST_NAME).is_file():
        if not manifest.trust_unverified():
            raise IntegrityError(
                f"{str(path)!r} holds a run made before graspsmith kept a {MANIFEST_NAME}, so its "
                "files cannot be verified; choose another --out, or pass --trust-unverified to "
                "adopt its files as they are")
        manifest.create_manifest(path, adopt=True)


__all__ = [
    "TMP_PREFIX",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_json",
    "config_fingerprint",
    "describe_differences",
    "prepare_run_dir",
    "remove_stale_temps",
]
