"""The package's unit constants, each named for what it converts.

SI inside (m, V, s); micrometres and nanometres only at the edges. Multiply a length in
micrometres by :data:`M_PER_UM` to get metres; divide metres by it to get micrometres.
"""

M_PER_UM = 1e-6
"""Metres per micrometre."""
M_PER_NM = 1e-9
"""Metres per nanometre."""
UM_PER_M = 1e6
"""Micrometres per metre (the PID's error scale of eq. 43)."""
NM_PER_M = 1e9
"""Nanometres per metre."""
LENGTH_UNITS = {"m": 1.0, "um": M_PER_UM, "nm": M_PER_NM}
"""Metres per unit, for the length units files may declare."""
