"""Device and dtype travel together in one small frozen object, never in globals."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from graspsmith.errors import ConfigError


@dataclass(frozen=True)
class TensorCfg:
    """Where and in which precision tensors live.

    Attributes:
        device: torch device string, e.g. ``"cpu"`` or ``"cuda:0"``.
        dtype: ``torch.float32`` or ``torch.float64``.
    """

    device: str = "cpu"
    dtype: torch.dtype = torch.float32

    def __post_init__(self) -> None:
        if self.dtype not in (torch.float32, torch.float64):
            raise ConfigError(f"TensorCfg.dtype must be float32 or float64, got {self.dtype}")
        try:
            torch.device(self.device)
        except (RuntimeError, TypeError) as exc:
            raise ConfigError(f"TensorCfg.device is not a torch device: {self.device!r}") from exc

    @property
    def kw(self) -> dict:
        """``dict(device=..., dtype=...)`` for tensor constructors."""
        return {"device": torch.device(self.device), "dtype": self.dtype}

    def tensor(self, data) -> torch.Tensor:
        """``torch.as_tensor(data)`` on this device and dtype."""
        return torch.as_tensor(data, **self.kw)


def kernel_array(t: torch.Tensor) -> np.ndarray:
    """``t`` (a CPU tensor) as a detached, C-contiguous float64 NumPy array: the input form
    of the compiled (Numba) kernels. No copy when ``t`` already is one."""
    return np.ascontiguousarray(t.detach().to(torch.float64).numpy())
