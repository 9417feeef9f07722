"""``graspsmith hands``: list the available hand models (or describe given ones)."""

from __future__ import annotations

import argparse
import json


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "hands",
        help="list the hand models",
        description="Load every packaged hand (or the given names / hand YAML paths) and print "
        "its independent DoF, joints in the model file, contact candidates, collision spheres "
        "and the package the model file comes from.",
    )
    parser.add_argument("hands", nargs="*", metavar="HAND",
                        help="hand names or hand YAML paths (default: all packaged hands)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.set_defaults(func=_hands)


def _hands(args: argparse.Namespace) -> int:
    from graspsmith.hands import list_hands, load_hand

    names = args.hands or list_hands()
    rows = [load_hand(n).summary() for n in names]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    header = ["name", "DoF", "joints in file", "candidates", "spheres", "source"]
    table = [header] + [
        [r["name"], str(r["dof"]), str(r["joints_in_file"]), str(r["contact_candidates"]),
         str(r["spheres"]),
         f"{r['source']['package']} {r['source']['version']}" if r["source"]["package"]
         else r["source"]["file"]]
        for r in rows
    ]
    widths = [max(len(row[i]) for row in table) for i in range(len(header))]
    for k, row in enumerate(table):
        print("  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip())
        if k == 0:
            print("  ".join("-" * w for w in widths))
    return 0
