"""The paper tables (graspsmith.scale.benchmark, benchmarks/paper_tables.py) on a real dataset:
numbers against per_grasp.csv computed by hand, the reference rule, Wilson intervals, missing
grids, the dry run's exact command, the cost projection, the pictures and the gallery."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest

from graspsmith.errors import ConfigError, ShapeError
from graspsmith.rigid.evaluate.metrics_summary import reference_rule_success
from graspsmith.stats import format_rate, wilson_interval

REPO = Path(__file__).resolve().parents[2]
DIRS = ("+x", "-x", "+y", "-y", "+z", "-z")

#: The power grid's command as the coordinator runs it (with ROOT for its --out; 8 grasps per
#: object since 03:34 UTC, when the 16-grasp run was stopped for time).
POWER_COMMAND = ("python3 -m graspsmith rigid dataset --objects benchmarks/grids/small_objects.txt --hands "
                 "allegro,shadow,ability,robotiq_2f140,robotiq_3f,leap,robotiq_2f85 --grasp-types power "
                 "--grasps-per-object 8 --grasps-per-unit 8 --batch-size 8 --steps 1500 --seed 0 --evaluate "
                 "--protocols graspqp,dexgraspbench --out ROOT/power")


# ------------------------------------------------------------------ the reference rule


def test_reference_rule_on_an_analytic_case():
    held = np.array([[1, 1, 1, 1, 1, 1],   # all held: success under every rule
                     [0, 0, 0, 0, 1, 0],   # one push held: the reference's rule only
                     [1, 0, 1, 0, 1, 0],   # one of each axis pair: any-axis and reference
                     [0, 0, 0, 0, 0, 0],   # nothing held
                     [1, 1, 0, 0, 0, 0],   # held before the simulator diverged: not a tested trial
                     [0, 0, 0, 0, 0, 0]], dtype=bool)
    reason = ["ok", "slipped", "slipped", "slipped", "simulator unstable", "initial penetration too deep"]
    ref = reference_rule_success(held, reason)
    np.testing.assert_array_equal(ref, [True, True, True, False, False, False])
    strict = held.all(axis=1) & np.array([r in ("ok", "slipped") for r in reason])
    assert (strict <= ref).all()
    with pytest.raises(ShapeError, match=r"\(N, 6\)"):
        reference_rule_success(held[:, :5], reason)
    with pytest.raises(ShapeError, match="reason"):
        reference_rule_success(held, reason[:2])


# ------------------------------------------------------------------ numbers against per_grasp.csv


def _csv_rows(root: Path) -> list[dict]:
    rows = []
    for f in sorted((root / "power" / "evaluations").glob("*/per_grasp.csv")):
        with open(f, newline="") as fh:
            rows += list(csv.DictReader(fh))
    return rows


def _metrics(root: Path) -> dict[str, dict]:
    """hand -> its unit's metrics.json (one unit per hand here)."""
    out = {}
    for f in sorted((root / "power" / "evaluations").glob("*/metrics.json")):
        m = json.loads(f.read_text())
        out[m["runs"][0]["hand"]] = m
    return out


@pytest.mark.slow  # the 2-unit dataset: ~1-8 min on 2 shared cores, once per session
def test_table_one_matches_per_grasp_csv(bench_root):
    from graspsmith.scale.benchmark.document import load
    from graspsmith.scale.benchmark.tables import table_power

    loaded = load(bench_root)
    assert set(loaded.datasets) == {"power"}
    table = table_power(loaded.datasets["power"], loaded.limits)
    lines = {line.split(" | ")[0].strip("| "): line for line in table.splitlines()[2:]}
    csv_rows = _csv_rows(bench_root)
    metrics = _metrics(bench_root)
    assert len(csv_rows) == 2 * 2 * 4  # 2 hands x 2 protocols x 4 grasps
    for hand in ("robotiq_2f85", "allegro"):
        mine = [r for r in csv_rows if r["hand"] == hand]
        g = [r for r in mine if r["protocol"] == "graspqp"]
        d = [r for r in mine if r["protocol"] == "dexgraspbench"]
        assert len(g) == len(d) == 4
        k_g = sum(int(r["success"]) for r in g)
        k_d = sum(int(r["success"]) for r in d)
        k_ref = sum(any(int(r[f"held_{x}"]) for x in DIRS) and r["reason"] in ("ok", "slipped") for r in g)
        u_g = metrics[hand]["protocols"]["graspqp"]["overall"]["n_unique_success"]
        u_d = metrics[hand]["protocols"]["dexgraspbench"]["overall"]["n_unique_success"]
        cells = [c.strip() for c in lines[hand].strip("|").split("|")]
        assert cells[1] == "1 / 0 / 0" and cells[2] == "4"
        assert cells[3] == f"{int(k_g > 0)} / 1"
        assert cells[4:8] == [format_rate(k_g, 4), format_rate(u_g, 4), format_rate(k_d, 4), format_rate(u_d, 4)]
        assert cells[8] == format_rate(k_ref, 4) and k_ref >= k_g
        d_mm = float(np.mean([float(r["max_penetration_mm"]) for r in g]))
        assert float(cells[11]) == pytest.approx(d_mm, abs=0.006)  # the table rounds to 0.01 mm
        h = metrics[hand]["protocols"]["graspqp"]["overall"]["entropy"]["joint"]
        assert cells[10] == ("—" if h is None else f"{h:.2f}")
    pooled_cells = [c.strip() for c in lines["**all hands pooled**"].strip("|").split("|")]
    k_all = sum(int(r["success"]) for r in csv_rows if r["protocol"] == "graspqp")
    assert pooled_cells[2] == "8" and pooled_cells[4] == format_rate(k_all, 8)
    assert lines["allegro"].rstrip(" |").endswith("0.76 / 3.6 | 0.66 / 3.5")  # the paper's values


