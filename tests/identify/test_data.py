"""Reading measured records (CSV/NPZ, named columns, units) and refusing malformed ones."""

from __future__ import annotations

import numpy as np
import pytest

from piezoscan.identify import fit_hysteresis, from_arrays, read_record, validate
from piezoscan.identify.data import Record


def _loop(n: int = 400, fs: float = 20e3):
    """One period of a 0-100 V loop, n samples at fs."""
    t = np.arange(n) / fs
    u = 50 - 50 * np.cos(2 * np.pi * t * fs / n)
    x = 1.2e-7 * u
    return t, u, x


def _write_csv(path, header, rows):
    lines = [header] if header else []
    lines += [",".join(str(v) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_csv_header_names_and_units_are_converted_to_si(tmp_path):
    t, u, x = _loop()
    rows = np.column_stack([t * 1e3, u * 1e3, x * 1e9, np.zeros_like(t)])
    p = _write_csv(tmp_path / "d.csv", "time [ms],volt [mV],disp [nm],other", rows)
    rec = read_record(p, columns="time,volt,disp")
    assert rec.units == ("ms", "mV", "nm")
    np.testing.assert_allclose(rec.t, t, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(rec.u, u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rec.x, x, rtol=1e-12, atol=1e-20)


def test_csv_column_numbers_and_unit_flags_without_header(tmp_path):
    t, u, x = _loop()
    rows = np.column_stack([x * 1e6, t, u])
    p = _write_csv(tmp_path / "d.csv", None, rows)
    rec = read_record(p, columns="1,2,0", units="s,V,um")
    np.testing.assert_allclose(rec.x, x, rtol=1e-12, atol=1e-20)
    np.testing.assert_allclose(rec.u, u, rtol=1e-12)


def test_npz_named_arrays_with_units(tmp_path):
    t, u, x = _loop()
    p = tmp_path / "d.npz"
    np.savez(p, time=t, volts=u, pos=x * 1e6)
    rec = read_record(p, columns="time,volts,pos", units="s,V,um")
    np.testing.assert_allclose(rec.x, x, rtol=1e-12, atol=1e-20)
    assert rec.n == t.shape[0]


def test_nan_is_refused_naming_row_line_and_time(tmp_path):
    t, u, x = _loop()
    rows = np.column_stack([t, u, x * 1e6]).astype(object)
    rows[17, 2] = "nan"
    p = _write_csv(tmp_path / "d.csv", "t,u,x", rows)
    rec = read_record(p)
    with pytest.raises(ValueError, match=r"displacement column 'x' is NaN .* row 17 "
                                         r"\(line 19 of d.csv, t = 0.00085 s\)"):
        validate(rec)


def test_empty_cell_counts_as_nan(tmp_path):
    t, u, x = _loop()
    rows = np.column_stack([t, u, x]).astype(object)
    rows[3, 1] = ""
    rec = read_record(_write_csv(tmp_path / "d.csv", "t,u,x", rows), units="s,V,m")
    with pytest.raises(ValueError, match="voltage column 'u' is NaN or infinite at row 3"):
        validate(rec)


def test_time_going_backwards_is_refused_with_its_row():
    t, u, x = _loop()
    t = t.copy()
    t[50] = t[48]
    with pytest.raises(ValueError, match=r"time goes backwards \(or repeats\) at row 50 .*after"):
        validate(from_arrays(t, u, x))


def test_uneven_sampling_is_refused_with_its_row():
    t, u, x = _loop()
    t = t.copy()
    t[120:] += 0.2 * (t[1] - t[0])
    with pytest.raises(ValueError, match=r"uneven sampling at row 120"):
        validate(from_arrays(t, u, x))


def test_gap_is_refused_with_its_row():
    t, u, x = _loop()
    t = t.copy()
    t[200:] += 5 * (t[1] - t[0])
    with pytest.raises(ValueError, match=r"gap in the record at row 200 \(t = 0.01025 s\)"):
        validate(from_arrays(t, u, x))


def test_too_few_points_is_refused():
    t, u, x = _loop()
    with pytest.raises(ValueError, match=r"too few points: 40 samples, at least 100 needed"):
        validate(from_arrays(t[:40], u[:40], x[:40]))


def test_voltage_span_too_small_for_hysteresis_is_refused_by_the_fit():
    t, u, x = _loop()
    small = 75 + 0.01 * (u - 50)  # 1 V peak to peak
    with pytest.raises(ValueError, match=r"voltage span 1 V .* too small to excite the "
                                         r"hysteresis; at least 10 V needed"):
        fit_hysteresis(from_arrays(t, small, x))


def test_voltage_without_reversal_is_refused_by_the_fit():
    t = np.arange(400) / 20e3
    u = np.linspace(0, 100, 400)
    with pytest.raises(ValueError, match="the voltage never reverses"):
        fit_hysteresis(Record(t, u, 1.2e-7 * u))


def test_unknown_unit_missing_column_and_text_cell_are_named(tmp_path):
    t, u, x = _loop()
    p = _write_csv(tmp_path / "d.csv", "t,u,x", np.column_stack([t, u, x]))
    with pytest.raises(ValueError, match="unknown displacement unit 'inch'"):
        read_record(p, units="s,V,inch")
    with pytest.raises(ValueError, match="no column named 'pos'"):
        read_record(p, columns="t,u,pos")
    rows = np.column_stack([t, u, x]).astype(object)
    rows[5, 0] = "abc"
    q = _write_csv(tmp_path / "e.csv", "t,u,x", rows)
    with pytest.raises(ValueError, match=r"row 5 \(line 7\), column 't': 'abc' is not a number"):
        read_record(q)
    with pytest.raises(ValueError, match="must name three items"):
        read_record(p, columns="t,u")
