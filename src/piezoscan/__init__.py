"""piezoscan: hysteresis, input shaping and robust adaptive control of piezo stages.

Reproduces and extends Yang, Zhu and Fu, AIP Advances 6, 115308 (2016). SI units inside
(m, V, s); micrometres only at the edges (CLI, plots, tables).
"""

from ._kernel_cache import ensure_fresh as _ensure_fresh_kernel_cache

__version__ = "0.1.0"

_ensure_fresh_kernel_cache()
