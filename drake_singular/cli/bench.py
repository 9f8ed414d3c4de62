"""``drake-singular bench``: every scenario × every controller, the cost of a tick, scaling."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from drake_singular._json import jsonable
from drake_singular.cli.errors import UsageError

HELP = (
    "every scenario x every controller (ours and the baselines): metrics, pass/fail, "
    "tick cost and scaling; markdown table and JSON"
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from drake_singular.experiments.bench import QUICK_SCENARIOS

    parser.add_argument("--json", metavar="PATH", type=Path, help="write the full report as JSON")
    parser.add_argument(
        "--markdown", metavar="PATH", type=Path, help="write the tables as markdown (also printed)"
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="every controller on %s only, minimum tick-cost sizes, 200 ticks "
        "per chain (< 3 min on 2 cores)" % ", ".join(QUICK_SCENARIOS),
    )
    parser.add_argument(
        "--scenario", action="append", metavar="NAME", help="run only this scenario (repeatable)"
    )
    parser.add_argument(
        "--controller",
        action="append",
        metavar="KIND",
        help="run only this controller kind (repeatable)",
    )


def _check_options(args: argparse.Namespace) -> None:
    from drake_singular.experiments.bench import controller_kinds
    from drake_singular.scenarios import list_scenarios

    known_s = list_scenarios()
    for s in args.scenario or []:
        if s not in known_s:
            raise UsageError(f"unknown scenario {s!r}; known: {sorted(known_s)}")
    kinds = controller_kinds()
    for c in args.controller or []:
        if c not in kinds:
            raise UsageError(f"unknown controller {c!r}; known: {kinds}")
    for path in (args.json, args.markdown):
        if path is not None and not path.parent.exists():
            raise UsageError(f"directory of {path} does not exist")


def run(args: argparse.Namespace) -> int:
    """Prints the markdown tables; writes the JSON report and the markdown if asked."""
    from drake_singular.experiments.bench import markdown, run_bench

    _check_options(args)

    def say(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    report = run_bench(
        quick=args.quick, scenarios=args.scenario, controllers=args.controller, progress=say
    )
    text = markdown(report)
    print(text)
    if args.json is not None:
        args.json.write_text(json.dumps(jsonable(report), indent=1, allow_nan=False) + "\n")
    if args.markdown is not None:
        args.markdown.write_text(text)
    return 0
