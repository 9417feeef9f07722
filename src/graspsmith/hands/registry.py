"""Hand registry: the packaged hand specs (``specs/*.yaml``) and ``load_hand``."""

from __future__ import annotations

import functools
from pathlib import Path

from graspsmith.errors import UnknownHandError
from graspsmith.hands.model import HandModel
from graspsmith.hands.spec import load_hand_spec
from graspsmith.tensor_cfg import TensorCfg

SPEC_DIR = Path(__file__).parent / "specs"


def list_hands() -> list[str]:
    """Names of the packaged hands (sorted)."""
    return sorted(p.stem for p in SPEC_DIR.glob("*.yaml"))


def spec_path(name_or_path: str | Path) -> Path:
    """The YAML file of a packaged hand name, or the given path if it is a YAML file.

    Raises:
        UnknownHandError: neither a packaged name nor a ``.yaml``/``.yml`` path; lists names.
    """
    s = str(name_or_path)
    if s.endswith((".yaml", ".yml")) or Path(s).suffix in (".yaml", ".yml"):
        return Path(s).expanduser().resolve()
    p = SPEC_DIR / f"{s}.yaml"
    if not p.is_file():
        raise UnknownHandError(f"unknown hand {s!r}; known hands: {', '.join(list_hands())} "
                               "(or pass the path of a hand .yaml)")
    return p


@functools.lru_cache(maxsize=32)
def _load(path: Path, tensor_cfg: TensorCfg) -> HandModel:
    return HandModel(load_hand_spec(path), tensor_cfg)


def load_hand(name_or_path: str | Path, tensor_cfg: TensorCfg | None = None) -> HandModel:
    """Load a packaged hand by name or a user hand by the path of its YAML spec.

    Hands are cached per (file, TensorCfg) in memory; treat them as read-only.

    Args:
        name_or_path: e.g. ``"allegro"`` or ``"/path/my_hand.yaml"``.
        tensor_cfg: device/dtype of all tensors (default CPU float32).
    Raises:
        UnknownHandError: unknown name (the message lists the known names).
        HandModelError: an invalid spec or model (names the file and field).
    """
    return _load(spec_path(name_or_path), tensor_cfg or TensorCfg())


__all__ = ["list_hands", "load_hand", "spec_path"]
