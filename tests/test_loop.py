"""Tests of piezoscan.loop: the compiled loop equals the block objects stepped in Python.

The reference is piezoscan.object_loop.ObjectLoop: the signal path written with the public
block objects (InputShaper, ReferenceModel, RMRAC / PID / OpenLoop, Linearizer, Amplifier,
Actuator, StageAxis, Sensor), one sample at a time, in the order of loop.run_kernel.
"""

import csv
import math

import numpy as np
import pytest
from loop_cases import CASES, FS, N, _x_d  # noqa: E402

from piezoscan.loop import (
    SIGNALS,
    LoopConfig,
    open_loop_gain,
    shaper_for,
    simulate,
)
from piezoscan.object_loop import ObjectLoop
from piezoscan.references import time_vector
from piezoscan.stage import AmplifierParams, SensorParams, StageAxis


@pytest.mark.parametrize("case", list(CASES))
def test_simulate_equals_block_objects_stepped_in_python(case):
    cfg = CASES[case]
    x_d = _x_d("square" if "square" in case else "sine")
    res = simulate(cfg, x_d)
    ref = ObjectLoop(cfg).run(x_d)
    # Every signal, bit for bit: the objects run the kernels the compiled loop inlines.
    for name in SIGNALS:
        assert np.array_equal(getattr(res, name), getattr(ref, name)), f"{name} ({case})"
    np.testing.assert_array_equal(res.x_d, x_d)
    np.testing.assert_allclose(res.t, np.arange(N) / FS, rtol=1e-15)
    if case == "rmrac_saturating_mismatched":
        assert res.saturated.any() and not res.saturated.all()
    if case.startswith("rmrac"):
        assert np.ptp(res.phi0) > 0.0
    else:
        assert not res.phi0.any() and not res.e_hat.any()


def test_shaper_for_is_the_config_shaper():
    cfg = LoopConfig()
    np.testing.assert_array_equal(shaper_for(cfg).taps, cfg.shaper_taps())
    assert math.isclose(float(np.sum(cfg.shaper_taps())), 1.0, rel_tol=1e-12)
    np.testing.assert_array_equal(LoopConfig(shaper="none").shaper_taps(), [1.0])


def test_open_loop_gain_is_reference_over_stage_dc_gain():
    cfg = LoopConfig()
    assert open_loop_gain(cfg) == pytest.approx((15.0 / 6e7) / (15.234 / 6.423e7), rel=1e-12)


def test_same_seed_is_bit_identical_and_other_seed_differs():
    x_d = _x_d()
    a = simulate(LoopConfig(sensor=SensorParams(noise_rms=5e-9, seed=1)), x_d)
    b = simulate(LoopConfig(sensor=SensorParams(noise_rms=5e-9, seed=1)), x_d)
    c = simulate(LoopConfig(sensor=SensorParams(noise_rms=5e-9, seed=2)), x_d)
    assert np.array_equal(a.as_array(), b.as_array())
    assert not np.array_equal(a.y, c.y)
    assert not np.array_equal(a.x, c.x)


def test_disturbance_enters_through_b1():
    cfg = LoopConfig(controller="open", sensor=SensorParams(noise_rms=0.0), shaper="none")
    x_d = np.zeros(400)
    f = np.ones(400)
    res = simulate(cfg, x_d, disturbance=f)
    stage = StageAxis(cfg.stage, sample_time=cfg.sample_time)
    x = np.array([stage.step(0.0, 1.0) for _ in range(400)])
    np.testing.assert_allclose(res.x[1:], x[:-1], rtol=1e-12, atol=1e-20)
    with pytest.raises(ValueError, match="disturbance"):
        simulate(cfg, x_d, disturbance=np.ones(10))


@pytest.mark.parametrize(
    "x_d",
    [np.array([0.0, np.nan, 1e-6]), np.zeros((10, 2)), np.zeros(1), np.array([0.0, np.inf])],
)
def test_bad_desired_displacement_raises(x_d):
    with pytest.raises(ValueError, match="x_d"):
        simulate(LoopConfig(), x_d)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"sample_rate_hz": 2000.0}, "sample_rate_hz"),
        ({"controller": "lqr"}, "controller"),
        ({"shaper": "zvds"}, "shaper"),
        ({"shaper_method": "nearest"}, "shaper_method"),
    ],
)
def test_bad_loop_config_raises(kwargs, name):
    with pytest.raises(ValueError, match=name):
        LoopConfig(**kwargs)


def test_loop_result_csv_and_npz_round_trip(tmp_path):
    res = simulate(CASES["rmrac_saturating_mismatched"], _x_d()[:300])
    npz = res.to_npz(tmp_path / "run.npz")
    with np.load(npz) as data:
        assert sorted(data.files) == sorted(SIGNALS)
        for name in SIGNALS:
            assert np.array_equal(data[name], getattr(res, name)), name
    path = res.to_csv(tmp_path / "run.csv")
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert [h.split(" ")[0] for h in header] == list(SIGNALS)
    assert header[SIGNALS.index("t")] == "t [s]"
    assert header[SIGNALS.index("u_a")] == "u_a [V]"
    assert header[SIGNALS.index("x")] == "x [m]"
    values = np.array([[float(v) for v in row] for row in rows[1:]])
    assert values.shape == (300, len(SIGNALS))
    for i, name in enumerate(SIGNALS):
        assert np.array_equal(values[:, i], getattr(res, name)), name
    assert res.final_gains() == (res.phi0[-1], res.phi1[-1], res.phi2[-1])


def test_pid_integral_tracks_amplifier_saturation_after_the_linearizer():
    # A 20 um step needs ~84 V; the amplifier gives 60 V. The PID's own limits (0-150 V) are
    # never reached, so only the amplifier's flag can stop the wind-up. With tracking the PID
    # output stays near the applied voltage (as a controller output, u_a + h_hat / kv); with
    # tracking disabled (Tt huge) the integral winds up to the PID's own 150 V limit.
    from piezoscan.control import PIDParams

    t = time_vector(0.06, 50e3)
    x_d = np.where(t < 0.04, 20e-6, 5e-6)
    amp = AmplifierParams(u_max=60.0)
    runs = {}
    for label, tt in (("tracking", None), ("none", 1e12)):
        cfg = LoopConfig(controller="pid", amplifier=amp, shaper="none",
                         pid=PIDParams(tracking_time=tt), sensor=SensorParams(noise_rms=0.0))
        runs[label] = simulate(cfg, x_d)
    sat = (t > 0.01) & (t < 0.04)
    with_tracking = runs["tracking"]
    offset = with_tracking.u - (with_tracking.u_a + with_tracking.h_hat / 1.2e-7)
    assert with_tracking.saturated[sat].all()
    assert np.max(with_tracking.u[sat]) < 60.0 + 25.0  # bounded near the applied voltage
    assert np.max(np.abs(offset[sat])) < 25.0
    assert np.max(runs["none"].u[sat]) == pytest.approx(150.0)  # wound up to its own limit
    # After the step down, the wound-up integral holds the stage far above the new target
    # (measured: 6.3 um off 1 ms after, against 3.0 um with tracking).
    after = t >= 0.041
    def worst(r):
        return np.max(np.abs(r.x - r.x_m)[after])
    assert worst(with_tracking) < 0.6 * worst(runs["none"])

