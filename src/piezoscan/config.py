"""Scenario files: read and check a TOML scenario into a :class:`~piezoscan.loop.LoopConfig`.

A scenario names everything a run of one axis needs (rate, duration, seed, stage, actuator,
observer mismatch, amplifier, sensor, shaper, controller and its gains, desired trajectory,
scoring window and outputs). Users type displacements in micrometres (keys ending ``_um``),
sensor noise in nanometres (``_nm``); everything is converted to SI (m, V, s) here, at the edge,
and nothing past this module sees a micrometre.

Every problem with the file is one :class:`ScenarioError` (a ``ValueError``) whose one-line
message names the key by its dotted path (``sensor.noise_rms_nm``) and says what is allowed:
an unknown key or section (with the closest known key suggested), a wrong type, a value out of
range, a missing file, a TOML syntax error. Errors raised by the parameter dataclasses
themselves are passed on prefixed with the section they came from.

The commented example scenario that ships with the package (:func:`example_text`) documents
every key; ``piezoscan simulate --example`` prints it.

Examples
--------
>>> sc = loads_scenario('''
... [run]
... duration_s = 0.05
... [reference]
... kind = "sine"
... frequency_hz = 20.0
... low_um = 1.0
... high_um = 11.0
... ''')
>>> sc.config.controller, sc.n_samples
('rmrac', 2500)
"""

from __future__ import annotations

import csv
import dataclasses
import difflib
import importlib
import math
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .control.feedforward import FeedforwardParams
from .control.pid import PIDParams
from .control.rmrac import PAPER_GAINS, RMRACParams
from .hysteresis import DELTA_FORMS, BoucWenParams
from .loop import SHAPER_NAMES, LoopConfig, LoopResult, open_loop_gain, simulate
from .metrics import window as time_window
from .references import multisine, sine, square, square_edges, time_vector, triangle
from .stage import AmplifierParams, SensorParams, StageParams
from .validation import interval_text

__all__ = [
    "ScenarioError",
    "Scenario",
    "ReferenceSpec",
    "OutputOptions",
    "load_scenario",
    "loads_scenario",
    "parse_scenario",
    "example_path",
    "example_text",
    "SCHEMA",
    "REFERENCE_KINDS",
    "OUTPUT_FORMATS",
    "config_as_dict",
]

UM = 1e6
"""Micrometres per metre (values typed in um are divided by this: exact for exact inputs)."""
NM = 1e9
"""Nanometres per metre."""

REFERENCE_KINDS = ("triangle", "sine", "square", "multisine", "triangle_sine", "file")
"""Desired-trajectory kinds a scenario can name."""
OUTPUT_FORMATS = ("csv", "npz", "both")
"""Formats the simulate command writes the signals in."""
FILE_UNITS = {"um": 1e6, "nm": 1e9, "m": 1.0}
"""Units of a reference file's displacement column and their count per metre."""


class ScenarioError(ValueError):
    """A problem with a scenario file, as one line naming the key.

    Parameters
    ----------
    message : str
        The full one-line message.
    key : str, optional
        Dotted path of the key at fault (``"sensor.noise_rms_nm"``), when there is one.
    """

    def __init__(self, message: str, key: str | None = None) -> None:
        super().__init__(message)
        self.key = key


# ---------------------------------------------------------------------------------------------
# Value specifications: each checks one TOML value and says what it allows.


def _toml_type(value: object) -> str:
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list):
        return "array"
    if isinstance(value, dict):
        return "table"
    return type(value).__name__


