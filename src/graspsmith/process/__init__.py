"""graspsmith.process: the lifetime of worker processes (standard library only).

A low package: every pipeline that starts workers (``rigid generate --workers``, ``rigid
evaluate``, ``cloth simulate``, the Ray units of ``rigid dataset``) uses
:func:`die_with_parent` from here, so none of them imports upward from ``graspsmith.scale``.
"""

from __future__ import annotations

from graspsmith.process.lifetime import ORPHAN_EXIT, die_with_parent, parent_alive

__all__ = ["ORPHAN_EXIT", "die_with_parent", "parent_alive"]
