"""Measured records in: CSV and NPZ files with named columns and units, checked before a fit.

A record is three columns sampled together: time, applied voltage and displacement. The user
names the columns (header names, or 0-based column numbers) and their units; everything is
converted to SI (s, V, m) on reading. :func:`validate` then refuses anything a fit would silently
get wrong -- NaN, time going backwards, uneven sampling, gaps, too few points, a voltage that
does not move enough -- with a one-line ``ValueError`` saying which and where.

Rows are counted from 0 over the data rows (the header excluded); for CSV files the message also
gives the line of the file.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..io.csv_table import read_table
from ..units import M_PER_NM, M_PER_UM

TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6}
VOLTAGE_UNITS = {"V": 1.0, "mV": 1e-3, "kV": 1e3}
DISPLACEMENT_UNITS = {"m": 1.0, "mm": 1e-3, "um": M_PER_UM, "µm": M_PER_UM, "nm": M_PER_NM}
ROLES = ("t", "u", "x")
"""Column roles: time, applied voltage, displacement."""
_UNIT_TABLES = {"t": TIME_UNITS, "u": VOLTAGE_UNITS, "x": DISPLACEMENT_UNITS}
_LABELS = {"t": "time", "u": "voltage", "x": "displacement"}
DEFAULT_UNITS = ("s", "V", "um")
_HEADER_UNIT = re.compile(r"^\s*(?P<name>[^\[\(]*?)\s*[\[\(](?P<unit>[^\]\)]*)[\]\)]\s*$")


@dataclass(frozen=True)
class Record:
    """A measured record in SI units.

    Attributes
    ----------
    t : ndarray
        Time, s.
    u : ndarray
        Applied voltage, V.
    x : ndarray
        Measured displacement, m.
    source : str
        File it was read from (empty for arrays made in memory).
    columns : tuple of str
        Column names (or numbers) used for t, u, x.
    units : tuple of str
        Units the file was written in, for t, u, x.
    lines : ndarray or None
        1-based file line of each row (CSV only), for error messages.
    """

    t: np.ndarray
    u: np.ndarray
    x: np.ndarray
    source: str = ""
    columns: tuple[str, str, str] = ("t", "u", "x")
    units: tuple[str, str, str] = ("s", "V", "m")
    lines: np.ndarray | None = field(default=None, repr=False)

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.shape[0])

    @property
    def sample_time(self) -> float:
        """Median sampling period, s."""
        return float(np.median(np.diff(self.t)))

    def where(self, i: int) -> str:
        """Human-readable location of row ``i``: row, file line and time when known."""
        parts = [f"row {i}"]
        if self.lines is not None and 0 <= i < self.lines.shape[0]:
            name = Path(self.source).name if self.source else "the file"
            parts.append(f"line {int(self.lines[i])} of {name}")
        if 0 <= i < self.t.shape[0] and np.isfinite(self.t[i]):
            parts.append(f"t = {self.t[i]:.6g} s")
        return parts[0] + (" (" + ", ".join(parts[1:]) + ")" if len(parts) > 1 else "")

    def segment(self, start: int, stop: int | None = None) -> Record:
        """Rows ``start:stop`` as a new record."""
        sl = slice(start, stop)
        lines = None if self.lines is None else self.lines[sl]
        return Record(self.t[sl], self.u[sl], self.x[sl], self.source, self.columns,
                      self.units, lines)


def parse_list(text: str | tuple | list | None, what: str) -> tuple[str, str, str] | None:
    """Split ``"a,b,c"`` into three stripped names; ``None`` passes through."""
    if text is None:
        return None
    items = [s.strip() for s in text.split(",")] if isinstance(text, str) else list(text)
    if len(items) != 3 or any(not str(s) for s in items):
        raise ValueError(
            f"{what} must name three items (time, voltage, displacement), got {text!r}"
        )
    return tuple(str(s) for s in items)  # type: ignore[return-value]


def _scale(role: str, unit: str) -> float:
    table = _UNIT_TABLES[role]
    if unit not in table:
        raise ValueError(f"unknown {_LABELS[role]} unit {unit!r}; use one of {', '.join(table)}")
    return table[unit]


def from_arrays(
    t: np.ndarray,
    u: np.ndarray,
    x: np.ndarray,
    units: tuple[str, str, str] | str = ("s", "V", "m"),
    source: str = "",
) -> Record:
    """Make a :class:`Record` from arrays given in ``units`` (converted to SI)."""
    units = parse_list(units, "units")
    arrays = []
    for role, a, unit in zip(ROLES, (t, u, x), units, strict=True):
        a = np.asarray(a, dtype=float).ravel()
        arrays.append(a * _scale(role, unit))
    if not arrays[0].shape == arrays[1].shape == arrays[2].shape:
        raise ValueError(
            f"columns differ in length: t {arrays[0].shape[0]}, u {arrays[1].shape[0]}, "
            f"x {arrays[2].shape[0]}"
        )
    return Record(*arrays, source=source, columns=("t", "u", "x"), units=units)


def read_record(
    path: str | Path,
    columns: tuple[str, str, str] | str | None = None,
    units: tuple[str, str, str] | str | None = None,
) -> Record:
    """Read a CSV or NPZ file into a :class:`Record` in SI units.

    Parameters
    ----------
    path : str or Path
        ``.csv`` (comma separated, optional header row, ``#`` comments) or ``.npz``.
    columns : "t,u,x" names or 0-based numbers, optional
        Columns holding time, voltage and displacement. Default: header names ``t``, ``u``,
        ``x`` (CSV; a header like ``u [V]`` matches ``u``), the keys ``t``, ``u``, ``x`` (NPZ),
        or the first three columns of a CSV without header.
    units : "s,V,um", optional
        Units of the three columns (time: s, ms, us; voltage: V, mV, kV; displacement: m, mm,
        um, nm). Default: the units in a header such as ``x [um]``, else s, V, um.

    Returns
    -------
    Record
        The record, not yet validated (call :func:`validate`).
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"data file {str(path)!r} does not exist")
    columns = parse_list(columns, "columns")
    units = parse_list(units, "units")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        return _read_npz(path, columns, units)
    if suffix in (".csv", ".txt", ".dat"):
        return _read_csv(path, columns, units)
    raise ValueError(f"data file {path.name!r}: unknown format {suffix!r} (use .csv or .npz)")


