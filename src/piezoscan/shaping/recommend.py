"""Recommend an input shaper for a stage, the way Klipper's ``calibrate_shaper`` does.

For each design of :data:`~piezoscan.shaping.SHAPERS` (designed for the stage's mode, skipped
when the design's damping range excludes the mode's damping) :func:`recommend` computes

- the residual vibration of the *digitised* shaper (the FIR taps the loop runs) over the
  frequency band ``f0 (1 -+ u)`` and a set of damping ratios, and its worst case there;
- the delay it adds: the taps' duration and their mean delay (:func:`mean_delay_samples`);
- the tracking error of the loop (:func:`piezoscan.loop.simulate`) on a short test
  trajectory, a triangle.

**Ranking rule.** A shaper *meets* the threshold when its worst-case residual vibration is
<= ``threshold`` (default 5 %). Shapers that meet it come first, by mean delay (shortest
first; mean delays equal within 0.01 sample count as a tie, broken by the RMS tracking
error); then those that do not, by worst-case vibration. The first is recommended. When none
meets the threshold the most robust one (lowest worst case) is recommended and the reasons
say so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..stage import StageParams
from .designs import SHAPERS, design
from .digitizing import digitize, mean_delay_samples
from .residual import residual_vibration_curve

__all__ = [
    "DEFAULT_FREQUENCY_UNCERTAINTY",
    "DEFAULT_THRESHOLD",
    "Candidate",
    "Recommendation",
    "default_damping_ratios",
    "recommend",
    "trial_trajectory",
]

DEFAULT_FREQUENCY_UNCERTAINTY = 0.1
"""Default relative frequency uncertainty ``u``: the mode may lie anywhere in ``f0 (1 -+ u)``."""
DEFAULT_THRESHOLD = 0.05
"""Default worst-case residual vibration a shaper must stay within to be acceptable (5 %)."""
TRAJECTORY_S = 0.2
"""Length of the test trajectory, s."""
TRAJECTORY_HZ = 25.0
"""Frequency of the test triangle, Hz."""
TRAJECTORY_UM = (0.0, 10.0)
"""Low and high level of the test triangle, µm."""
SCORE_FROM_S = 0.04
"""Start of the scoring window of the test trajectory, s (after the start-up transient)."""
_N_BAND = 201
_TIE_SAMPLES = 0.01


def default_damping_ratios(zeta: float) -> tuple[float, ...]:
    """Damping ratios evaluated by default: half, once and twice the mode's damping.

    Parameters
    ----------
    zeta : float
        The mode's damping ratio, in [0, 1).

    Returns
    -------
    tuple of float
        ``(zeta/2, zeta, 2 zeta)``, each capped at 0.99, duplicates removed.
    """
    return tuple(sorted({min(0.99, z) for z in (0.5 * zeta, zeta, 2.0 * zeta)}))


def trial_trajectory(sample_rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """The test trajectory and its scoring mask: a 25 Hz triangle, 0 to 10 µm, 0.2 s.

    Parameters
    ----------
    sample_rate_hz : float
        Control rate, Hz.

    Returns
    -------
    x_d : numpy.ndarray
        Desired displacement, m.
    mask : numpy.ndarray of bool
        Samples scored (from :data:`SCORE_FROM_S` on).
    """
    from ..references import triangle

    t = np.arange(int(round(TRAJECTORY_S * sample_rate_hz))) / sample_rate_hz
    low, high = (v * 1e-6 for v in TRAJECTORY_UM)
    return triangle(t, TRAJECTORY_HZ, low, high), t >= SCORE_FROM_S


@dataclass
class Candidate:
    """One shaper evaluated for the stage.

    Attributes
    ----------
    name : str
        Registry name.
    taps : numpy.ndarray
        The digitised shaper (FIR taps at the sample rate).
    vibration_tolerance : float or None
        The EI family's tolerance used in the design (None for the others).
    duration_samples, mean_delay_samples : float
        Last tap index, and the taps' first moment, in samples.
    nominal_vibration : float
        Residual vibration at the design point (mode frequency and damping).
    worst_vibration : float
        Largest residual vibration over the band and the damping ratios.
    worst_at : tuple of float
        ``(frequency_hz, damping)`` where the worst case is.
    mace_um, rms_error_um : float
        Tracking error of the loop on the test trajectory (true displacement).
    meets : bool
        Whether ``worst_vibration <= threshold``.
    """

    name: str
    taps: np.ndarray = field(repr=False)
    vibration_tolerance: float | None
    duration_samples: float
    mean_delay_samples: float
    nominal_vibration: float
    worst_vibration: float
    worst_at: tuple[float, float]
    mace_um: float = math.nan
    rms_error_um: float = math.nan
    meets: bool = False


@dataclass
class Recommendation:
    """What :func:`recommend` found: the ranked candidates and the recommended one.

    Attributes
    ----------
    stage : StageParams
        The stage the shapers are designed for.
    sample_rate_hz, frequency_uncertainty, threshold : float
        The settings of the evaluation.
    damping_ratios : tuple of float
        Damping ratios the worst case is taken over.
    candidates : list of Candidate
        Ranked, best first (see the module's ranking rule).
    skipped : list of (str, str)
        Shapers left out and why.
    reasons : list of str
        Why the first candidate is recommended.
    no_shaper : dict
        Tracking error of the loop without a shaper (``mace_um``, ``rms_error_um``).
    """

    stage: StageParams
    sample_rate_hz: float
    frequency_uncertainty: float
    threshold: float
    damping_ratios: tuple[float, ...]
    candidates: list[Candidate]
    skipped: list[tuple[str, str]]
    reasons: list[str]
    no_shaper: dict

    @property
    def best(self) -> Candidate:
        """The recommended candidate."""
        return self.candidates[0]

    @property
    def band_hz(self) -> tuple[float, float]:
        """The frequency band the worst case is taken over, Hz."""
        f0, u = self.stage.natural_frequency_hz, self.frequency_uncertainty
        return f0 * (1.0 - u), f0 * (1.0 + u)

    def curve(self, candidate: Candidate, frequencies_hz: np.ndarray) -> np.ndarray:
        """Worst residual vibration over the damping ratios at each frequency.

        Parameters
        ----------
        candidate : Candidate
            One of :attr:`candidates`.
        frequencies_hz : numpy.ndarray
            Frequencies, Hz, > 0.

        Returns
        -------
        numpy.ndarray
            ``max over damping_ratios of V(f)``, shaped like ``frequencies_hz``.
        """
        return _worst_curve(candidate.taps, self.sample_rate_hz, frequencies_hz,
                            self.damping_ratios)

    def table(self) -> str:
        """The ranked table as text, one shaper a line."""
        fs = self.sample_rate_hz
        lines = [f"{'rank':>4}  {'shaper':9} {'worst V':>8} {'V(f0)':>8} {'duration':>9} "
                 f"{'mean delay':>11} {'MACE':>9} {'RMS err':>9}  meets",
                 f"{'':4}  {'':9} {'(%)':>8} {'(%)':>8} {'(ms)':>9} {'(ms)':>11} "
                 f"{'(µm)':>9} {'(µm)':>9}"]
        for i, c in enumerate(self.candidates, 1):
            lines.append(
                f"{i:>4}  {c.name:9} {100 * c.worst_vibration:8.2f} "
                f"{100 * c.nominal_vibration:8.3f} {1e3 * c.duration_samples / fs:9.4f} "
                f"{1e3 * c.mean_delay_samples / fs:11.4f} {c.mace_um:9.4f} "
                f"{c.rms_error_um:9.4f}  {'yes' if c.meets else 'no'}")
        lines.append(f"{'':4}  {'none':9} {'100.00':>8} {'100.000':>8} {0.0:9.4f} {0.0:11.4f} "
                     f"{self.no_shaper['mace_um']:9.4f} {self.no_shaper['rms_error_um']:9.4f}")
        return "\n".join(lines)

    def snippet(self) -> str:
        """The ``[shaper]`` table of a scenario file for the recommended shaper."""
        c = self.best
        lines = ["[shaper]", f'type = "{c.name}"',
                 f"design_frequency_hz = {self.stage.natural_frequency_hz:.6g}",
                 f"design_damping_ratio = {self.stage.zeta:.6g}"]
        if c.vibration_tolerance is not None:
            lines.append(f"vibration_tolerance = {c.vibration_tolerance:g}")
        return "\n".join(lines) + "\n"


def _worst_curve(taps: np.ndarray, fs: float, frequencies_hz: np.ndarray,
                 damping_ratios: Sequence[float]) -> np.ndarray:
    """Residual vibration of the taps, worst over ``damping_ratios``, at each frequency."""
    times = np.arange(taps.size, dtype=np.float64) / fs
    return np.max([residual_vibration_curve(taps, times, frequencies_hz, z)
                   for z in damping_ratios], axis=0)


def _check_settings(stage, sample_rate_hz, damping_ratios, frequency_uncertainty, threshold):
    """Check the settings of :func:`recommend`; return the damping ratios as a tuple."""
    if not isinstance(stage, StageParams):
        raise TypeError(f"stage must be a StageParams, got {type(stage).__name__}")
    fs = float(sample_rate_hz)
    if not (math.isfinite(fs) and fs > 2.0 * stage.natural_frequency_hz):
        raise ValueError(f"sample_rate_hz = {sample_rate_hz!r} must exceed twice the mode "
                         f"({2 * stage.natural_frequency_hz:.6g} Hz)")
    zetas = (default_damping_ratios(stage.zeta) if damping_ratios is None
             else tuple(float(z) for z in damping_ratios))
    if not zetas or any(not (0.0 <= z < 1.0) for z in zetas):
        raise ValueError(f"damping ratios = {list(zetas)!r} must be one or more numbers "
                         "in [0, 1)")
    u = float(frequency_uncertainty)
    if not 0.0 <= u < 1.0:
        raise ValueError(f"frequency uncertainty = {frequency_uncertainty!r} must be in [0, 1)")
    if not 0.0 < float(threshold) <= 1.0:
        raise ValueError(f"threshold = {threshold!r} must be in (0, 1]")
    return zetas


def _evaluate(name, stage, fs, zetas, band, tolerance) -> Candidate:
    """Design, digitise and score one shaper's vibration and delay."""
    f0, z0 = stage.natural_frequency_hz, stage.zeta
    tol = tolerance if SHAPERS[name].tolerance else None
    a, t = design(name, f0, z0, tol)
    taps = digitize(a, t, fs)
    grid = np.linspace(band[0], band[1], _N_BAND) if band[1] > band[0] else np.array([f0])
    times = np.arange(taps.size, dtype=np.float64) / fs
    surface = np.array([residual_vibration_curve(taps, times, grid, z) for z in zetas])
    iz, jf = np.unravel_index(int(np.argmax(surface)), surface.shape)
    nominal = float(residual_vibration_curve(taps, times, np.array([f0]), z0)[0])
    used_tol = None
    if SHAPERS[name].tolerance:
        from .insensitive import EI_VIBRATION_TOLERANCE

        used_tol = EI_VIBRATION_TOLERANCE if tolerance is None else float(tolerance)
    return Candidate(name, taps, used_tol, float(taps.size - 1), mean_delay_samples(taps),
                     nominal, float(surface[iz, jf]), (float(grid[jf]), float(zetas[iz])))


def _track(config, x_d, mask) -> dict:
    """MACE and RMS error (µm, true displacement) of one loop run."""
    from ..loop import simulate

    true = simulate(config, x_d, record="none", mask=mask).scores["true"]
    return {"mace_um": float(true["mace_um"]), "rms_error_um": float(true["rms_error_um"])}


def _rank(cands: list[Candidate]) -> list[Candidate]:
    """Order the candidates by the module's ranking rule."""
    def key(c: Candidate):
        if c.meets:
            return (0, round(c.mean_delay_samples / _TIE_SAMPLES), c.rms_error_um)
        return (1, c.worst_vibration, c.mean_delay_samples)

    return sorted(cands, key=key)


def _reasons(ranked: list[Candidate], threshold: float, u: float, fs: float) -> list[str]:
    """Why the first candidate is recommended, as sentences."""
    best = ranked[0]
    band = f"over ±{100 * u:g} % of the mode's frequency and the damping ratios"
    if not best.meets:
        return [f"no shaper keeps the worst-case residual vibration within "
                f"{100 * threshold:g} % {band}; {best.name} is the most robust "
                f"({100 * best.worst_vibration:.2f} %)"]
    out = [f"{best.name} keeps the worst-case residual vibration at "
           f"{100 * best.worst_vibration:.2f} % <= {100 * threshold:g} % {band}",
           f"it adds the shortest mean delay of those that do: "
           f"{1e3 * best.mean_delay_samples / fs:.4f} ms "
           f"(duration {1e3 * best.duration_samples / fs:.4f} ms)",
           f"tracking error on the test triangle: MACE {best.mace_um:.4f} µm, "
           f"RMS {best.rms_error_um:.4f} µm"]
    shorter = [c.name for c in ranked if c.mean_delay_samples < best.mean_delay_samples
               and not c.meets]
    if shorter:
        out.append(f"shorter shapers exceed the threshold: {', '.join(shorter)}")
    return out


def _candidates(names, base, zetas, band, vibration_tolerance, threshold, x_d, mask):
    """(evaluated candidates, skipped (name, reason)) of the shapers ``names`` on ``base``."""
    from dataclasses import replace

    stage, fs = base.stage, base.sample_rate_hz
    cands, skipped = [], []
    for name in names:
        if name not in SHAPERS:
            raise ValueError(f"candidate {name!r} is not a known shaper; allowed: "
                             f"{', '.join(SHAPERS)}")
        spec = SHAPERS[name]
        if not spec.damping.contains(stage.zeta):
            skipped.append((name, f"defined for damping in {spec.damping.text()}, the mode has "
                                  f"{stage.zeta:.4g}"))
            continue
        c = _evaluate(name, stage, fs, zetas, band, vibration_tolerance)
        c.meets = c.worst_vibration <= threshold
        cfg = replace(base, shaper=name,
                      shaper_tolerance=c.vibration_tolerance if spec.tolerance else None)
        c.mace_um, c.rms_error_um = _track(cfg, x_d, mask).values()
        cands.append(c)
    return cands, skipped


def recommend(
    stage: StageParams,
    sample_rate_hz: float = 50e3,
    *,
    damping_ratios: Sequence[float] | None = None,
    frequency_uncertainty: float = DEFAULT_FREQUENCY_UNCERTAINTY,
    threshold: float = DEFAULT_THRESHOLD,
    vibration_tolerance: float | None = None,
    actuator=None,
    controller: str = "pid",
    candidates: Sequence[str] | None = None,
) -> Recommendation:
    """Evaluate every shaper design for ``stage`` and recommend one (see the module's rule).

    Parameters
    ----------
    stage : StageParams
        The stage's mode; every shaper is designed for its frequency and damping.
    sample_rate_hz : float
        Control rate the shaper is digitised at, Hz (default 50 kHz).
    damping_ratios : sequence of float, optional
        Damping ratios the worst case is taken over (default
        :func:`default_damping_ratios`: half, once and twice the mode's damping).
    frequency_uncertainty : float
        Relative uncertainty ``u`` of the mode's frequency: the worst case is over
        ``f0 (1 -+ u)`` (default 0.1, ±10 %; 0 evaluates the mode's frequency only).
    threshold : float
        Worst-case residual vibration a shaper must stay within (default 0.05).
    vibration_tolerance : float, optional
        Tolerance of the EI-family designs (default theirs, 5 %).
    actuator : BoucWenParams, optional
        The actuator of the loop simulation (default the package's).
    controller : str
        Feedback law of the loop simulation (default ``"pid"``: no adaptation transient).
    candidates : sequence of str, optional
        Registry names to evaluate (default all of :data:`SHAPERS`).

    Returns
    -------
    Recommendation
        The ranked candidates, the skipped ones with the reason, and the reasons.

    Raises
    ------
    ValueError
        For out-of-range settings, an unknown candidate or no candidate left.
    """
    from dataclasses import replace

    from ..loop import LoopConfig

    zetas = _check_settings(stage, sample_rate_hz, damping_ratios, frequency_uncertainty,
                            threshold)
    fs, u = float(sample_rate_hz), float(frequency_uncertainty)
    f0 = stage.natural_frequency_hz
    band = (f0 * (1.0 - u), f0 * (1.0 + u))
    names = list(SHAPERS) if candidates is None else list(candidates)
    base = LoopConfig(sample_rate_hz=fs, stage=stage, controller=controller, shaper="none")
    if actuator is not None:
        base = replace(base, actuator=actuator)
    x_d, mask = trial_trajectory(fs)
    cands, skipped = _candidates(names, base, zetas, band, vibration_tolerance, threshold,
                                 x_d, mask)
    if not cands:
        raise ValueError("no shaper is defined for this mode's damping "
                         f"({stage.zeta:.4g})")
    ranked = _rank(cands)
    return Recommendation(stage, fs, u, float(threshold), zetas, ranked, skipped,
                          _reasons(ranked, float(threshold), u, fs), _track(base, x_d, mask))
