"""The one progress display of the command line, on stderr (no dependency).

Labelled steps (``piezoscan reproduce``)::

    [######--------------]  3/7 closed loop: square (1.2 s)

and fractional progress with an estimate of the time left (``piezoscan scan``)::

    scan [#########---------------------]  30% 7.7/25.9 s stage time, 3.1 s, ETA 7.2 s

On a terminal the line is redrawn in place; otherwise (a log file, a pipe) one line is written
per step, or per tenth of the work.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """Progress of a long command, shown on stderr.

    Call :meth:`advance` at the start of each labelled step, or call the object (or
    :meth:`update`) with the work done so far: it is the ``progress(done, total)`` callback of
    the library's long runs. :meth:`close` ends the display.

    Parameters
    ----------
    total : int
        Number of labelled steps (for :meth:`advance`).
    enabled : bool
        False shows nothing.
    name : str
        Prefix of each line (e.g. ``"scan"``).
    work : float, optional
        What the whole of fractional progress amounts to, shown as ``done/work unit``
        (e.g. the stage time of a scan, s).
    unit : str
        Unit of ``work`` (e.g. ``"s stage time"``).
    stream : file, optional
        Where to write (default ``sys.stderr``).
    """

    def __init__(self, total: int = 1, enabled: bool = True, name: str = "",
                 work: float | None = None, unit: str = "", stream: TextIO | None = None) -> None:
        self.total = max(1, int(total))
        self.count = 0
        self.enabled = enabled
        self.name = name
        self.work = work
        self.unit = unit
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self._t0 = time.perf_counter()
        self._last_pct = -1
        self._open = False

    def elapsed(self) -> float:
        """Seconds since the display was created."""
        return time.perf_counter() - self._t0

    def advance(self, label: str) -> None:
        """Start the next labelled step.

        Parameters
        ----------
        label : str
            What the step does.
        """
        self.count = min(self.total, self.count + 1)
        line = (f"{self._bar((self.count - 1) / self.total, 20)} {self.count}/{self.total} "
                f"{label} ({self.elapsed():.1f} s)")
        self._show(line)

    def update(self, done: float, total: float) -> None:
        """Show fractional progress: ``done`` of ``total``, with the time left.

        Parameters
        ----------
        done, total : float
            Work done so far and all of it (samples, say); ``total > 0``.
        """
        fraction = min(1.0, max(0.0, done / total))
        pct = int(100 * fraction)
        step = 1 if self.tty else 10
        if pct // step == self._last_pct // step and fraction < 1.0:
            return
        self._last_pct = pct
        line = f"{self._bar(fraction, 30)} {pct:3d}%"
        if self.work is not None:
            line += f" {self.work * fraction:.1f}/{self.work:.1f} {self.unit}".rstrip() + ","
        elapsed = self.elapsed()
        line += f" {elapsed:.1f} s"
        if 0.0 < fraction < 1.0:
            line += f", ETA {elapsed * (1.0 - fraction) / fraction:.1f} s"
        self._show(line)
        if fraction >= 1.0:
            self.close()

    __call__ = update

    def close(self) -> None:
        """End the display (on a terminal, move to a new line)."""
        if self.enabled and self.tty and self._open:
            self.stream.write("\n")
            self.stream.flush()
        self._open = False

    def _bar(self, fraction: float, width: int) -> str:
        filled = int(width * fraction)
        bar = f"[{'#' * filled}{'-' * (width - filled)}]"
        return f"{self.name} {bar}" if self.name else bar

    def _show(self, line: str) -> None:
        if not self.enabled:
            return
        self.stream.write(("\r\033[K" + line) if self.tty else line + "\n")
        self.stream.flush()
        self._open = True
