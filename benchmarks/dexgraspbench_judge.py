"""An outside judge: DexGraspBench's own evaluator on graspsmith run directories.

For every run directory: export its grasps and object to DexGraspBench's input format
(``graspsmith.data.export.dexgraspbench``: joints mapped by name, root frames composed
through the palm, checked by forward kinematics), run the external evaluator **unmodified,
in its own environment** by subprocess (``python src/main.py task=eval ...`` in its
checkout, with only command-line overrides of where to write and how many workers), and
collect its verdicts: success (its six pushes) and hand-object penetration (``ho_pene``,
MuJoCo contact depth at the grasp). Where ``rigid evaluate`` reports are given (same
order as the runs), ours are printed beside it, per grasp agreement included.

Nothing of DexGraspBench is vendored: pass its checkout (with ``third_party/
mujoco_menagerie`` populated) and the Python of its environment.

    python benchmarks/dexgraspbench_judge.py --checkout /work/judge_ext/DexGraspBench \\
        --python /work/judge_ext/venv/bin/python --work /work/judge_ext/dgb \\
        --runs /work/judge_ext/runs/allegro --ours /work/judge_ext/runs/allegro_eval
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

EXP_NAME = "graspsmith"


def _run_external(python: str, checkout: Path, work: Path, hand: str, workers: int, log: Path) -> float:
    cmd = [python, "src/main.py", "task=eval", f"exp_name={EXP_NAME}", f"hand={hand}",
           f"save_root={work}", f"n_worker={workers}"]
    t0 = time.perf_counter()
    with open(log, "w") as fh:
        fh.write(" ".join(cmd) + f"\n# cwd {checkout}\n")
        fh.flush()
        rc = subprocess.run(cmd, cwd=checkout, stdout=fh, stderr=subprocess.STDOUT).returncode
    if rc != 0:
        sys.exit(f"DexGraspBench's evaluator failed (exit {rc}); see {log}")
    return time.perf_counter() - t0


def _collect_external(save_dir: Path) -> dict[int, dict]:
    """grasp id -> its evaluation record (succ_flag, ho_pene, self_pene, delta_pos, ...)."""
    out = {}
    for p in sorted((save_dir / "evaluation").rglob("*.npy")):
        d = np.load(p, allow_pickle=True).item()
        out[int(p.stem)] = {"success": bool(d["succ_flag"]), "ho_pene_mm": 1e3 * float(d["ho_pene"]),
                            "self_pene_mm": 1e3 * float(d["self_pene"]), "contact_num": int(d["contact_num"]),
                            # its pregrasp filter (> 1 cm sunk in) returns delta_pos = 100
                            "filtered_at_pregrasp": float(d["delta_pos"]) >= 100.0,
                            "delta_pos_mm": 1e3 * float(d["delta_pos"]), "delta_angle_deg": float(d["delta_angle"])}
    return out


def _collect_ours(eval_dir: Path) -> dict[str, dict[int, dict]]:
    """protocol -> grasp id -> our per-grasp row (success, max_penetration_mm)."""
    out: dict[str, dict[int, dict]] = {}
    with open(eval_dir / "per_grasp.csv") as fh:
        for row in csv.DictReader(fh):
            out.setdefault(row["protocol"], {})[int(row["grasp_id"])] = {
                "success": row["success"] == "1", "success_any_axis": row["success_any_axis"] == "1",
                "reason": row["reason"], "max_penetration_mm": float(row["max_penetration_mm"])}
    return out


def _versions(python: str, checkout: Path) -> dict:
    probe = "import mujoco, numpy, sys; print(mujoco.__version__, numpy.__version__, sys.version.split()[0])"
    mj, npv, py = subprocess.run([python, "-c", probe], capture_output=True, text=True, check=True).stdout.split()
    commit_file = checkout / "COMMIT"
    commit = commit_file.read_text().strip() if commit_file.exists() else None
    if commit is None:
        r = subprocess.run(["git", "-C", str(checkout), "rev-parse", "HEAD"], capture_output=True, text=True)
        commit = r.stdout.strip() or "unknown"
    return {"commit": commit, "mujoco": mj, "numpy": npv, "python": py}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkout", required=True, type=Path, help="DexGraspBench checkout (not vendored)")
    ap.add_argument("--python", required=True, help="the Python of its environment (e.g. VENV/bin/python)")
    ap.add_argument("--work", required=True, type=Path, help="where exports and its outputs go")
    ap.add_argument("--runs", nargs="+", required=True, type=Path, help="rigid generate run directories")
    ap.add_argument("--ours", nargs="*", default=[], type=Path,
                    help="rigid evaluate report dirs, one per run, same order ('-': none for that run)")
    ap.add_argument("--workers", type=int, default=1, help="its n_worker")
    args = ap.parse_args()
    if args.ours and len(args.ours) != len(args.runs):
        sys.exit(f"--ours needs one report per run: {len(args.ours)} reports for {len(args.runs)} runs")

    from graspsmith.data.export.dexgraspbench import export_run
    from graspsmith.rigid.evaluate.evaluate_cfg import EvaluateCfg
    from graspsmith.rigid.evaluate.object_collision import convex_decomposition
    from graspsmith.stats import format_rate

    cfg = EvaluateCfg()  # the object's convex pieces exactly as `rigid evaluate` collides with them

    def decompose(mesh):
        dec = convex_decomposition(mesh, cfg.coacd_threshold, cfg.convex_tolerance)
        return dec.pieces, dec.summary()

    checkout, work = args.checkout.resolve(), args.work.resolve()
    work.mkdir(parents=True, exist_ok=True)
    versions = _versions(args.python, checkout)
    results = []
    for k, run in enumerate(args.runs):
        t0 = time.perf_counter()
        from graspsmith.data.grasp_io import read_grasp_set

        hand = read_grasp_set(run / "grasps.h5").hand_name
        save_dir = work / f"{EXP_NAME}_{hand}"
        if save_dir.exists():  # a fresh judgement every time (its own resume would keep stale verdicts)
            shutil.rmtree(save_dir)
        exp = export_run(run, checkout, save_dir / "graspdata", work / "objects", decompose)
        t_export = time.perf_counter() - t0
        secs = _run_external(args.python, checkout, work, exp.hand, args.workers, work / f"{hand}_eval.log")
        ext = _collect_external(save_dir)
        n_exp = len(exp.grasp_files)
        n_ok = sum(r["success"] for r in ext.values())
        pene = np.array([r["ho_pene_mm"] for r in ext.values()])
        res = {"run": str(run), "hand": hand, "n_exported": n_exp, "n_evaluated": len(ext),
               "external": {"success": n_ok, "rate": format_rate(n_ok, len(ext)) if ext else None,
                            "ho_pene_mm_mean": float(pene.mean()) if ext else None,
                            "ho_pene_mm_median": float(np.median(pene)) if ext else None,
                            "ho_pene_mm_max": float(pene.max()) if ext else None,
                            "self_pene_mm_mean": float(np.mean([r["self_pene_mm"] for r in ext.values()])) if ext else None,
                            "filtered_at_pregrasp": sum(r["filtered_at_pregrasp"] for r in ext.values())},
               "export": exp.summary, "seconds": {"export": t_export, "external_eval": secs}, "per_grasp": ext}
        if args.ours and str(args.ours[k]) != "-":
            ours = _collect_ours(args.ours[k])
            res["ours"] = {}
            for proto, rows in ours.items():
                ids = sorted(set(rows) & set(ext))
                n_s = sum(rows[i]["success"] for i in ids)
                agree = sum(rows[i]["success"] == ext[i]["success"] for i in ids)
                res["ours"][proto] = {
                    "n_success": n_s, "n": len(ids), "n_agree": agree,
                    "rate": format_rate(n_s, len(ids)) if ids else None,
                    "any_axis_rate": format_rate(sum(rows[i]["success_any_axis"] for i in ids), len(ids)) if ids else None,
                    "D_mm_mean": float(np.mean([rows[i]["max_penetration_mm"] for i in ids])) if ids else None,
                    "agree_with_external": f"{agree}/{len(ids)}",
                    "ours_only": sorted(i for i in ids if rows[i]["success"] and not ext[i]["success"]),
                    "external_only": sorted(i for i in ids if ext[i]["success"] and not rows[i]["success"])}
        results.append(res)
        print(json.dumps({k2: v for k2, v in res.items() if k2 != "per_grasp"}, indent=1), flush=True)
    doc = {"versions": versions, "command": " ".join(sys.argv), "date_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "results": results}
    out = work / f"judge_{'_'.join(dict.fromkeys(r['hand'] for r in results))}.json"
    out.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    print(f"\nDexGraspBench {versions['commit'][:12]}, MuJoCo {versions['mujoco']} (its env), "
          f"written {out}\n")
    print("| hand | N | DexGraspBench success | its penetration mean / max [mm] | FK residual max [mm] |"
          " ours graspqp | ours dexgraspbench | our D mean [mm] | agree (ours dgb vs its) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in results:
        e, o = r["external"], r.get("ours", {})
        g, d = o.get("graspqp", {}), o.get("dexgraspbench", {})
        print(f"| {r['hand']} | {r['n_evaluated']} | {e['rate']} | {e['ho_pene_mm_mean']:.2f} / {e['ho_pene_mm_max']:.2f} | "
              f"{r['export']['fk_residual_mm']['max']:.2g} | {g.get('rate', '-')} | {d.get('rate', '-')} | "
              f"{d.get('D_mm_mean', float('nan')):.2f} | {d.get('agree_with_external', '-')} |")
    _pooled(results, format_rate)


def _pooled(results: list[dict], format_rate) -> None:
    """Per hand, over all its runs (objects): the judge's and our verdicts on the same grasps."""
    hands = list(dict.fromkeys(r["hand"] for r in results))
    if len(hands) == len(results):
        return
    print("\nPooled per hand (all runs):\n")
    print("| hand | runs | N | DexGraspBench success | its penetration mean [mm] | ours graspqp |"
          " ours dexgraspbench | agree (ours dgb vs its) |")
    print("|---|---|---|---|---|---|---|---|")
    for h in hands:
        rs = [r for r in results if r["hand"] == h]
        ext = [g for r in rs for g in r["per_grasp"].values()]
        n_ok = sum(g["success"] for g in ext)
        pen = float(np.mean([g["ho_pene_mm"] for g in ext])) if ext else float("nan")
        cells = []
        for proto in ("graspqp", "dexgraspbench"):
            ours = [r["ours"][proto] for r in rs if r.get("ours", {}).get(proto, {}).get("n")]
            cells.append(format_rate(sum(o["n_success"] for o in ours), sum(o["n"] for o in ours)) if ours else "-")
        dgb = [r["ours"]["dexgraspbench"] for r in rs if r.get("ours", {}).get("dexgraspbench")]
        ag = f"{sum(o['n_agree'] for o in dgb)}/{sum(o['n'] for o in dgb)}" if dgb else "-"
        print(f"| {h} | {len(rs)} | {len(ext)} | {format_rate(n_ok, len(ext)) if ext else '-'} | {pen:.2f} | "
              f"{cells[0]} | {cells[1]} | {ag} |")


if __name__ == "__main__":
    main()
