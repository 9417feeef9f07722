"""benchmarks/cloth_coverage_ci.py: Wilson and bootstrap intervals, failed stretches counted,
and pooling of reports split over processes (same settings, disjoint samples)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from graspsmith.cloth.evaluate.records import TrialRecord

ROOT = Path(__file__).resolve().parents[2]


def _ci():
    spec = importlib.util.spec_from_file_location("cci", ROOT / "benchmarks" / "cloth_coverage_ci.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _report(d: Path, covs, config=None, status=None) -> Path:
    d.mkdir()
    (d / "run.json").write_text(json.dumps({"config": config or {"method_config": {"name": "m"}}}))
    lines = []
    for i, c in covs:
        st = (status or {}).get(i, "ok")
        r = TrialRecord(sample_id=f"sample_{i:06d}", cloth_type="towel", method="m", status=st,
                        reason="exploded" if st == "sim_error" else "",
                        grasp_success=[True, i % 3 != 0], coverage_before=0.3,
                        coverage=None if st == "sim_error" else c, stretched=st == "ok")
        lines.append(json.dumps(r.to_dict()))
    (d / "trials.jsonl").write_text("\n".join(lines) + "\n")
    return d


def test_intervals_and_pooling(tmp_path):
    ci = _ci()
    lo, hi = ci.wilson(0, 10)
    assert lo == pytest.approx(0.0, abs=1e-12) and 0.2 < hi < 0.35
    lo, hi = ci.wilson(9, 10)
    assert lo < 0.9 < hi <= 1.0
    a = _report(tmp_path / "a", [(i, 0.5 + 0.01 * i) for i in range(6)], status={2: "sim_error"})
    b = _report(tmp_path / "b", [(i, 0.6) for i in range(6, 10)])
    row = ci.report_row([a, b], boot=2000)
    cov = np.array([0.5, 0.51, 0.3, 0.53, 0.54, 0.55, 0.6, 0.6, 0.6, 0.6])  # the exploded one: 0.3
    assert row["n"] == 10 and row["sim_failed"] == {"sim_exploded": 1}
    np.testing.assert_allclose(row["mean"], cov.mean())
    assert row["mean_t"][0] < row["mean"] < row["mean_t"][1]
    assert row["mean_boot"][0] <= row["mean"] <= row["mean_boot"][1]
    assert row["arms"] == (sum(1 + (i % 3 != 0) for i in range(10)), 20)
    assert ci.report_row(a, first=3, boot=200)["n"] == 3
    with pytest.raises(SystemExit, match="twice"):
        ci.report_row([a, a])
    c = _report(tmp_path / "c", [(20, 0.7)], config={"method_config": {"name": "other"}})
    with pytest.raises(SystemExit, match="differ"):
        ci.report_row([a, c])
