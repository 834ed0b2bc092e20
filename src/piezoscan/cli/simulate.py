"""``piezoscan simulate SCENARIO.toml``: run a scenario file and write results and plots.

Writes into the output folder (``--out``, else ``[output] dir`` of the scenario, else
``./<scenario name>_out``):

- ``results.csv`` and/or ``results.npz``: every signal of the run (SI, see
  :meth:`piezoscan.loop.LoopResult.to_csv`);
- ``summary.json``: MACE, MRCE and RMS error on the true and on the measured displacement in the
  scoring window, final RMRAC gains, saturation count, the scenario as read and the resolved
  configuration (SI);
- ``displacement.png``, ``error.png``, ``voltage.png`` and, for RMRAC, ``gains.png``.

The tracking error is eq (45) of the paper: the reference model's output x_m minus the
displacement, x (true) or y (measured). ``piezoscan simulate --example`` prints the commented
example scenario to start from.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..io.formats import OUTPUT_FORMATS
from . import UsageError

if TYPE_CHECKING:
    from ..io.scenario import Scenario
    from ..loop import LoopResult


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the command's arguments on ``parser``."""
    parser.add_argument("scenario", nargs="?", metavar="SCENARIO.toml",
                        help="scenario file (see --example)")
    parser.add_argument("--out", metavar="DIR",
                        help="output folder (default: [output] dir, else ./<scenario>_out)")
    parser.add_argument("--format", choices=OUTPUT_FORMATS, default=None,
                        help="format of the signals (default: [output] format, else csv)")
    parser.add_argument("--duration", type=float, metavar="SECONDS", default=None,
                        help="override run.duration_s")
    parser.add_argument("--no-plots", action="store_true", help="do not write the PNG figures")
    parser.add_argument("--example", action="store_true",
                        help="print the commented example scenario and exit")


def summarize(scenario: Scenario, result: LoopResult) -> dict[str, Any]:
    """Scores of a run in its scoring window, as plain data (micrometres, percent, V).

    Parameters
    ----------
    scenario : Scenario
        The scenario that was run.
    result : LoopResult
        Its result.

    Returns
    -------
    dict
        ``true`` and ``measured`` blocks with ``mace_um``, ``mrce_pct`` and ``rms_error_um``;
        ``x_fs_um`` (largest desired displacement in the window), ``window_s``,
        ``final_gains`` (RMRAC only, else None), ``saturated_samples`` and run facts.
    """
    from ..run_metrics import scores

    start, stop = scenario.window_s
    cfg = scenario.config
    s = scores(result, scenario.score_mask(result.t))
    return {
        "controller": cfg.controller,
        "shaper": cfg.shaper,
        "linearize": cfg.linearize,
        "sample_rate_hz": cfg.sample_rate_hz,
        "duration_s": scenario.duration_s,
        "samples": int(result.t.shape[0]),
        "seed": cfg.sensor.seed,
        "error": "x_m - x (true) and x_m - y (measured): reference model minus displacement, "
                 "eq (45)",
        "window_s": [start, min(stop, scenario.duration_s)],
        "exclude_after_edges_s": scenario.exclude_after_edges_s,
        **s,
    }


def _output_dir(args: argparse.Namespace, scenario: Scenario) -> Path:
    if args.out:
        return Path(args.out)
    if scenario.output.dir is not None:
        return scenario.output.dir
    return Path.cwd() / f"{Path(args.scenario).stem}_out"


def _make_dir(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise UsageError(f"output folder {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create the output folder {out}: {exc.strerror or exc}") from None


def _fmt(v: float | None, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def print_summary(summary: dict[str, Any], name: str, files: list[Path], out: Path,
                  stream=None) -> None:
    """Print the short summary table of a run."""
    stream = stream or sys.stdout
    s = summary
    lines = [
        f"scenario  {name}: {s['controller']}, shaper {s['shaper']}, linearize "
        f"{'on' if s['linearize'] else 'off'}, {s['sample_rate_hz'] / 1e3:g} kHz, "
        f"{s['duration_s']:g} s ({s['samples']} samples)",
        f"window    {s['window_s'][0]:g} - {s['window_s'][1]:g} s"
        + (f" without {s['exclude_after_edges_s']:g} s after each edge"
           if s["exclude_after_edges_s"] else "")
        + f" ({s['scored_samples']} samples scored), x_FS = {s['x_fs_um']:.3f} um",
        "",
        f"{'':18}{'true x':>12}{'measured y':>14}",
    ]
    t, m = s["true"], s["measured"]
    lines.append(f"{'MACE [um]':18}{_fmt(t['mace_um'], '12.4f')}{_fmt(m['mace_um'], '14.4f')}")
    lines.append(f"{'MRCE [%]':18}{_fmt(t['mrce_pct'], '12.3f')}{_fmt(m['mrce_pct'], '14.3f')}")
    lines.append(
        f"{'RMS error [um]':18}{_fmt(t['rms_error_um'], '12.4f')}"
        f"{_fmt(m['rms_error_um'], '14.4f')}"
    )
    lines.append("")
    g = s["final_gains"]
    if g is not None:
        lines.append(
            f"final gains       phi0 = {g['phi0']:.4f}, phi1 = {g['phi1_v_per_m']:.4g} V/m, "
            f"phi2 = {g['phi2_v_s_per_m']:.4g} V s/m"
        )
    lines.append(f"saturated         {s['saturated_samples']} samples")
    lines.append(f"wrote {len(files)} files to {out}: " + ", ".join(p.name for p in files))
    print("\n".join(lines), file=stream)


def run(args: argparse.Namespace) -> int:
    """Run the scenario, write the signals, ``summary.json`` and the figures, print the summary.

    ``args`` are the parsed options; returns the exit status.
    """
    from .. import __version__
    from ..io.json_out import json_safe
    from ..io.scenario import config_as_dict, example_text, load_scenario

    if args.example:
        sys.stdout.write(example_text())
        return 0
    if args.scenario is None:
        raise UsageError("give a SCENARIO.toml file (piezoscan simulate --example prints one)")
    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        scenario = scenario.with_duration(args.duration)
    out = _output_dir(args, scenario)
    fmt = args.format or scenario.output.format
    plots = scenario.output.plots and not args.no_plots

    result = scenario.run()
    summary = summarize(scenario, result)

    _make_dir(out)
    files: list[Path] = []
    if fmt in ("csv", "both"):
        files.append(result.to_csv(out / "results.csv"))
    if fmt in ("npz", "both"):
        files.append(result.to_npz(out / "results.npz"))
    doc = {
        "piezoscan": __version__,
        "scenario_file": str(args.scenario),
        **summary,
        "scenario": scenario.data,
        "config": config_as_dict(scenario.config),
    }
    if scenario.model_metadata is not None:
        doc["model_metadata"] = scenario.model_metadata
    summary_path = out / "summary.json"
    summary_path.write_text(json.dumps(json_safe(doc), indent=2, default=str) + "\n")
    files.append(summary_path)
    if plots:
        from ..plots import save_figures, scenario_figures

        figs = scenario_figures(result, scenario.score_mask(result.t),
                                title=Path(args.scenario).stem)
        files.extend(save_figures(figs, out, dpi=120))
    print_summary(summary, str(args.scenario), files, out)
    return 0
