"""`piezoscan excite` -> rig -> `piezoscan identify` -> model file."""

from __future__ import annotations

import numpy as np
import pytest

from piezoscan import cli
from piezoscan.hysteresis import BoucWenParams
from piezoscan.identify import hysteresis_record, load_model
from piezoscan.identify.hysteresis_fit import PARAM_NAMES
from piezoscan.stage import StageParams


@pytest.fixture
def commands(monkeypatch):
    monkeypatch.setitem(cli.COMMANDS, "excite", ("piezoscan.cli.excite", "excitation"))
    monkeypatch.setitem(cli.COMMANDS, "identify", ("piezoscan.cli.identify", "identify"))


def test_excite_then_identify_writes_a_model_that_recovers_eq9(tmp_path, commands, capsys):
    sine = tmp_path / "sine.csv"
    assert cli.main(["excite", "sine", "--out", str(sine), "--rate", "10000",
                     "--duration", "0.3"]) == 0
    d = np.loadtxt(sine, delimiter=",", skiprows=1)
    rec = hysteresis_record(BoucWenParams(), d[:, 1], 10e3, noise_rms=2e-9, seed=1)
    data = tmp_path / "loop.csv"
    np.savetxt(data, np.column_stack([rec.t * 1e3, rec.u, rec.x * 1e6]), delimiter=",",
               header="time,volt,disp", comments="")
    out = tmp_path / "model.toml"
    rc = cli.main(["identify", "--data", str(data), "--columns", "time,volt,disp",
                   "--units", "ms,V,um", "--out", str(out)])
    printed = capsys.readouterr().out
    assert rc == 0
    assert "poorly determined: beta" in printed
    act, stage, meta = load_model(out)
    for name in PARAM_NAMES:
        if name != "x0":
            assert getattr(act, name) == pytest.approx(getattr(BoucWenParams(), name), rel=0.05)
    assert stage == StageParams.paper()
    assert meta["sources"][0]["file"] == str(data)
    assert meta["sources"][0]["units"] == ["ms", "V", "um"]
    assert meta["fit"]["actuator"]["rmse_m"] == pytest.approx(2e-9, rel=0.2)
    assert (tmp_path / "model.png").stat().st_size > 10_000


def test_identify_stage_step_updates_the_stage_of_a_base_model(tmp_path, commands):
    from piezoscan.identify import save_model
    from piezoscan.identify.excitation import generate
    from piezoscan.stage import SensorParams, StageAxis

    true = StageParams.paper()
    t, u = generate("step", 50e3)
    ax = StageAxis(true, 2e-5)
    ax.reset(true.dc_gain * u[0])
    x = np.empty_like(u)
    for k, v in enumerate(u):  # position at each sample instant, then hold v for a period
        x[k] = ax.x
        ax.step(v)
    x += SensorParams(noise_rms=3e-9, seed=2).noise(u.shape[0])
    np.savez(tmp_path / "step.npz", time=t * 1e3, volts=u, pos=x * 1e9)
    base = tmp_path / "base.toml"
    save_model(base, BoucWenParams(), StageParams(a0=5e7, a1=500.0, b0=10.0), {})
    out = tmp_path / "m.toml"
    assert cli.main(["identify", "--data", str(tmp_path / "step.npz"), "--columns",
                     "time,volts,pos", "--units", "ms,V,nm", "--kind", "step", "--model",
                     str(base), "--out", str(out)]) == 0
    act, stage, meta = load_model(out)
    assert act == BoucWenParams()
    for k in ("a0", "a1", "b0"):
        assert getattr(stage, k) == pytest.approx(getattr(true, k), rel=0.05)
    assert meta["sources"][-1]["kind"] == "step"
    assert meta["fit"]["stage"]["rmse_m"] == pytest.approx(3e-9, rel=0.2)


def test_identify_refuses_bad_data_with_one_line_and_exit_2(tmp_path, commands, capsys):
    t = np.arange(500) / 10e3
    u = 50 - 50 * np.cos(2 * np.pi * 20 * t)
    x = 1.2e-7 * u * 1e6
    x[123] = np.nan
    data = tmp_path / "bad.csv"
    np.savetxt(data, np.column_stack([t, u, x]), delimiter=",", header="t,u,x", comments="")
    rc = cli.main(["identify", "--data", str(data), "--out", str(tmp_path / "m.toml")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1
    assert "displacement column 'x' is NaN or infinite at row 123 (line 125" in err
    assert not (tmp_path / "m.toml").exists()
