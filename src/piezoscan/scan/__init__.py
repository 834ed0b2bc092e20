"""Two-axis raster scanning and the images a microscope user sees (issue 4).

- :mod:`~piezoscan.scan.trajectories`: :class:`ScanParams` (raster, serpentine, Lissajous;
  um and lines per second at the edge, SI inside);
- :mod:`~piezoscan.scan.platform`: :class:`TwoAxisConfig`, :func:`simulate_two_axis`, the
  compiled two-axis kernel (the single-axis block kernels of :mod:`piezoscan.loop`, plus an
  optional drive cross-coupling);
- :mod:`~piezoscan.scan.imaging`: samples (:func:`grating`, :func:`load_height_map`) and
  pixel accumulation;
- :mod:`~piezoscan.scan.scanner`: :func:`simulate_scan` and :class:`ScanResult`, the scan rig
  (:func:`scan_platform`);
- :mod:`~piezoscan.scan.metrics`: feature displacement, height error, trace/retrace mismatch,
  grating pitch, the summary table;
- :mod:`~piezoscan.scan.plots`: the figures (the only module here that imports matplotlib).

Examples
--------
>>> from piezoscan.scan import ScanParams, scan_platform, simulate_scan, summary
>>> res = simulate_scan(scan_platform("rmrac"), ScanParams(lines=8, rate_lines_per_s=20),
...                     pixels=32)
>>> table = summary(res, pitch_um=3.0)
"""

from .imaging import HeightMap, grating, load_height_map
from .metrics import (
    distortion,
    grating_pitch,
    image_shift,
    line_shifts,
    rms_height_error,
    summary,
    trace_retrace_mismatch,
)
from .platform import TwoAxisConfig, TwoAxisRunner, simulate_two_axis
from .scanner import (
    ScanResult,
    check_scan_voltage,
    reference_delay,
    scan_loop_config,
    scan_platform,
    simulate_scan,
    stage_center,
)
from .trajectories import ScanParams

__all__ = [
    "HeightMap",
    "ScanParams",
    "ScanResult",
    "TwoAxisConfig",
    "TwoAxisRunner",
    "check_scan_voltage",
    "distortion",
    "grating",
    "grating_pitch",
    "image_shift",
    "line_shifts",
    "load_height_map",
    "reference_delay",
    "rms_height_error",
    "scan_loop_config",
    "scan_platform",
    "simulate_scan",
    "simulate_two_axis",
    "stage_center",
    "summary",
    "trace_retrace_mismatch",
]
