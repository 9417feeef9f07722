"""The hand of a run directory: its spec travels with the run.

``rigid generate`` copies the hand's YAML spec, byte for byte, into the run as
``hand_spec.yaml``; its SHA-256 and original path are in ``run.json["inputs"]["hand_spec"]``
(part of the run's fingerprint). ``rigid evaluate`` and ``rigid dataset`` rebuild the hand
from exactly that copy, never from the registry by name, so a user hand evaluates with its
own servo limits and joint limits under any name (also one that a bundled hand has).

A relative ``model.path`` in the copy is taken from the original YAML's folder (recorded
in ``run.json``). Runs written before the copy existed fall back to the registry by
``hand_name``, with a warning.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

from graspsmith.data.atomic import atomic_write_bytes
from graspsmith.data.integrity import sha256_file
from graspsmith.errors import GraspsmithError, IntegrityError, StoreError
from graspsmith.hands.registry import hand_spec
from graspsmith.hands.spec import HandSpec, load_hand_spec

log = logging.getLogger(__name__)

#: The copy of the hand's YAML spec in every run directory.
HAND_SPEC_FILE = "hand_spec.yaml"


def spec_record(spec: HandSpec) -> dict:
    """``{"path", "sha256"}`` of the spec's YAML file (``run.json["inputs"]["hand_spec"]``)."""
    return {"path": str(spec.yaml_path), "sha256": sha256_file(spec.yaml_path)}


def store_hand_spec(spec: HandSpec, run_dir: Path) -> Path:
    """Copy the spec's YAML file into ``run_dir`` (atomically; kept if already identical).

    Returns:
        The stored copy, ``run_dir / HAND_SPEC_FILE``.
    """
    target = run_dir / HAND_SPEC_FILE
    data = spec.yaml_path.read_bytes()
    if not (target.is_file() and target.read_bytes() == data):
        atomic_write_bytes(target, data)
    return target


def run_hand_spec(run_dir: str | Path, hand_name: str) -> HandSpec:
    """The spec of the hand that made the run in ``run_dir``.

    Args:
        run_dir: a ``rigid generate`` run directory.
        hand_name: the grasps' ``hand_name`` (checked against the stored spec; used to find
            a registered hand for runs without a stored spec).
    Raises:
        IntegrityError: the stored copy does not match the SHA-256 in ``run.json``.
        StoreError: the copy is invalid or names another hand, or (old runs) no hand of
            that name is registered.
    """
    run_dir = Path(run_dir)
    stored = run_dir / HAND_SPEC_FILE
    if not stored.is_file():
        log.warning("%s stores no %s (written by an older graspsmith); using the registered hand %r",
                    run_dir, HAND_SPEC_FILE, hand_name)
        try:
            return hand_spec(hand_name)
        except GraspsmithError as exc:
            raise StoreError(f"{run_dir} stores no {HAND_SPEC_FILE} and its hand {hand_name!r} is "
                             f"not registered: {exc}") from exc
    record = _recorded(run_dir)
    if record is not None and sha256_file(stored) != record.get("sha256"):
        raise IntegrityError(f"{stored} does not match the SHA-256 recorded in {run_dir / 'run.json'}: "
                             "the hand spec of this run was changed")
    base = Path(record["path"]).parent if record is not None and record.get("path") else run_dir
    try:
        spec = load_hand_spec(stored, base_dir=base)
    except GraspsmithError as exc:
        raise StoreError(f"{run_dir}: the stored hand spec is invalid: {exc}") from exc
    if spec.name != hand_name:
        raise StoreError(f"{stored} describes hand {spec.name!r}, but the grasps are of {hand_name!r}")
    return spec


def _recorded(run_dir: Path) -> dict | None:
    """``run.json["inputs"]["hand_spec"]``, or None where the run records none."""
    marker = run_dir / "run.json"
    if not marker.is_file():
        return None
    try:
        doc = json.loads(marker.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise StoreError(f"{marker} is unreadable: {exc}") from exc
    rec = doc.get("inputs", {}).get("hand_spec") if isinstance(doc, dict) else None
    return rec if isinstance(rec, dict) else None


__all__ = ["HAND_SPEC_FILE", "run_hand_spec", "spec_record", "store_hand_spec"]
