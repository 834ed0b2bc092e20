"""``piezoscan scan``: raster-scan a sample with the two-axis platform and write the images.

Writes into ``--out`` (default ``./scan_out``):

- ``image_ideal.png``, ``image_trace.png``, ``image_retrace.png``: the height images, one PNG
  pixel per image pixel, on a common height scale (the retrace only for raster scans);
- ``images.png``: ideal, trace and retrace side by side with axes in um;
- ``error_trace.png``, ``error_retrace.png``: position-error maps (mean X, mean Y, RMS of the
  magnitude, nm);
- ``summary.png`` and ``summary.json``: the summary table (position errors, feature
  displacement, RMS height error, grating pitch, trace/retrace mismatch) and the settings;
- ``images.npz``: every image and map as arrays, SI (m).

Defaults: a 10 um square, 256 lines of 256 pixels at 10 lines per second (25.6 s of scan plus
0.25 s of approach and settling), stepped raster with 10 % rounded turnarounds, centred at
half the stroke of each axis, over a grating of 100 nm deep square pits on a 3 um pitch. Both
axes run the paper's X-axis loop with the chosen controller (see
:mod:`piezoscan.scan.scanner` for the scan rig: RMRAC from the gains of eq. 44, observer A 5 %
low, open loop at the nominal static inverse).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from ..control.registry import CONTROLLER_NAMES
from ..scan.trajectories import PATTERNS, SLOW_MODES
from .progress import Progress


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the command's arguments on ``parser``."""
    a = parser.add_argument
    a("--controller", choices=CONTROLLER_NAMES, default="rmrac",
      help="feedback law (default rmrac)")
    a("--lines", type=int, default=256, metavar="N", help="image lines (default 256)")
    a("--rate", type=float, default=10.0, metavar="LINES_PER_S",
      help="line rate, lines per second (default 10)")
    a("--size", type=float, default=10.0, metavar="UM", help="scan size, um (default 10)")
    a("--pixels", type=int, default=256, metavar="N", help="pixels per line (default 256)")
    a("--out", default="scan_out", metavar="DIR", help="output folder (default ./scan_out)")
    a("--pattern", choices=PATTERNS, default="raster", help="scan pattern (default raster)")
    a("--slow", choices=SLOW_MODES, default="stepped", help="slow axis motion (default stepped)")
    a("--rounding", type=float, default=0.1, metavar="FRACTION",
      help="fraction of each pass spent turning, [0, 0.5) (default 0.1)")
    a("--center", type=float, nargs=2, default=None, metavar=("X_UM", "Y_UM"),
      help="scan centre, um (default half of each axis's stroke)")
    a("--coupling", type=float, nargs=2, default=(0.0, 0.0), metavar=("C_XY", "C_YX"),
      help="drive cross-coupling between the axes (default 0 0; e.g. 0.02 0.02)")
    a("--sample", default="grating", metavar="grating|FILE",
      help="'grating' (default) or a height map, .png or .npy")
    a("--pitch", type=float, default=3.0, metavar="UM", help="grating pitch, um (default 3)")
    a("--depth", type=float, default=100.0, metavar="NM", help="grating pit depth, nm (100)")
    a("--height", type=float, default=None, metavar="NM",
      help="height range of a PNG/NPY map, nm (default: 100 nm for PNG, metres as stored for NPY)")
    a("--noise", type=float, default=None, metavar="NM",
      help="sensor noise, nm rms (default 1 nm)")
    a("--observer-error", type=float, default=0.05, metavar="FRACTION",
      help="relative error of the observer's hysteresis gain A (default 0.05)")
    a("--seed", type=int, default=0, help="sensor noise seed of X (Y uses seed + 1)")
    a("--no-plots", action="store_true", help="do not write the figures")
    a("--quiet", action="store_true", help="no progress display")


def _sample(args: argparse.Namespace):
    """The sample to scan and the grating pitch (um, None for a user's height map)."""
    from ..scan.imaging import grating, load_height_map

    if args.sample == "grating":
        return grating(args.size, pitch_um=args.pitch, depth_nm=args.depth), args.pitch
    return load_height_map(args.sample, args.size, height_nm=args.height), None


