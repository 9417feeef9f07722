"""The paper-tables section of ``docs/results_rigid.md``, built from the datasets on disk.

The section lies between :data:`BEGIN` and :data:`END` (replaced as a whole; appended when
the markers are absent). It names, for every dataset, the exact command, the dates, the
machine, the wall time and the package versions the units recorded, then Tables 1-5, the
pictures and the failed units. A grid whose datasets are not on disk is reported as missing.
"""

from __future__ import annotations

import json
import math
import os
import platform
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from graspsmith.data.atomic import atomic_write_bytes
from graspsmith.data.catalog import UNITS_DIR
from graspsmith.data.dataset import EVALUATIONS_DIR
from graspsmith.scale.benchmark import tables as T
from graspsmith.scale.benchmark.collect import DatasetData, joint_limits, read_dataset
from graspsmith.scale.benchmark.cost import hms, project
from graspsmith.scale.benchmark.grids import (
    ABLATION_HANDS,
    BUDGET21_HANDS,
    BUDGET_HANDS,
    GRIDS,
    Grid,
    config_differences,
    read_object_list,
)
from graspsmith.scale.benchmark.pool import pooled, set_entropies

BEGIN = "<!-- paper_tables:begin -->"
END = "<!-- paper_tables:end -->"
#: The runner's record of the commands it ran: ``ROOT/benchmark_log.json``.
LOG_FILE = "benchmark_log.json"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def machine() -> str:
    """``"2 cores, <CPU model>, Linux 6.x"``: this machine (where the tables are built)."""
    return f"{os.cpu_count()} cores, {cpu_model()}, {platform.system()} {platform.release()}"


def read_log(root: Path) -> dict:
    p = root / LOG_FILE
    return json.loads(p.read_text()) if p.is_file() else {}


