"""The kinds of excitation signal and their default settings, importing nothing.

The command line's choices and help come from here without loading scipy.

:mod:`piezoscan.identify.excitation` generates the signals.
"""

from __future__ import annotations

__all__ = ["DEFAULTS", "KINDS"]

KINDS = ("sine", "square", "chirp", "multisine", "step", "staircase", "hold")
"""Excitation kinds, in the order of the command's help."""

DEFAULTS = {
    # kind: (amplitude V, offset V, duration s, f_low Hz, f_high Hz)
    "sine": dict(amplitude=50.0, offset=50.0, duration=1.0, frequency=10.0),
    "square": dict(amplitude=50.0, offset=50.0, duration=0.2, frequency=10.0),
    "chirp": dict(amplitude=5.0, offset=75.0, duration=1.0, f_low=200.0, f_high=3000.0),
    "multisine": dict(amplitude=5.0, offset=75.0, duration=1.0, f_low=200.0, f_high=3000.0),
    "step": dict(amplitude=10.0, offset=70.0, duration=0.05, delay=0.005),
    "staircase": dict(amplitude=50.0, offset=50.0, duration=2.0, levels=4),
    # from 0 V, the rest of an amplifier switched on: a start level reached just before
    # would still be creeping during the hold
    "hold": dict(amplitude=50.0, offset=0.0, duration=20.0, delay=0.1, hold=10.0),
}
"""Default settings of each kind (amplitude and offset in V, times in s, frequencies in Hz)."""
