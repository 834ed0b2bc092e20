"""The shared parameter checks: the value comes back unchanged when allowed, and otherwise one
line names the parameter, the value and what is allowed."""

from __future__ import annotations

import math
import re

import pytest

from piezoscan.validation import (
    MAX_SAMPLES,
    SHAPER_DAMPING,
    UNDERDAMPED,
    Interval,
    check_choice,
    check_finite,
    check_int_range,
    check_ordered,
    check_positive,
    check_range,
    check_sample_count,
    interval_text,
)


@pytest.mark.parametrize(
    ("value", "message"),
    [(math.nan, r"x = nan must be finite"), (math.inf, r"x = inf must be finite"),
     ("abc", r"x = 'abc' is not a number"), (None, r"x = None is not a number")],
)
def test_check_finite_names_the_parameter_and_the_value(value, message):
    with pytest.raises(ValueError, match=f"^{message}$"):
        check_finite("x", value)


def test_check_finite_returns_a_float():
    assert check_finite("x", 3) == 3.0 and isinstance(check_finite("x", 3), float)


@pytest.mark.parametrize(
    ("low_open", "high_open", "inside", "outside", "text"),
    [(False, False, (0.0, 1.0), (-1e-300, 1.0 + 1e-15), "[0, 1]"),
     (True, True, (1e-300, 1.0 - 1e-16), (0.0, 1.0), "(0, 1)"),
     (False, True, (0.0,), (1.0,), "[0, 1)")],
)
def test_range_bounds_open_and_closed(low_open, high_open, inside, outside, text):
    interval = Interval(0.0, 1.0, low_open, high_open)
    assert interval.text() == interval_text(0.0, 1.0, low_open, high_open) == text
    for v in inside:
        assert interval.contains(v)
        assert check_range("z", v, 0.0, 1.0, low_open=low_open, high_open=high_open) == v
    for v in outside:
        assert not interval.contains(v)
        with pytest.raises(ValueError, match=rf"^z = {v!r} is outside {re.escape(text)}$"):
            interval.check("z", v)


def test_damping_ranges_of_the_stage_and_the_shapers():
    # A stage mode must be underdamped; a shaper may be designed for an undamped mode.
    assert not UNDERDAMPED.contains(0.0) and SHAPER_DAMPING.contains(0.0)
    assert not UNDERDAMPED.contains(1.0) and not SHAPER_DAMPING.contains(1.0)


def test_positive_ordered_choice_and_integer_checks():
    assert check_positive("f", 2.5) == 2.5
    with pytest.raises(ValueError, match=r"^f = 0\.0 is outside \(0, inf\]$"):
        check_positive("f", 0.0)
    assert check_ordered("lo", -1.0, "hi", 2.0) == (-1.0, 2.0)
    with pytest.raises(ValueError, match=r"^hi = 1 must be greater than lo = 1$"):
        check_ordered("lo", 1.0, "hi", 1.0)
    assert check_choice("kind", "zvd", ("zv", "zvd")) == "zvd"
    with pytest.raises(ValueError, match=r"^kind = 'zvds' is not one of 'zv', 'zvd'$"):
        check_choice("kind", "zvds", ("zv", "zvd"))
    assert check_int_range("n", 4.0, 1, 8) == 4
    for bad in (True, 2.5, "3"):
        with pytest.raises(ValueError, match=r"must be an integer in \[1, 8\]$"):
            check_int_range("n", bad, 1, 8)
    with pytest.raises(ValueError, match=r"^n = 9 is outside \[1, 8\]$"):
        check_int_range("n", 9, 1, 8)


def test_sample_count_is_duration_times_rate_up_to_the_cap():
    assert check_sample_count("d", 0.1, "fs", 50e3) == 5000
    assert check_sample_count("d", MAX_SAMPLES / 50e3, "fs", 50e3) == MAX_SAMPLES
    with pytest.raises(ValueError, match=r"^d = 2001 s at fs = 50000 Hz is 1e\+08 samples; "
                                         r"at most 1e\+08 per record$"):
        check_sample_count("d", 2001.0, "fs", 50e3)
