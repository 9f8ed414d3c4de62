"""Command line of drake-singular: ``drake-singular <command> [options]``.

Each command is one entry of :data:`SUBCOMMANDS`: a help line, a function that adds
the command's options to its ``argparse`` sub-parser, and a function that runs it
from the parsed ``argparse.Namespace`` and returns the exit code. To add a command,
write those two functions next to the code they drive and add an entry (or call
:func:`register`).

A run function reports a problem with the user's input by raising :class:`UsageError`;
the CLI prints the message to stderr and exits with code 2, like argparse does for
bad options.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from typing import Callable

import drake_singular
from drake_singular.cli.scenario import list_add_arguments, list_cli, run_add_arguments, run_cli
from drake_singular.experiments.analysis import analyze_add_arguments, analyze_cli
from drake_singular.experiments.bench import bench_add_arguments, bench_cli
from drake_singular.experiments.nullspace_3r import nullspace_3r_add_arguments, nullspace_3r_cli
from drake_singular.experiments.stress import stress_add_arguments, stress_cli
from drake_singular.experiments.sweep import sweep_add_arguments, sweep_cli
from drake_singular.experiments.sweep.report import sweep_report_add_arguments, sweep_report_cli

PROG = "drake-singular"
EXIT_USAGE = 2


class UsageError(Exception):
    """Bad user input to a command: reported on stderr, exit code 2, no traceback."""


@dataclass(frozen=True)
class Subcommand:
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


SUBCOMMANDS: dict[str, Subcommand] = {
    "run": Subcommand(
        help="simulate a scenario; write replay.html, figure.png, metrics.json, log.npz",
        add_arguments=run_add_arguments,
        run=run_cli,
    ),
    "list": Subcommand(
        help="list the built-in scenarios, one line each",
        add_arguments=list_add_arguments,
        run=list_cli,
    ),
    "nullspace-3r": Subcommand(
        help="paper Figs. 1-2: null-space motion of a 3R arm, J-bar vs pseudo-inverse projector",
        add_arguments=nullspace_3r_add_arguments,
        run=nullspace_3r_cli,
    ),
    "analyze": Subcommand(
        help="rank, singular values and singularities (measure, type, direction) at one q",
        add_arguments=analyze_add_arguments,
        run=analyze_cli,
    ),
    "sweep": Subcommand(
        help="run a sweep spec's randomized cases in parallel (local processes or Dask); "
        "one JSON row per case",
        add_arguments=sweep_add_arguments,
        run=sweep_cli,
    ),
    "sweep-report": Subcommand(
        help="success rates, error and joint-rate percentiles and a plot from sweep rows",
        add_arguments=sweep_report_add_arguments,
        run=sweep_report_cli,
    ),
    "bench": Subcommand(
        help="every scenario x every controller (ours and the baselines): metrics, pass/fail, "
        "tick cost and scaling; markdown table and JSON",
        add_arguments=bench_add_arguments,
        run=bench_cli,
    ),
    "stress": Subcommand(
        help="input faults, unreachable and too-fast commands, model error, a 60 s run "
        "through the locks, random inputs: NaN, torque and boundedness report",
        add_arguments=stress_add_arguments,
        run=stress_cli,
    ),
}


def register(name: str, subcommand: Subcommand) -> None:
    """Adds a command to :data:`SUBCOMMANDS` (raises ValueError if the name is taken)."""
    if name in SUBCOMMANDS:
        raise ValueError(f"{PROG}: command {name!r} already registered")
    SUBCOMMANDS[name] = subcommand


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Operational-space control at kinematic singularities (Chang & Khatib 1995), on Drake."
        ),
    )
    parser.add_argument(
        "--version", action="version", version=f"{PROG} {drake_singular.__version__}"
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, subcommand in SUBCOMMANDS.items():
        sub = commands.add_parser(name, help=subcommand.help, description=subcommand.help)
        subcommand.add_arguments(sub)
        sub.set_defaults(_run=subcommand.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Runs the command line ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:  # --help, --version, or an argparse usage error
        return exit_.code if isinstance(exit_.code, int) else EXIT_USAGE
    try:
        return int(args._run(args))
    except UsageError as error:
        print(f"{PROG} {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as error:  # e.g. an output file that cannot be written
        print(f"{PROG} {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USAGE
