"""The closed loop of one axis (paper Fig. 11), sampled at a fixed control rate.

The signal path is the architecture. Each sample k, in this order::

    y   = sensor(X)                                   noise, bandwidth, ADC, delay
    r   = shaper(x_d) / r_scale                       ZVD, then the command in volts
    xm  = reference model(r)                          eq (42), shared by both controllers
    u   = controller(r, xm, y)                        RMRAC | PID | open loop
    u  += u_add                                       learning feedforward (chain_step_add), or 0
    u_a = amplifier(linearizer(u))                    u - h_hat/kv, then limits and DAC
    h_hat <- observer(u_a)                            eq (7), driven by the applied voltage
    h   = actuator(u_a)                               asymmetric Bouc-Wen
    v_c = creep(u_a + h / kv)                         none by default (piezoscan.creep)
    X   <- stage(v_c, f)                              eq (41), N modes, exact ZOH

The lines from r to the observer are the controller side (:func:`piezoscan.chain.chain_step`,
the same kernel a real-time loop calls through :class:`~piezoscan.chain.ControllerChain`); the
last three the plant (:func:`piezoscan.plant.plant_step`). :func:`run_kernel` runs a whole
record without leaving compiled code.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._jit import njit
from .amplifier import AmplifierParams
from .chain import ControllerArrays, ControllerChain, chain_step
from .control.base import Controller
from .control.dispatch import CONTROLLER_CLASSES
from .control.feedforward import FeedforwardParams
from .control.pid import PIDParams
from .control.registry import MODES, RMRAC_MODE
from .control.rmrac import S_EHAT, S_PHI0, S_PHI1, S_PHI2, RMRACParams
from .creep import CreepParams
from .hysteresis import BoucWenParams
from .plant import plant_arrays, plant_step
from .recording import BLOCK_SAMPLES, Recorder, record_names
from .results import SIGNAL_UNITS, SIGNALS, LoopResult
from .sensor import SensorParams, sensor_step
from .shaping import DIGITIZE_METHODS, SHAPERS, convolve, design, digitize
from .stage import StageParams, check_sample_rate, stage_position
from .validation import (
    MAX_SHAPER_TAPS,
    check_bool,
    check_choice,
    check_instance,
    check_mask,
    check_positive,
)

SHAPER_NAMES = ("none", *SHAPERS)
SHAPER_MODES = ("all", "dominant")
SIGNAL_COLUMNS = {name: i for i, name in enumerate(SIGNALS[2:])}
"""Column of each signal in the kernels' output array (SIGNALS without t and x_d)."""
N_OUT = len(SIGNAL_COLUMNS)


