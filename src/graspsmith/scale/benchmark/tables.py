"""The paper tables (Markdown) from benchmark datasets on disk.

Every rate is written as ``rate [low, high] (k/N)``: the pooled rate, its 95 % Wilson
interval (:func:`graspsmith.stats.format_rate`) and its counts. Failed units are counted in
each table and listed after it; a grid not computed yet is reported as missing.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from graspsmith.scale.benchmark.collect import DatasetData, UnitData
from graspsmith.scale.benchmark.grids import PAPER_HANDS, SEED_PREFIXES
from graspsmith.scale.benchmark.pool import Pooled, pooled, seed_curve
from graspsmith.stats import format_rate

#: The GraspQP paper's Table 1 (Isaac Lab, 12 contacts, power): hand -> (UGR, H) for GraspQP
#: and for DexGraspNet (the project brief's reference numbers). Its "Robotiq 2F" is the 2F-140.
PAPER_POWER: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "allegro": ((0.76, 3.6), (0.66, 3.5)),
    "shadow": ((0.63, 3.5), (0.35, 2.9)),
    "robotiq_3f": ((0.57, 3.0), (0.33, 2.6)),
    "robotiq_2f140": ((0.29, 3.2), (0.30, 3.2)),
    "ability": ((0.35, 2.6), (0.18, 1.8)),
}
#: The paper's overall rows: grasp type -> ((UGR, H) GraspQP, (UGR, H) DexGraspNet).
PAPER_OVERALL: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "power": ((0.52, 3.2), (0.37, 2.8)),
    "precision": ((0.30, 2.3), (0.18, 1.6)),
    "pinch": ((0.23, 1.9), (0.14, 1.4)),
}
#: The paper's overall D [mm] (power): GraspQP, DexGraspNet.
PAPER_D_MM = (1.4, 1.6)
#: The paper's cost: seconds per generated Shadow grasp on a GPU (GraspQP, DexGraspNet).
PAPER_SECONDS_PER_GRASP = (3.4, 1.15)

READING_LABELS = {"graspqp": "graspqp (all 6 pushes)", "dexgraspbench": "dexgraspbench (all 6 pushes)",
                  "reference": "reference rule (graspqp trials, any push held)"}


def rate(k: int, n: int) -> str:
    return "—" if n == 0 else format_rate(k, n)


def _num(x: float | None, fmt: str = ".2f") -> str:
    return "—" if x is None else format(x, fmt)


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _units(ds: DatasetData, hand: str | None = None, grasp_type: str | None = None,
           objects: Sequence[str] | None = None) -> list[UnitData]:
    return [u for u in ds.units if (hand is None or u.hand == hand)
            and (grasp_type is None or u.grasp_type == grasp_type)
            and (objects is None or u.object in objects)]


def _status_cell(units: Sequence[UnitData]) -> str:
    n_e = sum(u.status == "evaluated" for u in units)
    n_f = sum(u.status == "failed" for u in units)
    n_p = sum(u.status == "pending" for u in units)
    return f"{n_e} / {n_f} / {n_p}"


def hands_of(ds: DatasetData) -> list[str]:
    """The dataset's hands in its command's order (then any other the catalog has)."""
    return list(dict.fromkeys([*ds.config.get("hands", []), *(u.hand for u in ds.units)]))


def _readings_cells(p: Mapping[str, Pooled]) -> list[str]:
    out = []
    for r in ("graspqp", "dexgraspbench", "reference"):
        out += [rate(p[r].n_success, p[r].n_grasps), rate(p[r].n_unique, p[r].n_grasps)]
    return out


def table_power(ds: DatasetData, limits: Mapping[str, np.ndarray]) -> str:
    """Table 1: power grasps per hand, under the three readings, with H, D and the paper."""
    header = ["hand", "units eval / failed / pending", "N grasps", "objects with >= 1 success / evaluated",
              "graspqp success", "graspqp UGR", "dexgraspbench success", "dexgraspbench UGR",
              "reference-rule success", "reference-rule UGR", "H [nats] (graspqp)", "D [mm]",
              "paper UGR / H (GraspQP)", "paper UGR / H (DexGraspNet)"]
    rows = []
    groups = [(h, _units(ds, h, "power")) for h in hands_of(ds)]
    groups += [("**paper hands pooled**", [u for u in _units(ds, grasp_type="power") if u.hand in PAPER_HANDS]),
               ("**all hands pooled**", _units(ds, grasp_type="power"))]
    for name, units in groups:
        p = {r: pooled(units, r, limits) for r in ("graspqp", "dexgraspbench", "reference")}
        g = p["graspqp"]
        paper = PAPER_POWER.get(name)
        if name == "**paper hands pooled**":
            ours, base = PAPER_OVERALL["power"]
            paper_cells = [f"{ours[0]:.2f} / {ours[1]:.1f} (D {PAPER_D_MM[0]})",
                           f"{base[0]:.2f} / {base[1]:.1f} (D {PAPER_D_MM[1]})"]
        elif paper is None:
            paper_cells = ["—", "—"]
        else:
            paper_cells = [f"{paper[0][0]:.2f} / {paper[0][1]:.1f}", f"{paper[1][0]:.2f} / {paper[1][1]:.1f}"]
        rows.append([name, _status_cell(units), str(g.n_grasps), f"{g.n_sets_success} / {g.n_sets}",
                     *_readings_cells(p), _num(g.entropy), _num(g.penetration_mm), *paper_cells])
    return markdown_table(header, rows)


def table_types(ds: DatasetData, limits: Mapping[str, np.ndarray]) -> str:
    """Table 2: precision and pinch per hand (the types the grid ran), three readings."""
    header = ["grasp type", "hand", "units eval / failed / pending", "N grasps",
              "objects with >= 1 success / evaluated", "graspqp success", "graspqp UGR",
              "dexgraspbench success", "dexgraspbench UGR", "reference-rule success",
              "reference-rule UGR", "H [nats] (graspqp)", "D [mm]", "paper UGR / H, all hands (GraspQP)"]
    rows = []
    types = list(dict.fromkeys(u.grasp_type for u in ds.units))
    for gt in types:
        paper = PAPER_OVERALL.get(gt)
        groups = [(h, _units(ds, h, gt)) for h in hands_of(ds)] + [("**all hands pooled**", _units(ds, None, gt))]
        for name, units in groups:
            p = {r: pooled(units, r, limits) for r in ("graspqp", "dexgraspbench", "reference")}
            g = p["graspqp"]
            paper_cell = f"{paper[0][0]:.2f} / {paper[0][1]:.1f}" if paper and name.startswith("**") else ""
            rows.append([gt, name, _status_cell(units), str(g.n_grasps), f"{g.n_sets_success} / {g.n_sets}",
                         *_readings_cells(p), _num(g.entropy), _num(g.penetration_mm), paper_cell])
    return markdown_table(header, rows)


def table_ablation(rows_in: Sequence[tuple[str, DatasetData, Sequence[str] | None]],
                   limits: Mapping[str, np.ndarray], hands: Sequence[str]) -> str:
    """Table 3: one row per (configuration, hand): success, UGR (graspqp and dexgraspbench),
    H and D. ``rows_in`` holds (label, dataset, the objects to restrict it to or None)."""
    header = ["configuration", "hand", "units eval / failed / pending", "N grasps", "graspqp success",
              "graspqp UGR", "dexgraspbench success", "dexgraspbench UGR", "H [nats] (graspqp)", "D [mm]",
              "paper UGR / H"]
    rows = []
    for hand in hands:
        for label, ds, objects in rows_in:
            units = _units(ds, hand, "power", objects)
            g, d = pooled(units, "graspqp", limits), pooled(units, "dexgraspbench", limits)
            paper = PAPER_POWER.get(hand)
            paper_cell = "—"
            if paper is not None and label.startswith("GraspQP + MALA*"):
                paper_cell = f"{paper[0][0]:.2f} / {paper[0][1]:.1f}"
            elif paper is not None and label.startswith("DexGraspNet"):
                paper_cell = f"{paper[1][0]:.2f} / {paper[1][1]:.1f}"
            rows.append([label, hand, _status_cell(units), str(g.n_grasps), rate(g.n_success, g.n_grasps),
                         rate(g.n_unique, g.n_grasps), rate(d.n_success, d.n_grasps),
                         rate(d.n_unique, d.n_grasps), _num(g.entropy), _num(g.penetration_mm), paper_cell])
    return markdown_table(header, rows)


def _seed_cell(v: int | None, n: int) -> str:
    return "—" if v is None else f"{v} ({v / n:.2f})"


def seed_table(curves: Mapping[str, Mapping[str, Mapping[int, int | None]]]) -> str:
    """Table 4: unique successful grasps (graspqp protocol) of the first N seeds per set,
    per energy, and their mean over each hand's objects (only where every object has N);
    ``curves``: energy label -> :func:`seed_curve`'s result."""
    header = ["energy", "object | hand", *(f"N = {n}" for n in SEED_PREFIXES)]
    rows = []
    for label, sets in curves.items():
        for key, by_n in sets.items():
            rows.append([label, key.rsplit(" | ", 1)[0], *(_seed_cell(by_n[n], n) for n in SEED_PREFIXES)])
        for hand in dict.fromkeys(k.split(" | ")[1] for k in sets):
            mine = [v for k, v in sets.items() if k.split(" | ")[1] == hand]
            cells = []
            for n in SEED_PREFIXES:
                vals = [x for x in (v[n] for v in mine) if x is not None]
                cells.append("—" if len(vals) < len(mine) else f"{float(np.mean(vals)):.1f}")
            rows.append([label, f"**{hand}: mean over {len(mine)} objects**", *cells])
    return markdown_table(header, rows)


