"""Frequency responses of a stage axis: the ZOH model with latency, and the H1 estimate.

:func:`zoh_frf` is the FRF of the exactly (ZOH) discretised second-order model of eq (10),
optionally with a transport delay (sensor latency, a DAQ's pipeline) exp(-j 2 pi f tau);
:func:`estimate_frf` estimates the FRF of a record by Welch averaging (the H1 estimate
Pux / Puu); :func:`half_power` reads a resonance's half-power band; :func:`delay_guess` the
delay from the slope of the phase. :func:`piezoscan.identify.stage_fit.fit_frf` fits the
model to the estimate.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from ..stage import StageParams, modal_coefficients
from .data import Record


def zoh_frf(f_hz: np.ndarray, wn: float, zeta: float, gain: float, sample_time: float,
            delay: float = 0.0):
    """FRF of the ZOH-discretised eq (10) at frequencies ``f_hz`` (x[k] before the update).

    ``delay`` (s) multiplies it by exp(-j 2 pi f delay): a latency of the measurement.
    """
    Ad, Bd = StageParams(**modal_coefficients(wn, zeta, gain)).discretize(sample_time)
    f = np.asarray(f_hz)
    z = np.exp(2j * np.pi * f * sample_time)
    det = (z - Ad[0, 0]) * (z - Ad[1, 1]) - Ad[0, 1] * Ad[1, 0]
    h = ((z - Ad[1, 1]) * Bd[0, 0] + Ad[0, 1] * Bd[1, 0]) / det
    return h if delay == 0.0 else h * np.exp(-2j * np.pi * f * delay)


def delay_guess(f: np.ndarray, ratio: np.ndarray) -> float:
    """Delay (s) of the phase of ``ratio`` (measured over modelled FRF): a line through 0.

    The phase is unwrapped from the lowest frequency; the slope is fitted by least squares.
    """
    w = 2 * np.pi * np.asarray(f)
    phase = np.unwrap(np.angle(ratio))
    phase -= 2 * np.pi * np.round(phase[0] / (2 * np.pi))
    return float(-np.dot(phase, w) / np.dot(w, w))


def period_samples(u: np.ndarray, tol: float = 1e-6) -> int | None:
    """Period of an exactly periodic record in samples (at least 2 periods), else None."""
    u = np.asarray(u, dtype=float)
    n = u.shape[0]
    v = u - u.mean()
    if not np.any(v):
        return None
    spec = np.fft.rfft(v, 2 * n)
    ac = np.fft.irfft(np.abs(spec) ** 2)[: n // 2 + 1]
    ac /= ac[0]
    for lag in np.flatnonzero(ac[1:] > 0.5 * (1 - np.arange(1, ac.shape[0]) / n)) + 1:
        if np.max(np.abs(u[lag:] - u[:-lag])) <= tol * float(np.ptp(u)):
            return int(lag)
    return None


def estimate_frf(
    rec: Record, nperseg: int | None = None, period: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """H1 estimate of the FRF from u to x by Welch averaging.

    A periodic input (a multisine) is averaged over whole periods with a rectangular window,
    after dropping the first period (the start-up transient): no leakage. Any other input
    (a chirp) uses Hann windows of about 3 Hz resolution with 50 % overlap. ``period``
    (samples) overrides the detection of the period (:func:`period_samples`), e.g. when the
    input was made from a periodic voltage by :func:`stage_input`.

    Returns
    -------
    f, H, coherence, Puu : ndarray
        Frequencies (Hz), complex FRF (m/V), coherence and input PSD (V^2/Hz).
    """
    fs = 1.0 / rec.sample_time
    u, x = rec.u, rec.x
    window = "hann"
    noverlap = None
    if period is None and nperseg is None:
        period = period_samples(u)
    if period is not None and u.shape[0] >= 3 * period:
        nperseg, window, noverlap = period, "boxcar", 0
        u, x = u[period:], x[period:]
    elif nperseg is None:
        nperseg = int(min(rec.n // 3, 2 ** round(math.log2(fs / 3.0))))
        nperseg = max(nperseg, 64)
    kw = dict(fs=fs, nperseg=nperseg, window=window, noverlap=noverlap, detrend="constant")
    f, Puu = signal.welch(u, **kw)
    _, Pux = signal.csd(u, x, **kw)
    _, Pxx = signal.welch(x, **kw)
    with np.errstate(invalid="ignore", divide="ignore"):
        H = Pux / Puu
        coh = np.abs(Pux) ** 2 / (Puu * Pxx)
    return f, H, np.nan_to_num(coh), Puu


def half_power(f: np.ndarray, mag: np.ndarray) -> tuple[float, float, float]:
    """(peak frequency, lower, upper half-power frequency) of a resonance in ``|H|`` (Hz).

    The crossings of peak / sqrt(2) are interpolated linearly.
    """
    i = int(np.argmax(mag))
    level = mag[i] / math.sqrt(2.0)
    j = i
    while j > 0 and mag[j] > level:
        j -= 1
    k = i
    while k < mag.shape[0] - 1 and mag[k] > level:
        k += 1
    if mag[j] > level or mag[k] > level:
        raise ValueError("the resonance peak is not resolved: its half-power band leaves the data")
    f1 = f[j] + (level - mag[j]) * (f[j + 1] - f[j]) / (mag[j + 1] - mag[j])
    f2 = f[k - 1] + (level - mag[k - 1]) * (f[k] - f[k - 1]) / (mag[k] - mag[k - 1])
    return float(f[i]), float(f1), float(f2)