@pytest.mark.slow  # the 2-unit dataset: ~1-8 min on 2 shared cores, once per session
def test_every_rate_carries_its_wilson_interval(bench_root):
    from graspsmith.scale.benchmark.document import load
    from graspsmith.scale.benchmark.tables import table_power

    loaded = load(bench_root)
    table = table_power(loaded.datasets["power"], loaded.limits)
    rates = re.findall(r"(\d\.\d\d) \[(\d\.\d\d), (\d\.\d\d)\] \((\d+)/(\d+)\)", table)
    assert len(rates) >= 4 * 6  # 2 hands + 2 pooled rows, 6 rates each
    for p, lo, hi, k, n in rates:
        wl, wh = wilson_interval(int(k), int(n))
        assert (float(p), float(lo), float(hi)) == (round(int(k) / int(n), 2), round(wl, 2), round(wh, 2))


@pytest.mark.slow  # the 2-unit dataset: ~1-8 min on 2 shared cores, once per session
def test_seed_prefixes_are_runs_of_the_first_seeds(bench_root):
    """A unit split into two seed chunks: the prefix of all its grasps gives the unit's own
    unique count (metrics.json), the prefix of the first chunk that of its first 2 grasps."""
    import dataclasses

    from graspsmith.scale.benchmark.document import load
    from graspsmith.scale.benchmark.pool import reading_rows, seed_curve, summarize_rows

    loaded = load(bench_root)
    unit = next(u for u in loaded.datasets["power"].units if u.hand == "allegro")
    halves = [dataclasses.replace(unit, chunk=c, rows={p: rows[2 * c:2 * c + 2] for p, rows in unit.rows.items()})
              for c in (1, 0)]  # given out of order: chunks are sorted
    curve = seed_curve(halves, (2, 4, 8), loaded.limits)
    (by_n,) = curve.values()
    n_unique = _metrics(bench_root)["allegro"]["protocols"]["graspqp"]["overall"]["n_unique_success"]
    first2 = summarize_rows(reading_rows([unit], "graspqp")[:2], loaded.limits).n_unique
    assert by_n == {2: first2, 4: n_unique, 8: None}
    pending = dataclasses.replace(halves[1], status="pending", rows={})  # chunk 0 not evaluated
    assert next(iter(seed_curve([halves[0], pending], (2,), loaded.limits).values())) == {2: None}


# ------------------------------------------------------------------ the document, missing grids


