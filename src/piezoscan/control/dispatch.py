"""Dispatch between the controllers' kernels inside compiled code (codes of :mod:`.registry`)."""

from __future__ import annotations

from .._jit import njit
from .feedforward import feedforward_step
from .pid import pid_step, pid_track
from .registry import PID_MODE, RMRAC_MODE
from .rmrac import S_SAT, rmrac_step


@njit(cache=True, inline="always")
def controller_step(mode: int, p, s, r: float, xm: float, xm_dot: float, y: float, dt: float):
    """Output (V) of the controller ``mode`` (see :data:`.registry.MODES`) for one sample."""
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
