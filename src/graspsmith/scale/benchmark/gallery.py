"""A gallery of successful and failed grasps per hand, rendered from a dataset's evaluation.

For each hand one PNG of tiles: up to ``n_each`` grasps that held (graspqp protocol, all six
pushes) and up to ``n_each`` that did not, taken one per unit in turn over the hand's
evaluated units (so the tiles show different objects). Each tile is rendered with
:class:`graspsmith.rigid.evaluate.render.GraspRenderer` in the unit's own test scene
(the unit's hand model, the object's convex decomposition, the servo its trials used), the
object tinted green (held) or red (failed), labelled with the object, grasp id and the
outcome under every protocol (:func:`graspsmith.rigid.evaluate.report.tile_label`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from graspsmith.data.catalog import UNITS_DIR
from graspsmith.data.dataset import EVALUATIONS_DIR
from graspsmith.scale.benchmark.collect import DatasetData, UnitData


def _pick(units: list[UnitData], n_each: int, proto: str) -> list[tuple[UnitData, dict]]:
    """Up to ``n_each`` held and ``n_each`` failed rows, one per unit in turn."""
    held: list[tuple[UnitData, dict]] = []
    failed: list[tuple[UnitData, dict]] = []
    pools = [(u, [r for r in u.rows.get(proto, [])]) for u in units]
    depth = 0
    while (len(held) < n_each or len(failed) < n_each) and any(len(rs) > depth for _, rs in pools):
        for want_ok, bucket in ((True, held), (False, failed)):
            for u, rs in pools:
                if len(bucket) >= n_each:
                    break
                matching = [r for r in rs if bool(r["success"]) == want_ok]
                if len(matching) > depth:
                    bucket.append((u, matching[depth]))
        depth += 1
    return held + failed


def _unit_tiles(ds: DatasetData, unit: UnitData, rows: list[dict], protocols: list[str],
                width: int, height: int) -> list[np.ndarray]:
    from graspsmith.objects import load_object
    from graspsmith.rigid.evaluate.evaluate_cfg import ProtocolCfg, ServoCfg
    from graspsmith.rigid.evaluate.object_collision import convex_decomposition
    from graspsmith.rigid.evaluate.render import GraspRenderer, ViewCfg
    from graspsmith.rigid.evaluate.runner import grasp_inputs, load_run
    from graspsmith.rigid.evaluate.scene import build_scene
    from graspsmith.rigid.run_hand import run_hand_spec

    run = load_run(ds.path / UNITS_DIR / unit.key, unit.key)
    gs = run.grasps
    metrics = json.loads((ds.path / EVALUATIONS_DIR / unit.key / "metrics.json").read_text())
    cfg = metrics["config"]
    spec = gs.object_id if gs.object_id.startswith(("ycb:", "primitive:")) or gs.object_source is None \
        else gs.object_source
    obj = load_object(spec, scale=gs.object_scale)
    dec = convex_decomposition(obj.mesh, cfg["coacd_threshold"], cfg["convex_tolerance"])
    servo = ServoCfg(**metrics["servos"][gs.hand_name])
    scene = build_scene(run.hand_xml, gs.joint_names, dec, ProtocolCfg.graspqp(), servo)
    inputs = {g.grasp_id: (i, g) for i, g in enumerate(grasp_inputs(gs, run_hand_spec(run.path, gs.hand_name)))}
    out = []
    with GraspRenderer(scene, ViewCfg(width=width, height=height)) as r:
        for row in rows:
            i, g = inputs[int(row["grasp_id"])]
            out.append(r.render(g, success=bool(row["success"]), contact_points=gs.contact_points[i],
                                contact_normals=gs.contact_normals[i]))
    return out


def write_gallery(ds: DatasetData, out_dir: str | Path, *, prefix: str = "results_rigid_gallery_",
                  n_each: int = 4, width: int = 280, height: int = 200) -> list[Path]:
    """Write one gallery PNG per hand of ``ds`` into ``out_dir``; returns the paths.

    Raises:
        DependencyMissingError: no offscreen OpenGL context can be made.
    """
    from graspsmith.rigid.evaluate.grid import grasp_grid, write_png
    from graspsmith.rigid.evaluate.report import tile_label

    protocols = ds.protocols()
    first = protocols[0]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for hand in dict.fromkeys([*ds.config.get("hands", []), *(u.hand for u in ds.units)]):
        units = [u for u in ds.with_status("evaluated") if u.hand == hand]
        picks = _pick(units, n_each, first)
        if not picks:
            continue
        images, labels = [], []
        by_unit: dict[str, list[dict]] = {}
        for u, row in picks:
            by_unit.setdefault(u.key, []).append(row)
        rendered = {k: iter(_unit_tiles(ds, next(u for u, _ in picks if u.key == k), rows, protocols,
                                        width, height)) for k, rows in by_unit.items()}
        for u, row in picks:
            images.append(next(rendered[u.key]))
            others = {p: next((r for r in u.rows.get(p, []) if r["grasp_id"] == row["grasp_id"]), None)
                      for p in protocols}
            labels.append(f"{u.object.removeprefix('ycb:')}\n" + tile_label(int(row["grasp_id"]), others))
        path = out / f"{prefix}{hand}.png"
        write_png(path, grasp_grid(images, labels, ncols=4, label_height=46))
        written.append(path)
    return written


__all__ = ["write_gallery"]
