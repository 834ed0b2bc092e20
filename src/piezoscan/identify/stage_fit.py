"""Identification of one stage axis (eq. 10 / eq. 41) from a step response or a measured FRF.

The axis is the second-order system G(s) = g wn^2 / (s^2 + 2 zeta wn s + wn^2) of eq (10), i.e.
eq (41) with a0 = wn^2, a1 = 2 zeta wn, b0 = g wn^2. Its input is the voltage the record gives;
for a rig whose actuator has hysteresis, pass the identified actuator to :func:`stage_input`
first, which turns the applied voltage into the actuator displacement in volts,
v = u + (x0 + h) / kv, the input eq (41) is written for (MATH.md section 3). The disturbance gain
b1 is not seen in such data: it is kept from a given model (default the paper's) and marked as
not identified.

Step: the log decrement of the ringing gives the first guess (damped period from the peak
spacing, zeta from the ratio of successive peaks), then least squares on the exact step response
x = x_i + g du (1 - exp(-zeta wn t) (cos wd t + zeta / sqrt(1 - zeta^2) sin wd t)), which is
exact at the sample instants for a zero-order-held step.

FRF: the H1 estimate Pux / Puu by Welch averaging (:func:`scipy.signal.csd`,
:func:`scipy.signal.welch`), kept where the input is excited and the coherence is high, then a
least-squares fit on the complex FRF of the exactly (ZOH) discretised second-order model (at
1.3 kHz and 50 kHz the hold adds 4-5 degrees of phase, which a continuous model would turn into
a damping error); the half-power bandwidth of |H| is reported as an independent check of zeta.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import signal
from scipy.optimize import least_squares

from ..hysteresis import BoucWenParams, actuator_displacement, simulate_hysteresis
from ..io.model_file import STAGE_UNITS as EQ41_UNITS
from ..stage import StageParams, modal_coefficients
from .data import Record, validate

STAGE_NAMES = ("wn", "zeta", "gain")
"""Modal parameters, in the order of the matrices of a :class:`StageFit`."""
STAGE_UNITS = {"wn": "rad/s", "zeta": "1", "gain": "m/V", **EQ41_UNITS}
"""SI unit of the modal parameters and of the coefficients of eq (41) (the model file's)."""


@dataclass
class StageFit:
    """Result of :func:`fit_step` or :func:`fit_frf`.

    Attributes
    ----------
    params : StageParams
        Identified axis in the form of eq (41) (b1 taken from the base model).
    method : {"step", "frf"}
        What the fit used.
    wn, zeta, gain : float
        Natural frequency (rad/s), damping ratio, DC gain (m/V).
    std_errors : dict
        Standard errors of wn, zeta, gain and of a0, a1, b0 (s^2 (J^T J)^-1, mapped).
    correlation : ndarray
        3 x 3 correlation of (wn, zeta, gain).
    poorly_determined : list of str
        Parameters with relative standard error > 10 % or |correlation| > 0.95.
    rmse : float
        Step: residual RMS, m. FRF: RMS of the complex relative error of the FRF.
    first_guess : dict
        Step: the log-decrement guess. FRF: the half-power-bandwidth estimate.
    curves : dict
        Arrays for plots (step: t, x, x_fit; FRF: f, H, H_fit, coherence, used).
    """

    params: StageParams
    method: str
    wn: float
    zeta: float
    gain: float
    std_errors: dict
    correlation: np.ndarray
    poorly_determined: list
    rmse: float
    first_guess: dict
    record: Record
    curves: dict = field(repr=False, default_factory=dict)

    @property
    def natural_frequency_hz(self) -> float:
        """Undamped natural frequency, Hz."""
        return self.wn / (2.0 * math.pi)

    def quality(self) -> dict:
        """Fit quality as plain numbers (for the model file)."""
        return {
            "method": self.method,
            ("rmse_m" if self.method == "step" else "rms_relative_error"): self.rmse,
            "n_samples": self.record.n,
            "std_errors": {k: float(v) for k, v in self.std_errors.items()},
            "parameters": list(STAGE_NAMES),
            "correlation": [[float(c) for c in row] for row in self.correlation],
            "poorly_determined": list(self.poorly_determined),
            "first_guess": {k: float(v) for k, v in self.first_guess.items()},
            "b1_identified": False,
        }


def stage_input(rec: Record, actuator: BoucWenParams, u_rest: float | None = None) -> Record:
    """Replace the applied voltage by the actuator displacement in volts, v = u + (x0 + h)/kv.

    ``h`` is simulated with the compiled kernel from rest (h = 0) at voltage ``u_rest``
    (default: the first sample's voltage), at the record's sample time, and v = x_pa / kv is
    computed as :func:`piezoscan.hysteresis.actuator_drive` computes the drive of the
    simulated stage (eqs. 3-5 with 41), so the two agree to the last bit.

    Parameters
    ----------
    rec : Record
        Applied voltage (V) and measured displacement (m).
    actuator : BoucWenParams
        The identified actuator (eq. 9).
    u_rest : float, optional
        Voltage the actuator rests at before the record, V.

    Returns
    -------
    Record
        The record with ``u`` replaced by v (V).
    """
    u = np.ascontiguousarray(rec.u, dtype=float)
    u0 = float(u[0]) if u_rest is None else float(u_rest)
    p = actuator.as_array()
    h = simulate_hysteresis(p, np.concatenate([[u0], u]), rec.sample_time, 0.0)[1:]
    v = actuator_displacement(p, u, h) / actuator.kv
    return Record(rec.t, v, rec.x, rec.source, rec.columns, rec.units, rec.lines)


def step_response(t: np.ndarray, wn: float, zeta: float) -> np.ndarray:
    """Unit step response of eq (10) with unit gain at times ``t`` >= 0 (exact formula)."""
    wd = wn * math.sqrt(1.0 - zeta * zeta)
    e = np.exp(-zeta * wn * t)
    return 1.0 - e * (np.cos(wd * t) + zeta / math.sqrt(1.0 - zeta * zeta) * np.sin(wd * t))


def zoh_frf(f_hz: np.ndarray, wn: float, zeta: float, gain: float, sample_time: float):
    """FRF of the ZOH-discretised eq (10) at frequencies ``f_hz`` (x[k] before the update)."""
    Ad, Bd = StageParams(**modal_coefficients(wn, zeta, gain)).discretize(sample_time)
    z = np.exp(2j * np.pi * np.asarray(f_hz) * sample_time)
    det = (z - Ad[0, 0]) * (z - Ad[1, 1]) - Ad[0, 1] * Ad[1, 0]
    return ((z - Ad[1, 1]) * Bd[0, 0] + Ad[0, 1] * Bd[1, 0]) / det


def _covariance(sol, n_par: int) -> tuple[np.ndarray, float]:
    J = sol.jac
    r = sol.fun
    s2 = float(np.dot(r, r)) / max(1, r.shape[0] - n_par)
    return np.linalg.pinv(J.T @ J) * s2, s2


def _finish(method, rec, wn, zeta, gain, cov_modal, b1, rmse, guess, curves) -> StageFit:
    std = np.sqrt(np.clip(np.diag(cov_modal), 0.0, None))
    d = np.where(std > 0, std, 1.0)
    corr = np.clip(cov_modal / np.outer(d, d), -1.0, 1.0)
    np.fill_diagonal(corr, 1.0)
    # a0 = wn^2, a1 = 2 zeta wn, b0 = gain wn^2: linearised map of the covariance.
    T = np.array([[2 * wn, 0.0, 0.0], [2 * zeta, 2 * wn, 0.0], [2 * gain * wn, 0.0, wn * wn]])
    cov_a = T @ cov_modal @ T.T
    std_a = np.sqrt(np.clip(np.diag(cov_a), 0.0, None))
    values = {"wn": wn, "zeta": zeta, "gain": gain}
    errors = {k: float(std[i]) for i, k in enumerate(STAGE_NAMES)}
    errors.update({k: float(std_a[i]) for i, k in enumerate(("a0", "a1", "b0"))})
    flagged = []
    for i, k in enumerate(STAGE_NAMES):
        reasons = []
        if std[i] > 0.1 * abs(values[k]):
            reasons.append(f"relative std error {100 * std[i] / abs(values[k]):.3g} %")
        others = [f"{STAGE_NAMES[j]} ({corr[i, j]:+.3f})" for j in range(3)
                  if j != i and abs(corr[i, j]) > 0.95]
        if others:
            reasons.append("correlated with " + ", ".join(others))
        if reasons:
            flagged.append(f"{k}: " + "; ".join(reasons))
    params = StageParams(**modal_coefficients(wn, zeta, gain), b1=b1)
    return StageFit(params, method, wn, zeta, gain, errors, corr, flagged, rmse, guess, rec,
                    curves)


def _find_step(rec: Record) -> tuple[int, float, float]:
    if float(np.ptp(rec.u)) == 0.0:
        raise ValueError("the voltage does not step: no step response to fit")
    du = np.diff(rec.u)
    i = int(np.argmax(np.abs(du)))
    k0 = i + 1
    if k0 < 5 or rec.n - k0 < 50:
        raise ValueError(
            f"the step at {rec.where(k0)} leaves too little record before (>= 5 samples) or "
            "after (>= 50 samples) it"
        )
    u_before = float(np.mean(rec.u[:k0]))
    u_after = float(np.mean(rec.u[k0:]))
    step = u_after - u_before
    if step == 0.0:
        raise ValueError("the voltage does not step: no step response to fit")
    tol = 0.05 * abs(step)
    moves = np.flatnonzero(np.abs(du) > tol)
    moves = moves[moves != i]
    drift = np.flatnonzero(np.abs(rec.u[k0:] - u_after) > tol)
    if moves.size or drift.size:
        j = int(moves[0]) + 1 if moves.size else int(drift[0]) + k0
        raise ValueError(
            f"the voltage is not a single step: besides the step at {rec.where(k0)} it moves "
            f"by more than 5 % of the step ({abs(step):.4g} V) at {rec.where(j)}"
        )
    return k0, u_before, step


def log_decrement(t: np.ndarray, e: np.ndarray, noise: float) -> tuple[float, float]:
    """(wn, zeta) from the ringing ``e`` (deviation from the final value) after a step.

    Damped period from the spacing of the positive peaks, zeta from the mean logarithmic
    decrement of the peaks above ten times the noise level.
    """
    peaks, _ = signal.find_peaks(e)
    peaks = peaks[e[peaks] > 10.0 * noise]
    if peaks.shape[0] < 2:
        raise ValueError(
            "the step response does not ring (fewer than two peaks above the noise): "
            "cannot identify a lightly damped resonance from it"
        )
    peaks = peaks[:12]
    td = float(np.mean(np.diff(t[peaks])))
    dec = float(np.mean(np.log(e[peaks[:-1]] / e[peaks[1:]])))
    dec = max(dec, 1e-4)
    zeta = dec / math.sqrt(4 * math.pi**2 + dec**2)
    wn = 2 * math.pi / td / math.sqrt(1 - zeta**2)
    return wn, zeta


def fit_step(rec: Record, b1: float = StageParams().b1) -> StageFit:
    """Fit (wn, zeta, gain) to a step response: log decrement, then least squares.

    Parameters
    ----------
    rec : Record
        One step of the input (V, or v from :func:`stage_input`) from rest, and the measured
        displacement (m), uniformly sampled.
    b1 : float
        Disturbance gain to keep in the returned :class:`StageParams` (not identified).

    Returns
    -------
    StageFit
    """
    validate(rec)
    k0, _, du = _find_step(rec)
    dt = rec.sample_time
    tt = np.arange(rec.n - k0) * dt
    x = rec.x[k0:]
    x_i = float(np.mean(rec.x[:k0]))
    noise = float(np.std(rec.x[:k0])) if k0 > 5 else 0.0
    tail = x[-max(10, x.shape[0] // 5):]
    x_f = float(np.mean(tail))
    settled = float(np.std(tail))
    if k0 >= 10 and noise > 3.0 * settled + 1e-6 * abs(x_f - x_i):
        raise ValueError(
            f"the displacement is not at rest before the step at {rec.where(k0)} (rms "
            f"{noise * 1e9:.3g} nm, against {settled * 1e9:.3g} nm at the end of the record): "
            "start the step after the stage has settled"
        )
    wn0, z0 = log_decrement(tt, x - x_f, max(noise, 1e-3 * abs(x_f - x_i)))
    if 2 * wn0 / (2 * math.pi) >= 1 / dt:
        raise ValueError("the ringing is faster than half the sample rate: cannot fit it")
    g0 = (x_f - x_i) / du
    guess = {"wn": wn0, "zeta": z0, "gain": g0}
    scale = np.array([wn0, z0, g0, abs(g0 * du)])

    def model(q):
        wn, zeta, gain = q[:3] * scale[:3]
        return q[3] * scale[3] + gain * du * step_response(tt, wn, zeta)

    def res(q):
        return (model(q) - x) / abs(g0 * du)

    q0 = np.array([1.0, 1.0, 1.0, x_i / scale[3]])
    lo = np.array([0.5, 1e-4 / z0, -np.inf, -np.inf])
    hi = np.array([2.0, 0.99 / z0, np.inf, np.inf])
    if g0 < 0:
        lo[2], hi[2] = -np.inf, np.inf
    sol = least_squares(res, q0, bounds=(lo, hi), x_scale="jac", xtol=1e-12, ftol=1e-12)
    cov_q, _ = _covariance(sol, 4)
    cov = cov_q[:3, :3] * np.outer(scale[:3], scale[:3])
    wn, zeta, gain = (sol.x[:3] * scale[:3]).tolist()
    x_fit = np.concatenate([np.full(k0, sol.x[3] * scale[3]), model(sol.x)])
    rmse = float(np.sqrt(np.mean((x_fit[k0:] - x) ** 2)))
    curves = {"t": rec.t, "x": rec.x, "x_fit": x_fit, "step_index": k0}
    return _finish("step", rec, wn, zeta, gain, cov, b1, rmse, guess, curves)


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


def fit_frf(
    rec: Record,
    b1: float = StageParams().b1,
    *,
    nperseg: int | None = None,
    min_coherence: float = 0.8,
    band: tuple[float, float] | None = None,
    period: int | None = None,
) -> StageFit:
    """Fit (wn, zeta, gain) to the FRF of a chirp or multisine record.

    Parameters
    ----------
    rec : Record
        Broadband input (V, or v from :func:`stage_input`) and displacement (m).
    b1 : float
        Disturbance gain kept in the returned :class:`StageParams` (not identified).
    nperseg : int, optional
        Welch segment length (default: one period of a periodic input, else about 3 Hz
        resolution; see :func:`estimate_frf`).
    min_coherence : float
        Frequencies with lower coherence are left out of the fit.
    band : (f_low, f_high), optional
        Frequency band of the fit, Hz (default: where the input PSD is within 20 dB of its
        maximum).
    period : int, optional
        Period of a periodic input in samples (default: detected; see :func:`estimate_frf`).

    Returns
    -------
    StageFit
    """
    validate(rec)
    if float(np.ptp(rec.u)) == 0.0:
        raise ValueError("the voltage is constant: no frequency response to estimate")
    f, H, coh, Puu = estimate_frf(rec, nperseg, period)
    excited = Puu > 1e-2 * Puu[1:].max()
    if band is not None:
        excited &= (f >= band[0]) & (f <= band[1])
    used = excited & (coh >= min_coherence) & (f > 0)
    if used.sum() < 8:
        raise ValueError(
            f"only {int(used.sum())} frequencies are excited with coherence >= {min_coherence:g}: "
            "use a longer or stronger chirp/multisine"
        )
    fu, Hu = f[used], H[used]
    fp, f1, f2 = half_power(fu, np.abs(Hu))
    z_hp = (f2 - f1) / (2.0 * fp)
    wn0 = 2 * math.pi * fp / math.sqrt(max(1e-6, 1 - 2 * z_hp**2))
    g0 = float(np.abs(Hu).max()) * 2 * z_hp * math.sqrt(1 - z_hp**2)
    guess = {"wn": wn0, "zeta": z_hp, "gain": g0, "zeta_half_power": z_hp,
             "f_peak_hz": fp}
    dt = rec.sample_time
    scale = np.array([wn0, z_hp, g0])
    w = 1.0 / np.abs(Hu)

    def res(q):
        wn, zeta, gain = q * scale
        e = (zoh_frf(fu, wn, zeta, gain, dt) - Hu) * w
        return np.concatenate([e.real, e.imag])

    lo = np.array([0.5, 1e-4 / z_hp, 1e-3])
    hi = np.array([2.0, 0.99 / z_hp, 1e3])
    sol = least_squares(res, np.ones(3), bounds=(lo, hi), x_scale="jac", xtol=1e-12,
                        ftol=1e-12)
    cov_q, s2 = _covariance(sol, 3)
    cov = cov_q * np.outer(scale, scale)
    wn, zeta, gain = (sol.x * scale).tolist()
    rmse = float(np.sqrt(np.mean(np.abs(sol.fun[: fu.shape[0]] + 1j * sol.fun[fu.shape[0]:])
                                 ** 2)))
    curves = {"f": f, "H": H, "H_fit": zoh_frf(np.where(f > 0, f, 1e-9), wn, zeta, gain, dt),
              "coherence": coh, "used": used}
    return _finish("frf", rec, wn, zeta, gain, cov, b1, rmse, guess, curves)
