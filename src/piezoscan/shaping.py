"""Input shapers: pure shaper definitions, residual vibration, digitising and a FIR runtime.

An input shaper is a short sequence of impulses ``(amplitudes, times_s)`` whose convolution
with a command cancels the residual vibration of a lightly damped second-order mode

    G(s) = wn^2 / (s^2 + 2 zeta wn s + wn^2),        wn = 2 pi frequency_hz.

``frequency_hz`` is always the *undamped* natural frequency; the damped frequency is
``wd = wn sqrt(1 - zeta^2)`` and the damped period ``Td = 2 pi / wd``.

The module is in three layers:

* shaper definitions (:func:`zv`, :func:`zvd`, :func:`zvdd`, :func:`ei`), each a pure function
  of ``(frequency_hz, damping)``, collected in the registry :data:`SHAPERS` and reached by name
  through :func:`design`;
* analysis: :func:`residual_vibration` (Singer-Seering closed form), its sweeps
  :func:`residual_vibration_curve` and :func:`worst_residual_vibration`, and
  :func:`taps_residual_vibration` for a shaper digitised by :func:`digitize`;
* runtime: the compiled FIR kernel :func:`fir_step` and the stateful :class:`InputShaper`.

The paper's shaper (MATH.md section 5, "ZVDS") is :func:`zvd`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.signal import lfilter

from ._jit import njit

__all__ = [
    "SHAPERS",
    "EI_VIBRATION_TOLERANCE",
    "InputShaper",
    "design",
    "digitize",
    "ei",
    "fir_step",
    "residual_vibration",
    "residual_vibration_curve",
    "taps_residual_vibration",
    "worst_residual_vibration",
    "zv",
    "zvd",
    "zvdd",
]

#: Vibration tolerance of the :func:`ei` shaper (5 %).
EI_VIBRATION_TOLERANCE = 0.05

#: Impulse positions closer than this (in samples) to a sample are put on that sample by
#: :func:`digitize`, so that round-off in ``t * fs`` does not create 1e-15-sized extra taps.
_SNAP_SAMPLES = 1e-9

Shaper = tuple[np.ndarray, np.ndarray]

# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------


def _as_real(name: str, value: object) -> float:
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} is not a real number") from None


def _check_frequency(name: str, value: object) -> float:
    v = _as_real(name, value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} = {v!r} is outside (0, inf): it must be finite and > 0")
    return v


def _check_damping(name: str, value: object) -> float:
    v = _as_real(name, value)
    if not (math.isfinite(v) and 0.0 <= v < 1.0):
        raise ValueError(f"{name} = {v!r} is outside [0, 1)")
    return v


def _check_impulses(amplitudes: object, times_s: object) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(amplitudes, dtype=np.float64)
    t = np.asarray(times_s, dtype=np.float64)
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"amplitudes must be a non-empty 1-D array, got shape {a.shape}")
    if t.shape != a.shape:
        raise ValueError(
            f"times_s must have the same shape as amplitudes {a.shape}, got shape {t.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise ValueError("amplitudes must all be finite")
    if not np.all(np.isfinite(t)):
        raise ValueError("times_s must all be finite")
    return a, t


def _damped_terms(frequency_hz: float, damping: float) -> tuple[float, float]:
    """Return ``(K, Td)``: the per-half-period decay ratio and the damped period in s."""
    root = math.sqrt(1.0 - damping * damping)
    k = math.exp(-damping * math.pi / root)
    td = 1.0 / (frequency_hz * root)  # = 2 pi / (wn sqrt(1 - zeta^2))
    return k, td


# --------------------------------------------------------------------------------------------
# shaper definitions
# --------------------------------------------------------------------------------------------


def _binomial_shaper(frequency_hz: float, damping: float, order: int) -> Shaper:
    """Zero-vibration shaper with ``order`` derivative constraints: (1 + K z)^(order+1)."""
    frequency_hz = _check_frequency("frequency_hz", frequency_hz)
    damping = _check_damping("damping", damping)
    k, td = _damped_terms(frequency_hz, damping)
    n = order + 1
    coeff = np.array([math.comb(n, i) * k**i for i in range(n + 1)], dtype=np.float64)
    amplitudes = coeff / (1.0 + k) ** n
    times = 0.5 * td * np.arange(n + 1, dtype=np.float64)
    return amplitudes, times


def zv(frequency_hz: float, damping: float) -> Shaper:
    """Zero-vibration (ZV) shaper: two impulses half a damped period apart.

    Parameters
    ----------
    frequency_hz : float
        Undamped natural frequency of the mode in Hz, finite and > 0.
    damping : float
        Damping ratio of the mode, in [0, 1).

    Returns
    -------
    amplitudes : numpy.ndarray
        ``[1, K] / (1 + K)`` with ``K = exp(-zeta pi / sqrt(1 - zeta^2))``; they sum to 1.
    times_s : numpy.ndarray
        ``[0, Td/2]`` in s, ``Td = 2 pi / (wn sqrt(1 - zeta^2))``.

    Raises
    ------
    ValueError
        If ``frequency_hz`` or ``damping`` is out of range.

    References
    ----------
    N. C. Singer, W. P. Seering, "Preshaping command inputs to reduce system vibration",
    J. Dyn. Sys., Meas., Control 112(1), 76-82 (1990).
    """
    return _binomial_shaper(frequency_hz, damping, order=0)


def zvd(frequency_hz: float, damping: float) -> Shaper:
    """Zero-vibration-derivative (ZVD) shaper, the paper's "ZVDS" (MATH.md section 5).

    Three impulses whose residual vibration and its derivative with respect to frequency both
    vanish at the design point.

    Parameters
    ----------
    frequency_hz : float
        Undamped natural frequency of the mode in Hz, finite and > 0.
    damping : float
        Damping ratio of the mode, in [0, 1).

    Returns
    -------
    amplitudes : numpy.ndarray
        ``[1, 2K, K^2] / (1 + K)^2`` (= ``[1, 2K, K^2] / (1 + 2K + K^2)``, the paper's
        fragment), ``K = exp(-zeta pi / sqrt(1 - zeta^2))``; they sum to 1.
    times_s : numpy.ndarray
        ``[0, Td/2, Td]`` in s, ``Td = 2 pi / (wn sqrt(1 - zeta^2))``, ``wn = 2 pi frequency_hz``.
        The shaper delays the command by one damped period.

    Raises
    ------
    ValueError
        If ``frequency_hz`` or ``damping`` is out of range.

    References
    ----------
    Singer and Seering (1990), see :func:`zv`.
    """
    return _binomial_shaper(frequency_hz, damping, order=1)


def zvdd(frequency_hz: float, damping: float) -> Shaper:
    """Zero-vibration-double-derivative (ZVDD) shaper: four impulses, binomial in K.

    Parameters
    ----------
    frequency_hz : float
        Undamped natural frequency of the mode in Hz, finite and > 0.
    damping : float
        Damping ratio of the mode, in [0, 1).

    Returns
    -------
    amplitudes : numpy.ndarray
        ``[1, 3K, 3K^2, K^3] / (1 + K)^3``; they sum to 1.
    times_s : numpy.ndarray
        ``[0, Td/2, Td, 3 Td/2]`` in s.

    Raises
    ------
    ValueError
        If ``frequency_hz`` or ``damping`` is out of range.

    References
    ----------
    Singer and Seering (1990), see :func:`zv`.
    """
    return _binomial_shaper(frequency_hz, damping, order=2)


def ei(frequency_hz: float, damping: float) -> Shaper:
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

    Parameters
    ----------
    frequency_hz : float
        Undamped natural frequency of the mode in Hz, finite and > 0.
    damping : float
        Damping ratio of the mode, in [0, 1).

    Returns
    -------
    amplitudes : numpy.ndarray
        Three amplitudes that sum to 1.
    times_s : numpy.ndarray
        ``[0, Td/2, Td]`` in s.

    Raises
    ------
    ValueError
        If ``frequency_hz`` or ``damping`` is out of range.

    References
    ----------
    W. Singhose, W. Seering, N. Singer, "Residual vibration reduction using vector diagrams
    to generate shaped inputs", J. Mech. Design 116(2), 654-659 (1994).
    W. Singhose, "Command shaping for flexible systems: a review of the first 50 years",
    Int. J. Precis. Eng. Manuf. 10(4), 153-168 (2009).
    """
    frequency_hz = _check_frequency("frequency_hz", frequency_hz)
    damping = _check_damping("damping", damping)
    k, td = _damped_terms(frequency_hz, damping)
    v = EI_VIBRATION_TOLERANCE
    raw = np.array([0.25 * (1.0 + v), 0.5 * (1.0 - v) * k, 0.25 * (1.0 + v) * k * k])
    return raw / raw.sum(), np.array([0.0, 0.5 * td, td])


