"""Controllers: RMRAC (paper Sec. V), the PID baseline (eq. 43) and the open loop.

Every controller has a parameter dataclass, a Python object with ``reset()`` and ``step()``, and
a compiled kernel; :func:`controller_step` dispatches between the kernels inside compiled code.
"""

from __future__ import annotations

from numba import njit

from .feedforward import FeedforwardParams, feedforward_step
from .pid import PID, PIDParams, pid_step, pid_track
from .rmrac import PAPER_GAINS, RMRAC, S_SAT, RMRACParams, paper_reference_model, rmrac_step

OPEN, PID_MODE, RMRAC_MODE = 0, 1, 2
MODES = {"open": OPEN, "pid": PID_MODE, "rmrac": RMRAC_MODE}
"""Controller names and their codes in the compiled loop."""


@njit(cache=True, inline="always")
def controller_step(mode: int, p, s, r: float, xm: float, xm_dot: float, y: float, dt: float):
    """Output (V) of the controller ``mode`` (see :data:`MODES`) for one sample."""
    if mode == RMRAC_MODE:
        return rmrac_step(p, s, r, xm, xm_dot, y, dt)
    if mode == PID_MODE:
        return pid_step(p, s, xm, y, dt)
    return feedforward_step(p, r)


@njit(cache=True, inline="always")
def report_saturation(mode: int, p, s, saturated: bool, u_applied: float, dt: float) -> None:
    """Tell the controller what the amplifier did with its output.

    RMRAC freezes adaptation at the next sample while saturated; the PID back-calculates its
    integral toward ``u_applied``, the applied voltage expressed as a controller output.
    """
    if mode == RMRAC_MODE:
        s[S_SAT] = 1.0 if saturated else 0.0
    elif mode == PID_MODE and saturated:
        pid_track(p, s, u_applied, dt)


__all__ = [
    "MODES",
    "PAPER_GAINS",
    "PID",
    "PIDParams",
    "RMRAC",
    "RMRACParams",
    "FeedforwardParams",
    "controller_step",
    "paper_reference_model",
    "report_saturation",
]