def _show(value: object) -> str:
    """A value as the user would have typed it in TOML."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, dict):
        return "{...}"
    if isinstance(value, list):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    return repr(value)


class _InvalidValueError(Exception):
    """Raised by a spec with the reason; turned into a ScenarioError naming the key."""


@dataclass(frozen=True)
class _Number:
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False

    def allowed(self) -> str:
        lo, hi = self.low, self.high
        if lo == -math.inf and hi == math.inf:
            return "a finite number"
        if hi == math.inf:
            return f"a number {'>' if self.low_open else '>='} {lo:g}"
        if lo == -math.inf:
            return f"a number {'<' if self.high_open else '<='} {hi:g}"
        return f"a number in {interval_text(lo, hi, self.low_open, self.high_open)}"

    def check(self, value: object) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _InvalidValueError("wrong type")
        v = float(value)
        if not math.isfinite(v):
            raise _InvalidValueError("not finite")
        bad_low = v <= self.low if self.low_open else v < self.low
        bad_high = v >= self.high if self.high_open else v > self.high
        if bad_low or bad_high:
            raise _InvalidValueError("out of range")
        return v


@dataclass(frozen=True)
class _Integer:
    low: int
    high: int

    def allowed(self) -> str:
        if self.high - self.low == 1:
            return f"the integer {self.low} or {self.high}"
        return f"an integer in [{self.low}, {self.high}]"

    def check(self, value: object) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise _InvalidValueError("wrong type")
        if not self.low <= value <= self.high:
            raise _InvalidValueError("out of range")
        return int(value)


@dataclass(frozen=True)
class _Bool:
    def allowed(self) -> str:
        return "true or false"

    def check(self, value: object) -> bool:
        if not isinstance(value, bool):
            raise _InvalidValueError("wrong type")
        return value


@dataclass(frozen=True)
class _Choice:
    options: tuple[str, ...]

    def allowed(self) -> str:
        return "one of " + ", ".join(f'"{o}"' for o in self.options)

    def check(self, value: object) -> str:
        if not isinstance(value, str):
            raise _InvalidValueError("wrong type")
        if value not in self.options:
            raise _InvalidValueError("not a known choice")
        return value


@dataclass(frozen=True)
class _Path:
    what: str = "file"

    def allowed(self) -> str:
        return f"a {self.what} path (a string, relative to the scenario file)"

    def check(self, value: object) -> str:
        if not isinstance(value, str):
            raise _InvalidValueError("wrong type")
        if not value.strip():
            raise _InvalidValueError("empty")
        return value


@dataclass(frozen=True)
class _Numbers:
    item: _Number
    length: int | None = None
    increasing: bool = False
    what: str = ""

    def allowed(self) -> str:
        item = self.item.allowed()
        item = "numbers" if item == "a finite number" else item.replace("a number", "numbers", 1)
        count = f"{self.length} " if self.length else "one or more "
        text = f"an array of {count}{item}"
        if self.increasing:
            text += ", increasing"
        if self.what:
            text += f" ({self.what})"
        return text

    def check(self, value: object) -> tuple[float, ...]:
        if not isinstance(value, list):
            raise _InvalidValueError("wrong type")
        if (self.length and len(value) != self.length) or not value:
            raise _InvalidValueError("wrong length")
        out = tuple(self.item.check(v) for v in value)
        if self.increasing and any(b <= a for a, b in zip(out, out[1:], strict=False)):
            raise _InvalidValueError("not increasing")
        return out


@dataclass(frozen=True)
class _OneOf:
    specs: tuple[Any, ...]

    def allowed(self) -> str:
        return " or ".join(s.allowed() for s in self.specs)

    def check(self, value: object) -> Any:
        for s in self.specs:
            try:
                return s.check(value)
            except _InvalidValueError:
                continue
        raise _InvalidValueError("no alternative")


_ANY = _Number()
_POS = _Number(0.0, low_open=True)
_NONNEG = _Number(0.0)
_ZETA = _Number(0.0, 1.0, low_open=True, high_open=True)
_DURATION = _Number(0.0, low_open=True)

_BOUC_WEN_KEYS = {
    "kv": _POS,
    "A": _POS,
    "beta": _ANY,
    "gamma": _ANY,
    "n": _POS,
    "delta": _ANY,
    "x0_um": _ANY,
    "delta_form": _Choice(DELTA_FORMS),
    "substeps": _Integer(1, 1024),
    "max_substep_v": _POS,
}
_MISMATCH_KEYS = ("kv", "A", "beta", "gamma", "n", "delta")
_INTEGRATION_KEYS = ("substeps", "max_substep_v")

STAGE_FORMS: dict[str, tuple[str, ...]] = {
    "coefficients": ("a0", "a1", "b0", "b1"),
    "modal": ("natural_frequency_hz", "damping_ratio", "dc_gain_um_per_v"),
    "physical": (
        "mass_kg",
        "damping_n_s_per_m",
        "stiffness_n_per_m",
        "magnification",
        "force_per_volt_n_per_v",
    ),
}
"""The three ways to give the stage axis, and their keys."""

# Which reference keys each kind uses (kind itself is always allowed).
_REFERENCE_USES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # kind: (required, optional)
    "triangle": (("frequency_hz", "low_um", "high_um"), ()),
    "sine": (("frequency_hz", "low_um", "high_um"), ()),
    "square": (("frequency_hz", "low_um", "high_um"), ()),
    "triangle_sine": (("frequency_hz", "low_um", "high_um"), ("switch_s",)),
    "multisine": (("frequencies_hz", "amplitudes", "low_um", "high_um"), ()),
    "file": (("file",), ("file_unit",)),
}

SCHEMA: dict[str, Any] = {
    "run": {
        "sample_rate_hz": _POS,
        "duration_s": _DURATION,
        "seed": _Integer(0, 2**63 - 1),
    },
    "model": {"file": _Path("model file")},
    "stage": {
        "a0": _POS,
        "a1": _POS,
        "b0": _POS,
        "b1": _ANY,
        "natural_frequency_hz": _POS,
        "damping_ratio": _ZETA,
        "dc_gain_um_per_v": _POS,
        "mass_kg": _POS,
        "damping_n_s_per_m": _POS,
        "stiffness_n_per_m": _POS,
        "magnification": _POS,
        "force_per_volt_n_per_v": _POS,
    },
    "actuator": dict(_BOUC_WEN_KEYS),
    "observer": {
        "linearize": _Bool(),
        "mismatch": {k: _POS for k in _MISMATCH_KEYS},
        "values": dict(_BOUC_WEN_KEYS),
    },
    "amplifier": {
        "u_min": _ANY,
        "u_max": _ANY,
        "dac_bits": _Integer(0, 32),
    },
    "sensor": {
        "noise_rms_nm": _NONNEG,
        "bandwidth_hz": _NONNEG,
        "adc_bits": _Integer(0, 32),
        "range_um": _Numbers(_ANY, 2, increasing=True, what="[min, max]"),
        "delay_samples": _Integer(0, 1),
    },
    "shaper": {
        "type": _Choice(SHAPER_NAMES),
        "method": _Choice(("split", "round")),
        "design_frequency_hz": _POS,
        "design_damping_ratio": _ZETA,
    },
    "controller": {
        "type": _Choice(("rmrac", "pid", "open")),
        "rmrac": {
            "q": _Numbers(_POS, 2),
            "adaptation_rates": _Numbers(_NONNEG, 3),
            "ks": _NONNEG,
            "boundary_layer": _NONNEG,
            "initial_gains": _OneOf((_Choice(("zero", "paper")), _Numbers(_ANY, 3))),
            "velocity_cutoff_hz": _NONNEG,
            "freeze_on_saturation": _Bool(),
        },
        "pid": {
            "kp": _NONNEG,
            "ki": _NONNEG,
            "kd": _NONNEG,
            "error_scale": _POS,
            "limits": _Numbers(_ANY, 2, increasing=True, what="[u_min, u_max] in V"),
            "tracking_time_s": _POS,
            "derivative_cutoff_hz": _NONNEG,
            "derivative_on_measurement": _Bool(),
        },
        "open": {"gain": _OneOf((_Choice(("auto",)), _ANY))},
    },
    "reference": {
        "kind": _Choice(REFERENCE_KINDS),
        "frequency_hz": _POS,
        "low_um": _ANY,
        "high_um": _ANY,
        "frequencies_hz": _Numbers(_POS),
        "amplitudes": _Numbers(_POS),
        "switch_s": _POS,
        "file": _Path("reference file"),
        "file_unit": _Choice(tuple(FILE_UNITS)),
    },
    "metrics": {"start_s": _NONNEG, "stop_s": _POS, "exclude_after_edges_s": _POS},
    "output": {
        "dir": _Path("folder"),
        "format": _Choice(OUTPUT_FORMATS),
        "plots": _Bool(),
    },
}
"""Every section and key a scenario may hold (nested dicts are sub-tables)."""


def _all_keys(schema: dict[str, Any], prefix: str = "") -> list[str]:
    out = []
    for k, v in schema.items():
        path = f"{prefix}{k}"
        out.append(path)
        if isinstance(v, dict):
            out.extend(_all_keys(v, path + "."))
    return out


_ALL_KEYS = _all_keys(SCHEMA)
_SYNONYMS = {
    "observer.enabled": "observer.linearize",
    "observer.enable": "observer.linearize",
    "controller.kind": "controller.type",
    "shaper.kind": "shaper.type",
    "reference.type": "reference.kind",
    "sensor.noise_nm": "sensor.noise_rms_nm",
}
"""Words people reach for that difflib would not map to the key they meant."""


# ---------------------------------------------------------------------------------------------
# Checking a parsed TOML document against the schema.


class _Context:
    """Where a scenario came from: names it in messages and resolves its relative paths."""

    def __init__(self, source: str, base_dir: Path) -> None:
        self.source = source
        self.base_dir = base_dir

    def error(self, message: str, key: str | None = None) -> ScenarioError:
        return ScenarioError(f"{self.source}: {message}", key=key)

    def bad_value(self, key: str, value: object, spec: Any, reason: str) -> ScenarioError:
        if reason == "wrong type":
            what = f"has the wrong type ({_toml_type(value)})"
        elif reason == "not finite":
            what = "is not finite"
        elif reason == "wrong length":
            n = len(value) if isinstance(value, list) else 0
            what = f"has {n} value{'' if n == 1 else 's'}"
        elif reason == "empty":
            what = "is empty"
        elif reason == "out of range":
            what = "is out of range"
        elif reason == "not increasing":
            what = "is not increasing"
        else:
            what = "is not allowed"
        return self.error(f"{key} = {_show(value)} {what}; allowed: {spec.allowed()}", key)

    def path(self, key: str, value: str, must_exist: bool = True) -> Path:
        p = Path(value).expanduser()
        if not p.is_absolute():
            p = self.base_dir / p
        if must_exist:
            if not p.exists():
                raise self.error(f'{key} = "{value}": file not found (looked for {p})', key)
            if not p.is_file():
                raise self.error(f'{key} = "{value}": {p} is not a file', key)
        return p


def _unknown(ctx: _Context, prefix: str, key: str, value: object, allowed: list[str]) -> None:
    """Raise the error for an unknown key, suggesting the closest known one."""
    dotted = f"{prefix}{key}"
    thing = f"section [{dotted}]" if isinstance(value, dict) else f"key {dotted}"
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
    if dotted in _SYNONYMS:
        near = [_SYNONYMS[dotted]]
    elif close:
        near = [f"{prefix}{close[0]}"]
    else:
        # The same key under another section (e.g. seed under [sensor] instead of [run]).
        near = [k for k in _ALL_KEYS if k.rsplit(".", 1)[-1] == key]
        if not near:
            leaves = sorted({k.rsplit(".", 1)[-1] for k in _ALL_KEYS})
            leaf = difflib.get_close_matches(key, leaves, n=1, cutoff=0.75)
            near = [k for k in _ALL_KEYS if leaf and k.rsplit(".", 1)[-1] == leaf[0]]
    hint = ""
    if near:
        shown = f"[{near[0]}]" if isinstance(schema_of(near[0]), dict) else near[0]
        hint = f" (did you mean {shown}?)"
    where = f"in [{prefix[:-1]}]" if prefix else "at the top level"
    raise ctx.error(f"unknown {thing}{hint}; allowed {where}: {', '.join(allowed)}", dotted)


def schema_of(dotted: str) -> Any:
    """The spec (or sub-table dict) of a dotted key of :data:`SCHEMA`; None if unknown."""
    node: Any = SCHEMA
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _check_table(
    ctx: _Context, data: dict[str, Any], schema: dict[str, Any], prefix: str = ""
) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        if key not in schema:
            _unknown(ctx, prefix, key, value, list(schema))
        spec = schema[key]
        if isinstance(spec, dict):
            if not isinstance(value, dict):
                raise ctx.error(
                    f"{dotted} = {_show(value)} must be a table: write it as a [{dotted}] "
                    "section",
                    dotted,
                )
            out[key] = _check_table(ctx, value, spec, dotted + ".")
        else:
            if isinstance(value, dict):
                raise ctx.error(
                    f"[{dotted}] is a section, but {dotted} is a value; allowed: "
                    f"{spec.allowed()}",
                    dotted,
                )
            try:
                out[key] = spec.check(value)
            except _InvalidValueError as exc:
                raise ctx.bad_value(dotted, value, spec, str(exc)) from None
    return out


def _build(ctx: _Context, section: str, factory: Any, *args: Any, **kwargs: Any) -> Any:
    """Call a parameter factory; its own ValueError comes back prefixed with the section."""
    try:
        return factory(*args, **kwargs)
    except ValueError as exc:
        raise ctx.error(f"{section}: {exc}", section) from None


# ---------------------------------------------------------------------------------------------
# The parts of a scenario that are not a LoopConfig.


@dataclass(frozen=True)
class ReferenceSpec:
    """The desired displacement of a scenario (SI).

    Parameters
    ----------
    kind : str
        One of :data:`REFERENCE_KINDS`.
    frequency_hz : float, optional
        Frequency of a periodic kind, Hz.
    low, high : float
        Lowest and highest desired displacement, m (periodic kinds and multisine).
    frequencies_hz, amplitudes : tuple of float
        Components of a multisine (relative amplitudes).
    switch_s : float, optional
        ``triangle_sine``: time at which the triangle gives way to the sine, s (default: the
        last whole triangle period before half the duration, or half the duration).
    file : Path, optional
        ``file``: the CSV or NPY file the samples were read from.
    file_times : ndarray, optional
        Times of the file's samples, s; ``None`` means one sample per control period.
    file_values : ndarray, optional
        The file's desired displacement, m.
    """

    kind: str
    frequency_hz: float | None = None
    low: float = 0.0
    high: float = 0.0
    frequencies_hz: tuple[float, ...] = ()
    amplitudes: tuple[float, ...] = ()
    switch_s: float | None = None
    file: Path | None = None
    file_times: np.ndarray | None = field(default=None, compare=False, repr=False)
    file_values: np.ndarray | None = field(default=None, compare=False, repr=False)

    def file_duration(self, sample_rate_hz: float) -> float:
        """Length of the file's trajectory, s (the default duration of a ``file`` scenario)."""
        if self.file_values is None:
            raise ValueError("not a file reference")
        if self.file_times is None:
            return self.file_values.shape[0] / sample_rate_hz
        return float(self.file_times[-1])

    def switch_time(self, duration_s: float) -> float:
        """Where ``triangle_sine`` switches from the triangle to the sine, s."""
        if self.switch_s is not None:
            return self.switch_s
        assert self.frequency_hz is not None
        periods = math.floor(0.5 * duration_s * self.frequency_hz)
        return periods / self.frequency_hz if periods >= 1 else 0.5 * duration_s

    def generate(self, t: np.ndarray) -> np.ndarray:
        """Desired displacement at times ``t`` (s, from 0 at the control rate), m.

        Past the end of a file the last value is held.
        """
        t = np.asarray(t, dtype=float)
        k = self.kind
        if k == "triangle":
            return triangle(t, self.frequency_hz, self.low, self.high)
        if k == "sine":
            return sine(t, self.frequency_hz, self.low, self.high)
        if k == "square":
            return square(t, self.frequency_hz, self.low, self.high)
        if k == "multisine":
            return multisine(t, self.frequencies_hz, self.amplitudes, self.low, self.high)
        if k == "triangle_sine":
            duration = t[-1] + (t[1] - t[0] if t.shape[0] > 1 else 0.0)
            ts = self.switch_time(duration)
            first = t < ts
            out = np.empty_like(t)
            out[first] = triangle(t[first], self.frequency_hz, self.low, self.high)
            out[~first] = sine(t[~first] - ts, self.frequency_hz, self.low, self.high)
            return out
        assert self.file_values is not None
        if self.file_times is None:
            n = t.shape[0]
            x = self.file_values[:n]
            if x.shape[0] < n:
                x = np.concatenate([x, np.full(n - x.shape[0], x[-1])])
            return x.copy()
        return np.interp(t, self.file_times, self.file_values)


