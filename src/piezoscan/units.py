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
PER_M = {"m": 1.0, "um": UM_PER_M, "nm": NM_PER_M}
"""Length units files may declare, and how many of each make a metre (values in a unit are
divided by this: exact for exact inputs)."""
