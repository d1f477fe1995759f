"""The argument checks every public entry point shares: what they accept, and their messages."""

import re
from fractions import Fraction

import numpy as np
import pytest

from ellipgrasp._validate import require_positive_float


@pytest.mark.parametrize("value, expected", [(2, 2.0), (0.5, 0.5), (np.float32(0.25), 0.25), (Fraction(3, 4), 0.75),
                                             (np.int64(7), 7.0)])
def test_positive_floats_are_any_real_number_above_zero(value, expected):
    number = require_positive_float(value, "width", "length")
    assert number == expected and type(number) is float


@pytest.mark.parametrize("value", ["0.5", None, True, np.True_, [1.0], 10**400, Fraction(10**400), 0, -1.0, float("nan"),
                                   float("inf"), 1j])
def test_anything_else_is_refused_by_name_and_kind(value):
    """Strings, None, bools, lists, complex numbers, integers too large for a float (float() raises
    OverflowError), 0, negatives, NaN and inf: a ValueError naming the argument, the kind and the value."""
    with pytest.raises(ValueError, match=r"^width must be a finite length > 0; got "):
        require_positive_float(value, "width", "length")
    with pytest.raises(ValueError, match=r"^friction must be a finite number > 0; got "):
        require_positive_float(value, "friction")


def test_seeds_are_integers_from_zero_and_none_only_where_allowed():
    from ellipgrasp._validate import require_seed

    assert require_seed(0) == 0 and require_seed(np.int64(12), "rng") == 12 and require_seed(None, allow_none=True) is None
    for value in (None, -1, 1.0, True, "3"):
        with pytest.raises(ValueError, match=r"^seed must be an integer >= 0; got "):
            require_seed(value)
    with pytest.raises(ValueError, match=r"^rng must be an integer >= 0; got -2\.$"):
        require_seed(-2, "rng", allow_none=True)


def test_integers_lie_between_their_bounds_both_included():
    from ellipgrasp._validate import require_int, require_positive_int

    assert require_int(1, "count") == 1 and require_int(np.int32(360), "sides", 3, 360) == 360
    assert require_int(3, "sides", 3, 360) == 3 and require_positive_int(1, "rounds") == 1
    assert type(require_int(np.int64(5), "count")) is int
    for value, minimum, maximum, message in ((0, 1, None, "count must be an integer >= 1; got 0."),
                                             (361, 3, 360, "count must be an integer between 3 and 360; got 361."),
                                             (2, 3, 10_000, "count must be an integer between 3 and 10,000; got 2."),
                                             (2.0, 1, None, "count must be an integer >= 1; got 2.0."),
                                             (True, 1, None, "count must be an integer >= 1; got True.")):
        with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
            require_int(value, "count", minimum, maximum)
    with pytest.raises(ValueError, match=r"^count must be an integer >= 1; got 0\.$"):
        require_int(0, "count")
