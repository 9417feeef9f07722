"""A GNN model's format version and its model card: where the card lies beside the model
file, how it is read, and the check that it describes the file (SHA-256, format version).

Low in :mod:`graspsmith.cloth.estimate`: :mod:`~.gnn` (loading a model) and :mod:`~.shipped`
(the models inside the package) both use it.
"""

from __future__ import annotations

import json
from pathlib import Path

from graspsmith.errors import ModelFileError

#: Version of the GNN model file (:func:`~.gnn.save_model`); bumped when an old reader
#: would misread a new file.
MODEL_FORMAT_VERSION = 1
CARD_FORMAT = "graspsmith.cloth_model_card"
CARD_VERSION = 1


def card_path(model: str | Path) -> Path:
    """The card beside a model file (``x.pt`` -> ``x.card.json``)."""
    p = Path(model)
    return p.with_name(p.name[: -len(p.suffix)] + ".card.json") if p.suffix else p.with_name(p.name + ".card.json")


def read_card(model: str | Path) -> dict:
    """The card of a model file.

    Raises:
        ModelFileError: no card, not a card, or a card of another card version.
    """
    p = card_path(model)
    try:
        card = json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ModelFileError(f"{p}: no readable model card ({type(exc).__name__})") from exc
    if not isinstance(card, dict) or card.get("card_format") != CARD_FORMAT:
        raise ModelFileError(f"{p}: not a graspsmith model card")
    if card.get("card_version") != CARD_VERSION:
        raise ModelFileError(f"{p}: model card version {card.get('card_version')!r}, this "
                             f"graspsmith reads version {CARD_VERSION}")
    return card


def check_card(model: str | Path, card: dict) -> None:
    """Refuse a model whose card does not describe it (one line).

    Raises:
        ModelFileError: the file's SHA-256 or the format version differs from the card's.
    """
    from graspsmith.data.integrity import sha256_file

    p = Path(model)
    if card.get("format_version") != MODEL_FORMAT_VERSION:
        raise ModelFileError(f"{p}: shipped model has format version {card.get('format_version')!r}, "
                             f"this graspsmith reads version {MODEL_FORMAT_VERSION}")
    digest = sha256_file(p)
    if digest != card.get("sha256"):
        raise ModelFileError(f"{p}: SHA-256 {digest[:12]}... does not match its card "
                             f"({str(card.get('sha256'))[:12]}...): damaged or replaced")


__all__ = ["CARD_FORMAT", "CARD_VERSION", "MODEL_FORMAT_VERSION", "card_path", "check_card", "read_card"]
