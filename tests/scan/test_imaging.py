"""Samples and pixels: bilinear reading against scipy, the grating against its geometry, user
height maps from PNG/NPY and their one-line errors, pixel means against a direct loop."""

from __future__ import annotations

import matplotlib.image
import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from piezoscan.scan.imaging import HeightMap, ImageAccumulator, grating, load_height_map


def test_bilinear_reading_matches_scipy_regular_grid_interpolator():
    rng = np.random.default_rng(1)
    data = rng.standard_normal((30, 40)) * 1e-8
    hm = HeightMap(data=data, x0=-2e-6, y0=-1e-6, dx=1e-7, dy=1.5e-7)
    xs = -2e-6 + np.arange(40) * 1e-7
    ys = -1e-6 + np.arange(30) * 1.5e-7
    ref = RegularGridInterpolator((ys, xs), data, method="linear")
    x = rng.uniform(xs[0], xs[-1], 500)
    y = rng.uniform(ys[0], ys[-1], 500)
    np.testing.assert_allclose(hm.sample(x, y), ref(np.column_stack([y, x])), rtol=1e-12,
                               atol=1e-22)
    # outside the map: clamped to the edge value
    assert hm.sample(np.array([-1.0]), np.array([-1.0]))[0] == data[0, 0]


def test_grating_has_pits_of_the_given_depth_pitch_and_area_fraction():
    g = grating(size_um=12.0, pitch_um=3.0, pit_fraction=0.5, depth_nm=100.0, margin_um=0.0)
    # pit centres at -6 + 1.5 + 3 k um, cell corners at -6 + 3 k um
    c = -6e-6 + 1.5e-6 + 3e-6 * np.arange(4)
    X, Y = np.meshgrid(c, c)
    np.testing.assert_allclose(g.sample(X.ravel(), Y.ravel()), -100e-9, rtol=1e-12)
    corners = -6e-6 + 3e-6 * np.arange(1, 4)
    X, Y = np.meshgrid(corners, corners)
    np.testing.assert_allclose(g.sample(X.ravel(), Y.ravel()), 0.0, atol=1e-20)
    # the mean height is -depth times the pit area fraction f^2
    assert np.mean(g.data[:-1, :-1]) == pytest.approx(-100e-9 * 0.25, rel=2e-3)


def test_png_height_map_is_grey_levels_scaled_with_the_top_row_at_plus_y(tmp_path):
    img = np.zeros((20, 30))
    img[0, :] = 1.0  # top row of the picture white (high)
    path = tmp_path / "map.png"
    matplotlib.image.imsave(path, img, cmap="gray", vmin=0.0, vmax=1.0)
    hm = load_height_map(path, size_um=5.0, height_nm=50.0)
    assert hm.data.shape == (20, 30)
    np.testing.assert_allclose(hm.data[-1], 50e-9, rtol=1e-6)  # highest y
    np.testing.assert_allclose(hm.data[:-1], 0.0, atol=1e-15)
    assert hm.sample(np.array([0.0]), np.array([2.5e-6]))[0] == pytest.approx(50e-9)


def test_npy_height_map_is_read_in_metres_over_the_scan_area(tmp_path):
    data = np.arange(12.0).reshape(3, 4) * 1e-9
    np.save(tmp_path / "h.npy", data)
    hm = load_height_map(tmp_path / "h.npy", size_um=6.0)
    np.testing.assert_array_equal(hm.data, data)
    assert hm.x0 == pytest.approx(-3e-6) and hm.dx == pytest.approx(2e-6)
    assert hm.sample(np.array([3e-6]), np.array([3e-6]))[0] == pytest.approx(11e-9)


def _write(tmp_path, name, content):
    p = tmp_path / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        np.save(p, content)
    return p


@pytest.mark.parametrize(
    "name, content, word",
    [
        ("text.png", b"this is not an image", "not a PNG image"),
        ("empty.png", b"", "not a PNG image"),
        ("empty.npy", np.zeros((0, 0)), "empty"),
        ("line.npy", np.zeros(10), "dimension"),
        ("tiny.npy", np.zeros((1, 5)), "2 x 2"),
        ("nan.npy", np.array([[1.0, np.nan], [0.0, 0.0]]), "NaN"),
        ("words.npy", np.array([["a", "b"], ["c", "d"]]), "numbers"),
        ("junk.npy", b"garbage", "not an NPY array"),
        ("map.tif", b"II*\x00", "unknown format"),
    ],
)
def test_bad_height_maps_fail_with_a_one_line_value_error(tmp_path, name, content, word):
    path = _write(tmp_path, name, content)
    with pytest.raises(ValueError, match=word) as exc:
        load_height_map(path, size_um=10.0)
    assert "\n" not in str(exc.value)


