"""SHA-256 checksums that make every stored HDF5 file prove its own integrity.

HDF5's Fletcher-32 filter covers chunked data only, not the file's metadata (object
headers, B-trees, attributes), so a flipped byte there can read back as a wrong number or
even crash the HDF5 library. Every graspsmith writer therefore hashes the finished file
while it is still a temporary sibling and records the digest *before* the rename that
publishes the file; every reader checks the digest *before* the HDF5 library opens it.

Two places hold the digest:

- grasp sets: the key ``sha256`` of the JSON sidecar (``meta.json``);
- cloth samples and optimiser checkpoints: a checksum file ``<name>.sha256`` next to the
  file, one line in ``sha256sum`` format (``<64 hex digits>  <file name>``), so
  ``sha256sum -c sample_000000.h5.sha256`` verifies it too.

Both can be checked without graspsmith (``hashlib.sha256(open(p, "rb").read()).hexdigest()``).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from graspsmith.data import manifest
from graspsmith.data.atomic import atomic_write_bytes
from graspsmith.data.manifest import sha256_file
from graspsmith.errors import IntegrityError, StoreError

#: Suffix of a checksum file: ``sample_000000.h5`` -> ``sample_000000.h5.sha256``.
CHECKSUM_SUFFIX = ".sha256"
_HEX64 = re.compile(r"[0-9a-f]{64}")


def is_sha256(value: object) -> bool:
    """True for a string of 64 lower-case hex digits."""
    return isinstance(value, str) and _HEX64.fullmatch(value) is not None


def checksum_path(path: str | os.PathLike) -> Path:
    """The checksum file of ``path``: ``x.h5`` -> ``x.h5.sha256``."""
    p = Path(path)
    return p.with_name(p.name + CHECKSUM_SUFFIX)


def write_checksum_file(target: str | os.PathLike, digest: str) -> Path:
    """Atomically write ``<target>.sha256`` (``sha256sum`` format) holding ``digest``.

    Call it with the digest of the finished temporary file *before* renaming that file onto
    ``target``, so a present ``target`` always has its checksum beside it.
    """
    if not is_sha256(digest):
        raise StoreError(f"not a SHA-256 hex digest: {digest!r}")
    p = checksum_path(target)
    atomic_write_bytes(p, f"{digest}  {Path(target).name}\n".encode())
    return p


def read_checksum_file(target: str | os.PathLike) -> str | None:
    """The digest recorded in ``<target>.sha256``, or None when there is no such file.

    Raises:
        IntegrityError: the checksum file exists but is damaged (not one ``sha256sum`` line
            naming ``target``).
    """
    p = checksum_path(target)
    try:
        text = p.read_bytes().decode("ascii")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as exc:
        raise IntegrityError(f"{p} is damaged ({exc}); {Path(target).name} cannot be verified") from exc
    digest, sep, name = text.rstrip("\n").partition("  ")
    if not sep or not is_sha256(digest) or name != Path(target).name or text.count("\n") != 1:
        raise IntegrityError(f"{p} is damaged (expected '<sha256>  {Path(target).name}'); "
                             f"{Path(target).name} cannot be verified")
    return digest


def verify_sha256(path: str | os.PathLike, expected: str, recorded_in: str | os.PathLike) -> None:
    """Refuse ``path`` unless its SHA-256 is ``expected``.

    Args:
        path: the data file.
        expected: the recorded digest.
        recorded_in: where the digest came from (for the message).
    Raises:
        IntegrityError: the digests differ, or ``expected`` is not a digest.
    """
    if not is_sha256(expected):
        raise IntegrityError(f"{recorded_in} holds no valid sha256 for {path} (got {expected!r})")
    try:
        got = sha256_file(path)
    except OSError as exc:
        raise StoreError(f"{path} is unreadable ({exc})") from exc
    if got != expected:
        raise IntegrityError(
            f"{path} is damaged: its sha256 {got[:12]}... differs from {expected[:12]}... recorded "
            f"in {recorded_in}"
        )


def verify_checksum_file(path: str | os.PathLike, *, required: bool) -> bool:
    """Check ``path`` against ``<path>.sha256``.

    Args:
        path: the data file.
        required: refuse a file that has no checksum file (else it is accepted unverified).
    Returns:
        True when verified, False when there was no checksum file (and ``required`` is False).
    Raises:
        IntegrityError: mismatch, a damaged checksum file, or none while ``required``.
    """
    digest = read_checksum_file(path)
    if digest is None:
        if required:
            raise IntegrityError(f"{path} has no checksum file {checksum_path(path).name}; "
                                 "it cannot be verified")
        return False
    verify_sha256(path, digest, checksum_path(path))
    return True


def verify_stored_file(path: str | os.PathLike, *, trust_unverified: bool = False) -> None:
    """Refuse ``path`` unless its bytes are verified: by the manifest of its graspsmith
    directory, by its ``<path>.sha256`` checksum file, or both where both exist.

    Args:
        path: the file.
        trust_unverified: accept a file with neither (``--trust-unverified`` does the same).
    Raises:
        IntegrityError: a mismatch, or nothing to verify it against.
    """
    if trust_unverified or manifest.trust_unverified():
        return
    verified = manifest.verify_file(path, required=False)
    if not verify_checksum_file(path, required=False) and not verified:
        raise IntegrityError(f"{path} has no checksum file {checksum_path(path).name} and is in no "
                             f"graspsmith directory with a {manifest.MANIFEST_NAME}, so it cannot be "
                             "verified (pass --trust-unverified to use a file made by another tool)")


__all__ = [
    "CHECKSUM_SUFFIX",
    "checksum_path",
    "is_sha256",
    "read_checksum_file",
    "sha256_file",
    "verify_checksum_file",
    "verify_sha256",
    "verify_stored_file",
    "write_checksum_file",
]
