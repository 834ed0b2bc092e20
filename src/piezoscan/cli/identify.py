"""``piezoscan identify``: fit the actuator or the stage to a measured record, write a model.

One run fits one part: ``--kind hysteresis`` the actuator (eq. 9) from a voltage/displacement
loop, ``--kind step`` or ``--kind frf`` the stage (eq. 41). The other part comes from ``--model``
(a model file written before, e.g. by the previous run) or is the paper's. The model file
records the data files and the fit quality of each part; a PNG of data against fit is written
beside it.
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

from ..bouc_wen_forms import DELTA_FORMS

KINDS = ("hysteresis", "step", "frf")
"""What ``--kind`` fits: the actuator from a loop, or the stage from a step or an FRF."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the command's options on ``parser``."""
    parser.add_argument("--data", required=True, metavar="FILE", help="CSV or NPZ record")
    parser.add_argument("--columns", metavar="T,U,X",
                        help="names (or 0-based numbers) of the time, voltage and displacement "
                             "columns (default t,u,x or the first three)")
    parser.add_argument("--units", metavar="S,V,UM",
                        help="units of those columns: s|ms|us, V|mV|kV, m|mm|um|nm "
                             "(default from the header, else s,V,um)")
    parser.add_argument("--kind", choices=KINDS, default="hysteresis",
                        help="what to fit (default hysteresis). hysteresis: the displacement is "
                        "read as the actuator's; measured at the stage instead, the parameters "
                        "come out in stage units (kv = static gain of the stage, about 1.98 x "
                        "eq. 9 for the paper's platform) and control the same loop")
    parser.add_argument("--out", required=True, metavar="MODEL.toml", help="model file to write")
    parser.add_argument("--model", metavar="BASE.toml",
                        help="model file supplying the part not fitted (default: the paper's)")
    parser.add_argument("--plot", metavar="FILE.png",
                        help="figure of data and fit (default: beside --out, .png)")
    parser.add_argument("--no-plot", action="store_true", help="do not write the figure")
    parser.add_argument("--delta-form", choices=DELTA_FORMS, default="voltage",
                        help="asymmetry term of the hysteresis model (default: printed form)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the global search")
    parser.add_argument("--warmup", type=float, default=0.0, metavar="S",
                        help="seconds at the start left out of the hysteresis residual")
    parser.add_argument("--through-actuator", action="store_true",
                        help="step/frf: drive the stage model with v = u + (x0 + h)/kv of the "
                             "--model actuator instead of the raw voltage")
    parser.add_argument("--u-rest", type=float, metavar="V",
                        help="with --through-actuator: voltage the actuator rested at before "
                             "the record (default: the first sample's)")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _fit_actuator(rec, args: argparse.Namespace, meta: dict, lines: list[str]):
    """Fit the actuator (eq. 9); report into ``lines``; return the fit."""
    from ..identify.hysteresis_fit import PARAM_NAMES, PARAM_UNITS, fit_hysteresis
    from ..units import NM_PER_M

    fit = fit_hysteresis(rec, delta_form=args.delta_form, seed=args.seed, warmup=args.warmup)
    meta["fit"]["actuator"] = fit.quality()
    lines.append(f"actuator (eq. 9, {args.delta_form} form), {rec.n} samples:")
    for k in PARAM_NAMES:
        v, s = getattr(fit.params, k), fit.std_errors[k]
        lines.append(f"  {k:6s} = {v: .6g} +- {s:.3g} {PARAM_UNITS[k]}")
    lines.append(f"  RMSE {fit.rmse * NM_PER_M:.3g} nm, NRMSE {100 * fit.nrmse:.3g} %, "
                 f"max error {fit.max_error * NM_PER_M:.3g} nm")
    if fit.loop_width_measured is not None:
        lines.append(f"  loop width {100 * fit.loop_width_measured:.2f} % measured, "
                     f"{100 * fit.loop_width_fitted:.2f} % fitted")
    return fit


def _fit_stage(rec, args: argparse.Namespace, actuator, stage, meta: dict, source: dict,
               lines: list[str]):
    """Fit the stage (eq. 41) from a step or an FRF; report into ``lines``; return the fit."""
    from ..identify.stage_fit import (
        STAGE_NAMES,
        STAGE_UNITS,
        fit_frf,
        fit_step,
        period_samples,
        stage_input,
    )

    period = period_samples(rec.u) if args.kind == "frf" else None
    if args.through_actuator:
        if not args.model:
            raise ValueError("--through-actuator needs --model with an identified actuator")
        rec = stage_input(rec, actuator, u_rest=args.u_rest)
        source["through_actuator"] = True
    if args.kind == "step":
        fit = fit_step(rec, b1=stage.b1)
    else:
        fit = fit_frf(rec, b1=stage.b1, period=period)
    stage = fit.params
    meta["fit"]["stage"] = fit.quality()
    lines.append(f"stage (eq. 41) from a {args.kind} record, {rec.n} samples:")
    for k in STAGE_NAMES:
        lines.append(f"  {k:5s} = {getattr(fit, k): .6g} +- {fit.std_errors[k]:.3g} "
                     f"{STAGE_UNITS[k]}")
    lines.append(f"  fn = {fit.natural_frequency_hz:.2f} Hz; a1 = {stage.a1:.6g}, "
                 f"a0 = {stage.a0:.6g}, b0 = {stage.b0:.6g} (b1 = {stage.b1:g} kept, "
                 "not identified)")
    if args.kind == "frf":
        lines.append(f"  half-power check: zeta = {fit.first_guess['zeta_half_power']:.4f}")
    return fit


def run(args: argparse.Namespace) -> int:
    """Read, validate, fit, report, and write the model file and the figure.

    ``args`` are the parsed options; returns the exit status.
    """
    from ..hysteresis import BoucWenParams
    from ..identify.data import parse_list, read_record
    from ..io.model_file import load_model, save_model
    from ..stage import StageParams

    data = Path(args.data)
    out = Path(args.out)
    if not out.parent.is_dir():
        raise ValueError(f"output folder {str(out.parent)!r} does not exist")
    columns = parse_list(args.columns, "--columns")
    units = parse_list(args.units, "--units")
    rec = read_record(data, columns, units)
    if args.model:
        actuator, stage, meta = load_model(args.model)
    else:
        actuator, stage = BoucWenParams(), StageParams.paper()
        meta = {"sources": [], "fit": {}}
    source = {"file": str(data), "kind": args.kind, "columns": list(rec.columns),
              "units": list(rec.units), "samples": rec.n, "sha256": _sha256(data)}
    lines: list[str] = []
    if args.kind == "hysteresis":
        fit = _fit_actuator(rec, args, meta, lines)
        actuator = fit.params
    else:
        fit = _fit_stage(rec, args, actuator, stage, meta, source, lines)
        stage = fit.params
    for p in fit.poorly_determined:
        lines.append(f"  poorly determined: {p}")
    replaced = ("hysteresis",) if args.kind == "hysteresis" else ("step", "frf")
    meta["sources"] = [s for s in meta.get("sources", []) if s.get("kind") not in replaced]
    meta["sources"].append(source)
    save_model(out, actuator, stage, meta)
    lines.append(f"wrote {out}")
    if not args.no_plot:
        from .. import plots

        png = Path(args.plot) if args.plot else out.with_suffix(".png")
        figure = (plots.hysteresis_fit_figure(fit) if args.kind == "hysteresis"
                  else plots.stage_fit_figure(fit))
        plots.save(figure, png)
        lines.append(f"wrote {png}")
    print("\n".join(lines))
    return 0
