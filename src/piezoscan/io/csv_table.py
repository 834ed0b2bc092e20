"""The package's one CSV reader: cells as text, ``#`` comments and blank lines skipped.

Measured records (:func:`piezoscan.identify.data.read_record`) and a scenario's reference files
(:mod:`piezoscan.io.scenario_sections`) are both read with :func:`read_table`; the first row
that is not all numbers, before any data row, is the header. :func:`read_matrix` turns a table
into one array of numbers (the reference files); records convert their columns themselves.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class CsvTable:
    """The rows of a CSV file as stripped text cells.

    Attributes
    ----------
    header : list of str or None
        The header row, when the file has one.
    rows : list of list of str
        The data rows (comment and blank lines skipped).
    lines : list of int
        1-based file line of each data row.
    """

    header: list[str] | None
    rows: list[list[str]]
    lines: list[int]


def is_number(text: str) -> bool:
    """Whether ``float`` reads ``text`` as a number."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_table(path: Path, *, blank_is_number: bool = True) -> CsvTable:
    """Read a comma-separated file into text cells.

    Parameters
    ----------
    path : Path
        The file.
    blank_is_number : bool
        Whether an empty cell counts as a number when telling the header from data (a missing
        sample of a record). When not, a first row with an empty cell is the header.

    Returns
    -------
    CsvTable
        Header (or None), data rows and their file lines.
    """
    rows: list[list[str]] = []
    lines: list[int] = []
    header: list[str] | None = None
    with path.open(newline="") as fh:
        for lineno, row in enumerate(csv.reader(fh), start=1):
            cells = [c.strip() for c in row]
            if not any(cells) or cells[0].startswith("#"):
                continue
            if header is None and not rows and not all(
                is_number(c) or (blank_is_number and c == "") for c in cells
            ):
                header = cells
                continue
            rows.append(cells)
            lines.append(lineno)
    return CsvTable(header, rows, lines)


def read_matrix(path: Path) -> np.ndarray:
    """Numeric rows of a CSV file as a 2-D array; one header line and ``#`` comments skipped.

    Raises
    ------
    ValueError
        For a data row that is not all numbers (naming its line), no data rows, or rows of
        different lengths.
    """
    table = read_table(path, blank_is_number=False)
    rows: list[list[float]] = []
    for cells, lineno in zip(table.rows, table.lines, strict=True):
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise ValueError(f"line {lineno} is not numbers: {','.join(cells)}") from None
    if not rows:
        raise ValueError("no numeric rows")
    if len({len(r) for r in rows}) != 1:
        raise ValueError("rows have different numbers of columns")
    return np.array(rows)
