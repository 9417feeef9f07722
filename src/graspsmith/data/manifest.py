"""One integrity manifest per graspsmith directory: the SHA-256 of every file in it.

Every directory that :func:`graspsmith.data.atomic.prepare_run_dir` creates (a ``rigid
generate`` run, a ``rigid evaluate`` report, a ``rigid dataset``, a ``cloth simulate`` or
``cloth train`` directory) is a *root* and holds ``MANIFEST.sha256``: one line per file
below it, in ``sha256sum`` format (``<64 hex digits>  <path relative to the root>``, sorted),
so ``cd ROOT && sha256sum -c MANIFEST.sha256`` checks it without graspsmith.

Writing: every atomic write (:func:`graspsmith.data.atomic.atomic_path`) under a root hashes
the finished temporary file and records the digest in the root's manifest *before* the rename
that publishes the file, so a present file is always listed. Concurrent writers of one root
(the worker processes of one run) serialise their manifest updates with ``flock`` on the root
directory. A nested root (a dataset's ``units/<key>/``) keeps its own manifest; the outer one
does not list the files below it.

Reading: :func:`verify_tree` checks every file below a root (nested roots by their own
manifest) before anything is used; :func:`verify_file` checks one file. A file whose digest
differs, a file the manifest does not list, or a damaged manifest is refused with an
:class:`~graspsmith.errors.IntegrityError` naming the file. Not listed, by name: the manifest
itself, the ``--out`` lock file, ``.tmp-*`` leftovers of a killed write, and a dataset's live
SQLite ``catalog.sqlite`` (it records which units are done; every unit it names is a root
verified by its own manifest).

Files made by other tools (no manifest) are refused unless the user passes the explicit
``--trust-unverified`` (:data:`TRUST_ENV` = ``1`` for the library), which skips these checks.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import re
import secrets
from collections.abc import Iterator
from pathlib import Path

from graspsmith.errors import IntegrityError, StoreError

MANIFEST_NAME = "MANIFEST.sha256"
#: The advisory lock file of an ``--out`` directory (:mod:`graspsmith.data.run_lock`).
LOCK_NAME = ".graspsmith.lock"
#: The file whose presence marks a graspsmith directory (written by ``prepare_run_dir``).
ROOT_MARKER = "run.json"
#: Environment variable that, set to ``1``, skips every manifest check (``--trust-unverified``).
TRUST_ENV = "GRASPSMITH_TRUST_UNVERIFIED"
TMP_PREFIX = ".tmp-"
#: Names never listed (see the module docstring).
UNTRACKED = frozenset({MANIFEST_NAME, LOCK_NAME, "catalog.sqlite", "catalog.sqlite-journal",
                       "catalog.sqlite-wal", "catalog.sqlite-shm"})
_LINE = re.compile(r"([0-9a-f]{64})  (\S[^\n]*)")
_BLOCK = 1 << 20


def trust_unverified() -> bool:
    """True when the user asked to skip integrity checks (``--trust-unverified``)."""
    return os.environ.get(TRUST_ENV, "") == "1"


def sha256_file(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes (64 lower-case hex digits)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(_BLOCK):
            h.update(block)
    return h.hexdigest()


def find_root(path: str | os.PathLike) -> Path | None:
    """The nearest directory above ``path`` that holds a manifest, or None.

    The walk stops (None) at a directory with a ``run.json`` but no manifest: a directory made
    by an older graspsmith, whose files must not be recorded in an enclosing dataset's manifest.
    """
    p = Path(os.path.abspath(path)).parent
    for d in (p, *p.parents):
        if (d / MANIFEST_NAME).is_file():
            return d
        if (d / ROOT_MARKER).is_file():
            return None
    return None


def _rel(root: Path, path: str | os.PathLike) -> str:
    """``path`` relative to ``root`` (either may be relative to the working directory)."""
    return Path(os.path.abspath(path)).relative_to(os.path.abspath(root)).as_posix()


def read_manifest(root: str | os.PathLike) -> dict[str, str]:
    """``{relative path: sha256}`` of ``root``'s manifest.

    Raises:
        IntegrityError: no manifest, or a line that is not ``<sha256>  <relative path>``.
    """
    mpath = Path(root) / MANIFEST_NAME
    try:
        text = mpath.read_bytes().decode("utf-8")
    except FileNotFoundError as exc:
        raise IntegrityError(f"{root} has no {MANIFEST_NAME}: it was made by another tool or an older "
                             "graspsmith, so its files cannot be verified (pass --trust-unverified "
                             "to use them as they are)") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise IntegrityError(f"{mpath} is damaged ({exc}); the files of {root} cannot be verified") from exc
    out: dict[str, str] = {}
    last = ""
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    for i, line in enumerate(lines, 1):
        m = _LINE.fullmatch(line)
        rel = m.group(2) if m else ""
        if m is None or rel.startswith("/") or ".." in rel.split("/") or (out and rel <= last):
            raise IntegrityError(f"{mpath} is damaged (line {i}: {line[:80]!r}); the files of "
                                 f"{root} cannot be verified")
        out[rel] = m.group(1)
        last = rel
    return out


def _write_manifest(root: Path, entries: dict[str, str]) -> None:
    """Atomically replace ``root``'s manifest (not itself recorded anywhere)."""
    target = root / MANIFEST_NAME
    tmp = root / f"{TMP_PREFIX}{MANIFEST_NAME}.{secrets.token_hex(6)}"
    data = "".join(f"{d}  {r}\n" for r, d in sorted(entries.items())).encode()
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def _locked(root: Path) -> Iterator[None]:
    """Serialise manifest updates of ``root`` across processes (``flock`` on the directory)."""
    fd = os.open(root, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


def create_manifest(root: str | os.PathLike, *, adopt: bool = False) -> None:
    """Start ``root``'s manifest: empty, or (``adopt``) listing the files present now.

    ``adopt`` is for a directory made before graspsmith kept manifests, reused under
    ``--trust-unverified``: its files are taken as they are.
    """
    r = Path(root)
    with _locked(r):
        entries = {_rel(r, p): sha256_file(p) for p in _tracked_files(r)} if adopt else {}
        _write_manifest(r, entries)


def record(path: str | os.PathLike, digest: str, root: Path | None = None) -> None:
    """List ``path`` with ``digest`` in the manifest of its root (no root: nothing to do)."""
    root = find_root(path) if root is None else root
    if root is None:
        return
    rel = _rel(root, path)
    if Path(rel).name in UNTRACKED:
        return
    with _locked(root):
        entries = read_manifest(root)
        if entries.get(rel) != digest:
            entries[rel] = digest
            _write_manifest(root, entries)


def forget(path: str | os.PathLike) -> None:
    """Drop ``path`` from its root's manifest (call when deleting a file on purpose)."""
    root = find_root(path)
    if root is None:
        return
    rel = _rel(root, path)
    with _locked(root):
        entries = read_manifest(root)
        if entries.pop(rel, None) is not None:
            _write_manifest(root, entries)


def remove_file(path: str | os.PathLike) -> None:
    """Delete ``path`` (if present) and drop it from its root's manifest."""
    with contextlib.suppress(FileNotFoundError):
        os.unlink(path)
    forget(path)


def _is_root(d: Path) -> bool:
    return (d / MANIFEST_NAME).is_file() or (d / ROOT_MARKER).is_file()


def _tracked_files(root: Path, nested: list[Path] | None = None) -> Iterator[Path]:
    """Every file below ``root`` its manifest must list (nested roots go to ``nested``)."""
    for dirpath, dirnames, filenames in os.walk(root):
        d = Path(dirpath)
        keep = []
        for name in sorted(dirnames):
            sub = d / name
            if name.startswith(TMP_PREFIX):
                continue
            if _is_root(sub):
                if nested is not None:
                    nested.append(sub)
                continue
            keep.append(name)
        dirnames[:] = keep
        for name in sorted(filenames):
            if name.startswith(TMP_PREFIX) or name in UNTRACKED:
                continue
            yield d / name


def verify_tree(root: str | os.PathLike, *, nested: bool = True) -> None:
    """Refuse ``root`` unless every file below it matches its manifest.

    Args:
        root: a graspsmith directory.
        nested: also verify nested roots (each against its own manifest).
    Raises:
        IntegrityError: no or a damaged manifest, a file not listed, or a file whose SHA-256
            differs from the listed one (the message names the file). Nothing is checked
            under ``--trust-unverified``.
    """
    if trust_unverified():
        return
    r = Path(root)
    entries = read_manifest(r)
    subs: list[Path] = []
    for p in _tracked_files(r, subs):
        _check(r, p, entries)
    if nested:
        for sub in subs:
            verify_tree(sub)


def _check(root: Path, path: Path, entries: dict[str, str]) -> None:
    rel = _rel(root, path)
    want = entries.get(rel)
    if want is None:
        raise IntegrityError(f"{path} is not listed in {root / MANIFEST_NAME}: graspsmith did not "
                             "write it (pass --trust-unverified to use files made by other tools)")
    try:
        got = sha256_file(path)
    except OSError as exc:
        raise StoreError(f"{path} is unreadable ({exc})") from exc
    if got != want:
        raise IntegrityError(f"{path} is damaged or was changed: its sha256 {got[:12]}... differs "
                             f"from {want[:12]}... listed in {root / MANIFEST_NAME}")


def verify_file(path: str | os.PathLike, *, required: bool = True) -> bool:
    """Check one file against the manifest of its root.

    Args:
        path: the file.
        required: refuse a file that is in no root with a manifest.
    Returns:
        True when verified; False when it is in no root (and not ``required``) or under
        ``--trust-unverified``.
    Raises:
        IntegrityError: a mismatch, a file the manifest does not list, or no root while
            ``required``.
    """
    if trust_unverified():
        return False
    root = find_root(path)
    if root is None:
        if required:
            raise IntegrityError(f"{path} is in no graspsmith directory with a {MANIFEST_NAME}, so it "
                                 "cannot be verified (pass --trust-unverified to use files made by "
                                 "other tools)")
        return False
    _check(root, Path(os.path.abspath(path)), read_manifest(root))
    return True


__all__ = [
    "LOCK_NAME",
    "MANIFEST_NAME",
    "TRUST_ENV",
    "UNTRACKED",
    "create_manifest",
    "find_root",
    "forget",
    "read_manifest",
    "record",
    "remove_file",
    "trust_unverified",
    "verify_file",
    "verify_tree",
]
