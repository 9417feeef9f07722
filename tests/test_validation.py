"""The shared config range checks (graspsmith.validation): wording and edge cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from graspsmith import validation as check
from graspsmith.errors import ConfigError


def test_accepts_good_values_including_numpy_scalars():
    check.positive("x", 1e-9)
    check.positive("x", np.float32(2.0))
    check.nonneg("x", 0)
    check.int_at_least("n", np.int64(3), 1)
    check.in_range("p", 1.0, 0, 1, lo_open=True)
    check.ordered_pair("r", (0.1, 0.1))
    check.one_of("k", "a", ("a", "b"))


@pytest.mark.parametrize(
    ("call", "text"),
    [
        (lambda: check.positive("step_size", 0.0), "step_size must be a finite number > 0, got 0.0"),
        (lambda: check.positive("x", math.inf), "got inf"),
        (lambda: check.positive("x", math.nan), "got nan"),
        (lambda: check.nonneg("x", -1e-3), "x must be a finite number >= 0"),
        (lambda: check.int_at_least("n_steps", 2.5, 0), "n_steps must be an int >= 0, got 2.5"),
        (lambda: check.int_at_least("flag", True, 0), "got True"),
        (lambda: check.in_range("mu", 1.0, 0, 1, hi_open=True), r"mu must be in [0, 1), got 1.0"),
        (lambda: check.in_range("mu", math.nan, 0, 1), "got nan"),
        (lambda: check.ordered_pair("r", (2.0, 1.0)), "r must be (lo, hi)"),
        (lambda: check.one_of("dtype", "float16", ("float32", "float64")), "'float16'"),
    ],
)
def test_rejects_bad_values_naming_field_and_value(call, text):
    with pytest.raises(ConfigError) as info:
        call()
    assert text in str(info.value)


def test_array_checks_name_the_field_shape_and_index():
    import numpy as np

    from graspsmith.errors import NonFiniteError, ShapeError
    from graspsmith.validation import float_array, int_array, unique_names

    a = float_array("x", np.zeros((2, 3)), (None, 3))
    assert a.dtype == np.float64 and not a.flags.writeable
    with pytest.raises(ShapeError, match=r"x must have shape \(\?, 4\), got \(2, 3\)"):
        float_array("x", np.zeros((2, 3)), (None, 4))
    bad = np.zeros((2, 3))
    bad[1, 2] = np.inf
    with pytest.raises(NonFiniteError, match=r"x holds a non-finite value inf at index \(1, 2\)"):
        float_array("x", bad, (2, 3))
    assert int_array("i", [], (0,)).dtype == np.int64
    with pytest.raises(ShapeError, match="i must hold integers"):
        int_array("i", [0.5], (1,))
    with pytest.raises(ConfigError, match=r"duplicate names \['a'\]"):
        unique_names("n", ["a", "a"])
