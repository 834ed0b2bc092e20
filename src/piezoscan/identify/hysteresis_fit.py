"""Identification of the asymmetric Bouc-Wen actuator (eq. 9) from a voltage/displacement record.

The measured displacement is modelled as the actuator displacement of
:mod:`piezoscan.hysteresis`::

    x = kv u + x0 + h,    h from the compiled kernel simulate_hysteresis (h(0) = 0)

and the seven parameters (kv, x0, A, beta, gamma, n, delta) are found by bounded nonlinear least
squares on the simulated response (:func:`scipy.optimize.least_squares`), started from a seeded
global search (:func:`scipy.optimize.differential_evolution` with a small budget, on a decimated
record, with kv and x0 solved linearly for each candidate).

Conditioning. The Bouc-Wen model is not scale invariant: beta and gamma are in V^-1 m^(1-n), so
in SI a change of n is almost entirely undone by a change of beta and gamma (|h|^(n-1) hardly
varies over a loop). The optimiser therefore works in scaled variables::

    q = [kv/kv_s, x0/1um, ln(A/kv_s), ln(s U), d U, n, delta/delta_s]
    s = (beta + gamma) h_ref^(n-1),  d = (beta - gamma) h_ref^(n-1),  h_ref = 1 um

with kv_s the loop's secant slope and U its voltage span: beta + gamma > 0 (a bounded loop) holds
by construction, and the micrometre-based s, d are nearly uncorrelated with n. Standard errors
and correlations are reported both in these fit variables and in the paper's SI parameters
(mapped through the Jacobian of the change of variables); in SI, beta, gamma and n are strongly
correlated by the nature of the model, which is reported, not hidden.

Determinability of delta. In the printed form (h' = delta u sgn h, a creep-like drift) delta
acts only through the drift of h between sign changes of h, so it could be weakly determined by
a fast sine. Measured on the paper's parameters: the drift accumulates to about 40 nm over a
10 Hz, 0-100 V period, far above 1-5 nm of sensor noise, and ten periods at 50 kHz determine
delta to about 0.2 % (three periods at 20 kHz: 0.5 %). With a smaller delta, a slower rig or
more noise it is weaker; the report then flags it (relative standard error > 10 %), and a
record with DC holds (the ``staircase`` excitation) determines it far better.

Bounds: kv in [0.01, 10] kv_s, A in [1e-3, 5] kv_s, (beta + gamma) h_ref^(n-1) U in
[0.01, 1000], (beta - gamma) h_ref^(n-1) U in [0, 100] (beta >= |gamma|), n in [0.6, 2.5],
|delta| <= 2 kv_s (per second in the printed form). A parameter at its bound is reported by
its (then large) standard error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import differential_evolution, least_squares

from ..hysteresis import DELTA_FORMS, BoucWenParams, actuator_displacement, simulate_hysteresis
from ..metrics import loop_width
from ..validation import check_choice
from .data import Record, validate

PARAM_NAMES = ("kv", "x0", "A", "beta", "gamma", "n", "delta")
"""Physical parameters, in the order of every vector and matrix of a :class:`HysteresisFit`."""
FIT_VARIABLES = ("kv_s", "x0_um", "ln_A", "ln_sU", "dU", "n", "delta_s")
"""Scaled fit variables (see the module notes)."""
PARAM_UNITS = {
    "kv": "m/V", "x0": "m", "A": "m/V", "beta": "V^-1 m^(1-n)", "gamma": "V^-1 m^(1-n)",
    "n": "1", "delta": "m/(V s)",
}
H_REF = 1e-6
"""Reference displacement of the scaled shape parameters, m."""
_RES_SCALE = 1e-9  # residuals in nm
CORR_LIMIT = 0.95
REL_STD_LIMIT = 0.10


@dataclass
class HysteresisFit:
    """Result of :func:`fit_hysteresis`.

    Attributes
    ----------
    params : BoucWenParams
        Identified actuator.
    std_errors : dict
        Standard error of each physical parameter (SI), from s^2 (J^T J)^-1.
    correlation : ndarray
        Correlation matrix of the physical parameters, order :data:`PARAM_NAMES`.
    correlation_fit : ndarray
        Correlation matrix of the scaled fit variables, order :data:`FIT_VARIABLES`.
    poorly_determined : list of str
        Physical parameters with relative standard error > 10 % or |correlation| > 0.95 with
        another parameter, each with the reason.
    rmse, max_error : float
        Residual RMS and largest absolute residual, m.
    nrmse : float
        RMSE over the measured displacement span.
    loop_width_measured, loop_width_fitted : float or None
        Loop width (fraction of span) of the last full period, when the voltage is periodic.
    x_fit : ndarray
        Fitted displacement at every sample, m.
    record : Record
        The data fitted.
    n_evaluations : int
        Model simulations used.
    """

    params: BoucWenParams
    std_errors: dict
    correlation: np.ndarray
    correlation_fit: np.ndarray
    poorly_determined: list
    rmse: float
    nrmse: float
    max_error: float
    loop_width_measured: float | None
    loop_width_fitted: float | None
    x_fit: np.ndarray
    record: Record
    n_evaluations: int
    seed: int
    warmup: float
    q: np.ndarray = field(repr=False)
    cov_fit: np.ndarray = field(repr=False)

    @property
    def values(self) -> dict:
        """Physical parameter values, SI."""
        return {k: float(getattr(self.params, k)) for k in PARAM_NAMES}

    @property
    def residual(self) -> np.ndarray:
        """Measured minus fitted displacement, m."""
        return self.record.x - self.x_fit

    def quality(self) -> dict:
        """Fit quality as plain numbers (for the model file)."""
        out = {
            "rmse_m": self.rmse,
            "nrmse": self.nrmse,
            "max_error_m": self.max_error,
            "n_samples": self.record.n,
            "seed": self.seed,
            "warmup_s": self.warmup,
            "std_errors": {k: float(v) for k, v in self.std_errors.items()},
            "parameters": list(PARAM_NAMES),
            "correlation": [[float(c) for c in row] for row in self.correlation],
            "poorly_determined": list(self.poorly_determined),
        }
        if self.loop_width_measured is not None:
            out["loop_width_measured"] = self.loop_width_measured
            out["loop_width_fitted"] = self.loop_width_fitted
        return out


class _Problem:
    """The record, its scales and the map between fit variables and parameters."""

    def __init__(self, rec: Record, delta_form: str, substeps: int, warmup: float) -> None:
        self.u = np.ascontiguousarray(rec.u, dtype=float)
        self.x = np.ascontiguousarray(rec.x, dtype=float)
        self.dt = rec.sample_time
        self.form = delta_form
        self.substeps = substeps
        self.mask = rec.t - rec.t[0] >= warmup
        if self.mask.sum() < 20:
            raise ValueError(f"warmup = {warmup:g} s leaves fewer than 20 samples to fit")
        self.U = float(np.ptp(self.u))
        xspan = float(np.ptp(self.x))
        if not xspan > 0.0:
            raise ValueError("the displacement does not move: nothing to fit")
        self.kv_s = xspan / self.U
        # Delta scale: 0.1 kv_s, in m/(V s) for the printed form and m/V for the rate form.
        self.delta_s = 0.1 * self.kv_s
        self.n_eval = 0
        self.p = BoucWenParams(delta_form=delta_form, substeps=substeps).as_array()

    # -- variables -------------------------------------------------------------------------
    def physical(self, q: np.ndarray) -> np.ndarray:
        kv = q[0] * self.kv_s
        x0 = q[1] * H_REF
        A = math.exp(q[2]) * self.kv_s
        n = q[5]
        s = math.exp(q[3]) / self.U
        d = q[4] / self.U
        scale = H_REF ** (1.0 - n)
        beta = 0.5 * (s + d) * scale
        gamma = 0.5 * (s - d) * scale
        delta = q[6] * self.delta_s
        return np.array([kv, x0, A, beta, gamma, n, delta])

    def to_q(self, theta: np.ndarray) -> np.ndarray:
        kv, x0, A, beta, gamma, n, delta = theta
        scale = H_REF ** (n - 1.0)
        s = (beta + gamma) * scale
        d = (beta - gamma) * scale
        return np.array([kv / self.kv_s, x0 / H_REF, math.log(A / self.kv_s),
                         math.log(s * self.U), d * self.U, n, delta / self.delta_s])

    def params(self, q: np.ndarray) -> BoucWenParams:
        kv, x0, A, beta, gamma, n, delta = self.physical(q)
        return BoucWenParams(kv=kv, A=A, beta=beta, gamma=gamma, n=n, delta=delta, x0=x0,
                             delta_form=self.form, substeps=self.substeps)

    # -- model ------------------------------------------------------------------------------
    def h(self, q: np.ndarray, u: np.ndarray | None = None, dt: float | None = None):
        th = self.physical(q)
        p = self.p.copy()
        p[2], p[3], p[4], p[5], p[6] = th[2], th[3], th[4], th[5], th[6]
        self.n_eval += 1
        return simulate_hysteresis(p, self.u if u is None else u, self.dt if dt is None else dt,
                                   0.0)

    def residual(self, q: np.ndarray) -> np.ndarray:
        h = self.h(q)
        xm = q[0] * self.kv_s * self.u + q[1] * H_REF + h
        return ((xm - self.x) / _RES_SCALE)[self.mask]

    def jacobian(self, q: np.ndarray, central: bool = False) -> np.ndarray:
        """Jacobian of :meth:`residual`: kv and x0 analytic, the rest by finite differences."""
        m = self.mask
        J = np.empty((int(m.sum()), 7))
        J[:, 0] = (self.kv_s * self.u / _RES_SCALE)[m]
        J[:, 1] = H_REF / _RES_SCALE
        h0 = None if central else self.h(q)
        for j in range(2, 7):
            step = 1e-4 * max(1.0, abs(q[j])) if central else 1e-6 * max(1.0, abs(q[j]))
            qp = q.copy()
            qp[j] += step
            if central:
                qm = q.copy()
                qm[j] -= step
                J[:, j] = ((self.h(qp) - self.h(qm)) / (2 * step) / _RES_SCALE)[m]
            else:
                J[:, j] = ((self.h(qp) - h0) / step / _RES_SCALE)[m]
        return J


def _bounds() -> tuple[np.ndarray, np.ndarray]:
    lo = np.array([0.01, -1e3, math.log(1e-3), math.log(1e-2), 0.0, 0.6, -20.0])
    hi = np.array([10.0, 1e3, math.log(5.0), math.log(1e3), 100.0, 2.5, 20.0])
    return lo, hi


def _linear_kv_x0(u: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    M = np.column_stack([u, np.ones_like(u)])
    (kv, x0), *_ = np.linalg.lstsq(M, target, rcond=None)
    return float(kv), float(x0)


def fit_hysteresis(
    rec: Record,
    *,
    delta_form: str = "voltage",
    seed: int = 0,
    warmup: float = 0.0,
    global_budget: int = 12,
    decimate_to: int = 1000,
    substeps: int = BoucWenParams.substeps,
    initial: BoucWenParams | None = None,
    min_voltage_span: float = 10.0,
) -> HysteresisFit:
    """Fit the asymmetric Bouc-Wen model of eq (9) to a voltage/displacement record.

    Parameters
    ----------
    rec : Record
        Applied voltage (V) and actuator displacement (m) at a uniform rate, starting from rest
        (h = 0). It is validated first (:func:`piezoscan.identify.data.validate`).
    delta_form : {"voltage", "rate"}
        Asymmetry term: the paper's printed ``delta u sgn(h)`` or ``delta u' sgn(h)``.
    seed : int
        Seed of the global search (same seed, same fit).
    warmup : float
        Seconds at the start left out of the residual (the model is still simulated from
        t = 0), for records that do not start at rest.
    global_budget : int
        Generations of the differential evolution (0 skips it; then ``initial`` or a default
        start is used).
    decimate_to : int
        Samples the global search uses (every k-th sample); the first local pass uses four
        times as many, the last one the whole record.
    substeps : int
        Most sub-steps of the model along one voltage jump (see ``BoucWenParams``).
    initial : BoucWenParams, optional
        Starting point for the local search instead of the global search's best.
    min_voltage_span : float
        Smallest peak-to-peak voltage accepted, V.

    Returns
    -------
    HysteresisFit
        Parameters, standard errors, correlations and fit quality.
    """
    check_choice("delta_form", delta_form, DELTA_FORMS)
    validate(rec, min_voltage_span=min_voltage_span, need_reversal=True)
    prob = _Problem(rec, delta_form, substeps, warmup)
    lo, hi = _bounds()
    k = max(1, rec.n // decimate_to)
    u_dec, x_dec, m_dec = prob.u[::k].copy(), prob.x[::k], prob.mask[::k]
    dt_dec = prob.dt * k

    def vp_cost(z: np.ndarray) -> float:
        q = np.concatenate([[1.0, 0.0], z])
        h = prob.h(q, u_dec, dt_dec)
        kv, x0 = _linear_kv_x0(u_dec[m_dec], (x_dec - h)[m_dec])
        r = (kv * u_dec + x0 + h - x_dec)[m_dec]
        return float(np.dot(r, r))

    if initial is not None:
        q0 = prob.to_q(np.array([getattr(initial, p) for p in PARAM_NAMES]))
        q0 = np.clip(q0, lo + 1e-9, hi - 1e-9)
    elif global_budget > 0:
        de = differential_evolution(
            vp_cost, list(zip(lo[2:], hi[2:], strict=True)), seed=seed, maxiter=global_budget,
            popsize=8, tol=1e-8, polish=False, init="sobol", updating="deferred",
        )
        z = de.x
        q0 = np.concatenate([[1.0, 0.0], z])
    else:
        q0 = prob.to_q(np.array([getattr(BoucWenParams(delta_form=delta_form), p)
                                 for p in PARAM_NAMES]))
        q0 = np.clip(q0, lo + 1e-9, hi - 1e-9)
    # kv, x0 for the start by linear least squares.
    h = prob.h(q0)
    kv, x0 = _linear_kv_x0(prob.u[prob.mask], (prob.x - h)[prob.mask])
    q0[0] = np.clip(kv / prob.kv_s, lo[0] + 1e-9, hi[0] - 1e-9)
    q0[1] = np.clip(x0 / H_REF, lo[1] + 1e-9, hi[1] - 1e-9)

    # Local pass on a less decimated record, then on the full record.
    full = (prob.u, prob.x, prob.mask, prob.dt)
    k = max(1, rec.n // (4 * decimate_to))
    if k > 1:
        prob.u, prob.x, prob.mask, prob.dt = (prob.u[::k].copy(), prob.x[::k], prob.mask[::k],
                                              prob.dt * k)
        sol = least_squares(prob.residual, q0, jac=prob.jacobian, bounds=(lo, hi),
                            x_scale="jac", max_nfev=60)
        q0 = sol.x
        prob.u, prob.x, prob.mask, prob.dt = full
    sol = least_squares(prob.residual, q0, jac=prob.jacobian, bounds=(lo, hi), x_scale="jac",
                        max_nfev=40, xtol=1e-10, ftol=1e-12)
    q = sol.x
    return _report(prob, q, rec, seed, warmup)


def _report(prob: _Problem, q: np.ndarray, rec: Record, seed: int, warmup: float):
    r = prob.residual(q) * _RES_SCALE
    J = prob.jacobian(q, central=True)
    n_res, n_par = J.shape
    s2 = float(np.dot(r / _RES_SCALE, r / _RES_SCALE)) / max(1, n_res - n_par)
    JTJ = J.T @ J
    cov_q = np.linalg.pinv(JTJ) * s2
    # Change of variables theta(q): Jacobian by central differences.
    T = np.empty((7, 7))
    for j in range(7):
        step = 1e-6 * max(1.0, abs(q[j]))
        qp, qm = q.copy(), q.copy()
        qp[j] += step
        qm[j] -= step
        T[:, j] = (prob.physical(qp) - prob.physical(qm)) / (2 * step)
    cov = T @ cov_q @ T.T
    theta = prob.physical(q)
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    corr = _correlation(cov)
    corr_q = _correlation(cov_q)
    flagged = []
    for i, name in enumerate(PARAM_NAMES):
        reasons = []
        if name != "x0" and theta[i] != 0.0 and std[i] > REL_STD_LIMIT * abs(theta[i]):
            reasons.append(f"relative std error {100 * std[i] / abs(theta[i]):.3g} %")
        if name == "x0" and std[i] > REL_STD_LIMIT * float(np.ptp(rec.x)):
            reasons.append("std error above 10 % of the displacement span")
        others = [f"{PARAM_NAMES[j]} ({corr[i, j]:+.3f})" for j in range(7)
                  if j != i and abs(corr[i, j]) > CORR_LIMIT]
        if others:
            reasons.append("correlated with " + ", ".join(others))
        if reasons:
            flagged.append(f"{name}: " + "; ".join(reasons))
    params = prob.params(q)
    x_fit = actuator_displacement(params.as_array(), prob.u, prob.h(q))
    res = (rec.x - x_fit)[prob.mask]
    rmse = float(np.sqrt(np.mean(res**2)))
    lw_m, lw_f = _loop_widths(rec, x_fit)
    return HysteresisFit(
        params=params,
        std_errors={name: float(std[i]) for i, name in enumerate(PARAM_NAMES)},
        correlation=corr,
        correlation_fit=corr_q,
        poorly_determined=flagged,
        rmse=rmse,
        nrmse=rmse / float(np.ptp(rec.x)),
        max_error=float(np.max(np.abs(res))),
        loop_width_measured=lw_m,
        loop_width_fitted=lw_f,
        x_fit=x_fit,
        record=rec,
        n_evaluations=prob.n_eval,
        seed=seed,
        warmup=warmup,
        q=q,
        cov_fit=cov_q,
    )


def _correlation(cov: np.ndarray) -> np.ndarray:
    d = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        c = cov / np.outer(d, d)
    c[~np.isfinite(c)] = 0.0
    np.fill_diagonal(c, 1.0)
    return np.clip(c, -1.0, 1.0)


def fundamental_period(t: np.ndarray, u: np.ndarray) -> float | None:
    """Period of the strongest spectral line of ``u`` (s), or None when there is none."""
    v = u - u.mean()
    if v.shape[0] < 8 or not np.any(v):
        return None
    spec = np.abs(np.fft.rfft(v))
    i = int(np.argmax(spec[1:])) + 1
    dt = float(np.median(np.diff(t)))
    f = i / (v.shape[0] * dt)
    # A strongly periodic record has most power in one line.
    if spec[i] ** 2 < 0.5 * np.sum(spec[1:] ** 2):
        return None
    return 1.0 / f


def _loop_widths(rec: Record, x_fit: np.ndarray) -> tuple[float | None, float | None]:
    T = fundamental_period(rec.t, rec.u)
    if T is None:
        return None, None
    m = int(round(T / rec.sample_time))
    if m < 8 or m > rec.n:
        return None, None
    sl = slice(rec.n - m, rec.n)
    try:
        return loop_width(rec.u[sl], rec.x[sl]), loop_width(rec.u[sl], x_fit[sl])
    except ValueError:
        return None, None


def hysteresis_record(
    params: BoucWenParams,
    u: np.ndarray,
    sample_rate_hz: float,
    noise_rms: float = 0.0,
    seed: int = 0,
) -> Record:
    """Synthetic record: ``params``' actuator displacement for voltage ``u`` plus seeded noise.

    The noise is :meth:`piezoscan.stage.SensorParams.noise` of the given seed.
    """
    from ..hysteresis import Actuator
    from ..stage import SensorParams

    u = np.ascontiguousarray(u, dtype=float)
    x = Actuator(params, 1.0 / sample_rate_hz).simulate(u)
    if noise_rms > 0.0:
        x = x + SensorParams(noise_rms=noise_rms, seed=seed).noise(u.shape[0])
    t = np.arange(u.shape[0]) / sample_rate_hz
    return Record(t, u, x, source="simulation", units=("s", "V", "m"))
