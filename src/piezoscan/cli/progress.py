"""A small progress display on stderr (no dependency): ``[3/6] closed loop: ...``."""

from __future__ import annotations

import sys
import time


class Progress:
    """Counts steps of a long command and shows them on stderr.

    Parameters
    ----------
    total : int
        Number of steps.
    enabled : bool
        False shows nothing.
    """

    def __init__(self, total: int, enabled: bool = True) -> None:
        self.total = max(1, int(total))
        self.count = 0
        self.enabled = enabled
        self._t0 = time.perf_counter()
        self._tty = sys.stderr.isatty()

    def advance(self, label: str) -> None:
        """Start the next step, called ``label``."""
        self.count = min(self.total, self.count + 1)
        if not self.enabled:
            return
        width = 20
        filled = int(width * (self.count - 1) / self.total)
        bar = "#" * filled + "-" * (width - filled)
        line = f"[{bar}] {self.count}/{self.total} {label} ({time.perf_counter() - self._t0:.1f} s)"
        if self._tty:
            sys.stderr.write("\r\033[K" + line)
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()

    def close(self) -> None:
        """Finish the display."""
        if self.enabled and self._tty:
            sys.stderr.write("\n")
            sys.stderr.flush()
