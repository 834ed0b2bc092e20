"""``piezoscan excite``: write an excitation signal to play on the rig, as CSV (t [s], u [V])."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..identify.excitation_kinds import DEFAULTS, KINDS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the command's options on ``parser``."""
    parser.add_argument("kind", choices=KINDS, help="signal: " + ", ".join(
        f"{k} ({', '.join(f'{o}={v:g}' for o, v in DEFAULTS[k].items())})" for k in KINDS))
    parser.add_argument("--out", required=True, metavar="FILE.csv", help="output CSV file")
    parser.add_argument("--rate", type=float, default=50e3, metavar="HZ",
                        help="sample rate, Hz (default 50000)")
    parser.add_argument("--amplitude", type=float, metavar="V",
                        help="swing around the offset (step: step size), V")
    parser.add_argument("--offset", type=float, metavar="V",
                        help="mean level (step: start level), V")
    parser.add_argument("--duration", type=float, metavar="S", help="length, s")
    parser.add_argument("--frequency", type=float, metavar="HZ", help="sine/square frequency")
    parser.add_argument("--f-low", type=float, metavar="HZ", help="chirp/multisine band start")
    parser.add_argument("--f-high", type=float, metavar="HZ", help="chirp/multisine band end")
    parser.add_argument("--delay", type=float, metavar="S", help="rest before the step, s")
    parser.add_argument("--levels", type=int, help="staircase steps up (and down)")
    parser.add_argument("--u-min", type=float, default=0.0, metavar="V",
                        help="amplifier lower limit, V (default 0)")
    parser.add_argument("--u-max", type=float, default=150.0, metavar="V",
                        help="amplifier upper limit, V (default 150)")


def run(args: argparse.Namespace) -> int:
    """Generate the signal, check it against the amplifier limits, write the CSV.

    ``args`` are the parsed options; returns the exit status.
    """
    from ..identify.excitation import generate, write_csv
    from ..stage import AmplifierParams

    amp = AmplifierParams(u_min=args.u_min, u_max=args.u_max)
    opts = {k: getattr(args, k) for k in ("amplitude", "offset", "duration", "frequency",
                                          "f_low", "f_high", "delay", "levels")}
    t, u = generate(args.kind, args.rate, amplifier=amp, **opts)
    out = Path(args.out)
    if not out.parent.is_dir():
        raise ValueError(f"output folder {str(out.parent)!r} does not exist")
    write_csv(out, t, u)
    print(f"wrote {out}: {args.kind}, {t.shape[0]} samples at {args.rate:g} Hz, "
          f"{u.min():.4g} to {u.max():.4g} V")
    return 0
