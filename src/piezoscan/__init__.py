"""piezoscan: hysteresis, input shaping and robust adaptive control of piezo stages.

Reproduces and extends Yang, Zhu and Fu, AIP Advances 6, 115308 (2016). SI units inside
(m, V, s); micrometres only at the edges (CLI, plots, tables). Importing the package imports
nothing else and writes nothing.
"""

__version__ = "0.1.0"
