"""machine.checks: the one integer/number checker, its messages named after the parameter."""

import numpy as np
import pytest

from machine.checks import check_int, check_number
from machine.errors import ConfigError, InputError


@pytest.mark.parametrize("kw,value,msg", [
    (dict(lo=1), 0, "lanes must be a positive integer, not 0"),
    (dict(lo=0), -1, "lanes must be a non-negative integer, not -1"),
    (dict(lo=2), 1, "lanes must be an integer of at least 2, not 1"),
    (dict(lo=1, hi=7), 8, "lanes must be an integer in 1..7, not 8"),
    (dict(hi=3), 4, "lanes must be an integer of at most 3, not 4"),
    (dict(), 1.5, "lanes must be an integer, not 1.5"),
    (dict(lo=1), True, "lanes must be a positive integer, not True"),
    (dict(lo=1), "2", "lanes must be a positive integer, not '2'"),
    (dict(lo=1), 2.0, "lanes must be a positive integer, not 2.0"),
])
def test_check_int_refuses_with_the_parameters_name(kw, value, msg):
    with pytest.raises(ConfigError) as e:
        check_int(value, "lanes", **kw)
    assert str(e.value) == msg


def test_check_int_accepts_numpy_integers_and_returns_a_plain_int():
    v = check_int(np.int16(5), "x", 0, 10)
    assert v == 5 and type(v) is int


def test_check_int_raises_the_callers_error_class():
    with pytest.raises(InputError, match="burst steps must be an integer in 0..9"):
        check_int(10, "burst steps", 0, 9, InputError)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), True, "1", 11.0, -0.5])
def test_check_number_refuses_non_finite_bools_strings_and_out_of_range(value):
    with pytest.raises(ConfigError, match=r"speed must be a number in 0..10, not"):
        check_number(value, "speed", 0, 10)


def test_check_number_returns_a_float():
    v = check_number(np.int64(3), "speed", 0, 10)
    assert v == 3.0 and type(v) is float