@pytest.mark.slow  # the 2-unit dataset: ~1-8 min on 2 shared cores, once per session
def test_section_reports_missing_grids_and_replaces_its_markers(bench_root, tmp_path):
    from graspsmith.scale.benchmark.document import BEGIN, END, build_section, load, write_section

    loaded = load(bench_root)
    assert loaded.missing == {"types": ["types"], "ablation": ["ablation_mala", "ablation_dexgraspnet", "ablation_tdg"],
                              "budget": ["budget_7000", "budget_7000_rest"], "ablation7000": ["ablation7000_mala", "ablation7000_dexgraspnet"], "seeds": ["seeds_graspqp", "seeds_dexgraspnet"]}
    img = tmp_path / "img"
    text = build_section(loaded, root_arg="ROOT", img_dir=img, img_rel="img", command="test", date="today",
                         gallery=False)
    assert "Not computed yet (dataset `types` missing)" in text
    assert "Not computed yet (dataset `budget_7000` missing)" in text
    assert "ablation_mala, ablation_dexgraspnet, ablation_tdg missing" in text
    assert "| types | types | `python3 -m graspsmith rigid dataset" in text and "| not computed |" in text
    assert "any of the six pushes held" in text and "Failed units of `power`: none." in text
    for name in ("results_rigid_ugr_power.png", "results_rigid_entropy_power.png"):
        assert f"](img/{name})" in text
        assert 0 < (img / name).stat().st_size < 300_000
    doc = tmp_path / "results.md"
    doc.write_text(f"# Results\n\nbefore\n\n{BEGIN}\nold\n{END}\n\nafter\n")
    write_section(doc, text)
    write_section(doc, text)  # idempotent: one section, the rest kept
    out = doc.read_text()
    assert out.count(BEGIN) == out.count(END) == 1 and "\nold\n" not in out
    assert out.startswith("# Results\n\nbefore\n\n") and out.endswith("\n\nafter\n")


@pytest.mark.slow  # the 2-unit dataset: ~1-8 min on 2 shared cores, once per session
def test_a_dataset_made_by_another_command_is_flagged(bench_root):
    from graspsmith.scale.benchmark.document import build_section, load
    from graspsmith.scale.benchmark.grids import GRIDS, config_differences

    loaded = load(bench_root)
    diff = config_differences(GRIDS["power"].datasets[0], loaded.datasets["power"].config, REPO)
    assert "grasps_per_object: 4 (command: 8)" in diff and "n_steps: 20 (command: 1500)" in diff
    assert any(d.startswith("objects: ['primitive:box']") for d in diff)
    assert not [d for d in diff if d.startswith(("protocols", "energy", "seed", "adaptive"))]
    text = build_section(loaded, root_arg="ROOT", img_dir=bench_root.parent / "img_flag", img_rel="img",
                         command="test", date="today", gallery=False, repo=REPO)
    assert "**`power` on disk was not made by the command above**" in text


@pytest.mark.slow  # the 2-unit dataset: ~1-8 min on 2 shared cores, once per session
def test_failed_units_are_counted_and_listed(bench_root):
    import dataclasses

    from graspsmith.scale.benchmark.document import load
    from graspsmith.scale.benchmark.tables import failed_units, table_power

    loaded = load(bench_root)
    ds = loaded.datasets["power"]
    units = tuple(dataclasses.replace(u, status="failed", rows={}, error="ConfigError: object too small for hand")
                  if u.hand == "robotiq_2f85" else u for u in ds.units)
    bad = dataclasses.replace(ds, units=units)
    assert "| robotiq_2f85 | 0 / 1 / 0 | 0 |" in table_power(bad, loaded.limits)
    listed = failed_units(bad)
    assert "(1 of 2)" in listed and "`primitive:box`, robotiq_2f85, power: ConfigError: object too small" in listed


@pytest.mark.slow  # the 2-unit dataset: ~1-8 min on 2 shared cores, once per session
def test_every_table_builds_from_datasets_on_disk(bench_root, tmp_path):
    """The real dataset standing in for every grid's datasets: Tables 2-4 and their pictures."""
    import dataclasses

    from graspsmith.scale.benchmark.document import build_section, load
    from graspsmith.scale.benchmark.grids import GRIDS

    loaded = load(bench_root)
    ds = loaded.datasets["power"]
    for g in ("types", "ablation", "budget", "ablation7000", "seeds"):
        for r in GRIDS[g].datasets:
            loaded.datasets[r.name] = dataclasses.replace(ds, name=r.name)
    loaded.missing.clear()
    text = build_section(loaded, root_arg="ROOT", img_dir=tmp_path, img_rel="img", command="test",
                         date="today", gallery=False, repo=REPO)
    assert "Not computed yet" not in text
    t1b = text.split("### Table 1b")[1].split("### Table 2")[0]
    assert "| GraspQP + MALA*, 1500 steps (power grid's units) | allegro | 0 / 0 / 0 | 0 |" in t1b  # not its objects
    assert "| GraspQP + MALA*, 7000 steps | allegro | 1 / 0 / 0 | 4 |" in t1b
    # the 21-object row pools budget_7000 and budget_7000_rest (here each the same 1 unit)
    assert "| GraspQP + MALA*, 7000 steps, 21 objects | allegro | 2 / 0 / 0 | 8 |" in t1b
    t3b = text.split("### Table 3b")[1].split("### Table 4")[0]
    for label in ("GraspQP + MALA*, 7000 steps", "GraspQP + MALA, 7000 steps", "DexGraspNet + MALA*, 7000 steps"):
        assert f"| {label} | allegro | 1 / 0 / 0 | 4 |" in t3b
    t2 = text.split("### Table 2")[1].split("### Table 3")[0]
    assert "| power | allegro | 1 / 0 / 0 | 4 |" in t2 and "| power | **all hands pooled** |" in t2
    t3 = text.split("### Table 3:")[1].split("### Table 3b")[0]
    for label in ("GraspQP + MALA", "DexGraspNet + MALA*", "TDG + MALA*"):
        assert f"| {label} | allegro | 1 / 0 / 0 | 4 |" in t3
    assert "GraspQP + MALA* (power grid's units) | allegro | 0 / 0 / 0 | 0 |" in t3  # not its objects
    t4 = text.split("### Table 4")[1].split("### Table 5")[0]
    assert "| GraspQP | primitive:box | allegro |" in t4 and "| — | — | — | — | — |" in t4  # 4 < 32 seeds
    for name in ("results_rigid_ugr_ablation.png", "results_rigid_seeds.png"):
        assert 0 < (tmp_path / name).stat().st_size < 300_000


