"""Small statistics shared by the benchmarks: binomial confidence intervals.

A success rate from N trials is reported with the Wilson score interval, which stays inside
[0, 1] and keeps close to its nominal coverage for small N and rates near 0 or 1 (where the
normal-approximation interval ``p +- z sqrt(p (1 - p) / N)`` collapses to a point).
"""

from __future__ import annotations

import math

from graspsmith.errors import ConfigError


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial rate ``k / n``.

    With ``p = k / n``::

        centre = (p + z^2 / (2n)) / (1 + z^2 / n)
        half   = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / (4 n^2))

    Args:
        k: successes, ``0 <= k <= n``.
        n: trials, ``n >= 1``.
        z: standard-normal quantile (1.96: 95 %).
    Returns:
        ``(low, high)``, both in [0, 1].
    Raises:
        ConfigError: ``n < 1``, ``k`` outside [0, n] or ``z <= 0``.
    """
    if isinstance(k, bool) or isinstance(n, bool) or int(k) != k or int(n) != n:
        raise ConfigError(f"wilson_interval needs integer counts, got k={k!r}, n={n!r}")
    k, n = int(k), int(n)
    if n < 1:
        raise ConfigError(f"wilson_interval needs n >= 1 trials, got n={n}")
    if not 0 <= k <= n:
        raise ConfigError(f"wilson_interval needs 0 <= k <= n, got k={k}, n={n}")
    if not (math.isfinite(z) and z > 0):
        raise ConfigError(f"wilson_interval needs z > 0, got z={z!r}")
    p = k / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def format_rate(k: int, n: int, z: float = 1.96) -> str:
    """``"0.75 [0.58, 0.87] (24/32)"``: the rate, its Wilson interval and the counts."""
    lo, hi = wilson_interval(k, n, z)
    return f"{k / n:.2f} [{lo:.2f}, {hi:.2f}] ({k}/{n})"


__all__ = ["format_rate", "wilson_interval"]
