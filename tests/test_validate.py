"""The argument checks every public entry point shares: what they accept, and their messages."""

import re
import warnings
from fractions import Fraction

import numpy as np
import pytest

from ellipgrasp._validate import as_float_array, broadcast_or_raise, require_choice, require_finite, require_positive_float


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


ARRAY_REFUSALS = [
    (np.ma.masked_array([1.0]), "x must be a plain array of real numbers; got a masked array (use .filled())."),
    (None, "x must be an array of real numbers; got None."),
    ([1.0, [True]], "x must be an array of real numbers; got booleans."),
    ((1, 2, np.bool_(False)), "x must be an array of real numbers; got booleans."),
    ([[1.0, 2.0], [1.0]], "x must be a rectangular array of real numbers; got a ragged or invalid list."),
    (np.array([1 + 1j]), "x must be an array of real numbers; got complex numbers."),
    (np.array(["a"]), "x must be an array of real numbers; got strings."),
    (np.array([b"a"]), "x must be an array of real numbers; got bytes."),
    (np.array([np.datetime64("2026")]), "x must be an array of real numbers; got datetimes."),
    (np.array([np.timedelta64(1, "s")]), "x must be an array of real numbers; got time deltas."),
    (np.zeros(2, dtype=[("a", float)]), "x must be an array of real numbers; got raw records."),
    (np.array([True]), "x must be an array of real numbers; got booleans."),
    ([object()], "x must be an array of real numbers; got an element of type object."),
    (np.array([2**70, True], dtype=object), "x must be an array of real numbers; got an element of type bool."),
    ([10**400], "x must hold numbers that float64 can represent (|x| < 1.8e308); got an integer with 401 digits."),
]


@pytest.mark.parametrize("value, message", ARRAY_REFUSALS)
def test_what_is_not_an_array_of_real_numbers_is_refused_by_kind(value, message):
    with pytest.raises(ValueError) as refused:
        as_float_array(value, "x")
    assert str(refused.value) == message


def test_real_numbers_of_every_kind_become_float64():
    """Python ints beyond int64 (an object array), small integer dtypes, nested tuples; a long double
    beyond float64 becomes inf without a numpy overflow warning (require_finite names it after)."""
    for value, expected in [([10**300, 2], [1e300, 2.0]), (np.array([3, -4], dtype=np.int8), [3.0, -4.0]),
                            (((1, 2), (3, 4)), [[1.0, 2.0], [3.0, 4.0]]), (np.uint16(7), 7.0)]:
        array = as_float_array(value, "x")
        assert array.dtype == np.float64
        np.testing.assert_array_equal(array, expected)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        huge = as_float_array(np.array([1e308], dtype=np.longdouble) * 10, "x")
    assert huge.dtype == np.float64 and np.isinf(huge[0])
    with pytest.raises(ValueError) as refused:
        require_finite(huge, "x")
    assert str(refused.value) == "x must be finite; got NaN or inf."
    assert require_finite(np.array([1.0, -2.0]), "x").tolist() == [1.0, -2.0]


def test_a_choice_is_one_of_the_listed_strings():
    assert require_choice("b", "mode", iter(["a", "b"])) == "b"
    for value in [3, "c", None, ["a"]]:
        with pytest.raises(ValueError) as refused:
            require_choice(value, "mode", ["a", "b"])
        assert str(refused.value) == f"mode must be one of 'a' | 'b'; got {value!r}."


def test_broadcasting_says_the_expected_form_and_both_shapes():
    """A (3,) array broadcasts to (2, 3) (a read-only view of the same numbers); to (2, 4) it cannot."""
    out = broadcast_or_raise(np.arange(3.0), (2, 3), "center", "shape")
    assert out.shape == (2, 3) and out.tolist() == [[0.0, 1.0, 2.0]] * 2
    with pytest.raises(ValueError) as refused:
        broadcast_or_raise(np.arange(3.0), (2, 4), "center", "the batch shape")
    assert str(refused.value) == "center must be broadcastable to the batch shape (2, 4); got (3,)."
