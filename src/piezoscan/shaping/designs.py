"""Shaper designs: ZV, ZVD, ZVDD and EI impulse sequences, and the registry that names them.

Each design is a pure function ``f(frequency_hz, damping) -> (amplitudes, times_s)`` for the
mode ``G(s) = wn^2 / (s^2 + 2 zeta wn s + wn^2)``, ``wn = 2 pi frequency_hz`` (the *undamped*
natural frequency). :data:`SHAPERS` maps each name to its design and :func:`design` reaches a
design by name. The paper's shaper (MATH.md section 5, "ZVDS") is :func:`zvd`.
"""

from __future__ import annotations

import inspect
import math
import textwrap
from collections.abc import Callable

import numpy as np

from .checks import check_damping, check_frequency

__all__ = [
    "EI_VIBRATION_TOLERANCE",
    "SHAPERS",
    "Shaper",
    "damped_period",
    "design",
    "ei",
    "zv",
    "zvd",
    "zvdd",
]

#: Vibration tolerance of the :func:`ei` shaper (5 %).
EI_VIBRATION_TOLERANCE = 0.05

Shaper = tuple[np.ndarray, np.ndarray]
"""An impulse sequence ``(amplitudes, times_s)``."""

Design = Callable[[float, float], Shaper]
"""A shaper design ``f(frequency_hz, damping) -> (amplitudes, times_s)``."""

_SINGER_SEERING = """
N. C. Singer, W. P. Seering, "Preshaping command inputs to reduce system vibration",
J. Dyn. Sys., Meas., Control 112(1), 76-82 (1990).
"""

_SECTIONS = """
Parameters
----------
frequency_hz : float
    Undamped natural frequency of the mode in Hz, finite and > 0.
damping : float
    Damping ratio of the mode, in [0, 1).

Returns
-------
amplitudes : numpy.ndarray
{amplitudes}
times_s : numpy.ndarray
{times}

Raises
------
ValueError
    If ``frequency_hz`` or ``damping`` is out of range.

References
----------
{references}
"""


def _documented(
    summary: str, amplitudes: str, times: str, references: str
) -> Callable[[Design], Design]:
    """A decorator that gives a design the numpydoc docstring every design shares.

    Parameters
    ----------
    summary : str
        The docstring up to the Parameters section (summary line and any description).
    amplitudes, times : str
        What the design returns as ``amplitudes`` and ``times_s``.
    references : str
        The References section.

    Returns
    -------
    callable
        Sets the design's ``__doc__`` and returns the design.
    """

    def entry(text: str) -> str:
        return textwrap.indent(inspect.cleandoc(text), "    ")

    doc = (
        inspect.cleandoc(summary)
        + "\n"
        + _SECTIONS.format(
            amplitudes=entry(amplitudes),
            times=entry(times),
            references=inspect.cleandoc(references),
        )
    )

    def decorate(fn: Design) -> Design:
        fn.__doc__ = doc
        return fn

    return decorate


def damped_period(frequency_hz: float, damping: float) -> float:
    """Damped period of a second-order mode, ``Td = 2 pi / wd = 1 / (f sqrt(1 - zeta^2))``.

    The one formula of the package: :attr:`piezoscan.stage.StageParams.damped_period` and the
    designs' impulse times both use it.

    Parameters
    ----------
    frequency_hz : float
        Undamped natural frequency ``f = wn / (2 pi)`` in Hz, finite and > 0.
    damping : float
        Damping ratio ``zeta``, in [0, 1).

    Returns
    -------
    float
        ``Td`` in s.

    Raises
    ------
    ValueError
        If ``frequency_hz`` or ``damping`` is out of range.
    """
    frequency_hz = check_frequency("frequency_hz", frequency_hz)
    damping = check_damping("damping", damping)
    return 1.0 / (frequency_hz * math.sqrt(1.0 - damping * damping))


def _damped_terms(frequency_hz: float, damping: float) -> tuple[float, float]:
    """Return ``(K, Td)``: the per-half-period decay ratio and the damped period in s."""
    k = math.exp(-damping * math.pi / math.sqrt(1.0 - damping * damping))
    return k, damped_period(frequency_hz, damping)


def _binomial_shaper(frequency_hz: float, damping: float, order: int) -> Shaper:
    """Zero-vibration shaper with ``order`` derivative constraints: (1 + K z)^(order+1)."""
    frequency_hz = check_frequency("frequency_hz", frequency_hz)
    damping = check_damping("damping", damping)
    k, td = _damped_terms(frequency_hz, damping)
    n = order + 1
    coeff = np.array([math.comb(n, i) * k**i for i in range(n + 1)], dtype=np.float64)
    amplitudes = coeff / (1.0 + k) ** n
    times = 0.5 * td * np.arange(n + 1, dtype=np.float64)
    return amplitudes, times


_BINOMIAL_TERMS = """

    ``K = exp(-zeta pi / sqrt(1 - zeta^2))`` is the decay ratio per half damped period,
    ``Td = 2 pi / (wn sqrt(1 - zeta^2))`` the damped period, ``wn = 2 pi frequency_hz``.
"""


def _binomial_text(order: int) -> tuple[str, str]:
    """The amplitudes and times of :func:`_binomial_shaper` as its docstring writes them."""
    n = order + 1
    powers = ["1", "K"] + [f"K^{i}" for i in range(2, n + 1)]
    coeff = [f"{math.comb(n, i)}{p}" if 0 < i < n else p for i, p in enumerate(powers)]
    den = "(1 + K)" if n == 1 else f"(1 + K)^{n}"
    times = ["0", "Td/2", "Td"] + [f"{i} Td/2" for i in range(3, n + 1)]
    amplitudes = f"``[{', '.join(coeff)}] / {den}``; they sum to 1."
    return amplitudes, f"``[{', '.join(times[: n + 1])}]`` in s."


