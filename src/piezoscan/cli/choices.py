"""Choice lists of the command line that the library keeps in modules too heavy for ``--help``.

The hysteresis model's asymmetry forms live in :mod:`piezoscan.hysteresis` (numba kernels) and
the output formats in :mod:`piezoscan.io.scenario` (which imports the loop): importing either to
build the parser would compile kernels for ``piezoscan --help``. The lists are repeated here;
``tests/cli/test_choices.py`` proves each equals the library's.
"""

from __future__ import annotations

__all__ = ["DELTA_FORMS", "OUTPUT_FORMATS"]

DELTA_FORMS = ("voltage", "rate")
"""Asymmetry forms of the hysteresis model (:data:`piezoscan.hysteresis.DELTA_FORMS`)."""
OUTPUT_FORMATS = ("csv", "npz", "both")
"""Signal formats of ``piezoscan simulate`` (:data:`piezoscan.io.scenario.OUTPUT_FORMATS`)."""
