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
a damping error) times a delay exp(-j 2 pi f tau) (:mod:`.frf`). The delay is fitted, or fixed
at the sensor's known latency: left out, one sample of latency at 50 kHz (7 degrees at 1 kHz)
would bias the fitted damping by about -15 % (-28 % at three samples), as the fit bends the
resonance to explain the extra phase. The half-power bandwidth of |H| is an independent check
of zeta; when it disagrees with the fit, or the FRF residual is large, the fit carries a
warning (:attr:`StageFit.warnings`): the model does not describe the data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import signal
from scipy.optimize import least_squares

from ..hysteresis import BoucWenParams, actuator_displacement, simulate_hysteresis
from ..io.model_file import STAGE_UNITS as EQ41_UNITS
from ..stage import StageParams, modal_coefficients
from .data import Record, validate
from .frf import delay_guess, estimate_frf, half_power, period_samples, zoh_frf

__all__ = ["STAGE_NAMES", "STAGE_UNITS", "StageFit", "delay_guess", "estimate_frf", "fit_frf",
           "fit_step", "half_power", "log_decrement", "period_samples", "stage_input",
           "step_response", "zoh_frf"]

STAGE_NAMES = ("wn", "zeta", "gain")
"""Modal parameters, in the order of the matrices of a :class:`StageFit`."""
STAGE_UNITS = {"wn": "rad/s", "zeta": "1", "gain": "m/V", **EQ41_UNITS}
"""SI unit of the modal parameters and of the coefficients of eq (41) (the model file's)."""
MAX_RELATIVE_RESIDUAL = 0.05
"""RMS relative FRF error (or step residual over the step) above which a fit is flagged."""
MAX_HALF_POWER_DISAGREEMENT = 0.15
"""Relative difference of the fitted and the half-power damping above which a fit is flagged."""
DELAY_BOUNDS = (-2.0, 100.0)
"""Range of a fitted delay, samples (slightly negative allowed, so 0 is not at a bound)."""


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
    delay : float
        Measurement delay of the FRF model, s (0 for a step fit).
    delay_fitted : bool
        Whether the delay was fitted (else fixed at a given value).
    warnings : list of str
        Why the model may not fit the data (large residual, half-power check disagrees).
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
    delay: float = 0.0
    delay_fitted: bool = False
    warnings: list = field(default_factory=list)
    delay_correlation: dict = field(default_factory=dict)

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
            "delay_s": self.delay,
            "delay_fitted": self.delay_fitted,
            "delay_correlation": dict(self.delay_correlation),
            "warnings": list(self.warnings),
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
    return replace(rec, u=v)


def step_response(t: np.ndarray, wn: float, zeta: float) -> np.ndarray:
    """Unit step response of eq (10) with unit gain at times ``t`` >= 0 (exact formula)."""
    wd = wn * math.sqrt(1.0 - zeta * zeta)
    e = np.exp(-zeta * wn * t)
    return 1.0 - e * (np.cos(wd * t) + zeta / math.sqrt(1.0 - zeta * zeta) * np.sin(wd * t))


def _covariance(sol, n_par: int) -> tuple[np.ndarray, float]:
    """s^2 (J^T J)^-1 of a least-squares solution, and s^2."""
    J = sol.jac
    r = sol.fun
    s2 = float(np.dot(r, r)) / max(1, r.shape[0] - n_par)
    return np.linalg.pinv(J.T @ J) * s2, s2