@dataclass(frozen=True)
class OutputOptions:
    """What the simulate command writes.

    Parameters
    ----------
    dir : Path, optional
        Output folder (resolved against the scenario file); ``None`` leaves it to the command.
    format : {"csv", "npz", "both"}
        Format of the signals.
    plots : bool
        Write the PNG figures.
    """

    dir: Path | None = None
    format: str = "csv"
    plots: bool = True


@dataclass(frozen=True)
class Scenario:
    """A checked scenario: the loop configuration plus what to run it on and what to write.

    Parameters
    ----------
    config : LoopConfig
        The loop (SI).
    reference : ReferenceSpec
        The desired displacement.
    duration_s : float
        Length of the run, s.
    window_s : tuple of float
        Scoring window (start, stop), s; ``stop`` may be ``inf`` (to the end).
    exclude_after_edges_s : float
        Square references: time not scored after each edge, s (0: score everything).
    output : OutputOptions
        Output options.
    source : str
        Where the scenario came from (file path or ``"<string>"``).
    data : dict
        The scenario as read (the echo written beside the results).
    model_metadata : dict, optional
        Metadata of the ``[model]`` file, when one was used.
    """

    config: LoopConfig
    reference: ReferenceSpec
    duration_s: float
    window_s: tuple[float, float] = (0.0, math.inf)
    exclude_after_edges_s: float = 0.0
    output: OutputOptions = field(default_factory=OutputOptions)
    source: str = "<string>"
    data: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)
    model_metadata: dict[str, Any] | None = field(default=None, compare=False, repr=False)

    @property
    def n_samples(self) -> int:
        """Number of control samples in the run."""
        return int(round(self.duration_s * self.config.sample_rate_hz))

    def time(self) -> np.ndarray:
        """Sample times, s."""
        return time_vector(self.duration_s, self.config.sample_rate_hz)

    def desired(self) -> np.ndarray:
        """Desired displacement at every sample, m."""
        return self.reference.generate(self.time())

    def score_mask(self, t: np.ndarray) -> np.ndarray:
        """Samples of times ``t`` (s) that are scored: inside the window, outside edge gaps."""
        t = np.asarray(t, dtype=float)
        mask = time_window(t, *self.window_s)
        if self.exclude_after_edges_s > 0.0 and t.shape[0]:
            # On the sample grid: an edge at time te is sample round(te fs); the samples from
            # there on for round(d fs) samples are skipped (times compared as floats would
            # miss the edge sample when te is a hair above it).
            fs = self.config.sample_rate_hz
            k = np.rint(t * fs)
            edges = np.rint(square_edges(t, self.reference.frequency_hz) * fs)
            skip = max(1, int(round(self.exclude_after_edges_s * fs)))
            for e in edges:
                mask &= ~((k >= e) & (k < e + skip))
        return mask

    def run(self) -> LoopResult:
        """Simulate the scenario; the same scenario (seed included) gives the same result."""
        return simulate(self.config, self.desired())

    def with_duration(self, duration_s: float) -> Scenario:
        """A copy running for ``duration_s`` seconds (checked like ``run.duration_s``)."""
        ctx = _Context(self.source, Path("."))
        d = _check_duration(ctx, duration_s, self.config.sample_rate_hz)
        _check_window(ctx, self.window_s, d)
        new = replace(self, duration_s=d)
        _check_scored(ctx, new)
        return new


