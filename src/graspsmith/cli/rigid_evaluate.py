"""``graspsmith rigid evaluate RUN_DIR... --out REPORT_DIR``: grasps tested in MuJoCo."""

from __future__ import annotations

import argparse
import json
import sys


def register(rsub: argparse._SubParsersAction) -> None:
    e = rsub.add_parser(
        "evaluate",
        help="test generated grasps in MuJoCo (disturbance tests, UGR/H/D, pictures)",
        description="Replay every grasp of the run directories in MuJoCo under the graspqp and "
        "dexgraspbench protocols (docs/metrics.md) and write a report: metrics.json, "
        "per_grasp.csv, pictures. Rerunning the same command resumes.",
    )
    e.add_argument("runs", nargs="+", metavar="RUN_DIR", help="finished `rigid generate` run directories")
    e.add_argument("--out", required=True, help="report directory")
    e.add_argument("--protocols", default="graspqp,dexgraspbench",
                   help="comma-separated protocols: graspqp, dexgraspbench (default both)")
    e.add_argument("--force", type=float, default=None,
                   help="graspqp protocol push [N] (default 3, GraspQP's evaluation; docs/metrics.md)")
    e.add_argument("--friction", type=float, default=None, help="override the protocols' friction")
    e.add_argument("--squeeze-scale", type=float, default=None,
                   help="multiply the stored squeeze (0: hold at the grasp; default 1)")
    e.add_argument("--actuators", default="spec", metavar="spec|model",
                   help="spec: our stated position servos per joint (the hand spec's gains and torque "
                   "limits, default); model: the hand model's own actuators as shipped (docs/metrics.md, "
                   "'Actuator sensitivity')")
    e.add_argument("--workers", default="auto", help="parallel processes, or 'auto' (one per core)")
    e.add_argument("--no-pictures", action="store_true", help="skip the rendered images")
    e.add_argument("--no-progress", action="store_true", help="no progress bar")
    e.set_defaults(func=_evaluate)


def protocols_from_args(args: argparse.Namespace):
    from graspsmith.errors import ConfigError
    from graspsmith.rigid.evaluate.evaluate_cfg import PROTOCOLS, ProtocolCfg

    names = [n.strip() for n in args.protocols.split(",") if n.strip()]
    bad = [n for n in names if n not in PROTOCOLS]
    if bad or not names:
        raise ConfigError(f"--protocols must name some of {PROTOCOLS}, got {args.protocols!r}")
    out = []
    for n in names:
        kw: dict = {}
        if args.force is not None and n == "graspqp":
            kw["force"] = args.force
        if args.friction is not None:
            kw["friction"] = args.friction
        if args.squeeze_scale is not None:
            kw["squeeze_scale"] = args.squeeze_scale
        out.append(ProtocolCfg.named(n, **kw))
    return tuple(out)


def _evaluate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from graspsmith.cli.inputs import check_out_dir, workers_arg
    from graspsmith.errors import StoreError

    for run in args.runs:  # the full checks (checksums, hand spec) follow in load_run
        if not (Path(run) / "grasps.h5").is_file():
            raise StoreError(f"{run} is not a finished run directory (no {Path(run) / 'grasps.h5'}); run "
                             "`graspsmith rigid generate ... --out DIR` to completion first")
    check_out_dir(args.out)
    workers = workers_arg(args.workers)

    from tqdm import tqdm

    from graspsmith.rigid.evaluate.evaluate_cfg import EvaluateCfg
    from graspsmith.rigid.evaluate.runner import evaluate_runs

    cfg = EvaluateCfg(protocols=protocols_from_args(args), workers=workers, actuators=args.actuators)
    bars: list = []  # made once the runs are read, so bad input prints only its error line

    def total(n: int) -> None:
        bars.append(tqdm(total=n, desc="trials", unit="grasp", disable=args.no_progress, file=sys.stderr))

    def step(n: int) -> None:
        bars[-1].update(n)

    try:
        report = evaluate_runs(args.runs, args.out, cfg, progress=step, progress_total=total)
    finally:
        for b in bars:
            b.close()
    if not args.no_pictures:
        from graspsmith.rigid.evaluate.report import write_pictures

        write_pictures(report)
    summary: dict = {"out": str(report.out_dir), "units_computed": report.units_computed,
               "units_resumed": report.units_reused, "seconds": round(report.seconds, 2)}
    for name, s in report.metrics["protocols"].items():
        o = s["overall"]
        summary[name] = {k: o.get(k) for k in ("n_grasps", "success_rate", "success_any_axis_rate",
                                               "n_unique_success", "ugr", "penetration_mm", "failure_reasons")}
        summary[name]["entropy_joint"] = o["entropy"]["joint"]
    print(json.dumps(summary, indent=2))
    return 0