def _finish(method, rec, wn, zeta, gain, cov_all, b1, rmse, guess, curves) -> StageFit:
    """The fit of modal values: standard errors, correlations, flags (a 4th row: the delay)."""
    if not all(math.isfinite(v) for v in (wn, zeta, gain, rmse)) \
            or not np.all(np.isfinite(cov_all)):
        raise ValueError(f"the {method} fit did not converge to finite values: the record does "
                         "not look like a second-order stage response")
    d_all = np.sqrt(np.clip(np.diag(cov_all), 0.0, None))
    d_all = np.where(d_all > 0, d_all, 1.0)
    corr_all = np.clip(cov_all / np.outer(d_all, d_all), -1.0, 1.0)
    cov_modal = cov_all[:3, :3]
    std = np.sqrt(np.clip(np.diag(cov_modal), 0.0, None))
    corr = corr_all[:3, :3].copy()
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
        if cov_all.shape[0] > 3 and abs(corr_all[i, 3]) > 0.95:
            others.append(f"delay ({corr_all[i, 3]:+.3f})")
        if others:
            reasons.append("correlated with " + ", ".join(others))
        if reasons:
            flagged.append(f"{k}: " + "; ".join(reasons))
    params = StageParams(**modal_coefficients(wn, zeta, gain), b1=b1)
    fit = StageFit(params, method, wn, zeta, gain, errors, corr, flagged, rmse, guess, rec,
                   curves)
    if cov_all.shape[0] > 3:
        fit.std_errors["delay"] = float(math.sqrt(max(cov_all[3, 3], 0.0)))
        fit.delay_correlation = {k: float(corr_all[i, 3]) for i, k in enumerate(STAGE_NAMES)}
    return fit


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


def fit_frf(
    rec: Record,
    b1: float = StageParams().b1,
    *,
    nperseg: int | None = None,
    min_coherence: float = 0.8,
    band: tuple[float, float] | None = None,
    period: int | None = None,
    delay: float | None = None,
) -> StageFit:
    """Fit (wn, zeta, gain) and a measurement delay to the FRF of a chirp or multisine record.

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
    delay : float, optional
        Latency of the measurement, s (>= 0, e.g. the sensor's known delay), fixed in the fit;
        default: fitted along with the modal parameters.

    Returns
    -------
    StageFit
        With :attr:`StageFit.warnings` when the residual is large or the half-power check
        disagrees with the fitted damping.
    """
    validate(rec)
    if float(np.ptp(rec.u)) == 0.0:
        raise ValueError("the voltage is constant: no frequency response to estimate")
    dt = rec.sample_time
    if delay is not None and not 0.0 <= delay <= DELAY_BOUNDS[1] * dt:
        raise ValueError(f"delay = {delay!r} s is outside [0, {DELAY_BOUNDS[1] * dt:g}] s "
                         f"({DELAY_BOUNDS[1]:g} samples)")
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        f, H, coh, Puu = estimate_frf(rec, nperseg, period)
    excited = Puu > 1e-2 * Puu[1:].max()
    if band is not None:
        excited &= (f >= band[0]) & (f <= band[1])
    used = excited & (coh >= min_coherence) & (f > 0) & np.isfinite(H)
    if used.sum() < 8:
        raise ValueError(
            f"only {int(used.sum())} frequencies are excited with coherence >= {min_coherence:g}: "
            "use a longer or stronger chirp/multisine"
        )
    fu, Hu = f[used], H[used]
    guess = _frf_guess(fu, Hu, dt, delay)
    q, cov, rmse = _frf_least_squares(fu, Hu, dt, guess, delay)
    wn, zeta, gain = (q[:3] * np.array([guess["wn"], guess["zeta"], guess["gain"]])).tolist()
    tau = q[3] * dt if delay is None else float(delay)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        h_fit = zoh_frf(np.where(f > 0, f, 1e-9), wn, zeta, gain, dt, tau)
    curves = {"f": f, "H": H, "H_fit": h_fit, "coherence": coh, "used": used, "Puu": Puu}
    fit = _finish("frf", rec, wn, zeta, gain, cov, b1, rmse, guess, curves)
    fit.delay, fit.delay_fitted = tau, delay is None
    fit.warnings = _frf_warnings(fit, fu)
    return fit


