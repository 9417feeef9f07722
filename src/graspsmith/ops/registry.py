"""The registry of ops: each compiled kernel and its torch twin, under one name.

An :class:`Op` pairs a compiled implementation (Numba kernels behind torch autograd
functions, CPU tensors only) with its reference twin (torch, any device). Both take the
same arguments and return the same structure; which one runs is decided in one place,
:func:`graspsmith.backend.dispatch`, from the caller's :data:`~graspsmith.backend.Backend`
and the tensors' device. :func:`graspsmith.ops.agreement.assert_twins_agree` checks that the
two give the same values and gradients.

Adding an op is one call next to the kernel's torch twin::

    MY_OP = register_op(Op("package.my_op", compiled=_my_op_compiled, reference=_my_op_torch,
                           doc="what it computes, shapes, units"))
    ...
    out = dispatch(MY_OP, backend, x.device)(x, ...)

The agreement test (``tests/ops/test_ops.py``) finds every module of ``src/graspsmith``
that calls :func:`register_op` and runs over the whole registry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from graspsmith.errors import ConfigError

F = TypeVar("F", bound=Callable[..., Any])


@dataclass(frozen=True)
class Op(Generic[F]):
    """One computation that exists twice: a compiled kernel and its torch twin.

    Attributes:
        name: unique dotted name, ``"<module>.<what>"``, e.g. ``"grid_sdf.trilinear"``.
        compiled: the compiled implementation (CPU tensors).
        reference: the torch twin (any device), the reference the agreement tests use.
        doc: one line: what the op computes (shapes, units).
        auto_max_batch: ``"auto"`` runs the compiled implementation only up to this batch
            size (the caller passes its batch to :func:`~graspsmith.backend.dispatch`);
            None: no limit.
    """

    name: str
    compiled: F
    reference: F
    doc: str = ""
    auto_max_batch: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError(f"an op needs a non-empty name, got {self.name!r}")
        for side in ("compiled", "reference"):
            if not callable(getattr(self, side)):
                raise ConfigError(f"op {self.name!r}: {side} must be callable, got {getattr(self, side)!r}")
        if self.auto_max_batch is not None and not (
            isinstance(self.auto_max_batch, int) and self.auto_max_batch >= 1
        ):
            raise ConfigError(f"op {self.name!r}: auto_max_batch must be an int >= 1 or None, "
                              f"got {self.auto_max_batch!r}")


_OPS: dict[str, Op[Any]] = {}


def register_op(op: Op[F], *, replace: bool = False) -> Op[F]:
    """Add ``op`` to the registry and return it (so a module can keep it as a constant).

    Raises:
        ConfigError: another op of that name is registered (and ``replace`` is False).
    """
    if not isinstance(op, Op):
        raise ConfigError(f"register_op needs an Op, got {type(op).__name__}")
    old = _OPS.get(op.name)
    if old is not None and old is not op and not replace:
        raise ConfigError(f"an op named {op.name!r} is already registered "
                          f"({old.compiled.__module__}); pass replace=True to override it")
    _OPS[op.name] = op
    return op


def unregister_op(name: str) -> None:
    """Remove the op ``name`` (tests that register their own ops clean up with this)."""
    _OPS.pop(name, None)


def get_op(name: str) -> Op[Any]:
    """The registered op ``name``.

    Raises:
        ConfigError: no op of that name (the message lists the registered ones).
    """
    try:
        return _OPS[name]
    except KeyError:
        raise ConfigError(f"no op named {name!r}; registered: {sorted(_OPS)}") from None


def registered_ops() -> dict[str, Op[Any]]:
    """Name -> op of every op registered so far (a copy, sorted by name)."""
    return dict(sorted(_OPS.items()))


__all__ = ["Op", "get_op", "register_op", "registered_ops", "unregister_op"]
