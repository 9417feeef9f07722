"""Files of a cloth-evaluation run: per-trial JSON names, reading a stored trial back, and the
run's ``trials.jsonl``, ``metrics.json`` and coverage plot."""

from __future__ import annotations

import json
import logging
import re
import zlib
from pathlib import Path

from graspsmith import __version__
from graspsmith.cloth.evaluate.eval_cfg import ClothEvalCfg
from graspsmith.cloth.evaluate.metrics import compute_metrics
from graspsmith.cloth.evaluate.records import TrialRecord
from graspsmith.data.atomic import atomic_write_bytes, atomic_write_json

log = logging.getLogger(__name__)
_SAFE = re.compile(r"[^A-Za-z0-9._-]+")


def safe_id(sample_id: str) -> str:
    """A file-name-safe, collision-free version of a sample id.

    Ids made only of ``[A-Za-z0-9._-]`` are kept; otherwise the unsafe runs become ``_`` and
    a CRC32 of the original id is appended (``towel/sample_000003`` ->
    ``towel_sample_000003-1a2b3c4d``), so ``a/b`` and ``a_b`` stay apart.
    """
    sid = str(sample_id)
    s = _SAFE.sub("_", sid).strip("._") or "sample"
    if s != sid:
        s = f"{s}-{zlib.crc32(sid.encode()):08x}"
    return s


def load_record(path: Path) -> TrialRecord | None:
    try:
        d = json.loads(path.read_text())
        return TrialRecord(**d)
    except (OSError, json.JSONDecodeError, TypeError) as exc:
        log.warning("ignoring unreadable trial file %s (%s); it will be rerun", path, exc)
        return None


def write_outputs(out: Path, records: list[TrialRecord], method: str, cfg: ClothEvalCfg,
                  engine_version: str = "") -> dict:
    """Rewrite ``trials.jsonl``, ``metrics.json`` and the coverage plot from records."""
    lines = "".join(json.dumps(r.to_dict(), sort_keys=True) + "\n" for r in records)
    atomic_write_bytes(out / "trials.jsonl", lines.encode())
    metrics = compute_metrics(records)
    metrics.update({"method": method, "config": cfg.to_dict(), "version": __version__,
                    "engine": engine_version})
    atomic_write_json(out / "metrics.json", metrics)
    try:
        from graspsmith.cloth.evaluate.render import plot_coverage

        plot_coverage({method: records}, out / "coverage.png")
    except ImportError as exc:  # matplotlib missing: metrics still written
        log.warning("no coverage plot: %s", exc)
    return metrics


__all__ = ["load_record", "safe_id", "write_outputs"]
