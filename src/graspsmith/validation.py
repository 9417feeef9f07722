"""Checks for ``__post_init__`` methods of configs and typed results: one wording per check.

Every scalar check raises :class:`~graspsmith.errors.ConfigError` naming the field and
showing the bad value, e.g. ``step_size must be a finite number > 0, got -1.0``. The array
checks (:func:`float_array`, :func:`int_array`) raise
:class:`~graspsmith.errors.ShapeError` for a wrong shape or dtype and
:class:`~graspsmith.errors.NonFiniteError` for NaN/inf, naming the field and the index.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Collection, Sequence
from typing import Any

import numpy as np

from graspsmith.errors import ConfigError, NonFiniteError, ShapeError


def _finite(v: float) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)


def positive(name: str, v: float) -> None:
    """``v`` is a finite number > 0."""
    if not (_finite(v) and v > 0):
        raise ConfigError(f"{name} must be a finite number > 0, got {v!r}")


def nonneg(name: str, v: float) -> None:
    """``v`` is a finite number >= 0."""
    if not (_finite(v) and v >= 0):
        raise ConfigError(f"{name} must be a finite number >= 0, got {v!r}")


def int_at_least(name: str, v: int, lo: int) -> None:
    """``v`` is an int >= ``lo``."""
    if not (isinstance(v, numbers.Integral) and not isinstance(v, bool) and v >= lo):
        raise ConfigError(f"{name} must be an int >= {lo}, got {v!r}")


def in_range(name: str, v: float, lo: float, hi: float, *, lo_open: bool = False,
             hi_open: bool = False) -> None:
    """``v`` lies in the interval from ``lo`` to ``hi`` (closed unless ``*_open``)."""
    ok = isinstance(v, numbers.Real) and not math.isnan(v)
    ok = ok and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        interval = f"{'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}"
        raise ConfigError(f"{name} must be in {interval}, got {v!r}")


def ordered_pair(name: str, rng: tuple[float, float], low: float = 0.0) -> None:
    """``rng`` is a finite ``(lo, hi)`` with ``low <= lo <= hi``."""
    ok = len(rng) == 2 and all(_finite(v) for v in rng) and low <= rng[0] <= rng[1]
    if not ok:
        raise ConfigError(f"{name} must be (lo, hi) with {low} <= lo <= hi, got {rng!r}")


def one_of(name: str, v: Any, choices: Collection[Any]) -> None:
    """``v`` is one of ``choices``."""
    if v not in choices:
        raise ConfigError(f"{name} must be one of {tuple(choices)}, got {v!r}")


def integer(name: str, v: Any) -> None:
    """``v`` is an int (numpy integers too, bool not)."""
    if not (isinstance(v, numbers.Integral) and not isinstance(v, bool)):
        raise ConfigError(f"{name} must be an int, got {v!r}")


def nonempty_str(name: str, v: Any) -> None:
    """``v`` is a non-empty string."""
    if not isinstance(v, str) or not v:
        raise ConfigError(f"{name} must be a non-empty string, got {v!r}")


def str_or_none(name: str, v: Any) -> None:
    """``v`` is a string or None."""
    if v is not None and not isinstance(v, str):
        raise ConfigError(f"{name} must be a string or None, got {v!r}")


def unique_names(name: str, value: Any) -> tuple[str, ...]:
    """``value`` as a tuple of distinct non-empty strings."""
    if isinstance(value, str) or not isinstance(value, Sequence | np.ndarray):
        raise ConfigError(f"{name} must be a sequence of strings, got {value!r}")
    names = tuple(value)
    for n in names:
        if not isinstance(n, str) or not n:
            raise ConfigError(f"{name} must hold non-empty strings, got {n!r} in {names}")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"{name} has duplicate names {dup}")
    return names


def check_shape(name: str, arr: np.ndarray, shape: Sequence[int | None]) -> None:
    """``arr`` has ``shape`` (None: any size); the message shows None as ``?``."""
    ok = arr.ndim == len(shape) and all(e is None or e == g for e, g in zip(shape, arr.shape, strict=True))
    if not ok:
        want = str(tuple("?" if e is None else e for e in shape)).replace("'", "")
        raise ShapeError(f"{name} must have shape {want}, got {arr.shape}")


def float_array(name: str, value: Any, shape: Sequence[int | None]) -> np.ndarray:
    """A read-only float32/float64 copy of ``value``, of ``shape`` (None = any), all finite."""
    arr = np.array(value, copy=True)
    if arr.dtype not in (np.float32, np.float64):
        raise ShapeError(f"{name} must be float32 or float64, got dtype {arr.dtype}")
    check_shape(name, arr, shape)
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise NonFiniteError(f"{name} holds a non-finite value {arr[tuple(bad)]} at index {tuple(bad.tolist())}")
    arr.setflags(write=False)
    return arr


def int_array(name: str, value: Any, shape: Sequence[int | None]) -> np.ndarray:
    """A read-only int64 copy of the integer array ``value``, of ``shape`` (None = any)."""
    arr = np.array(value, copy=True)
    if arr.size == 0 and arr.dtype.kind == "f":  # np.array([]) is float64
        arr = arr.astype(np.int64)
    if arr.dtype.kind not in "iu":
        raise ShapeError(f"{name} must hold integers, got dtype {arr.dtype}")
    check_shape(name, arr, shape)
    arr = arr.astype(np.int64)
    arr.setflags(write=False)
    return arr


__all__ = [
    "check_shape",
    "float_array",
    "in_range",
    "int_array",
    "int_at_least",
    "integer",
    "nonempty_str",
    "nonneg",
    "one_of",
    "ordered_pair",
    "positive",
    "str_or_none",
    "unique_names",
]
