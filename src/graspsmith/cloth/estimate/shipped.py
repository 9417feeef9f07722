"""Trained GNN models shipped inside the package, each with a model card.

Files (``graspsmith/cloth/models/``)::

    <cloth_type>_<input_mode>.pt          the model (:func:`~.gnn.save_model`)
    <cloth_type>_<input_mode>.card.json   its card (:data:`~.model_card.CARD_FORMAT`)
    <cloth_type>_hanging_<input_mode>.pt  a model trained on hanging cloth (the second grasp
                                          of the competition setting), with its card

A card holds: the model file name and its SHA-256 and size, the cloth type and input mode,
the model format version, the graspsmith version that trained it, the commands that made
the data and the model, the data's batch seed, fingerprint and sample count, the epochs,
best epoch and validation loss, and the held-out results (or null with the reason). ``cloth
evaluate --method gnn`` / ``cloth predict --method gnn`` without ``--model`` use
:func:`shipped_model` for the sample's cloth type and ``--input`` (default: the camera's
point cloud); on hanging samples they use the hanging model of that cloth type and input
where one ships (:func:`hanging_or_table_model`), else the table's.
"""

from __future__ import annotations

import json
from pathlib import Path

from graspsmith.cloth.estimate.graph import INPUT_MODES
from graspsmith.cloth.estimate.model_card import (
    CARD_FORMAT,
    CARD_VERSION,
    MODEL_FORMAT_VERSION,
    card_path,
    check_card,
    read_card,
)
from graspsmith.cloth.evaluate.samples import STATE_KINDS
from graspsmith.errors import ModelFileError

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
#: The input a shipped model is chosen by when none is named: what a robot sees.
DEFAULT_INPUT = "pointcloud"


def shipped_name(cloth_type: str, input_mode: str, state_kind: str = "crumpled") -> str:
    """``<cloth_type>_<input_mode>``, or ``<cloth_type>_hanging_<input_mode>`` for a model
    trained on hanging cloth (file stem of a shipped model)."""
    if state_kind not in STATE_KINDS:
        raise ModelFileError(f"state kind {state_kind!r} is not one of {STATE_KINDS}")
    return f"{cloth_type}_hanging_{input_mode}" if state_kind == "hanging" else f"{cloth_type}_{input_mode}"


#: ``cloth train --class-weight-power`` of a shipped model's recipe, where it is not 1
#: (``(cloth_type, input_mode, state_kind)``; ``docs/results.md``, "Full-size T-shirt
#: models", "Full-size towel models" and "Hanging cloth").
RECIPE_CLASS_WEIGHT_POWER: dict[tuple[str, str, str], float] = {
    ("towel", "pointcloud", "crumpled"): 0.5,
    ("towel_large", "pointcloud", "crumpled"): 0.5,
    ("tshirt", "mesh", "crumpled"): 0.5,
    ("tshirt", "pointcloud", "crumpled"): 0.5,
    ("towel", "pointcloud", "hanging"): 0.5,
    ("tshirt", "pointcloud", "hanging"): 0.5,
}
#: The data of a recipe: ``cloth simulate`` arguments per state kind (hanging models are
#: trained on a batch of their own, of :data:`RECIPE_HANGING_NUM` states).
RECIPE_DATA: dict[str, str] = {"crumpled": "--num 520 --seed 200",
                               "hanging": "--state hanging --num {num} --seed 300"}
#: States in the hanging batch of a recipe, per cloth type (400 where not listed).
RECIPE_HANGING_NUM: dict[str, int] = {"towel": 400, "tshirt": 300}


def make_command(cloth_type: str, input_mode: str, state_kind: str = "crumpled") -> str:
    """The commands that make a model of this kind (the recipe of the shipped ones)."""
    epochs = 80 if input_mode == "mesh" else 50
    power = RECIPE_CLASS_WEIGHT_POWER.get((cloth_type, input_mode, state_kind))
    cw = f" --class-weight-power {power}" if power is not None else ""
    name = shipped_name(cloth_type, input_mode, state_kind)
    data = f"data_{cloth_type}" if state_kind == "crumpled" else f"data_{cloth_type}_{state_kind}"
    sim = RECIPE_DATA[state_kind].format(num=RECIPE_HANGING_NUM.get(cloth_type, 400))
    return (f"graspsmith cloth simulate --cloth {cloth_type} {sim} --out "
            f"{data} && graspsmith cloth train --data {data} --input "
            f"{input_mode} --epochs {epochs}{cw} --val-fraction 0.1 --out models_{name}")


def data_fingerprint(data: str | Path, files: list | None = None) -> dict:
    """What identifies a training set: the ``cloth simulate`` batch's ``run.json``
    fingerprint and seed, and the SHA-256 over the sorted samples' checksum files."""
    import hashlib

    d = Path(data)
    run = json.loads((d / "run.json").read_text()) if (d / "run.json").is_file() else {}
    names = sorted(Path(f).name for f in files) if files is not None else sorted(
        p.name for p in d.glob("sample_*.h5"))
    h = hashlib.sha256()
    for n in names:
        side = d / f"{n}.sha256"
        h.update(side.read_bytes() if side.is_file() else n.encode())
    return {"batch_fingerprint": run.get("fingerprint"),
            "seed": run.get("config", {}).get("seed"), "n_samples": len(names),
            "samples_sha256": h.hexdigest()}