# ------------------------------------------------------------------ the script


@pytest.mark.slow  # the 2-unit dataset: ~1-8 min on 2 shared cores, once per session
def test_runner_resumes_a_computed_grid_and_logs_it(bench_root, tiny_args):
    """``run_grids`` runs the dataset's command as a subprocess: on a computed dataset it
    computes nothing (no Ray started), exits 0 and records its wall time in the log."""
    from graspsmith.scale.benchmark.document import read_log
    from graspsmith.scale.benchmark.grids import DatasetRun, Grid
    from graspsmith.scale.benchmark.run import run_grids

    before = {p: p.stat().st_mtime_ns for p in (bench_root / "power").rglob("*.json")}
    grid = Grid("tiny", "the test dataset", (DatasetRun("power", "tiny", tuple(tiny_args(bench_root.parent / "objects.txt"))),))
    (out,) = run_grids([grid], str(bench_root), cwd=REPO)
    assert out.returncode == 0 and out.wall_s > 0
    log = read_log(bench_root)
    assert log["power"]["returncode"] == 0 and log["power"]["invocations"] == 1
    assert log["power"]["wall_s"] == pytest.approx(out.wall_s)
    assert {p: p.stat().st_mtime_ns for p in (bench_root / "power").rglob("*.json")} == before
    (bench_root / "benchmark_log.json").unlink()  # the other tests read the dataset as computed


