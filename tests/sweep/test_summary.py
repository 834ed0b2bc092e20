"""The per-point summary: mean, sd and quantiles over each point's runs, as numpy gives them."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from piezoscan.sweep.summary import STATS, summarize


def _table(points: int, per_point: int, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    n = points * per_point
    return pd.DataFrame({
        "run": np.arange(n),
        "point": np.repeat(np.arange(points), per_point),
        "controller.rmrac.ks": np.repeat(np.linspace(0.1, 0.6, points), per_point),
        "measured.mace_um": rng.lognormal(-3.0, 0.3, n),
        "final_gains.phi0": np.nan,
    })


def test_statistics_per_point_are_numpy_mean_sd_and_quantiles():
    table = _table(3, 7)
    s = summarize(table, ["controller.rmrac.ks"], ["measured.mace_um", "final_gains.phi0"])
    assert list(s.columns[:3]) == ["point", "controller.rmrac.ks", "runs"]
    assert [c for c in s.columns if c.startswith("measured")] == \
        [f"measured.mace_um.{st}" for st in STATS]
    for p in range(3):
        v = table["measured.mace_um"].to_numpy()[p * 7:(p + 1) * 7]
        row = s.iloc[p]
        assert row["controller.rmrac.ks"] == table["controller.rmrac.ks"].iloc[p * 7]
        assert row["runs"] == 7
        assert row["measured.mace_um.mean"] == pytest.approx(v.mean(), rel=1e-15)
        assert row["measured.mace_um.sd"] == pytest.approx(v.std(ddof=1), rel=1e-14)
        for name, q in (("q05", 0.05), ("q50", 0.5), ("q95", 0.95)):
            assert row[f"measured.mace_um.{name}"] == pytest.approx(np.quantile(v, q),
                                                                    rel=1e-15)
    assert s.filter(like="final_gains").isna().all().all()


def test_one_run_per_point_has_no_sd_and_a_sweep_without_grid_is_one_point():
    s = summarize(_table(4, 1), ["controller.rmrac.ks"], ["measured.mace_um"])
    assert s["measured.mace_um.sd"].isna().all()
    s = summarize(_table(1, 5), [], ["measured.mace_um"])
    assert len(s) == 1 and list(s.columns[:2]) == ["point", "runs"]


def test_an_incomplete_or_unsorted_table_is_refused():
    table = _table(3, 4)
    with pytest.raises(ValueError, match="not a complete sweep"):
        summarize(table.iloc[:-1], [], ["measured.mace_um"])
    with pytest.raises(ValueError, match="not sorted"):
        summarize(table.iloc[::-1], [], ["measured.mace_um"])