@dataclass(frozen=True)
class LoopConfig:
    """Everything that defines a run of one axis.

    Parameters
    ----------
    sample_rate_hz : float
        Control rate, Hz, in [100, 1e7] (``SAMPLE_RATE_HZ``; default 50 kHz: the paper's PID
        is unstable sampled at 10-20 kHz, MATH.md section 7). Must exceed twice the stage
        resonance.
    stage : StageParams
        The true stage axis (eq. 41; one or several modes).
    creep : CreepParams
        The actuator's creep, in series after the hysteresis (default: none).
    actuator : BoucWenParams
        The true actuator (eq. 9).
    observer : BoucWenParams or None
        The observer's model; ``None`` means a perfect observer (same as ``actuator``).
    amplifier : AmplifierParams
        Voltage limits and DAC.
    sensor : SensorParams
        Noise, bandwidth, ADC, delay and seed.
    controller : {"rmrac", "pid", "open"}
        Feedback law; ``"open"`` applies ``feedforward.gain * r``.
    rmrac, pid : parameter sets
        Parameters of each controller.
    feedforward : FeedforwardParams or None
        Open-loop gain; ``None`` (default) is :func:`open_loop_gain`, the static inverse of the
        stage (reference-model DC gain / stage DC gain), so ``"open"`` tracks x_d statically.
        ``FeedforwardParams(1.0)`` applies the command r as a voltage.
    shaper : {"none", "zv", "zvd", "zvdd", "mzv", "ei", "2hump_ei", "3hump_ei"}
        Input shaper on the desired displacement (default ``"zvd"``, the paper's ZVDS). On the
        sample grid it may have at most ``MAX_SHAPER_TAPS`` (16384) taps: 0.33 s of delay at
        50 kHz, a shaper designed for a mode above a few Hz.
    shaper_model : StageParams or None
        Model the shaper is designed for; ``None`` means the true stage.
    shaper_modes : {"all", "dominant"}
        Design the shaper for every mode of ``shaper_model`` (one shaper per mode, convolved:
        :func:`piezoscan.shaping.convolve`) or for its dominant mode only. The same for a
        stage of one mode.
    shaper_tolerance : float or None
        Vibration tolerance of an EI-family shaper, in [0.01, 0.1]; ``None`` is its default
        (5 %). Refused for the other shapers.
    shaper_method : {"split", "round"}
        How impulse times are put on the sample grid.
    linearize : bool
        Feedforward hysteresis linearisation on (eq. 8).

    Raises
    ------
    TypeError
        A field of the wrong type (a parameter set that is not one, a string that is not a
        string), naming the field.
    ValueError
        A value outside its range, naming it (the parameter sets check their own fields).
    """

    sample_rate_hz: float = 50e3
    stage: StageParams = field(default_factory=StageParams)
    creep: CreepParams = field(default_factory=CreepParams)
    actuator: BoucWenParams = field(default_factory=BoucWenParams)
    observer: BoucWenParams | None = None
    amplifier: AmplifierParams = field(default_factory=AmplifierParams)
    sensor: SensorParams = field(default_factory=SensorParams)
    controller: str = "rmrac"
    rmrac: RMRACParams = field(default_factory=RMRACParams)
    pid: PIDParams = field(default_factory=PIDParams)
    feedforward: FeedforwardParams | None = None
    shaper: str = "zvd"
    shaper_model: StageParams | None = None
    shaper_modes: str = "all"
    shaper_method: str = "split"
    shaper_tolerance: float | None = None
    linearize: bool = True

    def __post_init__(self) -> None:
        for name, cls, optional in _FIELD_TYPES:
            check_instance(name, getattr(self, name), cls, optional)
        check_sample_rate(self.sample_rate_hz, self.stage)
        check_choice("controller", self.controller, tuple(MODES))
        check_choice("shaper", self.shaper, SHAPER_NAMES)
        check_choice("shaper_method", self.shaper_method, DIGITIZE_METHODS)
        check_choice("shaper_modes", self.shaper_modes, SHAPER_MODES)
        check_bool("linearize", self.linearize)
        check_shaper_length(self)

    @property
    def sample_time(self) -> float:
        """Control period, s."""
        return 1.0 / self.sample_rate_hz

    @property
    def observer_params(self) -> BoucWenParams:
        """The observer's model (the actuator's when no mismatch is set)."""
        return self.observer if self.observer is not None else self.actuator

    def shaper_taps(self) -> np.ndarray:
        """FIR taps of the digitised shaper at the control rate ([1.0] when off)."""
        if self.shaper == "none":
            return np.ones(1)
        amps, times = check_shaper_length(self)
        return digitize(amps, times, self.sample_rate_hz, method=self.shaper_method)

    def make_controller(self) -> Controller:
        """A new object of the selected controller, at rest (its kernel arrays inside)."""
        params = {"rmrac": self.rmrac, "pid": self.pid, "open": self.feedforward_params}
        return CONTROLLER_CLASSES[self.controller](params[self.controller], self.sample_time)

    @property
    def feedforward_params(self) -> FeedforwardParams:
        """The open-loop gain in force (:func:`open_loop_gain` when ``feedforward`` is None)."""
        if self.feedforward is not None:
            return self.feedforward
        return FeedforwardParams(gain=open_loop_gain(self))


_FIELD_TYPES = (
    ("stage", StageParams, False), ("creep", CreepParams, False),
    ("actuator", BoucWenParams, False),
    ("observer", BoucWenParams, True), ("amplifier", AmplifierParams, False),
    ("sensor", SensorParams, False), ("rmrac", RMRACParams, False), ("pid", PIDParams, False),
    ("feedforward", FeedforwardParams, True), ("shaper_model", StageParams, True),
)
"""(field, class, may be None) of the parameter-set fields of :class:`LoopConfig`."""


