"""``piezoscan export-c``: the scenario's controller as C99 for a real-time target."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the command's arguments on ``parser``."""
    parser.add_argument("scenario", metavar="SCENARIO.toml", help="scenario file")
    parser.add_argument("--out", metavar="DIR", required=True, help="folder to write the C to")
    parser.add_argument("--model", metavar="MODEL.toml", default=None,
                        help="identified model file: replaces the scenario's stage and actuator")
    parser.add_argument("--float", action="store_true",
                        help="single-precision arithmetic (the interface stays double)")


def run(args: argparse.Namespace) -> int:
    """Export the controller, print what was written and how to build the self-test."""
    from ..export.c_export import export_c
    from ..io.scenario import load_scenario, scenario_with_model

    scenario = load_scenario(args.scenario)
    if args.model is not None:
        scenario = scenario_with_model(scenario, args.model)
    precision = "float" if args.float else "double"
    files = export_c(scenario.config, args.out, precision, desired=scenario.desired(),
                     origin=Path(args.scenario).name)
    cfg = scenario.config
    print(f"exported {cfg.controller} ({precision}, shaper {cfg.shaper}, "
          f"{cfg.sample_rate_hz / 1e3:g} kHz) to {args.out}: " + ", ".join(p.name for p in files))
    print(f"self-test: make -C {args.out} selftest; the whole loop in C on the simulated plant: "
          f"make -C {args.out} pz_rt_sim && {args.out}/pz_rt_sim --no-sleep")
    return 0