def _check_duration(ctx: _Context, duration: object, fs: float) -> float:
    key = "run.duration_s"
    try:
        d = _DURATION.check(duration)
    except _InvalidValueError as exc:
        raise ctx.bad_value(key, duration, _DURATION, str(exc)) from None
    n = int(round(d * fs))
    if n < 2:
        raise ctx.error(
            f"{key} = {d:g} gives {n} samples at {fs:g} Hz; allowed: a duration of at least "
            f"{2.0 / fs:g} s (2 samples)",
            key,
        )
    return d


def _check_scored(ctx: _Context, scenario: Scenario) -> None:
    if not scenario.score_mask(scenario.time()).any():
        raise ctx.error(
            f"metrics.exclude_after_edges_s = {scenario.exclude_after_edges_s:g} leaves no "
            f"sample to score in run.duration_s = {scenario.duration_s:g}; allowed: less than "
            "half the square period",
            "metrics.exclude_after_edges_s",
        )


def _check_window(ctx: _Context, window: tuple[float, float], duration: float) -> None:
    start, stop = window
    if start >= duration:
        raise ctx.error(
            f"metrics.start_s = {start:g} is not inside the run; allowed: a time before "
            f"run.duration_s = {duration:g}",
            "metrics.start_s",
        )
    if stop <= start:
        raise ctx.error(
            f"metrics.stop_s = {stop:g} must be greater than metrics.start_s = {start:g}",
            "metrics.stop_s",
        )


