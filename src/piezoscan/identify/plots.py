"""Figures of an identification: measured against fitted loop with the residual, and Bode plots.

Matplotlib with the Agg backend; micrometres and nanometres on the axes (SI inside).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_hysteresis_fit(fit, path: str | Path) -> Path:
    """Measured and fitted loop (x against u) above the residual against time; PNG."""
    plt = _pyplot()
    rec = fit.record
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 7), height_ratios=(3, 2))
    ax1.plot(rec.u, rec.x * 1e6, ".", ms=1, color="0.6", label="measured")
    ax1.plot(rec.u, fit.x_fit * 1e6, "-", lw=0.8, color="C0", label="fitted")
    ax1.set_xlabel("voltage u (V)")
    ax1.set_ylabel("displacement x (um)")
    ax1.set_title(f"hysteresis fit: RMSE {fit.rmse * 1e9:.2f} nm, NRMSE {100 * fit.nrmse:.3f} %")
    ax1.legend(loc="upper left")
    ax2.plot(rec.t, (rec.x - fit.x_fit) * 1e9, lw=0.5, color="C3")
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("residual (nm)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_stage_fit(fit, path: str | Path) -> Path:
    """Step response and residual, or Bode plot of the measured FRF and the fit; PNG."""
    plt = _pyplot()
    c = fit.curves
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    title = (f"{fit.method} fit: fn {fit.natural_frequency_hz:.1f} Hz, zeta {fit.zeta:.4f}, "
             f"gain {fit.gain * 1e6:.4f} um/V")
    if fit.method == "step":
        ax1.plot(c["t"], c["x"] * 1e6, ".", ms=1.5, color="0.6", label="measured")
        ax1.plot(c["t"], c["x_fit"] * 1e6, lw=0.8, color="C0", label="fitted")
        ax1.set_ylabel("displacement (um)")
        ax1.legend()
        ax2.plot(c["t"], (c["x"] - c["x_fit"]) * 1e9, lw=0.5, color="C3")
        ax2.set_ylabel("residual (nm)")
        ax2.set_xlabel("time (s)")
    else:
        f, H, Hf, used = c["f"], c["H"], c["H_fit"], c["used"]
        fu = f[used]
        keep = (f >= 0.5 * fu.min()) & (f <= 2.0 * fu.max())
        ax1.loglog(f[keep], np.abs(H[keep]) * 1e6, ".", ms=2, color="0.7",
                   label="H1 outside the fitted band")
        ax1.loglog(f[used], np.abs(H[used]) * 1e6, ".", ms=3, color="k", label="H1 (fitted)")
        ax1.loglog(f[keep], np.abs(Hf[keep]) * 1e6, lw=1, color="C0", label="fit")
        ax1.set_ylabel("|H| (um/V)")
        ax1.legend()
        # Phase of each point in (-360, 0] deg: unwrapping through the unexcited noise outside
        # the band would wind it by thousands of degrees.
        def phase(h):
            return -np.mod(-np.degrees(np.angle(h)), 360.0)

        ax2.semilogx(f[keep], phase(H[keep]), ".", ms=2, color="0.7")
        ax2.semilogx(f[used], phase(H[used]), ".", ms=3, color="k")
        ax2.semilogx(f[keep], phase(Hf[keep]), lw=1, color="C0")
        ax2.set_ylim(-370, 10)
        ax2.set_yticks([-360, -270, -180, -90, 0])
        ax2.set_ylabel("phase (deg)")
        ax2.set_xlabel("frequency (Hz)")
    ax1.set_title(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