def write_card(model: str | Path, train_dir: str | Path, data: str | Path, *,
               data_command: str, train_command: str, heldout: dict | None = None,
               notes: str = "", trust_unverified: bool = False) -> Path:
    """Write the card of a model file (module docstring) from its training run directory
    (``train.json``) and data directory; ``heldout`` holds the held-out results (None:
    not measured, say why in ``notes``); ``trust_unverified``: the file has no checksum
    file yet (the caller checked it is a byte copy of a verified model). Returns the
    card's path."""
    from graspsmith import __version__
    from graspsmith.cloth.estimate.gnn import load_model
    from graspsmith.data.atomic import atomic_write_json
    from graspsmith.data.integrity import sha256_file

    p = Path(model)
    est = load_model(p, trust_unverified=trust_unverified)
    info = json.loads((Path(train_dir) / "train.json").read_text())
    card = {
        "card_format": CARD_FORMAT, "card_version": CARD_VERSION,
        "model_file": p.name, "sha256": sha256_file(p), "bytes": p.stat().st_size,
        "cloth_type": est.cloth_type, "input_mode": est.input_mode, "state_kind": est.state_kind,
        "format_version": est.meta.get("format_version", MODEL_FORMAT_VERSION),
        "graspsmith_version": est.meta.get("graspsmith_version", __version__),
        "data_command": data_command, "train_command": train_command,
        "data": data_fingerprint(data, [x[0] for x in info["split"]["train"] + info["split"]["val"]]),
        "n_train": info["n_train"], "n_val": info["n_val"],
        "epochs": info["config"]["epochs"], "best_epoch": info["best_epoch"],
        "best_val_loss": info.get("best_val_loss"),
        "train_seconds": info.get("train_seconds_this_call"),
        "heldout": heldout, "notes": notes,
    }
    out = card_path(p)
    atomic_write_json(out, card)
    return out


def shipped_model(cloth_type: str, input_mode: str = DEFAULT_INPUT,
                  models_dir: str | Path | None = None, state_kind: str = "crumpled") -> Path:
    """The shipped model for a cloth type, input and state kind, checked against its card.

    Raises:
        ModelFileError: none is shipped for them (the message names the command that makes
            one), or the file does not match its card.
    """
    if input_mode not in INPUT_MODES:
        raise ModelFileError(f"input {input_mode!r} is not one of {INPUT_MODES}")
    d = Path(models_dir) if models_dir is not None else MODELS_DIR
    name = shipped_name(cloth_type, input_mode, state_kind)
    p = d / f"{name}.pt"
    what = f"{input_mode} model for {state_kind} cloth" if state_kind == "hanging" else f"{input_mode} model"
    if not p.is_file():
        have = ", ".join(sorted(x.stem for x in d.glob("*.pt"))) or "none"
        raise ModelFileError(f"no shipped {what} for cloth type {cloth_type!r} "
                             f"(shipped: {have}); make one with "
                             f"`{make_command(cloth_type, input_mode, state_kind)}` "
                             f"and pass --model models_{name}/model.pt")
    card = read_card(p)
    got = (card.get("cloth_type"), card.get("input_mode"), card.get("state_kind", "crumpled"))
    if got != (cloth_type, input_mode, state_kind):
        raise ModelFileError(f"{card_path(p)}: card is for {' / '.join(map(repr, got))}, not "
                             f"{cloth_type!r} / {input_mode!r} / {state_kind!r}")
    check_card(p, card)
    return p


def hanging_or_table_model(cloth_type: str, input_mode: str = DEFAULT_INPUT,
                           models_dir: str | Path | None = None) -> Path:
    """The shipped model for the second grasp on a hanging cloth: the hanging model of this
    cloth type and input where one ships, else the table model (trained on cloth lying on
    the table; ``docs/results.md``, "Hanging cloth", measures both)."""
    d = Path(models_dir) if models_dir is not None else MODELS_DIR
    if (d / f"{shipped_name(cloth_type, input_mode, 'hanging')}.pt").is_file():
        return shipped_model(cloth_type, input_mode, models_dir, state_kind="hanging")
    return shipped_model(cloth_type, input_mode, models_dir)


__all__ = [
    "CARD_FORMAT",
    "CARD_VERSION",
    "DEFAULT_INPUT",
    "MODELS_DIR",
    "card_path",
    "check_card",
    "data_fingerprint",
    "hanging_or_table_model",
    "RECIPE_CLASS_WEIGHT_POWER",
    "RECIPE_DATA",
    "RECIPE_HANGING_NUM",
    "make_command",
    "read_card",
    "shipped_model",
    "shipped_name",
    "write_card",
]