def test_dry_run_prints_the_power_command_exactly(paper_tables, capsys):
    assert paper_tables.main(["--grids", "power,paper", "--root", "ROOT", "--dry-run"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert POWER_COMMAND in out
    assert any(line.startswith("| paper | paper | 1302 | 41664 |") for line in out)  # projected, never run


@pytest.mark.slow  # the 2-unit dataset: ~1-8 min on 2 shared cores, once per session
def test_tables_only_writes_the_doc(paper_tables, bench_root, tmp_path, capsys):
    doc = tmp_path / "docs" / "results_rigid.md"
    doc.parent.mkdir()
    doc.write_text("# Rigid\n")
    assert paper_tables.main(["--root", str(bench_root), "--tables-only", "--doc", str(doc),
                              "--img-dir", str(tmp_path / "docs" / "img"), "--no-gallery"]) == 0
    text = doc.read_text()
    assert "### Table 1: power grasps per hand" in text and "](img/results_rigid_ugr_power.png)" in text
    assert "grid types: not computed yet" in capsys.readouterr().err


def test_unknown_grid_is_one_line(paper_tables, capsys):
    assert paper_tables.main(["--grids", "power,nope", "--root", "ROOT", "--dry-run"]) == 2
    assert "--grids must name some of" in capsys.readouterr().err
    from graspsmith.scale.benchmark.grids import select_grids

    with pytest.raises(ConfigError, match="once each"):
        select_grids("power,power")


# ------------------------------------------------------------------ grids, cost


def test_the_doc_has_one_marked_section():
    from graspsmith.scale.benchmark.document import BEGIN, END

    text = (REPO / "docs" / "results_rigid.md").read_text()
    assert text.count(BEGIN) == text.count(END) == 1 and text.index(BEGIN) < text.index(END)


def test_object_lists_follow_the_stated_rule():
    from graspsmith.scale.benchmark.grids import GRIDS, read_object_list

    g = REPO / "benchmarks" / "grids"
    paper = read_object_list(g / "paper_objects.txt")
    small = read_object_list(g / "small_objects.txt")
    assert len(paper) == 62 and small == paper[0::3] and len(small) == 21
    assert read_object_list(g / "small7_objects.txt") == small[0::3]
    assert read_object_list(g / "seeds_objects.txt") == small[0::7]
    assert read_object_list(g / "small_rest_objects.txt") == [o for i, o in enumerate(small) if i % 3]
    assert "ycb:006_mustard_bottle" not in small  # the object the physics was tuned on
    for grid in GRIDS.values():
        for run in grid.datasets:
            assert (REPO / (run.arg("--objects") or "")).is_file()


def test_every_grid_hand_supports_its_grasp_types():
    from graspsmith.hands.registry import hand_spec
    from graspsmith.scale.benchmark.grids import GRIDS, POWER_HANDS, TYPES_HANDS

    both = [h for h in POWER_HANDS if all(gt in hand_spec(h).supported_grasp_types for gt in ("precision", "pinch"))]
    assert sorted(TYPES_HANDS) == sorted(both)  # the types grid: every hand whose spec lists them

    for grid in GRIDS.values():
        for run in grid.datasets:
            for hand in (run.arg("--hands") or "").split(","):
                for gt in (run.arg("--grasp-types") or "").split(","):
                    hand_spec(hand).check_grasp_type(gt)


def test_cost_projection_arithmetic():
    from graspsmith.scale.benchmark.cost import (
        FALLBACK_SECONDS_PER_GRASP,
        RAY_SECONDS_PER_UNIT,
        project,
    )
    from graspsmith.scale.benchmark.grids import GRIDS

    power = GRIDS["power"].datasets[0]
    measured = {h: float(i + 1) for i, h in enumerate(("allegro", "shadow", "ability", "robotiq_2f140",
                                                         "robotiq_3f", "leap", "robotiq_2f85"))}
    p = project(power, measured, 1500, REPO)
    assert (p.n_units, p.n_grasps) == (147, 147 * 8)
    assert p.core_seconds == pytest.approx(21 * 8 * sum(measured.values()))
    assert p.wall_hours(2) == pytest.approx(p.core_seconds / 2 / 3600)
    assert p.wall_hours(10_000) == pytest.approx(p.core_seconds / 147 / 3600)  # at most one core per unit
    paper = project(GRIDS["paper"].datasets[0], {"shadow": 2.0}, 1500, REPO)  # one hand measured: the mean for all
    assert (paper.n_units, paper.n_grasps) == (62 * 7 * 3, 62 * 7 * 3 * 32)
    assert paper.core_seconds == pytest.approx(62 * 7 * 3 * 32 * 2.0 * 7300 / 1800)
    fallback = project(power, {}, None, REPO)
    assert fallback.core_seconds == pytest.approx(147 * 8 * FALLBACK_SECONDS_PER_GRASP * 1800 / 7300
                                                  + 147 * RAY_SECONDS_PER_UNIT)


# ------------------------------------------------------------------ the gallery


@pytest.mark.slow  # the 2-unit dataset: ~1-8 min on 2 shared cores, once per session
def test_gallery_renders_held_and_failed_tiles_per_hand(bench_root, tmp_path):
    from graspsmith.errors import DependencyMissingError
    from graspsmith.scale.benchmark.document import load
    from graspsmith.scale.benchmark.gallery import write_gallery

    ds = load(bench_root).datasets["power"]
    try:
        paths = write_gallery(ds, tmp_path, n_each=1, width=96, height=72)
    except DependencyMissingError as exc:
        pytest.skip(f"no offscreen OpenGL here: {exc}")
    assert [p.name for p in paths] == ["results_rigid_gallery_robotiq_2f85.png", "results_rigid_gallery_allegro.png"]
    from PIL import Image

    for p, hand in zip(paths, ("robotiq_2f85", "allegro"), strict=True):
        rows = next(u for u in ds.units if u.hand == hand).rows["graspqp"]
        n_tiles = int(any(r["success"] for r in rows)) + int(not all(r["success"] for r in rows))
        w, h = Image.open(p).size
        assert w == 4 * (96 + 4) and h == 72 + 46 + 4  # one row of 4 columns
        assert n_tiles >= 1 and p.stat().st_size < 300_000