def check_shaper_length(config: LoopConfig) -> tuple[np.ndarray, np.ndarray]:
    """The shaper's impulses (amplitudes, times in s), or ``ValueError`` when on the sample grid
    they would need more than :data:`~piezoscan.validation.MAX_SHAPER_TAPS` taps (checked
    before any tap is made: a shaper for 0.001 Hz would last 1000 s)."""
    if config.shaper == "none":
        if config.shaper_tolerance is not None:
            raise ValueError("shaper_tolerance is set but shaper = 'none'")
        return np.ones(1), np.zeros(1)
    model = config.shaper_model or config.stage
    modes = model.modes if config.shaper_modes == "all" else (model.dominant,)
    shapers = [design(config.shaper, m.natural_frequency_hz, m.zeta, config.shaper_tolerance)
               for m in modes]
    amps, times = shapers[0] if len(shapers) == 1 else convolve(*shapers)
    f = min(m.natural_frequency_hz for m in modes)
    fs = config.sample_rate_hz
    taps = float(np.max(times)) * fs + 2.0
    if taps > MAX_SHAPER_TAPS:
        longest = (MAX_SHAPER_TAPS - 2) / fs
        raise ValueError(
            f"shaper = {config.shaper!r} designed for {f:.4g} Hz lasts {np.max(times):.4g} s, "
            f"{taps:.3g} taps at {fs:g} Hz; allowed: at most {MAX_SHAPER_TAPS} taps ({longest:.3g} "
            f"s at this rate: a design frequency above {f * taps / MAX_SHAPER_TAPS:.3g} Hz)"
        )
    return amps, times


@njit(cache=True)
def run_kernel(x_d, f, noise, dt, c, p, out):
    """Run the loop over a whole record; fills ``out`` (n x N_OUT). States end updated.

    ``c`` and ``p`` are the axis's :class:`ControllerArrays` and
    :class:`~piezoscan.plant.PlantArrays`.
    """
    taps, shaper_buf, r_scale, Adm, Bdm, s_ref, mode, cp, cs, lin_on, p_obs, s_obs, amp_p = c
    p_act, s_act, p_creep, s_creep, Ad, Bd, s_stage, sens_p, s_sens = p
    for k in range(x_d.shape[0]):
        x = stage_position(s_stage)
        y = sensor_step(sens_p, s_sens, x, noise[k])
        r, xm, u, u_a, sat = chain_step(
            taps, shaper_buf, r_scale, Adm, Bdm, s_ref, mode, cp, cs, lin_on, p_obs, s_obs,
            amp_p, x_d[k], y, dt,
        )
        h = plant_step(p_act, s_act, p_creep, s_creep, Ad, Bd, s_stage, u_a, f[k], dt)
        record_sample(out, k, r, xm, x, y, u, u_a, h, s_obs, mode, cs, sat)


@njit(cache=True, inline="always")
def record_sample(out, k, r, xm, x, y, u, u_a, h, s_obs, mode, cs, sat):
    """Write sample ``k`` of a run into row ``k`` of ``out`` (columns of SIGNALS[2:])."""
    out[k, 0] = r
    out[k, 1] = xm
    out[k, 2] = x
    out[k, 3] = y
    out[k, 4] = u
    out[k, 5] = u_a
    out[k, 6] = h
    out[k, 7] = s_obs[0]
    if mode == RMRAC_MODE:
        out[k, 8] = cs[S_PHI0]
        out[k, 9] = cs[S_PHI1]
        out[k, 10] = cs[S_PHI2]
        out[k, 11] = cs[S_EHAT]
    out[k, 12] = 1.0 if sat else 0.0