def _span(ds: DatasetData) -> tuple[str | None, str | None, float | None]:
    """(first unit created, last report written (UTC ISO), seconds between) from the files."""
    import datetime as dt

    starts, ends = [], []
    for u in ds.units:
        meta = ds.path / UNITS_DIR / u.key / "meta.json"
        if meta.is_file():
            starts.append(dt.datetime.fromisoformat(json.loads(meta.read_text())["created_utc"]).timestamp())
        rep = ds.path / EVALUATIONS_DIR / u.key / "metrics.json"
        if rep.is_file():
            ends.append(rep.stat().st_mtime)
    if not starts or not ends:
        return None, None, None
    iso = [dt.datetime.fromtimestamp(t, dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC") for t in (min(starts), max(ends))]
    return iso[0], iso[1], max(ends) - min(starts)


def versions(ds: DatasetData) -> str:
    """The package versions the dataset's first unit recorded (graspsmith, torch, mujoco)."""
    for u in ds.units:
        meta = ds.path / UNITS_DIR / u.key / "meta.json"
        if meta.is_file():
            m = json.loads(meta.read_text())
            v = m.get("versions", {})
            return (f"graspsmith {m.get('graspsmith_version', '?')}, torch {v.get('torch', '?')}, "
                    f"mujoco {v.get('mujoco', '?')}")
    return "—"


@dataclass
class Loaded:
    """The datasets found under the benchmark root, with their hands' joint limits."""

    root: Path
    datasets: dict[str, DatasetData] = field(default_factory=dict)
    missing: dict[str, list[str]] = field(default_factory=dict)  # grid -> datasets not on disk
    limits: dict = field(default_factory=dict)

    def grid_datasets(self, grid: Grid) -> list[DatasetData]:
        return [self.datasets[r.name] for r in grid.datasets if r.name in self.datasets]


def load(root: str | os.PathLike, grids: Sequence[Grid] | None = None) -> Loaded:
    """Read every dataset of ``grids`` (default: every runnable grid) under ``root``."""
    out = Loaded(Path(root))
    for g in grids if grids is not None else [g for g in GRIDS.values() if g.runnable]:
        for r in g.datasets:
            path = out.root / r.name
            if (path / "run.json").is_file() and (path / "catalog.sqlite").is_file():
                out.datasets[r.name] = read_dataset(path, r.name)
                out.limits.update(joint_limits(out.datasets[r.name]))
            else:
                out.missing.setdefault(g.name, []).append(r.name)
    return out


def measured_cost(ds: DatasetData | None) -> tuple[dict[str, float], int | None]:
    """hand -> core-seconds per generated grasp on the power grid ``ds``, and its MALA steps."""
    if ds is None:
        return {}, None
    out = {}
    for hand in dict.fromkeys(u.hand for u in ds.units):
        sec, n = T.unit_seconds([u for u in ds.units if u.hand == hand])
        if n:
            out[hand] = sec / n
    return out, int(ds.config["base"]["mala"]["n_steps"])


def _provenance(loaded: Loaded, root_arg: str, repo: str | Path) -> str:
    log = read_log(loaded.root)
    rows, notes = [], []
    for g in GRIDS.values():
        for r in g.datasets:
            ds = loaded.datasets.get(r.name)
            cmd = " ".join(r.command(root_arg))
            if ds is None:
                if g.runnable:
                    rows.append([g.name, r.name, f"`{cmd}`", "not computed", "", "", ""])
                continue
            diff = config_differences(r, ds.config, repo)
            if diff:
                notes.append(f"- **`{r.name}` on disk was not made by the command above**: " + "; ".join(diff))
            start, end, span = _span(ds)
            n = {s: len(ds.with_status(s)) for s in ("evaluated", "failed", "pending")}
            ran = log.get(r.name, {})
            wall = (f"{hms(ran['wall_s'])} (runner)" if "wall_s" in ran else
                    "—" if span is None else f"{hms(span)} (first unit to last report)")
            rows.append([g.name, r.name, f"`{cmd}`", f"{n['evaluated']} / {n['failed']} / {n['pending']}",
                         f"{start or '—'} to {end or '—'}", wall, versions(ds)])
    table = T.markdown_table(["grid", "dataset", "command", "units eval / failed / pending", "dates",
                              "wall time", "versions"], rows)
    return table + ("\n\n" + "\n".join(notes) if notes else "")


def _img(rel_dir: str, path: Path) -> str:
    return f"![{path.stem}]({rel_dir}/{path.name})"


def _budget_part(L: dict, lim, repo) -> list[str]:
    """Table 1b: the power grid's 1500-step units against the budget grid's 7000 on the same objects."""
    run = GRIDS["budget"].datasets[0]
    head = ["### Table 1b: the optimisation budget (1500 against 7000 MALA* steps)", "",
            "The hands whose strict UGR fell below the paper's in Table 1, run again with the CLI's "
            "default 7000 steps (the paper's budget) on the same 7 objects and seed; the 1500-step rows "
            "are the power grid's units of those objects. Everything else is equal.", ""]
    if run.name not in L:
        return head + [f"Not computed yet (dataset `{run.name}` missing).", ""]
    objs = read_object_list(Path(repo) / (run.arg("--objects") or ""))
    rows: list[tuple[str, DatasetData, list[str] | None]] = (
        [("GraspQP + MALA*, 1500 steps (power grid's units)", L["power"], objs)] if "power" in L else [])
    rows.append((run.label, L[run.name], None))
    out = head + [T.table_ablation(rows, lim, BUDGET_HANDS), "", T.failed_units(L[run.name]), ""]
    rest = GRIDS["budget"].datasets[1]
    if rest.name in L and "power" in L:
        both = DatasetData(f"{run.name} + {rest.name}", L[rest.name].path,
                           L[run.name].units + L[rest.name].units, L[rest.name].config)
        out += [f"On all 21 of the small grid's objects ({', '.join(BUDGET21_HANDS)}: `{run.name}`'s "
                f"7 objects and `{rest.name}`'s other 14), against the power grid's 1500-step units "
                "of the same 21 (Table 1's row):", "",
                T.table_ablation([("GraspQP + MALA*, 1500 steps (power grid's units)", L["power"], None),
                                  (f"{rest.label}, 21 objects", both, None)], lim, BUDGET21_HANDS), "",
                T.failed_units(L[rest.name]), ""]
    return out


def _ablation7000_part(L: dict, lim) -> list[str]:
    """Table 3b: Allegro's ablation rows at 7000 steps beside the budget grid's GraspQP + MALA*."""
    head = ["### Table 3b: Allegro's ablations at 7000 steps", "",
            "Table 3's question at the paper's budget, for the hand whose shortfall the budget closed "
            "(Table 1b): the same 7 objects and seed; the GraspQP + MALA* row is the budget grid's units.", ""]
    runs = [r for r in GRIDS["ablation7000"].datasets if r.name in L]
    if not runs or "budget_7000" not in L:
        return head + ["Not computed yet (datasets " + ", ".join(
            r.name for r in GRIDS["ablation7000"].datasets if r.name not in L) + " or budget_7000 missing).", ""]
    rows = [(GRIDS["budget"].datasets[0].label, L["budget_7000"], None)] + [(r.label, L[r.name], None) for r in runs]
    return head + [T.table_ablation(rows, lim, BUDGET21_HANDS), ""] + [T.failed_units(L[r.name]) for r in runs] + [""]


def build_section(loaded: Loaded, *, root_arg: str, img_dir: Path, img_rel: str, command: str,
                  date: str, gallery: bool = True, repo: str | Path = ".") -> str:
    """The Markdown of the section (without the markers); writes its pictures into ``img_dir``.

    Args:
        loaded: the datasets (:func:`load`).
        root_arg: the benchmark root as the user named it (in the commands shown).
        img_dir: where the PNGs are written; ``img_rel``: the same folder as the document
            links it.
        command: the command that built the section; ``date``: when.
        gallery: render the gallery (needs an offscreen OpenGL context; its absence is said
            in the section).
        repo: the repository root (the object lists' paths are relative to it).
    """
    from graspsmith.scale.benchmark import pictures as P

    img_dir.mkdir(parents=True, exist_ok=True)
    L, lim = loaded.datasets, loaded.limits
    parts = [
        "## Paper tables: the small grid (GraspQP Table 1 in MuJoCo)", "",
        f"Built by `{command}` on {date} on {machine()}, from the datasets under `{root_arg}` as they "
        "stood. Each dataset below is one resumable `rigid dataset ... --evaluate` run (Ray); every "
        "rate is `rate [95 % Wilson interval] (k/N)`, pooled over the objects of the row "
        "(N = generated grasps; failed units are not in N and are listed after each table).", "",
        "**Three readings of success.** *graspqp*: our `graspqp` protocol, all six pushes must hold. "
        "*dexgraspbench*: our re-implementation of DexGraspBench's test, all six must hold. "
        "*reference rule*: the `graspqp` protocol's trials read with the GraspQP reference's own rule: "
        "in `graspqp_isaaclab/agents/eval.py` a trial passes when any one of its x / y / z pull phases "
        "holds, and a grasp counts when at least half of its trials pass; with our one deterministic "
        "trial per direction this is **success when any of the six pushes held** (and the trial "
        "got to push). It is the most lenient and is shown so the comparison with the paper is fair, "
        "not flattering. UGR = unique successful grasps / generated grasps (docs/metrics.md); "
        "H = mean joint entropy over the sets with a success [nats]; D = mean per-grasp maximum "
        "penetration [mm].", "",
        "### Provenance", "", _provenance(loaded, root_arg, repo), "",
    ]
    if "power" in L:
        ds = L["power"]
        hands = T.hands_of(ds)
        series = {T.READING_LABELS[r]: {h: pooled([u for u in ds.units if u.hand == h], r, lim) for h in hands}
                  for r in ("graspqp", "dexgraspbench", "reference")}
        p1 = P.plot_rates(series, img_dir / "results_rigid_ugr_power.png",
                          paper={h: v[0][0] for h, v in T.PAPER_POWER.items()},
                          title="power grasps: UGR per hand and reading (whiskers: 95 % Wilson)")
        ent = {h: set_entropies([u for u in ds.units if u.hand == h], "graspqp", lim) for h in hands}
        p2 = P.plot_entropy_histograms(ent, img_dir / "results_rigid_entropy_power.png",
                                       title="power grasps: H per set (graspqp successes)")
        m = int(ds.config.get("grasps_per_object", 0))
        cap = (f"With {m} grasps per set H is at most ln {m} = {math.log(m):.2f} nats (docs/metrics.md), so "
               "H is comparable between our rows, not with the paper's H from larger sets. " if m > 1 else "")
        parts += ["### Table 1: power grasps per hand", "",
                  "Units: evaluated / failed / pending. Objects: the sets with at least one graspqp "
                  f"success of the evaluated ones (the per-object spread). {cap}The paper's columns are "
                  "the GraspQP paper's Table 1 (Isaac Lab, 12 contacts); its \"Robotiq 2F\" is the 2F-140.", "",
                  T.table_power(ds, lim), "",
                  _img(img_rel, p1), "", _img(img_rel, p2), "", T.failed_units(ds), ""]
    else:
        parts += ["### Table 1: power grasps per hand", "", "Not computed yet (dataset `power` missing).", ""]
    parts += _budget_part(L, lim, repo)
    if "types" in L:
        parts += ["### Table 2: precision and pinch", "", T.table_types(L["types"], lim), "",
                  T.failed_units(L["types"]), ""]
    else:
        parts += ["### Table 2: precision and pinch", "", "Not computed yet (dataset `types` missing).", ""]
    abl = [(r.label, L[r.name], None) for r in GRIDS["ablation"].datasets if r.name in L]
    if abl:
        objs = read_object_list(Path(repo) / (GRIDS["ablation"].datasets[0].arg("--objects") or ""))
        rows = ([("GraspQP + MALA* (power grid's units)", L["power"], objs)] if "power" in L else []) + abl
        energies = {label: {h: pooled([u for u in ds.units if u.hand == h and (o is None or u.object in o)],
                                      "graspqp", lim) for h in ABLATION_HANDS} for label, ds, o in rows}
        p3 = P.plot_rates(energies, img_dir / "results_rigid_ugr_ablation.png",
                          paper={h: T.PAPER_POWER[h][0][0] for h in ABLATION_HANDS},
                          title="ablations: UGR (graspqp) per hand and configuration, same budget")
        parts += ["### Table 3: ablations at the same budget", "", T.table_ablation(rows, lim, ABLATION_HANDS), "",
                  _img(img_rel, p3), ""]
        parts += [T.failed_units(ds) for _, ds, o in abl]
        parts += [""]
        if loaded.missing.get("ablation"):
            parts += [f"Not computed yet: {', '.join(loaded.missing['ablation'])}.", ""]
    else:
        parts += ["### Table 3: ablations at the same budget", "", "Not computed yet (datasets "
                  f"{', '.join(r.name for r in GRIDS['ablation'].datasets)} missing).", ""]
    parts += _ablation7000_part(L, lim)
    seeds = [(r.label, L[r.name]) for r in GRIDS["seeds"].datasets if r.name in L]
    if seeds:
        curves = T.seed_curves(seeds, lim)
        p4 = P.plot_seed_curves(curves, img_dir / "results_rigid_seeds.png",
                                title="unique successful grasps (graspqp) against seeds")
        parts += ["### Table 4: seed efficiency", "",
                  "Unique successful grasps (graspqp protocol) among each set's first N seeds (nested "
                  "prefixes of one 512-seed run; in brackets: per seed). The paper: about 80 from 128 "
                  "seeds with GraspQP, the baseline saturating near 60.", "",
                  T.seed_table(curves), "", _img(img_rel, p4), ""]
        parts += [T.failed_units(ds) for _, ds in seeds] + [""]
    else:
        parts += ["### Table 4: seed efficiency", "", "Not computed yet (datasets "
                  f"{', '.join(r.name for r in GRIDS['seeds'].datasets)} missing).", ""]
    parts += _cost_part(loaded, repo)
    if gallery and "power" in L:
        from graspsmith.scale.benchmark.gallery import write_gallery

        try:
            paths = write_gallery(L["power"], img_dir)
        except Exception as exc:  # no OpenGL here: say so, keep the tables
            parts += ["### Gallery", "", f"Not rendered on this machine: {type(exc).__name__}: {exc}", ""]
        else:
            parts += ["### Gallery: power grasps that held and that failed (graspqp)", "",
                      "Per hand up to 4 grasps that held all six pushes (green object) and 4 that did not "
                      "(red), one per object in turn; labels give each protocol's outcome.", ""]
            parts += [_img(img_rel, p) for p in paths] + [""]
    return "\n".join(parts).rstrip() + "\n"


def _cost_part(loaded: Loaded, repo: str | Path) -> list[str]:
    parts = ["### Table 5: cost", ""]
    if "power" in loaded.datasets:
        parts += ["Seconds are each unit's recorded compute time (synthesis + both protocols' evaluation in "
                  "its Ray task; one process per core, 2 units at a time on the 2 cores). The paper's "
                  f"{T.PAPER_SECONDS_PER_GRASP[0]} s per generated Shadow grasp is on a GPU, for its batch.", "",
                  T.table_cost(loaded.datasets["power"], loaded.limits), ""]
    parts += ["Projected cost of every grid (`--dry-run` prints the same):", "",
              projection_table(loaded.datasets.get("power"), repo), ""]
    return parts


def projection_table(power: DatasetData | None, repo: str | Path = ".") -> str:
    """Every grid's projected cost (:func:`graspsmith.scale.benchmark.cost.project`), from the
    per-grasp cost measured on the power dataset ``power`` (None: the documented fallback).
    Wall times assume one unit per core and at most one core per unit."""
    measured, steps = measured_cost(power)
    rows = []
    for g in GRIDS.values():
        for r in g.datasets:
            p = project(r, measured, steps, repo)
            rows.append([g.name, r.name, str(p.n_units), str(p.n_grasps), f"{p.core_seconds / 3600:.1f}",
                         f"{p.wall_hours(2):.1f}", f"{p.wall_hours(256):.2f}", f"{p.wall_hours(1024):.2f}",
                         p.basis])
    return T.markdown_table(["grid", "dataset", "units", "grasps", "core-hours", "wall h, 2 cores", "wall h, 256 cores",
                  "wall h, 1,024 cores", "basis"], rows)


def write_section(doc: str | os.PathLike, section: str) -> Path:
    """Put ``section`` between the markers of ``doc`` (appended with markers when absent), atomically."""
    p = Path(doc)
    text = p.read_text() if p.is_file() else ""
    block = f"{BEGIN}\n{section.rstrip()}\n{END}"
    if BEGIN in text and END in text and text.index(BEGIN) < text.index(END):
        new = text[:text.index(BEGIN)] + block + text[text.index(END) + len(END):]
    else:
        new = text.rstrip() + ("\n\n" if text else "") + block + "\n"
    atomic_write_bytes(p, new.encode())
    return p


__all__ = ["BEGIN", "END", "LOG_FILE", "Loaded", "build_section", "load", "machine", "measured_cost",
           "projection_table", "write_section"]