# ---------------------------------------------------------------------------------------------
# Building the configuration from the checked tables.


def _stage(ctx: _Context, sec: dict[str, Any]) -> StageParams:
    used = [f for f, keys in STAGE_FORMS.items() if any(k in sec for k in keys)]
    if len(used) > 1:
        first = {f: next(k for k in STAGE_FORMS[f] if k in sec) for f in used}
        mixed = " and ".join(f"stage.{k} ({f} form)" for f, k in first.items())
        raise ctx.error(
            f"{mixed} mix two ways of giving the stage; allowed: one of "
            + "; ".join(f"{f}: {', '.join(keys)}" for f, keys in STAGE_FORMS.items()),
            "stage",
        )
    if not used or used[0] == "coefficients":
        return _build(ctx, "stage", StageParams, **sec)
    form = used[0]
    missing = [k for k in STAGE_FORMS[form] if k not in sec]
    if missing:
        key = f"stage.{missing[0]}"
        raise ctx.error(
            f"{key} is missing; the {form} form needs all of {', '.join(STAGE_FORMS[form])}",
            key,
        )
    if form == "modal":
        return _build(
            ctx, "stage", StageParams.from_modal,
            sec["natural_frequency_hz"], sec["damping_ratio"], sec["dc_gain_um_per_v"] / UM,
        )
    return _build(ctx, "stage", StageParams.from_physical, **sec)


