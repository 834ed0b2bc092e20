"""Signal file formats (light: no numpy, so the command line offers them for ``--help``)."""

from __future__ import annotations

OUTPUT_FORMATS = ("csv", "npz", "both")
"""Formats a run's signals are written in: CSV with a header of names and units, compressed
NPZ, or both."""

__all__ = ["OUTPUT_FORMATS"]
