"""``piezoscan simulate``: outputs that agree with the signals, and one-line errors, exit 2.

Every run goes through ``piezoscan.cli.main`` exactly as a user's command line does. The scores
in ``summary.json`` are recomputed here from the written CSV, independently of the command.
"""

from __future__ import annotations

import csv
import json
import tomllib

import numpy as np
import pytest

from piezoscan import metrics
from piezoscan.cli import main
from piezoscan.io.scenario import example_path, example_text

SCENARIO = """
[run]
duration_s = 0.05
seed = 3
[controller]
type = "{controller}"
[reference]
kind = "sine"
frequency_hz = 40.0
low_um = 1.0
high_um = 9.0
[metrics]
start_s = 0.005
"""


def _read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    names = [h.split(" ")[0] for h in rows[0]]
    data = np.array(rows[1:], dtype=float)
    return {n: data[:, i] for i, n in enumerate(names)}


def _write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_example_flag_prints_the_shipped_example(capsys):
    assert main(["simulate", "--example"]) == 0
    out = capsys.readouterr().out
    assert out == example_text() == example_path().read_text(encoding="utf-8")
    assert tomllib.loads(out)["controller"]["type"] == "rmrac"


def test_example_runs_and_summary_mace_equals_the_mace_of_the_written_signals(tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["simulate", str(example_path()), "--duration", "0.05", "--out", str(out),
               "--format", "both"])
    assert rc == 0
    stdout = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    sig = _read_csv(out / "results.csv")

    assert sig["t"].shape == (2500,)
    scored = sig["t"] >= 0.01  # the example's metrics.start_s
    for block, y in (("true", sig["x"]), ("measured", sig["y"])):
        m = metrics.mace(y, sig["x_m"], scored)
        assert summary[block]["mace_um"] == pytest.approx(m * 1e6, rel=1e-12)
        assert m == np.max(np.abs(y[scored] - sig["x_m"][scored]))  # eq (45) by hand
        rms = np.sqrt(np.mean((y[scored] - sig["x_m"][scored]) ** 2))
        assert summary[block]["rms_error_um"] == pytest.approx(rms * 1e6, rel=1e-12)
        x_fs = np.max(sig["x_d"][scored])
        assert summary[block]["mrce_pct"] == pytest.approx(100 * m / x_fs, rel=1e-12)
    assert summary["final_gains"]["phi0"] == sig["phi0"][-1]
    assert summary["saturated_samples"] == int(sig["saturated"].sum())
    assert summary["window_s"] == [0.01, 0.05]
    assert summary["scenario"] == tomllib.loads(example_text())
    assert summary["config"]["sensor"]["noise_rms"] == 1e-9

    npz = np.load(out / "results.npz")
    np.testing.assert_array_equal(npz["x"], sig["x"])
    for name in ("displacement", "error", "voltage", "gains"):
        assert (out / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"{summary['true']['mace_um']:.4f}" in stdout and "MACE [um]" in stdout


def test_same_seed_gives_the_same_run_bit_for_bit_and_pid_writes_no_gains_plot(tmp_path):
    s = _write(tmp_path, SCENARIO.format(controller="pid"))
    for d in ("a", "b"):
        assert main(["simulate", str(s), "--out", str(tmp_path / d), "--no-plots"]) == 0
    a = (tmp_path / "a" / "results.csv").read_bytes()
    assert a == (tmp_path / "b" / "results.csv").read_bytes()
    assert not list((tmp_path / "a").glob("*.png"))
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["final_gains"] is None

    other_seed = SCENARIO.format(controller="pid").replace("seed = 3", "seed = 4")
    s2 = _write(tmp_path, other_seed, "t.toml")
    assert main(["simulate", str(s2), "--out", str(tmp_path / "c"), "--no-plots"]) == 0
    assert (tmp_path / "c" / "results.csv").read_bytes() != a


def test_output_folder_and_format_come_from_the_scenario_relative_to_it(tmp_path, monkeypatch):
    sub = tmp_path / "cases"
    sub.mkdir()
    s = _write(sub, SCENARIO.format(controller="open")
               + '[output]\ndir = "res"\nformat = "npz"\nplots = false\n')
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "cases/s.toml"]) == 0
    assert sorted(p.name for p in (sub / "res").iterdir()) == ["results.npz", "summary.json"]
    res = np.load(sub / "res" / "results.npz")
    # Open loop with the automatic gain: u is the shaped command times r_scale / stage DC gain.
    k = (15.0 / 6e7) / (15.234 / 6.423e7)
    np.testing.assert_allclose(res["u"], k * res["r"], rtol=1e-12)
    assert s.exists()


BAD = [
    # (scenario text, extra CLI args, key or phrase that the message must name)
    ("[sensr]\nnoise_rms_nm = 1.0\n", [], "[sensr]"),
    ("[sensor]\nnoise_rms_nm = 1.0\nnoise = 2\n", [], "sensor.noise"),
    ("[sensor]\nnoise_rms_nm = \"one\"\n", [], "sensor.noise_rms_nm"),
    ("[sensor]\nnoise_rms_nm = -1.0\n", [], "sensor.noise_rms_nm"),
    ("[amplifier]\ndac_bits = 40\n", [], "amplifier.dac_bits"),
    ("[controller.rmrac]\ninitial_gains = \"paperr\"\n", [], "controller.rmrac.initial_gains"),
    ("[reference]\nkind = \"file\"\nfile = \"missing.csv\"\n", [], "reference.file"),
    ("[model]\nfile = \"missing_model.toml\"\n", [], "model.file"),
    ("[run\nduration_s = 1\n", [], "TOML syntax error"),
    ("[actuator]\nbeta = 0.01\ngamma = -0.02\n", [], "actuator: beta + gamma"),
    ("", ["--duration", "-1"], "run.duration_s"),
]


@pytest.mark.parametrize(("text", "args", "key"), BAD)
def test_bad_input_is_one_line_naming_the_key_with_exit_status_2(tmp_path, capsys, text, args,
                                                                 key):
    if text.startswith("[reference]"):
        body = SCENARIO.format(controller="rmrac").split("[reference]")[0] + text
    else:
        body = text + SCENARIO.format(controller="rmrac")
    s = _write(tmp_path, body)
    rc = main(["simulate", str(s), "--out", str(tmp_path / "o"), "--no-plots", *args])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("piezoscan simulate: error: ") and err.count("\n") == 1
    assert key in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()  # nothing written for a bad scenario


def test_missing_scenario_file_and_missing_argument_exit_2(tmp_path, capsys):
    assert main(["simulate", str(tmp_path / "nope.toml")]) == 2
    assert "nope.toml not found" in capsys.readouterr().err
    assert main(["simulate"]) == 2
    assert "--example" in capsys.readouterr().err
