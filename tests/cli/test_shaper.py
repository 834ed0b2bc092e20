"""`piezoscan shaper`: the table, the recommendation, the figure and snippet, one-line errors."""

from __future__ import annotations

import numpy as np
import pytest
from loop_cases import MINIMAL_SCENARIO as MINIMAL

from piezoscan import cli
from piezoscan.hysteresis import BoucWenParams
from piezoscan.identify import generate
from piezoscan.identify.simulated import rig_record
from piezoscan.io.model_file import save_model
from piezoscan.io.scenario import loads_scenario
from piezoscan.stage import StageParams


@pytest.fixture()
def model(tmp_path):
    path = tmp_path / "model.toml"
    save_model(path, BoucWenParams(), StageParams.paper(), {"sources": [], "fit": {}})
    return path


def test_shaper_from_a_model_prints_the_table_and_writes_figure_and_snippet(
        model, tmp_path, capsys):
    rc = cli.main(["shaper", "--model", str(model), "--out", str(tmp_path),
                   "--frequency-uncertainty", "0.1", "--damping-ratios", "0.02,0.045,0.1"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "recommended: zvd" in out and "mean delay" in out
    assert (tmp_path / "shaper_robustness.png").stat().st_size > 10_000
    sc = loads_scenario(MINIMAL + (tmp_path / "shaper.toml").read_text())
    assert sc.config.shaper == "zvd"


def test_shaper_without_uncertainty_recommends_a_short_shaper(model, capsys):
    assert cli.main(["shaper", "--model", str(model), "--frequency-uncertainty", "0"]) == 0
    out = capsys.readouterr().out
    assert any(f"recommended: {n}\n" in out for n in ("zv", "mzv"))


def test_shaper_from_an_frf_record_fits_the_stage_first(tmp_path, capsys):
    _, u = generate("multisine", 50e3)
    rec = rig_record(u)
    data = tmp_path / "frf.csv"
    np.savetxt(data, np.column_stack([rec.t, rec.u, rec.x]), delimiter=",",
               header="t [s],u [V],x [m]", comments="")
    assert cli.main(["shaper", "--frf", str(data), "--frequency-uncertainty", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "stage fitted to the FRF" in out and "recommended:" in out


@pytest.mark.parametrize("extra", [
    ["--frequency-uncertainty", "2"],
    ["--damping-ratios", "0.02,abc"],
    ["--damping-ratios", "1.5"],
    ["--out", "{file}/folder"],
    ["--threshold", "0"],
])
def test_bad_input_is_one_line_and_exit_2(model, extra, capsys, tmp_path):
    (tmp_path / "a_file").write_text("")
    extra = [e.format(file=tmp_path / "a_file") for e in extra]
    rc = cli.main(["shaper", "--model", str(model), *extra])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("piezoscan shaper: error:")


def test_missing_files_and_no_source_exit_2(tmp_path, capsys):
    assert cli.main(["shaper", "--model", str(tmp_path / "none.toml")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert cli.main(["shaper", "--frf", str(tmp_path / "none.csv")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    with pytest.raises(SystemExit) as exc:
        cli.main(["shaper"])
    assert exc.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1
