"""Run the paper-table grids through `graspsmith rigid dataset --evaluate` and write the tables
into docs/results_rigid.md (between the paper_tables markers).

    python3 benchmarks/paper_tables.py --grids power --root /work/grid          # compute, then tables
    python3 benchmarks/paper_tables.py --root /work/grid --tables-only          # tables from disk
    python3 benchmarks/paper_tables.py --grids all --root /work/grid --dry-run  # commands + cost

Grids (graspsmith.scale.benchmark.grids): power, types, ablation, seeds, paper (never run:
its projected cost only). Each dataset is resumable: rerun the same command to continue.
Run from the repository root (the object lists are benchmarks/grids/*.txt).
"""

from __future__ import annotations

import argparse
import datetime as dt
import shlex
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    from graspsmith.errors import GraspsmithError
    from graspsmith.scale.benchmark.document import build_section, load, write_section
    from graspsmith.scale.benchmark.grids import select_grids
    from graspsmith.scale.benchmark.run import dry_run, run_grids

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grids", default="power", help="comma-separated: power,types,ablation,seeds,paper or all")
    ap.add_argument("--root", required=True, help="the directory holding one dataset per grid dataset")
    ap.add_argument("--ray-address", default=None, help="passed to `rigid dataset --ray-address`")
    ap.add_argument("--dry-run", action="store_true", help="print the commands and projected cost only")
    ap.add_argument("--tables-only", action="store_true", help="build the tables from disk, compute nothing")
    ap.add_argument("--doc", default=str(REPO / "docs" / "results_rigid.md"), help="the Markdown file to write")
    ap.add_argument("--img-dir", default=str(REPO / "docs" / "img"), help="where the PNGs go")
    ap.add_argument("--no-gallery", action="store_true", help="skip the rendered gallery (needs OpenGL)")
    ap.add_argument("--print", dest="print_only", action="store_true",
                    help="print the section instead of writing it into --doc")
    args = ap.parse_args(argv)
    try:
        grids = select_grids(args.grids)
        if args.dry_run:
            dry_run(grids, args.root, args.ray_address, repo=REPO)
            return 0
        rc = 0
        if not args.tables_only:
            rc = max((o.returncode for o in run_grids(grids, args.root, cwd=REPO, ray_address=args.ray_address)),
                     default=0)
        loaded = load(args.root)
        for grid, names in loaded.missing.items():
            print(f"# grid {grid}: not computed yet ({', '.join(names)} missing under {args.root}); skipped",
                  file=sys.stderr)
        doc, img = Path(args.doc), Path(args.img_dir)
        rel = img.resolve().relative_to(doc.resolve().parent) if img.resolve().is_relative_to(doc.resolve().parent) else img
        command = "python3 benchmarks/paper_tables.py " + " ".join(shlex.quote(a) for a in (argv or sys.argv[1:]))
        section = build_section(loaded, root_arg=args.root, img_dir=img, img_rel=str(rel), command=command,
                                date=dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                                gallery=not args.no_gallery, repo=REPO)
        if args.print_only:
            print(section)
        else:
            print(f"wrote {write_section(doc, section)}")
        return 1 if rc else 0
    except GraspsmithError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
