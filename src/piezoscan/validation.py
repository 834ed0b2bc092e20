"""Parameter checks shared by every block: one-line errors naming the parameter.

Every public parameter set is validated on construction with these helpers, so a bad value
fails where it is given, with a message that names the parameter, the value and what is
allowed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def check_finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise ``ValueError`` if it is NaN or infinite.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    value : float
        Value to check: anything ``float()`` converts (else "is not a number").

    Returns
    -------
    float
        The value.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} is not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} = {value!r} must be finite")
    return v


def check_range(
    name: str,
    value: float,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Return ``value`` if it is finite and inside the interval, else raise ``ValueError``.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    value : float
        Value to check, first as :func:`check_finite` does.
    low, high : float
        Interval bounds (infinite bounds are allowed).
    low_open, high_open : bool
        Whether the bounds are excluded.

    Returns
    -------
    float
        The value.
    """
    v = check_finite(name, value)
    interval = Interval(low, high, low_open, high_open)
    if not interval.contains(v):
        raise ValueError(f"{name} = {value!r} is outside {interval.text()}")
    return v


def interval_text(low: float, high: float, low_open: bool = False, high_open: bool = False) -> str:
    """An interval as people write it: ``[0, 1)``, ``(0, inf]``."""
    lb = "(" if low_open else "["
    hb = ")" if high_open else "]"
    return f"{lb}{low:g}, {high:g}{hb}"


def check_ordered(low_name: str, low: float, high_name: str, high: float) -> tuple[float, float]:
    """Return ``(low, high)`` if both are finite and ``high > low``, else raise ``ValueError``."""
    lo = check_finite(low_name, low)
    hi = check_finite(high_name, high)
    if hi <= lo:
        raise ValueError(f"{high_name} = {high:g} must be greater than {low_name} = {low:g}")
    return lo, hi


def check_positive(name: str, value: float) -> float:
    """Return ``value`` if it is finite and strictly positive, else raise ``ValueError``."""
    return check_range(name, value, 0.0, math.inf, low_open=True)


def check_int_range(name: str, value: int, low: int, high: int) -> int:
    """Return ``value`` if it is an integer in ``[low, high]``, else raise ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, int | float) or int(value) != value:
        raise ValueError(f"{name} = {value!r} must be an integer in [{low}, {high}]")
    v = int(value)
    if not low <= v <= high:
        raise ValueError(f"{name} = {value!r} is outside [{low}, {high}]")
    return v


def check_choice(name: str, value: str, choices: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise ``ValueError``."""
    if value not in choices:
        allowed = ", ".join(repr(c) for c in choices)
        raise ValueError(f"{name} = {value!r} is not one of {allowed}")
    return value


MAX_SAMPLES = 100_000_000
"""Most samples one record may hold (1e8: 2000 s at 50 kHz, 0.8 GB per signal column)."""


def check_sample_count(
    duration_name: str, duration: float, rate_name: str, rate: float
) -> int:
    """Number of samples of ``duration`` s at ``rate`` Hz, or ``ValueError`` past MAX_SAMPLES.

    Parameters
    ----------
    duration_name, rate_name : str
        Parameter names used in the message.
    duration, rate : float
        Record length (s) and sample rate (Hz), both finite and > 0.
    """
    d = check_positive(duration_name, duration)
    fs = check_positive(rate_name, rate)
    n = d * fs
    if n > MAX_SAMPLES:
        raise ValueError(
            f"{duration_name} = {duration:g} s at {rate_name} = {rate:g} Hz is {n:.3g} samples; "
            f"at most {MAX_SAMPLES:.0e} per record"
        )
    return int(round(n))


@dataclass(frozen=True)
class Interval:
    """A named range of a parameter, used by the dataclasses and the scenario schema alike."""

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False

    def contains(self, v: float) -> bool:
        """Whether the number ``v`` lies inside."""
        bad_low = v <= self.low if self.low_open else v < self.low
        bad_high = v >= self.high if self.high_open else v > self.high
        return not (bad_low or bad_high)

    def check(self, name: str, value: float) -> float:
        """``value`` if it is finite and inside, else ``ValueError`` (:func:`check_range`)."""
        return check_range(name, value, self.low, self.high,
                           low_open=self.low_open, high_open=self.high_open)

    def text(self) -> str:
        """The interval as people write it, e.g. ``(0, 1)``."""
        return interval_text(self.low, self.high, self.low_open, self.high_open)


UNDERDAMPED = Interval(0.0, 1.0, low_open=True, high_open=True)
"""Damping ratio of a stage mode: underdamped, (0, 1)."""
SHAPER_DAMPING = Interval(0.0, 1.0, high_open=True)
"""Damping ratio a shaper can be designed for, [0, 1) (an undamped mode included)."""
SUBSTEPS = (1, 1024)
"""Most midpoint sub-steps of the Bouc-Wen integration along one voltage jump (integers)."""

