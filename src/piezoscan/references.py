"""Desired trajectories of the experiments (SI: m, s).

Every function takes a time vector and returns the desired displacement at those times. The
paper's figure time axes were lost (MATH.md section 8); the frequencies chosen for the paper's
experiments are documented in :mod:`piezoscan.paper`.
"""

from __future__ import annotations

import numpy as np

from .validation import check_ordered, check_positive, check_sample_count


def time_vector(duration: float, sample_rate_hz: float) -> np.ndarray:
    """Sample times 0, 1/fs, ... up to (not including) ``duration`` s."""
    n = check_sample_count("duration", duration, "sample_rate_hz", sample_rate_hz)
    return np.arange(n) / float(sample_rate_hz)


def _levels(low: float, high: float) -> tuple[float, float]:
    return check_ordered("low", low, "high", high)


def triangle(t: np.ndarray, frequency_hz: float, low: float, high: float) -> np.ndarray:
    """Triangle wave between ``low`` and ``high`` (m), starting at ``low`` and rising."""
    f = check_positive("frequency_hz", frequency_hz)
    lo, hi = _levels(low, high)
    phase = np.mod(np.asarray(t, dtype=float) * f, 1.0)
    return lo + (hi - lo) * (1.0 - np.abs(2.0 * phase - 1.0))


def sine(t: np.ndarray, frequency_hz: float, low: float, high: float) -> np.ndarray:
    """Sine between ``low`` and ``high`` (m), starting at ``low`` (a cosine from its trough)."""
    f = check_positive("frequency_hz", frequency_hz)
    lo, hi = _levels(low, high)
    t = np.asarray(t, dtype=float)
    return lo + 0.5 * (hi - lo) * (1.0 - np.cos(2.0 * np.pi * f * t))


def square(t: np.ndarray, frequency_hz: float, low: float, high: float) -> np.ndarray:
    """Square wave: ``high`` for the first half period, then ``low`` (m)."""
    f = check_positive("frequency_hz", frequency_hz)
    lo, hi = _levels(low, high)
    phase = np.mod(np.asarray(t, dtype=float) * f, 1.0)
    return np.where(phase < 0.5, hi, lo)


def square_edges(t: np.ndarray, frequency_hz: float) -> np.ndarray:
    """Times of the edges of :func:`square` inside ``t`` (s), the first at t = 0."""
    f = check_positive("frequency_hz", frequency_hz)
    t = np.asarray(t, dtype=float)
    return np.arange(0.0, t[-1] + 0.5 / f, 0.5 / f)[: int(np.floor(t[-1] * 2 * f)) + 1]


def multisine(
    t: np.ndarray,
    frequencies_hz: tuple[float, ...],
    amplitudes: tuple[float, ...],
    low: float,
    high: float,
) -> np.ndarray:
    """Sum of cosines at incommensurate frequencies rescaled to [low, high]: a non-periodic path.

    Each component starts at its trough, so the path starts at rest at ``low`` when ``t[0]`` = 0
    and rises smoothly.
    """
    if len(frequencies_hz) != len(amplitudes) or not frequencies_hz:
        raise ValueError("frequencies_hz and amplitudes must be non-empty and of equal length")
    lo, hi = _levels(low, high)
    t = np.asarray(t, dtype=float)
    s = np.zeros_like(t)
    for f, a in zip(frequencies_hz, amplitudes, strict=True):
        s += check_positive("amplitude", a) * (1.0 - np.cos(2.0 * np.pi * check_positive(
            "frequency_hz", f) * t))
    return lo + (hi - lo) * (s - s.min()) / (s.max() - s.min())


def concatenate(*pieces: np.ndarray) -> np.ndarray:
    """Join trajectory pieces end to end."""
    return np.concatenate([np.asarray(p, dtype=float) for p in pieces])
