"""Grasp success and coverage of ``cloth evaluate`` reports with 95 % intervals.

    python benchmarks/cloth_coverage_ci.py runs/eval/pca runs/eval/gnn_pc [--first 24]
    python benchmarks/cloth_coverage_ci.py --pool runs/eval/gnn_a runs/eval/gnn_b

One markdown row per report, over its counted trials (those ``ok`` and those whose stretch
failed in the simulator, counted as failed trials with the cloth as it lay:
:func:`graspsmith.cloth.evaluate.metrics.compute_metrics`): grasp success per arm and with
both arms, each with a Wilson score interval; the mean coverage with a Student-t interval
and a bootstrap percentile one; the median coverage with a bootstrap percentile interval
(``--boot`` resamples of the trials, seeded); the trials that failed in the simulator by
reason; the trials not counted (unreadable samples, other errors). ``--first N`` keeps the
trials of the first N samples by sample id, so that reports of different lengths are
compared on the same states. ``--pool`` makes one row of several reports of the same
method settings over disjoint samples (one evaluation split over processes); other
settings or a sample in two of them are refused. An interval is over these states, not
over the cloth a crumple could make in general.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a rate ``k / n`` (n >= 1)."""
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return float(c - h), float(c + h)


def intervals(cov: np.ndarray, boot: int = 10000, seed: int = 0) -> dict:
    """Mean with t and bootstrap intervals, median with a bootstrap interval, of ``cov`` (N,)."""
    from scipy import stats

    n = len(cov)
    m, se = float(cov.mean()), float(cov.std(ddof=1) / np.sqrt(n)) if n > 1 else float("nan")
    t = float(stats.t.ppf(0.975, n - 1)) if n > 1 else float("nan")
    idx = np.random.default_rng(seed).integers(0, n, size=(boot, n))
    bm, bmed = cov[idx].mean(axis=1), np.median(cov[idx], axis=1)
    return {"mean": m, "mean_t": (m - t * se, m + t * se),
            "mean_boot": tuple(float(x) for x in np.percentile(bm, [2.5, 97.5])),
            "median": float(np.median(cov)),
            "median_boot": tuple(float(x) for x in np.percentile(bmed, [2.5, 97.5]))}


def report_row(report: str | Path | list, first: int | None = None, boot: int = 10000) -> dict:
    """The numbers of one report, or of a list of reports pooled (module docstring)."""
    from graspsmith.cloth.evaluate.metrics import (
        _counted,
        attempted_arms,
        sim_failed,
        sim_failure_reason,
    )
    from graspsmith.cloth.evaluate.records import TrialRecord

    parts = [Path(r) for r in (report if isinstance(report, list) else [report])]
    cfgs = [json.loads((r / "run.json").read_text())["config"] for r in parts]
    if any(c != cfgs[0] for c in cfgs[1:]):
        raise SystemExit(f"--pool: {[str(r) for r in parts]} differ in their settings")
    recs = [TrialRecord(**json.loads(x)) for r in parts
            for x in (r / "trials.jsonl").read_text().splitlines() if x.strip()]
    if len({r.sample_id for r in recs}) != len(recs):
        raise SystemExit(f"{[str(r) for r in parts]}: a sample evaluated twice")
    recs = sorted(recs, key=lambda r: r.sample_id)
    if first is not None:
        ids = sorted({r.sample_id for r in recs})[:first]
        recs = [r for r in recs if r.sample_id in set(ids)]
    ok = _counted(recs)
    # the attempted arms: both on the table, arm 1 only on a hanging cloth (arm 0 holds it)
    arms = [bool(s) for r in ok for s in attempted_arms(r, r.grasp_success)]
    both = [all(r.grasp_success) for r in ok if r.grasp_success]
    cov = np.asarray([r.coverage for r in ok], np.float64)
    failed: dict[str, int] = {}
    for r in recs:
        if sim_failed(r):
            failed[sim_failure_reason(r)] = failed.get(sim_failure_reason(r), 0) + 1
    mc = cfgs[0].get("method_config", {})
    return {"report": " + ".join(r.name for r in parts), "method_config": mc, "n": len(ok),
            "n_not_counted": len(recs) - len(ok), "arms": (sum(arms), len(arms)),
            "both": (sum(both), len(both)), "sim_failed": failed,
            **(intervals(cov, boot) if len(cov) else {})}


def _fmt(row: dict) -> str:
    def iv(a: tuple) -> str:
        return f"[{a[0]:.2f}, {a[1]:.2f}]"

    (ka, na), (kb, nb) = row["arms"], row["both"]
    fails = ", ".join(f"{k} {v}" for k, v in sorted(row["sim_failed"].items())) or "0"
    return (f"| {row['report']} | {row['n']} | {ka / na:.2f} {iv(wilson(ka, na))} | "
            f"{kb / nb:.2f} {iv(wilson(kb, nb))} | {row['mean']:.3f} t {iv(row['mean_t'])} "
            f"boot {iv(row['mean_boot'])} | {row['median']:.3f} {iv(row['median_boot'])} | "
            f"{fails} | {row['n_not_counted']} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("reports", nargs="+", help="cloth evaluate --out directories")
    ap.add_argument("--first", type=int, default=None, help="only the first N samples by id")
    ap.add_argument("--boot", type=int, default=10000, help="bootstrap resamples")
    ap.add_argument("--pool", action="store_true", help="one row of all the reports")
    args = ap.parse_args()
    print("| report | trials | grasp success per arm [95 %] | both arms [95 %] | coverage mean "
          "[95 %: t, bootstrap] | coverage median [95 % bootstrap] | sim failed (counted) | "
          "not counted |")
    print("|---|---|---|---|---|---|---|---|")
    for r in [args.reports] if args.pool else args.reports:
        print(_fmt(report_row(r, args.first, args.boot)))


if __name__ == "__main__":
    main()
