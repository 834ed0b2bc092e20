"""shaping.recommend: the ranking rule on the paper's stage, checked against its own numbers."""

from __future__ import annotations

import numpy as np
import pytest
from loop_cases import MINIMAL_SCENARIO as MINIMAL

from piezoscan.io.scenario import loads_scenario
from piezoscan.shaping import SHAPERS
from piezoscan.shaping.recommend import recommend
from piezoscan.stage import StageParams


@pytest.fixture(scope="module", params=[0.0, 0.1, 0.3])
def rec(request):
    return recommend(StageParams.paper(), 50e3, frequency_uncertainty=request.param)


def _check_rule(r):
    best = r.best
    meeting = [c for c in r.candidates if c.worst_vibration <= r.threshold]
    if meeting:
        assert best.worst_vibration <= r.threshold
        assert not any(c.mean_delay_samples < best.mean_delay_samples - 0.01 for c in meeting)
    else:
        assert best.worst_vibration == min(c.worst_vibration for c in r.candidates)


def test_the_recommendation_follows_the_documented_rule(rec):
    _check_rule(rec)
    assert {c.name for c in rec.candidates} | {n for n, _ in rec.skipped} == set(SHAPERS)
    assert rec.reasons and rec.best.name in rec.reasons[0]


def test_no_uncertainty_picks_a_short_shaper_and_a_large_one_a_robust_one():
    stage = StageParams.paper()
    short = recommend(stage, 50e3, frequency_uncertainty=0.0)
    wide = recommend(stage, 50e3, frequency_uncertainty=0.3)
    assert short.best.name in ("zv", "mzv")
    # The robust pick is longer and more insensitive than the short pick over the wide band.
    assert wide.best.mean_delay_samples > short.best.mean_delay_samples
    worst_short_wide = next(c for c in wide.candidates if c.name == short.best.name)
    assert wide.best.worst_vibration < worst_short_wide.worst_vibration


def test_worst_case_is_at_least_the_nominal_and_the_curve_reaches_it(rec):
    lo, hi = rec.band_hz
    f = np.linspace(lo, hi, 201) if hi > lo else np.array([lo])
    for c in rec.candidates:
        assert c.worst_vibration >= c.nominal_vibration - 1e-12
        assert rec.curve(c, f).max() == pytest.approx(c.worst_vibration, rel=1e-9)
        assert np.isfinite(c.rms_error_um) and c.rms_error_um > 0


def test_the_snippet_is_a_valid_scenario_shaper_table(rec):
    sc = loads_scenario(MINIMAL + rec.snippet())
    assert sc.config.shaper == rec.best.name
    assert sc.config.shaper_model.natural_frequency_hz == pytest.approx(
        rec.stage.natural_frequency_hz, rel=1e-5)
    if SHAPERS[rec.best.name].tolerance:
        assert sc.config.shaper_tolerance == rec.best.vibration_tolerance


def test_a_shaper_outside_its_damping_range_is_skipped_with_the_reason():
    stage = StageParams.from_modal(1280.0, 0.25, StageParams.paper().dc_gain)
    r = recommend(stage, 50e3, damping_ratios=(0.25,), frequency_uncertainty=0.05)
    skipped = dict(r.skipped)
    assert set(skipped) == {"2hump_ei", "3hump_ei"}
    assert "defined for damping" in skipped["3hump_ei"]
    _check_rule(r)


@pytest.mark.parametrize("kw", [{"frequency_uncertainty": 1.5}, {"damping_ratios": (1.2,)},
                                {"threshold": 0.0}, {"candidates": ["nope"]}])
def test_bad_settings_raise(kw):
    with pytest.raises(ValueError):
        recommend(StageParams.paper(), 50e3, **kw)
