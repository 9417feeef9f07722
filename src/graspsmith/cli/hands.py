"""``graspsmith hands``: list the hands (from their YAML specs), or describe built ones."""

from __future__ import annotations

import argparse
import json


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "hands",
        help="list the hand models",
        description="List every packaged hand (or the given names / hand YAML paths) from its "
        "spec: DoF, supported grasp types (the default first), contact candidates per grasp "
        "type, evaluation servo and where the model file comes from. Nothing is compiled; "
        "--load builds each model and adds what only the model knows (joints in the file, "
        "collision spheres).",
    )
    parser.add_argument("hands", nargs="*", metavar="HAND",
                        help="hand names or hand YAML paths (default: all packaged hands)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--load", action="store_true",
                        help="build each model (seconds per hand) and report it in full")
    parser.set_defaults(func=_hands)


def spec_row(spec) -> dict:
    """What a :class:`~graspsmith.hands.HandSpec` says about its hand (no model built)."""
    per_link = dict(spec.contact_links)
    return {
        "name": spec.name,
        "dof": spec.dof,
        "grasp_types": [spec.default_grasp_type]
        + [t for t in spec.supported_grasp_types if t != spec.default_grasp_type],
        "contact_candidates": {gt: sum(per_link[x] for x in links) for gt, links in spec.grasp_types},
        "contact_links": len(spec.contact_links),
        "servo": None if spec.servo is None else dict(spec.servo),
        "source": {"package": spec.model_package, "file": spec.model_relpath},
        "spec": str(spec.yaml_path),
    }


def _hands(args: argparse.Namespace) -> int:
    from graspsmith.hands.registry import hand_spec, list_hands

    specs = [hand_spec(n) for n in (args.hands or list_hands())]
    if args.load:
        from graspsmith.hands import hand_from_spec

        rows = [hand_from_spec(s).summary() for s in specs]
    else:
        rows = [spec_row(s) for s in specs]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    if args.load:
        header = ["name", "DoF", "joints in file", "candidates", "spheres", "grasp types", "source"]
        body = [[r["name"], str(r["dof"]), str(r["joints_in_file"]), str(r["contact_candidates"]),
                 str(r["spheres"]), ",".join(r["grasp_types"]),
                 f"{r['source']['package']} {r['source']['version']}" if r["source"]["package"]
                 else r["source"]["file"]] for r in rows]
    else:
        header = ["name", "DoF", "grasp types (candidates)", "servo limit", "source"]
        body = [[r["name"], "?" if r["dof"] is None else str(r["dof"]),
                 ", ".join(f"{t} ({r['contact_candidates'][t]})" for t in r["grasp_types"]),
                 "default" if r["servo"] is None else f"{r['servo'].get('force_limit', 'default')}",
                 r["source"]["package"] or r["source"]["file"]] for r in rows]
    table = [header, *body]
    widths = [max(len(row[i]) for row in table) for i in range(len(header))]
    for k, row in enumerate(table):
        print("  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip())
        if k == 0:
            print("  ".join("-" * w for w in widths))
    return 0
