"""`piezoscan excite`: the CSV it writes and its one-line errors."""

from __future__ import annotations

import argparse

import numpy as np

from piezoscan import cli
from piezoscan.cli import excite as cli_excite
from piezoscan.identify import generate


def test_excite_command_writes_a_csv_that_reads_back(tmp_path):
    out = tmp_path / "sq.csv"
    p = argparse.ArgumentParser()
    cli_excite.add_arguments(p)
    assert cli_excite.run(p.parse_args(["square", "--out", str(out), "--rate", "5000"])) == 0
    text = out.read_text().splitlines()
    assert text[0] == "t [s],u [V]"
    t = np.loadtxt(out, delimiter=",", skiprows=1)
    _, u = generate("square", 5000.0)
    np.testing.assert_allclose(t[:, 1], u)


def test_excite_command_error_is_one_line_with_exit_2(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(cli.COMMANDS, "excite", ("piezoscan.cli.excite", "excitation"))
    rc = cli.main(["excite", "sine", "--out", str(tmp_path / "s.csv"), "--offset", "120"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1
    assert "outside the amplifier limits [0, 150] V" in err
    assert not (tmp_path / "s.csv").exists()
