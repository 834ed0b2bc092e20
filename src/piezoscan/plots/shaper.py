"""The robustness figure of ``piezoscan shaper``: residual vibration against frequency."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .style import axis_label, decorate, figure

__all__ = ["shaper_robustness_figure"]


def shaper_robustness_figure(rec, span: float = 0.5, n: int = 601) -> Figure:
    """Residual vibration against the mode's frequency for each evaluated shaper.

    Each curve is the worst over the recommendation's damping ratios of the digitised shaper's
    residual vibration; the mode, the uncertainty band and the threshold are marked, and the
    recommended shaper is drawn thicker.

    Parameters
    ----------
    rec : Recommendation
        A result of :func:`piezoscan.shaping.recommend.recommend`.
    span : float
        Half-width of the frequency axis, relative to the mode (default ±50 %).
    n : int
        Frequencies drawn.

    Returns
    -------
    matplotlib.figure.Figure
    """
    f0 = rec.stage.natural_frequency_hz
    f = np.linspace(f0 * (1.0 - span), f0 * (1.0 + span), n)
    fig = figure(9.5, 4.5)
    ax = fig.subplots()
    lo, hi = rec.band_hz
    if hi > lo:
        ax.axvspan(lo, hi, color="0.9", label=f"±{100 * rec.frequency_uncertainty:g} % band")
    ax.axvline(f0, color="0.3", ls="--", lw=0.8, label=f"mode {f0:.1f} Hz")
    ax.axhline(100 * rec.threshold, color="tab:red", ls=":", lw=0.8,
               label=f"threshold {100 * rec.threshold:g} %")
    for i, c in enumerate(rec.candidates):
        best = i == 0
        ax.plot(f, 100 * rec.curve(c, f), lw=2.2 if best else 1.0, color=f"C{i}",
                label=f"{c.name} (worst {100 * c.worst_vibration:.1f} %)"
                + (", recommended" if best else ""))
    zetas = ", ".join(f"{z:.3g}" for z in rec.damping_ratios)
    ax.set_ylim(0, 40)
    ax.set_xlim(f[0], f[-1])
    decorate(ax, axis_label("mode frequency", "Hz"), axis_label("residual vibration", "%"),
             title=f"worst over damping ratios {zetas}, at {rec.sample_rate_hz:g} Hz",
             legend={"fontsize": "small", "loc": "center left", "bbox_to_anchor": (1.02, 0.5)},
             grid=True)
    return fig
