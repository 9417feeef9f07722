"""graspsmith.ops: every compiled kernel and its torch twin, registered as one op.

:mod:`~graspsmith.ops.registry` holds the :class:`Op` records (name -> compiled
implementation, torch reference); :func:`graspsmith.backend.dispatch` picks one of the two;
:mod:`~graspsmith.ops.agreement` checks that they agree. The ops themselves are registered
by the modules that own the kernels (``geometry/``, ``rigid/energy/``), beside their torch
twins, so this package imports nothing above the core layer.
"""

from __future__ import annotations

from graspsmith.ops.registry import Op, get_op, register_op, registered_ops, unregister_op

__all__ = ["Op", "get_op", "register_op", "registered_ops", "unregister_op"]