def _read_npz(path: Path, columns, units) -> Record:
    with np.load(path) as z:
        keys = list(z.keys())
        cols = columns or ROLES
        arrays = []
        for c in cols:
            if c not in z:
                raise ValueError(
                    f"{path.name}: no array named {c!r}; it holds {', '.join(keys) or 'nothing'}"
                )
            arrays.append(np.asarray(z[c], dtype=float).ravel())
    units = units or DEFAULT_UNITS
    rec = from_arrays(*arrays, units=units, source=str(path))
    return Record(rec.t, rec.u, rec.x, str(path), tuple(cols), units)


def _read_csv(path: Path, columns, units) -> Record:
    table = read_table(path)
    header, rows, lines = table.header, table.rows, table.lines
    if not rows:
        raise ValueError(f"{path.name}: no data rows")
    names: list[str] = []
    header_units: list[str | None] = []
    if header is not None:
        for h in header:
            m = _HEADER_UNIT.match(h)
            names.append(m.group("name") if m else h)
            header_units.append(m.group("unit").strip() if m else None)
    cols = columns or (ROLES if header is not None else ("0", "1", "2"))
    index = []
    for c in cols:
        if header is not None and c in names:
            index.append(names.index(c))
        elif header is not None and c in header:
            index.append(header.index(c))
        elif c.isdigit():
            index.append(int(c))
        else:
            have = ", ".join(repr(n) for n in names) if header is not None else "no header"
            raise ValueError(f"{path.name}: no column named {c!r} ({have})")
    width = max(index) + 1
    if units is None:
        found = [header_units[i] if header is not None and i < len(header_units) else None
                 for i in index]
        units = tuple(f or d for f, d in zip(found, DEFAULT_UNITS, strict=True))
    data = np.empty((len(rows), 3))
    for r, (cells, lineno) in enumerate(zip(rows, lines, strict=True)):
        if len(cells) < width:
            raise ValueError(
                f"{path.name}: row {r} (line {lineno}) has {len(cells)} columns, "
                f"column {width - 1} needed"
            )
        for j, i in enumerate(index):
            cell = cells[i]
            if cell == "" or cell.lower() in ("nan", "na"):
                data[r, j] = np.nan
                continue
            try:
                data[r, j] = float(cell)
            except ValueError:
                raise ValueError(
                    f"{path.name}: row {r} (line {lineno}), column {cols[j]!r}: "
                    f"{cell!r} is not a number"
                ) from None
    rec = from_arrays(data[:, 0], data[:, 1], data[:, 2], units=units, source=str(path))
    return Record(rec.t, rec.u, rec.x, str(path), tuple(cols), tuple(units),
                  np.asarray(lines, dtype=np.int64))