def _bouc_wen_kwargs(sec: dict[str, Any]) -> dict[str, Any]:
    kw = {k: v for k, v in sec.items() if k != "x0_um"}
    if "x0_um" in sec:
        kw["x0"] = sec["x0_um"] / UM
    return kw


def _observer(
    ctx: _Context, sec: dict[str, Any], actuator: BoucWenParams
) -> BoucWenParams | None:
    values = sec.get("values", {})
    mismatch = sec.get("mismatch", {})
    both = [k for k in mismatch if k in values]
    if both:
        key = f"observer.mismatch.{both[0]}"
        raise ctx.error(
            f"{key} and observer.values.{both[0]} are both set; allowed: a factor or a value, "
            "not both",
            key,
        )
    if not values and not mismatch:
        return None
    obs = _build(ctx, "observer.values", replace, actuator, **_bouc_wen_kwargs(values))
    if mismatch:
        obs = _build(ctx, "observer.mismatch", obs.scaled, **mismatch)
    return obs


def _sensor(ctx: _Context, sec: dict[str, Any], seed: int) -> SensorParams:
    kw: dict[str, Any] = {"seed": seed}
    if "noise_rms_nm" in sec:
        kw["noise_rms"] = sec["noise_rms_nm"] / NM
    for k in ("bandwidth_hz", "adc_bits", "delay_samples"):
        if k in sec:
            kw[k] = sec[k]
    if "range_um" in sec:
        kw["range_min"] = sec["range_um"][0] / UM
        kw["range_max"] = sec["range_um"][1] / UM
    return _build(ctx, "sensor", SensorParams, **kw)


def _rmrac(ctx: _Context, sec: dict[str, Any]) -> RMRACParams:
    kw = dict(sec)
    gains = kw.pop("initial_gains", None)
    if gains == "paper":
        kw["initial_gains"] = tuple(PAPER_GAINS)
    elif gains == "zero":
        kw["initial_gains"] = (0.0, 0.0, 0.0)
    elif gains is not None:
        kw["initial_gains"] = tuple(gains)
    return _build(ctx, "controller.rmrac", RMRACParams, **kw)


def _pid(ctx: _Context, sec: dict[str, Any], amplifier: AmplifierParams) -> PIDParams:
    kw = {k: v for k, v in sec.items() if k not in ("limits", "tracking_time_s")}
    kw["u_min"], kw["u_max"] = sec.get("limits", (amplifier.u_min, amplifier.u_max))
    if "tracking_time_s" in sec:
        kw["tracking_time"] = sec["tracking_time_s"]
    return _build(ctx, "controller.pid", PIDParams, **kw)


def _model(ctx: _Context, checked: dict[str, Any]) -> tuple[Any, Any, dict[str, Any]]:
    key = "model.file"
    path = ctx.path(key, checked["model"]["file"])
    try:
        module = importlib.import_module("piezoscan.identify.model_file")
        load_model = module.load_model
    except (ImportError, AttributeError):
        raise ctx.error(
            f"{key}: reading model files needs piezoscan.identify.model_file (load_model), "
            "which this installation does not have; give [stage] and [actuator] instead",
            key,
        ) from None
    try:
        actuator, stage, metadata = load_model(path)
    except (ValueError, OSError, KeyError, TypeError) as exc:
        raise ctx.error(f"{key} = \"{checked['model']['file']}\": {exc}", key) from None
    if not isinstance(actuator, BoucWenParams) or not isinstance(stage, StageParams):
        raise ctx.error(f"{key}: load_model did not return (BoucWenParams, StageParams, ...)", key)
    return actuator, stage, dict(metadata or {})