def _write_arrays(result, out: Path) -> None:
    """Every image and error map as arrays (SI) in ``images.npz``."""
    import numpy as np

    arrays = {"ideal": result.ideal["trace"]}
    for d in result.directions:
        arrays[d] = result.images[d]
        arrays[f"error_x_{d}"] = result.error_x[d]
        arrays[f"error_y_{d}"] = result.error_y[d]
        arrays[f"error_rms_{d}"] = result.error_rms[d]
        arrays[f"error_max_{d}"] = result.error_max[d]
    np.savez_compressed(out / "images.npz", **arrays)


def run(args: argparse.Namespace) -> int:
    """Run the scan and write the outputs.

    ``args`` are the parsed options; returns the exit status.
    """
    from dataclasses import replace

    from ..io.json_out import json_safe
    from ..loop import LoopConfig
    from ..scan.metrics import summary
    from ..scan.scanner import scan_platform, simulate_scan
    from ..scan.trajectories import ScanParams
    from ..stage import SensorParams
    from ..units import M_PER_NM

    scan = ScanParams(
        size_um=args.size, lines=args.lines, rate_lines_per_s=args.rate, pattern=args.pattern,
        slow=args.slow, rounding=args.rounding,
        center_um=None if args.center is None else tuple(args.center),
    )
    sensor = SensorParams(seed=args.seed) if args.noise is None else SensorParams(
        noise_rms=args.noise * M_PER_NM, seed=args.seed)
    base = replace(LoopConfig(), sensor=sensor)
    platform = scan_platform(args.controller, coupling=tuple(args.coupling),
                             observer_error=args.observer_error, x=base)
    sample, pitch = _sample(args)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} exists and is not a folder")
    bar = Progress(enabled=not args.quiet, name="scan", work=scan.scan_start + scan.scan_duration,
                   unit="s stage time")
    t0 = time.perf_counter()
    result = simulate_scan(platform, scan, sample, pixels=args.pixels, progress=bar)
    elapsed = time.perf_counter() - t0
    table = summary(result, pitch_um=pitch)
    table["wall_time_s"] = elapsed
    table["sample"] = args.sample if pitch is None else {
        "grating_pitch_um": args.pitch, "depth_nm": args.depth}
    table["observer_error"] = args.observer_error
    table["sensor_noise_nm"] = platform.x.sensor.noise_rms / M_PER_NM
    out.mkdir(parents=True, exist_ok=True)
    with (out / "summary.json").open("w") as fh:
        json.dump(json_safe(table), fh, indent=2)
    _write_arrays(result, out)
    if not args.no_plots:
        from ..plots import save_figures, save_height_images, scan_figures

        save_height_images(result, out)
        save_figures(scan_figures(result, table), out)
    _print(table, out)
    return 0


def _print(table: dict, out: Path) -> None:
    print(f"{table['controller']} scan, {table['lines']} lines x {table['pixels']} px at "
          f"{table['rate_lines_per_s']:g} lines/s over {table['size_um']:g} um "
          f"({table['wall_time_s']:.1f} s)")
    print(f"  position error  max x {table['position_error_max_nm']['x']:.1f} nm, "
          f"y {table['position_error_max_nm']['y']:.1f} nm; rms x "
          f"{table['position_error_rms_nm']['x']:.1f} nm, y "
          f"{table['position_error_rms_nm']['y']:.1f} nm")
    for d, e in table["images"].items():
        line = (f"  {d:8s} line shift {e['line_shift_mean_nm']:.1f} nm "
                f"({e['line_shift_mean_px']:.2f} px), rms height error "
                f"{e['rms_height_error_nm']:.2f} nm")
        if "pitch_x_um" in e:
            line += f", pitch {e['pitch_x_um']:.4f} um ({e['pitch_x_error_percent']:+.2f} %)"
        print(line)
    if "trace_retrace" in table:
        m = table["trace_retrace"]
        print(f"  trace/retrace shift {m['shift_nm']:.1f} nm, rms difference "
              f"{m['rms_difference_nm']:.2f} nm")
    print(f"  written to {out}")