def test_missing_height_map_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_height_map(tmp_path / "nope.png", size_um=10.0)


def test_pixel_means_equal_a_direct_loop_over_the_readings():
    rng = np.random.default_rng(3)
    n = 2000
    image = rng.integers(-1, 2, n)
    row = rng.integers(0, 4, n)
    col = rng.integers(0, 5, n)
    vals = [rng.standard_normal(n) for _ in range(4)]
    acc = ImageAccumulator(2, 4, 5)
    acc.add(image[:700], row[:700], col[:700], *(v[:700] for v in vals))
    acc.add(image[700:], row[700:], col[700:], *(v[700:] for v in vals))
    mean_h = acc.mean("height")
    rms = acc.rms_error()
    emax = acc.max_error()
    for im in range(2):
        for r in range(4):
            for c in range(5):
                sel = (image == im) & (row == r) & (col == c)
                if not sel.any():
                    assert np.isnan(mean_h[im, r, c])
                    continue
                assert mean_h[im, r, c] == pytest.approx(vals[0][sel].mean(), rel=1e-12)
                mag = np.hypot(vals[2][sel], vals[3][sel])
                assert rms[im, r, c] == pytest.approx(np.sqrt(np.mean(mag**2)), rel=1e-12)
                assert emax[im, r, c] == pytest.approx(mag.max(), rel=1e-12)


def test_npy_heights_take_a_unit_and_implausible_spans_are_refused(tmp_path):
    # Was: a map stored in nm read as metres (6e8 nm rms height error), without a word.
    data = np.arange(12.0).reshape(3, 4)  # 0-11 nm
    np.save(tmp_path / "nm.npy", data)
    with pytest.raises(ValueError, match=r"spans 11 m read in m \(assumed\): no sample's heights "
                                         r"span more than 1 mm .*--height-unit"):
        load_height_map(tmp_path / "nm.npy", size_um=6.0)
    hm = load_height_map(tmp_path / "nm.npy", size_um=6.0, unit="nm")
    np.testing.assert_allclose(hm.data, data * 1e-9)
    forced = load_height_map(tmp_path / "nm.npy", size_um=6.0, force=True)
    np.testing.assert_array_equal(forced.data, data)
    tiny = _write(tmp_path, "tiny.npy", data * 1e-18)
    with pytest.raises(ValueError, match=r"spans 1.1e-26 m read in nm \(given\)"):
        load_height_map(tiny, size_um=6.0, unit="nm")


def test_height_unit_options_that_do_not_apply_are_refused(tmp_path):
    np.save(tmp_path / "h.npy", np.eye(3))
    with pytest.raises(ValueError, match="unit or its height range, not both"):
        load_height_map(tmp_path / "h.npy", size_um=6.0, height_nm=10.0, unit="nm")
    with pytest.raises(ValueError, match="unknown height unit 'inch'"):
        load_height_map(tmp_path / "h.npy", size_um=6.0, unit="inch")
    matplotlib.image.imsave(tmp_path / "m.png", np.eye(4), cmap="gray")
    with pytest.raises(ValueError, match="a PNG's grey levels have no unit"):
        load_height_map(tmp_path / "m.png", size_um=6.0, unit="nm")
    np.save(tmp_path / "flat.npy", np.zeros((4, 4)))
    with pytest.raises(ValueError, match="is flat"):
        load_height_map(tmp_path / "flat.npy", size_um=6.0)


@pytest.mark.parametrize("kw, word", [
    ({"size_um": 1e-300}, "size_um = 1e-300 is outside"),
    ({"pitch_um": 1e-300}, "pitch_um = 1e-300 is outside"),
    ({"depth_nm": 1e300}, "depth_nm = 1e+300 is outside"),
])
def test_grating_ranges_are_physical(kw, word):
    with pytest.raises(ValueError, match=word.replace("+", r"\+")):
        grating(**kw)