def validate(
    rec: Record,
    *,
    min_points: int = 100,
    jitter: float = 0.01,
    gap_factor: float = 1.5,
    min_voltage_span: float | None = None,
    need_reversal: bool = False,
) -> Record:
    """Check a record before a fit; raise ``ValueError`` naming the problem and where.

    Parameters
    ----------
    rec : Record
        The record.
    min_points : int
        Fewest samples accepted.
    jitter : float
        Largest accepted deviation of a sampling step from the median step, relative.
    gap_factor : float
        A step longer than ``gap_factor`` times the median step is reported as a gap.
    min_voltage_span : float, optional
        Smallest accepted peak-to-peak voltage, V (hysteresis fits: the loop must be excited).
    need_reversal : bool
        Require the voltage to rise and fall (a loop needs a reversal).

    Returns
    -------
    Record
        The same record, when every check passes.
    """
    if rec.n < min_points:
        raise ValueError(f"too few points: {rec.n} samples, at least {min_points} needed")
    _check_finite(rec)
    _check_sampling(rec, jitter, gap_factor)
    _check_excitation(rec, min_voltage_span, need_reversal)
    return rec


def _check_finite(rec: Record) -> None:
    """Refuse NaN or infinite samples, naming the column and the first bad row."""
    for j, (role, a) in enumerate(zip(ROLES, (rec.t, rec.u, rec.x), strict=True)):
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            more = f" and {bad.size - 1} more rows" if bad.size > 1 else ""
            raise ValueError(
                f"{_LABELS[role]} column {rec.columns[j]!r} is NaN or infinite at "
                f"{rec.where(int(bad[0]))}{more}"
            )


def _check_sampling(rec: Record, jitter: float, gap_factor: float) -> None:
    """Refuse time going backwards, gaps and uneven sampling (see :func:`validate`)."""
    dt = np.diff(rec.t)
    back = np.flatnonzero(dt <= 0.0)
    if back.size:
        i = int(back[0]) + 1
        raise ValueError(
            f"time goes backwards (or repeats) at {rec.where(i)}: t = {rec.t[i]:.6g} s after "
            f"{rec.t[i - 1]:.6g} s"
        )
    med = float(np.median(dt))
    gaps = np.flatnonzero(dt > gap_factor * med)
    if gaps.size:
        i = int(gaps[0]) + 1
        raise ValueError(
            f"gap in the record at {rec.where(i)}: {dt[i - 1]:.6g} s since the previous sample, "
            f"median step {med:.6g} s"
        )
    uneven = np.flatnonzero(np.abs(dt - med) > jitter * med)
    if uneven.size:
        i = int(uneven[0]) + 1
        raise ValueError(
            f"uneven sampling at {rec.where(i)}: step {dt[i - 1]:.6g} s differs from the median "
            f"step {med:.6g} s by more than {100 * jitter:g} % (resample the record first)"
        )


def _check_excitation(rec: Record, min_voltage_span: float | None, need_reversal: bool) -> None:
    """Refuse a voltage that moves too little or never reverses (see :func:`validate`)."""
    span = float(np.ptp(rec.u))
    if min_voltage_span is not None and span < min_voltage_span:
        raise ValueError(
            f"voltage span {span:.4g} V (rows 0-{rec.n - 1}) is too small to excite the "
            f"hysteresis; at least {min_voltage_span:g} V needed"
        )
    if need_reversal and not _turns(rec.u, 0.1 * span):
        raise ValueError(
            "the voltage never reverses (it only rises or only falls): no hysteresis loop to fit"
        )


def _turns(u: np.ndarray, tol: float) -> bool:
    """Whether ``u`` comes to its maximum and leaves it, or its minimum, by more than ``tol``."""
    i = int(np.argmax(u))
    if np.any(u[:i] < u[i] - tol) and np.any(u[i:] < u[i] - tol):
        return True
    i = int(np.argmin(u))
    return bool(np.any(u[:i] > u[i] + tol) and np.any(u[i:] > u[i] + tol))
