"""`Range`: the declared type and range of an option or config value, and its one sentence."""

import doctest
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

import mbot_lab.ranges
from mbot_lab.ranges import Range


def test_docstring_examples():
    result = doctest.testmod(mbot_lab.ranges)
    assert result.attempted > 0 and result.failed == 0


@given(st.floats(allow_nan=True, allow_infinity=True), st.floats(-10, 10), st.floats(0, 10),
       st.booleans(), st.booleans())
def test_parse_returns_exactly_the_values_in_range(value, low, width, low_open, high_open):
    r = Range(float, min=low, max=low + width, min_open=low_open, max_open=high_open)
    inside = (math.isfinite(value) and (value > low if low_open else value >= low)
              and (value < low + width if high_open else value <= low + width))
    try:
        assert r.parse(repr(value)) == value and inside
    except ValueError as exc:
        assert not inside
        assert str(exc).startswith(f"must be {r.describe()} (got ")


@pytest.mark.parametrize("text", ["1.5", "1e3", "nan", "", "two", "True"])
def test_an_integer_range_takes_only_integers(text):
    with pytest.raises(ValueError, match=r"^must be an integer ≥ 1 \(got '"):
        Range(int, min=1).parse(text)


def test_booleans_are_not_numbers():
    assert not Range(int, min=0).contains(True)
    assert Range(int, min=0).problem(False) == "must be an integer ≥ 0 (got False)"


@pytest.mark.parametrize("r, text", [
    (Range(float), "a finite number"),
    (Range(int), "an integer"),
    (Range(float, max=5.0, max_open=True), "a finite number < 5"),
    (Range(float, min=0.0, max=0.5, min_open=True), "a number in (0, 0.5]"),
    (Range(str, choices=("deg/s", "rad/s")), "'deg/s' or 'rad/s'"),
])
def test_descriptions(r, text):
    assert r.describe() == text