def simulate(
    config: LoopConfig,
    x_d: np.ndarray,
    disturbance: np.ndarray | None = None,
    *,
    record: str | Sequence[str] = "all",
    stream_to: str | Path | None = None,
    mask: np.ndarray | None = None,
) -> LoopResult:
    """Simulate one axis following desired displacement ``x_d`` (m), one sample per period.

    Parameters
    ----------
    config : LoopConfig
        The run's configuration.
    x_d : ndarray
        Desired displacement at the control rate, m (1-D, at least 2 samples, finite).
    disturbance : ndarray, optional
        Disturbance f at each sample (same length), in the units of the stage's b1.
    record : "all", "none" or list of str
        Signals to keep (names of :data:`SIGNALS`); the others are empty arrays. ``"none"``
        keeps only what ``mask`` scores and the final gains, in memory that does not grow with
        the run.
    stream_to : path, optional
        Write the kept signals to ``<signal>.npy`` files in this folder as the run goes; the
        result's signals are memory maps of them.
    mask : ndarray of bool, optional
        Samples to score: the result's ``scores`` are then
        :func:`piezoscan.run_metrics.scores` of the run, reduced as it goes.

    Returns
    -------
    LoopResult
        The run's signals: with ``record="all"`` in memory, views of one array (no copies);
        a subset is copied out of each block; streamed signals are memory maps. The same
        configuration (seed included) gives the same result, bit for bit, whatever is kept.
    """
    from .run_metrics import N_ACC, accumulate_into, reported_gains, scores_from_accumulator

    x_d = check_desired(x_d)
    f = None if disturbance is None else check_disturbance(disturbance, x_d)
    n = x_d.shape[0]
    m = None if mask is None else check_mask(mask, n)
    names = record_names(record, SIGNAL_COLUMNS)
    rec = Recorder(n, names, SIGNAL_COLUMNS, stream_to)
    chain = ControllerChain(config)
    plant = plant_arrays(config)
    noise_stream = config.sensor.noise_stream()
    acc = np.zeros(N_ACC)
    c = SIGNAL_COLUMNS
    no_force = np.zeros(min(n, BLOCK_SAMPLES))
    for k0 in range(0, n, BLOCK_SAMPLES):
        b = min(BLOCK_SAMPLES, n - k0)
        noise = noise_stream(b)
        out = rec.block(k0, b)
        fb = no_force[:b] if f is None else f[k0:k0 + b]
        run_kernel(x_d[k0:k0 + b], fb, noise, config.sample_time, chain.arrays, plant, out)
        if m is not None:
            accumulate_into(acc, x_d[k0:k0 + b], out[:, c["x_m"]], out[:, c["x"]],
                            out[:, c["y"]], out[:, c["saturated"]], m[k0:k0 + b])
        rec.keep(k0, out)
    gains = tuple(float(g) for g in chain.controller.gains)
    signals = rec.close()
    empty = np.empty(0)
    keep_time = bool(names) or record != "none"
    result = LoopResult(
        t=time_axis(n, config.sample_time) if keep_time else empty, x_d=x_d, config=config,
        **{name: signals.get(name, empty) for name in SIGNAL_COLUMNS}, gains=gains,
    )
    if m is not None:
        result.scores = scores_from_accumulator(acc, reported_gains(config.controller, gains))
    return result


def time_axis(n: int, dt: float) -> np.ndarray:
    """Sample times k dt, s (built in place: one array of n floats)."""
    t = np.arange(n, dtype=float)
    t *= dt
    return t


def check_record(
    x_d: np.ndarray, disturbance: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(x_d, f) as contiguous float arrays, or ``ValueError`` naming what is wrong.

    ``x_d`` must be 1-D with at least 2 finite samples; ``disturbance`` (zeros when None) finite
    and of the same shape.
    """
    x_d = check_desired(x_d)
    if disturbance is None:
        return x_d, np.zeros(x_d.shape[0])
    return x_d, check_disturbance(disturbance, x_d)


def check_desired(x_d: np.ndarray) -> np.ndarray:
    """``x_d`` as a contiguous float array: 1-D, at least 2 samples, finite."""
    x_d = np.ascontiguousarray(x_d, dtype=float)
    if x_d.ndim != 1 or x_d.shape[0] < 2:
        raise ValueError(f"x_d must be a 1-D array of at least 2 samples, got shape {x_d.shape}")
    if not np.all(np.isfinite(x_d)):
        raise ValueError("x_d contains NaN or infinite values")
    return x_d


def check_disturbance(disturbance: np.ndarray, x_d: np.ndarray) -> np.ndarray:
    """The disturbance as a contiguous float array, finite and of the shape of ``x_d``."""
    f = np.ascontiguousarray(disturbance, dtype=float)
    if f.shape != x_d.shape or not np.all(np.isfinite(f)):
        raise ValueError("disturbance must be finite and have the shape of x_d")
    return f


def result_from_output(config: LoopConfig, x_d: np.ndarray, out: np.ndarray) -> LoopResult:
    """The :class:`LoopResult` of a kernel's output array (n x N_OUT) for desired ``x_d``."""
    t = time_axis(x_d.shape[0], config.sample_time)
    cols = {name: np.ascontiguousarray(out[:, i]) for name, i in SIGNAL_COLUMNS.items()}
    return LoopResult(t=t, x_d=np.asarray(x_d, dtype=float), config=config, **cols)


def open_loop_gain(config: LoopConfig) -> float:
    """Feedforward gain that makes the open loop track x_d statically: r_scale / the stage's DC
    gain (all its modes)."""
    return check_positive("r_scale", config.rmrac.r_scale) / config.stage.total_dc_gain


__all__ = [
    "LoopConfig",
    "LoopResult",
    "ControllerChain",
    "ControllerArrays",
    "SIGNAL_COLUMNS",
    "record_sample",
    "SIGNALS",
    "SIGNAL_UNITS",
    "check_shaper_length",
    "simulate",
    "chain_step",
    "result_from_output",
    "check_record",
    "N_OUT",
    "run_kernel",
    "open_loop_gain",
]
