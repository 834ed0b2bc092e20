"""A small base scenario and spec writer for the sweep tests (runs of 0.04 s at 50 kHz)."""

from __future__ import annotations

from pathlib import Path

import pytest

BASE = """
[run]
duration_s = 0.04
seed = 3

[reference]
kind = "sine"
frequency_hz = 50.0
low_um = 1.0
high_um = 11.0

[metrics]
start_s = 0.005
"""


@pytest.fixture
def write_spec(tmp_path: Path):
    """``write_spec(text, name="spec.toml")``: the spec file, beside ``base.toml``."""
    (tmp_path / "base.toml").write_text(BASE)

    def write(text: str, name: str = "spec.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write
