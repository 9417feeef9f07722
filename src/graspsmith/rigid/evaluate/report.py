"""Pictures and the HTML index of an evaluation report.

Written into ``REPORT/images/`` after ``metrics.json``:

* ``grid_<run>.png``: the run's first grasps (at most :data:`MAX_TILES`), hand and object
  framed together (never cropped), the object tinted by the first protocol's outcome, each
  tile labelled with every protocol's outcome and failure reason (:func:`tile_label`),
  contacts and normals drawn; the section's caption (:func:`grid_caption`) says how many
  grasps are shown and why not all;
* ``energy_<run>.png``: the sampler's energy statistics over steps (from the run's
  ``history/batch_*.csv``, when the run has them);
* ``success_per_hand.png``: success rate and UGR per hand and protocol;
* ``REPORT/index.html``: the headline table and every picture.
"""

from __future__ import annotations

import logging
from pathlib import Path

log = logging.getLogger(__name__)

#: Grasps drawn per run grid.
MAX_TILES = 16

#: Short words for the trial's failure reasons on a tile.
_REASON_WORD = {"ok": "held", "never in contact": "no contact", "initial penetration too deep":
                "too deep at start", "slipped": "slipped", "simulator unstable": "unstable"}


def tile_label(grasp_id: int, outcomes: dict[str, dict | None]) -> str:
    """Two-line tile label: the grasp id and the first protocol's outcome, then the others.

    Args:
        outcomes: protocol -> its per-grasp row (``success``, ``reason``, ``held``), or None
            when the grasp has no result under that protocol.
    Returns:
        e.g. ``"#3 graspqp: held 6/6\ndexgraspbench: slipped (4/6)"``.
    """
    parts = []
    for proto, row in outcomes.items():
        if row is None:
            parts.append(f"{proto}: not evaluated")
            continue
        n_held = sum(bool(h) for h in row["held"])
        if row["success"]:
            parts.append(f"{proto}: held 6/6")
        elif row["reason"] == "slipped":
            parts.append(f"{proto}: slipped ({n_held}/6 held)")
        else:
            parts.append(f"{proto}: {_REASON_WORD.get(row['reason'], row['reason'])}")
    head = f"#{grasp_id} " + (parts[0] if parts else "")
    return head if len(parts) < 2 else head + "\n" + "; ".join(parts[1:])


def grid_caption(n_shown: int, n_grasps: int, counts: dict[str, int], first: str) -> str:
    """The grid's caption: how many grasps are shown and why, what the tint means, and how
    many of the shown grasps held under each protocol."""
    if n_shown == n_grasps:
        shown = f"All {n_grasps} grasps of the run are shown."
    else:
        shown = (f"Grasps 1-{n_shown} of the run's {n_grasps} are shown (a grid draws at most "
                 f"{MAX_TILES}; per_grasp.csv has every grasp).")
    held = ", ".join(f"{c} of the {n_shown} shown held all six pushes under {p}" for p, c in counts.items())
    return (f"{shown} Object tint: the {first} outcome (green held, red failed); each tile's label "
            f"gives every protocol's outcome and failure reason. {held[0].upper() + held[1:]}. "
            "Yellow dots: the stored contacts; blue arrows: their object normals.")


def write_pictures(report) -> list[Path]:
    """Render the pictures of an :class:`~graspsmith.rigid.evaluate.runner.EvaluationReport`.

    Returns:
        The written image paths (the HTML index is written too).
    Raises:
        DependencyMissingError: no offscreen OpenGL context can be made (the message names
            the system packages).
    """
    from graspsmith.objects import load_object
    from graspsmith.rigid.evaluate.evaluate_cfg import ProtocolCfg, ServoCfg
    from graspsmith.rigid.evaluate.grid import write_grasp_grid
    from graspsmith.rigid.evaluate.html_index import ReportSection, headline_table, write_index_html
    from graspsmith.rigid.evaluate.object_collision import convex_decomposition
    from graspsmith.rigid.evaluate.plots import plot_energy_history, plot_success_per_hand
    from graspsmith.rigid.evaluate.runner import _object_spec, grasp_inputs, load_run
    from graspsmith.rigid.evaluate.scene import build_scene
    from graspsmith.rigid.run_hand import run_hand_spec

    out = Path(report.out_dir)
    img_dir = out / "images"
    img_dir.mkdir(exist_ok=True)
    metrics = report.metrics
    protocols = metrics["protocols"]
    first = next(iter(protocols))
    written: list[Path] = []
    sections = [ReportSection("Headline metrics", (), "D is the mean per-grasp maximum penetration "
                              "on the collision geometry [mm]; definitions in docs/metrics.md.",
                              headline_table(protocols))]
    p = plot_success_per_hand(protocols, img_dir / "success_per_hand.png")
    written.append(p)
    sections.append(ReportSection("Success per hand", (str(p.relative_to(out)),)))
    cfg_doc = metrics["config"]
    for run_doc in metrics["runs"]:
        run = load_run(run_doc["path"], run_doc["key"])
        gs = run.grasps
        by_proto = {p: {r["grasp_id"]: r for r in report.rows if r["run"] == run.key and r["protocol"] == p}
                    for p in protocols}
        by_id = by_proto[first]
        n = min(MAX_TILES, gs.n_grasps)
        obj = load_object(_object_spec(gs), scale=gs.object_scale)
        dec = convex_decomposition(obj.mesh, cfg_doc["coacd_threshold"], cfg_doc["convex_tolerance"])
        servo = ServoCfg(**metrics["servos"][gs.hand_name])  # the servo the trials used
        scene = build_scene(run.hand_xml, gs.joint_names, dec, ProtocolCfg.graspqp(), servo)
        inputs = grasp_inputs(gs, run_hand_spec(run.path, gs.hand_name))[:n]
        success = [bool(by_id[g.grasp_id]["success"]) if g.grasp_id in by_id else None for g in inputs]
        labels = [tile_label(g.grasp_id, {p: by_proto[p].get(g.grasp_id) for p in protocols}) for g in inputs]
        grid = write_grasp_grid(img_dir / f"grid_{run.key}.png", scene, inputs, success=success,
                                contact_points=gs.contact_points[:n], contact_normals=gs.contact_normals[:n],
                                labels=labels, label_height=30)
        written.append(grid)
        imgs = [str(grid.relative_to(out))]
        hist = sorted((run.path / "history").glob("batch_*.csv"))
        if hist:
            e = plot_energy_history(hist, img_dir / f"energy_{run.key}.png", title=run.key)
            written.append(e)
            imgs.append(str(e.relative_to(out)))
        counts = {p: sum(1 for g in inputs if by_proto[p].get(g.grasp_id, {}).get("success")) for p in protocols}
        sections.append(ReportSection(
            f"{run.key}: {gs.hand_name}, {gs.grasp_type}, {gs.object_id}", tuple(imgs),
            grid_caption(n, gs.n_grasps, counts, first)))
    write_index_html(out, sections, title="graspsmith rigid evaluation")
    return written


__all__ = ["MAX_TILES", "grid_caption", "tile_label", "write_pictures"]