def _reference(ctx: _Context, sec: dict[str, Any]) -> ReferenceSpec:
    if "kind" not in sec:
        raise ctx.error(
            f"reference.kind is missing; allowed: {SCHEMA['reference']['kind'].allowed()}",
            "reference.kind",
        )
    kind = sec["kind"]
    required, optional = _REFERENCE_USES[kind]
    for k in sec:
        if k != "kind" and k not in required and k not in optional:
            users = [kd for kd, (r, o) in _REFERENCE_USES.items() if k in r or k in o]
            raise ctx.error(
                f'reference.{k} is not used with kind = "{kind}"; it belongs to kind = '
                + " or ".join(f'"{u}"' for u in users),
                f"reference.{k}",
            )
    for k in required:
        if k not in sec:
            raise ctx.error(
                f'reference.{k} is missing; kind = "{kind}" needs {", ".join(required)}',
                f"reference.{k}",
            )
    if "low_um" in sec and sec["high_um"] <= sec["low_um"]:
        raise ctx.error(
            f"reference.high_um = {sec['high_um']:g} must be greater than reference.low_um = "
            f"{sec['low_um']:g}",
            "reference.high_um",
        )
    if kind == "multisine" and len(sec["frequencies_hz"]) != len(sec["amplitudes"]):
        raise ctx.error(
            f"reference.amplitudes has {len(sec['amplitudes'])} values but "
            f"reference.frequencies_hz has {len(sec['frequencies_hz'])}; allowed: one amplitude "
            "per frequency",
            "reference.amplitudes",
        )
    if kind == "file":
        path = ctx.path("reference.file", sec["file"])
        times, values = _read_reference_file(ctx, path, sec["file"])
        values = values / FILE_UNITS[sec.get("file_unit", "um")]
        return ReferenceSpec(kind=kind, file=path, file_times=times, file_values=values)
    return ReferenceSpec(
        kind=kind,
        frequency_hz=sec.get("frequency_hz"),
        low=sec["low_um"] / UM,
        high=sec["high_um"] / UM,
        frequencies_hz=tuple(sec.get("frequencies_hz", ())),
        amplitudes=tuple(sec.get("amplitudes", ())),
        switch_s=sec.get("switch_s"),
    )


def _read_reference_file(
    ctx: _Context, path: Path, given: str
) -> tuple[np.ndarray | None, np.ndarray]:
    """(times or None, values) of a reference file; values still in the file's unit."""
    key = "reference.file"
    head = f'{key} = "{given}"'
    suffix = path.suffix.lower()
    try:
        if suffix == ".npy":
            arr = np.load(path, allow_pickle=False)
        elif suffix in (".csv", ".txt"):
            arr = _read_csv(path)
        else:
            raise ValueError(f"unknown file type {suffix!r}; allowed: .csv, .txt, .npy")
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise ctx.error(f"{head}: {exc}", key) from None
    arr = np.asarray(arr)
    if arr.dtype.kind not in "fiu":
        raise ctx.error(f"{head}: the file does not hold numbers", key)
    arr = arr.astype(float)
    if arr.ndim == 2 and arr.shape[1] == 1:
        arr = arr[:, 0]
    if arr.ndim == 1:
        times, values = None, arr
    elif arr.ndim == 2 and arr.shape[1] == 2:
        times, values = arr[:, 0], arr[:, 1]
    else:
        raise ctx.error(
            f"{head}: found an array of shape {arr.shape}; allowed: one column (displacement, "
            "one sample per control period) or two columns (time in s, displacement)",
            key,
        )
    if values.shape[0] < 2:
        raise ctx.error(f"{head}: holds {values.shape[0]} samples; allowed: at least 2", key)
    if not (np.all(np.isfinite(values)) and (times is None or np.all(np.isfinite(times)))):
        raise ctx.error(f"{head}: holds NaN or infinite values; allowed: finite numbers", key)
    if times is not None and (times[0] < 0.0 or np.any(np.diff(times) <= 0.0)):
        raise ctx.error(f"{head}: the time column must start at >= 0 s and increase", key)
    return times, values


def _read_csv(path: Path) -> np.ndarray:
    """Numeric rows of a CSV file; one header line and ``#`` comment lines are skipped."""
    rows: list[list[float]] = []
    header_seen = False
    with path.open(newline="") as fh:
        for i, row in enumerate(csv.reader(fh)):
            cells = [c.strip() for c in row]
            if not any(cells) or cells[0].startswith("#"):
                continue
            try:
                rows.append([float(c) for c in cells])
            except ValueError:
                if rows or header_seen:
                    raise ValueError(
                        f"line {i + 1} is not numbers: {','.join(cells)}"
                    ) from None
                header_seen = True
    if not rows:
        raise ValueError("no numeric rows")
    if len({len(r) for r in rows}) != 1:
        raise ValueError("rows have different numbers of columns")
    return np.array(rows)