#: Registry of shaper definitions, ``name -> f(frequency_hz, damping) -> (amplitudes, times_s)``.
SHAPERS: dict[str, Callable[[float, float], Shaper]] = {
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
        One of ``"zv"``, ``"zvd"``, ``"zvdd"``, ``"ei"``.
    frequency_hz : float
        Undamped natural frequency of the mode in Hz, finite and > 0.
    damping : float
        Damping ratio of the mode, in [0, 1).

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


# --------------------------------------------------------------------------------------------
# residual vibration
# --------------------------------------------------------------------------------------------


def _residual(a: np.ndarray, t: np.ndarray, wn: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """Vectorised closed form; ``wn`` and ``zeta`` broadcast together, impulses on a new axis.

    ``exp(-zeta wn t_last) exp(zeta wn t_i)`` is evaluated as ``exp(-zeta wn (t_last - t_i))``,
    which cannot overflow.
    """
    wn, zeta = np.broadcast_arrays(np.asarray(wn, float), np.asarray(zeta, float))
    wn = wn[..., None]
    zeta = zeta[..., None]
    wd = wn * np.sqrt(1.0 - zeta * zeta)
    weight = a * np.exp(-zeta * wn * (t.max() - t))
    c = np.sum(weight * np.cos(wd * t), axis=-1)
    s = np.sum(weight * np.sin(wd * t), axis=-1)
    return np.hypot(c, s)


def residual_vibration(
    amplitudes: np.ndarray, times_s: np.ndarray, frequency_hz: float, damping: float
) -> float:
    """Residual vibration of an impulse sequence on a second-order mode (closed form).

    ``V = exp(-zeta wn t_last) sqrt(C^2 + S^2)`` with
    ``C = sum A_i exp(zeta wn t_i) cos(wd t_i)``, ``S`` the same with ``sin``,
    ``wn = 2 pi frequency_hz``, ``wd = wn sqrt(1 - zeta^2)`` and ``t_last = max(times_s)``
    (Singer and Seering 1990).

    ``V`` is the amplitude of the vibration left after the last impulse, as a fraction of the
    vibration of a single unit impulse applied at ``t_last``. For a sequence whose amplitudes
    sum to 1 it is equally the residual vibration of the shaped step command relative to an
    unshaped step issued at ``t_last``: 0 means no vibration, 1 means no reduction.

    Parameters
    ----------
    amplitudes : array_like
        Impulse amplitudes, 1-D, finite.
    times_s : array_like
        Impulse times in s, same shape as ``amplitudes``.
    frequency_hz : float
        Undamped natural frequency of the mode the sequence is applied to, Hz, > 0.
    damping : float
        Damping ratio of that mode, in [0, 1).

    Returns
    -------
    float
        The residual vibration ratio ``V`` (>= 0).

    Raises
    ------
    ValueError
        For malformed impulses or out-of-range ``frequency_hz`` / ``damping``.
    """
    a, t = _check_impulses(amplitudes, times_s)
    frequency_hz = _check_frequency("frequency_hz", frequency_hz)
    damping = _check_damping("damping", damping)
    return float(_residual(a, t, np.asarray(2.0 * math.pi * frequency_hz), np.asarray(damping)))


def residual_vibration_curve(
    amplitudes: np.ndarray, times_s: np.ndarray, frequencies_hz: np.ndarray, damping: float
) -> np.ndarray:
    """Residual vibration versus the mode's frequency: the shaper's sensitivity curve.

    Parameters
    ----------
    amplitudes, times_s : array_like
        The impulse sequence, see :func:`residual_vibration`.
    frequencies_hz : array_like
        Undamped natural frequencies in Hz (any shape), all finite and > 0.
    damping : float
        Damping ratio of the mode, in [0, 1).

    Returns
    -------
    numpy.ndarray
        ``V`` for each frequency, with the shape of ``frequencies_hz``.

    Raises
    ------
    ValueError
        For malformed impulses or out-of-range ``frequencies_hz`` / ``damping``.
    """
    a, t = _check_impulses(amplitudes, times_s)
    f = np.asarray(frequencies_hz, dtype=np.float64)
    bad = ~(np.isfinite(f) & (f > 0.0))
    if np.any(bad):
        raise ValueError(
            f"frequencies_hz = {float(f[bad].flat[0])!r} is outside (0, inf): "
            "all must be finite and > 0"
        )
    damping = _check_damping("damping", damping)
    return _residual(a, t, 2.0 * math.pi * f, np.asarray(damping))


def worst_residual_vibration(
    amplitudes: np.ndarray,
    times_s: np.ndarray,
    frequency_hz: float,
    damping_range: tuple[float, float],
    n: int = 201,
) -> float:
    """Largest residual vibration over a range of damping ratios (robustness to damping).

    Parameters
    ----------
    amplitudes, times_s : array_like
        The impulse sequence, see :func:`residual_vibration`.
    frequency_hz : float
        Undamped natural frequency of the mode in Hz, > 0.
    damping_range : tuple of float
        ``(lo, hi)`` with ``0 <= lo <= hi < 1``; both ends are included.
    n : int, optional
        Number of evenly spaced damping ratios evaluated (>= 2), default 201.

    Returns
    -------
    float
        ``max V`` over the sampled damping ratios.

    Raises
    ------
    ValueError
        For malformed impulses or out-of-range parameters.
    """
    a, t = _check_impulses(amplitudes, times_s)
    frequency_hz = _check_frequency("frequency_hz", frequency_hz)
    try:
        lo, hi = damping_range
    except (TypeError, ValueError):
        raise ValueError(f"damping_range = {damping_range!r} must be a pair (lo, hi)") from None
    lo = _check_damping("damping_range[0]", lo)
    hi = _check_damping("damping_range[1]", hi)
    if lo > hi:
        raise ValueError(f"damping_range = {damping_range!r} must have lo <= hi")
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
        raise ValueError(f"n = {n!r} must be an integer >= 2")
    zetas = np.linspace(lo, hi, int(n))
    return float(np.max(_residual(a, t, np.asarray(2.0 * math.pi * frequency_hz), zetas)))


# --------------------------------------------------------------------------------------------
# digitising
# --------------------------------------------------------------------------------------------

_DIGITIZE_METHODS = ("split", "round")


def digitize(
    amplitudes: np.ndarray, times_s: np.ndarray, sample_rate_hz: float, method: str = "split"
) -> np.ndarray:
    """Put an impulse sequence on the sample grid as FIR taps.

    ``taps[j]`` multiplies the input delayed by ``j`` samples, so the shaped sequence is
    ``y[n] = sum_j taps[j] x[n - j]``.

    Parameters
    ----------
    amplitudes, times_s : array_like
        The impulse sequence; times in s must be >= 0.
    sample_rate_hz : float
        Sample rate in Hz, finite and > 0.
    method : {"split", "round"}, optional
        ``"split"`` (default): an impulse at ``x = t fs`` samples, ``x = k + f`` with
        ``0 <= f < 1``, puts ``(1 - f) A`` on sample ``k`` and ``f A`` on sample ``k + 1``.
        This keeps the sum of the amplitudes and their first moment (the mean time) exactly.
        ``"round"``: the whole impulse goes to the nearest sample (halves round up).
        Impulses within 1e-9 samples of a sample are put on it by both methods.

    Returns
    -------
    numpy.ndarray
        float64 taps, trailing zeros removed (at least one tap). Their sum equals the sum of
        the amplitudes, i.e. 1 for every shaper of :data:`SHAPERS`.

    Raises
    ------
    ValueError
        For malformed impulses, negative times, or bad ``sample_rate_hz`` / ``method``.
    """
    a, t = _check_impulses(amplitudes, times_s)
    if np.any(t < 0.0):
        raise ValueError(f"times_s = {t.min()!r} is negative: delays must be >= 0")
    fs = _check_frequency("sample_rate_hz", sample_rate_hz)
    if method not in _DIGITIZE_METHODS:
        raise ValueError(f"method = {method!r} is not one of {_DIGITIZE_METHODS}")

    x = t * fs
    nearest = np.floor(x + 0.5)
    on_grid = np.abs(x - nearest) < _SNAP_SAMPLES
    if method == "round":
        lower = nearest
        frac = np.zeros_like(x)
    else:
        lower = np.where(on_grid, nearest, np.floor(x))
        frac = np.where(on_grid, 0.0, x - lower)
    lower_idx = lower.astype(np.int64)
    taps = np.zeros(int(lower_idx.max()) + 2)
    np.add.at(taps, lower_idx, a * (1.0 - frac))
    np.add.at(taps, lower_idx + 1, a * frac)
    nonzero = np.flatnonzero(taps)
    last = int(nonzero[-1]) if nonzero.size else 0
    return taps[: last + 1].copy()


def taps_residual_vibration(
    taps: np.ndarray, sample_rate_hz: float, frequency_hz: float, damping: float
) -> float:
    """Residual vibration of a digitised shaper: what putting it on the sample grid costs.

    Equal to :func:`residual_vibration` of impulses ``taps[j]`` at times ``j / fs``.

    Parameters
    ----------
    taps : array_like
        FIR taps, 1-D, ``taps[j]`` at delay ``j`` samples.
    sample_rate_hz : float
        Sample rate in Hz, > 0.
    frequency_hz : float
        Undamped natural frequency of the mode in Hz, > 0.
    damping : float
        Damping ratio of the mode, in [0, 1).

    Returns
    -------
    float
        The residual vibration ratio of the digitised sequence.

    Raises
    ------
    ValueError
        For malformed taps or out-of-range parameters.
    """
    taps = np.asarray(taps, dtype=np.float64)
    if taps.ndim != 1 or taps.size == 0:
        raise ValueError(f"taps must be a non-empty 1-D array, got shape {taps.shape}")
    fs = _check_frequency("sample_rate_hz", sample_rate_hz)
    times = np.arange(taps.size, dtype=np.float64) / fs
    return residual_vibration(taps, times, frequency_hz, damping)


# --------------------------------------------------------------------------------------------
# runtime
# --------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def fir_step(taps: np.ndarray, buffer: np.ndarray, x: float) -> float:
    """One sample of a shift-register FIR filter (compiled with numba).

    Shifts ``buffer`` by one place in place (``buffer[0]`` is the newest input), stores ``x``
    in ``buffer[0]`` and returns ``sum_j taps[j] * buffer[j]``.

    Parameters
    ----------
    taps : numpy.ndarray
        float64 taps, 1-D.
    buffer : numpy.ndarray
        float64 input history with ``len(buffer) == len(taps)``; modified in place.
    x : float
        The new input sample.

    Returns
    -------
    float
        The filter output for this sample.

    Raises
    ------
    ValueError
        If ``taps`` and ``buffer`` differ in length.
    """
    n = buffer.shape[0]
    if taps.shape[0] != n:
        raise ValueError("taps and buffer must have the same length")
    for j in range(n - 1, 0, -1):
        buffer[j] = buffer[j - 1]
    buffer[0] = x
    acc = 0.0
    for j in range(n):
        acc += taps[j] * buffer[j]
    return acc


class InputShaper:
    """A digitised input shaper: streaming (:meth:`step`) and batch (:meth:`apply`) FIR.

    Parameters
    ----------
    taps : array_like
        FIR taps, 1-D, finite, at least one nonzero; ``taps[j]`` multiplies the input delayed
        by ``j`` samples. A shaper's taps sum to 1 (unit DC gain).
    sample_rate_hz : float, optional
        Sample rate the taps were made for, Hz; informational (``None`` if unknown).

    Attributes
    ----------
    taps : numpy.ndarray
        Read-only float64 copy of the taps.
    delay_samples : int
        Index of the last nonzero tap: the delay (in samples) the shaper adds.
    sample_rate_hz : float or None
        As given.

    Examples
    --------
    >>> s = InputShaper.design("zvd", 1275.5, 0.045, 50e3)
    >>> s.reset(0.0)
    >>> y = [s.step(1.0) for _ in range(100)]  # shaped unit step
    """

    def __init__(self, taps: np.ndarray, sample_rate_hz: float | None = None) -> None:
        arr = np.array(taps, dtype=np.float64)  # a private copy
        if arr.ndim != 1 or arr.size == 0:
            raise ValueError(f"taps must be a non-empty 1-D array, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError("taps must all be finite")
        nonzero = np.flatnonzero(arr)
        if nonzero.size == 0:
            raise ValueError("taps must contain at least one nonzero value")
        if sample_rate_hz is not None:
            sample_rate_hz = _check_frequency("sample_rate_hz", sample_rate_hz)
        self._taps = np.ascontiguousarray(arr)
        self._taps_view = self._taps.view()
        self._taps_view.flags.writeable = False
        self._delay = int(nonzero[-1])
        self._buffer = np.zeros_like(self._taps)
        self.sample_rate_hz = sample_rate_hz

    @classmethod
    def design(
        cls,
        name: str,
        frequency_hz: float,
        damping: float,
        sample_rate_hz: float,
        method: str = "split",
    ) -> InputShaper:
        """Design a shaper by name and digitise it.

        Parameters
        ----------
        name : str
            A key of :data:`SHAPERS`.
        frequency_hz : float
            Undamped natural frequency of the mode in Hz, > 0.
        damping : float
            Damping ratio of the mode, in [0, 1).
        sample_rate_hz : float
            Sample rate in Hz, > 0.
        method : {"split", "round"}, optional
            Digitising method, see :func:`digitize`.

        Returns
        -------
        InputShaper
            Reset to rest at 0.
        """
        amplitudes, times = design(name, frequency_hz, damping)
        return cls(digitize(amplitudes, times, sample_rate_hz, method), sample_rate_hz)

    @classmethod
    def identity(cls) -> InputShaper:
        """Return the pass-through shaper ``InputShaper([1.0])`` (no shaping, no delay)."""
        return cls(np.array([1.0]))

    @property
    def taps(self) -> np.ndarray:
        """Read-only float64 taps."""
        return self._taps_view

    @property
    def delay_samples(self) -> int:
        """Index of the last nonzero tap (the added delay in samples)."""
        return self._delay

    def reset(self, value: float = 0.0) -> None:
        """Reset the streaming state to rest at ``value``.

        Parameters
        ----------
        value : float, optional
            The input is taken to have been ``value`` forever, so a shaper with taps summing
            to 1 outputs ``value`` until the input changes. Default 0.
        """
        self._buffer.fill(_as_real("value", value))

    def step(self, x: float) -> float:
        """Feed one input sample and return the shaped output (uses :func:`fir_step`)."""
        return float(fir_step(self._taps, self._buffer, float(x)))

    def apply(self, signal: np.ndarray, initial: float = 0.0) -> np.ndarray:
        """Shape a whole signal at once; the streaming state is neither used nor changed.

        The result equals ``reset(initial)`` followed by :meth:`step` on every sample.

        Parameters
        ----------
        signal : array_like
            1-D input samples.
        initial : float, optional
            Rest value of the input before ``signal[0]``, default 0.

        Returns
        -------
        numpy.ndarray
            float64 output, same length as ``signal``.
        """
        x = np.asarray(signal, dtype=np.float64)
        if x.ndim != 1:
            raise ValueError(f"signal must be 1-D, got shape {x.shape}")
        initial = _as_real("initial", initial)
        if initial == 0.0:
            return lfilter(self._taps, [1.0], x)
        return lfilter(self._taps, [1.0], x - initial) + initial * float(self._taps.sum())

    def __repr__(self) -> str:
        fs = "" if self.sample_rate_hz is None else f", sample_rate_hz={self.sample_rate_hz!r}"
        return f"InputShaper(taps=<{self._taps.size} taps>, delay_samples={self._delay}{fs})"
