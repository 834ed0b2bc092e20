"""The controllers' names and their codes in the compiled loop (no kernels imported here).

One table: every other module (the loop, the scenario reader, the scan, the command line) takes
controller names from here.
"""

from __future__ import annotations

OPEN, PID_MODE, RMRAC_MODE = 0, 1, 2
MODES = {"open": OPEN, "pid": PID_MODE, "rmrac": RMRAC_MODE}
"""Controller name -> code in the compiled loop."""
CONTROLLER_NAMES = tuple(MODES)
"""Names of the controllers: ``("open", "pid", "rmrac")``."""
ADAPTIVE = ("rmrac",)
"""Controllers whose gains adapt (their final gains are reported and plotted)."""
