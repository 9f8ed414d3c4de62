"""``drake-singular analyze --q …``: rank, singular values and singularities at one q."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from drake_singular._json import jsonable

HELP = "rank, singular values and singularities (measure, type, direction) at one q"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from drake_singular.robots import ROBOTS

    parser.add_argument(
        "--q",
        required=True,
        metavar="Q1,...,Qn",
        help="joint angles in rad, comma-separated (write --q=-0.5,... if the first is negative)",
    )
    parser.add_argument(
        "--robot",
        default="puma560",
        metavar="ROBOT",
        help=f"one of {', '.join(ROBOTS)} (default puma560)",
    )
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the result as JSON")


def run(args: argparse.Namespace) -> int:
    """Prints the report, optionally writes JSON."""
    from drake_singular.experiments.analysis import analyze_configuration, format_report

    values = [x.strip() for x in args.q.split(",")]
    result = analyze_configuration(args.robot, values)
    print(format_report(result))
    if args.json is not None:
        args.json.write_text(json.dumps(jsonable(result), indent=2, allow_nan=False) + "\n")
        print(f"wrote {args.json}")
    return 0