def parse_scenario(
    data: dict[str, Any], base_dir: str | Path = ".", source: str = "<string>"
) -> Scenario:
    """Check a parsed scenario (the dict ``tomllib`` returns) and build the :class:`Scenario`.

    Parameters
    ----------
    data : dict
        The TOML document.
    base_dir : path
        Folder that relative paths in the scenario are resolved against.
    source : str
        Name used at the start of error messages.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        One line naming the key and what is allowed.
    """
    ctx = _Context(source, Path(base_dir))
    checked = _check_table(ctx, data, SCHEMA)
    sec = {name: checked.get(name, {}) for name in SCHEMA}
    run = sec["run"]
    fs = run.get("sample_rate_hz", LoopConfig.sample_rate_hz)

    metadata = None
    if "file" in sec["model"]:
        for name in ("stage", "actuator"):
            extra = [k for k in sec[name]
                     if not (name == "actuator" and k in _INTEGRATION_KEYS)]
            if extra:
                key = f"{name}.{extra[0]}"
                raise ctx.error(
                    f"{key} conflicts with model.file, which gives the stage and actuator; "
                    "allowed beside it: actuator.substeps, actuator.max_substep_v",
                    key,
                )
        actuator, stage, metadata = _model(ctx, checked)
        integration = {k: v for k, v in sec["actuator"].items() if k in _INTEGRATION_KEYS}
        if integration:
            actuator = _build(ctx, "actuator", replace, actuator, **integration)
    else:
        stage = _stage(ctx, sec["stage"])
        actuator = _build(ctx, "actuator", BoucWenParams, **_bouc_wen_kwargs(sec["actuator"]))

    observer = _observer(ctx, sec["observer"], actuator)
    amplifier = _build(ctx, "amplifier", AmplifierParams, **sec["amplifier"])
    sensor = _sensor(ctx, sec["sensor"], run.get("seed", 0))

    sh = sec["shaper"]
    shaper_model = None
    if "design_frequency_hz" in sh or "design_damping_ratio" in sh:
        shaper_model = _build(
            ctx, "shaper", StageParams.from_modal,
            sh.get("design_frequency_hz", stage.natural_frequency_hz),
            sh.get("design_damping_ratio", stage.zeta),
            stage.dc_gain,
        )

    ctl = sec["controller"]
    rmrac = _rmrac(ctx, ctl.get("rmrac", {}))
    pid = _pid(ctx, ctl.get("pid", {}), amplifier)
    gain = ctl.get("open", {}).get("gain", "auto")

    config = _build(
        ctx, "run", LoopConfig,
        sample_rate_hz=fs,
        stage=stage,
        actuator=actuator,
        observer=observer,
        amplifier=amplifier,
        sensor=sensor,
        controller=ctl.get("type", "rmrac"),
        rmrac=rmrac,
        pid=pid,
        shaper=sh.get("type", "zvd"),
        shaper_model=shaper_model,
        shaper_method=sh.get("method", "split"),
        linearize=sec["observer"].get("linearize", True),
    )
    if gain == "auto":
        gain = _build(ctx, "controller.open", open_loop_gain, config)
    config = replace(config, feedforward=_build(ctx, "controller.open", FeedforwardParams, gain))
    _build(ctx, "shaper", config.shaper_taps)

    reference = _reference(ctx, sec["reference"])
    if "duration_s" in run:
        duration = _check_duration(ctx, run["duration_s"], fs)
    elif reference.kind == "file":
        duration = _check_duration(ctx, reference.file_duration(fs), fs)
    else:
        raise ctx.error(
            "run.duration_s is missing; allowed: a number > 0 (seconds); it may be left out "
            'only with reference.kind = "file"',
            "run.duration_s",
        )
    m = sec["metrics"]
    window = (m.get("start_s", 0.0), m.get("stop_s", math.inf))
    _check_window(ctx, window, duration)
    if "exclude_after_edges_s" in m and reference.kind != "square":
        raise ctx.error(
            f'metrics.exclude_after_edges_s is used with reference.kind = "square" only (this '
            f'scenario has kind = "{reference.kind}")',
            "metrics.exclude_after_edges_s",
        )

    out = sec["output"]
    output = OutputOptions(
        dir=ctx.path("output.dir", out["dir"], must_exist=False) if "dir" in out else None,
        format=out.get("format", "csv"),
        plots=out.get("plots", True),
    )
    scenario = Scenario(
        config=config,
        reference=reference,
        duration_s=duration,
        window_s=window,
        exclude_after_edges_s=m.get("exclude_after_edges_s", 0.0),
        output=output,
        source=source,
        data=data,
        model_metadata=metadata,
    )
    _check_scored(ctx, scenario)
    return scenario


def loads_scenario(
    text: str, base_dir: str | Path = ".", source: str = "<string>"
) -> Scenario:
    """Read a scenario from TOML text (see :func:`parse_scenario`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: TOML syntax error: {exc}") from None
    return parse_scenario(data, base_dir, source)


def load_scenario(path: str | Path) -> Scenario:
    """Read and check a scenario file; relative paths in it are relative to the file.

    Parameters
    ----------
    path : path
        The ``.toml`` scenario.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        One line naming the key at fault and what is allowed (also for a missing file or a
        TOML syntax error).
    """
    p = Path(path)
    source = str(path)
    if not p.exists():
        raise ScenarioError(f"scenario file {source} not found")
    if not p.is_file():
        raise ScenarioError(f"scenario file {source} is not a file")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{source}: cannot read the scenario: {exc}") from None
    return loads_scenario(text, p.resolve().parent, source)


def example_path() -> Path:
    """Path of the commented example scenario shipped with the package."""
    return Path(str(resources.files("piezoscan") / "scenarios" / "example.toml"))


def example_text() -> str:
    """Text of the commented example scenario (what ``piezoscan simulate --example`` prints)."""
    return (resources.files("piezoscan") / "scenarios" / "example.toml").read_text(
        encoding="utf-8"
    )


def config_as_dict(config: LoopConfig) -> dict[str, Any]:
    """The configuration as plain data (SI), for the summary JSON."""
    return dataclasses.asdict(config)
