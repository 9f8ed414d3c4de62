"""``drake-singular stress``: input faults, extreme commands, model error, long run, random."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from drake_singular._json import jsonable

HELP = (
    "input faults, unreachable and too-fast commands, model error, a 60 s run "
    "through the locks, random inputs: NaN, torque and boundedness report"
)
SUMMARY_KEYS = (
    "cases",
    "nan_count",
    "max_torque_ratio",
    "unbounded_count",
    "raise_mode_names_port",
    "peak_rss_mb",
    "wall_time_s",
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", metavar="PATH", help="write the report as JSON to PATH")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="a 6 s long run, one scenario for the fault variants, 50 random inputs",
    )


def run(args: argparse.Namespace) -> int:
    """Prints the summary; exit code 1 if anything was non-finite or unbounded."""
    from drake_singular.experiments.stress import run_stress

    def say(message: str) -> None:
        print(f"stress: {message} ...", file=sys.stderr)

    report = jsonable(run_stress(quick=args.quick, progress=say))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2, allow_nan=False) + "\n")
    print(json.dumps({k: report[k] for k in SUMMARY_KEYS}, indent=2))
    ok = (
        report["nan_count"] == 0
        and report["unbounded_count"] == 0
        and report["raise_mode_names_port"]
    )
    return 0 if ok else 1
