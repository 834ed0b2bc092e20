"""Where a benchmark's numbers were measured: CPU model, cores, versions, compiler, date, load."""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
from pathlib import Path

import numpy as np


def machine(compiler: str | None = None) -> dict:
    """The machine and software of this run (``compiler``: the C compiler used, if any)."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    cc_version = None
    if compiler is not None:
        proc = subprocess.run([compiler, "--version"], capture_output=True, text=True,
                              check=False)
        cc_version = proc.stdout.splitlines()[0] if proc.stdout else None
    import control
    import numba

    return {
        "cpu": cpu,
        "nproc": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "control": control.__version__,
        "cc": cc_version,
        "date": datetime.date.today().isoformat(),
        "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
    }
