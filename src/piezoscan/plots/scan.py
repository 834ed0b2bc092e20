"""Figures of a scan: images, position-error maps and the summary table.

Every figure function takes a :class:`~piezoscan.scan.scanner.ScanResult` (and the summary
dict) and returns a ``matplotlib.figure.Figure``; nothing here simulates. Lengths are shown in
µm and nm. :func:`save_image_png` and :func:`save_height_images` write the height images as
rasters, one PNG pixel per image pixel.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..scan.scanner import ScanResult
from ..units import M_PER_NM, M_PER_UM
from .style import axis_label, figure


def _extent(result: ScanResult) -> list[float]:
    h = 0.5 * result.scan.size / M_PER_UM
    return [-h, h, -h, h]


def image_figure(result: ScanResult) -> Figure:
    """Ideal, trace and retrace height images side by side (nm), on one colour scale."""
    panels = [("ideal", result.ideal["trace"])]
    panels += [(d, result.images[d]) for d in result.directions]
    fig = figure(4.0 * len(panels), 3.6)
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    finite = np.concatenate([p[np.isfinite(p)].ravel() for _, p in panels]) / M_PER_NM
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    im = None
    for ax, (name, img) in zip(axes, panels, strict=True):
        im = ax.imshow(img / M_PER_NM, origin="lower", extent=_extent(result), cmap="afmhot",
                       vmin=vmin, vmax=vmax, interpolation="nearest")
        ax.set_title(f"{name} ({result.controller})" if name != "ideal" else "ideal")
        ax.set_xlabel(axis_label("x", "µm"))
        ax.set_ylabel(axis_label("y", "µm"))
    fig.colorbar(im, ax=list(axes), label=axis_label("height", "nm"), shrink=0.85)
    return fig


def error_figure(result: ScanResult, direction: str = "trace") -> Figure:
    """Position-error maps of one image: mean X error, mean Y error and RMS magnitude (nm)."""
    maps = [
        ("x error", result.error_x[direction], "RdBu_r", True),
        ("y error", result.error_y[direction], "RdBu_r", True),
        ("rms |error|", result.error_rms[direction], "viridis", False),
    ]
    fig = figure(12.0, 3.6)
    axes = fig.subplots(1, 3)
    for ax, (name, m, cmap, signed) in zip(axes, maps, strict=True):
        d = m / M_PER_NM
        fin = d[np.isfinite(d)]
        lim = float(np.max(np.abs(fin))) if fin.size else 1.0
        kw = {"vmin": -lim, "vmax": lim} if signed else {"vmin": 0.0, "vmax": lim}
        im = ax.imshow(d, origin="lower", extent=_extent(result), cmap=cmap,
                       interpolation="nearest", **kw)
        ax.set_title(f"{direction}: {name}")
        ax.set_xlabel(axis_label("x", "µm"))
        ax.set_ylabel(axis_label("y", "µm"))
        fig.colorbar(im, ax=ax, label=axis_label("error", "nm"), shrink=0.85)
    return fig


def _rows(summary: dict) -> list[tuple[str, str]]:
    rows = [
        ("controller", summary["controller"]),
        ("scan", f"{summary['pattern']} {summary['size_um']:g} µm, {summary['lines']} lines x "
                 f"{summary['pixels']} px, {summary['rate_lines_per_s']:g} lines/s"),
        ("position error max x / y", "{:.1f} / {:.1f} nm".format(
            summary["position_error_max_nm"]["x"], summary["position_error_max_nm"]["y"])),
        ("position error rms x / y", "{:.1f} / {:.1f} nm".format(
            summary["position_error_rms_nm"]["x"], summary["position_error_rms_nm"]["y"])),
    ]
    for d, e in summary["images"].items():
        rows.append((f"{d}: line shift mean / max",
                     f"{e['line_shift_mean_nm']:.1f} / {e['line_shift_max_nm']:.1f} nm "
                     f"({e['line_shift_mean_px']:.2f} / {e['line_shift_max_px']:.2f} px)"))
        rows.append((f"{d}: rms height error", f"{e['rms_height_error_nm']:.2f} nm"))
        if "pitch_x_um" in e:
            rows.append((f"{d}: pitch x / y", f"{e['pitch_x_um']:.4f} / {e['pitch_y_um']:.4f} µm "
                         f"({e['pitch_x_error_percent']:+.2f} / "
                         f"{e['pitch_y_error_percent']:+.2f} %)"))
    if "trace_retrace" in summary:
        m = summary["trace_retrace"]
        rows.append(("trace/retrace shift", f"{m['shift_nm']:.1f} nm ({m['shift_px']:.2f} px)"))
        rows.append(("trace/retrace rms difference", f"{m['rms_difference_nm']:.2f} nm"))
    return rows


def summary_figure(summary: dict) -> Figure:
    """The summary table of a scan as a figure."""
    rows = _rows(summary)
    fig = figure(8.0, 0.32 * len(rows) + 0.6)
    ax = fig.subplots()
    ax.axis("off")
    table = ax.table(cellText=[list(r) for r in rows], colLabels=["quantity", "value"],
                     loc="center", cellLoc="left", colWidths=[0.42, 0.58])
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    table.scale(1.0, 1.2)
    return fig


def scan_figures(result: ScanResult, summary: dict) -> dict[str, Figure]:
    """The figures of a scan by file name: images, summary table, an error map per direction.

    Parameters
    ----------
    result : ScanResult
        The scan.
    summary : dict
        Its summary table (:func:`piezoscan.scan.metrics.summary`).

    Returns
    -------
    dict
        File name -> figure.
    """
    figs = {"images.png": image_figure(result), "summary.png": summary_figure(summary)}
    for d in result.directions:
        figs[f"error_{d}.png"] = error_figure(result, d)
    return figs


def save_image_png(img: np.ndarray, path: str | Path, cmap: str = "afmhot",
                   vmin: float | None = None, vmax: float | None = None) -> Path:
    """Write one image as a PNG with one pixel per image pixel (top row = highest y).

    Parameters
    ----------
    img : ndarray
        Heights, row 0 at the lowest y; NaN (no reading) is drawn at ``vmin``.
    path : str or Path
        File to write.
    cmap : str
        Colour map.
    vmin, vmax : float, optional
        Heights at the ends of the colour map (default: the image's finite range).

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib.image

    path = Path(path)
    data = np.asarray(img, dtype=float)
    fin = data[np.isfinite(data)]
    lo = vmin if vmin is not None else (float(fin.min()) if fin.size else 0.0)
    hi = vmax if vmax is not None else (float(fin.max()) if fin.size else 1.0)
    if hi <= lo:
        hi = lo + 1.0
    matplotlib.image.imsave(path, np.nan_to_num(data, nan=lo)[::-1, :], cmap=cmap,
                            vmin=lo, vmax=hi)
    return path


def save_height_images(result: ScanResult, out_dir: str | Path) -> list[Path]:
    """Write ``image_ideal.png`` and ``image_<direction>.png`` on one common height scale.

    Parameters
    ----------
    result : ScanResult
        The scan.
    out_dir : str or Path
        Existing folder.

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(out_dir)
    ideal = result.ideal["trace"]
    stack = np.concatenate([ideal.ravel()]
                           + [result.images[d].ravel() for d in result.directions])
    stack = stack[np.isfinite(stack)]
    lo, hi = (float(stack.min()), float(stack.max())) if stack.size else (0.0, 1.0)
    paths = [save_image_png(ideal, out / "image_ideal.png", vmin=lo, vmax=hi)]
    for d in result.directions:
        paths.append(save_image_png(result.images[d], out / f"image_{d}.png", vmin=lo, vmax=hi))
    return paths


__all__ = [
    "error_figure",
    "image_figure",
    "save_height_images",
    "save_image_png",
    "scan_figures",
    "summary_figure",
]
