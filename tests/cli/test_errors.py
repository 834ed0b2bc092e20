"""The command line's last word: output that cannot be written is an error (exit 2, one line),
a closed pipe ends quietly."""

from __future__ import annotations

import errno
import io

from piezoscan.cli import main


class _Stdout(io.StringIO):
    def __init__(self, error: OSError) -> None:
        super().__init__()
        self.error = error

    def flush(self) -> None:
        raise self.error


def test_output_lost_to_a_full_disk_is_an_error_not_a_success(monkeypatch, capsys):
    full = _Stdout(OSError(errno.ENOSPC, "No space left on device"))
    monkeypatch.setattr("sys.stdout", full)
    assert main(["simulate", "--example"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "piezoscan simulate: error: cannot write the output: No space left on device"


def test_a_closed_pipe_at_the_end_is_quiet(monkeypatch, capsys):
    monkeypatch.setattr("sys.stdout", _Stdout(BrokenPipeError(errno.EPIPE, "Broken pipe")))
    monkeypatch.setattr("piezoscan.cli.errors.closed_pipe", lambda: 141)
    assert main(["simulate", "--example"]) == 141
    assert capsys.readouterr().err == ""
