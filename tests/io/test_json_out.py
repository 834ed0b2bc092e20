"""json_safe: what the commands write is standard JSON, with numpy scalars as plain numbers."""

from __future__ import annotations

import json
import math

import numpy as np

from piezoscan.io.json_out import json_safe


def test_nan_and_infinities_become_null_at_any_depth():
    doc = {"a": math.nan, "b": [1.0, math.inf, (-math.inf, 2)], "c": {"d": np.float64("nan")}}
    assert json_safe(doc) == {"a": None, "b": [1.0, None, [None, 2]], "c": {"d": None}}
    json.dumps(json_safe(doc), allow_nan=False)  # raises if anything non-standard is left


def test_numpy_scalars_become_python_numbers_with_the_same_value():
    out = json_safe({"f": np.float64(0.1), "g": np.float32(0.5), "i": np.int64(7),
                     "b": np.bool_(True)})
    assert out == {"f": 0.1, "g": 0.5, "i": 7, "b": True}
    assert [type(v) for v in out.values()] == [float, float, int, bool]
    assert json.dumps(out) == '{"f": 0.1, "g": 0.5, "i": 7, "b": true}'


def test_keys_become_strings_and_other_values_pass_through():
    assert json_safe({1: "x", "y": None, "z": True}) == {"1": "x", "y": None, "z": True}