def _binomial_design(order: int, name: str, summary: str) -> Design:
    """The zero-vibration design ``name`` with ``order`` derivative constraints.

    Parameters
    ----------
    order : int
        Derivative constraints: 0 for ZV, 1 for ZVD, 2 for ZVDD (``order + 2`` impulses).
    name : str
        The design's name (its ``__name__`` and key in :data:`SHAPERS`).
    summary : str
        The start of its docstring; the rest is written from ``order``.

    Returns
    -------
    callable
        ``f(frequency_hz, damping) -> (amplitudes, times_s)``.
    """

    def shaper(frequency_hz: float, damping: float) -> Shaper:
        return _binomial_shaper(frequency_hz, damping, order)

    shaper.__name__ = shaper.__qualname__ = name
    amplitudes, times = _binomial_text(order)
    return _documented(summary + _BINOMIAL_TERMS, amplitudes, times, _SINGER_SEERING)(shaper)


zv = _binomial_design(
    0, "zv", "Zero-vibration (ZV) shaper: two impulses half a damped period apart."
)
zvd = _binomial_design(
    1,
    "zvd",
    """Zero-vibration-derivative (ZVD) shaper, the paper's "ZVDS" (MATH.md section 5).

    Three impulses whose residual vibration and its derivative with respect to frequency both
    vanish at the design point. The amplitudes ``[1, 2K, K^2] / (1 + K)^2`` are the paper's
    fragment ``[1, 2K, K^2] / (1 + 2K + K^2)``; the shaper delays the command by one damped
    period ``Td``.""",
)
zvdd = _binomial_design(
    2, "zvdd", "Zero-vibration-double-derivative (ZVDD) shaper: four impulses, binomial in K."
)


@_documented(
    """Extra-insensitive (EI) shaper, vibration tolerance ``Vtol = 5 %``.

    Three impulses that accept ``Vtol`` of residual vibration at the design frequency in
    exchange for a much wider band of low vibration: the sensitivity curve has a hump of
    height ``Vtol`` at the design frequency and two zeros on either side of it, and stays
    below ``Vtol`` over roughly +-20 % of frequency.

    Uses the standard closed form. For an undamped mode it is exact (Singhose, Seering and
    Singer 1994): amplitudes ``(1 + Vtol)/4, (1 - Vtol)/2, (1 + Vtol)/4`` at ``0, T/2, T``.
    For a damped mode the amplitudes are weighted by the decay ratio ``K`` per half period,
    exactly as ZVD's are, and normalised::

        A = [(1 + Vtol)/4, K (1 - Vtol)/2, K^2 (1 + Vtol)/4] / sum,   t = [0, Td/2, Td]

    (the same approximation as Klipper's ``klippy/extras/shaper_defs.py``). It keeps the
    shape of the curve, but with damping its hump is lower than ``Vtol``: the residual
    vibration at the design point is ``Vtol K^2 / sum`` (0.0432 at zeta = 0.045), and the
    band below ``Vtol`` is slightly wider than in the undamped case.
    """,
    amplitudes="Three amplitudes that sum to 1.",
    times="``[0, Td/2, Td]`` in s.",
    references="""
    W. Singhose, W. Seering, N. Singer, "Residual vibration reduction using vector diagrams
    to generate shaped inputs", J. Mech. Design 116(2), 654-659 (1994).
    W. Singhose, "Command shaping for flexible systems: a review of the first 50 years",
    Int. J. Precis. Eng. Manuf. 10(4), 153-168 (2009).
    """,
)
def ei(frequency_hz: float, damping: float) -> Shaper:
    frequency_hz = check_frequency("frequency_hz", frequency_hz)
    damping = check_damping("damping", damping)
    k, td = _damped_terms(frequency_hz, damping)
    v = EI_VIBRATION_TOLERANCE
    raw = np.array([0.25 * (1.0 + v), 0.5 * (1.0 - v) * k, 0.25 * (1.0 + v) * k * k])
    return raw / raw.sum(), np.array([0.0, 0.5 * td, td])


#: Registry of shaper designs, ``name -> f(frequency_hz, damping) -> (amplitudes, times_s)``:
#: the one list of shaper names (:data:`piezoscan.loop.SHAPER_NAMES` is ``"none"`` and these).
SHAPERS: dict[str, Design] = {
    "zv": zv,
    "zvd": zvd,
    "zvdd": zvdd,
    "ei": ei,
}


def design(name: str, frequency_hz: float, damping: float) -> Shaper:
    """Design a shaper from the :data:`SHAPERS` registry by name.

    Parameters
    ----------
    name : str
        A key of :data:`SHAPERS`: ``"zv"``, ``"zvd"``, ``"zvdd"`` or ``"ei"``.
    frequency_hz, damping : float
        The mode, as for each design: undamped natural frequency in Hz (finite, > 0) and
        damping ratio in [0, 1).

    Returns
    -------
    amplitudes, times_s : numpy.ndarray
        The impulse sequence; amplitudes sum to 1, times in s start at 0.

    Raises
    ------
    ValueError
        For an unknown ``name`` (the message lists the allowed names) or out-of-range
        parameters.
    """
    try:
        shaper = SHAPERS[name]
    except (KeyError, TypeError):
        allowed = ", ".join(repr(n) for n in SHAPERS)
        raise ValueError(f"name = {name!r} is not a known shaper; allowed: {allowed}") from None
    return shaper(frequency_hz, damping)
