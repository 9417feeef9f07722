"""One switch between the compiled (Numba, CPU) kernels and their torch twins.

Every no-grad search and fixed-structure computation of the grasp energy exists twice: a
compiled kernel for CPU tensors (``*_kernels.py``, ``qp_numba.py``, ``point_kinematics.py``),
where torch's cost is per-operation overhead, and a torch implementation for any device.
Each such pair is registered as one :class:`~graspsmith.ops.registry.Op` (the kernel and
its twin, :mod:`graspsmith.ops`), and :func:`dispatch` is the one place that picks one of
the two. Which one runs is one choice, :data:`Backend`, that travels from
:attr:`graspsmith.rigid.energy.total_cfg.GraspEnergyCfg.backend` to the hand points, both
signed-distance queries, the penetration terms and the force-closure QP:

* ``"auto"`` (default): the compiled kernel for CPU tensors, torch elsewhere;
* ``"compiled"``: the compiled kernel; the tensors must be on the CPU;
* ``"torch"``: the torch twin on any device (the reference the agreement tests compare
  the kernels with).

Where a computation has no torch twin (the collision-geom search of
:func:`graspsmith.rigid.energy.penetration.object_in_geoms_depth`) the compiled kernel runs
whatever the choice, on CPU copies of the tensors.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal, TypeVar

import torch

from graspsmith.errors import ConfigError
from graspsmith.ops.registry import Op

F = TypeVar("F", bound=Callable[..., Any])

Backend = Literal["auto", "compiled", "torch"]
BACKENDS: tuple[str, ...] = ("auto", "compiled", "torch")


def check_backend(backend: str) -> None:
    """Raise :class:`~graspsmith.errors.ConfigError` unless ``backend`` is one of :data:`BACKENDS`."""
    if backend not in BACKENDS:
        raise ConfigError(f"backend must be one of {BACKENDS}, got {backend!r}")


def use_compiled(backend: str, device: torch.device) -> bool:
    """Whether a computation on ``device`` runs its compiled kernel under ``backend``.

    Raises:
        ConfigError: unknown ``backend``, or ``"compiled"`` for tensors off the CPU.
    """
    check_backend(backend)
    if backend == "compiled" and device.type != "cpu":
        raise ConfigError(f"backend 'compiled' needs CPU tensors, got tensors on {device}")
    return backend == "compiled" or (backend == "auto" and device.type == "cpu")


def dispatch(op: Op[F], backend: str, device: torch.device, batch: int | None = None) -> F:
    """The implementation of ``op`` that runs for tensors on ``device`` under ``backend``:
    ``op.compiled`` or its torch twin ``op.reference``.

    Args:
        op: a registered :class:`~graspsmith.ops.registry.Op`.
        backend: ``"auto"`` | ``"compiled"`` | ``"torch"``.
        device: where the op's input tensors are.
        batch: the problem count, for ops with ``auto_max_batch`` (``"auto"`` then runs the
            compiled implementation only up to that many problems).

    Raises:
        ConfigError: unknown ``backend``, or ``"compiled"`` for tensors off the CPU.
    """
    compiled = use_compiled(backend, device)
    if compiled and backend == "auto" and op.auto_max_batch is not None and batch is not None:
        compiled = batch <= op.auto_max_batch
    return op.compiled if compiled else op.reference


__all__ = ["BACKENDS", "Backend", "check_backend", "dispatch", "use_compiled"]
