"""The shared check of a number a user gives (orchestrator.numbers), against the plain
definition: a finite int or float, never a bool, inside the stated bounds."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from orchestrator.numbers import (
    MAX_SEED,
    MAX_TIME_S,
    MIN_STEP_S,
    nonnegative_time,
    number,
    positive_time,
    seed,
)

anything = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(),
                     st.booleans(), st.text(max_size=3), st.none(),
                     st.lists(st.floats(), max_size=2))
bound = st.one_of(st.none(), st.floats(-1e6, 1e6))


def _accepts(v, lo, hi, lo_open, hi_open, integer):
    if type(v) is bool or not isinstance(v, int if integer else (int, float)):
        return False
    if not math.isfinite(v):
        return False
    if lo is not None and not (lo < v if lo_open else lo <= v):
        return False
    return hi is None or (v < hi if hi_open else v <= hi)


@given(anything, bound, bound, st.booleans(), st.booleans(), st.booleans())
def test_a_value_is_taken_exactly_when_it_is_a_finite_number_in_its_bounds(
        v, lo, hi, lo_open, hi_open, integer):
    want = _accepts(v, lo, hi, lo_open, hi_open, integer)
    try:
        got = number("f.toml: [x] y", v, lo, hi, lo_open=lo_open, hi_open=hi_open,
                     integer=integer)
    except ValueError as exc:
        assert not want
        text = str(exc)
        assert text.startswith("f.toml: [x] y: expected ") and text.endswith(f"got {v!r}")
        assert "\n" not in text
    else:
        assert want and got == v and type(got) is (int if integer else float)


def test_the_error_class_is_the_callers():
    class Mine(ValueError):
        pass

    with pytest.raises(Mine, match=r"where: expected a positive time"):
        positive_time("where", 0.0, error=Mine)


@pytest.mark.parametrize("v", [True, False, math.inf, -math.inf, math.nan, 1e300, 1e-10,
                               MAX_TIME_S * 2, "1", None])
def test_times_out_of_what_ticks_and_alarms_hold_are_refused(v):
    with pytest.raises(ValueError):
        positive_time("t", v)


def test_the_time_bounds_are_inclusive():
    assert positive_time("t", MIN_STEP_S) == MIN_STEP_S
    assert positive_time("t", MAX_TIME_S) == MAX_TIME_S
    assert nonnegative_time("t", 0) == 0.0
    with pytest.raises(ValueError):
        nonnegative_time("t", -1e-300)


@given(st.integers(-2**70, 2**70))
def test_a_seed_is_a_32_bit_unsigned_integer(v):
    if 0 <= v <= MAX_SEED:
        assert seed("s", v) == v
    else:
        with pytest.raises(ValueError, match=r"s: expected an integer in \[0, 4294967295\]"):
            seed("s", v)
