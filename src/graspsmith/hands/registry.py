"""Hand registry: the packaged hand specs (``specs/*.yaml``) and ``load_hand``.

Finding and reading specs (:func:`list_hands`, :func:`spec_path`, :func:`hand_spec`) needs
only YAML, so the CLI validates ``--hand`` without torch or MuJoCo; building the model
(:func:`load_hand`, :func:`hand_from_spec`) imports them.
"""

from __future__ import annotations

import difflib
import functools
from pathlib import Path
from typing import TYPE_CHECKING

from graspsmith.errors import UnknownHandError
from graspsmith.hands.spec import HandSpec, load_hand_spec

if TYPE_CHECKING:
    from graspsmith.hands.model import HandModel
    from graspsmith.tensor_cfg import TensorCfg

SPEC_DIR = Path(__file__).parent / "specs"


def list_hands() -> list[str]:
    """Names of the packaged hands (sorted)."""
    return sorted(p.stem for p in SPEC_DIR.glob("*.yaml"))


def spec_path(name_or_path: str | Path) -> Path:
    """The YAML file of a packaged hand name, or the given path if it is a YAML file.

    Raises:
        UnknownHandError: neither a packaged name nor a ``.yaml``/``.yml`` path; lists names
            and suggests a close one.
    """
    s = str(name_or_path)
    if s.endswith((".yaml", ".yml")) or Path(s).suffix in (".yaml", ".yml"):
        return Path(s).expanduser().resolve()
    p = SPEC_DIR / f"{s}.yaml"
    if not p.is_file():
        known = list_hands()
        close = difflib.get_close_matches(s, known, n=1, cutoff=0.6)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise UnknownHandError(f"unknown hand {s!r}; {hint}known hands: {', '.join(known)} "
                               "(or pass the path of a hand .yaml)")
    return p


def hand_spec(name_or_path: str | Path) -> HandSpec:
    """The validated spec of a packaged hand name or a hand YAML path (no model is built).

    Raises:
        UnknownHandError: an unknown name. HandModelError: an invalid spec.
    """
    return load_hand_spec(spec_path(name_or_path))


@functools.lru_cache(maxsize=32)
def _build(spec: HandSpec, tensor_cfg: TensorCfg) -> HandModel:
    from graspsmith.hands.model import HandModel

    return HandModel(spec, tensor_cfg)


def hand_from_spec(spec: HandSpec, tensor_cfg: TensorCfg | None = None) -> HandModel:
    """Build the hand of a spec (cached per (spec, TensorCfg); treat it as read-only).

    Args:
        spec: e.g. from :func:`hand_spec` or a run's stored spec.
        tensor_cfg: device/dtype of all tensors (default CPU float32).
    Raises:
        HandModelError, AssetNotFoundError: the model does not match the spec or is missing.
    """
    from graspsmith.tensor_cfg import TensorCfg

    return _build(spec, tensor_cfg or TensorCfg())


def load_hand(name_or_path: str | Path, tensor_cfg: TensorCfg | None = None) -> HandModel:
    """Load a packaged hand by name or a user hand by the path of its YAML spec.

    Hands are cached per (spec, TensorCfg) in memory; treat them as read-only.

    Args:
        name_or_path: e.g. ``"allegro"`` or ``"/path/my_hand.yaml"``.
        tensor_cfg: device/dtype of all tensors (default CPU float32).
    Raises:
        UnknownHandError: unknown name (the message lists the known names).
        HandModelError: an invalid spec or model (names the file and field).
    """
    return hand_from_spec(hand_spec(name_or_path), tensor_cfg)


__all__ = ["SPEC_DIR", "hand_from_spec", "hand_spec", "list_hands", "load_hand", "spec_path"]