def _frf_guess(fu: np.ndarray, Hu: np.ndarray, dt: float, delay: float | None) -> dict:
    """First guess: the half-power band for wn, zeta and gain, the phase slope for the delay."""
    fp, f1, f2 = half_power(fu, np.abs(Hu))
    z_hp = (f2 - f1) / (2.0 * fp)
    if not 0.0 < z_hp < 1.0:
        raise ValueError(f"the half-power band of the resonance gives zeta = {z_hp:.3g}: not "
                         "an underdamped mode")
    wn0 = 2 * math.pi * fp / math.sqrt(max(1e-6, 1 - 2 * z_hp**2))
    g0 = float(np.abs(Hu).max()) * 2 * z_hp * math.sqrt(1 - z_hp**2)
    guess = {"wn": wn0, "zeta": z_hp, "gain": g0, "zeta_half_power": z_hp, "f_peak_hz": fp,
             "f_half_power_low_hz": f1, "f_half_power_high_hz": f2}
    if delay is None:
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            tau = delay_guess(fu, Hu / zoh_frf(fu, wn0, z_hp, g0, dt))
        lo, hi = DELAY_BOUNDS
        guess["delay_samples"] = float(np.clip(tau / dt, lo + 0.5, hi - 0.5)) \
            if math.isfinite(tau) else 0.0
    return guess


def _frf_least_squares(fu, Hu, dt, guess, delay):
    """Least squares on the relative complex error: (q, covariance of the values, rms)."""
    scale = np.array([guess["wn"], guess["zeta"], guess["gain"]])
    w = 1.0 / np.abs(Hu)
    fit_delay = delay is None

    def res(q):
        wn, zeta, gain = q[:3] * scale
        tau = q[3] * dt if fit_delay else delay
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            e = (zoh_frf(fu, wn, zeta, gain, dt, tau) - Hu) * w
        return np.concatenate([e.real, e.imag])

    z = guess["zeta"]
    lo = [0.5, 1e-4 / z, 1e-3]
    hi = [2.0, 0.99 / z, 1e3]
    q0 = [1.0, 1.0, 1.0]
    if fit_delay:
        lo, hi, q0 = lo + [DELAY_BOUNDS[0]], hi + [DELAY_BOUNDS[1]], q0 + [guess["delay_samples"]]
    sol = least_squares(res, np.array(q0), bounds=(np.array(lo), np.array(hi)), x_scale="jac",
                        xtol=1e-12, ftol=1e-12)
    cov_q, _ = _covariance(sol, len(q0))
    sc = np.concatenate([scale, [dt]]) if fit_delay else scale
    cov = cov_q * np.outer(sc, sc)
    n = fu.shape[0]
    rmse = float(np.sqrt(np.mean(np.abs(sol.fun[:n] + 1j * sol.fun[n:]) ** 2)))
    return np.concatenate([sol.x, [0.0]]) if not fit_delay else sol.x, cov, rmse


def _frf_warnings(fit: StageFit, fu: np.ndarray) -> list[str]:
    """Why the fitted model may not describe the FRF: the residual, the half-power check."""
    out = []
    if fit.rmse > MAX_RELATIVE_RESIDUAL:
        out.append(f"the model does not fit the FRF: RMS relative error {100 * fit.rmse:.3g} % "
                   f"(> {100 * MAX_RELATIVE_RESIDUAL:g} %): a second mode, a latency the "
                   "model lacks, or a noisy estimate")
    g = fit.first_guess
    z_hp = g["zeta_half_power"]
    diff = fit.zeta / z_hp - 1.0
    if abs(diff) > MAX_HALF_POWER_DISAGREEMENT:
        lines = int(np.count_nonzero((fu >= g["f_half_power_low_hz"])
                                     & (fu <= g["f_half_power_high_hz"])))
        why = (f"; the half-power band holds only {lines} frequencies: use a finer resolution"
               if lines < 5 else "")
        out.append(f"the half-power check disagrees: zeta {fit.zeta:.4g} fitted, {z_hp:.4g} from "
                   f"the half-power bandwidth ({100 * diff:+.3g} %){why}")
    if fit.delay_fitted and fit.delay < -0.5 * fit.record.sample_time:
        out.append(f"the fitted delay is negative ({fit.delay / fit.record.sample_time:.3g} "
                   "samples): the displacement leads the voltage (misaligned columns?)")
    return out
