"""Figures of an identification are returned, not saved, and carry the house labels."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from matplotlib.figure import Figure

from piezoscan.plots.identify import hysteresis_fit_figure, stage_fit_figure


def _labels(fig: Figure) -> list[str]:
    return [ax.get_ylabel() for ax in fig.axes] + [ax.get_xlabel() for ax in fig.axes]


def test_hysteresis_fit_figure_is_returned_and_writes_no_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    t = np.linspace(0.0, 0.1, 50)
    u = 50.0 + 50.0 * np.sin(2 * np.pi * 10 * t)
    rec = SimpleNamespace(t=t, u=u, x=1.2e-7 * u)
    fit = SimpleNamespace(record=rec, x_fit=rec.x + 1e-9, rmse=1e-9, nrmse=1e-3)
    fig = hysteresis_fit_figure(fit)
    assert isinstance(fig, Figure)
    assert {"displacement x (µm)", "residual (nm)", "voltage u (V)", "time (s)"} <= set(
        _labels(fig))
    assert list(tmp_path.iterdir()) == []


def test_stage_fit_figure_draws_the_step_or_the_bode_plot():
    t = np.linspace(0.0, 0.01, 40)
    step = SimpleNamespace(method="step", natural_frequency_hz=1280.0, zeta=0.045, gain=1.4e-7,
                           curves={"t": t, "x": 1e-6 * (1 - np.exp(-t / 1e-3)),
                                   "x_fit": 1e-6 * (1 - np.exp(-t / 1e-3))})
    assert "displacement (µm)" in _labels(stage_fit_figure(step))
    f = np.linspace(10.0, 5000.0, 200)
    H = 1.4e-7 / (1 - (f / 1280.0) ** 2 + 0.09j * f / 1280.0)
    frf = SimpleNamespace(method="frf", natural_frequency_hz=1280.0, zeta=0.045, gain=1.4e-7,
                          curves={"f": f, "H": H, "H_fit": H, "used": (f > 100) & (f < 3000)})
    fig = stage_fit_figure(frf)
    assert {"|H| (µm/V)", "phase (deg)", "frequency (Hz)"} <= set(_labels(fig))
    assert "gain 0.1400 µm/V" in fig.axes[0].get_title()
