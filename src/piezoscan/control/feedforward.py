"""Open loop: the command scaled by a fixed gain, u = k_ff r (feedback off)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._jit import njit
from ..validation import check_finite


@dataclass(frozen=True)
class FeedforwardParams:
    """Static feedforward gain.

    Parameters
    ----------
    gain : float
        u = gain * r (V per V of command). 1 applies the command as a voltage; the ratio of the
        reference model's DC gain to the stage's DC gain makes the open loop track x_d statically.
    """

    gain: float = 1.0

    def __post_init__(self) -> None:
        check_finite("gain", self.gain)

    def as_array(self) -> np.ndarray:
        """Parameter vector for the kernel."""
        return np.array([self.gain])


@njit(cache=True, inline="always")
def feedforward_step(p, r: float) -> float:
    """Open-loop output u = gain * r, V."""
    return p[0] * r
