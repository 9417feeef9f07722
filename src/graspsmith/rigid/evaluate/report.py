"""Pictures and the HTML index of an evaluation report.

Written into ``REPORT/images/`` after ``metrics.json``:

* ``grid_<run>.png``: the run's grasps (at most :data:`MAX_TILES`), the object tinted by the
  first protocol's outcome, contacts and normals drawn;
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
    from graspsmith.rigid.evaluate.object_collision import convex_decomposition
    from graspsmith.rigid.evaluate.render import (
        ReportSection,
        headline_table,
        plot_energy_history,
        plot_success_per_hand,
        write_grasp_grid,
        write_index_html,
    )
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
        rows = [r for r in report.rows if r["run"] == run.key and r["protocol"] == first]
        by_id = {r["grasp_id"]: r for r in rows}
        n = min(MAX_TILES, gs.n_grasps)
        obj = load_object(_object_spec(gs), scale=gs.object_scale)
        dec = convex_decomposition(obj.mesh, cfg_doc["coacd_threshold"], cfg_doc["convex_tolerance"])
        servo = ServoCfg(**metrics["servos"][gs.hand_name])  # the servo the trials used
        scene = build_scene(run.hand_xml, gs.joint_names, dec, ProtocolCfg.graspqp(), servo)
        inputs = grasp_inputs(gs, run_hand_spec(run.path, gs.hand_name))[:n]
        success = [bool(by_id[g.grasp_id]["success"]) if g.grasp_id in by_id else None for g in inputs]
        grid = write_grasp_grid(img_dir / f"grid_{run.key}.png", scene, inputs, success=success,
                                contact_points=gs.contact_points[:n], contact_normals=gs.contact_normals[:n])
        written.append(grid)
        imgs = [str(grid.relative_to(out))]
        hist = sorted((run.path / "history").glob("batch_*.csv"))
        if hist:
            e = plot_energy_history(hist, img_dir / f"energy_{run.key}.png", title=run.key)
            written.append(e)
            imgs.append(str(e.relative_to(out)))
        ok = sum(1 for s in success[:n] if s)
        sections.append(ReportSection(
            f"{run.key}: {gs.hand_name}, {gs.grasp_type}, {gs.object_id}", tuple(imgs),
            f"first {n} of {gs.n_grasps} grasps, green = held all six pushes under the {first} "
            f"protocol ({ok} of {n} shown), red = failed; yellow dots are the stored contacts, "
            "blue arrows their object normals."))
    write_index_html(out, sections, title="graspsmith rigid evaluation")
    return written


__all__ = ["MAX_TILES", "write_pictures"]
