"""The named tolerances of graspsmith, in one frozen object (like trimesh's ``tol``).

Use ``from graspsmith.tolerances import tol`` and ``tol.<name>`` instead of an inline
epsilon. Compiled (Numba) kernels read a module-level copy (``_DIV_GUARD = tol.div_guard``),
which Numba freezes at compile time. The values are fixed: results depend on them, and the
golden tests pin the results.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    """Tolerances and guards, with their units.

    Attributes:
        div_guard: smallest divisor of a float64 ratio whose numerator vanishes with it
            (squared lengths, norms, objective values): a guard against 0/0, never a
            tolerance on a result [same unit as the divisor].
        div_guard_f32: the same guard where the value may be float32 (1e-300 underflows).
        denormal_min: smallest positive normal float64, the kernels' "is it zero" threshold
            for squared lengths.
        zero_length: a distance, or the norm of a vector that should be unit, below which it
            counts as zero (normals, tangents, point-to-surface directions) [m or 1].
        reference_parallel: relative norm below which a tangent reference counts as
            parallel to its normal (the kernels then use the fallback frame) [1].
        grid_ceil: slack on ``ceil`` of a grid's extent in voxels, so that round-off of an
            exact multiple does not add a layer [voxels].
        quat_norm_store: accepted ``| |q| - 1 |`` of a stored quaternion (float32 round-off
            of a normalised quaternion is ~1e-7) [1].
        quat_norm_metrics: accepted ``| |q| - 1 |`` of a quaternion given to the evaluator's
            metrics before they normalise it (looser: tables from other tools) [1].
        box_bound_rel: relative distance to a QP box bound below which a variable sits on
            it (the compiled kernel's active-set finish) [1].
        sqrt_guard: smallest squared length taken under a square root, so that its
            gradient stays finite at zero [m²].
    """

    div_guard: float = 1e-300
    div_guard_f32: float = 1e-30
    denormal_min: float = 2.2250738585072014e-308
    zero_length: float = 1e-12
    reference_parallel: float = 1e-6
    grid_ceil: float = 1e-9
    quat_norm_store: float = 1e-4
    quat_norm_metrics: float = 1e-3
    box_bound_rel: float = 1e-12
    sqrt_guard: float = 1e-24


#: The one instance.
tol = Tolerances()

__all__ = ["Tolerances", "tol"]