def seed_curves(datasets: Sequence[tuple[str, DatasetData]], limits: Mapping[str, np.ndarray]
                ) -> dict[str, dict[str, dict[int, int | None]]]:
    """energy label -> set -> {N: unique successes among the first N seeds}."""
    return {label: seed_curve(ds.units, SEED_PREFIXES, limits) for label, ds in datasets}


def unit_seconds(units: Sequence[UnitData]) -> tuple[float, int]:
    """(summed recorded seconds, grasps) of the evaluated units that recorded their time."""
    timed = [u for u in units if u.status == "evaluated" and u.seconds is not None and u.n_grasps]
    return sum(float(u.seconds or 0.0) for u in timed), sum(int(u.n_grasps or 0) for u in timed)


def table_cost(ds: DatasetData, limits: Mapping[str, np.ndarray]) -> str:
    """Table 5: seconds per generated grasp and per unique successful grasp, per hand."""
    header = ["hand", "units timed", "grasps", "unit seconds (sum)", "s per generated grasp",
              "unique successes (graspqp)", "s per unique success", "paper (GPU, Shadow)"]
    rows = []
    for hand in hands_of(ds):
        units = _units(ds, hand)
        sec, n = unit_seconds(units)
        g = pooled(units, "graspqp", limits)
        n_timed = sum(u.status == "evaluated" and u.seconds is not None for u in units)
        paper = (f"{PAPER_SECONDS_PER_GRASP[0]} s per generated grasp" if hand == "shadow" else "")
        rows.append([hand, str(n_timed), str(n), f"{sec:.0f}", _num(sec / n if n else None, ".1f"),
                     str(g.n_unique), _num(sec / g.n_unique if g.n_unique else None, ".1f"), paper])
    return markdown_table(header, rows)


def failed_units(ds: DatasetData) -> str:
    """The failed units of ``ds`` with their reasons (a Markdown list; "none" when none)."""
    failed = ds.with_status("failed")
    if not failed:
        return f"Failed units of `{ds.name}`: none."
    lines = [f"Failed units of `{ds.name}` ({len(failed)} of {len(ds.units)}):", ""]
    lines += [f"- `{u.object}`, {u.hand}, {u.grasp_type}: {u.error}" for u in failed]
    return "\n".join(lines)


__all__ = ["PAPER_OVERALL", "PAPER_POWER", "PAPER_SECONDS_PER_GRASP", "READING_LABELS", "failed_units", "hands_of",
           "markdown_table",
           "rate", "seed_curves", "seed_table", "table_ablation", "table_cost", "table_power",
           "table_types", "unit_seconds"]
