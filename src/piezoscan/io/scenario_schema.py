"""The scenario file's schema: every section and key, what each allows, and the checks.

Each value specification checks one TOML value with the package's parameter checks and says
what it allows; :data:`SCHEMA` lists every section and key a scenario may hold. Problems are
one :class:`ScenarioError` (a ``ValueError``) whose one-line message names the key by its
dotted path and says what is allowed, with the closest known key suggested for a typo.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..bouc_wen_forms import DELTA_FORMS
from ..control.registry import CONTROLLER_NAMES
from ..loop import SHAPER_NAMES
from ..references import REFERENCE_KINDS
from ..shaping.digitizing import DIGITIZE_METHODS
from ..units import PER_M
from ..validation import SUBSTEPS, UNDERDAMPED, Interval, interval_text
from .formats import OUTPUT_FORMATS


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


class InvalidValueError(Exception):
    """Raised by a spec with the reason; turned into a ScenarioError naming the key."""


@dataclass(frozen=True)
class _Number(Interval):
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
            raise InvalidValueError("wrong type")
        v = float(value)
        if not math.isfinite(v):
            raise InvalidValueError("not finite")
        if not self.contains(v):
            raise InvalidValueError("out of range")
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
            raise InvalidValueError("wrong type")
        if not self.low <= value <= self.high:
            raise InvalidValueError("out of range")
        return int(value)


@dataclass(frozen=True)
class _Bool:
    def allowed(self) -> str:
        return "true or false"

    def check(self, value: object) -> bool:
        if not isinstance(value, bool):
            raise InvalidValueError("wrong type")
        return value


@dataclass(frozen=True)
class _Choice:
    options: tuple[str, ...]

    def allowed(self) -> str:
        return "one of " + ", ".join(f'"{o}"' for o in self.options)

    def check(self, value: object) -> str:
        if not isinstance(value, str):
            raise InvalidValueError("wrong type")
        if value not in self.options:
            raise InvalidValueError("not a known choice")
        return value


@dataclass(frozen=True)
class _Path:
    what: str = "file"

    def allowed(self) -> str:
        return f"a {self.what} path (a string, relative to the scenario file)"

    def check(self, value: object) -> str:
        if not isinstance(value, str):
            raise InvalidValueError("wrong type")
        if not value.strip():
            raise InvalidValueError("empty")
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
            raise InvalidValueError("wrong type")
        if (self.length and len(value) != self.length) or not value:
            raise InvalidValueError("wrong length")
        out = tuple(self.item.check(v) for v in value)
        if self.increasing and any(b <= a for a, b in zip(out, out[1:], strict=False)):
            raise InvalidValueError("not increasing")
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
            except InvalidValueError:
                continue
        raise InvalidValueError("no alternative")


_ANY = _Number()
_POS = _Number(0.0, low_open=True)
_NONNEG = _Number(0.0)
_ZETA = _Number(**dataclasses.asdict(UNDERDAMPED))
DURATION = _Number(0.0, low_open=True)

_BOUC_WEN_KEYS = {
    "kv": _POS,
    "A": _POS,
    "beta": _ANY,
    "gamma": _ANY,
    "n": _POS,
    "delta": _ANY,
    "x0_um": _ANY,
    "delta_form": _Choice(DELTA_FORMS),
    "substeps": _Integer(*SUBSTEPS),
    "max_substep_v": _POS,
}
_MISMATCH_KEYS = ("kv", "A", "beta", "gamma", "n", "delta")
INTEGRATION_KEYS = ("substeps", "max_substep_v")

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
REFERENCE_USES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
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
        "duration_s": DURATION,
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
        "method": _Choice(DIGITIZE_METHODS),
        "design_frequency_hz": _POS,
        "design_damping_ratio": _ZETA,
    },
    "controller": {
        "type": _Choice(CONTROLLER_NAMES),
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
        "file_unit": _Choice(tuple(PER_M)),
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


class Context:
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


def _unknown(ctx: Context, prefix: str, key: str, value: object, allowed: list[str]) -> None:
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


def check_table(
    ctx: Context, data: dict[str, Any], schema: dict[str, Any], prefix: str = ""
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
            out[key] = check_table(ctx, value, spec, dotted + ".")
        else:
            if isinstance(value, dict):
                raise ctx.error(
                    f"[{dotted}] is a section, but {dotted} is a value; allowed: "
                    f"{spec.allowed()}",
                    dotted,
                )
            try:
                out[key] = spec.check(value)
            except InvalidValueError as exc:
                raise ctx.bad_value(dotted, value, spec, str(exc)) from None
    return out


def build(ctx: Context, section: str, factory: Any, *args: Any, **kwargs: Any) -> Any:
    """Call a parameter factory; its own ValueError comes back prefixed with the section."""
    try:
        return factory(*args, **kwargs)
    except ValueError as exc:
        raise ctx.error(f"{section}: {exc}", section) from None


