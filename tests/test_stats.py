"""Wilson score intervals against published values (Newcombe 1998, Stat. Med. 17:857, table II)."""

import pytest

from graspsmith.errors import ConfigError
from graspsmith.stats import format_rate, wilson_interval


@pytest.mark.parametrize(("k", "n", "low", "high"), [
    (81, 263, 0.2553, 0.3662),
    (15, 148, 0.0624, 0.1605),
    (0, 20, 0.0, 0.1611),
    (1, 29, 0.0061, 0.1718),
])
def test_wilson_matches_newcombe(k, n, low, high):
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(low, abs=5e-5)
    assert hi == pytest.approx(high, abs=5e-5)


def test_wilson_is_symmetric_and_bounded():
    lo, hi = wilson_interval(7, 32)
    lo2, hi2 = wilson_interval(25, 32)
    assert lo == pytest.approx(1 - hi2, abs=1e-12)
    assert hi == pytest.approx(1 - lo2, abs=1e-12)
    assert wilson_interval(32, 32)[1] == 1.0
    assert wilson_interval(0, 32)[0] == 0.0
    assert wilson_interval(16, 32, z=2.576)[0] < wilson_interval(16, 32)[0]  # 99 % is wider


@pytest.mark.parametrize(("k", "n", "z"), [(1, 0, 1.96), (5, 4, 1.96), (-1, 4, 1.96), (1, 4, 0.0), (0.5, 4, 1.96)])
def test_wilson_refuses_bad_input(k, n, z):
    with pytest.raises(ConfigError, match="wilson_interval"):
        wilson_interval(k, n, z)


def test_format_rate():
    assert format_rate(24, 32) == "0.75 [0.58, 0.87] (24/32)"
