"""``piezoscan scan``: the files it writes, and bad input as one line with exit status 2."""

from __future__ import annotations

import json

import matplotlib.image
import pytest

from piezoscan import cli


@pytest.fixture(autouse=True)
def scan_command(monkeypatch):
    commands = dict(cli.COMMANDS)
    commands.setdefault("scan", ("piezoscan.cli.scan", "raster-scan a sample"))
    monkeypatch.setattr(cli, "COMMANDS", commands)


def test_scan_command_writes_images_error_maps_and_summary(tmp_path, capsys):
    out = tmp_path / "run"
    code = cli.main(["scan", "--lines", "4", "--pixels", "24", "--rate", "40", "--size", "5",
                     "--out", str(out)])
    assert code == 0
    for name in ("image_ideal.png", "image_trace.png", "image_retrace.png", "images.png",
                 "error_trace.png", "error_retrace.png", "summary.png", "summary.json",
                 "images.npz"):
        assert (out / name).is_file(), name
    assert matplotlib.image.imread(out / "image_trace.png").shape[:2] == (4, 24)
    table = json.loads((out / "summary.json").read_text())
    assert table["controller"] == "rmrac" and table["lines"] == 4 and table["pixels"] == 24
    assert set(table["images"]) == {"trace", "retrace"}
    assert table["position_error_rms_nm"]["x"] > 0.0
    captured = capsys.readouterr()
    assert "100%" in captured.err  # the progress display
    assert "trace/retrace" in captured.out


@pytest.mark.parametrize(
    "extra, word",
    [(["--size", "40"], "amplifier gives"),
     (["--sample", "missing.png"], "does not exist"),
     (["--lines", "1"], "lines"),
     (["--coupling", "0.9", "0"], "coupling")],
)
def test_bad_scan_input_is_one_line_and_exit_status_2(tmp_path, capsys, extra, word):
    code = cli.main(["scan", "--lines", "4", "--pixels", "8", "--quiet", "--no-plots",
                     "--out", str(tmp_path / "o"), *extra])
    err = capsys.readouterr().err
    assert code == 2
    assert word in err and err.count("\n") == 1


def test_scan_command_reads_a_user_height_map(tmp_path, capsys):
    import numpy as np

    hm = np.zeros((16, 16))
    hm[4:12, 4:12] = 1.0
    matplotlib.image.imsave(tmp_path / "sample.png", hm, cmap="gray")
    out = tmp_path / "o"
    code = cli.main(["scan", "--lines", "4", "--pixels", "8", "--rate", "40", "--size", "5",
                     "--quiet", "--no-plots", "--sample", str(tmp_path / "sample.png"),
                     "--out", str(out)])
    assert code == 0
    table = json.loads((out / "summary.json").read_text())
    assert "pitch_x_um" not in table["images"]["trace"]
