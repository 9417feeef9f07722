"""Ship a trained GNN inside the package: copy ``DIR/model.pt`` to
``src/graspsmith/cloth/models/<cloth>_<input>.pt`` and write its model card.

    python benchmarks/cloth_ship_model.py --train-dir models_towel_pc --data data_towel \\
        --data-command "graspsmith cloth simulate ..." --train-command "graspsmith cloth train ..." \\
        [--heldout REPORT_DIR ...] [--notes "..."]

``--heldout`` takes ``cloth evaluate`` report directories of this model, each optionally as
``NAME=DIR`` (say which states: ``heldout_37_41=rep_a indep_towels=rep_b``; without a name
the key is made from the method settings); their ``metrics.json`` numbers (trials, grasp
success, coverage mean / median, the reading without simulator failures) and ``run.json``
method settings go into the card. Two reports under one key are refused.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path


def _heldout(reports: list[str]) -> dict | None:
    if not reports:
        return None
    out = {}
    for entry in reports:
        name, sep, r = entry.partition("=")
        if not sep:
            name, r = "", entry
        m = json.loads((Path(r) / "metrics.json").read_text())
        run = json.loads((Path(r) / "run.json").read_text())["config"]
        mc = run["method_config"]
        key = name or "gnn" + ("_screen" if mc.get("screen") else "") + (
            "_adjacent" if mc.get("pair") == "adjacent" else "")
        if key in out:
            raise SystemExit(f"--heldout: two reports under the key {key!r}; name them NAME=DIR")
        out[key] = {k: m.get(k) for k in ("n_trials", "grasp_success_rate",
                                          "both_grasps_success_rate", "coverage_mean",
                                          "coverage_median", "n_sim_failed",
                                          "without_sim_failed")}
        out[key]["settings"] = {k: mc.get(k) for k in ("screen", "pair", "min_separation", "key_nms")}
    return out


def main() -> int:
    from graspsmith.cloth.estimate.gnn import load_model
    from graspsmith.cloth.estimate.shipped import (
        MODELS_DIR,
        card_path,
        check_card,
        read_card,
        shipped_name,
        write_card,
    )
    from graspsmith.data.integrity import sha256_file

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--train-dir", required=True)
    ap.add_argument("--data", required=True, help="the training data directory")
    ap.add_argument("--data-command", required=True)
    ap.add_argument("--train-command", required=True)
    ap.add_argument("--heldout", nargs="*", default=[])
    ap.add_argument("--notes", default="")
    a = ap.parse_args()
    src = Path(a.train_dir) / "model.pt"
    est = load_model(src)
    MODELS_DIR.mkdir(parents=True, exist_ok=True)
    dst = MODELS_DIR / f"{shipped_name(est.cloth_type, est.input_mode, est.state_kind)}.pt"
    card_path(dst).unlink(missing_ok=True)  # a model it replaces: its card goes with it
    shutil.copyfile(src, dst)
    if sha256_file(dst) != sha256_file(src):  # the card is written from the copy
        raise SystemExit(f"{dst}: the copy differs from the verified {src}")
    card = write_card(dst, a.train_dir, a.data, data_command=a.data_command,
                      train_command=a.train_command, heldout=_heldout(a.heldout), notes=a.notes,
                      trust_unverified=True)
    check_card(dst, read_card(dst))
    print(f"{dst} ({dst.stat().st_size} bytes), {card}", file=sys.stdout)  # noqa: T201
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
